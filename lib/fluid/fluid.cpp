// (EIGEN_DONT_PARALLELIZE is set for the whole library in CMakeLists.txt: Eigen's OpenMP sparse
// products inside every CG iteration cost more in thread start-up and spinning than they save on
// grids of this size, measured with bench/fluid_bench.cpp.)
#include "fluid/fluid.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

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
  s.inertia_weight.assign(nc, 1.0);
  s.rho.resize(nc);
  for (long j = 0; j < s.ny; ++j)
    for (long i = 0; i < s.nx; ++i) s.rho[s.cell(i, j)] = hydrostatic_density(s.cell_y(j));
  s.u.assign(static_cast<std::size_t>((p.nx + 1) * p.ny), 0.0);
  s.v.assign(static_cast<std::size_t>(p.nx * (p.ny + 1)), 0.0);
}

double Fluid::hydrostatic_top_density() const {
  return params.properties.density * std::exp((params.surface_pressure - kReferencePressure) / params.bulk_modulus);
}

double Fluid::hydrostatic_pressure(double y) const {
  const double rho_top = hydrostatic_top_density();
  return sea_water::pressure_of_density(params.surface_pressure, rho_top, hydrostatic_density_from_top(rho_top, y), params.bulk_modulus);
}

double Fluid::porosity_at(double x, double y) const {
  const long c = cell_index_at(x, y);
  return c < 0 ? 1.0 : state.eps[c];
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

double Fluid::excess_pressure_bound(double solid_density) const {
  if (params.max_excess_pressure > 0) return params.max_excess_pressure;
  return 2.0 * solid_density * state.gravity * params.height;
}

void Fluid::check_physical_bounds() const {
  const auto& s = state;
  // Without gravity the default bound (the overburden) is 0: then only a NaN or an infinity stops.
  double bound = excess_pressure_bound();
  if (!(bound > 0)) bound = std::numeric_limits<double>::max();
  double worst = 0.0;
  std::size_t at = 0;
  for (std::size_t c = 0; c < s.p.size(); ++c) {
    const double a = std::fabs(s.p[c]);
    if (!(a <= worst)) { worst = a; at = c; }  // also takes a NaN
  }
  char buf[400];
  if (!(worst <= bound)) {
    std::snprintf(buf, sizeof buf,
                  "the fluid left its physical bounds at t = %.6g s: excess pressure %.3g Pa in cell (%ld, %ld) exceeds "
                  "max_excess_pressure %.3g Pa (the coupled run is unstable); lower coupling_interval or max_fluid_step, "
                  "or check the fluid regime and viscosity",
                  s.time, s.p[at], static_cast<long>(at % s.nx), static_cast<long>(at / s.nx), bound);
    throw RunError(buf);
  }
  const double v = max_speed();
  if (!(v <= params.max_fluid_speed)) {
    std::snprintf(buf, sizeof buf,
                  "the fluid left its physical bounds at t = %.6g s: fluid speed %.3g m/s exceeds max_fluid_speed %.3g m/s "
                  "(the coupled run is unstable); lower coupling_interval or max_fluid_step",
                  s.time, v, params.max_fluid_speed);
    throw RunError(buf);
  }
}

double Fluid::advective_time_step_limit(double cfl) const {
  const double m = max_speed();
  return m > 0 ? cfl * std::min(state.dx, state.dy) / m : 1e300;
}

// How the step is organised (docs/fluid.md, "Cost"): two parallel regions around the pressure
// solve, each thread owning the rows [ny t/T, ny (t+1)/T) of cells, x-faces and y-faces (the last
// thread also the top y-face row). The first region runs the predictor, the implicit drag and the
// assembly of the pressure equation row by row (the y-faces of row j + 1 before the cells of row
// j; a thread computes its upper neighbour's first y-face row once more into a buffer of its own,
// with the same bits, instead of waiting for it). Face averages are formed where they are used.
// The second region updates u, v, p' and rho and gathers the mass balance's sums per row (added in
// row order: the same bits whatever the thread count). Divisions by the grid's constants are
// multiplications by their reciprocals, and the predictor and the implicit drag share one
// division per face: the same formulas, to round-off.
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
  const std::size_t nux = static_cast<std::size_t>((nx + 1) * ny), nvy = static_cast<std::size_t>(nx * (ny + 1));
  for (auto* v : {&w.rx, &w.us, &w.Du}) v->resize(nux);   // rx: eps rho on the x-faces
  for (auto* v : {&w.ry, &w.vs, &w.Dv}) v->resize(nvy);   // ry: eps rho on the y-faces
  if (system_.nx != nx || system_.ny != ny || system_.diag.size() != nc) system_.resize(nx, ny);
  std::vector<double>& rhs = w.rhs;
  rhs.resize(nc);
  // The boundary values of p' (impervious sides take no flow: their faces get D = 0 below).
  const double p_left = boundary_pressure(kLeft), p_right = boundary_pressure(kRight);
  const double p_bottom = boundary_pressure(kBottom), p_top = boundary_pressure(kTop);
  const bool imp_left = impervious(kLeft), imp_right = impervious(kRight);
  const bool imp_bottom = impervious(kBottom), imp_top = impervious(kTop);
  // The weight of the dynamic form per cell (fluid_regime.hpp): 1 everywhere in the dynamic regime.
  if (s.inertia_weight.size() != nc) s.inertia_weight.assign(nc, 1.0);
  for (std::size_t c = 0; c < nc; ++c) s.inertia_weight[c] = fluid_inertia_weight(params.regime, s.eps[c]);
  const double* WGT = s.inertia_weight.data();
  const double* P = s.p.data();
  const double* EPS = s.eps.data();
  const double* RHO = s.rho.data();
  const double* BETA = s.beta.data();
  const double* VBX = s.vbar_x.data();
  const double* VBY = s.vbar_y.data();
  const double* FX = s.fx_extra.data();
  const double* FY = s.fy_extra.data();
  const double* U0 = s.u.data();  // u^n, v^n: the state is only overwritten after the solve
  const double* V0 = s.v.data();
  const long nu = nx + 1;  // x-faces per row
  // Reciprocals of the grid's constant denominators (a multiplication costs a fraction of a division).
  const double idx = 1.0 / dx, idy = 1.0 / dy, idx2 = 1.0 / (dx * dx), idy2 = 1.0 / (dy * dy);
  const double ihdx = 1.0 / (0.5 * dx), ihdy = 1.0 / (0.5 * dy);
  const double idt = 1.0 / dt, iKdt = 1.0 / (K * dt);
  // Model A: -eps grad p' on the faces, u^{n+1} = u** - D grad q with D = dt eps/(eps rho + dt beta).
  // Model B (docs/fluid.md, "Model B"): -grad p' and D = dt/(eps rho + dt beta); beta is then the
  // Model B coefficient the coupling hands over (the Model A drag over eps). The hydrostatic part
  // -(1 - eps) grad p_h of -grad p is balanced by the reaction of the disks' Archimedes force in
  // closed form: neither is computed, so the body force is -eps (rho - rho_h) g in both models.
  const bool model_b = params.model == FluidModel::B;

  // 1-2. Predictor and 3. implicit drag on the x-faces of row j (u on face (i, j) at x0 + i dx).
  auto xface_row = [&](long j) {
    const double* pr = P + j * nx;
    const double* er = EPS + j * nx;
    const double* rr = RHO + j * nx;
    const double* br = BETA + j * nx;
    const double* vr = VBX + j * nx;
    const double* fr = FX + j * nx;
    const double* wr = WGT + j * nx;
    const double* u = U0 + j * nu;
    const double* us_ = j > 0 ? U0 + (j - 1) * nu : u;        // row j - 1 (clamped)
    const double* un_ = j + 1 < ny ? U0 + (j + 1) * nu : u;   // row j + 1 (clamped)
    const double* vlo = V0 + j * nx;                          // y-faces below and above the row
    const double* vhi = V0 + (j + 1) * nx;
    double* rx = w.rx.data() + j * nu;
    double* us = w.us.data() + j * nu;
    double* Du = w.Du.data() + j * nu;
    for (long i = 0; i <= nx; ++i) {
      const long il = i > 0 ? i - 1 : 0, ir = i < nx ? i : nx - 1;  // the cells either side (clamped)
      const double e = 0.5 * (er[il] + er[ir]), r = 0.5 * (rr[il] + rr[ir]), b = 0.5 * (br[il] + br[ir]);
      const double vb = 0.5 * (vr[il] + vr[ir]);
      const double uc = u[i];
      const double er = e * r;
      // The drained form drops the fluid's inertia, advection and viscosity (weight wf = 0): the
      // drag then balances the pressure gradient (Darcy) and u** = vbar + force/beta.
      const double wf = 0.5 * (wr[il] + wr[ir]);
      double erw = wf * er;
      if (erw + dt * b <= 1e-12 * er) erw = er;  // no drag to balance: the inertia stays
      double force;  // eps rho du/dt of the predictor (N/m^3): advection, viscosity, pressure, Magnus
      if ((i == 0 && imp_left) || (i == nx && imp_right)) {
        rx[i] = er;  // an impervious side: no flow, and no pressure coupling (D = 0)
        us[i] = 0.0;
        Du[i] = 0.0;
        continue;
      }
      if (i > 0 && i < nx) {
        const double fxx = 0.5 * (fr[il] + fr[ir]);
        const double va = 0.25 * (vlo[i - 1] + vlo[i] + vhi[i - 1] + vhi[i]);
        const double dudx = uc > 0 ? (uc - u[i - 1]) * idx : (u[i + 1] - uc) * idx;
        const double dudy = va > 0 ? (uc - us_[i]) * idy : (un_[i] - uc) * idy;
        const double lap = (u[i + 1] - 2 * uc + u[i - 1]) * idx2 + (un_[i] - 2 * uc + us_[i]) * idy2;
        const double gradp = (pr[i] - pr[i - 1]) * idx;
        const double pg = model_b ? gradp : e * gradp;
        force = wf * (-er * (uc * dudx + va * dudy) + e * mu * lap) - pg - fxx;
      } else {
        // Open boundary face: pressure force from the boundary value half a cell away.
        const double gradp = i == 0 ? (pr[0] - p_left) * ihdx : (p_right - pr[nx - 1]) * ihdx;
        const double pg = model_b ? gradp : e * gradp;
        force = -pg - fr[i == 0 ? 0 : nx - 1];
      }
      // u* = u + dt force/(eps rho), then the implicit drag u** = (eps rho u* + dt beta vbar)/(eps rho + dt beta),
      // with w eps rho for eps rho (the drained form: u** = vbar + force/beta).
      const double inv = 1.0 / (erw + dt * b);
      rx[i] = er;
      us[i] = (erw * uc + dt * (force + b * vb)) * inv;
      Du[i] = model_b ? dt * inv : dt * e * inv;
    }
  };
  // The y-faces of row j (v on face (i, j) at y0 + j dy), with the buoyancy of the density
  // departure rho - rho_h; into ry/vs/Dv at row j, or into the given buffers.
  auto yface_row = [&](long j, double* ry, double* vs, double* Dv) {
    const long jl = j > 0 ? j - 1 : 0, jr = j < ny ? j : ny - 1;  // the cells below and above (clamped)
    const double* el = EPS + jl * nx; const double* eh = EPS + jr * nx;
    const double* rl = RHO + jl * nx; const double* rh = RHO + jr * nx;
    const double* bl = BETA + jl * nx; const double* bh = BETA + jr * nx;
    const double* vl = VBY + jl * nx; const double* vh = VBY + jr * nx;
    const double* fl = FY + jl * nx; const double* fh = FY + jr * nx;
    const double* pl = P + jl * nx; const double* ph = P + jr * nx;
    const double* wl = WGT + jl * nx; const double* wh = WGT + jr * nx;
    const double rhl = rho_h[jl], rhh = rho_h[jr];
    const double* v = V0 + j * nx;
    const double* vsouth = j > 0 ? V0 + (j - 1) * nx : v;
    const double* vnorth = j < ny ? V0 + (j + 1) * nx : v;
    const double* ulo = U0 + jl * nu;  // x-faces of the cell rows below and above
    const double* uhi = U0 + jr * nu;
    const bool interior = j > 0 && j < ny;
    if ((j == 0 && imp_bottom) || (j == ny && imp_top)) {  // an impervious side: no flow, D = 0
      for (long i = 0; i < nx; ++i) {
        ry[i] = 0.5 * (el[i] + eh[i]) * 0.5 * (rl[i] + rh[i]);
        vs[i] = 0.0;
        Dv[i] = 0.0;
      }
      return;
    }
    for (long i = 0; i < nx; ++i) {
      const long iw = i > 0 ? i - 1 : 0, ie = i + 1 < nx ? i + 1 : nx - 1;  // clamped neighbours
      const double e = 0.5 * (el[i] + eh[i]), r = 0.5 * (rl[i] + rh[i]), b = 0.5 * (bl[i] + bh[i]);
      const double vb = 0.5 * (vl[i] + vh[i]);
      const double vc = v[i];
      const double er = e * r;
      const double wf = 0.5 * (wl[i] + wh[i]);  // the drained form's weight, as on the x-faces
      double erw = wf * er;
      if (erw + dt * b <= 1e-12 * er) erw = er;
      double force;
      if (interior) {
        const double fyy = 0.5 * (fl[i] + fh[i]);
        const double dry = 0.5 * ((rl[i] - rhl) + (rh[i] - rhh));
        const double ua = 0.25 * (ulo[i] + ulo[i + 1] + uhi[i] + uhi[i + 1]);
        const double dvdx = ua > 0 ? (vc - v[iw]) * idx : (v[ie] - vc) * idx;
        const double dvdy = vc > 0 ? (vc - vsouth[i]) * idy : (vnorth[i] - vc) * idy;
        const double lap = (v[ie] - 2 * vc + v[iw]) * idx2 + (vnorth[i] - 2 * vc + vsouth[i]) * idy2;
        const double gradp = (ph[i] - pl[i]) * idy;
        const double pg = model_b ? gradp : e * gradp;
        const double body = -e * dry * g;
        force = wf * (-er * (ua * dvdx + vc * dvdy) + e * mu * lap) - pg + body - fyy;
      } else {
        const double gradp = j == 0 ? (ph[i] - p_bottom) * ihdy : (p_top - pl[i]) * ihdy;
        const double pg = model_b ? gradp : e * gradp;
        const double drc = j == 0 ? rh[i] - rhh : rl[i] - rhl;
        force = -pg - e * drc * g - (j == 0 ? fh[i] : fl[i]);
      }
      const double inv = 1.0 / (erw + dt * b);
      ry[i] = er;
      vs[i] = (erw * vc + dt * (force + b * vb)) * inv;
      Dv[i] = model_b ? dt * inv : dt * e * inv;
    }
  };
  // 4. The pressure-Helmholtz equation of row j: the SPD system for the increment q (0 on every
  // boundary), with a boundary neighbour the Dirichlet value half a cell away. The y-faces of the
  // row's top are read from (ry_n, vs_n, Dv_n).
  auto assemble_row = [&](long j, const double* ry_n, const double* vs_n, const double* Dv_n) {
    const double* rx = w.rx.data() + j * nu;
    const double* us = w.us.data() + j * nu;
    const double* Du = w.Du.data() + j * nu;
    const double* ry_s = w.ry.data() + j * nx;
    const double* vs_s = w.vs.data() + j * nx;
    const double* Dv_s = w.Dv.data() + j * nx;
    // 1/(h h_nb): h_nb = h inside, h/2 to a boundary value.
    const double ias = 1.0 / (dy * (j > 0 ? dy : 0.5 * dy)), ian = 1.0 / (dy * (j + 1 < ny ? dy : 0.5 * dy));
    const double iax = 1.0 / (dx * dx), iax_edge = 1.0 / (dx * (0.5 * dx));
    double* __restrict diag = system_.diag.data() + j * nx;
    double* __restrict east = system_.east.data() + j * nx;
    double* __restrict north = system_.north.data() + j * nx;
    for (long i = 0; i < nx; ++i) {
      const std::size_t c = static_cast<std::size_t>(j * nx + i);
      const double ew = rx[i], ee = rx[i + 1], es = ry_s[i], en = ry_n[i];
      const double div = (ee * us[i + 1] - ew * us[i]) * idx + (en * vs_n[i] - es * vs_s[i]) * idy;
      const double as = es * Dv_s[i] * ias;
      const double aw = ew * Du[i] * (i > 0 ? iax : iax_edge);
      const double ae = ee * Du[i + 1] * (i + 1 < nx ? iax : iax_edge);
      const double an = en * Dv_n[i] * ian;
      // eps/(c^2 dt) with c^2 = K/rho.
      diag[i] = EPS[c] * RHO[c] * iKdt + as + aw + ae + an;
      // The solver reads a_e and a_n; a_w(c) = a_e(c - 1) and a_s(c) = a_n(c - nx) are the same
      // numbers (the same face, the same expression).
      east[i] = i + 1 < nx ? ae : 0.0;
      north[i] = j + 1 < ny ? an : 0.0;
      rhs[c] = -((EPS[c] - s.eps_old[c]) * RHO[c] * idt + div);
    }
  };
#pragma omp parallel num_threads(nt)
  {
#ifdef _OPENMP
    const int t = omp_get_thread_num(), T = omp_get_num_threads();
#else
    const int t = 0, T = 1;
#endif
    const long j0 = ny * t / T, j1 = ny * (t + 1) / T;
    std::vector<double> ry_b(static_cast<std::size_t>(nx)), vs_b(static_cast<std::size_t>(nx)), Dv_b(static_cast<std::size_t>(nx));
    if (j0 < j1) yface_row(j0, w.ry.data() + j0 * nx, w.vs.data() + j0 * nx, w.Dv.data() + j0 * nx);
    for (long j = j0; j < j1; ++j) {
      // The y-faces above row j: own, or the first row of the next thread (computed again here).
      const long jn = j + 1;
      double *ry_n, *vs_n, *Dv_n;
      if (jn < j1 || jn == ny) {
        ry_n = w.ry.data() + jn * nx; vs_n = w.vs.data() + jn * nx; Dv_n = w.Dv.data() + jn * nx;
      } else {
        ry_n = ry_b.data(); vs_n = vs_b.data(); Dv_n = Dv_b.data();
      }
      yface_row(jn, ry_n, vs_n, Dv_n);
      xface_row(j);
      assemble_row(j, ry_n, vs_n, Dv_n);
    }
  }

  // 4. Solve (fluid/pressure_solver.hpp).
  std::vector<double>& q = w.q;
  const SolveResult sol = solve_five_point_cg(system_, rhs, q, params.solver_tolerance, params.solver_max_iterations);
  s.last_iterations = sol.iterations;
  if (!sol.converged && sol.relative_residual > 1e-6)
    throw RunError("the fluid's pressure equation did not converge (relative residual " +
                   std::to_string(sol.relative_residual) + "): lower the fluid step or check the porosity field");
  for (double v : q)
    if (!std::isfinite(v)) throw RunError("the fluid's pressure correction is not finite: the coupled run is unstable");

  // 5. Update velocities, pressure, density; mass balance.
  // Per row: the boundary fluxes (left, right) and per column (bottom, top), summed afterwards in
  // the order of the serial loop; the mass sums per thread.
  w.flux_x.resize(2 * static_cast<std::size_t>(ny));
  w.flux_y.resize(2 * static_cast<std::size_t>(nx));
  w.mass_rows.resize(2 * static_cast<std::size_t>(ny));
  double* mass_rows = w.mass_rows.data();
  const double iK = 1.0 / K;
  const double* Q = q.data();
  const double* us = w.us.data();
  const double* Du = w.Du.data();
  const double* vsf = w.vs.data();
  const double* Dv = w.Dv.data();
  double* su = s.u.data();
  double* sv = s.v.data();
  double* sp = s.p.data();
  double* srho = s.rho.data();
  double* seps_old = s.eps_old.data();
  const double rho_ref = params.properties.density;
#pragma omp parallel num_threads(nt)
  {
#ifdef _OPENMP
    const int t = omp_get_thread_num(), T = omp_get_num_threads();
#else
    const int t = 0, T = 1;
#endif
    const long j0 = ny * t / T, j1 = ny * (t + 1) / T;
    for (long j = j0; j < j1; ++j) {
      const double* qr = Q + j * nx;
      for (long i = 0; i <= nx; ++i) {
        const std::size_t f = static_cast<std::size_t>(j * nu + i);
        const double ih = (i == 0 || i == nx) ? ihdx : idx;
        const double qe = i < nx ? qr[i] : 0.0, qw = i > 0 ? qr[i - 1] : 0.0;
        su[f] = us[f] - Du[f] * (qe - qw) * ih;
      }
      const double el = EPS[j * nx], er = EPS[j * nx + nx - 1], rl = RHO[j * nx], rr = RHO[j * nx + nx - 1];
      w.flux_x[2 * j] = 0.5 * (el + el) * (0.5 * (rl + rl)) * su[j * nu] * dy;
      w.flux_x[2 * j + 1] = 0.5 * (er + er) * (0.5 * (rr + rr)) * su[j * nu + nx] * dy;
    }
    const long jv1 = t == T - 1 ? ny + 1 : j1;
    for (long j = j0; j < jv1; ++j) {
      const double ih = (j == 0 || j == ny) ? ihdy : idy;
      const double* qn = j < ny ? Q + j * nx : nullptr;
      const double* qs = j > 0 ? Q + (j - 1) * nx : nullptr;
      for (long i = 0; i < nx; ++i) {
        const std::size_t f = static_cast<std::size_t>(j * nx + i);
        const double a = qn ? qn[i] : 0.0, b = qs ? qs[i] : 0.0;
        sv[f] = vsf[f] - Dv[f] * (a - b) * ih;
      }
      if (j == 0 || j == ny) {
        const long jc = j == 0 ? 0 : ny - 1;
        double* dst = w.flux_y.data() + (j == 0 ? 0 : nx);
        for (long i = 0; i < nx; ++i) {
          const double e = EPS[jc * nx + i], r = RHO[jc * nx + i];
          dst[i] = 0.5 * (e + e) * (0.5 * (r + r)) * sv[j * nx + i] * dx;
        }
      }
    }
    // (The flux terms read rho of the thread's own edge rows, before the loop below changes it.)
    // The linearised density of the pressure equation (rho* + q/c^2) keeps the mass balance
    // exact; the equation of state is then applied, whose difference is second order in q/K.
    for (long j = j0; j < j1; ++j) {
      double mlin = 0.0, mold = 0.0;
      for (long i = 0; i < nx; ++i) {
        const std::size_t c = static_cast<std::size_t>(j * nx + i);
        mlin += EPS[c] * (srho[c] + Q[c] * srho[c] * iK);
        mold += seps_old[c] * srho[c];
        sp[c] += Q[c];
        srho[c] = rho_ref * std::exp((p_h[j] + sp[c] - kReferencePressure) * iK);
        seps_old[c] = EPS[c];
      }
      mass_rows[2 * j] = mlin;
      mass_rows[2 * j + 1] = mold;
    }
  }
  // Net inflow through the boundary with the same face densities as the pressure equation.
  double inflow = 0.0;
  for (long j = 0; j < ny; ++j) {
    inflow += w.flux_x[2 * j];
    inflow -= w.flux_x[2 * j + 1];
  }
  for (long i = 0; i < nx; ++i) {
    inflow += w.flux_y[i];
    inflow -= w.flux_y[nx + i];
  }
  double mass_lin = 0.0, mass_old = 0.0;
  for (long j = 0; j < ny; ++j) {
    mass_lin += mass_rows[2 * j];
    mass_old += mass_rows[2 * j + 1];
  }
  mass_lin *= dx * dy;
  mass_old *= dx * dy;
  s.last_mass_residual = std::fabs(mass_lin - mass_old - dt * inflow) / std::max(mass_old, 1e-300);
  s.time += dt;
  ++s.steps;
  check_physical_bounds();
}

}  // namespace mhslide
