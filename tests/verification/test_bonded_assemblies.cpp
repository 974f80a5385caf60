// Verification of bonded assemblies in the DEM engine (docs/physics.md sections 2-3, 2.5): a contact-
// bonded pair in tension and in shear against the closed-form two-body solution, a cantilevered
// strip held by MH bonds against the static deflection of a chain of rotational springs (and the
// same strip unbonded or with point contact bonds, which cannot hold it), and two cascades of
// breaks (an axial crushing cascade with break loads known in closed form, and a dynamic peel).
//
// Units: SI, per metre of disk thickness (mass rho pi r^2, inertia m r^2/2). Disks have d50 = 7.6 mm.
// Fixed disks: walls are never bonded, and a huge density does not fix a disk under gravity (every
// disk falls at g whatever its mass). A held disk is therefore reset after every step: position,
// zero velocity and spin, and its stored force set to -m g and its torque to 0, so the first half
// kick of the next step gives it zero acceleration. It then has zero velocity throughout the step
// and feeds no spurious increments to the incremental shear and rolling springs. (Resetting only
// position and velocity after the step is not enough: the half kick gives the disk v = (dt/2) a,
// the springs integrate it, and a bonded cantilever creeps at ~0.1 rad/s.)
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>
#include <stdexcept>
#include <utility>
#include <vector>

#include "contact/bond_state.hpp"
#include "contact/mh_bond.hpp"
#include "core/error.hpp"
#include "integrate/dem_system.hpp"
#include "particles/particle_store.hpp"
#include "scene/bonding.hpp"
#include "walls/wall.hpp"

using namespace mhslide;
using Catch::Detail::Approx;

namespace {

constexpr double kRho = 2600.0;   // Table 1 grain density
constexpr double kR = 0.0038;     // d50 = 7.6 mm
constexpr double kD = 2.0 * kR;
// Centre spacing of touching disks in the strips: a 1e-10 m overlap (0.06 N/m preload, 5e-5 of a
// disk's weight) so install_contact_bonds (which takes gap <= 0 only) never sees a round-off gap.
constexpr double kSpacing = kD - 1e-10;

std::size_t index_of(const DemSystem& s, uint64_t id) {
  for (std::size_t i = 0; i < s.particles.size(); ++i)
    if (s.particles.id[i] == id) return i;
  throw std::logic_error("particle id not found");
}

double kinetic_energy(const DemSystem& s) {
  return s.particles.kinetic_energy_translational() + s.particles.kinetic_energy_rotational();
}

// A disk held in place (position, velocity and, if hold_rotation, angle and spin) after each step;
// with rise_speed != 0 its y follows y0 + rise_speed t (a driver) and x may be left free.
struct Held {
  uint64_t id;
  double x, y, angle;
  bool hold_x = true, hold_rotation = true;
  double rise_speed = 0.0;
  std::size_t idx = 0;
};

void apply_holds(DemSystem& s, std::vector<Held>& holds) {
  auto& p = s.particles;
  for (auto& h : holds) {
    if (h.idx >= p.size() || p.id[h.idx] != h.id) h.idx = index_of(s, h.id);  // reordered at a rebuild
    const std::size_t i = h.idx;
    if (h.hold_x) {
      p.x[i] = h.x;
      p.vx[i] = 0.0;
      p.fx[i] = -p.mass[i] * s.gravity.x;
    }
    p.y[i] = h.y + h.rise_speed * s.time;
    p.vy[i] = h.rise_speed;
    p.fy[i] = -p.mass[i] * s.gravity.y;
    if (h.hold_rotation) {
      p.angle[i] = h.angle;
      p.omega[i] = 0.0;
      p.torque[i] = 0.0;
    }
  }
}

std::vector<Held> hold_ids(const DemSystem& s, const std::vector<uint64_t>& ids) {
  std::vector<Held> out;
  for (auto id : ids) {
    const std::size_t i = index_of(s, id);
    out.push_back({id, s.particles.x[i], s.particles.y[i], s.particles.angle[i]});
  }
  return out;
}

// The MH bond of the slope's hydrate zone used in the strips: S = 40 %, 283.15 K, sigma_w = 12 MPa
// (q_max = 5.6 * 0.65 = 3.64 MPa, B = 4.816 mm, R_c = 17.53 kN/m, K_m^b = K_n B^2/12 = 1160 N m/rad).
MhBondParams strip_mh_params() {
  MhBondParams p;
  p.saturation = 0.40;
  return p;
}
std::pair<double, double> strip_environment(double, double) { return {283.15, 12e6}; }

// The pair separation velocity 2v that drives a two-disk contact bond to a peak spring force F with
// no dashpots: (1/2) m_eff (2v)^2 = F^2/(2 K) -> 2v = F/sqrt(K m_eff).
double pair_speed_for_force(double force, double stiffness, double m_eff) {
  return force / std::sqrt(stiffness * m_eff);
}

struct PairRun {
  double peak_tension = 0;      // N/m, largest -F_n of the intact bond
  double break_time = -1;       // s, from the break log
  double break_force = 0;       // N/m, -F_n at the break step
  double separation_speed = 0;  // m/s after the break
  std::size_t breaks = 0;
  int mode = 0, kind = 0;
  double break_x = 0, break_y = 0;
  double dt = 0;
};

// Two d50 disks, touching (overlap exactly 0: x = -+r), contact-bonded, pulled apart by opposite
// initial velocities -+v along x. Zero gravity, no dashpots: the bond is an undamped spring between
// two masses, F(t) = -F_max sin(omega t), omega = sqrt(K_n/m_eff), F_max = 2v sqrt(K_n m_eff).
PairRun pull_pair(double v, double factor, double duration) {
  DemSystem sys;
  sys.settings.threads = 1;
  sys.settings.jiang.normal_damping_ratio = 0.0;
  sys.settings.jiang.shear_damping_ratio = 0.0;
  sys.settings.time_step_factor = factor;
  sys.gravity = {0.0, 0.0};
  sys.particles.add(1, -kR, 0.0, kR, kRho, -v, 0.0);
  sys.particles.add(2, kR, 0.0, kR, kRho, v, 0.0);
  sys.initialize();
  const BondInstallReport rep = install_contact_bonds(sys, ContactBondParams{}, [](uint32_t, uint32_t) { return true; });
  REQUIRE(rep.installed == 1);
  REQUIRE(sys.bonds.size() == 1);
  sys.check_time_step();
  PairRun out;
  out.dt = sys.dt();
  const auto steps = static_cast<uint64_t>(duration / sys.dt());
  for (uint64_t s = 0; s < steps; ++s) {
    const bool intact_before = sys.bonds[0].kind == kContactBond;
    sys.advance(1);
    if (sys.bonds[0].kind == kContactBond) out.peak_tension = std::max(out.peak_tension, -sys.bonds[0].normal_force);
    else if (intact_before) out.break_force = -sys.bonds[0].normal_force;  // the spring force that broke it
  }
  out.breaks = sys.breaks.size();
  if (!sys.breaks.empty()) {
    const auto& b = sys.breaks.front();
    out.break_time = b.time;
    out.mode = b.mode;
    out.kind = b.kind;
    out.break_x = b.x;
    out.break_y = b.y;
    CHECK(std::set<uint64_t>{b.id_i, b.id_j} == std::set<uint64_t>{1, 2});
  }
  const std::size_t a = index_of(sys, 1), b = index_of(sys, 2);
  out.separation_speed = sys.particles.vx[b] - sys.particles.vx[a];
  return out;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
TEST_CASE("contact-bonded pair: carries tension up to 1 kN/m, breaks in tension above it", "[verification]") {
  const double K = 6e8, m = kRho * 3.14159265358979323846 * kR * kR, m_eff = 0.5 * m;
  const double omega = std::sqrt(K / m_eff);  // 1.0087e5 rad/s, period 62.3 us
  const double period = 2.0 * 3.14159265358979323846 / omega;
  // dt = 0.05 dt_crit: omega dt = 0.05 (126 steps per period). The velocity-Verlet amplitude error
  // is O((omega dt)^2/8) = 3e-4 and sampling the peak at whole steps loses at most
  // 1 - cos(omega dt/2) = 3e-4, so 1 % on the peak is a safe bound that still catches a wrong K or
  // a dashpot left on (r_n = 0.1 takes 15 % off the first peak).
  const double tol_peak = 0.01;

  SECTION("98 % and 80 % of the strength: tension reached, no break") {
    for (double frac : {0.80, 0.98}) {
      const double v = 0.5 * pair_speed_for_force(frac * 1000.0, K, m_eff);
      const PairRun r = pull_pair(v, 0.05, 3.0 * period);
      std::printf("[bonded pair] F_max target %.1f N/m  peak tension %.3f N/m  breaks %zu\n", frac * 1000.0,
                  r.peak_tension, r.breaks);
      CHECK(r.breaks == 0);
      CHECK(r.peak_tension == Approx(frac * 1000.0).epsilon(tol_peak));
      // Still bonded after three periods: the pair oscillates about contact, it has not separated.
      CHECK(std::fabs(r.separation_speed) <= 2.0 * v * (1.0 + tol_peak));
    }
  }
  SECTION("102 % and 120 % of the strength: tension break, logged with time, place and mode") {
    for (double frac : {1.02, 1.20}) {
      const double v = 0.5 * pair_speed_for_force(frac * 1000.0, K, m_eff);
      // dt = 0.01 dt_crit here so the break instant (resolved to one step) is sharp.
      const PairRun r = pull_pair(v, 0.01, 1.0 * period);
      // Closed form: -F_n = F_max sin(omega t) first reaches 1000 N/m at t_b = asin(1000/F_max)/omega.
      const double t_b = std::asin(1.0 / frac) / omega;
      // Energy: the tension break zeroes the force, so the spring energy F_b^2/(2K) is lost and the
      // pair separates at sqrt((2v)^2 - F_b^2/(K m_eff)).
      const double v_sep = std::sqrt(4.0 * v * v - r.break_force * r.break_force / (K * m_eff));
      std::printf("[bonded pair] F_max %.1f N/m  break at %.4e s (closed form %.4e s, dt %.2e)  F_b %.2f N/m  "
                  "v_sep %.5f m/s (energy %.5f)  mode %d\n",
                  frac * 1000.0, r.break_time, t_b, r.dt, r.break_force, r.separation_speed, v_sep, r.mode);
      REQUIRE(r.breaks == 1);
      CHECK(r.mode == kBreakTension);
      CHECK(r.kind == kContactBond);
      CHECK(r.peak_tension <= 1000.0);  // never above strength while intact
      CHECK(r.break_force > 1000.0);
      // The log time is the end of the breaking step: the crossing lies in [t - dt, t]; half a
      // step more covers the O(omega dt)^2 phase error of the integrator.
      CHECK(r.break_time == Approx(t_b).margin(1.5 * r.dt));
      // The contact point: disk 1's surface, x = -r - v t_b + r ~ -1e-6 m, y = 0.
      CHECK(std::fabs(r.break_x) < 1e-5);
      CHECK(r.break_y == 0.0);
      // The discrete break is resolved to one step: the separation speed can differ from the energy
      // value by at most one step's impulse on the relative motion, dt F_b/m_eff (~1.5 %).
      CHECK(r.separation_speed == Approx(v_sep).margin(r.dt * r.break_force / m_eff));
      CHECK(r.separation_speed > 0.0);
    }
  }
}

TEST_CASE("contact-bonded pair in shear: no slip below the shear strength, F_s = K_s u_s", "[verification]") {
  // Opposite tangential velocities -+v_t along y on two bonded disks in contact along x. The contact-
  // point slip u_s obeys u'' = -(6 K_s/m) u (contact-point mobility 1/m + r^2/I per disk = 3/m, two
  // disks), so |F_s| peaks at K_s * 2 v_t/omega_s = 2 v_t sqrt(K_s m/6). No dashpots (analytic peak).
  const double Ks = 4e8, m = kRho * 3.14159265358979323846 * kR * kR;
  const double omega_s = std::sqrt(6.0 * Ks / m);  // 1.426e5 rad/s
  const double period = 2.0 * 3.14159265358979323846 / omega_s;

  auto run = [&](double peak, bool bonded, double& max_fs, double& max_residual, double& final_slip,
                 std::size_t& breaks, int& mode) {
    const double vt = 0.5 * peak / std::sqrt(Ks * m / 6.0);
    DemSystem sys;
    sys.settings.threads = 1;
    sys.settings.jiang.normal_damping_ratio = 0.0;
    sys.settings.jiang.shear_damping_ratio = 0.0;
    sys.settings.time_step_factor = 0.05;
    sys.gravity = {0.0, 0.0};
    sys.particles.add(1, -kR, 0.0, kR, kRho, 0.0, -vt);
    sys.particles.add(2, kR, 0.0, kR, kRho, 0.0, vt);
    sys.initialize();
    if (bonded) {
      REQUIRE(install_contact_bonds(sys, ContactBondParams{}, [](uint32_t, uint32_t) { return true; }).installed == 1);
    }
    max_fs = 0;
    max_residual = 0;
    const auto steps = static_cast<uint64_t>(5.0 * period / sys.dt());
    for (uint64_t s = 0; s < steps; ++s) {
      sys.advance(1);
      const std::size_t a = index_of(sys, 1), b = index_of(sys, 2);
      const auto& p = sys.particles;
      // Slip measured from the disk states (t ~ +y while the pair turns < 5e-3 rad):
      // u_s = (y_2 - y_1) - (theta_1 r + theta_2 r).
      const double us = (p.y[b] - p.y[a]) - (p.angle[a] * p.radius[a] + p.angle[b] * p.radius[b]);
      final_slip = us;
      double fs = 0;
      if (bonded && !sys.bonds.empty() && sys.bonds[0].kind == kContactBond) fs = sys.bonds[0].shear_force;
      else fs = p.fy[b];  // unbonded: the tangential contact force on disk 2
      max_fs = std::max(max_fs, std::fabs(fs));
      if (!bonded || sys.bonds[0].kind == kContactBond) max_residual = std::max(max_residual, std::fabs(fs + Ks * us));
    }
    breaks = sys.breaks.size();
    mode = breaks ? sys.breaks.front().mode : 0;
  };

  double max_fs, resid, slip;
  std::size_t breaks;
  int mode;
  SECTION("70 % of the shear strength: elastic, no slip, no break") {
    run(700.0, true, max_fs, resid, slip, breaks, mode);
    std::printf("[bonded shear] peak |F_s| %.3f N/m (closed form 700)  max |F_s + K_s u_s| %.3e N/m  breaks %zu\n",
                max_fs, resid, breaks);
    CHECK(breaks == 0);
    // Same integrator error budget as the tension test (omega_s dt = 0.07): 1 %.
    CHECK(max_fs == Approx(700.0).epsilon(0.01));
    // Elastic at every step: F_s = -K_s u_s within 1 % of the peak (the brief). The only departures
    // are the rotation of t with the pair (< 5e-3 rad, cos error 1e-5) and the normal motion.
    CHECK(resid < 0.01 * 700.0);
    // The slip stays within the elastic amplitude 700/K_s = 1.75 um: it oscillates, it does not run.
    CHECK(std::fabs(slip) <= 1.01 * 700.0 / Ks);
  }
  SECTION("the same motion unbonded slides freely: no shear force, slip grows as 2 v_t t") {
    run(700.0, false, max_fs, resid, slip, breaks, mode);
    const double vt = 0.5 * 700.0 / std::sqrt(Ks * m / 6.0);
    std::printf("[bonded shear] unbonded: max |F_s| %.3e N/m  slip %.4e m (2 v_t t = %.4e m)\n", max_fs, slip,
                2.0 * vt * 5.0 * period);
    CHECK(max_fs == 0.0);  // zero normal force: the Coulomb cap is zero
    CHECK(slip == Approx(2.0 * vt * 5.0 * period).epsilon(0.01));  // 1 %: whole steps in 5 periods (1/450)
  }
  SECTION("120 % of the shear strength: shear break logged") {
    run(1200.0, true, max_fs, resid, slip, breaks, mode);
    std::printf("[bonded shear] 1200 N/m target: breaks %zu mode %d\n", breaks, mode);
    CHECK(breaks == 1);
    CHECK(mode == kBreakShear);
    CHECK(resid < 0.01 * 1200.0);  // elastic up to the break
  }
}

// ---------------------------------------------------------------------------------------------
namespace {

enum class StripBond { none, mh, contact };

struct Cantilever {
  double tip_drop_mid = 0, tip_drop_end = 0;  // m (positive down) at 80 % and 100 % of the run
  double predicted = 0;                       // m, static chain-of-springs value (MH only)
  std::size_t bonds = 0, breaks = 0;
  double rolling_stiffness = 0;
  double max_stretch = 0;  // m, largest |centre distance - 2r| between neighbours at the end
};

// A row of 12 touching d50 disks along x at y = 0; disks 0 and 1 held (clamp), 10 free disks
// cantilevered under 1 g. Local damping 0.7 (PFC's, as the deposit stage) brings it to rest; it
// leaves the static equilibrium unchanged.
Cantilever run_cantilever(StripBond bond, double duration) {
  constexpr int kN = 12;
  DemSystem sys;
  sys.settings.threads = 1;
  sys.settings.local_damping = 0.7;
  sys.gravity = {0.0, -9.81};
  for (int k = 0; k < kN; ++k) sys.particles.add(k, k * kSpacing, 0.0, kR, kRho);
  sys.initialize();
  Cantilever out;
  if (bond == StripBond::mh) {
    const auto rep = install_mh_bonds(sys, strip_mh_params(), [](uint32_t, uint32_t) { return true; }, strip_environment);
    out.bonds = rep.installed;
  } else if (bond == StripBond::contact) {
    ContactBondParams cb;
    cb.normal_strength = cb.shear_strength = 1e9;  // far above any load: only the kinematics matter
    out.bonds = install_contact_bonds(sys, cb, [](uint32_t, uint32_t) { return true; }).installed;
  }
  sys.check_time_step();
  auto holds = hold_ids(sys, {0, 1});
  apply_holds(sys, holds);
  const double y_tip0 = sys.particles.y[index_of(sys, kN - 1)];
  const auto steps = static_cast<uint64_t>(duration / sys.dt());
  for (uint64_t s = 0; s < steps; ++s) {
    sys.advance(1);
    apply_holds(sys, holds);
    if (s + 1 == (steps * 4) / 5) out.tip_drop_mid = y_tip0 - sys.particles.y[index_of(sys, kN - 1)];
  }
  out.tip_drop_end = y_tip0 - sys.particles.y[index_of(sys, kN - 1)];
  out.breaks = sys.breaks.size();
  for (int k = 0; k + 1 < kN; ++k) {
    const std::size_t a = index_of(sys, k), b = index_of(sys, k + 1);
    const double dist = std::hypot(sys.particles.x[b] - sys.particles.x[a], sys.particles.y[b] - sys.particles.y[a]);
    out.max_stretch = std::max(out.max_stretch, std::fabs(dist - 2.0 * kR));
  }
  if (bond == StripBond::mh) {
    // Static prediction: rigid disks joined at their contact points by rotational springs K_m^b (the
    // bonded moment) and shear springs K_s^b. Joint k (between disks k and k+1, k = 1..10) carries
    // the weight V_k = n m g of the n = 11 - k outboard disks and the moment M_k = m g d n^2/2 (their
    // centres lie 0.5 d, 1.5 d, ... beyond the contact point). The rotation drops by M_k/K_m across
    // it, and the centres follow y_{k+1} - y_k = r (theta_k + theta_{k+1}) - V_k/K_s.
    const double Km = sys.bonds[0].rolling_stiffness, Ks = sys.bonds[0].shear_stiffness;
    const double w = sys.particles.mass[0] * 9.81;
    out.rolling_stiffness = Km;
    double theta = 0.0, y = 0.0;
    for (int k = 1; k < kN - 1; ++k) {
      const double n = kN - 1 - k;
      const double theta_next = theta - w * kSpacing * n * n / 2.0 / Km;
      y += kR * (theta + theta_next) - n * w / Ks;
      theta = theta_next;
    }
    out.predicted = -y;
  }
  return out;
}

}  // namespace

TEST_CASE("cantilevered strip: MH bonds hold it (static deflection), unbonded or pin-bonded it falls",
          "[verification]") {
  const double duration = 0.1;  // s: 5e4 steps; the bonded strip's first mode (~60 Hz) rings out in it
  SECTION("MH bonds: holds, tip deflection small, steady and as the chain of rotational springs") {
    const Cantilever c = run_cantilever(StripBond::mh, duration);
    std::printf("[cantilever] MH bonds %zu  K_m^b %.1f N m/rad  tip drop %.4e m at 0.8 T, %.4e m at T, static "
                "prediction %.4e m  breaks %zu\n",
                c.bonds, c.rolling_stiffness, c.tip_drop_mid, c.tip_drop_end, c.predicted, c.breaks);
    REQUIRE(c.bonds == 11);
    CHECK(c.breaks == 0);
    // K_m^b = K_n B^2/12 with B = 4.816 mm: 6e8 * 2.3194e-5/12 = 1159.7 N m/rad.
    CHECK(c.rolling_stiffness == Approx(6e8 * 4.816060e-3 * 4.816060e-3 / 12.0).epsilon(1e-6));
    CHECK(c.tip_drop_end > 0.0);
    CHECK(c.tip_drop_end < 0.02 * kD);  // small: a fiftieth of a diameter
    // Steady: the last fifth of the run moves the tip by under 1 % of its deflection.
    CHECK(std::fabs(c.tip_drop_end - c.tip_drop_mid) < 0.01 * c.tip_drop_end);
    // The linear small-rotation model (rotations < 2e-3 rad: second-order terms ~1e-3) with the
    // 0.06 N/m preload neglected: 1 % leaves room for that and the last ringing, and fails if the
    // bonded moment were missing (no static solution), K_m^b off by 2 %, or a held disk crept.
    CHECK(c.tip_drop_end == Approx(c.predicted).epsilon(0.01));
  }
  SECTION("unbonded: the free disks fall, the tip drops more than a diameter") {
    const Cantilever c = run_cantilever(StripBond::none, duration);
    std::printf("[cantilever] unbonded: tip drop %.4e m (d = %.4e m)\n", c.tip_drop_end, kD);
    CHECK(c.tip_drop_end > kD);
  }
  SECTION("contact bonds (no moment) cannot hold it: a row of point bonds is a mechanism") {
    const Cantilever c = run_cantilever(StripBond::contact, duration);
    std::printf("[cantilever] contact bonds %zu: tip drop %.4e m  breaks %zu\n", c.bonds, c.tip_drop_end, c.breaks);
    REQUIRE(c.bonds == 11);
    std::printf("[cantilever] contact bonds: largest |distance - 2r| of neighbours %.3e m\n", c.max_stretch);
    CHECK(c.breaks == 0);             // strength 1e9 N/m: nothing breaks ...
    CHECK(c.max_stretch < 1e-5);      // ... the neighbours stay joined (weight/K_n ~ 1e-8 m, 1e-5 for margin) ...
    CHECK(c.tip_drop_end > kD);       // ... yet the disks roll over each other and the strip folds down
  }
}

// ---------------------------------------------------------------------------------------------
TEST_CASE("cascade: axial crushing of an MH-bonded strip, bonds break one after another at known loads",
          "[verification]") {
  // A row of 12 bonded d50 disks along x pressed against a fixed wall at x = -r by a body force
  // g(t) along -x ramped linearly to 1.1 R_c/m over 0.3 s. Joint k (disks k, k+1) carries the body
  // force of the 11 - k outboard disks: it crushes when (11 - k) m g = R_c. The strip is straight and
  // loaded along its axis, so shear and moment stay exactly zero and every break is a crushing one;
  // after it the contact stays loaded (section 2.5), so the next joint is loaded on.
  constexpr int kN = 12;
  DemSystem sys;
  sys.settings.threads = 1;
  sys.settings.max_speed = 1.0;  // m/s: a quasi-static test; faster would be an instability (RunError)
  sys.gravity = {0.0, 0.0};
  for (int k = 0; k < kN; ++k) sys.particles.add(k, k * kSpacing, 0.0, kR, kRho);
  Wall wall;
  wall.name = "left";
  wall.a = {-kR, -kD};
  wall.b = {-kR, kD};
  sys.walls.push_back(wall);
  sys.initialize();
  const auto rep = install_mh_bonds(sys, strip_mh_params(), [](uint32_t, uint32_t) { return true; }, strip_environment);
  REQUIRE(rep.installed == kN - 1);
  sys.check_time_step();
  const double Rc = sys.bonds[0].compressive_strength;
  for (const auto& b : sys.bonds) REQUIRE(b.compressive_strength == Rc);
  // R_c = kappa_c q_max B = 3.64e6 Pa * 4.816060e-3 m = 17530.46 N/m.
  CHECK(Rc == Approx(3.64e6 * 4.816060e-3).epsilon(1e-6));
  const double m = sys.particles.mass[0];
  const double ramp = 0.3, g_end = 1.1 * Rc / m, gdot = g_end / ramp;

  double work_in = 0, ke_max = 0, v_max = 0;
  bool energy_ok = true, finite = true;
  const auto steps = static_cast<uint64_t>(ramp / sys.dt());
  REQUIRE_NOTHROW([&] {
    for (uint64_t s = 0; s < steps; ++s) {
      sys.gravity = {-gdot * (sys.time + sys.dt()), 0.0};
      sys.advance(1);
      const auto& p = sys.particles;
      for (std::size_t i = 0; i < p.size(); ++i) {
        work_in += p.mass[i] * sys.gravity.x * p.vx[i] * sys.dt();  // power of the body force
        v_max = std::max(v_max, std::hypot(p.vx[i], p.vy[i]));
        if (!std::isfinite(p.x[i])) finite = false;
      }
      const double ke = kinetic_energy(sys);
      ke_max = std::max(ke_max, ke);
      // Passivity: springs store, dashpots and breaks dissipate, so KE never exceeds the work in
      // (a 1e-9 J/m floor for the first steps, where both are round-off).
      if (ke > work_in + 1e-9) energy_ok = false;
    }
  }());
  std::printf("[cascade crush] R_c %.2f N/m  breaks %zu  work in %.4e J/m  KE max %.3e J/m  v max %.3e m/s\n", Rc,
              sys.breaks.size(), work_in, ke_max, v_max);
  CHECK(finite);
  CHECK(energy_ok);
  CHECK(v_max < 0.05);  // quasi-static: far below max_speed, no break released energy
  REQUIRE(sys.breaks.size() == kN - 1);
  CHECK(sys.intact_bonds(kMhBond) == 0);
  int previous_joint = -1;
  double previous_time = 0;
  for (const auto& b : sys.breaks) {
    const int joint = static_cast<int>(std::min(b.id_i, b.id_j));
    const double g_b = gdot * b.time, g_pred = Rc / ((kN - 1 - joint) * m);
    std::printf("[cascade crush] joint %2d  t %.5f s  g %.5e m/s^2 (closed form %.5e, %+0.3f %%)  x %.5f m  mode %d\n",
                joint, b.time, g_b, g_pred, 100.0 * (g_b / g_pred - 1.0), b.x, b.mode);
    CHECK(std::max(b.id_i, b.id_j) == static_cast<uint64_t>(joint + 1));  // a joint of the strip
    CHECK(joint == previous_joint + 1);    // one after another, from the loaded end outward
    CHECK(b.time >= previous_time);
    CHECK(b.mode == kBreakCrushing);
    CHECK(b.kind == kMhBond);
    // Quasi-static: the lowest axial mode (~1e4 rad/s) against a first break after 25 ms leaves a
    // ramp lag below 1/(omega t) = 0.4 %, damped further by the dashpots; the end-of-step time adds
    // dt/t < 1e-4. 1 % on the break load.
    CHECK(g_b == Approx(g_pred).epsilon(0.01));
    // Position: the contact point. At the break the strip is shortened by the overlaps between the
    // wall and the joint, all on the K_n branch (bonded K_n^b = K_n, crushed contacts and the wall
    // loading along K_n): the wall carries N m g, joint j < k carries (N - 1 - j) m g, and the point
    // sits within joint k's own overlap R_c/K_n = 2.9e-5 m (the log gives disk i's surface point).
    double shortening = kN;
    for (int j = 0; j < joint; ++j) shortening += kN - 1 - j;
    shortening *= m * g_b / 6e8;
    CHECK(b.x == Approx((joint + 0.5) * kSpacing - shortening).margin(Rc / 6e8));
    CHECK(b.y == 0.0);
    previous_joint = joint;
    previous_time = b.time;
  }
}

TEST_CASE("cascade: peeling a bonded strip, breaks one after another, stable and all logged", "[verification]") {
  // Two rows of 12 touching d50 disks: the bottom row held; the top row joined to it by vertical
  // contact bonds (300 N/m in tension and shear) and along itself by MH bonds (R_c = 17.5 kN/m, so
  // the strip is far stronger than its attachment). The top row's last disk is lifted at 0.02 m/s
  // (x and rotation free, as a roller). The strip peels off: the vertical bonds break one after
  // another from the lifted end, up to the last one, which then acts as a pin. Zero gravity, the section 1 dashpots (r_n = r_s = 0.1), no local
  // damping: each break is a sudden release, the stress test of the hand-over.
  constexpr int kN = 12;
  constexpr uint64_t kTop = 100;
  const double lift_speed = 0.02;
  DemSystem sys;
  sys.settings.threads = 1;
  sys.settings.max_speed = 1.0;  // m/s: 50 times the driver; above it advance() throws RunError
  sys.gravity = {0.0, 0.0};
  for (int k = 0; k < kN; ++k) sys.particles.add(k, k * kSpacing, 0.0, kR, kRho);
  for (int k = 0; k < kN; ++k)
    sys.particles.add(kTop + k, k * kSpacing, kSpacing, kR, kRho, 0.0, k == kN - 1 ? lift_speed : 0.0);
  sys.initialize();
  const auto& ids = sys.particles.id;
  auto vertical = [&](uint32_t i, uint32_t j) { return ids[i] % kTop == ids[j] % kTop && ids[i] != ids[j]; };
  auto top_row = [&](uint32_t i, uint32_t j) { return ids[i] >= kTop && ids[j] >= kTop; };
  ContactBondParams cb;
  cb.normal_strength = cb.shear_strength = 300.0;
  REQUIRE(install_contact_bonds(sys, cb, vertical).installed == kN);
  REQUIRE(install_mh_bonds(sys, strip_mh_params(), top_row, strip_environment).installed == kN - 1);
  sys.check_time_step();
  std::vector<uint64_t> bottom;
  for (int k = 0; k < kN; ++k) bottom.push_back(k);
  auto holds = hold_ids(sys, bottom);
  {
    auto driver = hold_ids(sys, {kTop + kN - 1});
    driver[0].hold_x = false;
    driver[0].hold_rotation = false;
    driver[0].rise_speed = lift_speed;
    holds.push_back(driver[0]);
  }
  apply_holds(sys, holds);
  const double m = sys.particles.mass[0];

  // Energy in: the driver supplies -F_y v per unit time to keep its disk on course (F_y the
  // contact force on it); it starts with (1/2) m v^2 of its own.
  double work_in = 0.5 * m * lift_speed * lift_speed, ke_max = 0, v_max = 0;
  bool energy_ok = true, finite = true;
  const double duration = 0.05;
  const auto steps = static_cast<uint64_t>(duration / sys.dt());
  REQUIRE_NOTHROW([&] {
    for (uint64_t s = 0; s < steps; ++s) {
      sys.advance(1);
      const std::size_t d = index_of(sys, kTop + kN - 1);
      work_in += -sys.particles.fy[d] * lift_speed * sys.dt();
      apply_holds(sys, holds);
      const auto& p = sys.particles;
      for (std::size_t i = 0; i < p.size(); ++i) {
        if (!std::isfinite(p.x[i]) || !std::isfinite(p.vx[i])) finite = false;
        v_max = std::max(v_max, std::hypot(p.vx[i], p.vy[i]));
      }
      const double ke = kinetic_energy(sys);
      ke_max = std::max(ke_max, ke);
      // KE bounded by the energy put in. 5 %: the driver's work is a one-point quadrature of a
      // force that jumps at each break, and the held bottom row's reset removes (never adds) energy.
      if (ke > 1.05 * work_in) energy_ok = false;
    }
  }());
  std::printf("[cascade peel] breaks %zu  intact: contact %zu, MH %zu  work in %.4e J/m  KE max %.4e J/m  "
              "v max %.4e m/s\n",
              sys.breaks.size(), sys.intact_bonds(kContactBond), sys.intact_bonds(kMhBond), work_in, ke_max, v_max);
  CHECK(finite);
  CHECK(energy_ok);
  CHECK(v_max < sys.settings.max_speed);
  // The peel ran through: every vertical bond but the last broke. The last (disks 0-100) is a pin:
  // a contact bond has no moment, so once it alone holds the strip, the strip turns about it
  // under the driver (x free) and loads it no more (zero gravity).
  CHECK(sys.intact_bonds(kContactBond) == 1);
  // Every break is in the log, once: the broken bonds are exactly the logged pairs (the store
  // drops broken bonds at neighbour rebuilds, so count from the installed ones).
  const std::size_t broken = 2 * kN - 1 - sys.intact_bonds(kContactBond) - sys.intact_bonds(kMhBond);
  CHECK(sys.breaks.size() == broken);
  std::set<std::pair<uint64_t, uint64_t>> pairs;
  int vertical_breaks = 0;
  double previous_x = 1e9, previous_time = 0;
  bool ordered = true;
  for (const auto& b : sys.breaks) {
    const auto key = std::minmax(b.id_i, b.id_j);
    CHECK(pairs.insert(key).second);  // no pair logged twice
    const bool is_vertical = key.second == key.first + kTop;
    std::printf("[cascade peel] t %.5f s  pair %llu-%llu  x %.5f y %.5f m  mode %d kind %d\n", b.time,
                (unsigned long long)key.first, (unsigned long long)key.second, b.x, b.y, b.mode, b.kind);
    // A position on the strip: between the first and last disk, at the level of the joint.
    CHECK(b.x > -kR);
    CHECK(b.x < (kN - 1) * kSpacing + kR);
    if (is_vertical) {
      ++vertical_breaks;
      CHECK(b.kind == kContactBond);
      CHECK((b.mode == kBreakTension || b.mode == kBreakShear));
      CHECK(b.y == Approx(0.5 * kSpacing).margin(0.1 * kD));  // the contact point between the rows
      CHECK(b.x == Approx(static_cast<double>(key.first) * kSpacing).margin(0.1 * kD));
      if (b.x > previous_x + 0.5 * kD) ordered = false;  // the front runs from the lifted end
      CHECK(b.time >= previous_time);
      previous_x = b.x;
      previous_time = b.time;
    }
  }
  CHECK(vertical_breaks == kN - 1);
  CHECK(pairs.count({0, kTop}) == 0);
  CHECK(ordered);
}
