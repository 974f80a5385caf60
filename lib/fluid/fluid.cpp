// (EIGEN_DONT_PARALLELIZE is set for the whole library in CMakeLists.txt: Eigen's OpenMP sparse
// products inside every CG iteration cost more in thread start-up and spinning than they save on
// grids of this size, measured with bench/fluid_bench.cpp.)
#include "fluid/fluid.hpp"

#include <algorithm>
#include <cmath>

#ifdef _OPENMP
#include <omp.h>
#endif

#include "core/error.hpp"
#include "fluid/pressure_solver.hpp"

namespace mhslide {

namespace {
constexpr double kReferencePressure = 101325.0;  // p_ref of the equation of state, Pa
}

void Fluid::initialize(const FluidParams& p, double gravity) {
  if (p.nx < 2 || p.ny < 2) throw InputError("the fluid grid needs at least 2 x 2 cells");
  if (!(p.width > 0 && p.height > 0)) throw InputError("the fluid domain needs a positive width and height");
  if (p.model == FluidModel::B)
    throw InputError("fluid model B is not implemented yet; use model A (PHYSICS.md section 5 default)");
  params = p;
  FluidState& s = state;
  s = FluidState{};
  s.nx = p.nx;
  s.ny = p.ny;
  s.x0 = p.x0;
  s.y0 = p.y0;
  s.dx = p.width / p.nx;
  s.dy = p.height / p.ny;
  s.gravity = gravity;
  const std::size_t nc = static_cast<std::size_t>(p.nx * p.ny);
  s.p.assign(nc, 0.0);
  s.eps.assign(nc, 1.0);
  s.eps_old.assign(nc, 1.0);
  s.beta.assign(nc, 0.0);
  s.vbar_x.assign(nc, 0.0);
  s.vbar_y.assign(nc, 0.0);
  s.fx_extra.assign(nc, 0.0);
  s.fy_extra.assign(nc, 0.0);
  s.rho.resize(nc);
  for (long j = 0; j < s.ny; ++j)
    for (long i = 0; i < s.nx; ++i) s.rho[s.cell(i, j)] = hydrostatic_density(s.cell_y(j));
  s.u.assign(static_cast<std::size_t>((p.nx + 1) * p.ny), 0.0);
  s.v.assign(static_cast<std::size_t>(p.nx * (p.ny + 1)), 0.0);
}

double Fluid::hydrostatic_density(double y) const {
  // rho = rho_ref exp((p - p_ref)/K) and dp/dz = rho g give 1/rho = 1/rho_top - g z / K.
  const double rho_top = params.properties.density * std::exp((params.surface_pressure - kReferencePressure) / params.bulk_modulus);
  const double z = std::max(0.0, params.y0 + params.height - y);
  return 1.0 / (1.0 / rho_top - state.gravity * z / params.bulk_modulus);
}

double Fluid::hydrostatic_pressure(double y) const {
  const double rho_top = params.properties.density * std::exp((params.surface_pressure - kReferencePressure) / params.bulk_modulus);
  return params.surface_pressure + params.bulk_modulus * std::log(hydrostatic_density(y) / rho_top);
}

long Fluid::cell_index_at(double x, double y) const {
  const auto& s = state;
  const long i = static_cast<long>(std::floor((x - s.x0) / s.dx)), j = static_cast<long>(std::floor((y - s.y0) / s.dy));
  if (i < 0 || j < 0 || i >= s.nx || j >= s.ny) return -1;
  return j * s.nx + i;
}

double Fluid::porosity_at(double x, double y) const {
  const long c = cell_index_at(x, y);
  return c < 0 ? 1.0 : state.eps[c];
}

void Fluid::velocity_at(double x, double y, double& ux, double& uy) const {
  const auto& s = state;
  // u on x-faces at (x0 + i dx, y0 + (j + 1/2) dy); v on y-faces at (x0 + (i + 1/2) dx, y0 + j dy).
  auto bilinear = [](const std::vector<double>& f, long ni, long nj, double fi, double fj) {
    fi = std::clamp(fi, 0.0, static_cast<double>(ni - 1));
    fj = std::clamp(fj, 0.0, static_cast<double>(nj - 1));
    const long i0 = std::min(static_cast<long>(fi), ni - 2 < 0 ? 0 : ni - 2), j0 = std::min(static_cast<long>(fj), nj - 2 < 0 ? 0 : nj - 2);
    const double a = fi - i0, b = fj - j0;
    auto at = [&](long i, long j) { return f[static_cast<std::size_t>(j * ni + i)]; };
    return (1 - a) * (1 - b) * at(i0, j0) + a * (1 - b) * at(i0 + 1, j0) + (1 - a) * b * at(i0, j0 + 1) + a * b * at(i0 + 1, j0 + 1);
  };
  ux = bilinear(s.u, s.nx + 1, s.ny, (x - s.x0) / s.dx, (y - s.y0) / s.dy - 0.5);
  uy = bilinear(s.v, s.nx, s.ny + 1, (x - s.x0) / s.dx - 0.5, (y - s.y0) / s.dy);
}

void Fluid::excess_pressure_gradient_at(double x, double y, double& gx, double& gy) const {
  const auto& s = state;
  gx = gy = 0.0;
  const long c = cell_index_at(x, y);
  if (c < 0) return;
  const long i = c % s.nx, j = c / s.nx;
  const double pc = s.p[c];
  auto pv = [&](long ii, long jj) -> double {  // boundary value outside the grid
    if (ii < 0 || ii >= s.nx || jj >= s.ny) return 0.0;
    if (jj < 0) return params.bottom_excess_pressure;
    return s.p[s.cell(ii, jj)];
  };
  const double hxl = i > 0 ? s.dx : 0.5 * s.dx, hxr = i + 1 < s.nx ? s.dx : 0.5 * s.dx;
  const double hyl = j > 0 ? s.dy : 0.5 * s.dy, hyr = j + 1 < s.ny ? s.dy : 0.5 * s.dy;
  gx = 0.5 * ((pv(i + 1, j) - pc) / hxr + (pc - pv(i - 1, j)) / hxl);
  gy = 0.5 * ((pv(i, j + 1) - pc) / hyr + (pc - pv(i, j - 1)) / hyl);
}

double Fluid::total_mass() const {
  double m = 0;
  for (std::size_t c = 0; c < state.rho.size(); ++c) m += state.eps[c] * state.rho[c];
  return m * state.dx * state.dy;
}

double Fluid::max_speed() const {
  double m = 0;
  for (double a : state.u) m = std::max(m, std::fabs(a));
  for (double a : state.v) m = std::max(m, std::fabs(a));
  return m;
}

std::vector<double> Fluid::cell_velocity() const {
  const auto& s = state;
  std::vector<double> out(static_cast<std::size_t>(2 * s.nx * s.ny));
  for (long j = 0; j < s.ny; ++j)
    for (long i = 0; i < s.nx; ++i) {
      out[2 * s.cell(i, j)] = 0.5 * (s.u[s.uface(i, j)] + s.u[s.uface(i + 1, j)]);
      out[2 * s.cell(i, j) + 1] = 0.5 * (s.v[s.vface(i, j)] + s.v[s.vface(i, j + 1)]);
    }
  return out;
}

double Fluid::advective_time_step_limit(double cfl) const {
  const double m = max_speed();
  return m > 0 ? cfl * std::min(state.dx, state.dy) / m : 1e300;
}

void Fluid::step(double dt) {
  FluidState& s = state;
  const long nx = s.nx, ny = s.ny;
  const double dx = s.dx, dy = s.dy, mu = params.properties.viscosity, g = s.gravity, K = params.bulk_modulus;
  const std::size_t nc = static_cast<std::size_t>(nx * ny);
  // Threads: the fluid's own count, fewer on small grids (a parallel region costs more than a
  // small grid's loop; measured on the tests' 91-cell grid).
  int nt = params.threads > 0 ? static_cast<int>(params.threads) : 1;
#ifdef _OPENMP
  if (params.threads <= 0) nt = omp_get_max_threads();
#endif
  nt = static_cast<int>(std::max<long>(1, std::min<long>(nt, static_cast<long>(nc) / std::max<long>(1, params.min_cells_per_thread))));
  system_.threads = nt;
  // The hydrostatic profile per row (it depends on y only).
  auto& w = work_;  // work arrays kept between steps (no allocation or page faults per step)
  std::vector<double>& rho_h = w.rho_h; rho_h.resize(ny);
  std::vector<double>& p_h = w.p_h; p_h.resize(ny);
  for (long j = 0; j < ny; ++j) { rho_h[j] = hydrostatic_density(s.cell_y(j)); p_h[j] = hydrostatic_pressure(s.cell_y(j)); }
  // Density departure from the hydrostatic profile, per cell (exactly 0 at rest).
  std::vector<double>& drho = w.drho; drho.resize(nc);
#pragma omp parallel for num_threads(nt) schedule(static)
  for (long j = 0; j < ny; ++j)
    for (long i = 0; i < nx; ++i) drho[s.cell(i, j)] = s.rho[s.cell(i, j)] - rho_h[j];
  auto cellv = [&](const std::vector<double>& f, long i, long j) { return f[s.cell(std::clamp(i, 0L, nx - 1), std::clamp(j, 0L, ny - 1))]; };
  // Face averages of cell fields (boundary faces take the inner cell).
  auto xface_avg = [&](const std::vector<double>& f, long i, long j) { return 0.5 * (cellv(f, i - 1, j) + cellv(f, i, j)); };
  auto yface_avg = [&](const std::vector<double>& f, long i, long j) { return 0.5 * (cellv(f, i, j - 1) + cellv(f, i, j)); };
  auto pval = [&](long i, long j) -> double {
    if (i < 0 || i >= nx || j >= ny) return 0.0;
    if (j < 0) return params.bottom_excess_pressure;
    return s.p[s.cell(i, j)];
  };
  // Face values of the cell fields, once per step (boundary faces take the inner cell).
  const std::size_t nux = static_cast<std::size_t>((nx + 1) * ny), nvy = static_cast<std::size_t>(nx * (ny + 1));
  for (auto* v : {&w.ex, &w.rx, &w.bx, &w.vbx, &w.fxx, &w.us, &w.Du}) v->resize(nux);
  for (auto* v : {&w.ey, &w.ry, &w.by, &w.vby, &w.fyy, &w.dry, &w.vs, &w.Dv}) v->resize(nvy);
  auto &ex = w.ex, &rx = w.rx, &bx = w.bx, &vbx = w.vbx, &fxx = w.fxx;
  auto &ey = w.ey, &ry = w.ry, &by = w.by, &vby = w.vby, &fyy = w.fyy, &dry = w.dry;
#pragma omp parallel for num_threads(nt) schedule(static)
  for (long j = 0; j < ny; ++j)
    for (long i = 0; i <= nx; ++i) {
      const std::size_t f = s.uface(i, j);
      ex[f] = xface_avg(s.eps, i, j); rx[f] = xface_avg(s.rho, i, j); bx[f] = xface_avg(s.beta, i, j);
      vbx[f] = xface_avg(s.vbar_x, i, j); fxx[f] = xface_avg(s.fx_extra, i, j);
    }
#pragma omp parallel for num_threads(nt) schedule(static)
  for (long j = 0; j <= ny; ++j)
    for (long i = 0; i < nx; ++i) {
      const std::size_t f = s.vface(i, j);
      ey[f] = yface_avg(s.eps, i, j); ry[f] = yface_avg(s.rho, i, j); by[f] = yface_avg(s.beta, i, j);
      vby[f] = yface_avg(s.vbar_y, i, j); fyy[f] = yface_avg(s.fy_extra, i, j); dry[f] = yface_avg(drho, i, j);
    }
  w.u0 = s.u;
  w.v0 = s.v;
  const std::vector<double>& u0 = w.u0;
  const std::vector<double>& v0 = w.v0;
  auto U = [&](long i, long j) { return u0[s.uface(std::clamp(i, 0L, nx), std::clamp(j, 0L, ny - 1))]; };
  auto V = [&](long i, long j) { return v0[s.vface(std::clamp(i, 0L, nx - 1), std::clamp(j, 0L, ny))]; };

  // 1-2. Predictor and 3. implicit drag on x-faces.
  auto &us = w.us, &vs = w.vs, &Du = w.Du, &Dv = w.Dv;
#pragma omp parallel for num_threads(nt) schedule(static)
  for (long j = 0; j < ny; ++j)
    for (long i = 0; i <= nx; ++i) {
      const std::size_t fi = s.uface(i, j);
      const double e = ex[fi], r = rx[fi], b = bx[fi];
      const double uc = u0[fi];
      double acc = 0.0;
      if (i > 0 && i < nx) {
        const double va = 0.25 * (V(i - 1, j) + V(i, j) + V(i - 1, j + 1) + V(i, j + 1));
        const double dudx = uc > 0 ? (uc - U(i - 1, j)) / dx : (U(i + 1, j) - uc) / dx;
        const double dudy = va > 0 ? (uc - U(i, j - 1)) / dy : (U(i, j + 1) - uc) / dy;
        const double lap = (U(i + 1, j) - 2 * uc + U(i - 1, j)) / (dx * dx) + (U(i, j + 1) - 2 * uc + U(i, j - 1)) / (dy * dy);
        const double gradp = (pval(i, j) - pval(i - 1, j)) / dx;
        acc = (-e * r * (uc * dudx + va * dudy) + e * mu * lap - e * gradp - fxx[fi]) / (e * r);
      } else {
        // Open boundary face: pressure force from the boundary value half a cell away.
        const long ic = i == 0 ? 0 : nx - 1;
        const double gradp = i == 0 ? (pval(0, j) - 0.0) / (0.5 * dx) : (0.0 - pval(nx - 1, j)) / (0.5 * dx);
        acc = (-e * gradp - cellv(s.fx_extra, ic, j)) / (e * r);
      }
      const double ustar = uc + dt * acc;
      us[fi] = (e * r * ustar + dt * b * vbx[fi]) / (e * r + dt * b);
      Du[fi] = dt * e / (e * r + dt * b);
    }
  // y-faces, with the buoyancy of the density departure.
#pragma omp parallel for num_threads(nt) schedule(static)
  for (long j = 0; j <= ny; ++j)
    for (long i = 0; i < nx; ++i) {
      const std::size_t fj = s.vface(i, j);
      const double e = ey[fj], r = ry[fj], b = by[fj];
      const double vc = v0[fj];
      double acc = 0.0;
      if (j > 0 && j < ny) {
        const double ua = 0.25 * (U(i, j - 1) + U(i + 1, j - 1) + U(i, j) + U(i + 1, j));
        const double dvdx = ua > 0 ? (vc - V(i - 1, j)) / dx : (V(i + 1, j) - vc) / dx;
        const double dvdy = vc > 0 ? (vc - V(i, j - 1)) / dy : (V(i, j + 1) - vc) / dy;
        const double lap = (V(i + 1, j) - 2 * vc + V(i - 1, j)) / (dx * dx) + (V(i, j + 1) - 2 * vc + V(i, j - 1)) / (dy * dy);
        const double gradp = (pval(i, j) - pval(i, j - 1)) / dy;
        const double body = -e * dry[fj] * g;
        acc = (-e * r * (ua * dvdx + vc * dvdy) + e * mu * lap - e * gradp + body - fyy[fj]) / (e * r);
      } else {
        const long jc = j == 0 ? 0 : ny - 1;
        const double gradp = j == 0 ? (pval(i, 0) - params.bottom_excess_pressure) / (0.5 * dy) : (0.0 - pval(i, ny - 1)) / (0.5 * dy);
        acc = (-e * gradp - e * drho[s.cell(i, jc)] * g - cellv(s.fy_extra, i, jc)) / (e * r);
      }
      const double vstar = vc + dt * acc;
      vs[fj] = (e * r * vstar + dt * b * vby[fj]) / (e * r + dt * b);
      Dv[fj] = dt * e / (e * r + dt * b);
    }

  // 4. Pressure-Helmholtz correction: SPD system for the increment q (0 on every boundary), solved
  // matrix-free on the five-point stencil (fluid/pressure_solver.hpp).
  system_.resize(nx, ny);
  std::vector<double>& rhs = w.rhs;
  rhs.resize(nc);
#pragma omp parallel for num_threads(nt) schedule(static)
  for (long j = 0; j < ny; ++j)
    for (long i = 0; i < nx; ++i) {
      const std::size_t c = s.cell(i, j);
      const double csq = K / s.rho[c];
      const std::size_t fw = s.uface(i, j), fe = s.uface(i + 1, j), fs = s.vface(i, j), fn = s.vface(i, j + 1);
      const double ew = ex[fw] * rx[fw], ee = ex[fe] * rx[fe], es = ey[fs] * ry[fs], en = ey[fn] * ry[fn];
      const double div = (ee * us[fe] - ew * us[fw]) / dx + (en * vs[fn] - es * vs[fs]) / dy;
      // Neighbour coefficients; a boundary neighbour is the Dirichlet value half a cell away.
      const double as = es * Dv[s.vface(i, j)] / (dy * (j > 0 ? dy : 0.5 * dy));
      const double aw = ew * Du[s.uface(i, j)] / (dx * (i > 0 ? dx : 0.5 * dx));
      const double ae = ee * Du[s.uface(i + 1, j)] / (dx * (i + 1 < nx ? dx : 0.5 * dx));
      const double an = en * Dv[s.vface(i, j + 1)] / (dy * (j + 1 < ny ? dy : 0.5 * dy));
      system_.diag[c] = s.eps[c] / (csq * dt) + as + aw + ae + an;
      system_.south[c] = j > 0 ? as : 0.0;
      system_.west[c] = i > 0 ? aw : 0.0;
      system_.east[c] = i + 1 < nx ? ae : 0.0;
      system_.north[c] = j + 1 < ny ? an : 0.0;
      rhs[c] = -((s.eps[c] - s.eps_old[c]) * s.rho[c] / dt + div);
    }
  std::vector<double>& q = w.q;
  const SolveResult sol = solve_five_point_cg(system_, rhs, q, params.solver_tolerance, params.solver_max_iterations);
  s.last_iterations = sol.iterations;
  if (!sol.converged && sol.relative_residual > 1e-6)
    throw RunError("the fluid's pressure equation did not converge (relative residual " +
                   std::to_string(sol.relative_residual) + "): lower the fluid step or check the porosity field");
  for (double v : q)
    if (!std::isfinite(v)) throw RunError("the fluid's pressure correction is not finite: the coupled run is unstable");

  // 5. Update velocities, pressure, density; mass balance.
  const double mass0 = total_mass();
  auto qv = [&](long i, long j) -> double { return (i < 0 || j < 0 || i >= nx || j >= ny) ? 0.0 : q[s.cell(i, j)]; };
  for (long j = 0; j < ny; ++j)
    for (long i = 0; i <= nx; ++i) {
      const double h = (i == 0 || i == nx) ? 0.5 * dx : dx;
      s.u[s.uface(i, j)] = us[s.uface(i, j)] - Du[s.uface(i, j)] * (qv(i, j) - qv(i - 1, j)) / h;
    }
  for (long j = 0; j <= ny; ++j)
    for (long i = 0; i < nx; ++i) {
      const double h = (j == 0 || j == ny) ? 0.5 * dy : dy;
      s.v[s.vface(i, j)] = vs[s.vface(i, j)] - Dv[s.vface(i, j)] * (qv(i, j) - qv(i, j - 1)) / h;
    }
  // Net inflow through the boundary with the same face densities as the pressure equation.
  double inflow = 0.0;
  for (long j = 0; j < ny; ++j) {
    inflow += xface_avg(s.eps, 0, j) * xface_avg(s.rho, 0, j) * s.u[s.uface(0, j)] * dy;
    inflow -= xface_avg(s.eps, nx, j) * xface_avg(s.rho, nx, j) * s.u[s.uface(nx, j)] * dy;
  }
  for (long i = 0; i < nx; ++i) {
    inflow += yface_avg(s.eps, i, 0) * yface_avg(s.rho, i, 0) * s.v[s.vface(i, 0)] * dx;
    inflow -= yface_avg(s.eps, i, ny) * yface_avg(s.rho, i, ny) * s.v[s.vface(i, ny)] * dx;
  }
  // The linearised density of the pressure equation (rho* + q/c^2) keeps the mass balance exact;
  // the equation of state is then applied, whose difference is second order in q/K.
  double mass_lin = 0.0;
  for (std::size_t c = 0; c < nc; ++c) mass_lin += s.eps[c] * (s.rho[c] + q[c] * s.rho[c] / K);
  mass_lin *= dx * dy;
  double mass_old = 0.0;
  for (std::size_t c = 0; c < nc; ++c) mass_old += s.eps_old[c] * s.rho[c];
  mass_old *= dx * dy;
  (void)mass0;
  s.last_mass_residual = std::fabs(mass_lin - mass_old - dt * inflow) / std::max(mass_old, 1e-300);
#pragma omp parallel for num_threads(nt) schedule(static)
  for (long j = 0; j < ny; ++j)
    for (long i = 0; i < nx; ++i) {
      const std::size_t c = s.cell(i, j);
      s.p[c] += q[c];
      s.rho[c] = params.properties.density * std::exp((p_h[j] + s.p[c] - kReferencePressure) / K);
    }
  s.eps_old = s.eps;
  s.time += dt;
  ++s.steps;
}

}  // namespace mhslide
