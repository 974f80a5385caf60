// Wave damping is measured, not assumed (docs/physics.md 13.2, issue 13 item 2, docs/shaking.md).
//
// 1. A layer of disks at 1000 g, fluid off, in the study's box (floor and side walls moving as one
//    rigid body, lib/walls/base_motion), whose fundamental shear mode (a quarter wavelength over its
//    height) sits near 3 kHz: shaken by a small 3 kHz input (1e-4 g prototype; shear strain about
//    5e-6), then left to ring. The damping ratio is read from the decay of the layer's kinetic
//    energy, E ~ exp(-2 xi w t), over 18 input periods of free ringing (the kinetic energy is a sum
//    over the normal modes with no cross terms, so the beating of the box's closely spaced modes
//    does not bias it, as a point's amplitude would), with w the ringing frequency (phase drift of
//    a lock-in of the layer's top at 3 kHz). With no dashpots (r = 0, xi = 0) that is the floor
//    xi_0 of hysteresis, slip and scattering; with Kelvin-Voigt dashpots at xi = 1 % and 3 % the
//    dashpots' part (measured - floor) must be within 20 % of the set xi (a Kelvin-Voigt mode at w
//    has xi w/w_0: the layer is tuned to within 10 % of 3 kHz, and w/w_0 is reported). The same
//    with every contact MH-bonded checks the bond dashpots (their own floor measured too), and the
//    study's r = 0.1 and the floor at 10 and 100 times the input (slip and hysteresis growing with
//    strain) are reported.
// 2. A rigid side wall's reflection of a pulse: a compression pulse (a 3 kHz half-sine of the left
//    wall) runs along a confined hexagonal lattice of d50 disks to the right wall (Table 1 law, its
//    friction and dashpots) and back. The reflected over incident amplitude, from the pulse energy
//    sqrt(int v^2 dt) at a station 0.2 m from the wall, corrected by the path's own attenuation
//    measured between two stations, is the wall's reflection coefficient.
//
// The layer has half the study's grain sizes (3.0-4.5 mm, d50 3.8 mm): with the study's own grains a
// quarter wavelength at 3 kHz is under three grains. Run time on one core: about 20 s.
// Units: SI, model scale, per metre of disk thickness.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <complex>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "contact/bonded_jiang.hpp"
#include "contact/viscous_dashpot.hpp"
#include "core/constants.hpp"
#include "core/random.hpp"
#include "fluid_test_helpers.hpp"
#include "integrate/dem_system.hpp"
#include "integrate/equilibrium.hpp"
#include "particles/size_distribution.hpp"
#include "scene/bonding.hpp"
#include "walls/base_motion.hpp"
#include "walls/wall.hpp"

using namespace mhslide;

namespace {

constexpr double kScaleN = 1000.0;
constexpr double kInputHz = 3.0;                          // prototype (the study's input)
constexpr double kModelHz = kInputHz * kScaleN;           // 3 kHz model
constexpr double kW0 = 2.0 * kPi * kModelHz;              // rad/s
constexpr double kPeriod = 1.0 / kModelHz;                // s
constexpr double kGravity = kScaleN * kStandardGravity;   // 1000 g

// The layer: 0.5 m wide (18 times its height, so most of it is far from the side walls), 9 rows of
// disks settled at 1000 g: 28 mm high, fundamental near 2.9-3.0 kHz (V_s about 340 m/s).
constexpr double kLayerWidth = 0.5;
constexpr int kLayerRows = 9;
constexpr double kGrainScale = 0.5;
// dt = 0.12 dt_crit keeps the Kelvin-Voigt step ratio of xi = 3 % below its limit (viscous_dashpot.hpp).
constexpr double kTimeStepFactor = 0.12;

DemSystem settled_layer(long seed) {
  DemSystem s;
  s.settings.threads = 1;
  s.settings.time_step_factor = kTimeStepFactor;
  s.gravity = {0.0, -kGravity};
  SizeDistribution psd;
  psd.d_min *= kGrainScale;
  psd.d50 *= kGrainScale;
  psd.d_max *= kGrainScale;
  Random rng(static_cast<uint64_t>(seed));
  const double pitch = 1.05 * psd.d_max;
  const int columns = static_cast<int>(kLayerWidth / pitch);
  uint64_t id = 1;
  for (int r = 0; r < kLayerRows; ++r)
    for (int c = 0; c < columns; ++c) {
      const double d = psd.draw_diameter(rng);
      const double x = pitch * (c + 0.5 + (r % 2 ? 0.125 : -0.125));
      if (x - 0.5 * d < 0.0 || x + 0.5 * d > kLayerWidth) continue;
      s.particles.add(id++, x, pitch * (r + 0.5), 0.5 * d, 2600.0);
    }
  s.walls = make_box_walls(0.0, kLayerWidth, 0.0, pitch * (kLayerRows + 2), false);
  // Settled quasi-statically with mu = 0.1 and then held at Table 1's mu = 0.5, so that no contact
  // is left at its Coulomb limit (a packing settled at mu = 0.5 with local damping collapses a little
  // when the damping is removed, and that motion would be read as negative damping).
  s.settings.local_damping = 0.7;
  s.settings.jiang.friction = 0.1;
  s.initialize();
  EquilibriumCriterion rest;
  rest.ratio = 1e-4;
  rest.max_speed = 1e-4;
  rest.max_steps = 400000;
  relax_to_equilibrium(s, rest, "damping layer");
  s.settings.jiang.friction = 0.5;
  relax_to_equilibrium(s, rest, "damping layer");
  s.settings.local_damping = 0.0;
  return s;
}

double layer_height(const DemSystem& s) {
  double h = 0;
  for (std::size_t i = 0; i < s.particles.size(); ++i) h = std::max(h, s.particles.y[i] + s.particles.radius[i]);
  return h;
}

struct Dashpots {
  DashpotForm form = DashpotForm::critical_ratio;
  double r = 0.0, xi = 0.0;
};

struct RingDown {
  double damping = 0;        // xi measured, from the kinetic energy's decay at the ringing frequency
  double frequency = 0;      // ringing frequency, Hz
  double amplification = 0;  // top over input velocity amplitude at 3 kHz at the end of the input
};

RingDown ring_down(DemSystem s, const Dashpots& d, double amplitude_g = 1e-4) {
  auto& law = s.settings.jiang;
  law.dashpot_form = d.form;
  law.normal_damping_ratio = law.shear_damping_ratio = d.r;
  law.wave_damping_ratio = d.xi;
  law.wave_angular_frequency = kW0;
  clear_bond_dashpot_cache(s.bonds.data(), s.bonds.size());
  if (d.form == DashpotForm::kelvin_voigt)
    REQUIRE(kelvin_voigt_step_ratio(law.dashpots(), s.dt(), s.critical_time_step()) < kKelvinVoigtStepRatioLimit);
  BaseShakingParams input;
  input.enabled = true;
  input.frequency = kInputHz;
  input.amplitude = amplitude_g;  // g, prototype (1e-4 g: 0.98 m/s^2 model)
  input.ramp_up_cycles = 2;
  input.hold_cycles = 8;
  input.ramp_down_cycles = 2;
  s.time = 0.0;
  const BaseMotion motion = make_base_motion(input, kScaleN);
  const double height = layer_height(s);
  // The top quarter of the layer, away from the side walls, for the lock-in (monitor tag 1).
  for (std::size_t i = 0; i < s.particles.size(); ++i)
    s.particles.monitor[i] = s.particles.y[i] > 0.75 * height && s.particles.x[i] > 0.02 * kLayerWidth &&
                             s.particles.x[i] < 0.98 * kLayerWidth;
  const double dt = s.dt(), t_end = motion.end_time();
  const long steps = static_cast<long>((t_end + 20.0 * kPeriod) / dt);
  std::vector<double> time, top_velocity, kinetic;
  time.reserve(steps);
  for (long k = 0; k < steps; ++k) {
    const double vx = (motion.displacement(s.time + dt) - motion.displacement(s.time)) / dt;  // as run_coupled
    for (auto& w : s.walls) w.velocity = {vx, 0.0};
    s.advance(1);
    double sum = 0;
    int n = 0;
    for (std::size_t i = 0; i < s.particles.size(); ++i)
      if (s.particles.monitor[i] == 1) { sum += s.particles.vx[i]; ++n; }
    time.push_back(s.time);
    top_velocity.push_back(sum / n);
    kinetic.push_back(s.kinetic_energy());
  }
  auto lock_in = [&](double t0, double t1) {
    std::complex<double> z = 0;
    int n = 0;
    for (std::size_t k = 0; k < time.size(); ++k)
      if (time[k] >= t0 && time[k] < t1) { z += top_velocity[k] * std::exp(std::complex<double>(0.0, -kW0 * time[k])); ++n; }
    return 2.0 * z / static_cast<double>(n);
  };
  RingDown out;
  out.amplification = std::abs(lock_in(t_end - 5.0 * kPeriod, t_end - 2.0 * kPeriod)) / (input.amplitude * kStandardGravity * kScaleN / kW0);
  // Windows of 3 input periods from one period after the input has ended.
  const double window = 3.0 * kPeriod;
  std::vector<double> tc, log_energy, phase;
  for (double t0 = t_end + kPeriod; t0 + window <= time.back() + 0.5 * dt; t0 += window) {
    double e = 0;
    int n = 0;
    for (std::size_t k = 0; k < time.size(); ++k)
      if (time[k] >= t0 && time[k] < t0 + window) { e += kinetic[k]; ++n; }
    tc.push_back(t0 + 0.5 * window);
    log_energy.push_back(std::log(e / n));
    phase.push_back(std::arg(lock_in(t0, t0 + window)));
  }
  // Least-squares slope of ln E against t, and the mean phase drift per window.
  const double m = static_cast<double>(tc.size());
  double sx = 0, sy = 0, sxx = 0, sxy = 0, drift = 0;
  for (std::size_t k = 0; k < tc.size(); ++k) {
    sx += tc[k]; sy += log_energy[k]; sxx += tc[k] * tc[k]; sxy += tc[k] * log_energy[k];
    if (k > 0) drift += std::remainder(phase[k] - phase[k - 1], 2.0 * kPi);
  }
  const double rate = (m * sxy - sx * sy) / (m * sxx - sx * sx);  // d ln E / dt
  const double w_ring = kW0 + drift / (m - 1.0) / window;
  out.frequency = w_ring / (2.0 * kPi);
  out.damping = -rate / (2.0 * w_ring);
  return out;
}

std::string describe(const char* name, const RingDown& r) {
  std::ostringstream s;
  s << name << ": xi " << 100 * r.damping << " % at " << r.frequency << " Hz (amplification " << r.amplification << ")";
  return s.str();
}

}  // namespace

TEST_CASE("wave damping is measured, not assumed: a 1000 g layer rings down at the floor plus the set xi",
          "[verification]") {
  mhslide::testing::OneOmpThread one_thread;
  const DemSystem layer = settled_layer(1);
  const double height = layer_height(layer);
  // Kelvin-Voigt at the ringing frequency w gives xi w / w_0 (viscous_dashpot.hpp).
  const RingDown floor = ring_down(layer, {DashpotForm::critical_ratio, 0.0, 0.0});
  const RingDown kv1 = ring_down(layer, {DashpotForm::kelvin_voigt, 0.0, 0.01});
  const RingDown kv3 = ring_down(layer, {DashpotForm::kelvin_voigt, 0.0, 0.03});
  const RingDown seed_r = ring_down(layer, {DashpotForm::critical_ratio, 0.1, 0.0});
  // The floor at larger inputs (no dashpots): slip and hysteresis grow with the strain.
  const RingDown floor_1e3 = ring_down(layer, {DashpotForm::critical_ratio, 0.0, 0.0}, 1e-3);
  const RingDown floor_1e2 = ring_down(layer, {DashpotForm::critical_ratio, 0.0, 0.0}, 1e-2);

  // The same layer with every touching pair MH-bonded (S_MH = 40 %, 283.15 K, 12 MPa pore pressure):
  // the bonds' own Kelvin-Voigt dashpots, with their own floor.
  DemSystem bonded = layer;
  MhBondParams mh;
  mh.saturation = 0.40;
  const BondInstallReport installed =
      install_mh_bonds(bonded, mh, [](uint32_t, uint32_t) { return true; }, [](double, double) { return std::make_pair(283.15, 12e6); });
  REQUIRE(installed.installed > bonded.particles.size());
  const RingDown bonded_floor = ring_down(bonded, {DashpotForm::critical_ratio, 0.0, 0.0});
  const RingDown bonded_kv1 = ring_down(bonded, {DashpotForm::kelvin_voigt, 0.0, 0.01});

  WARN("damping layer: " << layer.particles.size() << " disks, " << 1000 * height << " mm high, dt " << layer.dt()
                         << " s; input 1e-4 g at 3 Hz prototype (3 kHz model)\n  "
                         << describe("floor xi_0 (r = 0, xi = 0)", floor) << "\n  "
                         << describe("kelvin-voigt xi = 1 %", kv1) << " -> dashpots' part "
                         << 100 * (kv1.damping - floor.damping) << " % (xi w/w_0 = " << kv1.frequency / kModelHz
                         << " %)\n  " << describe("kelvin-voigt xi = 3 %", kv3) << " -> dashpots' part "
                         << 100 * (kv3.damping - floor.damping) << " % (xi w/w_0 = " << 3 * kv3.frequency / kModelHz
                         << " %)\n  " << describe("critical-ratio r = 0.1", seed_r) << "\n  "
                         << describe("floor at a 1e-3 g input", floor_1e3) << "\n  "
                         << describe("floor at a 1e-2 g input", floor_1e2) << "\n  bonded ("
                         << installed.installed << " MH bonds): " << describe("floor", bonded_floor) << "; "
                         << describe("xi = 1 %", bonded_kv1) << " -> dashpots' part "
                         << 100 * (bonded_kv1.damping - bonded_floor.damping) << " %");

  // The layer is tuned: its ringing mode is within 10 % of the input frequency, and resonant.
  for (const RingDown* r : {&floor, &kv1, &kv3, &bonded_floor, &bonded_kv1}) {
    CHECK(std::fabs(r->frequency / kModelHz - 1.0) < 0.1);
    CHECK(r->amplification > 5.0);
  }
  // Small strain: the floor is a small fraction of the damping under test.
  CHECK(std::fabs(floor.damping) < 0.002);
  CHECK(std::fabs(bonded_floor.damping) < 0.002);
  CHECK(floor_1e2.damping > floor.damping);  // amplitude-dependent: the DEM's own hysteretic damping
  // The dashpots' part is the set xi within 20 %.
  CHECK((kv1.damping - floor.damping) / 0.01 == Approx(1.0).margin(0.2));
  CHECK((kv3.damping - floor.damping) / 0.03 == Approx(1.0).margin(0.2));
  CHECK((bonded_kv1.damping - bonded_floor.damping) / 0.01 == Approx(1.0).margin(0.2));
}

namespace {

// A hexagonal lattice of d50 disks at zero gravity, every contact pre-compressed to 1 MPa mean
// stress, in a box whose floor, lid and left wall are frictionless (mirror planes for a compression
// wave along x); the right wall is the one under test (the Table 1 law, friction and dashpots).
struct Lattice {
  DemSystem sys;
  double length = 0, pitch = 0;
};

Lattice confined_lattice(double length, int rows) {
  Lattice out;
  DemSystem& s = out.sys;
  const double r = 0.0038, d = 2.0 * r;
  const double delta = 1e6 * d / s.settings.jiang.normal_stiffness;  // overlap of F = sigma d on K_n
  const double pitch = d - delta, row = pitch * std::sqrt(3.0) / 2.0;
  const int per_row = static_cast<int>((length - d) / pitch) + 1;
  s.settings.threads = 1;
  s.gravity = {0.0, 0.0};
  uint64_t id = 1;
  for (int k = 0; k < rows; ++k)
    for (int i = 0; i < per_row - (k % 2); ++i)
      s.particles.add(id++, r - 0.5 * delta + (i + 0.5 * (k % 2)) * pitch, r - 0.5 * delta + k * row, r, 2600.0);
  out.length = 2.0 * (r - 0.5 * delta) + (per_row - 1) * pitch;
  out.pitch = pitch;
  s.walls = make_box_walls(0.0, out.length, 0.0, 2.0 * (r - 0.5 * delta) + (rows - 1) * row, true);
  for (auto& w : s.walls) w.frictionless = w.name != "right";
  // The rows that end half a pitch short of a side wall relax onto it; then the lattice is at rest.
  s.settings.local_damping = 0.7;
  s.initialize();
  EquilibriumCriterion rest;
  rest.ratio = 1e-5;
  rest.max_speed = 0.0;
  rest.max_steps = 200000;
  relax_to_equilibrium(s, rest, "lattice");
  s.settings.local_damping = 0.0;
  for (std::size_t i = 0; i < s.particles.size(); ++i) s.particles.vx[i] = s.particles.vy[i] = s.particles.omega[i] = 0.0;
  return out;
}

struct Reflection {
  double wave_speed = 0;          // m/s, from the incident pulse's arrivals at the two stations
  double path_ratio = 0;          // incident amplitude at the near station over the far one (0.2 m)
  double raw = 0;                 // reflected over incident at the near station
  double coefficient = 0;         // raw corrected by the 0.4 m extra path: the wall's own
};

Reflection wall_reflection(const Lattice& lattice, const Dashpots& d) {
  const double v0 = 1e-3, half_period = 0.5 * kPeriod;  // a 3 kHz half-sine of the left wall
  const double far = lattice.length - 0.4, near = lattice.length - 0.2, half = 0.6 * lattice.pitch;
  // Linear at this amplitude: the pulse's signal is the run with the pulse less the run without
  // (which holds whatever slow residual motion the relaxed lattice still has).
  std::vector<double> time, v_far, v_near;
  for (int pass = 0; pass < 2; ++pass) {
    DemSystem s = lattice.sys;
    auto& law = s.settings.jiang;
    law.dashpot_form = d.form;
    law.normal_damping_ratio = law.shear_damping_ratio = d.r;
    law.wave_damping_ratio = d.xi;
    law.wave_angular_frequency = kW0;
    s.time = 0.0;
    const double dt = s.dt();
    const long steps = static_cast<long>(2.6 * lattice.length / 700.0 / dt);  // to the far station and back, at >= 700 m/s
    time.resize(steps);
    v_far.resize(steps);
    v_near.resize(steps);
    for (long k = 0; k < steps; ++k) {
      const double t = s.time + 0.5 * dt;
      const double push = pass == 1 && t < half_period ? v0 * std::sin(kPi * t / half_period) : 0.0;
      for (auto& w : s.walls) w.velocity = {w.name == "left" ? push : 0.0, 0.0};
      s.advance(1);
      double sf = 0, sn = 0;
      int nf = 0, nn = 0;
      for (std::size_t i = 0; i < s.particles.size(); ++i) {
        const double x = s.particles.x[i];
        if (std::fabs(x - far) < half) { sf += s.particles.vx[i]; ++nf; }
        if (std::fabs(x - near) < half) { sn += s.particles.vx[i]; ++nn; }
      }
      const double sign = pass == 1 ? 1.0 : -1.0;
      time[k] = s.time;
      v_far[k] = (pass == 1 ? v_far[k] : 0.0) + sign * sf / nf;
      v_near[k] = (pass == 1 ? v_near[k] : 0.0) + sign * sn / nn;
    }
  }
  auto peak_time = [&](const std::vector<double>& v, double t0, double t1) {
    double best = 0, at = t0;
    for (std::size_t k = 0; k < time.size(); ++k)
      if (time[k] >= t0 && time[k] < t1 && v[k] > best) { best = v[k]; at = time[k]; }
    return at;
  };
  auto energy = [&](const std::vector<double>& v, double t0, double t1) {
    double e = 0;
    for (std::size_t k = 0; k < time.size(); ++k)
      if (time[k] >= t0 && time[k] < t1) e += v[k] * v[k];
    return e;
  };
  Reflection out;
  const double t_far = peak_time(v_far, 0.0, far / 400.0), t_near = peak_time(v_near, t_far, t_far + 0.2 / 400.0);
  out.wave_speed = (near - far) / (t_near - t_far);
  const double w = 0.2 / out.wave_speed;  // half the time between the incident and reflected pulses at the near station
  const double t_back = t_near + 2.0 * 0.2 / out.wave_speed;
  const double incident_far = energy(v_far, t_far - w, t_far + w), incident_near = energy(v_near, t_near - w, t_near + w);
  const double reflected_near = energy(v_near, t_back - w, t_back + w);
  out.path_ratio = std::sqrt(incident_near / incident_far);
  out.raw = std::sqrt(reflected_near / incident_near);
  out.coefficient = out.raw / (out.path_ratio * out.path_ratio);
  return out;
}

std::string describe(const char* name, const Reflection& r) {
  std::ostringstream s;
  s << name << ": reflected/incident " << r.raw << " (over 0.4 m of path), path amplitude ratio per 0.2 m " << r.path_ratio
    << ", wall " << r.coefficient << "; P wave " << r.wave_speed << " m/s";
  return s.str();
}

}  // namespace

TEST_CASE("a rigid side wall reflects a compression pulse whole: what the box's walls absorb", "[verification]") {
  mhslide::testing::OneOmpThread one_thread;
  const Lattice lattice = confined_lattice(1.0, 8);
  const Reflection none = wall_reflection(lattice, {DashpotForm::critical_ratio, 0.0, 0.0});
  const Reflection kv = wall_reflection(lattice, {DashpotForm::kelvin_voigt, 0.0, 0.003});
  const Reflection seed_r = wall_reflection(lattice, {DashpotForm::critical_ratio, 0.1, 0.0});
  WARN("side wall, " << lattice.sys.particles.size() << " d50 disks, 1 MPa, pulse 1e-3 m/s for 0.17 ms:\n  "
                     << describe("no dashpots", none) << "\n  " << describe("kelvin-voigt xi = 0.3 %", kv) << "\n  "
                     << describe("critical-ratio r = 0.1", seed_r));
  // A rigid wall sends the pulse back whole: with no dashpots it keeps at least 99 % of the amplitude
  // (1 - R^2 <= 2 % of the energy); with dashpots the wall's own share, once the path's attenuation
  // is taken out, is within 3 % of full reflection (the resolution of the correction).
  CHECK(none.raw > 0.99);
  CHECK(none.raw < 1.01);
  for (const Reflection* r : {&none, &kv, &seed_r}) CHECK(r->coefficient == Approx(1.0).margin(0.03));
}
