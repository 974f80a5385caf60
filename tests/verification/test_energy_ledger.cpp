// Verification of the DEM energy ledger (integrate/energy_ledger.hpp): in every scene the state
// energies (kinetic, elastic springs) and the ledger's independently computed work and
// dissipation terms must close,
//   kinetic + elastic - (kinetic_0 + elastic_0) - (W_gravity + W_walls + W_external) + D = 0,
// to 1 % of the largest term (tighter where the scene allows, justified at each check). What is
// left is the integrator's own error: a contact's first and last step (the force has a kink inside
// the step) and a bond break (a force jump) each gain or lose up to (omega dt)^2/4 of the contact's
// collision energy, with either sign; it shrinks as dt^2 (checked in the binary collision).
//
// Units: SI, per metre of disk thickness (mass rho pi r^2, inertia m r^2/2).
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <stdexcept>
#include <vector>

#include "contact/bond_state.hpp"
#include "core/constants.hpp"
#include "integrate/dem_system.hpp"
#include "particles/particle_store.hpp"
#include "scene/bonding.hpp"
#include "walls/wall.hpp"

using namespace mhslide;
using Catch::Detail::Approx;

namespace {

constexpr double kRho = 2600.0;  // Table 1 grain density
constexpr double kR50 = 0.0038;  // d50 = 7.6 mm
constexpr double kG1000 = 1000.0 * kStandardGravity;  // the centrifuge's 1000 g, m/s^2

// A small deterministic generator (splitmix64), so the scenes do not depend on the library's.
struct Rng {
  uint64_t s;
  explicit Rng(uint64_t seed) : s(seed) {}
  double uniform() {
    uint64_t z = (s += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    z ^= z >> 31;
    return static_cast<double>(z >> 11) * 0x1.0p-53;
  }
  double uniform(double a, double b) { return a + (b - a) * uniform(); }
};

std::size_t index_of(const DemSystem& s, uint64_t id) {
  for (std::size_t i = 0; i < s.particles.size(); ++i)
    if (s.particles.id[i] == id) return i;
  throw std::logic_error("particle id not found");
}

// The closure of the ledger since the reference state (k0, e0).
struct Closure {
  double residual = 0;  // J/m
  double scale = 0;     // the largest term, J/m
  double relative() const { return scale > 0 ? std::fabs(residual) / scale : 0.0; }
};

Closure closure(const DemSystem& s, double k0, double e0, const char* label) {
  const EnergyLedger& L = s.energy;
  const double k = s.kinetic_energy(), e = s.elastic_energy();
  Closure c;
  c.residual = L.residual(k, e, k0, e0);
  // The API's own closure agrees (same reference state).
  CHECK(s.energy_residual() == Approx(c.residual).margin(1e-12 * (std::fabs(k) + std::fabs(e) + std::fabs(k0) + 1e-30)));
  for (double t : {k, e, k0, e0, L.work_gravity, L.work_walls, L.work_external, L.dashpot, L.friction, L.hysteresis,
                   L.rolling, L.bond_breakage, L.local_damping})
    c.scale = std::max(c.scale, std::fabs(t));
  std::printf("[energy] %s: kinetic %.6g (from %.6g) elastic %.6g (from %.6g) | W_gravity %.6g W_walls %.6g "
              "W_external %.6g | dashpot %.6g friction %.6g hysteresis %.6g rolling %.6g bond_breakage %.6g "
              "local_damping %.6g | residual %.3e J/m = %.3e of the largest term\n",
              label, k, k0, e, e0, L.work_gravity, L.work_walls, L.work_external, L.dashpot, L.friction, L.hysteresis,
              L.rolling, L.bond_breakage, L.local_damping, c.residual, c.relative());
  return c;
}

// Starts the ledger: on, zeroed, reference energies of the current state.
void start_ledger(DemSystem& s, double& k0, double& e0) {
  s.energy.enabled = true;
  s.reset_energy_ledger();
  k0 = s.kinetic_energy();
  e0 = s.elastic_energy();
}

UnbondedJiangParams table1_law(double sp = 0.6, double rn = 0.1, double rs = 0.1, double beta = 0.5, double mu = 0.5) {
  UnbondedJiangParams p;
  p.normal_stiffness = 6e8;
  p.shear_stiffness = 4e8;
  p.plastic_ratio = sp;
  p.normal_damping_ratio = rn;
  p.shear_damping_ratio = rs;
  p.rolling_width_ratio = beta;
  p.friction = mu;
  return p;
}

// A loose assembly of n polydisperse disks (d = 6-9 mm) on a jittered grid in a box of width
// `width`, with random velocities up to v0 and spins up to w0.
void box_scene(DemSystem& sys, int n, double width, uint64_t seed, double v0, double w0, bool lid = false) {
  Rng rng(seed);
  const double pitch = 1.15 * 0.009;
  const int per_row = static_cast<int>(width / pitch);
  for (int k = 0; k < n; ++k) {
    const int row = k / per_row, col = k % per_row;
    const double r = 0.5 * rng.uniform(0.006, 0.009);
    const double x = (col + 0.5) * pitch + rng.uniform(-0.05, 0.05) * pitch;
    const double y = (row + 0.5) * pitch + rng.uniform(-0.05, 0.05) * pitch;
    sys.particles.add(static_cast<uint64_t>(k + 1), x, y, r, kRho, rng.uniform(-v0, v0), rng.uniform(-v0, v0),
                      rng.uniform(-w0, w0));
  }
  const int rows = (n + per_row - 1) / per_row;
  sys.walls = make_box_walls(0.0, per_row * pitch, 0.0, (rows + 2) * pitch, lid);
}

// ---------------------------------------------------------------------------------------------
struct CollisionRun {
  double e = 0;           // normal restitution
  double ke0 = 0, ke1 = 0;  // before and after
  double m_eff = 0, v_rel = 0, dt = 0;
  Closure c;
  EnergyLedger L;
};

// Two d50 disks in the centre-of-mass frame, closing at v_rel along x (and sliding at vt_rel along
// y, spinning at +w and -w), no gravity; the run ends 50 steps after they separate.
CollisionRun binary_collision(const UnbondedJiangParams& p, double factor, double v_rel, double vt_rel, double w,
                              const char* label) {
  DemSystem sys;
  sys.settings.jiang = p;
  sys.settings.threads = 1;
  sys.settings.time_step_factor = factor;
  sys.gravity = {0.0, 0.0};
  const double r = kR50, m = disk_mass(r, kRho);
  const double dt_guess = factor * std::sqrt(m / p.critical_stiffness());
  const double gap = v_rel * 3.37 * dt_guess;  // first touch at a fractional step
  sys.particles.add(1, -r - 0.5 * gap, 0.0, r, kRho, 0.5 * v_rel, 0.5 * vt_rel, w);
  sys.particles.add(2, r + 0.5 * gap, 0.0, r, kRho, -0.5 * v_rel, -0.5 * vt_rel, -w);
  sys.initialize();
  double k0 = 0, e0 = 0;
  start_ledger(sys, k0, e0);
  CollisionRun out;
  out.ke0 = k0;
  out.m_eff = 0.5 * m;
  out.v_rel = v_rel;
  bool touched = false;
  for (int s = 0; s < 100000; ++s) {
    sys.advance(1);
    if (sys.touching_contacts() > 0) touched = true;
    else if (touched) break;
  }
  REQUIRE(touched);
  sys.advance(50);
  REQUIRE(sys.touching_contacts() == 0);
  const std::size_t a = index_of(sys, 1), b = index_of(sys, 2);
  out.e = (sys.particles.vx[b] - sys.particles.vx[a]) / v_rel;
  out.ke1 = sys.kinetic_energy();
  out.c = closure(sys, k0, e0, label);
  out.L = sys.energy;
  out.dt = sys.dt();
  return out;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
TEST_CASE("energy ledger: binary collision with dashpots and plasticity", "[verification][energy]") {
  const UnbondedJiangParams p = table1_law(0.6, 0.1, 0.1, 0.5, 0.5);

  SECTION("head-on: dissipated = 1/2 m_eff v^2 (1 - e^2), closure within the kink bound, shrinking as dt^2") {
    for (double factor : {0.2, 0.05, 0.0125}) {
      char label[64];
      std::snprintf(label, sizeof label, "head-on collision, dt = %.4g dt_crit", factor);
      const CollisionRun r = binary_collision(p, factor, 1.0, 0.0, 0.0, label);
      const double lost = 0.5 * r.m_eff * r.v_rel * r.v_rel * (1.0 - r.e * r.e);
      std::printf("[energy] e = %.5f, 1/2 m v^2 (1 - e^2) = %.6g J/m, ledger dissipated %.6g J/m "
                  "(dashpot %.6g, hysteresis %.6g)\n", r.e, lost, r.L.dissipated(), r.L.dashpot, r.L.hysteresis);
      CHECK(r.e > 0.5);
      CHECK(r.e < 0.8);
      CHECK(r.L.dashpot > 0.05 * lost);
      CHECK(r.L.hysteresis > 0.2 * lost);
      CHECK(r.L.friction == 0.0);
      CHECK(r.L.rolling == 0.0);
      CHECK(r.L.work_gravity == 0.0);
      CHECK(r.L.work_walls == 0.0);
      CHECK(r.L.work_external == 0.0);
      // No gravity, no walls and free flight after the contact: the kinetic energy lost is
      // exactly 1/2 m_eff v^2 (1 - e^2) with the measured e (a consistency check of the test).
      CHECK(r.ke0 - r.ke1 == Approx(lost).epsilon(1e-9));
      // The residual is the integrator's error at the contact's first step (loading line, omega
      // = sqrt(K_n/m_eff)) and last step (unloading line, sqrt(K_un/m_eff)): each at most
      // (omega dt)^2/4 of the energy then in the contact. Bound: the sum of both with the
      // approach energy, i.e. (K_n + K_un) dt^2 / (4 m_eff) x ke0 (3.3 % at the default dt,
      // ~ 2e-4 at dt/16).
      const double kink_bound = (p.normal_stiffness + p.normal_stiffness / p.plastic_ratio) * r.dt * r.dt /
                                (4.0 * r.m_eff) * r.ke0;
      CHECK(std::fabs(r.c.residual) <= kink_bound);
      CHECK(r.c.relative() < 0.01);  // the task's 1 %, met at the default dt as well
      CHECK(r.L.dissipated() == Approx(lost).margin(kink_bound));
    }
  }

  SECTION("oblique with spin: friction and rolling slip booked") {
    // Closing at 1 m/s with 2 m/s of tangential slip: the contact slides from the first step
    // (2 m/s against mu K_n/K_s x 1 m/s = 0.75 m/s); the opposite spins (+-200 rad/s, 400 rad/s
    // relative) turn the rolling spring K_m dtheta = 0.2 N m/m per step against a cap of
    // F_n beta R_bar/6 ~ 0.3 N m/m per kN/m: it reaches the cap.
    const CollisionRun r = binary_collision(p, 0.05, 1.0, 2.0, 200.0, "oblique collision with spin, dt = 0.05 dt_crit");
    CHECK(r.L.friction > 0.0);
    CHECK(r.L.rolling > 0.0);
    CHECK(r.L.hysteresis > 0.0);
    CHECK(r.L.dashpot > 0.0);
    CHECK(r.ke0 - r.ke1 == Approx(r.L.dissipated()).epsilon(2e-3));
    CHECK(r.c.relative() < 2e-3);  // dt = 0.05 dt_crit: the kink error is ~(0.05)^2 of the energy
  }
}

TEST_CASE("energy ledger: disks settling in a box under gravity with friction and rolling", "[verification][energy]") {
  DemSystem sys;
  sys.settings.jiang = table1_law();
  sys.settings.threads = 1;
  sys.gravity = {0.0, -kG1000};
  box_scene(sys, 300, 0.17, 7, 0.5, 50.0);
  SECTION("viscous dashpots only") {
    sys.initialize();
    double k0 = 0, e0 = 0;
    start_ledger(sys, k0, e0);
    sys.advance(6000);
    const Closure c = closure(sys, k0, e0, "300 disks settling, 6000 steps");
    const EnergyLedger& L = sys.energy;
    CHECK(L.work_gravity > 0.0);
    CHECK(L.work_walls == 0.0);  // the box does not move
    CHECK(L.friction > 0.0);
    CHECK(L.rolling > 0.0);
    CHECK(L.hysteresis > 0.0);
    CHECK(L.dashpot > 0.0);
    CHECK(L.local_damping == 0.0);
    CHECK(L.bond_breakage == 0.0);
    // Hundreds of impacts whose first/last-step errors have either sign: they average out
    // (measured 1.8e-3).
    CHECK(c.relative() < 0.01);
  }
  SECTION("with local damping 0.7") {
    sys.settings.local_damping = 0.7;
    sys.initialize();
    double k0 = 0, e0 = 0;
    start_ledger(sys, k0, e0);
    sys.advance(6000);
    const Closure c = closure(sys, k0, e0, "300 disks settling with local damping 0.7, 6000 steps");
    CHECK(sys.energy.local_damping > 0.0);
    CHECK(sys.energy.local_damping > 0.1 * sys.energy.dissipated());
    CHECK(c.relative() < 0.01);  // measured 2.5e-4: local damping makes the impacts gentle
  }
}

TEST_CASE("energy ledger: box shaken horizontally, work of the walls", "[verification][energy]") {
  DemSystem sys;
  sys.settings.jiang = table1_law();
  sys.settings.threads = 1;
  sys.gravity = {0.0, -kG1000};
  box_scene(sys, 250, 0.17, 11, 0.0, 0.0);
  sys.initialize();
  sys.advance(5000);  // let the disks fall and pile up first (ledger off)
  double k0 = 0, e0 = 0;
  start_ledger(sys, k0, e0);
  // docs/physics.md section 4 at model scale: f = 3000 Hz, A = 0.5 g x 1000; x_w = -(A/w^2) sin(w t),
  // velocity -(A/w) cos(w t) taken at the middle of each step (the drift's velocity).
  const double f = 3000.0, A = 0.5 * kG1000, w = 2.0 * kPi * f;
  const double t0 = sys.time;
  for (int s = 0; s < 5000; ++s) {
    const double t = sys.time - t0 + 0.5 * sys.dt();
    const Vec2 v{-(A / w) * std::cos(w * t), 0.0};
    for (auto& wall : sys.walls) wall.velocity = v;
    sys.advance(1);
  }
  const Closure c = closure(sys, k0, e0, "250 disks in a box shaken at 3000 Hz, 0.5 g x 1000, 5000 steps");
  const EnergyLedger& L = sys.energy;
  CHECK(std::fabs(L.work_walls) > 0.1 * c.scale);
  CHECK(L.work_walls > 0.0);  // the shaking puts energy in
  CHECK(L.dashpot > 0.0);
  CHECK(L.friction > 0.0);
  CHECK(c.relative() < 0.01);  // measured 3.9e-4
}

TEST_CASE("energy ledger: bonded assemblies loaded until bonds break", "[verification][energy]") {
  // A hexagonal block of touching d50 disks (overlap 1e-10 m so install_contact_bonds, which takes
  // gap <= 0, bonds every neighbour pair).
  auto hex_block = [](DemSystem& sys, int cols, int rows, double y0) {
    const double s = 2.0 * kR50 - 1e-10;
    uint64_t id = 1;
    for (int j = 0; j < rows; ++j)
      for (int i = 0; i < cols; ++i)
        sys.particles.add(id++, kR50 + i * s + (j % 2) * 0.5 * s, y0 + kR50 + j * s * std::sqrt(3.0) / 2.0, kR50, kRho);
  };

  SECTION("contact bonds torn apart by a stretching velocity field (tension breaks)") {
    DemSystem sys;
    sys.settings.jiang = table1_law();
    sys.settings.threads = 1;
    sys.gravity = {0.0, 0.0};
    hex_block(sys, 12, 10, 0.0);
    sys.initialize();
    const BondInstallReport rep = install_contact_bonds(sys, ContactBondParams{}, [](uint32_t, uint32_t) { return true; });
    REQUIRE(rep.installed > 200);
    sys.check_time_step();
    // v = 30 s^-1 x (position - centre) plus a spin about the centre: each bond is stretched at about
    // 0.23 m/s, beyond the 0.006 m/s that loads a contact bond to its 1 kN/m strength.
    double cx = 0, cy = 0;
    for (std::size_t i = 0; i < sys.particles.size(); ++i) { cx += sys.particles.x[i]; cy += sys.particles.y[i]; }
    cx /= sys.particles.size();
    cy /= sys.particles.size();
    for (std::size_t i = 0; i < sys.particles.size(); ++i) {
      const double dx = sys.particles.x[i] - cx, dy = sys.particles.y[i] - cy;
      sys.particles.vx[i] = 30.0 * dx - 10.0 * dy;
      sys.particles.vy[i] = 30.0 * dy + 10.0 * dx;
    }
    double k0 = 0, e0 = 0;
    start_ledger(sys, k0, e0);
    sys.advance(3000);
    const Closure c = closure(sys, k0, e0, "contact-bonded block torn apart, 3000 steps");
    int modes[5] = {0, 0, 0, 0, 0};
    for (const auto& b : sys.breaks) modes[std::clamp(b.mode, 0, 4)]++;
    std::printf("[energy] breaks %zu of %zu bonds (tension %d, crushing %d, shear-rolling %d, shear %d)\n",
                sys.breaks.size(), rep.installed, modes[kBreakTension], modes[kBreakCrushing],
                modes[kBreakShearRolling], modes[kBreakShear]);
    CHECK(sys.breaks.size() > 50);
    CHECK(sys.energy.bond_breakage > 0.0);
    CHECK(sys.energy.work_walls == 0.0);
    // Tighter than 1 % (measured 4e-8): every contact is loaded from the start (no first-step kink),
    // the bond springs are linear (the trapezoid is exact), a tension break hands over at zero
    // force and the fragments fly apart; only a few re-contacts leave an integration error.
    CHECK(c.relative() < 1e-4);
  }

  SECTION("MH bonds crushed by a lid under 1000 g (shear-rolling and tension breaks, moving wall)") {
    DemSystem sys;
    sys.settings.jiang = table1_law();
    sys.settings.threads = 1;
    sys.gravity = {0.0, -kG1000};
    hex_block(sys, 10, 8, 0.0);
    // Room on the right for the block to bulge; the lid 0.2 mm above the top row.
    double y_top = 0;
    for (double y : sys.particles.y) y_top = std::max(y_top, y + kR50);
    const double width = 12.0 * 2.0 * kR50, top = y_top + 2e-4;
    sys.walls = make_box_walls(0.0, width, 0.0, top, true);
    sys.initialize();
    MhBondParams mh;
    mh.saturation = 0.40;
    const BondInstallReport rep = install_mh_bonds(sys, mh, [](uint32_t, uint32_t) { return true; },
                                                   [](double, double) { return std::make_pair(283.15, 12e6); });
    REQUIRE(rep.installed > 150);
    sys.check_time_step();
    double k0 = 0, e0 = 0;
    start_ledger(sys, k0, e0);
    Wall* lid = nullptr;
    for (auto& w : sys.walls)
      if (w.name == "lid") lid = &w;
    REQUIRE(lid);
    // 0.5 m/s down for 3000 steps (2.4 mm): the lid load passes R_c = 17.5 kN/m per contact
    // after ~0.1 mm of travel into the block, crushing the bonds row by row.
    lid->velocity = {0.0, -0.5};
    sys.advance(3000);
    const Closure c = closure(sys, k0, e0, "MH-bonded block crushed by a lid, 3000 steps");
    int modes[5] = {0, 0, 0, 0, 0};
    for (const auto& b : sys.breaks) modes[std::clamp(b.mode, 0, 4)]++;
    std::printf("[energy] breaks %zu of %zu bonds (tension %d, crushing %d, shear-rolling %d, shear %d)\n",
                sys.breaks.size(), rep.installed, modes[kBreakTension], modes[kBreakCrushing],
                modes[kBreakShearRolling], modes[kBreakShear]);
    CHECK(sys.breaks.size() > 10);
    CHECK(sys.energy.bond_breakage > 0.0);
    CHECK(sys.energy.work_walls > 0.0);
    CHECK(c.relative() < 0.01);  // measured 2.3e-4
  }
}

TEST_CASE("energy ledger: external forces with implicit drag, static buoyancy", "[verification][energy]") {
  DemSystem sys;
  sys.settings.jiang = table1_law();
  sys.settings.threads = 1;
  sys.gravity = {0.0, -kG1000};
  box_scene(sys, 200, 0.17, 3, 0.3, 20.0);
  sys.buoyancy.enabled = true;
  sys.buoyancy.sea_level = 1.0;  // all disks submerged
  sys.initialize();
  // A seepage-like explicit force and a drag toward a fluid velocity u, with drag rates spanning
  // k dt = 0.01 to 10 (the implicit kick is stable for any).
  sys.external.enabled = true;
  sys.external.resize(sys.particles.size());
  Rng rng(5);
  for (std::size_t i = 0; i < sys.particles.size(); ++i) {
    const double m = sys.particles.mass[i];
    sys.external.fx[i] = m * rng.uniform(-200.0, 200.0);
    sys.external.fy[i] = m * rng.uniform(0.0, 3000.0);
    sys.external.drag_rate[i] = std::pow(10.0, rng.uniform(-2.0, 1.0)) / sys.dt();
    sys.external.ux[i] = rng.uniform(-0.2, 0.2);
    sys.external.uy[i] = rng.uniform(-0.1, 0.3);
  }
  double k0 = 0, e0 = 0;
  start_ledger(sys, k0, e0);
  sys.advance(4000);
  const Closure c = closure(sys, k0, e0, "200 submerged disks with explicit forces and drag, 4000 steps");
  CHECK(std::fabs(sys.energy.work_external) > 0.1 * c.scale);
  CHECK(sys.energy.work_gravity != 0.0);
  // Measured 2e-5. The kicks' work of the implicit drag is exact; booking the law's dashpot power
  // at the predicted velocity instead (ContactForces::dissipated_power x dt) would be 3x off here.
  CHECK(c.relative() < 0.01);
}

TEST_CASE("energy ledger: off by default, no effect on the trajectory, deterministic", "[verification][energy]") {
  auto make = [](DemSystem& sys, int threads) {
    sys.settings.jiang = table1_law();
    sys.settings.threads = threads;
    sys.gravity = {0.0, -kG1000};
    box_scene(sys, 300, 0.17, 7, 0.5, 50.0);
  };
  SECTION("off: every accumulator stays zero; on: the same trajectory to the bit") {
    DemSystem off, on;
    make(off, 1);
    make(on, 1);
    off.initialize();
    REQUIRE_FALSE(off.energy.enabled);
    on.energy.enabled = true;
    on.initialize();
    on.reset_energy_ledger();
    off.advance(1500);
    on.advance(1500);
    const EnergyLedger& L = off.energy;
    for (double t : {L.work_gravity, L.work_walls, L.work_external, L.dashpot, L.friction, L.hysteresis, L.rolling,
                     L.bond_breakage, L.local_damping})
      CHECK(t == 0.0);
    CHECK(L.dissipated() == 0.0);
    CHECK(on.energy.work_gravity > 0.0);
    bool same = on.particles.size() == off.particles.size();
    for (std::size_t i = 0; same && i < off.particles.size(); ++i)
      same = on.particles.x[i] == off.particles.x[i] && on.particles.y[i] == off.particles.y[i] &&
             on.particles.vx[i] == off.particles.vx[i] && on.particles.vy[i] == off.particles.vy[i] &&
             on.particles.omega[i] == off.particles.omega[i] && on.particles.fx[i] == off.particles.fx[i];
    CHECK(same);
    // reset() zeroes the accumulators and keeps the switch.
    on.energy.reset();
    CHECK(on.energy.enabled);
    CHECK(on.energy.work_gravity == 0.0);
    CHECK(on.energy.dissipated() == 0.0);
  }
  SECTION("two threads: the ledger is the same to the bit run after run, the trajectory unchanged by it") {
    // A touching hexagonal block with random velocities (contacts, sliding and plastic loading from
    // the first step), 120 disks on two threads so pairs and dashpot forces cross the thread
    // boundary. Few steps: two OpenMP threads on a loaded two-core machine spend most of a small
    // step in barriers.
    auto block = [](DemSystem& sys, bool ledger) {
      sys.settings.jiang = table1_law();
      sys.settings.threads = 2;
      sys.settings.min_particles_per_thread = 50;
      sys.gravity = {0.0, -kG1000};
      Rng rng(9);
      const double s = 2.0 * kR50 - 1e-6;
      uint64_t id = 1;
      for (int j = 0; j < 10; ++j)
        for (int i = 0; i < 12; ++i)
          sys.particles.add(id++, kR50 + i * s + (j % 2) * 0.5 * s, kR50 + j * s * std::sqrt(3.0) / 2.0, kR50, kRho,
                            rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), rng.uniform(-100.0, 100.0));
      sys.walls = make_box_walls(0.0, 13.0 * s, 0.0, 12.0 * s, false);
      sys.energy.enabled = ledger;
      sys.initialize();
      if (ledger) sys.reset_energy_ledger();
      sys.advance(40);
    };
    DemSystem off, on1, on2;
    block(off, false);
    block(on1, true);
    block(on2, true);
    REQUIRE(on1.threads() == 2);
    bool same = on1.particles.size() == off.particles.size();
    for (std::size_t i = 0; same && i < off.particles.size(); ++i)
      same = on1.particles.x[i] == off.particles.x[i] && on1.particles.vx[i] == off.particles.vx[i] &&
             on1.particles.omega[i] == off.particles.omega[i];
    CHECK(same);
    const EnergyLedger &a = on1.energy, &b = on2.energy;
    CHECK(a.work_gravity == b.work_gravity);
    CHECK(a.work_walls == b.work_walls);
    CHECK(a.dashpot == b.dashpot);
    CHECK(a.friction == b.friction);
    CHECK(a.hysteresis == b.hysteresis);
    CHECK(a.rolling == b.rolling);
    CHECK(on1.elastic_energy() == on2.elastic_energy());
    CHECK(on1.energy_residual() == on2.energy_residual());
    CHECK(a.dashpot > 0.0);
    CHECK(a.friction > 0.0);
    CHECK(a.hysteresis > 0.0);
    CHECK(std::fabs(on1.energy_residual()) < 0.01 * std::max(on1.kinetic_energy(), a.dissipated()));
  }
}
