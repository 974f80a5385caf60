// Verification of the fluid regimes (issue 13, "Verification"; docs/fluid.md, "Regimes"): the
// inertia weight and the drained pore water's share (fluid/fluid_regime.hpp), a rigid saturated
// block moved by the box, the shear-wave speed of a drained layer, a dense block entering open
// water, Terzaghi consolidation against an impervious bottom, each fluid boundary kind, and the
// issue's item-8 column through run_coupled.
//
// Units: SI; disks of unit thickness (mass rho pi r^2, forces per metre); the fluid grid is one
// metre thick, so a cell's volume is dx dy x 1 m.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "core/constants.hpp"
#include "core/error.hpp"
#include "coupling/coupling.hpp"
#include "coupling/porosity_mapping.hpp"
#include "fluid/fluid.hpp"
#include "fluid/fluid_regime.hpp"
#include "fluid_test_helpers.hpp"
#include "integrate/dem_system.hpp"
#include "scene/coupled_run.hpp"
#include "walls/wall.hpp"

using namespace mhslide;
using mhslide::testing::add_hex_block;
using mhslide::testing::add_square_lattice;
using mhslide::testing::max_abs;
using Catch::Detail::Approx;
using mhslide::testing::OneOmpThread;

namespace {

constexpr double kRhoS = 2600.0;  // Table 1 grains
constexpr double kRhoF = 1000.0;  // Table 1 water
constexpr double kD = 7.6e-3;     // d50
constexpr double kG1000 = 1000.0 * kStandardGravity;

// A linear-elastic version of the study's contact (plastic ratio 1: loading and unloading along
// K_n), so that a skeleton's modulus and wave speed do not depend on its load history.
UnbondedJiangParams elastic_law(double kn, double ks, double damping_ratio) {
  UnbondedJiangParams p;
  p.normal_stiffness = kn;
  p.shear_stiffness = ks;
  p.plastic_ratio = 1.0;
  p.normal_damping_ratio = damping_ratio;
  p.shear_damping_ratio = damping_ratio;
  p.friction = 0.5;
  p.rolling_width_ratio = 0.5;
  return p;
}


// The disks' own mass and their inertial mass with the riding pore water, sum m and sum m/f.
void disk_masses(const DemSystem& sys, double& own, double& inertial) {
  own = inertial = 0;
  const auto& f = sys.external.inertia_factor;
  for (std::size_t i = 0; i < sys.particles.size(); ++i) {
    own += sys.particles.mass[i];
    inertial += sys.particles.mass[i] / (f.size() == sys.particles.size() ? f[i] : 1.0);
  }
}

double smoothstep(double s) {
  s = std::clamp(s, 0.0, 1.0);
  return s * s * (3.0 - 2.0 * s);
}

}  // namespace

// =============================================================================================
TEST_CASE("fluid regime: the inertia weight and the drained pore water's share", "[unit]") {
  // fluid_inertia_weight: 0 at and below drained_porosity (0.60), 1 at and above dynamic_porosity
  // (0.90), a C1 smoothstep between: continuous, monotone, zero slope at both ends.
  const FluidRegimeParams a;  // auto, the defaults
  REQUIRE(a.regime == FluidRegime::automatic);
  for (double e : {0.0, 0.25, 0.4, 0.599999, 0.6}) CHECK(fluid_inertia_weight(a, e) == 0.0);
  for (double e : {0.9, 0.900001, 0.95, 1.0}) CHECK(fluid_inertia_weight(a, e) == 1.0);
  CHECK(fluid_inertia_weight(a, 0.75) == Approx(0.5).margin(1e-15));  // the smoothstep's midpoint
  // Monotone and Lipschitz over a sweep of 1e-5 steps: no step rises by more than the smoothstep's
  // largest slope (1.5/(0.9 - 0.6) = 5) times the step, so nothing jumps.
  double prev = fluid_inertia_weight(a, 0.0), worst_rise = 0, worst_fall = 0;
  for (long k = 1; k <= 100000; ++k) {
    const double w = fluid_inertia_weight(a, k * 1e-5);
    worst_rise = std::max(worst_rise, w - prev);
    worst_fall = std::max(worst_fall, prev - w);
    prev = w;
  }
  CHECK(worst_fall == 0.0);
  CHECK(worst_rise <= 5.0 * 1e-5 * (1 + 1e-9));
  CHECK(worst_rise >= 4.99 * 1e-5);  // the sweep did pass the band's middle
  // Zero slope at both ends: the one-sided difference quotient over h is 3 h/0.09 (smoothstep
  // 3 s^2 - 2 s^3 with s = h/0.3), below 1e-4 of the largest slope at h = 1e-6.
  for (double h : {1e-6, 1e-7}) {
    const double left = fluid_inertia_weight(a, 0.6 + h) / h, right = (1.0 - fluid_inertia_weight(a, 0.9 - h)) / h;
    CHECK(left < 1e-4 * 5.0 * (h / 1e-6));
    CHECK(right < 1e-4 * 5.0 * (h / 1e-6));
    CHECK(left == Approx(3.0 * h / 0.09).epsilon(1e-3));
  }
  // A narrower band, named options: the ends move with them.
  FluidRegimeParams b;
  b.drained_porosity = 0.5;
  b.dynamic_porosity = 0.7;
  CHECK(fluid_inertia_weight(b, 0.5) == 0.0);
  CHECK(fluid_inertia_weight(b, 0.6) == Approx(0.5).margin(1e-15));
  CHECK(fluid_inertia_weight(b, 0.7) == 1.0);
  // dynamic: 1 everywhere; drained: 0 wherever there is solid, 1 in a cell without (eps = 1).
  FluidRegimeParams dyn, drn;
  dyn.regime = FluidRegime::dynamic;
  drn.regime = FluidRegime::drained;
  for (double e : {0.3, 0.6, 0.75, 0.95, 1.0}) CHECK(fluid_inertia_weight(dyn, e) == 1.0);
  for (double e : {0.3, 0.6, 0.75, 0.95, 1.0 - 1e-12}) CHECK(fluid_inertia_weight(drn, e) == 0.0);
  CHECK(fluid_inertia_weight(drn, 1.0) == 1.0);
  CHECK(parse_fluid_regime("auto") == FluidRegime::automatic);
  CHECK(parse_fluid_regime("drained") == FluidRegime::drained);
  CHECK(parse_fluid_regime("dynamic") == FluidRegime::dynamic);
  CHECK_THROWS_AS(parse_fluid_regime("undrained"), std::invalid_argument);

  // drained_added_mass_density: (1 - w) eps_3D rho_f over the cell's solid fraction, so that over the
  // cell's solid area it sums to the cell's drained pore water (1 - w) eps_3D rho_f A_cell.
  for (double eps2 : {0.1, 0.2146, 0.5, 0.8}) {
    const double solid = 1 - eps2, eps3 = porosity_3d_from_2d(eps2);
    for (double w : {0.0, 0.3, 0.999}) {
      const double amd = drained_added_mass_density(w, eps3, solid, 1000.0);
      CHECK(amd * solid == Approx((1 - w) * eps3 * 1000.0).epsilon(1e-14));
    }
    CHECK(drained_added_mass_density(1.0, eps3, solid, 1000.0) == 0.0);
  }
  CHECK(drained_added_mass_density(0.0, 1.0, 0.0, 1000.0) == 0.0);  // no solid: nothing rides

  // Through the coupling: cells of 4 d holding 16, 10, 8, 5, 0 and 16 disks of a square lattice's
  // sites (eps_3D 0.403, 0.706, 0.789, 0.896, 1, 0.403: both ends of the band and inside it), every
  // disk inside one cell. Per cell the riding water sum m_i (1/f_i - 1) (f_i the disks' inertia
  // factor after fluid_forces_on_particles) must be (1 - w(eps_3D)) eps_3D rho A_cell, to the
  // round-off of the exact overlap areas of disks that touch a cell face (1e-10 measured; 1e-9).
  const long counts[6] = {16, 10, 8, 5, 0, 16};
  for (FluidRegime regime : {FluidRegime::automatic, FluidRegime::drained, FluidRegime::dynamic}) {
    DemSystem sys;
    sys.gravity = {0.0, -kStandardGravity};
    const double h = 4 * kD;
    uint64_t id = 1;
    for (long c = 0; c < 6; ++c) {
      const long ci = c % 3, cj = c / 3;
      for (long k = 0; k < counts[c]; ++k)
        sys.particles.add(id++, ci * h + (k % 4 + 0.5) * kD, cj * h + (k / 4 + 0.5) * kD, 0.5 * kD, kRhoS);
    }
    sys.particles.update_derived();
    Fluid fluid;
    FluidParams fp = mhslide::testing::water_grid(0.0, 0.0, 3 * h, 2 * h, 3, 2);
    fp.regime.regime = regime;
    fluid.initialize(fp, kStandardGravity);
    Coupling cpl;
    cpl.fluid_forces_on_particles(sys, fluid);
    cpl.map_particles_to_fluid(sys, fluid);
    cpl.fluid_forces_on_particles(sys, fluid);
    const FluidState& s = fluid.state;
    std::vector<double> riding(6, 0.0);
    for (std::size_t i = 0; i < sys.particles.size(); ++i) {
      const long c = fluid.cell_index_at(sys.particles.x[i], sys.particles.y[i]);
      riding[c] += sys.particles.mass[i] * (1.0 / sys.external.inertia_factor[i] - 1.0);
    }
    std::string line = std::string("regime ") + fluid_regime_name(regime) + ": cell eps_3D, w, riding/expected:";
    for (long c = 0; c < 6; ++c) {
      const double w = fluid_inertia_weight(fp.regime, s.eps[c]);
      const double expected = regime == FluidRegime::dynamic ? 0.0 : (1 - w) * s.eps[c] * s.rho[c] * s.dx * s.dy;
      char buf[120];
      std::snprintf(buf, sizeof buf, " (%.3f, %.3f, %.6g/%.6g)", s.eps[c], w, riding[c], expected);
      line += buf;
      CHECK(riding[c] == Approx(expected).epsilon(1e-9).margin(1e-15));
    }
    WARN(line);
    if (regime == FluidRegime::automatic) {  // the cells really sample the band
      CHECK(s.eps[0] < 0.6);
      CHECK(s.eps[1] > 0.6);
      CHECK(s.eps[1] < 0.9);
      CHECK(s.eps[3] < 0.9);
      CHECK(s.eps[4] == 1.0);
    }
  }
}

// ---------------------------------------------------------------------------------------------
namespace {
// The coupled loop of run_coupled by hand (map, fluid step, forces once per n_c DEM steps), with a
// hook before every DEM step (wall velocities) and after it (measures).
struct HandCoupled {
  DemSystem& sys;
  Fluid* fluid;
  Coupling* cpl;
  long nc;
  long since = 0;
  long fluid_steps = 0;
  void start() {
    if (!fluid) return;
    cpl->map_particles_to_fluid(sys, *fluid);
    fluid->state.eps_old = fluid->state.eps;  // from rest: no porosity change yet
    cpl->fluid_forces_on_particles(sys, *fluid);
  }
  // One DEM step; true if a fluid step followed it.
  bool step() {
    sys.advance(1);
    if (!fluid || ++since < nc) return false;
    cpl->map_particles_to_fluid(sys, *fluid);
    fluid->step(static_cast<double>(since) * sys.dt());
    cpl->fluid_forces_on_particles(sys, *fluid);
    since = 0;
    ++fluid_steps;
    return true;
  }
};

// Displacement and velocity of a motion that starts at rest with acceleration a0 smoothstep(t/T)
// (a C1 ramp, so the block's lowest modes are barely excited) and holds a0 after T.
struct RampedAcceleration {
  double a0, T;
  double acc(double t) const { return a0 * smoothstep(t / T); }
  double vel(double t) const {
    if (t >= T) return a0 * (0.5 * T + (t - T));
    const double s = t / T;
    return a0 * T * (s * s * s - 0.5 * s * s * s * s);
  }
  double disp(double t) const {
    if (t >= T) return a0 * (0.15 * T * T + 0.5 * T * (t - T) + 0.5 * (t - T) * (t - T));
    const double s = t / T;
    return a0 * T * T * (0.25 * s * s * s * s - 0.1 * s * s * s * s * s);
  }
};

struct Push {
  double m_disks = 0, m_inertial = 0, m_inertial_end = 0, m_pore = 0, force = 0, p_max = 0, nc = 0, dt = 0, max_disp = 0;
  double phi2_over_phi3 = 0, eps3 = 0, beta = 0;
  std::vector<double> t, F, U;  // samples: time, wall force on the block, the fluid's mean x-velocity
};

// A 12 x 12 square lattice of touching d50 disks filling a box of four walls [0, 12 d]^2 (no
// overlaps at rest), gravity 0, soft linear contacts (K_n 6e7 N/m, r = 0.1), the fluid grid the
// box's 3 x 3 cells of 4 d (every cell holds 16 whole disks: eps_2D = 1 - pi/4, eps_3D = 0.403),
// all sides at static pressure. The walls move with the ramped acceleration; the result is the
// mean over [w0, w1] of the walls' horizontal force on the block.
Push push_block(bool fluid_on, FluidRegime regime, double a0, double ramp, double t_end, double w0, double w1,
                double sample_every = 0) {
  DemSystem sys;
  sys.settings.threads = 1;
  sys.settings.jiang = elastic_law(6e7, 4e7, 0.1);
  sys.gravity = {0.0, 0.0};
  const long n = 12;
  const double L = n * kD;
  add_square_lattice(sys.particles, 0.0, 0.0, n, n, kD, kRhoS);
  sys.walls = make_box_walls(0.0, L, 0.0, L, true);
  sys.initialize();
  Fluid fluid;
  Coupling cpl;
  FluidParams fp = mhslide::testing::water_grid(0.0, 0.0, L, L, 3, 3);
  fp.regime.regime = regime;
  fp.max_excess_pressure = 1e6;  // (the default bound 2 rho_s |g| H is 0 at zero gravity)
  if (fluid_on) fluid.initialize(fp, 0.0);
  Push out;
  out.dt = sys.dt();
  CoupledRunParams defaults;
  out.nc = static_cast<double>(choose_coupling_interval(defaults, sys.dt()));  // run_coupled's n_c
  HandCoupled run{sys, fluid_on ? &fluid : nullptr, &cpl, static_cast<long>(out.nc)};
  run.start();
  // The masses at rest (every disk inside one cell); at the end the block has moved 1/60 of a
  // cell and the edge cells' caps beyond the grid change the riding water by 0.2 % (reported).
  disk_masses(sys, out.m_disks, out.m_inertial);
  if (fluid_on) out.m_pore = fluid.total_mass();
  const RampedAcceleration motion{a0, ramp};
  double sum = 0, next_sample = 0;
  long count = 0;
  const long steps = static_cast<long>(std::llround(t_end / sys.dt()));
  for (long k = 0; k < steps; ++k) {
    const double t = sys.time, dt = sys.dt();
    const double vw = (motion.disp(t + dt) - motion.disp(t)) / dt;  // the walls land on x_w(t + dt)
    for (auto& w : sys.walls) w.velocity = {vw, 0.0};
    run.step();
    double fx = 0;
    for (const auto& w : sys.walls) fx -= w.reaction.x;
    if (sys.time >= w0 && sys.time <= w1) {
      sum += fx;
      ++count;
    }
    if (fluid_on) out.p_max = std::max(out.p_max, max_abs(fluid.state.p));
    if (sample_every > 0 && sys.time >= next_sample) {
      next_sample += sample_every;
      out.t.push_back(sys.time);
      out.F.push_back(fx);
      double u = 0;
      if (fluid_on) {
        for (double v : fluid.state.u) u += v;
        u /= static_cast<double>(fluid.state.u.size());
      }
      out.U.push_back(u);
    }
  }
  out.force = sum / static_cast<double>(count);
  out.max_disp = motion.disp(t_end);
  double own_end = 0;
  disk_masses(sys, own_end, out.m_inertial_end);
  if (fluid_on) {
    out.eps3 = fluid.state.eps[4];
    out.beta = fluid.state.beta[4];
    out.phi2_over_phi3 = (kPi / 4) / (1 - out.eps3);
  }
  return out;
}
}  // namespace

TEST_CASE("drained regime: a rigid saturated block moved by the box needs (m_disks + m_pore) a", "[verification]") {
  const OneOmpThread one_thread;
  // The walls accelerate the block at a = 1 m/s^2 (smoothstep ramp over 10 ms, about five periods of
  // the block's lowest mode, 2 ms), held to 35 ms: displacement 5e-4 m, 1/60 of a cell, so every
  // cell keeps eps_3D = 0.403 (drained: w = 0 under auto). The mean force over 15-35 ms (after the
  // ramp) against (sum m_disk + sum_cells eps_3D rho A) a. Expected departures: the pore water moves
  // with the disks' mean velocity of the last fluid step, so the disks feel the drag of a slip
  // a t (0 <= t < dt_f), beta a dt_f/2 per volume, 2e-5 of rho_mix a here; the block's residual
  // oscillation after a C1 ramp of five periods (the fluid-off control measures both window and
  // measure: it must give m_disks a). 1 % is the bound.
  const double a = 0.1, ramp = 0.010, t_end = 0.035, w0 = 0.015, w1 = 0.035;
  const Push off = push_block(false, FluidRegime::automatic, a, ramp, t_end, w0, w1);
  const Push aut = push_block(true, FluidRegime::automatic, a, ramp, t_end, w0, w1);
  const Push drn = push_block(true, FluidRegime::drained, a, ramp, t_end, w0, w1);
  for (const Push* r : {&aut, &drn}) {
    const double expected = (r->m_disks + r->m_pore) * a;
    WARN("rigid block, " << (r == &aut ? "auto" : "drained") << ": n_c " << r->nc << ", dt " << r->dt << " s, m_disks "
         << r->m_disks << " kg/m, m_pore " << r->m_pore << " kg/m (sum m/f - sum m: " << r->m_inertial - r->m_disks
         << " at rest, " << r->m_inertial_end - r->m_disks << " at the end), eps_3D " << r->eps3 << "; mean wall force " << r->force << " N/m against (m_d + m_pore) a = " << expected
         << " N/m (ratio " << r->force / expected << "); max |p'| " << r->p_max << " Pa; beta dt_f/(2 rho_mix) = "
         << r->beta * r->nc * r->dt / (2 * (r->m_disks + r->m_pore) / (12 * kD * 12 * kD)));
    CHECK(r->force == Approx(expected).epsilon(0.01));
    // The drained water moves with the block: it needs no pressure (a gradient accelerating it alone
    // would take rho_f a L = 9 Pa across the block).
    CHECK(r->p_max < 1.0);
    // The coupling's riding water is exactly the cells' pore water (every disk inside one cell).
    CHECK(r->m_inertial - r->m_disks == Approx(r->m_pore).epsilon(1e-9));
  }
  WARN("rigid block, fluid off: mean wall force " << off.force << " N/m against m_d a = " << off.m_disks * a
       << " N/m (ratio " << off.force / (off.m_disks * a) << "); the pore water adds " << aut.m_pore / aut.m_disks
       << " of the disks' mass; max wall displacement " << off.max_disp << " m");
  CHECK(off.force == Approx(off.m_disks * a).epsilon(0.01));
}

TEST_CASE("dynamic regime: the same rigid block carries its pore water through the drag", "[verification]") {
  const OneOmpThread one_thread;
  // The block of the drained test in the dynamic regime (the fluid keeps its own inertia in every
  // cell). The block's sides are open (p' = 0) and its porosity uniform, so no pressure gradient
  // accelerates the pore water: only the drag does (the drag-only reference below holds to 1e-4;
  // the 0.18 Pa of p' reported appear in one step at t = 0.16 ms, when the disks that touch the
  // cell faces first move: the overlap area of a sliver of 1e-16 m is 6e-15 m^2 off (acos(h/r)
  // near 1 in disk_cap_area), 3e-11 of a cell's porosity, times K_f/eps), with the relaxation
  // time tau = eps rho/beta = 0.175 s for d50 at eps_3D 0.403 (the omega tau problem: the
  // box's motion must last longer than tau before the water follows). Reference: the water's
  // velocity U from eps rho dU/dt = beta(|V - U|) (V - U) (the cells' Ergun beta, V the block's
  // velocity; RK4), and the walls' force F_ref = m_d a + (phi_2D/phi_3D) M_w dU/dt: the disks
  // receive phi_2D/phi_3D = 1.316 times the drag's reaction on the fluid (the sphere_to_disk
  // mapping, test "force balance"), so the water costs up to 1.316 M_w a once it follows, not M_w a.
  // a = 1e-3 m/s^2 (ramp 10 ms) for 0.2 s: displacement 2e-5 m (the porosity of the grid's edge
  // column changes with the displacement^1.5: at 6e-4 m it drew 15 % more water in from the left).
  // Tolerance 1 % of m_d a per 10 ms window: the reference leaves out the drag's lag of one fluid
  // step (dt_f/tau = 7e-5), the edge column's porosity change (1e-5) and the block's residual modes
  // (averaged over the window).
  const double a = 1e-3, ramp = 0.010, t_end = 0.2;
  const Push dyn = push_block(true, FluidRegime::dynamic, a, ramp, t_end, 0.15, 0.2, 1e-3);
  const RampedAcceleration motion{a, ramp};
  const double eps = dyn.eps3, r = dyn.phi2_over_phi3, Mw = dyn.m_pore, md = dyn.m_disks;
  const FluidProperties water{kRhoF, 1e-3};
  auto dudt = [&](double t, double U) {
    const double V = motion.vel(t), w = std::fabs(V - U);
    return (1 - eps) * drag_ergun_wen_yu(water, eps, kD, w) / (eps * kRhoF) * (V - U);
  };
  std::vector<double> Fref(dyn.t.size());
  double U = 0, t = 0;
  const double h = 1e-5;
  for (std::size_t k = 0; k < dyn.t.size(); ++k) {
    while (t < dyn.t[k] - 0.5 * h) {
      const double k1 = dudt(t, U), k2 = dudt(t + h / 2, U + h / 2 * k1), k3 = dudt(t + h / 2, U + h / 2 * k2),
                   k4 = dudt(t + h, U + h * k3);
      U += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
      t += h;
    }
    Fref[k] = md * motion.acc(t) + r * Mw * dudt(t, U);
  }
  std::string table = "dynamic rigid block (a = 1e-3 m/s^2, tau = eps rho/beta = " +
                      std::to_string(eps * kRhoF / dyn.beta) + " s): t [s], wall force / (m_d a), reference; drained's " +
                      std::to_string((md + Mw) / md) + " at all times\n";
  double worst = 0, early = 0;
  for (double tc : {0.02, 0.05, 0.1, 0.15, 0.19}) {
    double f = 0, fr = 0;
    long n = 0;
    for (std::size_t k = 0; k < dyn.t.size(); ++k)
      if (std::fabs(dyn.t[k] - tc) <= 0.005) {
        f += dyn.F[k];
        fr += Fref[k];
        ++n;
      }
    REQUIRE(n >= 9);
    char line[120];
    std::snprintf(line, sizeof line, "  %.3f  %.4f  %.4f\n", tc, f / n / (md * a), fr / n / (md * a));
    table += line;
    worst = std::max(worst, std::fabs(f - fr) / (md * a * n));
    if (tc == 0.02) early = f / n;
  }
  WARN(table << "max |p'| " << dyn.p_max << " Pa; (m_d + 1.316 M_w)/m_d = " << (md + r * Mw) / md
             << "; worst |F - F_ref|/(m_d a) " << worst);
  CHECK(worst < 0.01);
  // Early on (t = tau/9) the water has not followed: the block needs far less than (m_d + M_w) a.
  CHECK(early < md * a + 0.25 * Mw * a);
}

// ---------------------------------------------------------------------------------------------
namespace {
// A hexagonal layer of 40 x 12 d50 disks (0.308 x 0.080 m) in a box of frictional walls (floor and
// sides), soft linear contacts (K_n 6e7 N/m, K_s 4e7 N/m, r = 0.02), settled at 100 g under static
// buoyancy (sea level at the layer's top) with local damping, then at rest with no local damping.
struct Layer {
  DemSystem sys;
  double width = 0, height = 0, g = 100.0 * kStandardGravity;
  double settle_speed = 0;  // largest disk speed after settling
};
Layer settled_layer() {
  Layer L;
  DemSystem& sys = L.sys;
  sys.settings.threads = 1;
  sys.settings.jiang = elastic_law(6e7, 4e7, 0.02);
  sys.gravity = {0.0, -L.g};
  const long per_row = 40, rows = 12;
  add_hex_block(sys.particles, 0.0, 0.0, per_row, rows, kD, kRhoS);
  L.width = (per_row + 0.5) * kD;
  L.height = kD * (1.0 + (rows - 1) * std::sqrt(3.0) / 2.0);
  sys.walls = make_box_walls(0.0, L.width, 0.0, 2 * L.height, false);
  sys.buoyancy.enabled = true;
  sys.buoyancy.sea_level = L.height;
  sys.settings.local_damping = 0.7;
  sys.initialize();
  sys.advance(8000);
  sys.settings.local_damping = 0.0;
  for (std::size_t i = 0; i < sys.particles.size(); ++i) {
    L.settle_speed = std::max(L.settle_speed, std::hypot(sys.particles.vx[i], sys.particles.vy[i]));
    sys.particles.vx[i] = sys.particles.vy[i] = sys.particles.omega[i] = 0.0;
  }
  sys.time = 0.0;
  return L;
}

struct Resonance {
  double period = 0;        // of the layer's lowest mode, s (from the zero crossings)
  long crossings = 0;
  double m_disks = 0, m_inertial = 0, m_pore = 0, modal_ratio = 0;  // sum m, sum m/f, pore water; modal m/(m/f)
  double rot_over_trans = 0;  // largest rotational over largest translational kinetic energy
  double p_max = 0, w_max = 0;  // largest |p'|, largest inertia weight of a cell
};

// The layer's lowest mode from an initial velocity V0 sin(pi y/(2H)) sin(pi x/W) (the 1-D layer's
// first shear mode, fixed base and free top, tapered to the rigid side walls), V0 = 2e-5 m/s (1e-8 m
// of top displacement against contact overlaps of 1e-6-1e-5 m: linear, no slip). The signal is the
// mean horizontal velocity of the disks of the top quarter and the middle third of the width.
Resonance layer_resonance(const Layer& layer, bool fluid_on, FluidRegime regime) {
  DemSystem sys = layer.sys;
  const double W = layer.width, H = layer.height, V0 = 2e-5;
  Fluid fluid;
  Coupling cpl;
  FluidParams fp = mhslide::testing::water_grid(0.0, 0.0, W, H, 12, 3);  // cells of 3.4 x 3.5 d
  fp.regime.regime = regime;
  if (fluid_on) {
    fluid.initialize(fp, layer.g);
    sys.buoyancy.enabled = false;  // the fluid's own -V grad p_h
  }
  CoupledRunParams defaults;
  HandCoupled run{sys, fluid_on ? &fluid : nullptr, &cpl, choose_coupling_interval(defaults, sys.dt())};
  run.start();
  Resonance out;
  auto& p = sys.particles;
  disk_masses(sys, out.m_disks, out.m_inertial);
  if (fluid_on) out.m_pore = fluid.total_mass();
  double num = 0, den = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const double phi = std::sin(kPi * p.y[i] / (2 * H)) * std::sin(kPi * p.x[i] / W);
    p.vx[i] = V0 * phi;
    const double f = sys.external.inertia_factor.size() == p.size() ? sys.external.inertia_factor[i] : 1.0;
    num += p.mass[i] * phi * phi;
    den += p.mass[i] / f * phi * phi;
  }
  p.update_derived();  // the predicted velocities from the new ones (the forces of the first kick are
                       // recomputed below)
  sys.evaluate_forces_frozen_history();
  out.modal_ratio = num / den;
  double prev = 0, t_first = -1, t_last = -1, ke_t = 0, ke_r = 0;
  const long steps = static_cast<long>(0.025 / sys.dt());
  for (long k = 0; k < steps; ++k) {
    const double t0 = sys.time;
    run.step();
    double s = 0;
    long n = 0;
    for (std::size_t i = 0; i < p.size(); ++i)
      if (p.y[i] > 0.75 * H && std::fabs(p.x[i] - 0.5 * W) < W / 6) {
        s += p.vx[i];
        ++n;
      }
    s /= static_cast<double>(n);
    if (k > 0 && ((prev > 0 && s <= 0) || (prev < 0 && s >= 0))) {
      const double tc = t0 + sys.dt() * prev / (prev - s);
      if (t_first < 0) t_first = tc;
      t_last = tc;
      ++out.crossings;
    }
    prev = s;
    ke_t = std::max(ke_t, p.kinetic_energy_translational());
    ke_r = std::max(ke_r, p.kinetic_energy_rotational());
    if (fluid_on) out.p_max = std::max(out.p_max, max_abs(fluid.state.p));
  }
  out.period = out.crossings > 1 ? 2.0 * (t_last - t_first) / static_cast<double>(out.crossings - 1) : 0.0;
  out.rot_over_trans = ke_r / ke_t;
  if (fluid_on)
    for (double w : fluid.state.inertia_weight) out.w_max = std::max(out.w_max, w);  // of the last step
  return out;
}
}  // namespace

TEST_CASE("drained regime: a layer's shear-wave speed is the fluid-off one times sqrt(m_d/(m_d + m_w))", "[verification]") {
  const OneOmpThread one_thread;
  // The fundamental shear resonance of a saturated layer on a rigid base (f_1 = V_s/(4 H) in 1-D)
  // with the fluid off and drained (auto: every cell of the packed layer has eps_3D < 0.6, w = 0;
  // and `drained`). The drained pore water rides with the disks' translation only, so every
  // translational frequency scales by sqrt(m_d/(m_d + m_w)) (the same forces, the static state
  // unchanged: the weight is not touched). The measure is dominated by translation: the mode's
  // wavelength is 4 H = 42 d, so the disks' rotation follows the local rotation quasi-statically and
  // its kinetic energy is of order (k r)^2 of the translational one (measured, reported). The
  // prediction uses the model's own riding water sum m_i (1/f_i - 1) (the layer's top and wall cells
  // are less dense than its interior: reported beside the mode-weighted ratio). 3 % is the issue's
  // bound; the measured period is good to about dt/(10 periods) = 3e-4.
  const Layer layer = settled_layer();
  const Resonance off = layer_resonance(layer, false, FluidRegime::automatic);
  const Resonance aut = layer_resonance(layer, true, FluidRegime::automatic);
  const Resonance drn = layer_resonance(layer, true, FluidRegime::drained);
  const double H = layer.height, vs_off = 4 * H / off.period;
  char settle[40];
  std::snprintf(settle, sizeof settle, "%.3g", layer.settle_speed);
  std::string report = "layer 40 x 12 hex, 100 g, settled (largest speed " + std::string(settle) +
                       " m/s): fluid off: period " + std::to_string(off.period) + " s (" + std::to_string(off.crossings) +
                       " crossings), V_s = 4 H f = " + std::to_string(vs_off) + " m/s, KE_rot/KE_trans " +
                       std::to_string(off.rot_over_trans) + "\n";
  for (const Resonance* r : {&aut, &drn}) {
    const double predicted = std::sqrt(r->m_disks / r->m_inertial), measured = off.period / r->period;
    report += std::string("  ") + (r == &aut ? "auto" : "drained") + ": period " + std::to_string(r->period) + " s, V_s " +
              std::to_string(4 * H / r->period) + " m/s; V_s/V_s,off = " + std::to_string(measured) +
              " against sqrt(m_d/(m_d + m_w)) = " + std::to_string(predicted) + " (ratio " +
              std::to_string(measured / predicted) + "; mode-weighted " + std::to_string(std::sqrt(r->modal_ratio)) +
              ", with the grid's pore water " + std::to_string(std::sqrt(r->m_disks / (r->m_disks + r->m_pore))) +
              "); largest cell w " + std::to_string(r->w_max) + ", max |p'| " + std::to_string(r->p_max) + " Pa\n";
    CHECK(r->crossings >= 9);
    CHECK(measured == Approx(predicted).epsilon(0.03));
    // Against the mode-weighted mass ratio sum m phi^2/sum (m/f) phi^2 (phi the initial profile): the
    // rotation's share of the mode's energy (0.2 %) is not scaled, 1e-4 of the ratio; 0.5 %.
    CHECK(measured == Approx(std::sqrt(r->modal_ratio)).epsilon(0.005));
    CHECK(r->w_max == 0.0);  // the layer is drained throughout
  }
  WARN(report);
  CHECK(off.crossings >= 9);
  CHECK(off.rot_over_trans < 0.01);  // dominated by translation
  CHECK(layer.settle_speed < 1e-3 * 2e-5);  // at rest against the mode's velocity V0
}

// ---------------------------------------------------------------------------------------------
namespace {
struct Entering {
  double dp_max = 0;      // largest change of p' in a cell between consecutive fluid steps, Pa
  double p_max = 0;       // largest |p'|, Pa
  double max_speed = 0;   // largest fluid speed, m/s
  long band_cells = 0;    // cell-steps with 0 < w < 1
  long steps = 0;
  // Per cell crossing the band: the change of p' in the step where its w changed most, over the
  // median change of that cell's p' over the 60 steps around it (a jump: >> 1).
  double jump_ratio = 0, jump_dp = 0, jump_median = 0;
  long crossings = 0;     // cell crossings of the band seen (w from 1 to 0 or back)
};

// A block of 8 x 8 d50 disks (columns 1.1 d apart with a +-0.04 d jitter, rows touching: eps_3D
// 0.47-0.50, drained under auto) moved kinematically (positions and velocities prescribed, the
// fluid two-way coupled to them) at v0, ramped in with a smoothstep over 20 ms, through a 10 x 4
// grid of 4 d cells at 1000 g. It starts in cells (1..2, 1..2) and travels 1.25 cells, so the cells
// ahead fill (eps_3D 1 -> 0.5) and those behind empty, each crossing the porosity band once.
// dt_f = 1.7e-5 s (the default fluid step). (A lattice aligned with the cell faces crosses them in
// step, and each crossing's area rate starts like sqrt(t): the jitter scatters those onsets.)
Entering block_entering(const FluidRegimeParams& regime, double v0) {
  const double h = 4 * kD, ramp = 0.02, travel = 1.25 * h, g = kG1000, dt_f = 1.7e-5;
  DemSystem sys;
  sys.gravity = {0.0, -g};
  uint64_t id = 1;
  for (long j = 0; j < 8; ++j)
    for (long i = 0; i < 8; ++i) {
      sys.particles.add(id, h + (i * 1.1 + 0.55 + 0.04 * std::sin(12.9898 * (id + 1) + 78.233 * j)) * kD, h + (j + 0.5) * kD,
                        0.5 * kD, kRhoS);
      ++id;
    }
  sys.particles.update_derived();
  const std::vector<double> x0 = sys.particles.x;
  Fluid fluid;
  FluidParams fp = mhslide::testing::water_grid(0.0, 0.0, 10 * h, 4 * h, 10, 4);
  fp.regime = regime;
  fluid.initialize(fp, g);
  Coupling cpl;
  cpl.fluid_forces_on_particles(sys, fluid);
  cpl.map_particles_to_fluid(sys, fluid);
  fluid.state.eps_old = fluid.state.eps;
  auto vel = [&](double t) { return v0 * smoothstep(t / ramp); };
  auto disp = [&](double t) {
    if (t >= ramp) return v0 * (0.5 * ramp + (t - ramp));
    const double s = t / ramp;
    return v0 * ramp * (s * s * s - 0.5 * s * s * s * s);
  };
  const double t_end = ramp + (travel - 0.5 * v0 * ramp) / v0;
  const std::size_t nc = fluid.state.p.size();
  std::vector<std::vector<float>> dp(nc), dw(nc);  // per cell and step: |change of p'|, |change of w|
  std::vector<double> prev_p = fluid.state.p, prev_w(nc);
  for (std::size_t c = 0; c < nc; ++c) prev_w[c] = fluid_inertia_weight(regime, fluid.state.eps[c]);
  Entering out;
  for (double t = dt_f; t <= t_end + 0.5 * dt_f; t += dt_f) {
    const double X = disp(t), V = vel(t);
    for (std::size_t i = 0; i < sys.particles.size(); ++i) {
      sys.particles.x[i] = x0[i] + X;
      sys.particles.vx[i] = V;
    }
    cpl.fluid_forces_on_particles(sys, fluid);  // drag rates at the new positions (the map's beta)
    cpl.map_particles_to_fluid(sys, fluid);
    fluid.step(dt_f);
    const FluidState& s = fluid.state;
    for (std::size_t c = 0; c < nc; ++c) {
      const double d = std::fabs(s.p[c] - prev_p[c]), w = s.inertia_weight[c];
      out.dp_max = std::max(out.dp_max, d);
      out.band_cells += (w > 0 && w < 1);
      dp[c].push_back(static_cast<float>(d));
      dw[c].push_back(static_cast<float>(std::fabs(w - prev_w[c])));
      if ((prev_w[c] > 0.5) != (w > 0.5)) ++out.crossings;
      prev_w[c] = w;
    }
    prev_p = s.p;
    out.p_max = std::max(out.p_max, max_abs(s.p));
    out.max_speed = std::max(out.max_speed, fluid.max_speed());
    ++out.steps;
  }
  // The jump measure, per cell whose w changed by more than 0.5 over the run.
  const long ramp_steps = static_cast<long>(ramp / dt_f);
  for (std::size_t c = 0; c < nc; ++c) {
    long at = -1;
    float most = 0, total = 0;
    for (long k = ramp_steps; k < static_cast<long>(dw[c].size()); ++k) {
      total += dw[c][k];
      if (dw[c][k] > most) { most = dw[c][k]; at = k; }
    }
    if (at < 0 || total < 0.5f) continue;
    std::vector<float> around;
    for (long k = std::max(0L, at - 30); k < std::min(static_cast<long>(dp[c].size()), at + 31); ++k)
      if (k != at) around.push_back(dp[c][k]);
    std::nth_element(around.begin(), around.begin() + around.size() / 2, around.end());
    const double med = std::max(1e-12, static_cast<double>(around[around.size() / 2]));
    const double ratio = dp[c][at] / med;
    if (ratio > out.jump_ratio) {
      out.jump_ratio = ratio;
      out.jump_dp = dp[c][at];
      out.jump_median = med;
    }
  }
  return out;
}
}  // namespace

TEST_CASE("auto regime: a dense block entering open water shows no p' jump as its cells change regime", "[verification]") {
  const OneOmpThread one_thread;
  // Two measures. (1) Per cell crossing the porosity band: the change of its p' in the step where
  // its inertia weight w changed most, over the median change of its p' in the 60 steps around;
  // auto's smoothstep spreads the crossing over about 4,000 steps, so that step is like its
  // neighbours. The witness is the same run with the band shrunk to a step at eps_3D = 0.75: its
  // switch step must stand out (the measure can see a jump). (2) The largest per-step change of p'
  // anywhere: auto's may not exceed the dynamic regime's for the same motion (the blend adds no
  // jump to what the pure forms do: the dynamic form's largest changes are the acoustic answer,
  // rho_f c dv, to a disk's edge entering an open-water cell, whose displaced area grows like
  // sqrt(t); the drained form diffuses them).
  FluidRegimeParams aut, dyn, drn, hard;
  dyn.regime = FluidRegime::dynamic;
  drn.regime = FluidRegime::drained;
  hard.drained_porosity = 0.75;
  hard.dynamic_porosity = 0.75 + 1e-9;
  const double v0 = 0.1;
  const Entering a = block_entering(aut, v0), d = block_entering(dyn, v0), r = block_entering(drn, v0),
                 k = block_entering(hard, v0);
  std::string report = "dense block entering open water (8 x 8 d50 disks at 0.1 m/s, 1000 g, dt_f 1.7e-5 s):\n";
  for (auto [name, e] : {std::pair<const char*, const Entering*>{"auto", &a}, {"dynamic", &d}, {"drained", &r}, {"step at 0.75", &k}}) {
    char line[400];
    std::snprintf(line, sizeof line,
                  "  %-13s max |p'| %.4g Pa, largest per-step change %.4g Pa, max fluid speed %.4g m/s, cell-steps inside "
                  "the band %ld of %ld, band crossings %ld; at the largest change of w: |dp'| %.3g Pa over the median %.3g "
                  "Pa around it (ratio %.3g)\n",
                  name, e->p_max, e->dp_max, e->max_speed, e->band_cells, e->steps * 40, e->crossings, e->jump_dp,
                  e->jump_median, e->jump_ratio);
    report += line;
  }
  WARN(report);
  CHECK(a.crossings >= 4);  // cells ahead filled and behind emptied through the band
  CHECK(a.band_cells > 1000);
  CHECK(a.jump_ratio < 5.0);
  CHECK(k.jump_ratio > 20.0);  // the witness: a step in w is a jump in p'
  CHECK(a.dp_max <= d.dp_max);
}

// ---------------------------------------------------------------------------------------------
namespace {
// Terzaghi's degree of consolidation (one-way drainage, uniform initial excess pressure):
// U(T) = 1 - sum 2/M^2 exp(-M^2 T), M = pi (2m + 1)/2; and the excess pressure p/p0 at z/H from
// the drained top (z = 0 at the top).
double terzaghi_U(double T) {
  if (T <= 0) return 0.0;
  double s = 0;
  for (int m = 0; m < 2000; ++m) {
    const double M = kPi * (2 * m + 1) / 2;
    const double term = 2 / (M * M) * std::exp(-M * M * T);
    s += term;
    if (term < 1e-16) break;
  }
  return std::max(0.0, 1.0 - s);
}
double terzaghi_p(double T, double z_over_H) {
  if (T <= 0) return 1.0;
  double s = 0;
  for (int m = 0; m < 2000; ++m) {
    const double M = kPi * (2 * m + 1) / 2;
    const double term = 2 / M * std::sin(M * z_over_H) * std::exp(-M * M * T);
    s += term;
    if (std::exp(-M * M * T) < 1e-16) break;
  }
  return s;
}

// A column of 8 x 24 touching d50 disks (square lattice, linear Table 1 contacts K_n 6e8 N/m,
// r = 0.1) between frictional side walls on a floor, under a piston: a top wall of mass M_p pressed
// down by a load F(t) = dsigma W smoothstep(t/t_r) (M_p dv/dt = R - F, R the disks' push on it).
// Zero gravity: the lattice starts touching, at rest, free of force. The disks keep their order.
struct ColumnRun {
  double compression = 0;           // of the fluid domain's height [y0, y1] at the end, m
  double p_ramp = 0;                // largest |p'| at the ramp's end, Pa
  double eps = 0, beta = 0;         // the cells' mean porosity and beta (at the first fluid step)
  std::vector<double> t, c;         // compression history
  std::vector<std::vector<double>> p_rows;  // per sample: the rows' mean p' (bottom up)
  double dt = 0, dt_f = 0;
};
constexpr long kColX = 8, kColY = 24;
// The fluid grid's faces cut every row of disks 0.3095 d above its centre, where a horizontal
// line's solid fraction is the lattice's pi/4: compressing the column then changes a cell's solid
// fraction at the rate phi_2D times the strain rate, as in a packing that is not aligned with the
// grid. (Faces along the disks' edges, a lattice aligned with the grid, see no area cross them until
// the displacement's caps grow like u^1.5: the water then sees almost none of the strain.)
constexpr double kFaceOffset = 0.309495;
double column_y0() { return (0.5 + kFaceOffset) * kD; }
double column_y1() { return column_y0() + 22 * kD; }  // 11 cells of 2 d
// Downward displacement at height Y (in the initial configuration), linear between the rows' means.
double column_displacement(const DemSystem& sys, double Y) {
  const long j = std::clamp(static_cast<long>(std::floor(Y / kD - 0.5)), 0L, kColY - 2);
  auto row = [&](long r) {
    double u = 0;
    for (long i = 0; i < kColX; ++i) u += (r + 0.5) * kD - sys.particles.y[static_cast<std::size_t>(r * kColX + i)];
    return u / kColX;
  };
  const double a = Y / kD - 0.5 - static_cast<double>(j);
  return (1 - a) * row(j) + a * row(j + 1);
}

ColumnRun run_column(bool fluid_on, double dsigma, double t_r, double t_end, double mu, long nc, double sample_every) {
  DemSystem sys;
  sys.settings.threads = 1;
  sys.settings.sort_particles = false;
  sys.settings.jiang = elastic_law(6e8, 4e8, 0.1);
  sys.gravity = {0.0, 0.0};
  const double W = kColX * kD;
  add_square_lattice(sys.particles, 0.0, 0.0, kColX, kColY, kD, kRhoS);
  sys.walls = make_box_walls(0.0, W, 0.0, kColY * kD, true);  // walls[3]: the piston
  sys.initialize();
  Fluid fluid;
  Coupling cpl;
  FluidParams fp = mhslide::testing::water_grid(0.0, column_y0(), W, column_y1() - column_y0(), 4, 11);
  fp.properties.viscosity = mu;
  fp.boundary[kBottom].kind = BoundaryKind::impervious;
  fp.boundary[kLeft].kind = BoundaryKind::impervious;
  fp.boundary[kRight].kind = BoundaryKind::impervious;
  fp.max_excess_pressure = 20 * dsigma;  // (the default 2 rho_s |g| H is 0 at zero gravity)
  if (fluid_on) fluid.initialize(fp, 0.0);
  HandCoupled run{sys, fluid_on ? &fluid : nullptr, &cpl, nc};
  run.start();
  ColumnRun out;
  out.dt = sys.dt();
  out.dt_f = nc * sys.dt();
  const double Mp = 8 * disk_mass(0.5 * kD, kRhoS);  // the piston: as heavy as a row of disks
  double vp = 0, next_sample = 0;
  const long steps = static_cast<long>(t_end / sys.dt()), ramp_steps = static_cast<long>(t_r / sys.dt());
  const double y0 = column_y0(), y1 = column_y1();
  for (long k = 1; k <= steps; ++k) {
    sys.walls[3].velocity = {0.0, vp};
    const bool fluid_step = run.step();
    if (fluid_on && fluid_step && run.fluid_steps == 1) {
      const FluidState& s = fluid.state;
      for (std::size_t c = 0; c < s.eps.size(); ++c) { out.eps += s.eps[c]; out.beta += s.beta[c]; }
      out.eps /= static_cast<double>(s.eps.size());
      out.beta /= static_cast<double>(s.eps.size());
    }
    const double F = dsigma * W * smoothstep(static_cast<double>(k) / ramp_steps);
    vp += sys.dt() * (sys.walls[3].reaction.y - F) / Mp;
    if (!fluid_on && k > ramp_steps) {  // the static response: relax to rest
      sys.settings.local_damping = 0.7;
      vp *= 0.99;
    }
    if (fluid_on && k == ramp_steps) out.p_ramp = max_abs(fluid.state.p);
    if (sample_every > 0 && sys.time >= next_sample) {
      next_sample += sample_every;
      out.t.push_back(sys.time);
      out.c.push_back(column_displacement(sys, y1) - column_displacement(sys, y0));
      if (fluid_on) {
        const FluidState& s = fluid.state;
        std::vector<double> rows(static_cast<std::size_t>(s.ny), 0.0);
        for (long j = 0; j < s.ny; ++j)
          for (long i = 0; i < s.nx; ++i) rows[static_cast<std::size_t>(j)] += s.p[s.cell(i, j)] / static_cast<double>(s.nx);
        out.p_rows.push_back(rows);
      }
    }
  }
  out.compression = column_displacement(sys, y1) - column_displacement(sys, y0);
  return out;
}
}  // namespace

TEST_CASE("consolidation: a column with an impervious bottom against Terzaghi's solution", "[verification]") {
  const OneOmpThread one_thread;
  // The column above, saturated: the fluid grid (4 x 11 cells of 2 d, every cell holding two
  // lattice periods: eps_3D 0.403, drained under auto) spans H = 22 d of it, with an impervious
  // bottom and sides and p' = 0 at the top (the rows above and below it are dry: they compress at
  // once and are not measured). Water of viscosity 15 Pa s, so that consolidation is slow against
  // the skeleton's own waves (t_90 = 16 ms against H/c_drained = 0.34 ms) and t_90 spans about
  // 1,000 fluid steps of run_coupled's default interval. The piston's load rises to dsigma = 0.2 MPa
  // over t_r = 2 ms (a C1 ramp, about 8 undrained periods of piston and column: no ringing). The
  // compression of the grid's height against Terzaghi's one-way drainage solution for the same ramp
  // (Duhamel's integral of the step response), and the isochrones p'(z, t).
  //
  // The model's consolidation coefficient. The drained water's Darcy flux relative to the skeleton
  // is q = -(eps^2/beta) grad p' (the mobility k/gamma_w), its storage eps/K_f. The 2D disks read as
  // spheres (docs/physics.md 5) change two factors of Biot's theory: the disks receive pressure and drag
  // forces of a_f grad p' per volume with a_f = phi_2D/phi_3D (1.316 here: the sphere_to_disk
  // mapping, test "force balance"), and a skeleton strain e changes the fluid's volume by a_s e with
  // a_s = 1 + phi_3D/2 (1.30: eps_3D = 1 - 0.857 (1 - eps_2D)^1.5 changes 1.5 phi_3D/phi_2D times as
  // fast as the 2D solid fraction). With sigma = M e + a_f p' at constant total stress, the storage
  // equation is (eps/K_f + a_s a_f/M) dp'/dt = (eps^2/beta) d2p'/dz2:
  //   c_v = (eps^2/beta) / (eps/K_f + a_s a_f/M),
  // 1/1.82 of the textbook k M/gamma_w (reported beside it). The undrained compression is the share
  // M/(M + a_f a_s K_f/eps) = 6 % of the final one, and the undrained p' = a_s dsigma/(M S) = 0.71
  // dsigma. M is the skeleton's own 1-D constrained modulus measured with the fluid off: the same
  // piston ramp, then relaxed to rest (local damping), M = dsigma H/s_inf from the grid height's
  // compression s_inf (the square lattice's columns of springs: M = K_n).
  const double dsigma = 2e5, t_r = 0.002, mu = 15.0, H = column_y1() - column_y0();
  CoupledRunParams defaults;
  DemSystem probe;
  probe.settings.jiang = elastic_law(6e8, 4e8, 0.1);
  probe.particles.add(1, 0.0, 0.0, 0.5 * kD, kRhoS);
  probe.initialize();
  const long nc = choose_coupling_interval(defaults, probe.dt());
  const ColumnRun off = run_column(false, dsigma, t_r, 0.03, mu, nc, 0);
  const double s_inf = off.compression, M = dsigma * H / s_inf;
  // The model's c_v from the cells at rest (the slip of the consolidation flow is 0.05 m/s at most:
  // Re_p 0.025, Ergun's viscous term to 1e-4).
  const FluidProperties water{kRhoF, mu};
  const double eps = porosity_3d_from_2d(1 - kPi / 4), beta = (1 - eps) * drag_ergun_wen_yu(water, eps, kD, 0.0);
  const double phi2 = kPi / 4, phi3 = 1 - eps, a_f = phi2 / phi3, a_s = 1 + 0.5 * phi3, K_f = 2.2e9;
  const double mob = eps * eps / beta, storage = eps / K_f + a_s * a_f / M;
  const double cv = mob / storage, cv_textbook = mob * M;
  const double kappa = M / (M + a_f * a_s * K_f / eps), p0 = dsigma * a_s / (M * storage);
  const double t90 = 0.848 * H * H / cv;
  const ColumnRun on = run_column(true, dsigma, t_r, 1.6 * t90, mu, nc, 0.1 * H * H / cv / 20);
  // The reference for the ramp: compression/s_inf = int s_step(t - tau) dlambda(tau) with s_step =
  // kappa + (1 - kappa) U(c_v t/H^2), lambda = smoothstep(tau/t_r); p' likewise.
  auto ramp_integral = [&](double t, auto&& step) {
    const int n = 200;
    double sum = 0;
    const double te = std::min(t, t_r);
    for (int k = 0; k < n; ++k) {
      const double tau = (k + 0.5) * te / n, s01 = tau / t_r;
      sum += step(t - tau) * 6 * s01 * (1 - s01) / t_r * te / n;
    }
    return sum;
  };
  std::string table = "consolidation: T_v, U measured, Terzaghi (model c_v), Terzaghi (textbook k M/gamma_w, no undrained share)\n";
  double worst = 0, worst_iso = 0, T_last = 0;
  for (std::size_t k = 0; k < on.t.size(); ++k) {
    const double t = on.t[k], T = cv * t / (H * H);
    if (T < 0.05) continue;
    const double U = on.c[k] / s_inf;
    const double Ur = ramp_integral(t, [&](double x) { return kappa + (1 - kappa) * terzaghi_U(cv * x / (H * H)); });
    const double Un = ramp_integral(t, [&](double x) { return terzaghi_U(cv_textbook * x / (H * H)); });
    worst = std::max(worst, std::fabs(U - Ur));
    T_last = T;
    double iso = 0;
    for (std::size_t j = 0; j < on.p_rows[k].size(); ++j) {
      const double z = (H - (j + 0.5) * H / on.p_rows[k].size()) / H;  // from the drained top
      const double pr = p0 * ramp_integral(t, [&](double x) { return terzaghi_p(cv * x / (H * H), z); });
      iso = std::max(iso, std::fabs(on.p_rows[k][j] - pr) / p0);
    }
    if (T >= 0.1) worst_iso = std::max(worst_iso, iso);
    if (k % 20 == 0) {
      char line[160];
      std::snprintf(line, sizeof line, "  %.3f  %.4f  %.4f  %.4f   (isochrone worst %.4f p0)\n", T, U, Ur, Un, iso);
      table += line;
    }
  }
  char head[800];
  std::snprintf(head, sizeof head,
                "consolidation, 8 x 24 column, fluid over H = %.4g m, mu_f %.3g Pa s: dsigma %.4g Pa, fluid-off s_inf %.4g m, "
                "M %.4g Pa (K_n 6e8), eps_3D %.4f (cells %.4f), beta %.4g (cells %.4g), k/gamma_w = eps^2/beta %.4g m^2/(Pa s), "
                "a_f %.4f, a_s %.4f; c_v %.4g m^2/s (textbook k M/gamma_w %.4g: ratio %.3f), undrained share %.4f; t_90 %.4g s "
                "= %.0f fluid steps (n_c %ld, dt_f %.3g s); largest |p'| at the ramp's end %.4g Pa (undrained p0 %.4g)\n",
                H, mu, dsigma, s_inf, M, eps, on.eps, beta, on.beta, mob, a_f, a_s, cv, cv_textbook, cv_textbook / cv, kappa,
                t90, t90 / on.dt_f, nc, on.dt_f, on.p_ramp, p0);
  WARN(head << table << "worst |U - U_ref| " << worst << ", worst isochrone |p' - p'_ref|/p0 (T >= 0.1) " << worst_iso);
  CHECK(T_last > 1.2);
  CHECK(t90 / on.dt_f >= 50);
  CHECK(on.eps == Approx(eps).epsilon(1e-6));
  CHECK(on.beta == Approx(beta).epsilon(1e-3));
  CHECK(M == Approx(6e8).epsilon(0.02));
  // Tolerances: U within 0.02 and the isochrones within 0.03 p0 (from T = 0.1, when the drained
  // top's boundary layer, 2 sqrt(T) H, spans 7 of the 11 cells). Expected departures: the grid's
  // 11 cells (the first mode's decay rate to 0.2 %), the rows' displacement moving the faces' line
  // solid fraction off pi/4 (by 1 % at the top row), the skeleton's inertia (H/c_drained = 2 % of
  // t_90), the piston's (its load follows F to 1e-3 after the ramp).
  CHECK(worst < 0.02);
  CHECK(worst_iso < 0.03);
}

// ---------------------------------------------------------------------------------------------
namespace {
// A fixed bed of uniform eps_3D = 0.4 (d50 grains at rest, beta = (1 - eps) k_Ergun(|u|) refreshed
// every step) on a 20 x 4 grid of 0.5 x 0.1 m at 1 g, stepped with dt_f = 0.01 s to steady state.
struct FixedBed {
  Fluid fluid;
  long steps = 0;
  double change = 1;
};
void run_fixed_bed(FixedBed& b, const FluidParams& fp, double eps) {
  b.fluid.initialize(fp, kStandardGravity);
  FluidState& s = b.fluid.state;
  std::fill(s.eps.begin(), s.eps.end(), eps);
  s.eps_old = s.eps;
  std::vector<double> prev_u = s.u, prev_v = s.v;
  for (; b.steps < 5000 && b.change > 1e-12; ++b.steps) {
    for (long j = 0; j < s.ny; ++j)
      for (long i = 0; i < s.nx; ++i) {
        const double uc = 0.5 * (s.u[s.uface(i, j)] + s.u[s.uface(i + 1, j)]);
        const double vc = 0.5 * (s.v[s.vface(i, j)] + s.v[s.vface(i, j + 1)]);
        s.beta[s.cell(i, j)] = (1 - eps) * drag_ergun_wen_yu(b.fluid.params.properties, eps, kD, std::hypot(uc, vc));
      }
    b.fluid.step(0.01);
    double ch = 0;
    for (std::size_t k = 0; k < prev_u.size(); ++k) ch = std::max(ch, std::fabs(s.u[k] - prev_u[k]));
    for (std::size_t k = 0; k < prev_v.size(); ++k) ch = std::max(ch, std::fabs(s.v[k] - prev_v[k]));
    b.change = ch / std::max(std::max(max_abs(s.u), max_abs(s.v)), 1e-300);
    prev_u = s.u;
    prev_v = s.v;
  }
}
}  // namespace

TEST_CASE("fluid boundaries: an excess pressure on the left drives the Darcy flux to a static right side between impervious top and bottom",
          "[verification]") {
  const OneOmpThread one_thread;
  // Left side p' = p_L, right side p' = 0 (static pressure), top and bottom impervious: the flow
  // through the uniform bed is 1-D and horizontal, p' linear from p_L at x = 0 to 0 at x = L, and the
  // superficial velocity U solves Ergun's p_L/L = A U + B U^2 (A = 150 (1-eps)^2 mu/(eps^3 d^2), B =
  // 1.75 (1-eps) rho/(eps^3 d)). p_L = 1 Pa over L = 0.5 m: Re_sup ~ 1. Tolerances: U within 1 % (the
  // issue's Ergun bound is 2 %; steady and 1-D, the scheme's only error is round-off and the 1e-12
  // stopping change); the p' profile's end values, extrapolated from the last two cells, within
  // 1e-6 p_L of the sides' values; no flow through the impervious faces (exactly 0); inflow =
  // outflow to 1e-9. Every regime (eps = 0.4: auto is drained here).
  const double L = 0.5, Hb = 0.1, eps = 0.4, p_L = 1.0;
  const double A = 150.0 * (1 - eps) * (1 - eps) * 1e-3 / (eps * eps * eps * kD * kD);
  const double B = 1.75 * (1 - eps) * kRhoF / (eps * eps * eps * kD);
  const double i_x = p_L / L, U_ergun = (-A + std::sqrt(A * A + 4 * B * i_x)) / (2 * B);
  std::string report;
  for (FluidRegime regime : {FluidRegime::automatic, FluidRegime::dynamic, FluidRegime::drained}) {
    FluidParams fp = mhslide::testing::water_grid(0.0, 0.0, L, Hb, 20, 4);
    fp.regime.regime = regime;
    fp.boundary[kLeft].excess_pressure = p_L;  // kind pressure (the default), excess p_L
    fp.boundary[kBottom].kind = BoundaryKind::impervious;
    fp.boundary[kTop].kind = BoundaryKind::impervious;
    FixedBed b;
    run_fixed_bed(b, fp, eps);
    const FluidState& s = b.fluid.state;
    REQUIRE(b.change <= 1e-12);
    double U_min = 1e300, U_max = -1e300, v_wall = 0, in = 0, out = 0, end_left = 0, end_right = 0;
    for (long j = 0; j < s.ny; ++j) {
      for (long i = 0; i <= s.nx; ++i) {
        U_min = std::min(U_min, eps * s.u[s.uface(i, j)]);
        U_max = std::max(U_max, eps * s.u[s.uface(i, j)]);
      }
      in += eps * s.rho[s.cell(0, j)] * s.u[s.uface(0, j)] * s.dy;
      out += eps * s.rho[s.cell(s.nx - 1, j)] * s.u[s.uface(s.nx, j)] * s.dy;
      // p' extrapolated to the sides from the two nearest cells.
      end_left = std::max(end_left, std::fabs(1.5 * s.p[s.cell(0, j)] - 0.5 * s.p[s.cell(1, j)] - p_L));
      end_right = std::max(end_right, std::fabs(1.5 * s.p[s.cell(s.nx - 1, j)] - 0.5 * s.p[s.cell(s.nx - 2, j)]));
    }
    for (long i = 0; i < s.nx; ++i) v_wall = std::max({v_wall, std::fabs(s.v[s.vface(i, 0)]), std::fabs(s.v[s.vface(i, s.ny)])});
    char line[300];
    std::snprintf(line, sizeof line,
                  "  %s: %ld steps, U %.6g..%.6g m/s against Ergun %.6g (Re_sup %.3f), p' at the sides off by %.2e (left, "
                  "p_L) and %.2e Pa (right, static), |v| on the impervious faces %.1e, (in - out)/in %.1e\n",
                  fluid_regime_name(regime), b.steps, U_min, U_max, U_ergun, kRhoF * U_ergun * kD / 1e-3, end_left, end_right,
                  v_wall, (in - out) / in);
    report += line;
    CHECK(U_min == Approx(U_ergun).epsilon(0.01));
    CHECK(U_max == Approx(U_ergun).epsilon(0.01));
    CHECK(end_left < 1e-6 * p_L);
    CHECK(end_right < 1e-6 * p_L);
    CHECK(v_wall == 0.0);
    CHECK(std::fabs(in - out) < 1e-9 * in);
  }
  WARN("fluid boundaries, horizontal seepage (p_L = 1 Pa on the left, static right, impervious top and bottom):\n" << report);
}

TEST_CASE("fluid boundaries: a closed impervious box keeps its water, which the compacting porosity compresses", "[verification]") {
  const OneOmpThread one_thread;
  // The prescribed porosity patch of test "mass balance": eps(x, y, t) = 0.45 - 0.01 sin^2(pi 200 t)
  // exp(-r^2/(0.04 m)^2) about the centre of a 0.2 x 0.2 m grid (8 x 8) at 1000 g, beta = (1 - eps)
  // k_Ergun toward grains at rest, 400 steps of 1e-5 s, with every side impervious. No water may
  // cross a side (the boundary faces' velocities are exactly 0) and the box's water mass is
  // conserved: per step to the pressure equation's linearisation (the fluid's own residual, 1e-10)
  // and over the run to the equation of state's departure from it, (q/K)^2/2 per cell and step
  // (q the step's pressure increment; summed, 3e-8 here: p'/K_f reaches 1e-3). The water must then
  // take the pore volume's change by compression: p' = K_f (sum eps_0 rho_h - sum eps rho_h)/sum eps
  // rho_h with p' nearly uniform (the pressure diffuses over the box in 1e-7 s, drained, or crosses it
  // acoustically in 1.4e-4 s, dynamic): the mean p' within 1 % of that, its spread within 2 %. The
  // same patch with the default static sides lets the water go (p' far smaller: reported). The
  // pressure-gradient force the coupling gives a disk in a cell next to an impervious side takes the
  // cell's own value beyond it (zero normal gradient): with the nearly uniform p', below 1e-3 of the
  // p'/(dx/2) a static side would give.
  const double g = kG1000, d = kD;
  std::string report;
  for (FluidRegime regime : {FluidRegime::automatic, FluidRegime::dynamic, FluidRegime::drained}) {
    for (bool closed : {true, false}) {
      FluidParams fp = mhslide::testing::water_grid(0.0, 0.0, 0.2, 0.2, 8, 8);
      fp.regime.regime = regime;
      if (closed)
        for (Side side : {kLeft, kRight, kBottom, kTop}) fp.boundary[side].kind = BoundaryKind::impervious;
      fp.max_excess_pressure = 1e8;  // a sealed box: the compression is real
      Fluid fluid;
      fluid.initialize(fp, g);
      FluidState& s = fluid.state;
      auto eps_at = [&](long i, long j, double t) {
        const double x = s.cell_x(i) - 0.1, y = s.cell_y(j) - 0.1;
        return 0.45 - 0.01 * std::pow(std::sin(kPi * 200.0 * t), 2) * std::exp(-(x * x + y * y) / (0.04 * 0.04));
      };
      for (long j = 0; j < s.ny; ++j)
        for (long i = 0; i < s.nx; ++i) s.eps[s.cell(i, j)] = eps_at(i, j, 0.0);
      s.eps_old = s.eps;
      std::vector<double> rho_h(s.p.size());
      double m_h0 = 0;
      for (long j = 0; j < s.ny; ++j)
        for (long i = 0; i < s.nx; ++i) {
          rho_h[s.cell(i, j)] = fluid.hydrostatic_density(s.cell_y(j));
          m_h0 += s.eps[s.cell(i, j)] * rho_h[s.cell(i, j)];
        }
      const double m0 = fluid.total_mass();
      double worst_own = 0, v_side = 0, eos = 0;
      std::vector<double> p_prev = s.p;
      for (int n = 1; n <= 400; ++n) {
        s.eps_old = s.eps;
        for (long j = 0; j < s.ny; ++j)
          for (long i = 0; i < s.nx; ++i) {
            const std::size_t c = s.cell(i, j);
            s.eps[c] = eps_at(i, j, n * 1e-5);
            s.beta[c] = (1 - s.eps[c]) * drag_ergun_wen_yu(fluid.params.properties, s.eps[c], d, 0.0);
          }
        fluid.step(1e-5);
        worst_own = std::max(worst_own, s.last_mass_residual);
        // The equation of state's departure from the linearised density: (q/K)^2/2 per cell and step.
        double em = 0, mm = 0;
        for (std::size_t c = 0; c < s.p.size(); ++c) {
          const double qk = (s.p[c] - p_prev[c]) / fp.bulk_modulus;
          em += s.eps[c] * s.rho[c] * 0.5 * qk * qk;
          mm += s.eps[c] * s.rho[c];
        }
        eos += em / mm;
        p_prev = s.p;
        for (long j = 0; j < s.ny; ++j) v_side = std::max({v_side, std::fabs(s.u[s.uface(0, j)]), std::fabs(s.u[s.uface(s.nx, j)])});
        for (long i = 0; i < s.nx; ++i) v_side = std::max({v_side, std::fabs(s.v[s.vface(i, 0)]), std::fabs(s.v[s.vface(i, s.ny)])});
      }
      double m_h = 0, p_mean = 0, p_lo = 1e300, p_hi = -1e300;
      for (std::size_t c = 0; c < s.p.size(); ++c) {
        m_h += s.eps[c] * rho_h[c];
        p_mean += s.p[c] / static_cast<double>(s.p.size());
        p_lo = std::min(p_lo, s.p[c]);
        p_hi = std::max(p_hi, s.p[c]);
      }
      const double p_pred = fp.bulk_modulus * (m_h0 - m_h) / m_h;
      const double mass_change = std::fabs(fluid.total_mass() - m0) / m0;
      double gx, gy, side_grad = 0;
      for (long j = 0; j < s.ny; ++j) {
        fluid.excess_pressure_gradient_in_cell(0, j, gx, gy);
        side_grad = std::max(side_grad, std::fabs(gx));
        fluid.excess_pressure_gradient_in_cell(s.nx - 1, j, gx, gy);
        side_grad = std::max(side_grad, std::fabs(gx));
      }
      const double static_grad = std::fabs(p_mean) / (0.5 * s.dx);
      char line[360];
      std::snprintf(line, sizeof line,
                    "  %s, %s sides: mean p' %.5g Pa (compression %.5g: ratio %.5f), spread %.3g Pa, |u| on the sides %.2g, "
                    "mass change %.2e (own residual %.1e, sum of (q/K)^2/2 %.2e); side cells' |dp'/dx| %.3g Pa/m against p'/(dx/2) %.3g\n",
                    fluid_regime_name(regime), closed ? "impervious" : "static", p_mean, p_pred, p_mean / p_pred, p_hi - p_lo,
                    v_side, mass_change, worst_own, eos, side_grad, static_grad);
      report += line;
      if (!closed) {
        CHECK(std::fabs(p_mean) < 0.1 * std::fabs(p_pred));  // the water escapes
        continue;
      }
      CHECK(v_side == 0.0);
      CHECK(worst_own < 1e-10);
      CHECK(mass_change <= 1.05 * eos + 1e-13);
      CHECK(p_mean == Approx(p_pred).epsilon(0.01));
      CHECK(p_hi - p_lo < 0.02 * std::fabs(p_pred));
      CHECK(side_grad < 1e-3 * static_grad);
    }
  }
  WARN("fluid boundaries, the porosity patch in a closed box:\n" << report);
}

// ---------------------------------------------------------------------------------------------
namespace {
// The item-8 scene: a saturated column under a surcharge at 1000 g, pore fluid of 1 Pa s,
// shaken by the study's input through run_coupled at its default coupling interval. A hexagonal
// column of 10 x 30 d50 disks (Table 1 contacts) between the box's walls with a lid row of 10 disks
// ten times as dense on top (a surcharge of about half the column's buoyant weight), settled with the
// fluid off under static buoyancy, under 0.045 m of water: fluid grids of 3 x 9 cells of 3.5 d
// (the study's cell size in d50) and 8 x 24 cells of 1.3 d (the pore pressure's stiffness on a disk
// grows like 1/cell^3: with the default n_c = 8 the dynamic regime's explicit exchange goes unstable).
struct ItemEight {
  DemSystem sys;
  double width = 0, sea = 0, sigma_base = 0;  // effective vertical stress at the base, Pa
};
ItemEight item_eight_column() {
  ItemEight c;
  DemSystem& sys = c.sys;
  sys.settings.threads = 1;
  sys.gravity = {0.0, -kG1000};
  const long per_row = 10, rows = 30;
  add_hex_block(sys.particles, 0.0, 0.0, per_row, rows + 1, kD, kRhoS);  // the top row is the lid
  auto& p = sys.particles;
  for (std::size_t i = static_cast<std::size_t>(rows * per_row); i < p.size(); ++i) p.density[i] = 10 * kRhoS;
  c.width = (per_row + 0.5) * kD;
  c.sea = 0.24;
  sys.walls = make_box_walls(0.0, c.width, 0.0, 0.3, false);
  sys.buoyancy.enabled = true;
  sys.buoyancy.sea_level = c.sea;
  sys.settings.local_damping = 0.7;
  sys.initialize();
  sys.advance(20000);
  sys.settings.local_damping = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) p.vx[i] = p.vy[i] = p.omega[i] = 0.0;
  sys.time = 0.0;
  double w = 0;
  for (std::size_t i = 0; i < p.size(); ++i) w += p.mass[i] * (1 - kRhoF / p.density[i]) * kG1000;
  c.sigma_base = w / c.width;
  return c;
}

struct EightRun {
  bool threw = false;
  std::string message;
  double p_max = 0, speed_max = 0, t_reached = 0;
  long nc = 0;
};
// 6 ms model in twelve chunks of 0.5 ms (the history of the chunks before a RunError is kept).
EightRun run_item_eight(const ItemEight& col, bool fluid_on, FluidRegime regime, long cells_x = 3) {
  DemSystem sys = col.sys;
  CoupledRunParams p;
  p.scale_N = 1000.0;
  p.fluid = fluid_on;
  p.sea_level = col.sea;
  p.fluid_params = mhslide::testing::water_grid(0.0, 0.0, col.width, col.sea, cells_x, 3 * cells_x);
  p.fluid_params.properties.viscosity = 1.0;
  p.fluid_params.regime.regime = regime;
  p.shaking.enabled = true;  // the study's sine (shake-couple's default)
  p.energy_ledger = false;
  p.history_interval = 2e-5;
  p.history_interval_shaking = 2e-5;
  p.checkpoint_minutes = 0;
  p.duration = 0.5e-3 * p.scale_N;
  Fluid fluid;
  Coupling cpl;
  if (fluid_on) fluid.initialize(p.fluid_params, kG1000);
  EightRun out;
  for (int chunk = 0; chunk < 12; ++chunk) {
    try {
      const CoupledRunReport rep = run_coupled(sys, fluid_on ? &fluid : nullptr, fluid_on ? &cpl : nullptr, p);
      out.nc = rep.coupling_interval;
      const auto& H = rep.history;
      for (std::size_t k = 0; k < H.rows(); ++k) {
        out.p_max = std::max({out.p_max, std::fabs(H.find("excess_pressure_min")->at(k)), std::fabs(H.find("excess_pressure_max")->at(k))});
        out.speed_max = std::max(out.speed_max, H.find("max_particle_speed")->at(k));
      }
    } catch (const RunError& e) {
      out.threw = true;
      out.message = e.what();
      break;
    }
    out.t_reached = sys.time;
  }
  return out;
}
}  // namespace

TEST_CASE("item-8 column: a saturated column under a surcharge at 1 Pa s runs stably or stops with RunError", "[verification]") {
  const OneOmpThread one_thread;
  // Each run either stays within physical bounds or throws mhslide::RunError (exit 1 in the tools),
  // never produces unbounded numbers silently. Bounds: |p'| at most the effective vertical stress at
  // the column's base (the buoyant weight of disks and lid over the width: an excess pore pressure
  // above it would float the whole column, the liquefaction ceiling), and disk speeds at most ten
  // times the fluid-off run's largest (the same column shaken the same way: the box moves at up to
  // 0.26 m/s once the sine's 5 ms ramp is done, and the column amplifies it: disks in its middle
  // reach 1.2 m/s at 6 ms; the pore water can only add drag and inertia to that). Measured: on the 3.5 d grid both regimes run stably; on the 1.3 d grid the
  // dynamic regime blows up and is stopped by max_excess_pressure (2 rho_s g H = 1.2e7 Pa) at
  // t = 2.0 ms; its p' had already reached 1.05e7 Pa, 2.6 times the effective overburden, and its
  // disks 4 m/s by t = 1.5 ms. auto runs stably on both.
  const ItemEight col = item_eight_column();
  const EightRun off = run_item_eight(col, false, FluidRegime::automatic);
  const EightRun dyn = run_item_eight(col, true, FluidRegime::dynamic);
  const EightRun aut = run_item_eight(col, true, FluidRegime::automatic);
  const long fine = 8;  // cells of 1.3 d
  const EightRun dynf = run_item_eight(col, true, FluidRegime::dynamic, fine);
  const EightRun autf = run_item_eight(col, true, FluidRegime::automatic, fine);
  std::string report = "item-8 column (10 x 30 hex + lid, 1000 g, mu_f 1 Pa s, shaken, 6 ms model; 'fine': cells of 1.3 d): "
                       "effective stress at the base " +
                       std::to_string(col.sigma_base) + " Pa\n";
  for (auto [name, r] : {std::pair<const char*, const EightRun*>{"fluid off", &off}, {"dynamic", &dyn}, {"auto", &aut}, {"dynamic fine", &dynf}, {"auto fine", &autf}}) {
    char line[300];
    std::snprintf(line, sizeof line, "  %s: n_c %ld, reached t = %.4g s, max |p'| %.4g Pa, max disk speed %.4g m/s, %s", name, r->nc,
                  r->t_reached, r->p_max, r->speed_max, r->threw ? "stopped with RunError: " : "stable\n");
    report += line;
    if (r->threw) report += r->message + "\n";
  }
  WARN(report);
  REQUIRE_FALSE(off.threw);
  CHECK(off.speed_max > 0);
  for (const EightRun* r : {&dyn, &aut, &dynf, &autf}) {
    if (r->threw) {
      CHECK(r->message.find("physical bounds") != std::string::npos);
    } else {
      CHECK(r->t_reached >= 0.99 * 6e-3);
      CHECK(r->p_max <= col.sigma_base);
      CHECK(r->speed_max <= 10 * off.speed_max);
    }
  }
}

// =============================================================================================
TEST_CASE("drained interaction: a drained cell's drag is Darcy's at any slip and carries no Magnus lift; open water keeps the full law",
          "[verification]") {
  const OneOmpThread one_thread;
  // Two packed cells of 4 x 4 touching d50 disks (2D solid fraction pi/4, eps_3D 0.40: w = 0 under
  // auto) and one cell of 4 d x 4 d holding a single disk (eps_3D 0.99: w = 1), all at rest and
  // spinning at 300 rad/s, in a uniform flow of 2 m/s: a slip at which Ergun's inertial term is
  // about 120 times its viscous one (1.75 rho w d eps/(150 (1 - eps) mu) at eps = 0.40), so a drag that kept it
  // could not pass for Darcy's by accident. Expected (docs/fluid.md, "Regimes"): with
  // drained_interaction = darcy (the default) the packed disks' drag coefficient is the law's
  // slow-flow limit, k(eps, d, 0), to round-off (1e-10: the rate k/rho_s read back times rho_s), and their Magnus lift is zero; the lone disk gets
  // the full law at its slip and the full lift. With darcy off, or in the dynamic regime, every disk
  // gets the full law and the lift.
  const double d = kD, omega = 300.0, slip = 2.0;
  auto run = [&](FluidRegime regime, bool darcy, std::vector<double>& k, std::vector<double>& lift, std::vector<double>& eps) {
    DemSystem sys;
    sys.gravity = {0.0, -kStandardGravity};
    add_square_lattice(sys.particles, 0.0, 0.0, 8, 4, d, kRhoS);  // cells (0, 0) and (1, 0)
    sys.particles.add(sys.particles.size() + 1, 14.0 * d, 2.0 * d, 0.5 * d, kRhoS);  // alone in cell (3, 0)
    for (std::size_t i = 0; i < sys.particles.size(); ++i) sys.particles.omega[i] = omega;
    sys.particles.update_derived();
    FluidParams fp = testing::water_grid(0.0, 0.0, 16.0 * d, 8.0 * d, 4, 2);  // the upper row of cells: open water
    fp.regime.regime = regime;
    Fluid fluid;
    fluid.initialize(fp, kStandardGravity);
    std::fill(fluid.state.u.begin(), fluid.state.u.end(), slip);
    Coupling cpl;
    cpl.params.drained_darcy = darcy;
    cpl.params.pressure_gradient = false;  // external fx/fy then carry the Magnus lift alone
    cpl.map_particles_to_fluid(sys, fluid);
    cpl.fluid_forces_on_particles(sys, fluid);
    k.clear();
    lift.clear();
    eps.clear();
    for (std::size_t i = 0; i < sys.particles.size(); ++i) {
      k.push_back(sys.external.drag_rate[i] * sys.particles.density[i]);  // sphere-to-disk: rate = k / rho_s
      lift.push_back(std::hypot(sys.external.fx[i], sys.external.fy[i]));
      eps.push_back(fluid.state.eps[static_cast<std::size_t>(fluid.cell_index_at(sys.particles.x[i], sys.particles.y[i]))]);
    }
  };
  const FluidProperties water{kRhoF, 1e-3};
  std::vector<double> k, lift, eps;
  run(FluidRegime::automatic, true, k, lift, eps);
  const std::size_t lone = k.size() - 1;
  REQUIRE(eps[0] <= 0.6);  // drained (0.40)
  REQUIRE(eps[lone] > 0.95);
  for (std::size_t i = 0; i < lone; ++i) {
    INFO("packed disk " << i);
    CHECK(k[i] == Approx(drag_ergun_wen_yu(water, eps[i], d, 0.0)).epsilon(1e-10));
    CHECK(lift[i] == 0.0);
  }
  const double k_full_packed = drag_ergun_wen_yu(water, eps[0], d, slip);
  CHECK(k_full_packed > 15.0 * drag_ergun_wen_yu(water, eps[0], d, 0.0));  // the slip is deep in Forchheimer's range
  CHECK(k[lone] == Approx(drag_ergun_wen_yu(water, eps[lone], d, slip)).epsilon(1e-10));
  const double lift_lone = lift[lone];
  CHECK(lift_lone > 0.0);
  for (FluidRegime regime : {FluidRegime::automatic, FluidRegime::dynamic}) {
    run(regime, regime == FluidRegime::dynamic, k, lift, eps);  // auto with darcy off; dynamic with darcy on (no effect)
    INFO("regime " << fluid_regime_name(regime));
    for (std::size_t i = 0; i < lone; ++i) {
      CHECK(k[i] == Approx(k_full_packed).epsilon(1e-10));
      CHECK(lift[i] > 0.0);
    }
    CHECK(lift[lone] == Approx(lift_lone).epsilon(1e-10));
  }
}
