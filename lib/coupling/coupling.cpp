#include "coupling/coupling.hpp"

#include <algorithm>
#include <cmath>

#include "coupling/porosity_mapping.hpp"
#include "core/constants.hpp"

namespace mhslide {

// How the two updates are organised (docs/fluid.md, "Cost"):
// - One parallel region per call. The disks go in chunks of kChunk consecutive disks, handed to
//   the threads dynamically (a thread that shares its core with another job takes fewer). Each
//   chunk sums into its own buffer over the band of grid rows its disks touch (the DEM keeps the
//   disks sorted by cell, y-major, so a chunk covers a few rows); then each cell adds the chunks
//   whose band covers its row, in chunk order. The result does not depend on the thread count nor
//   on which thread took which chunk, to the bit.
// - The per-cell sums of a chunk are stored together (one cache line per cell, not five arrays).
// - Exact overlap areas: a disk in one cell gives it pi r^2; a disk over two cells (one grid line
//   through it) splits by the circular segment (one acos); over four cells by the two segments
//   and one quadrant area. Only disks larger than a cell or crossing the grid's edge take the
//   general cell-by-cell inclusion-exclusion of quadrant areas.
// - The forces go through the disks of a chunk in blocks of kBlock and three short passes (the
//   fluid at the disk and the drag; the pressure gradient; Magnus), so that the processor overlaps
//   the disks' long chains of divisions, square roots and powers; divisions by constants are
//   multiplications by their reciprocals.

namespace {

inline long floor_index(double v) { return static_cast<long>(std::floor(v)); }

// The band of grid rows [lo, hi] the disks [b, e) touch (their bounding squares), clamped to the
// grid, with one row of margin on either side: the rows the disks' areas go to are computed in
// several ways (from the centre and r/dy, or from sample points), which agree to round-off only.
void row_band(const ParticleStore& p, long b, long e, const FluidState& s, long& lo, long& hi) {
  lo = 0;
  hi = -1;
  if (b >= e) return;
  double ylo = 1e300, yhi = -1e300;
  for (long i = b; i < e; ++i) {
    ylo = std::min(ylo, p.y[i] - p.radius[i]);
    yhi = std::max(yhi, p.y[i] + p.radius[i]);
  }
  const long jlo = floor_index((ylo - s.y0) / s.dy) - 1, jhi = floor_index((yhi - s.y0) / s.dy) + 1;
  if (jhi < 0 || jlo >= s.ny) return;
  lo = std::max(jlo, 0L);
  hi = std::min(jhi, s.ny - 1);
}

// A chunk's buffer for the rows [lo, hi], zeroed (grown, never shrunk: no allocation per call).
template <class T>
void zero_rows(std::vector<T>& buf, long lo, long hi, long nx) {
  const std::size_t size = hi >= lo ? static_cast<std::size_t>((hi - lo + 1) * nx) : 0;
  if (buf.size() < size) buf.resize(size);
  std::fill(buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(size), T{});
}

// The chunks whose band covers row j, in chunk order, as pointers to their row j.
template <class T>
long chunks_of_row(long j, long nchunks, const std::vector<long>& band, std::vector<std::vector<T>>& chunks, long nx,
                   std::vector<const T*>& out) {
  long nf = 0;
  for (long u = 0; u < nchunks; ++u)
    if (band[2 * u] <= j && j <= band[2 * u + 1])
      out[nf++] = chunks[static_cast<std::size_t>(u)].data() + (j - band[2 * u]) * nx;
  return nf;
}

}  // namespace

void Coupling::map_particles_to_fluid(const DemSystem& sys, Fluid& fluid) {
  FluidState& s = fluid.state;
  const auto& p = sys.particles;
  const long nx = s.nx, ny = s.ny;
  const long n = std::clamp(params.subsample, 1L, 64L);
  const long np = static_cast<long>(p.size());
  const long nchunks = (np + kChunk - 1) / kChunk;
  if (static_cast<long>(map_chunks_.size()) < nchunks) map_chunks_.resize(static_cast<std::size_t>(nchunks));
  band_.resize(2 * static_cast<std::size_t>(nchunks));
  const bool use_k = sys.external.drag_rate.size() == p.size() && params.drag;
  const bool to_disk = params.mapping == ForceMapping::sphere_to_disk;
  const bool conservative = params.mapping == ForceMapping::conservative;
  const bool exact = params.exact_porosity;
  const double x0 = s.x0, y0 = s.y0, dx = s.dx, dy = s.dy;
  const double cell_area = dx * dy;
  const double inv_dx = 1.0 / dx, inv_dy = 1.0 / dy;
  const double floor_eps = fluid.params.porosity_floor;
  const FluidRegimeParams regime = fluid.params.regime;
  if (s.added_mass_density.size() != static_cast<std::size_t>(nx * ny)) s.added_mass_density.assign(static_cast<std::size_t>(nx * ny), 0.0);

  // The disks [b, e) of one chunk into its buffer (rows [lo, hi] of the grid).
  auto map_chunk = [&](long b, long e, std::vector<MapSums>& buf, long lo) {
    const long off = lo * nx;
    auto at = [&buf, off](long c) -> MapSums& { return buf[static_cast<std::size_t>(c - off)]; };
    for (long i = b; i < e; ++i) {
      const double x = p.x[i], y = p.y[i], r = p.radius[i];
      // 1. The disk's area over the cells.
      const double area = kPi * r * r;
      // The cells of the bounding square's corners, from the centre's grid coordinates (r/h by a
      // multiplication: a corner within round-off of a grid line only picks the path, a sliver's
      // area being zero to round-off either way).
      const double fx = (x - x0) * inv_dx, fy = (y - y0) * inv_dy, rx = r * inv_dx, ry = r * inv_dy;
      const long ix0 = floor_index(fx - rx), ix1 = floor_index(fx + rx);
      const long iy0 = floor_index(fy - ry), iy1 = floor_index(fy + ry);
      const bool inside = ix0 >= 0 && iy0 >= 0 && ix1 < nx && iy1 < ny;
      if (inside && ix0 == ix1 && iy0 == iy1) {
        // The bounding square lies in one cell: it gets all the area.
        at(iy0 * nx + ix0).solid += area;
      } else if (exact && inside && ix1 - ix0 <= 1 && iy1 - iy0 <= 1) {
        // One grid line (or one of each) through the disk: segments and one quadrant.
        const long c0 = iy0 * nx + ix0;
        if (iy0 == iy1) {
          const double left = disk_half_plane_area(r, x0 + ix1 * dx - x, area);
          at(c0).solid += left;
          at(c0 + 1).solid += area - left;
        } else if (ix0 == ix1) {
          const double below = disk_half_plane_area(r, y0 + iy1 * dy - y, area);
          at(c0).solid += below;
          at(c0 + nx).solid += area - below;
        } else {
          const double a = x0 + ix1 * dx - x, bq = y0 + iy1 * dy - y;
          const double left = disk_half_plane_area(r, a, area), below = disk_half_plane_area(r, bq, area);
          const double q = disk_quadrant_area(r, a, bq);
          at(c0).solid += q;
          at(c0 + 1).solid += below - q;
          at(c0 + nx).solid += left - q;
          at(c0 + nx + 1).solid += area - left - below + q;
        }
      } else if (exact) {
        // Exact overlap with each cell the bounding square touches (inclusion-exclusion of the
        // disk's quadrant areas at the grid lines). A subsample would move area between cells in
        // jumps, which the slightly compressible fluid turns into MPa pressure pulses.
        const long jx0 = std::max(0L, ix0), jx1 = std::min(nx - 1, ix1);
        const long jy0 = std::max(0L, iy0), jy1 = std::min(ny - 1, iy1);
        for (long iy = jy0; iy <= jy1; ++iy)
          for (long ix = jx0; ix <= jx1; ++ix) {
            const double x0c = x0 + ix * dx, y0c = y0 + iy * dy;
            at(iy * nx + ix).solid += disk_rectangle_overlap(x, y, r, x0c, x0c + dx, y0c, y0c + dy);
          }
      } else {
        // Otherwise n x n points over the bounding square; the disk's area is split over the
        // points inside it.
        long count = 0;
        long cells[64 * 64];
        for (long a = 0; a < n; ++a)
          for (long bq = 0; bq < n; ++bq) {
            const double ox = -r + (a + 0.5) * 2 * r / n, oy = -r + (bq + 0.5) * 2 * r / n;
            if (ox * ox + oy * oy > r * r) continue;
            cells[count++] = fluid.cell_index_at(x + ox, y + oy);
          }
        if (count == 0) { count = 1; cells[0] = fluid.cell_index_at(x, y); }
        const double share = kPi * r * r / static_cast<double>(count);
        for (long k = 0; k < count; ++k)
          if (cells[k] >= 0) at(cells[k]).solid += share;
      }
      // 2. The drag sums of the disk's own cell (Fluid::cell_index_at). drag_rate = k / rho_s
      // (sphere-to-disk mapping) or k V_s / m_disk (conservative): recover k.
      const long cx = floor_index(fx), cy = floor_index(fy);
      if (cx < 0 || cy < 0 || cx >= nx || cy >= ny) continue;
      const double d = 2 * r, vs = kPi * d * d * d / 6.0;
      double k = 0.0;
      if (use_k) {
        const double rate = sys.external.drag_rate[i];
        k = to_disk ? rate * p.density[i] : rate * disk_mass(r, p.density[i]) / vs;
      }
      MapSums& m = at(cy * nx + cx);
      m.v += vs;
      m.kv += k * vs;
      m.kvx += k * vs * p.vx[i];
      m.kvy += k * vs * p.vy[i];
    }
  };

  uint64_t hits = 0;
  double mn = 1.0, mx = 0.0;
#pragma omp parallel num_threads(sys.threads()) reduction(+ : hits) reduction(min : mn) reduction(max : mx)
  {
#pragma omp for schedule(dynamic, 1)
    for (long chunk = 0; chunk < nchunks; ++chunk) {
      const long b = chunk * kChunk, e = std::min(np, b + kChunk);
      long lo, hi;
      row_band(p, b, e, s, lo, hi);
      band_[2 * chunk] = lo;
      band_[2 * chunk + 1] = hi;
      std::vector<MapSums>& buf = map_chunks_[static_cast<std::size_t>(chunk)];
      zero_rows(buf, lo, hi, nx);
      map_chunk(b, e, buf, lo);
    }  // (implied barrier: every chunk is in before the sums)
    // 3. Per cell: the sums over the chunks (in chunk order), the porosity, and the cell drag
    // coefficient beta = (1 - eps) sum k_i V_i / sum V_i with the k V-weighted particle velocity.
    // The conservative mapping gives the disks the sphere forces themselves, so the fluid's
    // reaction must be their sum over the cell's volume, beta = sum k_i V_i / V_cell
    // (docs/fluid.md); the sphere_to_disk default keeps Model A's f_pf = (1 - eps_3D) sum F_i /
    // sum V_i (docs/physics.md 6).
    std::vector<const MapSums*> from(static_cast<std::size_t>(nchunks));
#pragma omp for schedule(dynamic, 8)
    for (long j = 0; j < ny; ++j) {
      const long nf = chunks_of_row(j, nchunks, band_, map_chunks_, nx, from);
      for (long ix = 0; ix < nx; ++ix) {
        const std::size_t c = static_cast<std::size_t>(j * nx + ix);
        double solid = 0.0, sv = 0.0, skv = 0.0, skvx = 0.0, skvy = 0.0;
        for (long f = 0; f < nf; ++f) {
          const MapSums& m = from[f][ix];
          solid += m.solid;
          sv += m.v;
          skv += m.kv;
          skvx += m.kvx;
          skvy += m.kvy;
        }
        const double solid_fraction = std::min(1.0, solid / cell_area);
        const double eps2 = 1.0 - solid_fraction;
        double eps3 = porosity_3d_from_2d(eps2);
        if (eps3 < floor_eps) {  // a named floor, counted
          eps3 = floor_eps;
          ++hits;
        }
        s.eps_old[c] = s.eps[c];
        s.eps[c] = eps3;
        mn = std::min(mn, eps3);
        mx = std::max(mx, eps3);
        s.beta[c] = sv > 0 ? (conservative ? skv / cell_area : (1.0 - eps3) * skv / sv) : 0.0;
        s.vbar_x[c] = skv > 0 ? skvx / skv : 0.0;
        s.vbar_y[c] = skv > 0 ? skvy / skv : 0.0;
        // The drained share of the cell's pore water rides with its disks (fluid_regime.hpp).
        s.added_mass_density[c] =
            drained_added_mass_density(fluid_inertia_weight(regime, eps3), eps3, solid_fraction, s.rho[c]);
      }
    }
  }
  report.porosity_floor_hits += hits;
  s.porosity_floor_hits += hits;
  report.min_porosity = mn;
  report.max_porosity = mx;
}

void Coupling::fluid_forces_on_particles(DemSystem& sys, Fluid& fluid) {
  auto& p = sys.particles;
  FluidState& s = fluid.state;
  const std::size_t n = p.size();
  if (sys.external.fx.size() != n) sys.external.resize(n);
  sys.external.enabled = true;
  const FluidProperties& fp = fluid.params.properties;
  const double g = s.gravity;
  const long nx = s.nx, ny = s.ny;
  const long nl = static_cast<long>(n);
  const long nchunks = (nl + kChunk - 1) / kChunk;
  if (static_cast<long>(force_chunks_.size()) < nchunks) force_chunks_.resize(static_cast<std::size_t>(nchunks));
  band_.resize(2 * static_cast<std::size_t>(nchunks));
  if (sys.external.magnus_ratio.size() != n) sys.external.magnus_ratio.assign(n, 0.0);
  double* MRATIO = sys.external.magnus_ratio.data();
  const bool to_disk = params.mapping == ForceMapping::sphere_to_disk;
  const bool conservative = params.mapping == ForceMapping::conservative;
  const bool drag = params.drag, pressure = params.pressure_gradient, magnus = params.magnus;
  // Model B (Zhou et al. 2010's set II; docs/fluid.md, "Model B"): the drag on the sphere is the
  // Model A drag over eps, and the pressure force is the Archimedes force of the hydrostatic
  // pressure alone, -V_s grad p_h (the excess pressure's share is in the drag over eps).
  const bool model_b = fluid.params.model == FluidModel::B;
  const DragLaw law = params.drag_law;
  const MagnusParams mp = params.magnus_params;
  // The inertia weight w of each disk's cell (fluid_regime.hpp) scales the slip the drag law sees
  // and the Magnus lift: the drained form has no inertial fluid-particle interaction.
  const FluidRegimeParams regime = fluid.params.regime;
  const bool weighted = params.drained_darcy && regime.regime != FluidRegime::dynamic;
  // The grid and the fields as locals (the stores to the disks' arrays cannot alias them).
  const double x0 = s.x0, y0 = s.y0, dx = s.dx, dy = s.dy;
  const double* EPS = s.eps.data();
  const double* RHO = s.rho.data();
  const double* P = s.p.data();
  const double* U = s.u.data();
  const double* V = s.v.data();
  // The hydrostatic density rho_h(y) = 1/(1/rho_top - g z/K) (Fluid::hydrostatic_density).
  const double inv_rho_top = 1.0 / fluid.hydrostatic_top_density();
  const double y_top = fluid.params.y0 + fluid.params.height, g_over_K = g / fluid.params.bulk_modulus;
  // Reciprocals of the pressure gradient's spacings: h inside, h/2 to a boundary value.
  const double idx = 1.0 / dx, idy = 1.0 / dy, ihdx = 1.0 / (0.5 * dx), ihdy = 1.0 / (0.5 * dy);
  // Boundary values of p' half a cell beyond the grid (an impervious side: the cell's own value).
  const double p_left = fluid.boundary_pressure(kLeft), p_right = fluid.boundary_pressure(kRight);
  const double p_bottom = fluid.boundary_pressure(kBottom), p_top = fluid.boundary_pressure(kTop);
  const bool imp_left = fluid.impervious(kLeft), imp_right = fluid.impervious(kRight);
  const bool imp_bottom = fluid.impervious(kBottom), imp_top = fluid.impervious(kTop);
  // Pore water riding with the disks (the drained form): the disks' inertia factor m/(m + m_w).
  const bool added_mass = s.added_mass_density.size() == static_cast<std::size_t>(nx * ny) &&
                          fluid.params.regime.regime != FluidRegime::dynamic;
  const double* AMD = added_mass ? s.added_mass_density.data() : nullptr;
  if (sys.external.inertia_factor.size() != n) sys.external.inertia_factor.assign(n, 1.0);
  double* ext_if = sys.external.inertia_factor.data();
  const double* PX = p.x.data();
  const double* PY = p.y.data();
  const double* PR = p.radius.data();
  const double* PVX = p.vx.data();
  const double* PVY = p.vy.data();
  const double* PRHO = p.density.data();
  const double* POM = p.omega.data();
  double* ext_fx = sys.external.fx.data();
  double* ext_fy = sys.external.fy.data();
  double* ext_k = sys.external.drag_rate.data();
  double* ext_ux = sys.external.ux.data();
  double* ext_uy = sys.external.uy.data();

  // The disks [b, e) of one chunk: their forces, and the Magnus reaction into the chunk's
  // buffer (rows [lo, hi]).
  auto force_chunk = [&](long b, long e, std::vector<ForceSums>& buf, long lo, double& max_ratio, std::size_t& above,
                         std::size_t& counted, double& max_rate) {
    ForceSums* sums = buf.data();  // indexed by c - lo nx
    const long off = lo * nx;
    constexpr long kBlock = 128;
    long cell_of[kBlock], col_of[kBlock], row_of[kBlock];
    double wxs[kBlock], wys[kBlock], ws[kBlock], scales[kBlock], weights[kBlock];
    for (long b0 = b; b0 < e; b0 += kBlock) {
      const long nb = std::min(kBlock, e - b0);
      // Pass 1: the cell, the fluid velocity, the drag rate.
      for (long k = 0; k < nb; ++k) {
        const long i = b0 + k;
        const double x = PX[i], y = PY[i], r = PR[i], d = 2 * r, rho_p = PRHO[i];
        // The disk's cell (Fluid::cell_index_at).
        const double fi = (x - x0) * idx, fj = (y - y0) * idy;
        const long ci = floor_index(fi), cj = floor_index(fj);
        if (ci < 0 || cj < 0 || ci >= nx || cj >= ny) {  // outside the grid: no fluid forces
          ext_fx[i] = ext_fy[i] = ext_k[i] = 0.0;
          ext_if[i] = 1.0;
          cell_of[k] = -1;
          continue;
        }
        const long c = cj * nx + ci;
        cell_of[k] = c;
        ext_if[i] = AMD ? rho_p / (rho_p + AMD[c]) : 1.0;
        col_of[k] = ci;
        row_of[k] = cj;
        // Sphere volume; the sphere forces are applied to the disk scaled by m_disk/m_sphere =
        // rho pi r^2/(rho pi d^3/6) = 3/(2d) (per m) with the default mapping, and the drag as a
        // rate k V_s scale/m_disk = k/rho_p (conservative: k V_s/m_disk).
        const double vs = kPi * d * d * d / 6.0;
        const double scale = to_disk ? 1.5 / d : 1.0;
        const double rate_per_k = to_disk ? 1.0 / rho_p : vs / (rho_p * kPi * r * r);
        scales[k] = scale;
        // The fluid velocity at the disk (Fluid::velocity_at with the grid coordinates at hand).
        const double ux = bilinear_on_grid(U, nx + 1, ny, fi, fj - 0.5);
        const double uy = bilinear_on_grid(V, nx, ny + 1, fi - 0.5, fj);
        const double wx = ux - PVX[i], wy = uy - PVY[i], w = std::sqrt(wx * wx + wy * wy);
        wxs[k] = wx;
        wys[k] = wy;
        ws[k] = w;
        // Drag: F = k V_s (u - v) on the sphere, as a rate on the disk's velocity; the law is taken
        // at the slip times the cell's inertia weight (Darcy's limit in a drained cell).
        const double weight = weighted ? fluid_inertia_weight(regime, EPS[c]) : 1.0;
        weights[k] = weight;
        double kd = drag ? drag_force_coefficient(law, fp, EPS[c], d, weight * w) : 0.0;
        if (model_b) kd /= EPS[c];
        ext_k[i] = kd * rate_per_k;
        max_rate = std::max(max_rate, ext_k[i] * ext_if[i]);
        ext_ux[i] = ux;
        ext_uy[i] = uy;
        sums[c - off].v += vs;
      }
      // Pass 2: -V_s grad p with p = p_h + p' (buoyancy included); Model B: -V_s grad p_h.
      for (long k = 0; k < nb; ++k) {
        const long c = cell_of[k];
        if (c < 0) continue;
        const long i = b0 + k;
        double fx = 0.0, fy = 0.0;
        if (pressure && model_b) {
          const double rho_h = 1.0 / (inv_rho_top - g_over_K * std::max(0.0, y_top - PY[i]));
          const double d = 2 * PR[i];
          const double vsc = kPi * d * d * d / 6.0 * scales[k];
          fy = vsc * (rho_h * g);
        } else if (pressure) {
          // The face gradients the fluid's own momentum sees, interpolated linearly to the disk's
          // position in its cell (the central difference at the cell centre). A cell-centred
          // central difference alone is blind to an odd-even pressure mode, which the face-based
          // fluid then drives unopposed: measured on the shaken demo slope, bands of alternating
          // pressure of 1e8 Pa and disks at 40 m/s.
          const long ci = col_of[k], cj = row_of[k];
          const double* pr = P + c;
          const double pc = pr[0];
          const double pw = ci > 0 ? pr[-1] : (imp_left ? pc : p_left);
          const double pe = ci + 1 < nx ? pr[1] : (imp_right ? pc : p_right);
          const double ps = cj > 0 ? pr[-nx] : (imp_bottom ? pc : p_bottom);
          const double pn = cj + 1 < ny ? pr[nx] : (imp_top ? pc : p_top);
          const double sx = std::clamp((PX[i] - x0) * idx - static_cast<double>(ci), 0.0, 1.0);
          const double sy = std::clamp((PY[i] - y0) * idy - static_cast<double>(cj), 0.0, 1.0);
          const double gx = (1.0 - sx) * (pc - pw) * (ci > 0 ? idx : ihdx) + sx * (pe - pc) * (ci + 1 < nx ? idx : ihdx);
          double gy = (1.0 - sy) * (pc - ps) * (cj > 0 ? idy : ihdy) + sy * (pn - pc) * (cj + 1 < ny ? idy : ihdy);
          const double rho_h = 1.0 / (inv_rho_top - g_over_K * std::max(0.0, y_top - PY[i]));
          gy += -rho_h * g;
          const double d = 2 * PR[i];
          const double vsc = kPi * d * d * d / 6.0 * scales[k];
          fx = -vsc * gx;
          fy = -vsc * gy;
        }
        ext_fx[i] = fx;
        ext_fy[i] = fy;
      }
      // Pass 3: Magnus lift, and its reaction on the fluid.
      if (!magnus) continue;
      for (long k = 0; k < nb; ++k) {
        const long c = cell_of[k];
        if (c < 0) continue;
        const long i = b0 + k;
        const double d = 2 * PR[i];
        double fm_abs;
        Vec2 fm = magnus_force(mp, RHO[c], fp.viscosity, d, {-wxs[k], -wys[k]}, POM[i], ws[k], fm_abs);
        if (weights[k] < 1.0) {  // a drained or blended cell: the lift is an inertial force of the fluid
          fm.x *= weights[k];
          fm.y *= weights[k];
          fm_abs *= weights[k];
        }
        ext_fx[i] += fm.x * scales[k];
        ext_fy[i] += fm.y * scales[k];
        ForceSums& m = sums[c - off];
        m.mx += fm.x;  // sphere force: the fluid's reaction
        m.my += fm.y;
        // F_M/W with W = m_sphere N g (docs/physics.md 6); the division only for a new maximum.
        const double weight = PRHO[i] * (kPi * d * d * d / 6.0) * g;
        MRATIO[i] = fm_abs / weight;  // per disk, for the frames' F_M/W maps (seed Fig 10)
        if (fm_abs > max_ratio * weight) max_ratio = std::max(max_ratio, fm_abs / weight);
        above += fm_abs > 0.05 * weight;
        ++counted;
      }
    }
  };

  double max_ratio = 0.0, max_rate = 0.0;
  std::size_t above = 0, counted = 0;
#pragma omp parallel num_threads(sys.threads()) reduction(max : max_ratio, max_rate) reduction(+ : above, counted)
  {
#pragma omp for schedule(dynamic, 1)
    for (long chunk = 0; chunk < nchunks; ++chunk) {
      const long b = chunk * kChunk, e = std::min(nl, b + kChunk);
      // The band of rows of the disks' centres (the same expression as their cells).
      long lo = ny, hi = -1;
      for (long i = b; i < e; ++i) {
        const long j = floor_index((PY[i] - y0) * idy);
        lo = std::min(lo, j);
        hi = std::max(hi, j);
      }
      lo = std::max(lo, 0L);
      hi = std::min(hi, ny - 1);
      band_[2 * chunk] = lo;
      band_[2 * chunk + 1] = hi;
      std::vector<ForceSums>& buf = force_chunks_[static_cast<std::size_t>(chunk)];
      zero_rows(buf, lo, hi, nx);
      force_chunk(b, e, buf, lo, max_ratio, above, counted, max_rate);
    }  // (implied barrier: every chunk is in before the sums)
    // Reaction of the explicit forces (Magnus, both models): f = (1 - eps) sum F_i / sum V_i (the
    // drag part is in beta, the Model B Archimedes part in closed form in the fluid); with the
    // conservative mapping the disks' own forces over the cell volume, sum F_i / V_cell.
    const double cell_volume = dx * dy;
    std::vector<const ForceSums*> from(static_cast<std::size_t>(nchunks));
#pragma omp for schedule(dynamic, 8)
    for (long j = 0; j < ny; ++j) {
      const long nf = chunks_of_row(j, nchunks, band_, force_chunks_, nx, from);
      for (long ix = 0; ix < nx; ++ix) {
        const std::size_t c = static_cast<std::size_t>(j * nx + ix);
        double mxs = 0.0, mys = 0.0, sv = 0.0;
        for (long f = 0; f < nf; ++f) {
          mxs += from[f][ix].mx;
          mys += from[f][ix].my;
          sv += from[f][ix].v;
        }
        const double f = sv > 0 ? (conservative ? 1.0 / cell_volume : (1.0 - EPS[c]) / sv) : 0.0;
        s.fx_extra[c] = f * mxs;
        s.fy_extra[c] = f * mys;
      }
    }
  }
  report.magnus_max_ratio = max_ratio;
  report.max_drag_rate = max_rate;
  report.magnus_fraction_above_005 = counted ? static_cast<double>(above) / counted : 0.0;
}

}  // namespace mhslide
