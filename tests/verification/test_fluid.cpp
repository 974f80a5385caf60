// Verification of the pore fluid and its coupling to the disks (docs/physics.md sections 5, 6 and 9;
// docs/fluid.md; issue 5): hydrostatic rest (fixed disks, and the free disks of the tiny
// consolidated slope), single-particle settling against the drag law's terminal velocity at
// particle Reynolds numbers near 0.1, 10 and 1000, the study's ejection test against a SUNDIALS
// CVODE reference with and without Magnus, seepage (constant head) through a homogeneous fixed
// deposit at e_2D = 0.27 against the Ergun conductivity (Models A and B), a fixed bed's pressure drop
// against the Ergun formula at three flow rates, the fluid's mass balance with the particle-fluid
// force balance of each 2D/3D mapping, and Model B's hydrostatic rest, fixed bed and force balance.
//
// Units: SI; disks of unit thickness (mass rho pi r^2, forces per metre); the fluid grid is one
// metre thick, so a cell's volume is dx dy x 1 m. Fluid forces are computed on the fictitious
// sphere of the disk's diameter (V_s = pi d^3/6) and applied to the disk scaled by m_disk/m_sphere
// (ForceMapping::sphere_to_disk, the default), so the disk accelerates like the sphere.
#include <catch2/catch.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <cstdlib>
#include <map>
#include <string>
#include <vector>

#ifdef _OPENMP
#include <omp.h>
#endif

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

#include "../stages/tiny_slope.hpp"
#include "core/constants.hpp"
#include "core/random.hpp"
#include "coupling/coupling.hpp"
#include "coupling/porosity_mapping.hpp"
#include "fluid/fluid.hpp"
#include "fluid_test_helpers.hpp"
#include "integrate/dem_system.hpp"
#include "io/state_file.hpp"
#include "particles/size_distribution.hpp"
#include "scene/coupled_run.hpp"
#include "scene/deposit.hpp"
#include "scene/slope.hpp"

using namespace mhslide;
using mhslide::testing::add_hex_block;
using mhslide::testing::add_square_lattice;
using mhslide::testing::max_abs;
using Catch::Detail::Approx;

namespace {

constexpr double kRhoF = 1000.0;  // Table 1 water
constexpr double kMu = 1e-3;
constexpr double kD50 = 7.6e-3;

FluidParams grid(double x0, double y0, double w, double h, long nx, long ny) {
  return mhslide::testing::water_grid(x0, y0, w, h, nx, ny);
}

double sphere_volume(double d) { return kPi * d * d * d / 6.0; }


// Net mass inflow rate through the grid's boundary (kg/s per metre), with the face densities of
// the fluid's own pressure equation (face averages of eps and rho, boundary faces take the cell).
double boundary_inflow(const FluidState& s) {
  auto epsrho = [&](long i, long j) { return s.eps[s.cell(i, j)] * s.rho[s.cell(i, j)]; };
  double in = 0;
  for (long j = 0; j < s.ny; ++j) {
    in += epsrho(0, j) * s.u[s.uface(0, j)] * s.dy;
    in -= epsrho(s.nx - 1, j) * s.u[s.uface(s.nx, j)] * s.dy;
  }
  for (long i = 0; i < s.nx; ++i) {
    in += epsrho(i, 0) * s.v[s.vface(i, 0)] * s.dx;
    in -= epsrho(i, s.ny - 1) * s.v[s.vface(i, s.ny)] * s.dx;
  }
  return in;
}

double mass_with(const FluidState& s, const std::vector<double>& eps) {
  double m = 0;
  for (std::size_t c = 0; c < s.rho.size(); ++c) m += eps[c] * s.rho[c];
  return m * s.dx * s.dy;
}

// Hand-coded Wen-Yu at eps = 1 (Stokes to Newton), the reference drag of the settling and
// ejection tests: k = 18 mu/d^2 (1 + 0.15 Re^0.687) for Re < 1000, 0.75 0.44 rho w/d above.
double wen_yu_k_isolated(double d, double w, double eps = 1.0) {
  const double re = eps * kRhoF * w * d / kMu;
  if (re < 1000.0) return 18.0 * kMu * std::pow(eps, -2.65) * (1.0 + 0.15 * std::pow(re, 0.687)) / (d * d);
  return 0.75 * 0.44 * kRhoF * eps * w * std::pow(eps, -2.65) / d;
}

using mhslide::testing::OneOmpThread;

// Contact stiffness low enough that the DEM step can be chosen from the fluid time scales (the
// single-particle tests have no contacts; the stiffness only enters the critical step).
void soft_contacts(DemSystem& sys) {
  sys.settings.jiang.normal_stiffness = 1e-3;
  sys.settings.jiang.shear_stiffness = 1e-3;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
namespace {
// The hydrostatic-rest scene of both fluid models: a packed block of 112 fixed disks (0.11 x
// 0.055 m) under the fluid at 1000 g on 25 mm cells (3.3 d50), 1000 fluid steps of 1e-5 s (0.01 s
// model) from rest; the disks are not moved. Returns the largest fluid speed, |excess p| and
// mass residual seen, with the scene for the model's own checks.
struct FixedBlockAtRest {
  DemSystem sys;
  Fluid fluid;
  Coupling cpl;
  double g = 1000.0 * kStandardGravity;
  double max_speed = 0, max_p = 0, max_res = 0;
};
std::unique_ptr<FixedBlockAtRest> fixed_block_at_rest(FluidModel model, FluidRegime regime = FluidRegime::automatic) {
  auto r = std::make_unique<FixedBlockAtRest>();
  auto& sys = r->sys;
  sys.gravity = {0.0, -r->g};
  add_hex_block(sys.particles, 0.03, 0.02, 14, 8, kD50, 2600.0);
  sys.particles.update_derived();
  FluidParams fp = grid(0.0, 0.0, 0.2, 0.2, 8, 8);
  fp.model = model;
  fp.regime.regime = regime;
  r->fluid.initialize(fp, r->g);
  r->cpl.fluid_forces_on_particles(sys, r->fluid);
  r->cpl.map_particles_to_fluid(sys, r->fluid);
  r->fluid.state.eps_old = r->fluid.state.eps;  // start from rest
  REQUIRE(r->cpl.report.min_porosity < 0.5);  // a packed block: the porosity field is far from uniform
  REQUIRE(r->cpl.report.max_porosity == 1.0);
  for (int n = 0; n < 1000; ++n) {
    r->cpl.map_particles_to_fluid(sys, r->fluid);
    r->fluid.step(1e-5);
    r->cpl.fluid_forces_on_particles(sys, r->fluid);
    r->max_speed = std::max(r->max_speed, r->fluid.max_speed());
    r->max_p = std::max(r->max_p, max_abs(r->fluid.state.p));
    r->max_res = std::max(r->max_res, r->fluid.state.last_mass_residual);
  }
  return r;
}
}  // namespace

// =============================================================================================
TEST_CASE("hydrostatic rest (a): a fixed packed block under the fluid at 1000 g stays at rest", "[verification]") {
  const OneOmpThread one_thread;
  // docs/physics.md 5 step 0: the fluid is solved for the excess pressure over its own compressible
  // hydrostatic profile, so a fluid at rest around fixed disks must stay exactly at rest whatever
  // the porosity field (a wrong eps grad p or a density/profile mismatch would drive a flow).
  const auto run = fixed_block_at_rest(FluidModel::A);
  const double g = run->g, max_speed = run->max_speed, max_p = run->max_p, max_res = run->max_res;
  const DemSystem& sys = run->sys;
  const Fluid& fluid = run->fluid;
  const Coupling& cpl = run->cpl;
  WARN("hydrostatic rest (a), fixed disks, 1000 g, 0.01 s: max fluid speed " << max_speed << " m/s, max |excess p| "
       << max_p << " Pa, max mass residual " << max_res << ", porosity " << cpl.report.min_porosity << ".."
       << cpl.report.max_porosity);
  CHECK(max_speed < 1e-9);  // issue 5 bounds
  CHECK(max_p < 1.0);
  // The force on each disk is its buoyancy, the pressure-gradient force -V_s grad p scaled to the disk:
  // V_disk rho_h(y) g upward (exact: docs/physics.md 6, "buoyancy is exact either way"). 1e-9 relative leaves
  // room for the round-off of the excess pressure only.
  double worst = 0;
  for (std::size_t i = 0; i < sys.particles.size(); ++i) {
    const double r = sys.particles.radius[i];
    const double b = kPi * r * r * fluid.hydrostatic_density(sys.particles.y[i]) * g;
    worst = std::max({worst, std::fabs(sys.external.fy[i] - b) / b, std::fabs(sys.external.fx[i]) / b});
  }
  CHECK(worst < 1e-9);
  // The hydrostatic profile itself: dp_h/dy = -rho_h(p_h) g (finite difference, O(h^2) ~ 1e-12), and the
  // compressible head exceeds the incompressible rho_top g H by about rho g H/(2 K) = 4.5e-4 relative.
  for (double y : {0.01, 0.1, 0.19}) {
    const double h = 1e-4;
    const double dpdy = (fluid.hydrostatic_pressure(y + h) - fluid.hydrostatic_pressure(y - h)) / (2 * h);
    CHECK(-dpdy == Approx(fluid.hydrostatic_density(y) * g).epsilon(1e-8));
  }
  const double head = fluid.hydrostatic_pressure(0.0) - fluid.params.surface_pressure, inc = kRhoF * g * 0.2;
  CHECK((head - inc) / inc == Approx(kRhoF * g * 0.2 / (2 * 2.2e9)).epsilon(0.01));
}

// ---------------------------------------------------------------------------------------------
namespace {
struct SlopeRun {
  double max_disp = 0;        // largest displacement of a disk over the run, m
  double max_p = 0;           // largest |excess pressure| over the history rows, Pa
  double max_disk_speed = 0;  // m/s, at the samples
  double worst_fluid_over_disk = 0;  // max over samples of (fluid max speed)/(disk max speed)
  double max_fluid_speed = 0;
  double max_mass_residual = 0;
  long nc = 0;
};

SlopeRun run_tiny_slope(const std::string& path, bool fluid_on, FluidRegime regime = FluidRegime::automatic) {
  DemSystem sys;
  sys.settings.threads = 1;
  StateFile in = read_state(path, sys, {"consolidate"});
  sys.time = 0.0;
  const SlopeGeometry geo = read_slope(path);
  sys.initialize();
  std::map<uint64_t, std::pair<double, double>> start;
  for (std::size_t i = 0; i < sys.particles.size(); ++i) start[sys.particles.id[i]] = {sys.particles.x[i], sys.particles.y[i]};
  CoupledRunParams p;
  p.scale_N = in.header.scale_N;
  p.fluid = fluid_on;
  p.sea_level = geo.params.sea_level;
  // The box is 0.40 m wide from x = 0; the fluid's top is the sea surface. Cells of about 4 d50.
  p.fluid_params = grid(0.0, 0.0, 0.40, geo.params.sea_level, 13, 10);
  p.fluid_params.regime.regime = regime;
  p.history_interval = 2e-5;
  Fluid fluid;
  Coupling cpl;
  if (fluid_on) fluid.initialize(p.fluid_params, norm(sys.gravity));
  SlopeRun out;
  // Ten chunks of 1 ms (model): the fluid's speed is sampled against the disks' at every chunk end.
  p.duration = 1e-3 * p.scale_N;
  for (int chunk = 0; chunk < 10; ++chunk) {
    CoupledRunReport rep = run_coupled(sys, fluid_on ? &fluid : nullptr, fluid_on ? &cpl : nullptr, p);
    out.nc = rep.coupling_interval;
    const auto& H = rep.history;
    for (std::size_t k = 0; k < H.rows(); ++k) {
      out.max_p = std::max({out.max_p, std::fabs(H.find("excess_pressure_min")->at(k)), std::fabs(H.find("excess_pressure_max")->at(k))});
      out.max_disk_speed = std::max(out.max_disk_speed, H.find("max_particle_speed")->at(k));
      out.max_mass_residual = std::max(out.max_mass_residual, H.find("fluid_mass_residual")->at(k));
    }
    if (fluid_on) {
      double vmax = 0;
      for (std::size_t i = 0; i < sys.particles.size(); ++i) vmax = std::max(vmax, std::hypot(sys.particles.vx[i], sys.particles.vy[i]));
      out.max_fluid_speed = std::max(out.max_fluid_speed, fluid.max_speed());
      out.worst_fluid_over_disk = std::max(out.worst_fluid_over_disk, fluid.max_speed() / vmax);
    }
  }
  for (std::size_t i = 0; i < sys.particles.size(); ++i) {
    const auto& s = start.at(sys.particles.id[i]);
    out.max_disp = std::max(out.max_disp, std::hypot(sys.particles.x[i] - s.first, sys.particles.y[i] - s.second));
  }
  return out;
}
}  // namespace

TEST_CASE("hydrostatic rest (b): the tiny consolidated slope's free disks under the fluid at 1000 g", "[verification]") {
  const OneOmpThread one_thread;
  // run_coupled on the shared tiny slope (about 1,100 disks, 1000 g, MH bonds) for 0.01 s of model
  // time with the fluid on, and the same run with the fluid off (static buoyancy on, docs/physics.md 7).
  const std::string path = (mhslide::testing::tiny_slope_dir() / "consolidate.h5").string();
  const SlopeRun on = run_tiny_slope(path, true);
  const SlopeRun off = run_tiny_slope(path, false);
  const SlopeRun dyn = run_tiny_slope(path, true, FluidRegime::dynamic);
  WARN("hydrostatic rest (b), tiny slope, 0.01 s model, n_c = " << on.nc << ": fluid on: max |excess p| " << on.max_p
       << " Pa, max fluid speed " << on.max_fluid_speed << " m/s, max disk speed " << on.max_disk_speed
       << " m/s, worst fluid/disk speed ratio " << on.worst_fluid_over_disk << ", max displacement " << on.max_disp
       << " m, max mass residual " << on.max_mass_residual << ";  fluid off: max disk speed " << off.max_disk_speed
       << " m/s, max displacement " << off.max_disp << " m; dynamic regime everywhere: max |excess p| " << dyn.max_p
       << " Pa, worst fluid/disk speed ratio " << dyn.worst_fluid_over_disk);
  CHECK(on.max_p < 100.0);                 // issue 5 bound
  CHECK(dyn.max_p < 100.0);
  // The dynamic fluid is only stirred by the disks. In the drained soil (auto) the pore water moves
  // with its cell's mean disk velocity of the last fluid update, so it may lag the disks' creep: it
  // stays within 1.5 x the disks' largest speed over the run.
  CHECK(dyn.worst_fluid_over_disk <= 1.0);
  CHECK(on.max_fluid_speed <= 1.5 * on.max_disk_speed);
  CHECK(dyn.max_disp <= std::max(1.05 * off.max_disp, 1e-4 * 0.0076));
  // The fluid adds drag to a state that is at rest with static buoyancy, and the same buoyancy through
  // -V grad p_h: the disks may not move more than without the fluid. The two runs start from the same
  // state and differ by the drag (which damps) and the round-off of the two buoyancy paths; 5 % margin
  // (the displacements are creep of about 2e-7 m).
  // With exact disk-cell areas the porosity follows the disks' creep continuously, so the fluid
  // answers it (undrained: dp ~ K_f d eps / eps) where a subsample would not move at all; both runs
  // stay far inside "at rest" (issue 3: 1 % of d50). A floor of 1e-4 d50 covers that response.
  const double d50 = 0.0076;
  CHECK(on.max_disp <= std::max(1.05 * off.max_disp, 1e-4 * d50));
  CHECK(off.max_disp > 0);
  CHECK(on.max_mass_residual < 1e-10);
}

// ---------------------------------------------------------------------------------------------
namespace {
struct Settle {
  double w = 0;        // terminal settling speed (slip speed for the two-way run), m/s
  double w_ground = 0; // settling speed in the ground frame
  double eps = 1;      // 3D porosity of the disk's cell
  double rho_h = 0;    // hydrostatic fluid density at the disk's final depth
  long steps = 0;
};

// One disk settling from rest in a big cell (1 m x 1 m: eps_3D > 1 - 1e-5) at 1 g. One-way: the fluid
// is held at rest (never stepped) and the fluid forces are recomputed after every DEM step. Two-way:
// the fluid is stepped every 10 DEM steps with the porosity, drag coefficient and reaction of the disk.
Settle settle(double d, double rho_p, double tau, double dt, bool two_way) {
  DemSystem sys;
  sys.gravity = {0.0, -kStandardGravity};
  sys.settings.threads = 1;
  soft_contacts(sys);
  sys.settings.time_step = dt;
  sys.particles.add(1, 0.5, 0.5, 0.5 * d, rho_p);
  sys.initialize();
  Fluid fluid;
  fluid.initialize(grid(-1.0, -1.0, 2.0, 2.0, 2, 2), kStandardGravity);
  Coupling cpl;
  cpl.params.magnus = false;  // no spin
  cpl.fluid_forces_on_particles(sys, fluid);
  cpl.map_particles_to_fluid(sys, fluid);
  fluid.state.eps_old = fluid.state.eps;
  cpl.fluid_forces_on_particles(sys, fluid);
  Settle out;
  out.eps = fluid.porosity_at(sys.particles.x[0], sys.particles.y[0]);
  const long n = static_cast<long>(std::ceil(30.0 * tau / dt));
  for (long s = 0; s < n; ++s) {
    sys.advance(1);
    if (two_way && (s + 1) % 10 == 0) {
      cpl.map_particles_to_fluid(sys, fluid);
      fluid.step(10 * dt);
    }
    cpl.fluid_forces_on_particles(sys, fluid);
  }
  double ux, uy;
  fluid.velocity_at(sys.particles.x[0], sys.particles.y[0], ux, uy);
  out.w_ground = -sys.particles.vy[0];
  out.w = -(sys.particles.vy[0] - uy);
  out.rho_h = fluid.hydrostatic_density(sys.particles.y[0]);
  out.steps = n;
  return out;
}

// Terminal speed of the hand-coded law: (rho_p - rho_f) g = k(w) w by bisection (to round-off).
double terminal_speed(double d, double rho_p, double rho_f) {
  double lo = 0, hi = 10;
  const double drive = (rho_p - rho_f) * kStandardGravity;
  for (int it = 0; it < 200; ++it) {
    const double w = 0.5 * (lo + hi);
    (wen_yu_k_isolated(d, w) * w > drive ? hi : lo) = w;
  }
  return 0.5 * (lo + hi);
}
}  // namespace

TEST_CASE("single-particle settling: terminal velocity against the Wen-Yu law at Re 0.1, 10, 1000", "[verification]") {
  const OneOmpThread one_thread;
  // The disk's acceleration is the sphere's (sphere_to_disk mapping): rho_p dv/dt = -(rho_p - rho_h) g
  // - k(w) w, with buoyancy from the pressure-gradient force -V grad p_h. The terminal speed solves
  // (rho_p - rho_h) g = k(w) w with k the hand-coded Wen-Yu law at eps = 1 (bisection to round-off) and
  // rho_h the fluid's hydrostatic density at the disk's depth: with rho_p - rho_f = 40 kg/m^3 the
  // compressibility of the water (rho_h - 1000 = 2e-3 kg/m^3 at 0.5 m depth) shifts w_t by 6e-5.
  // rho_p = 1040 (the study's ejection particle) puts Re = rho w d/mu at 0.1, 10 and ~900 for
  // d = 0.168, 0.926 and 9.0 mm. The DEM's implicit drag has the exact fixed point v = u + a/k, so
  // after 30 approach times the error is the remaining transient (< 1e-6); 1 % is the bound.
  const double rho_p = 1040.0;
  for (double d : {1.6785e-4, 9.2576e-4, 9.0e-3}) {
    const double w0 = terminal_speed(d, rho_p, kRhoF);
    const double tau = w0 / ((rho_p - kRhoF) * kStandardGravity / rho_p);  // terminal speed / initial acceleration
    const double dt = std::min(rho_p / wen_yu_k_isolated(d, w0), tau) / 100.0;
    const Settle one = settle(d, rho_p, tau, dt, false);
    const Settle two = settle(d, rho_p, tau, dt, true);
    const double w_a = terminal_speed(d, rho_p, one.rho_h);
    const double re = kRhoF * w_a * d / kMu;
    const double err = (one.w - w_a) / w_a;
    WARN("settling d = " << d * 1e3 << " mm, Re = " << re << ": analytic w_t = " << w_a << " m/s; one-way "
         << one.w << " m/s (error " << err << ", cell eps " << one.eps << ", " << one.steps
         << " steps); two-way: slip " << two.w << " m/s, ground " << two.w_ground << " m/s (slip differs by "
         << (two.w - w_a) / w_a << ")");
    CHECK(std::fabs(err) < 0.01);
    CHECK(one.eps > 1.0 - 1e-5);
    // Two-way in a 1 m^2 cell: the disk drags 1,000 kg of water per metre, so the slip speed may not
    // change by more than 1 % either (reported beside the one-way value).
    CHECK(std::fabs(two.w - w_a) / w_a < 0.01);
  }
}

// ---------------------------------------------------------------------------------------------
namespace {
// The ejection test's reference (seed Fig 5): a sphere of diameter d in water at rest,
//   dx/dt = v,  rho_p dv/dt = -(rho_p - rho_h(y)) g ey - k(|v|) v + F_M/V_s,
//   F_M = C_M (pi/8) rho d^2 |v|^2 along sign(omega) (-v_y, v_x)/|v|, C_M = 0.26 (|omega| d/(2|v|))^0.45,
// omega constant (no fluid torque, no contacts), k the Wen-Yu law at eps = 1; ds/dt = |v| (path length).
struct EjectData {
  const Fluid* fluid;
  double d, rho_p, omega, g;
  bool magnus;
};

int eject_rhs(sunrealtype, N_Vector y, N_Vector ydot, void* ud) {
  const auto* e = static_cast<const EjectData*>(ud);
  const double px = NV_Ith_S(y, 0), py = NV_Ith_S(y, 1), vx = NV_Ith_S(y, 2), vy = NV_Ith_S(y, 3);
  const double s = std::hypot(vx, vy);
  const double k = wen_yu_k_isolated(e->d, s);
  double ax = -k / e->rho_p * vx;
  double ay = -k / e->rho_p * vy - e->g * (1.0 - e->fluid->hydrostatic_density(py) / e->rho_p);
  if (e->magnus && s > 1e-8) {
    const double rho = e->fluid->state.rho[e->fluid->cell_index_at(px, py)];  // the cell's density, as the coupling
    const double cm = 0.26 * std::pow(std::fabs(e->omega) * e->d / (2.0 * s), 0.45);
    const double f_over_m = cm * (kPi / 8.0) * rho * e->d * e->d * s * s / (e->rho_p * sphere_volume(e->d));
    const double sg = e->omega > 0 ? 1.0 : -1.0;
    ax += f_over_m * sg * (-vy) / s;
    ay += f_over_m * sg * vx / s;
  }
  NV_Ith_S(ydot, 0) = vx;
  NV_Ith_S(ydot, 1) = vy;
  NV_Ith_S(ydot, 2) = ax;
  NV_Ith_S(ydot, 3) = ay;
  NV_Ith_S(ydot, 4) = s;
  return 0;
}
// The drag law switches at Re = 1000 (C_d jumps by 0.4 %): stop there and restart the integrator.
int eject_root(sunrealtype, N_Vector y, sunrealtype* g, void* ud) {
  const auto* e = static_cast<const EjectData*>(ud);
  g[0] = kRhoF * std::hypot(NV_Ith_S(y, 2), NV_Ith_S(y, 3)) * e->d / kMu - 1000.0;
  return 0;
}

class EjectReference {
 public:
  EjectReference(const EjectData& data, double vx0, double vy0) : data_(data) {
    REQUIRE(SUNContext_Create(nullptr, &ctx_) == 0);
    y_ = N_VNew_Serial(5, ctx_);
    NV_Ith_S(y_, 0) = 0.0;
    NV_Ith_S(y_, 1) = 0.0;
    NV_Ith_S(y_, 2) = vx0;
    NV_Ith_S(y_, 3) = vy0;
    NV_Ith_S(y_, 4) = 0.0;
    mem_ = CVodeCreate(CV_BDF, ctx_);
    REQUIRE(mem_ != nullptr);
    REQUIRE(CVodeInit(mem_, eject_rhs, 0.0, y_) == CV_SUCCESS);
    REQUIRE(CVodeSStolerances(mem_, 1e-10, 1e-14) == CV_SUCCESS);
    REQUIRE(CVodeSetUserData(mem_, &data_) == CV_SUCCESS);
    REQUIRE(CVodeSetMaxNumSteps(mem_, 1000000) == CV_SUCCESS);
    A_ = SUNDenseMatrix(5, 5, ctx_);
    LS_ = SUNLinSol_Dense(y_, A_, ctx_);
    REQUIRE(CVodeSetLinearSolver(mem_, LS_, A_) == CV_SUCCESS);
    REQUIRE(CVodeRootInit(mem_, 1, eject_root) == CV_SUCCESS);
  }
  ~EjectReference() {
    CVodeFree(&mem_);
    SUNLinSolFree(LS_);
    SUNMatDestroy(A_);
    N_VDestroy(y_);
    SUNContext_Free(&ctx_);
  }
  // State at time t (monotone calls).
  void at(double t, double& x, double& y, double& path) {
    while (t_ < t) {
      const int flag = CVode(mem_, t, y_, &t_, CV_NORMAL);
      REQUIRE(flag >= 0);
      if (flag == CV_ROOT_RETURN) REQUIRE(CVodeReInit(mem_, t_, y_) == CV_SUCCESS);
    }
    x = NV_Ith_S(y_, 0);
    y = NV_Ith_S(y_, 1);
    path = NV_Ith_S(y_, 4);
  }

 private:
  EjectData data_;
  SUNContext ctx_ = nullptr;
  N_Vector y_ = nullptr;
  void* mem_ = nullptr;
  SUNMatrix A_ = nullptr;
  SUNLinearSolver LS_ = nullptr;
  double t_ = 0;
};

struct EjectResult {
  double max_error = 0, path = 0, dt = 0, seconds = 0, x_end = 0, y_end = 0, y_max = 0;
};

EjectResult eject(bool magnus, double factor, double duration, long update_every = 1) {
  const double d = kD50, rho_p = 1040.0, omega = 200.0, g = kStandardGravity;
  DemSystem sys;
  sys.gravity = {0.0, -g};
  sys.settings.threads = 1;
  sys.settings.time_step_factor = factor;  // Table 1 contact stiffness: the default step is 0.2 dt_crit
  sys.particles.add(1, 0.0, 0.0, 0.5 * d, rho_p, 20.0, 10.0, omega);
  sys.initialize();
  Fluid fluid;
  fluid.initialize(grid(-1.0, -1.0, 2.0, 2.0, 2, 2), g);  // at rest, eps = 1 (open water), never stepped
  Coupling cpl;
  cpl.params.magnus = magnus;
  cpl.fluid_forces_on_particles(sys, fluid);
  EjectReference ref({&fluid, d, rho_p, omega, g, magnus}, 20.0, 10.0);
  EjectResult out;
  out.dt = sys.dt();
  const long n = static_cast<long>(std::llround(duration / sys.dt()));
  const long every = std::max(1L, n / 400);
  const auto t0 = std::chrono::steady_clock::now();
  double path = 0;
  for (long s = 1; s <= n; ++s) {
    sys.advance(1);
    if (s % update_every == 0) cpl.fluid_forces_on_particles(sys, fluid);  // forces from the state at the step's end
    out.y_max = std::max(out.y_max, sys.particles.y[0]);
    if (s % every == 0 || s == n) {
      double xr, yr;
      ref.at(sys.time, xr, yr, path);
      out.max_error = std::max(out.max_error, std::hypot(sys.particles.x[0] - xr, sys.particles.y[0] - yr));
    }
  }
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  out.path = path;
  out.x_end = sys.particles.x[0];
  out.y_end = sys.particles.y[0];
  CHECK(sys.particles.omega[0] == omega);  // no fluid torque
  return out;
}
}  // namespace

TEST_CASE("ejection test (seed Fig 5): trajectory against a CVODE reference, with and without Magnus", "[verification]") {
  const OneOmpThread one_thread;
  // V = (20, 10) m/s, omega = 200 rad/s, rho_p = 1040, water, d = 7.6 mm, 1 g, fluid at rest. The
  // drag decelerates the ball from 22 m/s (Re 1.7e5, Newton) within about a millisecond; over 0.2 s
  // it travels about 0.14 m. The coupling's forces are recomputed after every DEM step (the drag
  // coefficient from the current slip; applied implicitly in both half kicks); CVODE (BDF, rtol 1e-10,
  // restarted at the Re = 1000 switch of the law) integrates the same equations.
  const double duration = 0.2;
  const EjectResult with = eject(true, 0.2, duration);
  const EjectResult without = eject(false, 0.2, duration);
  WARN("ejection, default step " << with.dt << " s: with Magnus end (" << with.x_end << ", " << with.y_end
       << ") m, apex " << with.y_max << " m, path " << with.path << " m, max error " << with.max_error
       << " m (" << with.max_error / with.path << " of the path); without Magnus end (" << without.x_end << ", "
       << without.y_end << ") m, apex " << without.y_max << " m, path " << without.path << " m, max error "
       << without.max_error << " m (" << without.max_error / without.path << ")");
  CHECK(with.max_error < 1e-4 * with.path);  // issue 5 bound at the default step
  CHECK(without.max_error < 1e-4 * without.path);
  // Backspin (omega > 0 moving +x) lifts: Magnus raises the apex (by about 2/3 here). With omega held
  // constant the lift, normal to the path, curls the slowing ball into a counter-clockwise spiral, so it
  // ends far short of the ball without Magnus.
  CHECK(with.y_max > 1.3 * without.y_max);
  CHECK(with.x_end < without.x_end);
  // Time step against error and time (reported). The error is first order in dt: the drag coefficient
  // and the Magnus force are frozen over a step (the drag itself is implicit). The last row updates the
  // forces every 10 DEM steps only, as run_coupled does with n_c = 10 (the forces are refreshed once per
  // fluid step): the error grows about tenfold.
  std::string table = "ejection with Magnus: dt_factor  dt [s]  update every  error/path  wall [s]\n";
  for (auto [f, every] : std::vector<std::pair<double, long>>{{0.8, 1}, {0.4, 1}, {0.2, 1}, {0.2, 10}}) {
    const EjectResult r = (f == 0.2 && every == 1) ? with : eject(true, f, duration, every);
    char line[160];
    std::snprintf(line, sizeof line, "  %5.2f  %.4e  %3ld  %.3e  %.3f\n", f, r.dt, every, r.max_error / r.path, r.seconds);
    table += line;
  }
  WARN(table);
}

// ---------------------------------------------------------------------------------------------
namespace {
// Fixed disks: the fluid forces (drag coefficient from the local slip) and the porosity/drag fields
// are refreshed every fluid step until the flow is steady.
struct SteadyInfo {
  long steps = 0;
  double change = 0;
};
SteadyInfo run_to_steady(DemSystem& sys, Fluid& fluid, Coupling& cpl, double dt_f, long max_steps, double tol) {
  SteadyInfo info;
  std::vector<double> prev = fluid.state.v;
  for (long n = 0; n < max_steps; ++n) {
    cpl.fluid_forces_on_particles(sys, fluid);
    cpl.map_particles_to_fluid(sys, fluid);
    fluid.step(dt_f);
    const double scale = std::max(max_abs(fluid.state.v), 1e-300);
    double ch = 0;
    for (std::size_t k = 0; k < prev.size(); ++k) ch = std::max(ch, std::fabs(fluid.state.v[k] - prev[k]));
    prev = fluid.state.v;
    info.steps = n + 1;
    info.change = ch / scale;
    if (n > 20 && info.change < tol) break;
  }
  return info;
}
}  // namespace

namespace {
// A homogeneous fixed deposit for the seepage test: disks of the study's size distribution (6-9 mm,
// d50 7.6 mm; SizeDistribution defaults) filling a periodic Lx x Ly box at the planar void ratio e
// (total disk area Lx Ly/(1 + e), no overlaps, so the void ratio is set by construction). The
// sites are an nr x nc hexagonal arrangement (multiples of 4, one disk per site); the drawn
// diameters are sorted into 16 strata of equal count and every 4 x 4 tile of sites gets one disk of
// each stratum in random order (stratified sizes: no region is richer in large disks than another),
// placed uniformly at random over its site's rectangle; one factor scales all diameters to the
// target area. The disks are then grown from half size by 0.002 of full size per sweep while the
// overlaps are pushed apart along the centre lines (Gauss-Seidel, minimum image), and relaxed at
// full size until no overlap exceeds 1e-5 of the contact distance. stratify = false deals the sizes
// to the sites at random instead (the reported comparison).
struct Packing {
  std::vector<double> x, y, r;
  long sweeps = 0;
  double max_overlap = 0;
};

Packing periodic_packing(double Lx, double Ly, double e, uint64_t seed, bool stratify) {
  const SizeDistribution psd;
  Random rng(seed);
  Packing pk;
  const double site = psd.mean_disk_area() * (1 + e), a = std::sqrt(site * 2 / std::sqrt(3.0));
  const long nc = std::max(4L, 4 * std::lround(Lx / a / 4)), nr = std::max(4L, 4 * std::lround(Ly / (a * std::sqrt(3.0) / 2) / 4));
  const long n = nc * nr, tiles = n / 16;
  std::vector<double> d(static_cast<std::size_t>(n));
  for (auto& v : d) v = psd.draw_diameter(rng);
  std::sort(d.begin(), d.end());
  double area = 0;
  for (double v : d) area += kPi * v * v / 4;
  const double scale = std::sqrt(Lx * Ly / (1 + e) / area);
  auto shuffle = [&rng](auto first, long count) {
    for (long i = count - 1; i > 0; --i) std::swap(first[i], first[static_cast<long>(rng.uniform() * (i + 1))]);
  };
  if (stratify)
    for (long s = 0; s < 16; ++s) shuffle(d.begin() + s * tiles, tiles);  // stratum s: ranks [s T, (s+1) T)
  else
    shuffle(d.begin(), n);
  const double ax = Lx / nc, ay = Ly / nr;
  pk.x.resize(n);
  pk.y.resize(n);
  pk.r.resize(n);
  for (long t = 0; t < tiles; ++t) {
    int order[16];
    for (int k = 0; k < 16; ++k) order[k] = k;
    shuffle(order, 16);
    const long ti = t % (nc / 4), tj = t / (nc / 4);
    for (int k = 0; k < 16; ++k) {
      const long i = ti * 4 + k % 4, j = tj * 4 + k / 4, site_index = j * nc + i;
      pk.r[site_index] = 0.5 * scale * (stratify ? d[order[k] * tiles + t] : d[t * 16 + k]);
      pk.x[site_index] = std::fmod((i + 0.5 * (j % 2) + rng.uniform()) * ax, Lx);
      pk.y[site_index] = (j + rng.uniform()) * ay;
    }
  }
  // Overlap removal while growing (cells of at least one contact distance; the list is refreshed
  // every sweep).
  const double rmax = *std::max_element(pk.r.begin(), pk.r.end());
  const long ncx = std::max(3L, static_cast<long>(Lx / (2 * rmax))), ncy = std::max(3L, static_cast<long>(Ly / (2 * rmax)));
  const double cw = Lx / ncx, ch = Ly / ncy;
  std::vector<std::vector<long>> cells(static_cast<std::size_t>(ncx * ncy));
  auto wrap = [](double v, double L) { v = std::fmod(v, L); return v < 0 ? v + L : v; };
  auto cell_x = [&](double x) { return std::min(ncx - 1, static_cast<long>(x / cw)); };
  auto cell_y = [&](double y) { return std::min(ncy - 1, static_cast<long>(y / ch)); };
  double f = 0.5;
  for (long sweep = 0; sweep < 20000; ++sweep) {
    f = std::min(1.0, f + 0.002);
    for (auto& c : cells) c.clear();
    for (long i = 0; i < n; ++i) cells[cell_y(pk.y[i]) * ncx + cell_x(pk.x[i])].push_back(i);
    double worst = 0;
    for (long i = 0; i < n; ++i) {
      const long cx = cell_x(pk.x[i]), cy = cell_y(pk.y[i]);
      for (long oy = -1; oy <= 1; ++oy)
        for (long ox = -1; ox <= 1; ++ox)
          for (long j : cells[((cy + oy + ncy) % ncy) * ncx + (cx + ox + ncx) % ncx]) {
            if (j <= i) continue;
            double dx = pk.x[j] - pk.x[i], dy = pk.y[j] - pk.y[i];
            dx -= Lx * std::round(dx / Lx);
            dy -= Ly * std::round(dy / Ly);
            const double s = f * (pk.r[i] + pk.r[j]), d2 = dx * dx + dy * dy;
            if (d2 >= s * s) continue;
            const double dist = std::sqrt(d2), ov = s - dist;
            worst = std::max(worst, ov / s);
            const double ux = dist > 0 ? dx / dist : 1.0, uy = dist > 0 ? dy / dist : 0.0;
            const double wi = pk.r[j] * pk.r[j] / (pk.r[i] * pk.r[i] + pk.r[j] * pk.r[j]), wj = 1 - wi;
            const double push = 1.0001 * ov;  // a hair more than the overlap
            pk.x[i] = wrap(pk.x[i] - wi * push * ux, Lx);
            pk.y[i] = wrap(pk.y[i] - wi * push * uy, Ly);
            pk.x[j] = wrap(pk.x[j] + wj * push * ux, Lx);
            pk.y[j] = wrap(pk.y[j] + wj * push * uy, Ly);
          }
    }
    pk.sweeps = sweep + 1;
    pk.max_overlap = worst;
    if (f == 1.0 && worst < 1e-5) break;
  }
  return pk;
}

// The packing as fixed disks in the fluid domain [0, Lx] x [0, Ly], with the periodic images of the
// disks that cross its edges (their centres outside the grid: they complete the edge cells' solid
// area and get no forces), so no cell of the grid sees a wall or an edge of the bed.
void add_periodic_bed(ParticleStore& p, const Packing& pk, double Lx, double Ly, double rho) {
  uint64_t id = p.size() + 1;
  for (std::size_t k = 0; k < pk.r.size(); ++k)
    for (int ox = -1; ox <= 1; ++ox)
      for (int oy = -1; oy <= 1; ++oy) {
        const double x = pk.x[k] + ox * Lx, y = pk.y[k] + oy * Ly, r = pk.r[k];
        if ((ox || oy) && (x + r < 0 || x - r > Lx || y + r < 0 || y - r > Ly)) continue;
        p.add(id++, x, y, r, rho);
      }
  p.update_derived();
}

struct Seepage {
  long steps = 0;
  double U = 0, i = 0, K = 0;           // window means: superficial velocity, gradient, <U>/<i>
  double eps3 = 0, eps3_sd = 0;         // window cells: mean and standard deviation of eps_3D
  double eps3_min = 1, eps3_max = 0;
  double e2 = 0;                        // window's planar void ratio (sampled)
  double d50 = 0, d_eff = 0, d32 = 0;   // window disks
  double K_ergun = 0, K_ergun_d32 = 0;  // at the window's mean eps_3D, with d_eff and d32
  double re_sup = 0;
  double k_harm = 0, k_arith = 0, local = 0;  // face conductivities; worst local Darcy mismatch
  // Heave: the seepage force on the window's disks over sum V_disk rho g i_loc/(1 - eps_3D) (i_loc the
  // gradient at the disk's cell), that ratio's value from the mixed sizes, and i_c = (G_s - 1)(1 - eps_3D)/ratio.
  double f_ratio = 0, f_ratio_expected = 0, polydispersity = 0, i_c = 0, i_c_equal = 0;
  long floor_hits = 0;
};

// The constant-head test on a fixed bed: the bottom boundary's excess pressure p_b drives an upward seepage at 1 g,
// run to steady state; measured over the window of cells of columns [margin, nx - 1 - margin] and all
// rows (the y-faces between rows). The lateral sides are at static pressure (p' = 0), so the flow
// turns outwards near them: K is <U_y>/<i_y> over the window's faces (Darcy's law holds locally,
// U = -K grad h), with U_y = eps v and i_y = -(dp'/dy)/(rho g). The local check per face is
// U_f/i_f = eps_f^2 rho g/beta_f (Model A: -eps grad p' against beta) or eps_f rho g/beta_f (Model B:
// -grad p' against the Model B beta).
Seepage seepage_test(const ParticleStore& bed, double Lx, double Ly, long nx, long ny, long margin, double p_b, FluidModel model,
                     FluidRegime regime = FluidRegime::automatic) {
  DemSystem sys;
  sys.particles = bed;
  sys.particles.update_derived();
  const double g = kStandardGravity;
  sys.gravity = {0.0, -g};
  FluidParams fp = grid(0.0, 0.0, Lx, Ly, nx, ny);
  fp.boundary[kBottom].excess_pressure = p_b;
  fp.model = model;
  fp.regime.regime = regime;
  Fluid fluid;
  fluid.initialize(fp, g);
  Coupling cpl;
  cpl.params.magnus = false;
  cpl.fluid_forces_on_particles(sys, fluid);
  cpl.map_particles_to_fluid(sys, fluid);
  fluid.state.eps_old = fluid.state.eps;
  const SteadyInfo st = run_to_steady(sys, fluid, cpl, 5e-3, 4000, 1e-10);
  cpl.fluid_forces_on_particles(sys, fluid);
  REQUIRE(st.change < 1e-9);
  Seepage out;
  out.steps = st.steps;
  out.floor_hits = static_cast<long>(fluid.state.porosity_floor_hits);
  const FluidState& s = fluid.state;
  const long i0 = margin, i1 = nx - 1 - margin;
  const bool b = model == FluidModel::B;
  double sumU = 0, sumI = 0, sum_eps = 0, sum_eps2 = 0, inv_k = 0;
  long nf = 0, ncell = 0;
  for (long i = i0; i <= i1; ++i) {
    for (long j = 1; j < ny; ++j) {  // the faces between rows j-1 and j
      const double e = 0.5 * (s.eps[s.cell(i, j - 1)] + s.eps[s.cell(i, j)]);
      const double beta = 0.5 * (s.beta[s.cell(i, j - 1)] + s.beta[s.cell(i, j)]);
      const double U_f = e * s.v[s.vface(i, j)];
      const double i_f = -(s.p[s.cell(i, j)] - s.p[s.cell(i, j - 1)]) / s.dy / (kRhoF * g);
      const double kf = (b ? e : e * e) * kRhoF * g / beta;
      sumU += U_f;
      sumI += i_f;
      inv_k += 1 / kf;
      out.k_arith += kf;
      out.local = std::max(out.local, std::fabs(U_f / i_f / kf - 1));
      ++nf;
    }
    for (long j = 0; j < ny; ++j) {
      const double e = s.eps[s.cell(i, j)];
      sum_eps += e;
      sum_eps2 += e * e;
      out.eps3_min = std::min(out.eps3_min, e);
      out.eps3_max = std::max(out.eps3_max, e);
      ++ncell;
    }
  }
  out.U = sumU / nf;
  out.i = sumI / nf;
  out.K = out.U / out.i;
  out.k_harm = nf / inv_k;
  out.k_arith /= nf;
  out.eps3 = sum_eps / ncell;
  out.eps3_sd = std::sqrt(std::max(0.0, sum_eps2 / ncell - out.eps3 * out.eps3));
  // The window's disks (centres inside): d50, and the drag-equivalent diameter. With the coupling's
  // per-disk sum beta = (1 - eps) sum k_i V_i/sum V_i and Ergun's k_i ~ 1/d_i^2 (Darcy limit), a bed
  // of mixed sizes behaves as one of d_eff^2 = sum d^3/sum d (the Sauter mean d32 = sum d^3/sum d^2
  // is reported beside it).
  const double wx0 = s.x0 + i0 * s.dx, wx1 = s.x0 + (i1 + 1) * s.dx, wy0 = s.y0, wy1 = s.y0 + ny * s.dy;
  double sd = 0, sd2 = 0, sd3 = 0, f_seep = 0, f_ideal = 0;
  std::vector<double> dia;
  for (std::size_t k = 0; k < sys.particles.size(); ++k) {
    const double x = sys.particles.x[k], y = sys.particles.y[k], r = sys.particles.radius[k];
    if (x < wx0 || x >= wx1 || y < wy0 || y >= wy1) continue;
    const double d = 2 * r;
    sd += d; sd2 += d * d; sd3 += d * d * d;
    dia.push_back(d);
    // Heave (docs/physics.md 6): the upward seepage force on the disks (drag and, in Model A, the
    // excess-pressure gradient; the hydrostatic buoyancy removed). With the sphere_to_disk mapping a
    // bed of equal disks gets V_disk rho g i/(1 - eps_3D) per disk in both models (Model A: the drag
    // eps/(1 - eps_3D) of it, the pressure force the rest; Model B: the drag over eps, all of it),
    // so that i_c = (G_s - 1)(1 - eps_3D).
    const double m = disk_mass(r, sys.particles.density[k]), vd = kPi * r * r, buoy = vd * fluid.hydrostatic_density(y) * g;
    f_seep += sys.external.fy[k] - buoy + sys.external.drag_rate[k] * m * (sys.external.uy[k] - sys.particles.vy[k]);
    const long c = fluid.cell_index_at(x, y);
    double gx, gy;
    fluid.excess_pressure_gradient_in_cell(c % nx, c / nx, gx, gy);
    f_ideal += vd * (-gy) / (1 - s.eps[static_cast<std::size_t>(c)]);
  }
  std::sort(dia.begin(), dia.end());
  out.d50 = dia[dia.size() / 2];
  out.d_eff = std::sqrt(sd3 / sd);
  out.d32 = sd3 / sd2;
  out.e2 = planar_void_ratio_window(sys.particles, wx0, wx1, wy0, wy1, 2e-4);
  auto ergun_K = [&](double eps, double d) { return eps * eps * eps * d * d / (150.0 * (1 - eps) * (1 - eps)) * kRhoF * g / kMu; };
  out.K_ergun = ergun_K(out.eps3, out.d_eff);
  out.K_ergun_d32 = ergun_K(out.eps3, out.d32);
  out.re_sup = kRhoF * out.U * out.d50 / kMu;
  // Mixed sizes: each disk gets its own drag k_i V_disk u (k_i ~ 1/d_i^2) while the cell's balance
  // holds the V_s-weighted mean of k, so the disks' drag exceeds the equal-size value by
  // P = N sum d^3/(sum d sum d^2) (1.03 for the study's PSD); the drag is the share eps of the seepage
  // force in Model A and all of it in Model B.
  out.polydispersity = static_cast<double>(dia.size()) * sd3 / (sd * sd2);
  out.f_ratio = f_seep / f_ideal;
  out.f_ratio_expected = 1 + (out.polydispersity - 1) * (b ? 1.0 : out.eps3);
  out.i_c_equal = (sys.particles.density[0] / kRhoF - 1) * (1 - out.eps3);
  out.i_c = out.i_c_equal / out.f_ratio;
  return out;
}

std::string describe(const Seepage& r) {
  char line[800];
  std::snprintf(line, sizeof line,
                "window e_2D %.4f, eps_3D %.4f (sd %.4f, %.3f..%.3f); %ld steps; U %.3e m/s, i %.3e, Re_sup %.3f; "
                "K %.4f m/s vs Ergun %.4f (d_eff %.2f mm): ratio %.4f (with d32 %.2f mm: %.4f); face K harmonic %.4f, "
                "arithmetic %.4f, worst local Darcy %.1e; seepage force on the disks / (V rho g i/(1-eps_3D)) %.4f "
                "(mixed sizes: %.4f), heave at i_c %.3f ((G_s-1)(1-eps_3D) %.3f)",
                r.e2, r.eps3, r.eps3_sd, r.eps3_min, r.eps3_max, r.steps, r.U, r.i, r.re_sup, r.K, r.K_ergun, r.d_eff * 1e3,
                r.K / r.K_ergun, r.d32 * 1e3, r.K / r.K_ergun_d32, r.k_harm, r.k_arith, r.local, r.f_ratio,
                r.f_ratio_expected, r.i_c, r.i_c_equal);
  return line;
}
}  // namespace

TEST_CASE("seepage: constant-head test through a fixed deposit at e_2D = 0.27 gives the Ergun hydraulic conductivity (Models A and B)",
          "[verification][seepage][modelB]") {
  const OneOmpThread one_thread;
  // Issue 5: a constant-head test through a fixed deposit at e_2D = 0.27 +- 0.005 with a superficial
  // Reynolds number rho U d50/mu <= 1 gives a hydraulic conductivity within 5 % of the Ergun value at
  // the measured mean 3D porosity, reported at 1 g beside Table 1's 0.655 m/s. The deposit is the
  // homogeneous periodic packing above (4,784 disks of the study's PSD at e_2D = 0.27 by
  // construction, 0.728 x 0.364 m), held fixed at 1 g with the fluid grid over exactly the periodic
  // box. Two grids: 14 x 7 cells of 52 mm (6.8 d50; the window leaves out one column each side) and
  // the study's cell size, 28 x 14 cells of 26 mm (3.4 d50; two columns each side: the same window).
  // Each in Model A and Model B: for a fixed uniform bed both models must give the same macroscopic
  // conductivity (docs/fluid.md, "Model B"). the bottom boundary's excess pressure 0.173 Pa: i ~ 5e-5, Re_sup ~ 0.23.
  // (The tiny slope's UCM deposit, which this test used before, has layers of e_2D 0.25-0.28 and
  // cell porosities eps_3D 0.35-0.48 in its small window: K came out 4-6 % below Ergun at the mean
  // porosity; a heterogeneous bed does not conduct like its mean porosity.)
  const double Lx = 0.728, Ly = 0.364, e_target = 0.27, p_b = 0.173;
  // The packing's seed: 1, or MHSLIDE_SEEPAGE_SEED (the realisations of docs/fluid.md, "Seepage").
  const char* seed_env = std::getenv("MHSLIDE_SEEPAGE_SEED");
  const uint64_t seed = seed_env ? std::strtoull(seed_env, nullptr, 10) : 1;
  const auto t0 = std::chrono::steady_clock::now();
  const Packing pk = periodic_packing(Lx, Ly, e_target, seed, true);
  REQUIRE(pk.max_overlap < 1e-5);
  DemSystem bed;
  add_periodic_bed(bed.particles, pk, Lx, Ly, 2600.0);
  const double e_all = planar_void_ratio_window(bed.particles, 0.0, Lx, 0.0, Ly, 2e-4);
  const double t_pack = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::string report = "seepage through the homogeneous periodic deposit (seed " + std::to_string(seed) + ") at 1 g: " + std::to_string(pk.r.size()) +
                       " disks, " + std::to_string(pk.sweeps) + " relaxation sweeps (" + std::to_string(t_pack) +
                       " s), deposit e_2D = " + std::to_string(e_all) + " (sampled; target 0.27)\n";
  CHECK(std::fabs(e_all - e_target) <= 0.005);
  struct Grid { long nx, ny, margin; const char* name; };
  for (const Grid& gr : {Grid{14, 7, 1, "52 mm cells"}, Grid{28, 14, 2, "26 mm cells (the study's)"}}) {
    const Seepage a = seepage_test(bed.particles, Lx, Ly, gr.nx, gr.ny, gr.margin, p_b, FluidModel::A);
    const Seepage b = seepage_test(bed.particles, Lx, Ly, gr.nx, gr.ny, gr.margin, p_b, FluidModel::B);
    report += std::string("  ") + gr.name + ", Model A: " + describe(a) + "\n  " + gr.name + ", Model B: " + describe(b) +
              "\n  " + gr.name + ": at 1 g K = " + std::to_string(a.K) + " m/s (A), " + std::to_string(b.K) +
              " m/s (B) beside Table 1's 0.655 m/s; K_B/K_A = " + std::to_string(b.K / a.K) + "\n";
    for (const Seepage* r : {&a, &b}) {
      CHECK(std::fabs(r->e2 - e_target) <= 0.005);  // issue 5 bounds
      CHECK(r->re_sup <= 1.0);
      CHECK(r->re_sup > 0.01);
      CHECK(r->K == Approx(r->K_ergun).epsilon(0.05));
      CHECK(r->K >= 0.99 * r->k_harm);  // between the series and parallel bounds of the face values
      CHECK(r->K <= 1.01 * r->k_arith);
      // The solver's local Darcy balance, to the viscous term eps mu lap(u) between faces of different
      // porosity: mu/(beta h^2) is 1.6e-4 on 52 mm cells and 6e-4 on 26 mm cells (measured: up to 3e-3
      // over eight packings on 26 mm cells).
      CHECK(r->local < 5e-3);
      // (The expected factor is the window's whole size mix, not cell by cell: within 0.8 % of the
      // measured ratio over eight packings.)
      CHECK(r->f_ratio == Approx(r->f_ratio_expected).epsilon(0.02));
      CHECK(r->i_c == Approx(r->i_c_equal).epsilon(0.05));
      CHECK(r->floor_hits == 0);
    }
    // Model B against Model A on the same bed: equal for a uniform bed; the face averages of eps and
    // beta (A) and of beta/eps (B) differ at second order in the cell-to-cell porosity differences.
    CHECK(b.K == Approx(a.K).epsilon(0.02));
  }
  // Reported: the same construction with the sizes dealt to the sites at random (not stratified).
  // The cells then hold random shares of large disks: the porosity varies about 1.5 times as much
  // from cell to cell, and the window's void ratio and K/Ergun wander further from the deposit's
  // (docs/fluid.md, "Seepage").
  {
    const Packing pr = periodic_packing(Lx, Ly, e_target, seed, false);
    DemSystem bed_r;
    add_periodic_bed(bed_r.particles, pr, Lx, Ly, 2600.0);
    const Seepage r = seepage_test(bed_r.particles, Lx, Ly, 14, 7, 1, p_b, FluidModel::A);
    report += "  unstratified sizes, 52 mm cells, Model A (reported): " + describe(r) + "\n";
  }
  WARN(report);
}

TEST_CASE("fixed bed: the pressure drop matches the Ergun formula within 2 % at three flow rates", "[verification]") {
  const OneOmpThread one_thread;
  // Fluid only: a uniform porosity 0.4 of d = 7.6 mm grains at rest, beta = (1 - eps) k_Ergun(|u|) refreshed
  // every fluid step (particle velocity 0), upward flow imposed by the bottom boundary's excess pressure at 1 g, run to
  // steady state. Ergun in superficial velocity U = eps u:
  //   -dp/dy = 150 (1-eps)^2 mu U/(eps^3 d^2) + 1.75 (1-eps) rho U^2/(eps^3 d).
  // The grid is 2 m wide and 0.2 m high (40 x 8): the side boundaries (p' = 0) disturb the flow only
  // within about a height of them, so the central column is 1D to exp(-pi 5) ~ 1e-7.
  const double eps = 0.4, d = kD50, H = 0.2, g = kStandardGravity;
  const double A = 150.0 * (1 - eps) * (1 - eps) * kMu / (eps * eps * eps * d * d);
  const double B = 1.75 * (1 - eps) * kRhoF / (eps * eps * eps * d);
  for (double re_target : {1.0, 30.0, 300.0}) {
    const double U_target = re_target * kMu / (kRhoF * d);
    FluidParams fp = grid(-1.0, 0.0, 2.0, H, 40, 8);
    fp.boundary[kBottom].excess_pressure = (A * U_target + B * U_target * U_target) * H;
    Fluid fluid;
    fluid.initialize(fp, g);
    FluidState& s = fluid.state;
    std::fill(s.eps.begin(), s.eps.end(), eps);
    s.eps_old = s.eps;
    std::vector<double> prev = s.v;
    long steps = 0;
    double change = 1;
    for (; steps < 5000 && change > 1e-12; ++steps) {
      for (long j = 0; j < s.ny; ++j)
        for (long i = 0; i < s.nx; ++i) {
          const double uc = 0.5 * (s.u[s.uface(i, j)] + s.u[s.uface(i + 1, j)]);
          const double vc = 0.5 * (s.v[s.vface(i, j)] + s.v[s.vface(i, j + 1)]);
          s.beta[s.cell(i, j)] = (1 - eps) * drag_ergun_wen_yu(fluid.params.properties, eps, d, std::hypot(uc, vc));
        }
      fluid.step(0.01);
      change = 0;
      for (std::size_t k = 0; k < prev.size(); ++k) change = std::max(change, std::fabs(s.v[k] - prev[k]));
      change /= std::max(max_abs(s.v), 1e-300);
      prev = s.v;
    }
    REQUIRE(change <= 1e-12);
    const long ic = s.nx / 2;
    const double U = eps * s.v[s.vface(ic, s.ny / 2)];
    const double dpdy = (s.p[s.cell(ic, s.ny - 2)] - s.p[s.cell(ic, 1)]) / ((s.ny - 3) * s.dy);
    const double ergun = A * U + B * U * U;
    WARN("fixed bed Re_sup " << kRhoF * U * d / kMu << " (" << steps << " steps): U = " << U << " m/s, -dp/dy = " << -dpdy
         << " Pa/m, Ergun " << ergun << " Pa/m (ratio " << -dpdy / ergun << "; inertial share " << B * U / (A + B * U) << ")");
    CHECK(-dpdy == Approx(ergun).epsilon(0.02));  // issue 5 bound
    CHECK(kRhoF * U * d / kMu == Approx(re_target).epsilon(0.05));
  }
}

// ---------------------------------------------------------------------------------------------
TEST_CASE("mass balance: change of fluid mass = net boundary flux with a moving porosity field", "[verification]") {
  const OneOmpThread one_thread;
  // Per fluid step: sum (eps rho)^{n+1} - sum (eps rho)^n = dt x net boundary inflow, to 1e-10 of the mass.
  // Checked two ways: the fluid's own FluidState::last_mass_residual (which uses the pressure
  // equation's linearised density rho + q rho/K) and the balance recomputed here from the fields after
  // the step (the equation of state applied, which departs from the linearisation by (q/K)^2/2 per cell).
  const double g = 1000.0 * kStandardGravity, d = kD50;
  SECTION("prescribed smooth porosity change (a compacting and dilating patch)") {
    // eps(x, y, t) = 0.45 - 0.05 sin^2(pi 200 t) exp(-r^2/(0.04 m)^2) about the centre of a 0.2 x 0.2 m
    // grid (8 x 8) at 1000 g, beta = (1 - eps) k_Ergun(eps, d50) (Darcy) toward grains at rest: up to
    // 3e-4 of porosity change per 1e-5 s step (31 /s), the water expelled and drawn back through the bed
    // and the boundaries. (The smooth start matters: a porosity rate switched on at once is a water
    // hammer, rho c dv ~ MPa, and the (q/K)^2/2 of the equation of state then shows at 1e-7.)
    Fluid fluid;
    fluid.initialize(grid(0.0, 0.0, 0.2, 0.2, 8, 8), g);
    FluidState& s = fluid.state;
    auto eps_at = [&](long i, long j, double t) {
      const double x = s.cell_x(i) - 0.1, y = s.cell_y(j) - 0.1;
      return 0.45 - 0.05 * std::pow(std::sin(kPi * 200.0 * t), 2) * std::exp(-(x * x + y * y) / (0.04 * 0.04));
    };
    for (long j = 0; j < s.ny; ++j)
      for (long i = 0; i < s.nx; ++i) s.eps[s.cell(i, j)] = eps_at(i, j, 0.0);
    s.eps_old = s.eps;
    const double dt_f = 1e-5;
    double worst_own = 0, worst_here = 0, max_dm = 0, max_deps = 0, max_p = 0, max_flux = 0;
    for (int n = 1; n <= 400; ++n) {
      s.eps_old = s.eps;
      for (long j = 0; j < s.ny; ++j)
        for (long i = 0; i < s.nx; ++i) {
          const std::size_t c = s.cell(i, j);
          s.eps[c] = eps_at(i, j, n * dt_f);
          s.beta[c] = (1 - s.eps[c]) * drag_ergun_wen_yu(fluid.params.properties, s.eps[c], d, 0.0);
          max_deps = std::max(max_deps, std::fabs(s.eps[c] - s.eps_old[c]));
        }
      const double m_before = mass_with(s, s.eps_old);
      fluid.step(dt_f);
      const double m_after = fluid.total_mass(), flux = dt_f * boundary_inflow(s);
      worst_own = std::max(worst_own, s.last_mass_residual);
      worst_here = std::max(worst_here, std::fabs(m_after - m_before - flux) / m_before);
      max_dm = std::max(max_dm, std::fabs(m_after - m_before) / m_before);
      max_flux = std::max(max_flux, std::fabs(flux) / m_before);
      max_p = std::max(max_p, max_abs(s.p));
    }
    WARN("mass balance, prescribed porosity patch at 1000 g: max per-step |d eps| " << max_deps << ", max |dM|/M "
         << max_dm << ", max flux/M " << max_flux << ", max |excess p| " << max_p << " Pa; residual/M: fluid's "
         << worst_own << ", recomputed " << worst_here);
    REQUIRE(max_deps > 2e-4);  // the porosity really moves,
    REQUIRE(max_dm > 1e-6);    // the mass really changes and flows through the boundary
    REQUIRE(max_flux > 1e-6);
    CHECK(worst_own < 1e-10);  // issue 5 bound
    CHECK(worst_here < 1e-10);
  }
  SECTION("a disk crossing a cell face: subsampled vs exact overlap porosity (reported)") {
    // One d50 disk moving at 0.2 m/s across a face of the paper grid's cell size (26 mm) at 1000 g with
    // the study's fluid step 1.7e-5 s; porosity only (no drag), so the pressure is the fluid's answer to
    // the porosity change alone. The 4 x 4 subsample of map_particles_to_fluid moves 1/12 of the disk's
    // area to the next cell in one step whenever a sample column crosses the face: a porosity jump of
    // about 0.006 that the slightly compressible fluid answers with a pressure pulse. The same motion
    // with the exact overlap areas (the disk stays inside one row, so the split is the circular segment
    // r^2 (pi - acos(a/r)) + a sqrt(r^2 - a^2) left of the face) changes the porosity by speed dt d/cell
    // area per step. The fluid's own balance holds in both; pulses and balances are reported.
    const double dt_f = 1.7e-5, speed = 0.2, h = 0.026, r = 0.5 * d, y_disk = 1.5 * h, x_face = 3 * h;
    double p_sub = 0, p_exact = 0, deps_sub = 0, deps_exact = 0, own_sub = 0, own_exact = 0, eos_sub = 0, eos_exact = 0;
    for (int exact = 0; exact < 2; ++exact) {
      DemSystem sys;
      sys.gravity = {0.0, -g};
      sys.particles.add(1, x_face - 0.010, y_disk, r, 2600.0);
      sys.particles.update_derived();
      Fluid fluid;
      fluid.initialize(grid(0.0, 0.0, 6 * h, 6 * h, 6, 6), g);
      FluidState& s = fluid.state;
      Coupling cpl;
      auto set_exact = [&](double x) {
        std::fill(s.eps.begin(), s.eps.end(), 1.0);
        const double a = std::clamp(x_face - x, -r, r);  // the face relative to the centre
        const double left = r * r * (kPi - std::acos(a / r)) + a * std::sqrt(r * r - a * a);
        s.eps[s.cell(2, 1)] = porosity_3d_from_2d(1.0 - left / (h * h));
        s.eps[s.cell(3, 1)] = porosity_3d_from_2d(1.0 - (kPi * r * r - left) / (h * h));
      };
      if (exact) set_exact(sys.particles.x[0]); else cpl.map_particles_to_fluid(sys, fluid);
      s.eps_old = s.eps;
      double pmax = 0, dmax = 0, own = 0, eos = 0;
      for (int n = 1; n <= 6000; ++n) {  // 20 mm of travel: the disk crosses the face at x = 0.078 m
        sys.particles.x[0] += speed * dt_f;
        if (exact) { s.eps_old = s.eps; set_exact(sys.particles.x[0]); } else cpl.map_particles_to_fluid(sys, fluid);
        for (std::size_t c = 0; c < s.eps.size(); ++c) dmax = std::max(dmax, std::fabs(s.eps[c] - s.eps_old[c]));
        const double m_before = mass_with(s, s.eps_old);
        fluid.step(dt_f);
        own = std::max(own, s.last_mass_residual);
        eos = std::max(eos, std::fabs(fluid.total_mass() - m_before - dt_f * boundary_inflow(s)) / m_before);
        pmax = std::max(pmax, max_abs(s.p));
      }
      (exact ? p_exact : p_sub) = pmax;
      (exact ? deps_exact : deps_sub) = dmax;
      (exact ? own_exact : own_sub) = own;
      (exact ? eos_exact : eos_sub) = eos;
    }
    WARN("a d50 disk crossing a 26 mm cell face at 0.2 m/s, 1000 g, dt_f = 1.7e-5 s: 4 x 4 subsample: max per-step "
         "|d eps| " << deps_sub << ", max |excess p| " << p_sub << " Pa (mass residual/M " << own_sub
         << ", with the equation of state " << eos_sub << "); exact overlap: |d eps| " << deps_exact
         << ", max |excess p| " << p_exact << " Pa (" << own_exact << ", " << eos_exact << ")");
    CHECK(own_sub < 1e-10);
    CHECK(own_exact < 1e-10);
    CHECK(eos_exact < 1e-10);
    CHECK(deps_exact < 2 * speed * dt_f * d / (h * h));  // the exact areas really are smooth
  }
}

TEST_CASE("force balance: particle forces vs the reaction on the fluid for both 2D/3D mappings", "[verification]") {
  const OneOmpThread one_thread;
  // A square lattice of equal disks, 4 x 4 per cell (cells of 4 d, every disk inside one cell: the
  // cell's 2D solid fraction is exactly pi/4), with scattered velocities and spins in a uniform flow
  // (u, v) = (0.3, -0.1) m/s. Per cell the reaction of drag and Magnus (Model A, docs/physics.md 6) is
  //   drag:   integral beta (vbar - u) dV = beta_c (vbar_c - u) V_cell,   Magnus: -f_extra_c V_cell.
  // conservative: the disk receives the sphere force and the fluid exactly its negative (1e-6).
  // sphere_to_disk (default): the disk receives m_disk/m_sphere = 3/(2d) times the sphere force, the
  // fluid f_pf = (1 - eps_3D) sum F/sum V_s; per cell the disks get sum V_disk/((1 - eps_3D) V_cell)
  // = (1 - eps_2D)/(1 - eps_3D) = 1.316 times what the fluid loses (not momentum-conservative).
  const double d = kD50;
  for (ForceMapping mapping : {ForceMapping::conservative, ForceMapping::sphere_to_disk}) {
    DemSystem sys;
    sys.gravity = {0.0, -kStandardGravity};
    add_square_lattice(sys.particles, 0.0, 0.0, 12, 8, d, 2600.0);  // 3 x 2 cells
    for (std::size_t i = 0; i < sys.particles.size(); ++i) {
      sys.particles.vx[i] = 0.05 * std::sin(1.3 * i);
      sys.particles.vy[i] = 0.04 * std::cos(0.7 * i);
      sys.particles.omega[i] = 150.0 * std::sin(0.9 * i + 0.2);
    }
    sys.particles.update_derived();
    Fluid fluid;
    fluid.initialize(grid(-4 * d, -4 * d, 20 * d, 16 * d, 5, 4), kStandardGravity);  // cells of 4 d
    std::fill(fluid.state.u.begin(), fluid.state.u.end(), 0.3);
    std::fill(fluid.state.v.begin(), fluid.state.v.end(), -0.1);
    Coupling cpl;
    cpl.params.mapping = mapping;
    // The law at each disk's own slip in these packed cells (the drained interaction has its own
    // test in test_fluid_regimes.cpp).
    cpl.params.drained_darcy = false;
    cpl.params.pressure_gradient = false;  // external.fx/fy then carry the Magnus force alone
    // The coupling's order: porosity, then the forces at that porosity, then the cell drag fields from them.
    cpl.map_particles_to_fluid(sys, fluid);
    cpl.fluid_forces_on_particles(sys, fluid);
    cpl.map_particles_to_fluid(sys, fluid);
    const FluidState& s = fluid.state;
    const double vcell = s.dx * s.dy;
    double worst_drag = 0, worst_mag = 0, worst_ratio = 0, sum_drag_disk = 0, sum_react = 0, ratio_seen = 0;
    for (std::size_t c = 0; c < s.eps.size(); ++c) {
      double dx_disk = 0, dy_disk = 0, mx_disk = 0, my_disk = 0, vdisk = 0, dx_sphere = 0, dy_sphere = 0;
      for (std::size_t i = 0; i < sys.particles.size(); ++i) {
        if (fluid.cell_index_at(sys.particles.x[i], sys.particles.y[i]) != static_cast<long>(c)) continue;
        const double r = sys.particles.radius[i], m = disk_mass(r, sys.particles.density[i]);
        const double fx = sys.external.drag_rate[i] * m * (sys.external.ux[i] - sys.particles.vx[i]);
        const double fy = sys.external.drag_rate[i] * m * (sys.external.uy[i] - sys.particles.vy[i]);
        dx_disk += fx; dy_disk += fy;
        mx_disk += sys.external.fx[i]; my_disk += sys.external.fy[i];
        vdisk += kPi * r * r;
        // The sphere force from the law itself: k V_s (u - v).
        const double w = std::hypot(0.3 - sys.particles.vx[i], -0.1 - sys.particles.vy[i]);
        const double k = drag_ergun_wen_yu(fluid.params.properties, s.eps[c], 2 * r, w);
        dx_sphere += k * sphere_volume(2 * r) * (0.3 - sys.particles.vx[i]);
        dy_sphere += k * sphere_volume(2 * r) * (-0.1 - sys.particles.vy[i]);
      }
      if (vdisk == 0) continue;
      const double rx = s.beta[c] * (s.vbar_x[c] - 0.3) * vcell, ry = s.beta[c] * (s.vbar_y[c] + 0.1) * vcell;
      const double mrx = -s.fx_extra[c] * vcell, mry = -s.fy_extra[c] * vcell;
      const double scale = std::hypot(dx_disk, dy_disk), mscale = std::hypot(mx_disk, my_disk);
      CHECK(std::fabs(1 - s.eps[c] - (1 - porosity_3d_from_2d(1 - kPi / 4))) < 1e-9);  // closed-form overlap areas: asin round-off near the cell edges
      if (mapping == ForceMapping::conservative) {
        worst_drag = std::max(worst_drag, std::hypot(dx_disk + rx, dy_disk + ry) / scale);
        worst_mag = std::max(worst_mag, std::hypot(mx_disk + mrx, my_disk + mry) / mscale);
        // The disk force is the sphere force from the law.
        worst_ratio = std::max(worst_ratio, std::hypot(dx_disk - dx_sphere, dy_disk - dy_sphere) / scale);
      } else {
        const double ratio = vdisk / ((1 - s.eps[c]) * vcell);
        ratio_seen = ratio;
        worst_drag = std::max(worst_drag, std::hypot(dx_disk + ratio * rx, dy_disk + ratio * ry) / scale);
        worst_mag = std::max(worst_mag, std::hypot(mx_disk + ratio * mrx, my_disk + ratio * mry) / mscale);
        // The disk force is m_disk/m_sphere = 3/(2d) times the sphere force.
        worst_ratio = std::max(worst_ratio, std::hypot(dx_disk - 1.5 / d * dx_sphere, dy_disk - 1.5 / d * dy_sphere) / scale);
      }
      sum_drag_disk += dx_disk;
      sum_react += rx;
    }
    const char* name = mapping == ForceMapping::conservative ? "conservative" : "sphere_to_disk";
    WARN("force balance, " << name << ": sum of disk drag (x) " << sum_drag_disk << " N/m, fluid reaction " << sum_react
         << " N/m (ratio " << -sum_drag_disk / sum_react << "); worst cell mismatch drag " << worst_drag << ", Magnus "
         << worst_mag << ", disk vs law " << worst_ratio
         << (mapping == ForceMapping::sphere_to_disk ? ", (1-eps2)/(1-eps3) = " + std::to_string(ratio_seen) : std::string()));
    CHECK(worst_drag < 1e-6);
    CHECK(worst_mag < 1e-6);
    CHECK(worst_ratio < 1e-6);
    if (mapping == ForceMapping::sphere_to_disk) CHECK(ratio_seen == Approx((kPi / 4) / (1 - porosity_3d_from_2d(1 - kPi / 4))).epsilon(1e-9));
  }
}

// =============================================================================================
// Model B (docs/physics.md 5, docs/fluid.md "Model B"): -grad p in the fluid; the disks get the Model A
// drag over eps and the Archimedes force -V_s grad p_h; the reaction is all of it.
TEST_CASE("Model B hydrostatic rest: a fixed packed block under the fluid at 1000 g stays at rest", "[verification][modelB]") {
  const OneOmpThread one_thread;
  // "hydrostatic rest (a)" in Model B. The fluid sees -grad p = -grad p' - grad p_h; the part
  // -(1 - eps) grad p_h is balanced by the reaction of the disks' Archimedes force, which the fluid
  // takes in closed form, so -grad p' - eps (rho - rho_h) g remains, zero at rest. Without that
  // balance the water would be pushed up through the block by (1 - eps) rho_h g, 6e6 N/m^3 at 1000 g.
  // The disks get the Archimedes force V_disk rho_h(y) g (exact) and nothing from p', and the drag
  // rate k_A/(eps rho_p) (the Model A coefficient of the cell's porosity over eps).
  const auto run = fixed_block_at_rest(FluidModel::B);
  const double g = run->g, max_speed = run->max_speed, max_p = run->max_p, max_res = run->max_res;
  const DemSystem& sys = run->sys;
  const Fluid& fluid = run->fluid;
  const Coupling& cpl = run->cpl;
  double worst_buoy = 0, worst_rate = 0;
  for (std::size_t i = 0; i < sys.particles.size(); ++i) {
    const double r = sys.particles.radius[i], rho_p = sys.particles.density[i];
    const double b = kPi * r * r * fluid.hydrostatic_density(sys.particles.y[i]) * g;
    worst_buoy = std::max({worst_buoy, std::fabs(sys.external.fy[i] - b) / b, std::fabs(sys.external.fx[i]) / b});
    const double eps = fluid.porosity_at(sys.particles.x[i], sys.particles.y[i]);
    // The disks are at rest; the law sees the slip times the cell's inertia weight (docs/fluid.md, "Regimes").
    const double w = fluid_inertia_weight(fluid.params.regime, eps) * std::hypot(sys.external.ux[i], sys.external.uy[i]);
    const double rate = drag_ergun_wen_yu(fluid.params.properties, eps, 2 * r, w) / eps / rho_p;
    worst_rate = std::max(worst_rate, std::fabs(sys.external.drag_rate[i] - rate) / rate);
  }
  WARN("Model B hydrostatic rest, fixed disks, 1000 g, 0.01 s: max fluid speed " << max_speed << " m/s, max |excess p| "
       << max_p << " Pa, max mass residual " << max_res << ", porosity " << cpl.report.min_porosity << ".."
       << cpl.report.max_porosity << "; disk force vs Archimedes " << worst_buoy << ", drag rate vs k_A/(eps rho_p) " << worst_rate);
  CHECK(max_speed < 1e-9);  // issue 5 bounds, as in Model A
  CHECK(max_p < 1.0);
  CHECK(max_res < 1e-10);
  CHECK(worst_buoy < 1e-9);
  CHECK(worst_rate < 1e-12);
}

TEST_CASE("Model B fixed bed: the same Ergun pressure drop as Model A at three flow rates", "[verification][modelB]") {
  const OneOmpThread one_thread;
  // The fluid-only fixed bed of "fixed bed" (uniform eps = 0.4, d = 7.6 mm grains at rest, upward flow
  // driven by the bottom boundary's excess pressure at 1 g, 40 x 8 cells over 2 x 0.2 m, to steady state) in both
  // models. Each model gets the beta the coupling hands it: Model A beta_A = (1 - eps) k_Ergun(|u|),
  // Model B beta_B = beta_A/eps (the drag on a sphere over eps). Steady and uniform, Model A balances
  // -eps dp'/dy = beta_A u and Model B -dp'/dy = beta_B u: the same pressure drop for the same flow,
  // -dp/dy = beta_A U/eps^2 with U = eps u, the Ergun formula.
  const double eps = 0.4, d = kD50, H = 0.2, g = kStandardGravity;
  const double A = 150.0 * (1 - eps) * (1 - eps) * kMu / (eps * eps * eps * d * d);
  const double B = 1.75 * (1 - eps) * kRhoF / (eps * eps * eps * d);
  for (double re_target : {1.0, 30.0, 300.0}) {
    const double U_target = re_target * kMu / (kRhoF * d);
    double dpdy_of[2] = {0, 0}, U_of[2] = {0, 0};
    for (FluidModel model : {FluidModel::A, FluidModel::B}) {
      FluidParams fp = grid(-1.0, 0.0, 2.0, H, 40, 8);
      fp.boundary[kBottom].excess_pressure = (A * U_target + B * U_target * U_target) * H;
      fp.model = model;
      Fluid fluid;
      fluid.initialize(fp, g);
      FluidState& s = fluid.state;
      std::fill(s.eps.begin(), s.eps.end(), eps);
      s.eps_old = s.eps;
      const double over_eps = model == FluidModel::B ? 1.0 / eps : 1.0;
      std::vector<double> prev = s.v;
      long steps = 0;
      double change = 1;
      for (; steps < 5000 && change > 1e-12; ++steps) {
        for (long j = 0; j < s.ny; ++j)
          for (long i = 0; i < s.nx; ++i) {
            const double uc = 0.5 * (s.u[s.uface(i, j)] + s.u[s.uface(i + 1, j)]);
            const double vc = 0.5 * (s.v[s.vface(i, j)] + s.v[s.vface(i, j + 1)]);
            s.beta[s.cell(i, j)] = (1 - eps) * drag_ergun_wen_yu(fluid.params.properties, eps, d, std::hypot(uc, vc)) * over_eps;
          }
        fluid.step(0.01);
        change = 0;
        for (std::size_t k = 0; k < prev.size(); ++k) change = std::max(change, std::fabs(s.v[k] - prev[k]));
        change /= std::max(max_abs(s.v), 1e-300);
        prev = s.v;
      }
      REQUIRE(change <= 1e-12);
      const long ic = s.nx / 2;
      const int m = model == FluidModel::B ? 1 : 0;
      U_of[m] = eps * s.v[s.vface(ic, s.ny / 2)];
      dpdy_of[m] = (s.p[s.cell(ic, s.ny - 2)] - s.p[s.cell(ic, 1)]) / ((s.ny - 3) * s.dy);
      const double ergun = A * U_of[m] + B * U_of[m] * U_of[m];
      WARN("fixed bed, Model " << (m ? "B" : "A") << ", Re_sup " << kRhoF * U_of[m] * d / kMu << " (" << steps
           << " steps): U = " << U_of[m] << " m/s, -dp/dy = " << -dpdy_of[m] << " Pa/m, Ergun " << ergun << " Pa/m (ratio "
           << -dpdy_of[m] / ergun << ")");
      CHECK(-dpdy_of[m] == Approx(ergun).epsilon(0.02));  // issue 5 bound
      CHECK(kRhoF * U_of[m] * d / kMu == Approx(re_target).epsilon(0.05));
    }
    // The same macroscopic gradient, to the distance of each run's end from its steady state (the runs
    // stop at a relative change of 1e-12 per step; Model B relaxes faster, see docs/fluid.md).
    CHECK(dpdy_of[1] == Approx(dpdy_of[0]).epsilon(1e-6));
    CHECK(U_of[1] == Approx(U_of[0]).epsilon(1e-6));
  }
}

TEST_CASE("Model B force balance: drag over eps, the Archimedes force and the reaction for both 2D/3D mappings",
          "[verification][modelB]") {
  const OneOmpThread one_thread;
  // The square lattice of "force balance" (4 x 4 equal disks per cell of 4 d: eps_2D = 1 - pi/4 in
  // every cell) with scattered velocities and spins in the uniform flow (u, v) = (0.3, -0.1) m/s, in
  // Model B, with the pressure force on and an excess-pressure field p' = 40 x + 25 y (Pa; x, y in m).
  // Per disk, with s = 3/(2d) (sphere_to_disk) or 1 (conservative) times the sphere force:
  //   drag      F_d = (k_A(eps, d, |w|)/eps) V_s (u - v)
  //   pressure  F_p = V_s rho_h(y) g e_y, the Archimedes force alone: p' gives no force (Model A
  //             would add -V_s grad p' = -(40, 25) V_s N; checked below as the field's witness)
  //   Magnus    as in Model A.
  // Per cell, the fluid receives -f_pf V_cell with f_pf the Model B reaction: beta_B (u - vbar) for the
  // drag, f_M for Magnus, and (1 - eps_3D) rho_h g e_y for the Archimedes force, the closed form that
  // cancels the fluid's -(1 - eps) grad p_h ("Model B hydrostatic rest" checks it in the fluid).
  // conservative: drag and Magnus balance to round-off (the Archimedes part is the 3D continuum's
  // (1 - eps_3D), not the spheres' sum: reported). sphere_to_disk: the disks get (1 - eps_2D)/(1 - eps_3D)
  // times the reaction of every part, the Archimedes part included (to the variation of rho_h over a
  // cell, 1e-9 at 1 g).
  const double d = kD50, g = kStandardGravity, gx_p = 40.0, gy_p = 25.0;
  for (ForceMapping mapping : {ForceMapping::conservative, ForceMapping::sphere_to_disk}) {
    const bool to_disk = mapping == ForceMapping::sphere_to_disk;
    DemSystem sys;
    sys.gravity = {0.0, -g};
    add_square_lattice(sys.particles, 0.0, 0.0, 12, 8, d, 2600.0);  // 3 x 2 cells
    for (std::size_t i = 0; i < sys.particles.size(); ++i) {
      sys.particles.vx[i] = 0.05 * std::sin(1.3 * i);
      sys.particles.vy[i] = 0.04 * std::cos(0.7 * i);
      sys.particles.omega[i] = 150.0 * std::sin(0.9 * i + 0.2);
    }
    sys.particles.update_derived();
    double witness_a = 0;  // Model A's largest |F_x| of the pressure force on a disk with the same p'
    std::vector<double> fx_p, fy_p;
    Fluid fluid;
    for (FluidModel model : {FluidModel::A, FluidModel::B}) {
      FluidParams fp = grid(-4 * d, -4 * d, 20 * d, 16 * d, 5, 4);  // cells of 4 d
      fp.model = model;
      fluid.initialize(fp, g);
      FluidState& s = fluid.state;
      std::fill(s.u.begin(), s.u.end(), 0.3);
      std::fill(s.v.begin(), s.v.end(), -0.1);
      for (long j = 0; j < s.ny; ++j)
        for (long i = 0; i < s.nx; ++i) s.p[s.cell(i, j)] = gx_p * s.cell_x(i) + gy_p * s.cell_y(j);
      Coupling cpl;
      cpl.params.mapping = mapping;
      cpl.params.magnus = false;  // the pressure force alone in external.fx/fy
      cpl.map_particles_to_fluid(sys, fluid);
      cpl.fluid_forces_on_particles(sys, fluid);
      if (model == FluidModel::A) {
        for (double f : sys.external.fx) witness_a = std::max(witness_a, std::fabs(f));
      } else {
        fx_p = sys.external.fx;
        fy_p = sys.external.fy;
      }
    }
    // Model B, Magnus on, in the coupling's order: porosity, forces, cell drag fields from them.
    Coupling cpl;
    cpl.params.mapping = mapping;
    // The law at each disk's own slip in these packed cells (the drained interaction has its own
    // test in test_fluid_regimes.cpp).
    cpl.params.drained_darcy = false;
    cpl.map_particles_to_fluid(sys, fluid);
    cpl.fluid_forces_on_particles(sys, fluid);
    cpl.map_particles_to_fluid(sys, fluid);
    const FluidState& s = fluid.state;
    const double vcell = s.dx * s.dy;
    double worst_p = 0, worst_law = 0, worst_drag = 0, worst_mag = 0, worst_arch = 0, worst_total = 0, arch_ratio = 0;
    for (long j = 0; j < s.ny; ++j)
      for (long ic = 0; ic < s.nx; ++ic) {
        const std::size_t c = s.cell(ic, j);
        double ddx = 0, ddy = 0, lawx = 0, lawy = 0, mx = 0, my = 0, ay = 0, vdisk = 0, scale_sum = 0;
        for (std::size_t i = 0; i < sys.particles.size(); ++i) {
          if (fluid.cell_index_at(sys.particles.x[i], sys.particles.y[i]) != static_cast<long>(c)) continue;
          const double r = sys.particles.radius[i], m = disk_mass(r, sys.particles.density[i]), vs = sphere_volume(2 * r);
          const double sc = to_disk ? 1.5 / (2 * r) : 1.0;
          // The pressure force: Archimedes only.
          const double arch = sc * vs * fluid.hydrostatic_density(sys.particles.y[i]) * g;
          worst_p = std::max({worst_p, std::fabs(fx_p[i]) / arch, std::fabs(fy_p[i] - arch) / arch});
          // Drag on the disk (the implicit rate at the current velocity) and from the law over eps.
          const double wx = 0.3 - sys.particles.vx[i], wy = -0.1 - sys.particles.vy[i];
          ddx += sys.external.drag_rate[i] * m * (sys.external.ux[i] - sys.particles.vx[i]);
          ddy += sys.external.drag_rate[i] * m * (sys.external.uy[i] - sys.particles.vy[i]);
          const double k = drag_ergun_wen_yu(fluid.params.properties, s.eps[c], 2 * r, std::hypot(wx, wy)) / s.eps[c];
          lawx += sc * k * vs * wx;
          lawy += sc * k * vs * wy;
          mx += sys.external.fx[i] - fx_p[i];
          my += sys.external.fy[i] - fy_p[i];
          ay += fy_p[i];
          vdisk += kPi * r * r;
          scale_sum += sc * vs;
        }
        if (vdisk == 0) continue;
        const double scale = std::hypot(ddx, ddy), mscale = std::hypot(mx, my);
        worst_law = std::max(worst_law, std::hypot(ddx - lawx, ddy - lawy) / scale);
        // The fluid's share of each part (the force on the fluid, the negative of f_pf).
        const double rx = s.beta[c] * (s.vbar_x[c] - 0.3) * vcell, ry = s.beta[c] * (s.vbar_y[c] + 0.1) * vcell;
        const double mrx = -s.fx_extra[c] * vcell, mry = -s.fy_extra[c] * vcell;
        const double ary = -(1 - s.eps[c]) * fluid.hydrostatic_density(s.cell_y(j)) * g * vcell;
        const double ratio = to_disk ? vdisk / ((1 - s.eps[c]) * vcell) : 1.0;
        worst_drag = std::max(worst_drag, std::hypot(ddx + ratio * rx, ddy + ratio * ry) / scale);
        worst_mag = std::max(worst_mag, std::hypot(mx + ratio * mrx, my + ratio * mry) / mscale);
        if (to_disk) {
          worst_arch = std::max(worst_arch, std::fabs(ay + ratio * ary) / ay);
          const double tx = ddx + mx + ratio * (rx + mrx), ty = ddy + my + ay + ratio * (ry + mry + ary);
          worst_total = std::max(worst_total, std::hypot(tx, ty) / std::hypot(ddx + mx, ddy + my + ay));
        } else {
          arch_ratio = ay / -ary;  // sum V_s rho_h g / ((1 - eps_3D) rho_h g V_cell)
        }
      }
    const char* name = to_disk ? "sphere_to_disk" : "conservative";
    WARN("Model B force balance, " << name << ": pressure force vs Archimedes " << worst_p << " (Model A with the same p': |F_x| up to "
         << witness_a << " N/m); disk drag vs law/eps " << worst_law << "; disks vs reaction: drag " << worst_drag << ", Magnus "
         << worst_mag << ", Archimedes " << (to_disk ? worst_arch : arch_ratio)
         << (to_disk ? " (disks vs ratio x closed form), total " : " (conservative: the spheres' sum over the closed form), total ")
         << worst_total);
    CHECK(worst_p < 1e-12);
    CHECK(witness_a > 0.5 * kPi * 0.25 * d * d * gx_p * (to_disk ? 1.0 : d * 2.0 / 3.0));  // p' is really there
    CHECK(worst_law < 1e-6);
    CHECK(worst_drag < 1e-6);
    CHECK(worst_mag < 1e-6);
    if (to_disk) {
      CHECK(worst_arch < 1e-6);
      CHECK(worst_total < 1e-6);
    }
  }
}

// =============================================================================================
// Issue 13: the fluid regimes (docs/fluid.md, "Regimes"). The tests above run the default (auto:
// every cell of a packed bed or block is drained there, open water dynamic); here hydrostatic rest
// (a), the fixed bed's Ergun drop and the seepage test's Ergun / Table 1 conductivity, each in
// Models A and B, run in every regime with the same bounds.
namespace {
struct BedDrop {
  double U = 0, dpdy = 0, ergun = 0, change = 1;
  long steps = 0;
};
// The fixed bed of "fixed bed" / "Model B fixed bed" (uniform eps = 0.4, d50 grains at rest, upward
// flow from the bottom's excess pressure at 1 g, 40 x 8 cells over 2 x 0.2 m) to steady state.
BedDrop fixed_bed_drop(FluidModel model, FluidRegime regime, double re_target) {
  const double eps = 0.4, d = kD50, H = 0.2, g = kStandardGravity;
  const double A = 150.0 * (1 - eps) * (1 - eps) * kMu / (eps * eps * eps * d * d);
  const double B = 1.75 * (1 - eps) * kRhoF / (eps * eps * eps * d);
  const double U_target = re_target * kMu / (kRhoF * d);
  FluidParams fp = grid(-1.0, 0.0, 2.0, H, 40, 8);
  fp.boundary[kBottom].excess_pressure = (A * U_target + B * U_target * U_target) * H;
  fp.model = model;
  fp.regime.regime = regime;
  Fluid fluid;
  fluid.initialize(fp, g);
  FluidState& s = fluid.state;
  std::fill(s.eps.begin(), s.eps.end(), eps);
  s.eps_old = s.eps;
  const double over_eps = model == FluidModel::B ? 1.0 / eps : 1.0;
  std::vector<double> prev = s.v;
  BedDrop out;
  for (; out.steps < 5000 && out.change > 1e-12; ++out.steps) {
    for (long j = 0; j < s.ny; ++j)
      for (long i = 0; i < s.nx; ++i) {
        const double uc = 0.5 * (s.u[s.uface(i, j)] + s.u[s.uface(i + 1, j)]);
        const double vc = 0.5 * (s.v[s.vface(i, j)] + s.v[s.vface(i, j + 1)]);
        s.beta[s.cell(i, j)] = (1 - eps) * drag_ergun_wen_yu(fluid.params.properties, eps, d, std::hypot(uc, vc)) * over_eps;
      }
    fluid.step(0.01);
    out.change = 0;
    for (std::size_t k = 0; k < prev.size(); ++k) out.change = std::max(out.change, std::fabs(s.v[k] - prev[k]));
    out.change /= std::max(max_abs(s.v), 1e-300);
    prev = s.v;
  }
  const long ic = s.nx / 2;
  out.U = eps * s.v[s.vface(ic, s.ny / 2)];
  out.dpdy = (s.p[s.cell(ic, s.ny - 2)] - s.p[s.cell(ic, 1)]) / ((s.ny - 3) * s.dy);
  out.ergun = A * out.U + B * out.U * out.U;
  return out;
}
}  // namespace

TEST_CASE("every fluid regime: hydrostatic rest (a), the fixed bed's Ergun drop and seepage's conductivity (Models A and B)",
          "[verification][seepage][modelB]") {
  const OneOmpThread one_thread;
  std::string report = "fluid regimes (auto, dynamic, drained) x (Model A, B):\n";
  for (FluidRegime regime : {FluidRegime::automatic, FluidRegime::dynamic, FluidRegime::drained}) {
    for (FluidModel model : {FluidModel::A, FluidModel::B}) {
      const char* m = model == FluidModel::B ? "B" : "A";
      // Hydrostatic rest (a): the bounds of "hydrostatic rest (a)" and "Model B hydrostatic rest".
      const auto run = fixed_block_at_rest(model, regime);
      double worst = 0;
      for (std::size_t i = 0; i < run->sys.particles.size(); ++i) {
        const double r = run->sys.particles.radius[i];
        const double b = kPi * r * r * run->fluid.hydrostatic_density(run->sys.particles.y[i]) * run->g;
        worst = std::max({worst, std::fabs(run->sys.external.fy[i] - b) / b, std::fabs(run->sys.external.fx[i]) / b});
      }
      char line[400];
      std::snprintf(line, sizeof line,
                    "  %s, Model %s: hydrostatic rest: max fluid speed %.2e m/s, max |p'| %.2e Pa, mass residual %.1e, "
                    "buoyancy %.1e; fixed bed -dp/dy / Ergun at Re 1, 30, 300:",
                    fluid_regime_name(regime), m, run->max_speed, run->max_p, run->max_res, worst);
      report += line;
      CHECK(run->max_speed < 1e-9);
      CHECK(run->max_p < 1.0);
      CHECK(run->max_res < 1e-10);
      CHECK(worst < 1e-9);
      // The fixed bed: "fixed bed" / "Model B fixed bed"'s bounds (2 % of Ergun; Re within 5 %).
      for (double re : {1.0, 30.0, 300.0}) {
        const BedDrop b = fixed_bed_drop(model, regime, re);
        std::snprintf(line, sizeof line, " %.4f (%ld steps)", -b.dpdy / b.ergun, b.steps);
        report += line;
        REQUIRE(b.change <= 1e-12);
        CHECK(-b.dpdy == Approx(b.ergun).epsilon(0.02));
        CHECK(kRhoF * b.U * kD50 / kMu == Approx(re).epsilon(0.05));
      }
      report += "\n";
    }
  }
  // Seepage through the periodic deposit at e_2D = 0.27 on 52 mm cells, the bounds of the seepage
  // test (which runs auto on both grids): dynamic and drained here.
  const double Lx = 0.728, Ly = 0.364, e_target = 0.27, p_b = 0.173;
  const Packing pk = periodic_packing(Lx, Ly, e_target, 1, true);
  REQUIRE(pk.max_overlap < 1e-5);
  DemSystem bed;
  add_periodic_bed(bed.particles, pk, Lx, Ly, 2600.0);
  for (FluidRegime regime : {FluidRegime::dynamic, FluidRegime::drained}) {
    for (FluidModel model : {FluidModel::A, FluidModel::B}) {
      const Seepage r = seepage_test(bed.particles, Lx, Ly, 14, 7, 1, p_b, model, regime);
      report += std::string("  seepage, ") + fluid_regime_name(regime) + ", Model " + (model == FluidModel::B ? "B" : "A") +
                ": " + describe(r) + "\n";
      CHECK(std::fabs(r.e2 - e_target) <= 0.005);
      CHECK(r.re_sup <= 1.0);
      CHECK(r.re_sup > 0.01);
      CHECK(r.K == Approx(r.K_ergun).epsilon(0.05));
      CHECK(r.K >= 0.99 * r.k_harm);
      CHECK(r.K <= 1.01 * r.k_arith);
      CHECK(r.local < 5e-3);
      CHECK(r.f_ratio == Approx(r.f_ratio_expected).epsilon(0.02));
      CHECK(r.i_c == Approx(r.i_c_equal).epsilon(0.05));
      CHECK(r.floor_hits == 0);
    }
  }
  WARN(report);
}
