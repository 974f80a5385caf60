// Unit tests of the Kelvin-Voigt dashpots of a stated wave damping ratio (docs/physics.md 13.2,
// lib/contact/viscous_dashpot.hpp) and of the shake-couple options that set them
// (lib/params/common_params.cpp). Every expected number is computed by hand from c = 2 xi K / w_0,
// so the only tolerance is round-off (relative 1e-12), except quoted rounded numbers.
#include <catch2/catch.hpp>

#include <cmath>
#include <string>
#include <vector>

#include "contact/bond_state.hpp"
#include "contact/bonded_jiang.hpp"
#include "contact/unbonded_jiang.hpp"
#include "contact/viscous_dashpot.hpp"
#include "core/constants.hpp"
#include "core/error.hpp"
#include "integrate/dem_system.hpp"
#include "params/common_params.hpp"
#include "params/parameter_set.hpp"

using namespace mhslide;
using Catch::Detail::Approx;

namespace {
constexpr double kRoundoff = 1e-12;
Approx exact(double v) { return Approx(v).epsilon(kRoundoff).margin(1e-300); }

constexpr double kW0 = 2.0 * kPi * 3000.0;  // the study's 3 Hz input at N = 1000, rad/s

DashpotParams kelvin_voigt(double xi) {
  DashpotParams p;
  p.form = DashpotForm::kelvin_voigt;
  p.wave_damping_ratio = xi;
  p.wave_angular_frequency = kW0;
  return p;
}
}  // namespace

TEST_CASE("Kelvin-Voigt dashpots: c = 2 xi K / w_0 for the normal (elastic branch), shear and rolling springs",
          "[unit]") {
  const double m = 0.0590, Kn = 6e8, Ks = 4e8, sp = 0.6, beta = 0.5, Rbar = 0.0038, xi = 0.003;
  const DashpotCoefficients c = viscous_dashpot_coefficients(kelvin_voigt(xi), m, Kn, Ks, beta, Rbar, sp);
  CHECK(c.normal == exact(2.0 * xi * (Kn / sp) / kW0));
  CHECK(c.shear == exact(2.0 * xi * Ks / kW0));
  const double Km = Kn * std::pow(beta * Rbar, 2) / 12.0;  // Jiang rolling stiffness
  CHECK(c.rolling == exact(2.0 * xi * Km / kW0));
  // Independent number: 2 * 0.003 * 1e9 / 18849.556 = 318.31 N s/m.
  CHECK(c.normal == Approx(318.31).epsilon(1e-4));
  // No mass in it: the same coefficients for any pair of disks (no square root per contact).
  const DashpotCoefficients c2 = viscous_dashpot_coefficients(kelvin_voigt(xi), 100.0 * m, Kn, Ks, beta, Rbar, sp);
  CHECK(c2.normal == c.normal);
  CHECK(c2.shear == c.shear);
  // Each spring's loss per cycle at w_0, pi c w_0 u^2 over 4 pi (K u^2/2), is the stated ratio.
  CHECK(c.normal * kW0 / (2.0 * Kn / sp) == exact(xi));
  CHECK(c.shear * kW0 / (2.0 * Ks) == exact(xi));
  CHECK(c.rolling * kW0 / (2.0 * Km) == exact(xi));
  // A bond's elastic springs (s_p = 1): c = 2 xi K^b / w_0.
  const DashpotCoefficients b = viscous_dashpot_coefficients(kelvin_voigt(xi), m, 2 * Kn, 2 * Ks, 0.0, Rbar);
  CHECK(b.normal == exact(2.0 * xi * 2 * Kn / kW0));
  CHECK(b.rolling == 0.0);
}

TEST_CASE("Kelvin-Voigt dashpots: the damping ratio rises in proportion to frequency", "[unit]") {
  const DashpotParams p = kelvin_voigt(0.01);
  CHECK(kelvin_voigt_damping_at(p, kW0) == exact(0.01));
  CHECK(kelvin_voigt_damping_at(p, 2.0 * kW0) == exact(0.02));
  CHECK(kelvin_voigt_damping_at(p, 0.1 * kW0) == exact(0.001));
}

TEST_CASE("critical-ratio dashpots are the study's Eq 5-7 whatever xi and w_0 hold", "[unit]") {
  const double m = 0.0590, Kn = 6e8, Ks = 4e8, beta = 0.5, Rbar = 0.0038;
  DashpotParams p;  // critical_ratio by default
  p.normal_damping_ratio = 0.1;
  p.shear_damping_ratio = 0.2;
  p.wave_damping_ratio = 0.05;
  p.wave_angular_frequency = kW0;
  const DashpotCoefficients c = viscous_dashpot_coefficients(p, m, Kn, Ks, beta, Rbar, 0.6);
  CHECK(c.normal == exact(0.1 * 2.0 * std::sqrt(m * Kn)));
  CHECK(c.shear == exact(0.2 * 2.0 * std::sqrt(m * Ks)));
  CHECK(c.rolling == exact(std::pow(beta * Rbar, 2) * c.normal / 12.0));
}

TEST_CASE("dashpot parameters: unusable sets are named, the step-stability ratio is c_max dt/m_min", "[unit]") {
  CHECK(std::string(dashpot_params_problem(DashpotParams{})).empty());
  CHECK(std::string(dashpot_params_problem(kelvin_voigt(0.003))).empty());
  DashpotParams no_frequency = kelvin_voigt(0.003);
  no_frequency.wave_angular_frequency = 0.0;
  CHECK_FALSE(std::string(dashpot_params_problem(no_frequency)).empty());
  CHECK_FALSE(std::string(dashpot_params_problem(kelvin_voigt(-0.01))).empty());
  DashpotParams negative_r;
  negative_r.normal_damping_ratio = -0.1;
  CHECK_FALSE(std::string(dashpot_params_problem(negative_r)).empty());
  // c_max dt/m_min = 2 xi (k_max/m_min) dt / w_0 with k_max/m_min = 1/dt_crit^2.
  const double m_min = 0.0735, k_max = 1.2e9, dt_crit = std::sqrt(m_min / k_max), dt = 0.2 * dt_crit, xi = 0.02;
  const double c_max = 2.0 * xi * k_max / kW0;
  CHECK(kelvin_voigt_step_ratio(kelvin_voigt(xi), dt, dt_crit) == Approx(c_max * dt / m_min).epsilon(1e-12));
}

TEST_CASE("unbonded_jiang with Kelvin-Voigt dashpots: loading force K_n delta + (2 xi K_n/(s_p w_0)) ddelta/dt", "[unit]") {
  UnbondedJiangParams p;
  p.dashpot_form = DashpotForm::kelvin_voigt;
  p.wave_damping_ratio = 0.01;
  p.wave_angular_frequency = kW0;
  ContactHistory h;
  ContactKinematics k;
  k.overlap = 1e-6;
  k.overlap_rate = 0.01;
  k.effective_mass = 0.059;
  k.common_radius = 0.0038;
  const ContactForces f = unbonded_jiang(p, k, h);
  const double cn = 2.0 * 0.01 * (p.normal_stiffness / p.plastic_ratio) / kW0;
  CHECK(f.normal_viscous == exact(cn * 0.01));
  CHECK(f.normal == exact(p.normal_stiffness * 1e-6 + cn * 0.01));
}

TEST_CASE("bond dashpots follow the law's form with the bond's own springs; the cache can be cleared", "[unit]") {
  UnbondedJiangParams p;
  p.dashpot_form = DashpotForm::kelvin_voigt;
  p.wave_damping_ratio = 0.02;
  p.wave_angular_frequency = kW0;
  BondState b;
  b.kind = kMhBond;
  b.normal_stiffness = 9e8;
  b.shear_stiffness = 5e8;
  b.width = 0.004;
  b.rolling_stiffness = b.normal_stiffness * b.width * b.width / 12.0;
  ContactKinematics k;
  k.effective_mass = 0.059;
  k.common_radius = 0.0038;
  cache_bond_dashpots(p, k, b);
  CHECK(b.dashpot_normal == exact(2.0 * 0.02 * b.normal_stiffness / kW0));
  CHECK(b.dashpot_shear == exact(2.0 * 0.02 * b.shear_stiffness / kW0));
  CHECK(b.dashpot_rolling == Approx(2.0 * 0.02 * b.rolling_stiffness / kW0).epsilon(1e-12));
  clear_bond_dashpot_cache(&b, 1);
  CHECK(b.dashpot_normal < 0.0);
}

namespace {
// A DemSystem of one Table 1 disk of d = 6 mm (the PSD's smallest): dt_crit = sqrt(m/1.2e9) = 7.83e-6 s.
DemSystem one_disk() {
  DemSystem sys;
  sys.particles.add(1, 0.0, 0.0, 0.003, 2600.0);
  sys.settings.jiang.dashpot_form = DashpotForm::kelvin_voigt;
  return sys;
}
}  // namespace

TEST_CASE("set_wave_damping_frequency: w_0 = 2 pi f_model; refuses no frequency and an unstable step", "[unit]") {
  DemSystem sys = one_disk();
  sys.settings.jiang.wave_damping_ratio = 0.003;
  set_wave_damping_frequency(sys, 3000.0);
  CHECK(sys.settings.jiang.wave_angular_frequency == exact(kW0));
  CHECK_THROWS_AS(set_wave_damping_frequency(sys, 0.0), InputError);
  // c_max dt/m_min = 2 xi f / (w_0 dt_crit) = 2 * 0.05 * 0.2 / (18850 * 7.827e-6) = 0.1356 > 0.1: refused, with
  // the factor that would do (0.2 * 0.1/0.1356 = 0.1475, printed 0.148) in the message.
  sys.settings.jiang.wave_damping_ratio = 0.05;
  try {
    set_wave_damping_frequency(sys, 3000.0);
    FAIL("an unstable Kelvin-Voigt step was accepted");
  } catch (const InputError& e) {
    const std::string what = e.what();
    CHECK(what.find("time_step_factor to 0.148") != std::string::npos);
  }
  sys.settings.time_step_factor = 0.14;
  CHECK_NOTHROW(set_wave_damping_frequency(sys, 3000.0));
  // The r form does not depend on w_0 and is not checked against it.
  sys.settings.jiang.dashpot_form = DashpotForm::critical_ratio;
  sys.settings.time_step_factor = 0.2;
  CHECK_NOTHROW(set_wave_damping_frequency(sys, 3000.0));
}

TEST_CASE("shake-couple's dashpot options: kelvin-voigt by default, critical-ratio on request", "[unit]") {
  auto parse = [](std::vector<std::string> args) {
    CLI::App app;
    ParameterSet ps(app);
    UnbondedJiangParams law;
    declare_shaking_dashpots(ps, law);
    std::vector<std::string> reversed(args.rbegin(), args.rend());
    app.parse(reversed);
    return law;
  };
  const UnbondedJiangParams def = parse({});
  CHECK(def.dashpot_form == DashpotForm::kelvin_voigt);
  CHECK(def.wave_damping_ratio == 0.003);
  const UnbondedJiangParams r = parse({"--dashpot_form", "critical-ratio", "--wave_damping_ratio", "0.01"});
  CHECK(r.dashpot_form == DashpotForm::critical_ratio);
  CHECK(r.wave_damping_ratio == 0.01);
  CHECK(parse({"--dashpot-form", "kelvin-voigt"}).dashpot_form == DashpotForm::kelvin_voigt);
  CHECK_THROWS(parse({"--wave_damping_ratio", "0.5"}));  // out of range: refused, not clamped
  CHECK_THROWS(parse({"--dashpot_form", "rayleigh"}));
  // NaN passes any range comparison: every real parameter refuses it (issue 17's hangs).
  CHECK_THROWS(parse({"--wave_damping_ratio", "nan"}));
  CHECK_THROWS(parse({"--wave_damping_ratio", "-NaN"}));
}

TEST_CASE("a real parameter refuses NaN even without bounds, and keeps accepting infinity there", "[unit]") {
  auto parse = [](const std::string& v) {
    CLI::App app;
    ParameterSet ps(app);
    double unbounded = 0.0;
    ps.real("level", unbounded, "m", "an unbounded length");
    std::vector<std::string> args = {v, "--level"};
    app.parse(args);
    return unbounded;
  };
  CHECK(parse("2.5") == 2.5);
  CHECK(std::isinf(parse("-inf")));
  CHECK_THROWS_AS(parse("nan"), CLI::ValidationError);
}
