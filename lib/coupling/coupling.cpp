#include "coupling/coupling.hpp"

#include <algorithm>
#include <cmath>

#include "coupling/porosity_mapping.hpp"
#include "core/constants.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif

namespace mhslide {

namespace {
inline int omp_thread() {
#ifdef _OPENMP
  return omp_get_thread_num();
#else
  return 0;
#endif
}
}  // namespace

void Coupling::map_particles_to_fluid(const DemSystem& sys, Fluid& fluid) {
  FluidState& s = fluid.state;
  const auto& p = sys.particles;
  const std::size_t nc = s.p.size();
  std::vector<double>& solid = solid_;
  solid.assign(nc, 0.0);
  const long n = std::clamp(params.subsample, 1L, 64L);
  const long np = static_cast<long>(p.size());
  // Per-thread accumulators summed in thread order: the same bits for a given thread count.
  const int nthreads = sys.threads();
  std::vector<double>& part = part_;
  part.assign(static_cast<std::size_t>(nthreads) * nc, 0.0);
#pragma omp parallel for num_threads(nthreads) schedule(static)
  for (long i = 0; i < np; ++i) {
    double* mine = part.data() + static_cast<std::size_t>(omp_thread()) * nc;
    const double r = p.radius[i];
    // A disk whose bounding square lies in one cell gives that cell all its area.
    const long c0 = fluid.cell_index_at(p.x[i] - r, p.y[i] - r);
    if (c0 >= 0 && c0 == fluid.cell_index_at(p.x[i] + r, p.y[i] + r)) {
      mine[c0] += kPi * r * r;
      continue;
    }
    if (params.exact_porosity) {
      // Exact overlap with each cell the bounding square touches (inclusion-exclusion of the
      // disk's quadrant areas at the grid lines). A subsample would move area between cells in
      // jumps, which the slightly compressible fluid turns into MPa pressure pulses.
      const FluidState& fs = fluid.state;
      const long ix0 = std::max(0L, static_cast<long>(std::floor((p.x[i] - r - fs.x0) / fs.dx)));
      const long ix1 = std::min(fs.nx - 1, static_cast<long>(std::floor((p.x[i] + r - fs.x0) / fs.dx)));
      const long iy0 = std::max(0L, static_cast<long>(std::floor((p.y[i] - r - fs.y0) / fs.dy)));
      const long iy1 = std::min(fs.ny - 1, static_cast<long>(std::floor((p.y[i] + r - fs.y0) / fs.dy)));
      for (long iy = iy0; iy <= iy1; ++iy)
        for (long ix = ix0; ix <= ix1; ++ix) {
          const double x0c = fs.x0 + ix * fs.dx, y0c = fs.y0 + iy * fs.dy;
          mine[fs.cell(ix, iy)] += disk_rectangle_overlap(p.x[i], p.y[i], r, x0c, x0c + fs.dx, y0c, y0c + fs.dy);
        }
      continue;
    }
    // Otherwise n x n points over the bounding square; the disk's area is split over the points
    // inside it.
    long inside = 0;
    long cells[64 * 64];
    for (long a = 0; a < n; ++a)
      for (long b = 0; b < n; ++b) {
        const double ox = -r + (a + 0.5) * 2 * r / n, oy = -r + (b + 0.5) * 2 * r / n;
        if (ox * ox + oy * oy > r * r) continue;
        cells[inside++] = fluid.cell_index_at(p.x[i] + ox, p.y[i] + oy);
      }
    if (inside == 0) { inside = 1; cells[0] = fluid.cell_index_at(p.x[i], p.y[i]); }
    const double share = kPi * r * r / static_cast<double>(inside);
    for (long k = 0; k < inside; ++k)
      if (cells[k] >= 0) mine[cells[k]] += share;
  }
  for (int t = 0; t < nthreads; ++t)
    for (std::size_t c = 0; c < nc; ++c) solid[c] += part[static_cast<std::size_t>(t) * nc + c];
  const double cell_area = s.dx * s.dy;
  s.eps_old = s.eps;
  report.min_porosity = 1.0;
  report.max_porosity = 0.0;
  uint64_t hits = 0;
  double mn = 1.0, mx = 0.0;
#pragma omp parallel for schedule(static) reduction(+ : hits) reduction(min : mn) reduction(max : mx)
  for (std::size_t c = 0; c < nc; ++c) {
    const double eps2 = std::max(0.0, 1.0 - solid[c] / cell_area);
    double eps3 = porosity_3d_from_2d(eps2);
    if (eps3 < fluid.params.porosity_floor) {  // a named floor, counted
      eps3 = fluid.params.porosity_floor;
      ++hits;
    }
    s.eps[c] = eps3;
    mn = std::min(mn, eps3);
    mx = std::max(mx, eps3);
  }
  report.porosity_floor_hits += hits;
  s.porosity_floor_hits += hits;
  report.min_porosity = mn;
  report.max_porosity = mx;
  // Cell drag coefficient beta = (1 - eps) sum k_i V_i / sum V_i and the k V-weighted particle velocity.
  std::vector<double>&sum_v = sum_v_, &sum_kv = sum_kv_, &sum_kvx = sum_kvx_, &sum_kvy = sum_kvy_;
  for (auto* v : {&sum_v, &sum_kv, &sum_kvx, &sum_kvy}) v->assign(nc, 0.0);
  const bool have_k = sys.external.drag_rate.size() == p.size();
  for (std::size_t i = 0; i < p.size(); ++i) {
    const long c = fluid.cell_index_at(p.x[i], p.y[i]);
    if (c < 0) continue;
    const double d = 2 * p.radius[i], vs = kPi * d * d * d / 6.0;
    // drag_rate = k / rho_s (sphere-to-disk mapping) or k V_s / m_disk (conservative): recover k.
    double k = 0.0;
    if (have_k && params.drag) {
      const double rate = sys.external.drag_rate[i];
      k = params.mapping == ForceMapping::sphere_to_disk ? rate * p.density[i]
                                                         : rate * disk_mass(p.radius[i], p.density[i]) / vs;
    }
    sum_v[c] += vs;
    sum_kv[c] += k * vs;
    sum_kvx[c] += k * vs * p.vx[i];
    sum_kvy[c] += k * vs * p.vy[i];
  }
  // The conservative mapping gives the disks the sphere forces themselves, so the fluid's reaction
  // must be their sum over the cell's volume, beta = sum k_i V_i / V_cell (docs/fluid.md); the
  // sphere_to_disk default keeps Model A's f_pf = (1 - eps_3D) sum F_i / sum V_i (PHYSICS.md 6).
  const bool conservative = params.mapping == ForceMapping::conservative;
  for (std::size_t c = 0; c < nc; ++c) {
    s.beta[c] = sum_v[c] > 0 ? (conservative ? sum_kv[c] / cell_area : (1.0 - s.eps[c]) * sum_kv[c] / sum_v[c]) : 0.0;
    s.vbar_x[c] = sum_kv[c] > 0 ? sum_kvx[c] / sum_kv[c] : 0.0;
    s.vbar_y[c] = sum_kv[c] > 0 ? sum_kvy[c] / sum_kv[c] : 0.0;
  }
}

void Coupling::fluid_forces_on_particles(DemSystem& sys, Fluid& fluid) {
  auto& p = sys.particles;
  FluidState& s = fluid.state;
  const std::size_t n = p.size();
  if (sys.external.fx.size() != n) sys.external.resize(n);
  sys.external.enabled = true;
  const FluidProperties& fp = fluid.params.properties;
  const double g = s.gravity;
  std::vector<double>&mag_x = mag_x_, &mag_y = mag_y_, &sum_v = fsum_v_;
  for (auto* v : {&mag_x, &mag_y, &sum_v}) v->assign(s.p.size(), 0.0);
  double max_ratio = 0.0;
  std::size_t above = 0, counted = 0;
  const long nl = static_cast<long>(n);
  const int nthreads = sys.threads();
  const std::size_t ncell = s.p.size();
  std::vector<double>& part = fpart_;  // mag_x, mag_y, sum_v per thread
  part.assign(3 * static_cast<std::size_t>(nthreads) * ncell, 0.0);
#pragma omp parallel for num_threads(nthreads) schedule(static) reduction(max : max_ratio) reduction(+ : above, counted)
  for (long i = 0; i < nl; ++i) {
    double* mine = part.data() + 3 * static_cast<std::size_t>(omp_thread()) * ncell;
    const double x = p.x[i], y = p.y[i], r = p.radius[i], d = 2 * r;
    const long c = fluid.cell_index_at(x, y);
    if (c < 0) {  // outside the grid: no fluid forces
      sys.external.fx[i] = sys.external.fy[i] = sys.external.drag_rate[i] = 0.0;
      continue;
    }
    const double eps = s.eps[c];
    const double vs = kPi * d * d * d / 6.0, m_sphere = p.density[i] * vs, m_disk = disk_mass(r, p.density[i]);
    const double scale = params.mapping == ForceMapping::sphere_to_disk ? m_disk / m_sphere : 1.0;  // 3/(2d) per m
    double ux, uy;
    fluid.velocity_at(x, y, ux, uy);
    const double wx = ux - p.vx[i], wy = uy - p.vy[i], w = std::hypot(wx, wy);
    // Drag: F = k V_s (u - v) on the sphere, as a rate on the disk's velocity.
    const double k = params.drag ? drag_force_coefficient(params.drag_law, fp, eps, d, w) : 0.0;
    sys.external.drag_rate[i] = k * vs * scale / m_disk;
    sys.external.ux[i] = ux;
    sys.external.uy[i] = uy;
    double fx = 0.0, fy = 0.0;
    if (params.pressure_gradient) {  // -V_s grad p with p = p_h + p' (buoyancy included)
      double gx, gy;
      fluid.excess_pressure_gradient_at(x, y, gx, gy);
      gy += -fluid.hydrostatic_density(y) * g;
      fx -= vs * scale * gx;
      fy -= vs * scale * gy;
    }
    if (params.magnus) {
      const Vec2 fm = magnus_force(params.magnus_params, s.rho[c], fp.viscosity, d, {-wx, -wy}, p.omega[i]);
      fx += fm.x * scale;
      fy += fm.y * scale;
      mine[c] += fm.x;  // sphere force: the fluid's reaction
      mine[ncell + c] += fm.y;
      const double ratio = norm(fm) / (m_sphere * g);  // F_M/W with W = m_sphere N g (PHYSICS.md 6)
      max_ratio = std::max(max_ratio, ratio);
      above += ratio > 0.05;
      ++counted;
    }
    mine[2 * ncell + c] += vs;
    sys.external.fx[i] = fx;
    sys.external.fy[i] = fy;
  }
  for (int t = 0; t < nthreads; ++t) {
    const double* th = part.data() + 3 * static_cast<std::size_t>(t) * ncell;
    for (std::size_t c = 0; c < ncell; ++c) {
      mag_x[c] += th[c];
      mag_y[c] += th[ncell + c];
      sum_v[c] += th[2 * ncell + c];
    }
  }
  // Model A reaction of the explicit forces: f = (1 - eps) sum F_i / sum V_i (the drag part is in beta);
  // with the conservative mapping the disks' own forces over the cell volume, sum F_i / V_cell.
  const bool conservative = params.mapping == ForceMapping::conservative;
  const double cell_volume = s.dx * s.dy;
  for (std::size_t c = 0; c < s.p.size(); ++c) {
    const double f = sum_v[c] > 0 ? (conservative ? 1.0 / cell_volume : (1.0 - s.eps[c]) / sum_v[c]) : 0.0;
    s.fx_extra[c] = f * mag_x[c];
    s.fy_extra[c] = f * mag_y[c];
  }
  report.magnus_max_ratio = max_ratio;
  report.magnus_fraction_above_005 = counted ? static_cast<double>(above) / counted : 0.0;
}

}  // namespace mhslide
