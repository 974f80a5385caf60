// Unit tests of the pure contact-law functions of lib/contact/ (docs/physics.md section 1 and the
// benchmark's linear_peer law). No integrator is involved: every expected number is computed by
// hand from the formulas, so the only tolerance is floating-point round-off (relative 1e-12),
// except where a quoted rounded number (K_m = 180 N m/rad) is checked.
#include <catch2/catch.hpp>

#include <cmath>

#include "contact/contact_state.hpp"
#include "contact/hysteretic_normal.hpp"
#include "contact/jiang_rolling.hpp"
#include "contact/linear_peer.hpp"
#include "contact/tangential_coulomb.hpp"
#include "contact/unbonded_jiang.hpp"
#include "contact/viscous_dashpot.hpp"

using namespace mhslide;
using Catch::Detail::Approx;

namespace {
// Round-off only: every comparison below is between two evaluations of the same closed formula.
constexpr double kRoundoff = 1e-12;
Approx exact(double v) { return Approx(v).epsilon(kRoundoff).margin(1e-300); }
}  // namespace

TEST_CASE("hysteretic normal: loading along K_n updates the maximum overlap", "[unit]") {
  const HystereticNormalParams p{6e8, 0.6};
  double dmax = 0;
  CHECK(hysteretic_normal_force(p, 0.0, dmax) == 0.0);
  CHECK(hysteretic_normal_force(p, -1e-5, dmax) == 0.0);  // separated: no force, no attraction
  CHECK(dmax == 0.0);
  CHECK(hysteretic_normal_force(p, 0.5e-5, dmax) == exact(6e8 * 0.5e-5));
  CHECK(dmax == 0.5e-5);
  CHECK(hysteretic_normal_force(p, 1e-5, dmax) == exact(6000.0));
  CHECK(dmax == 1e-5);
  CHECK(p.unloading_stiffness() == exact(1e9));
}

TEST_CASE("hysteretic normal: unloading along K_n/s_p to the plastic overlap, then zero", "[unit]") {
  const HystereticNormalParams p{6e8, 0.6};
  double dmax = 1e-5;  // loaded to 1e-5 m before: F = 6000 N/m
  // Continuity at the turning point: K_un (dmax - dmax(1 - s_p)) = K_n dmax.
  CHECK(hysteretic_normal_force(p, 1e-5, dmax) == exact(6000.0));
  // delta_0 = dmax (1 - s_p) = 0.4e-5; at 0.8e-5: K_un (0.8e-5 - 0.4e-5) = 1e9 * 0.4e-5 = 4000.
  CHECK(hysteretic_normal_force(p, 0.8e-5, dmax) == exact(4000.0));
  CHECK(dmax == 1e-5);  // unloading does not change the memory
  CHECK(hysteretic_normal_force(p, 0.4e-5 * (1 + 1e-9), dmax) > 0.0);
  CHECK(hysteretic_normal_force(p, 0.4e-5, dmax) == Approx(0.0).margin(1e-6));
  CHECK(hysteretic_normal_force(p, 0.2e-5, dmax) == 0.0);  // below delta_0: clipped at zero
  CHECK(dmax == 1e-5);
}

TEST_CASE("hysteretic normal: reloading follows K_un up to the old maximum, then K_n again", "[unit]") {
  const HystereticNormalParams p{6e8, 0.6};
  double dmax = 0;
  hysteretic_normal_force(p, 1e-5, dmax);
  CHECK(hysteretic_normal_force(p, 0.5e-5, dmax) == exact(1e9 * (0.5e-5 - 0.4e-5)));  // unload
  CHECK(hysteretic_normal_force(p, 0.9e-5, dmax) == exact(1e9 * (0.9e-5 - 0.4e-5)));  // reload, same line
  CHECK(dmax == 1e-5);
  CHECK(hysteretic_normal_force(p, 1.2e-5, dmax) == exact(6e8 * 1.2e-5));  // past the maximum: loading
  CHECK(dmax == 1.2e-5);
  // new plastic overlap 1.2e-5 * 0.4 = 0.48e-5
  CHECK(hysteretic_normal_force(p, 1.0e-5, dmax) == exact(1e9 * (1.0e-5 - 0.48e-5)));
}

TEST_CASE("hysteretic normal: the force is never negative over a load-unload-reload sweep", "[unit]") {
  for (double sp : {0.3, 0.6, 0.9, 1.0}) {
    const HystereticNormalParams p{6e8, sp};
    double dmax = 0;
    double worst = 0;
    // A zig-zag path in overlap, including negative overlaps.
    const double path[] = {0, 2e-5, -1e-6, 1e-5, 3e-5, 0.1e-5, 2.5e-5, -5e-6, 4e-5, 0};
    for (int k = 0; k + 1 < 10; ++k)
      for (int s = 0; s <= 100; ++s) {
        const double d = path[k] + (path[k + 1] - path[k]) * s / 100.0;
        worst = std::min(worst, hysteretic_normal_force(p, d, dmax));
      }
    CHECK(worst >= 0.0);
  }
  // s_p = 1 is elastic: unloading retraces loading.
  const HystereticNormalParams el{6e8, 1.0};
  double dmax = 0;
  hysteretic_normal_force(el, 2e-5, dmax);
  CHECK(hysteretic_normal_force(el, 1e-5, dmax) == exact(6e8 * 1e-5));
}

TEST_CASE("tangential Coulomb: elastic increment, cap mu F_n with the sign of the spring, no hysteresis", "[unit]") {
  const TangentialCoulombParams p{4e8, 0.5};
  double fs = 0;
  // du_s > 0 (j moves along +t relative to i) gives a force on j along -t.
  CHECK_FALSE(tangential_coulomb_update(p, 1e-6, 1000.0, fs));
  CHECK(fs == exact(-400.0));
  // Cap: mu F_n = 500; another 1e-6 would give -800.
  CHECK(tangential_coulomb_update(p, 1e-6, 1000.0, fs));
  CHECK(fs == exact(-500.0));
  // Reversal unloads elastically from the cap (no hysteresis, no memory of the slip).
  CHECK_FALSE(tangential_coulomb_update(p, -1e-6, 1000.0, fs));
  CHECK(fs == exact(-100.0));
  // Opposite direction: positive cap.
  CHECK(tangential_coulomb_update(p, -1e-5, 1000.0, fs));
  CHECK(fs == exact(500.0));
  // The cap follows the normal force: a smaller F_n cuts the stored force.
  CHECK(tangential_coulomb_update(p, 0.0, 200.0, fs));
  CHECK(fs == exact(100.0));
  // No normal force: no shear force.
  CHECK(tangential_coulomb_update(p, 0.0, 0.0, fs));
  CHECK(fs == 0.0);
}

TEST_CASE("Jiang rolling: K_m = K_n (beta R_bar)^2/12 = 180 N m/rad for d50, cap F_n beta R_bar/6", "[unit]") {
  const JiangRollingParams p{6e8, 0.5};
  const double Rbar = 0.0038;  // d50 = 7.6 mm, equal disks: R_bar = 2 r r/(2 r) = r
  const double km = jiang_rolling_stiffness(p, Rbar);
  // docs/physics.md quotes the rounded 180 N m/rad; the exact value is 180.5, so 1 % covers the rounding.
  CHECK(km == Approx(180.0).epsilon(0.01));
  CHECK(km == exact(6e8 * std::pow(0.5 * 0.0038, 2) / 12.0));
  CHECK(jiang_rolling_cap(p, Rbar, 1000.0) == exact(1000.0 * 0.5 * 0.0038 / 6.0));

  // Update: M <- M - K_m dtheta, elastic below the cap.
  double M = 0;
  const double cap = jiang_rolling_cap(p, Rbar, 1000.0);  // 0.3167 N m
  CHECK_FALSE(jiang_rolling_update(p, Rbar, 1e-4, 1000.0, M));
  CHECK(M == exact(-km * 1e-4));
  // Past the cap: perfectly plastic, sign kept.
  CHECK(jiang_rolling_update(p, Rbar, 1e-2, 1000.0, M));
  CHECK(M == exact(-cap));
  CHECK_FALSE(jiang_rolling_update(p, Rbar, -1e-4, 1000.0, M));  // reversal unloads elastically
  CHECK(M == exact(-cap + km * 1e-4));
  CHECK(jiang_rolling_update(p, Rbar, -1.0, 1000.0, M));
  CHECK(M == exact(cap));
  // beta = 0 switches rolling resistance off: zero stiffness and zero cap.
  const JiangRollingParams off{6e8, 0.0};
  CHECK(jiang_rolling_stiffness(off, Rbar) == 0.0);
  CHECK(jiang_rolling_cap(off, Rbar, 1000.0) == 0.0);
}

TEST_CASE("viscous dashpots: c_n = 2 r_n sqrt(m K_n), c_s = 2 r_s sqrt(m K_s), c_r = (beta R_bar)^2 c_n/12", "[unit]") {
  const double m = 0.0590, Kn = 6e8, Ks = 4e8, beta = 0.5, Rbar = 0.0038;
  const DashpotCoefficients c = viscous_dashpot_coefficients({0.1, 0.2}, m, Kn, Ks, beta, Rbar);
  CHECK(c.normal == exact(0.1 * 2.0 * std::sqrt(m * Kn)));
  CHECK(c.shear == exact(0.2 * 2.0 * std::sqrt(m * Ks)));
  CHECK(c.rolling == exact(std::pow(beta * Rbar, 2) * c.normal / 12.0));
  // Independent number: 0.2 * sqrt(0.059 * 6e8) = 0.2 * 5949.8 = 1189.96 N s/m (to 1e-4).
  CHECK(c.normal == Approx(1189.96).epsilon(1e-4));
  const DashpotCoefficients z = viscous_dashpot_coefficients({0.0, 0.0}, m, Kn, Ks, beta, Rbar);
  CHECK(z.normal == 0.0);
  CHECK(z.shear == 0.0);
  CHECK(z.rolling == 0.0);
}

namespace {
UnbondedJiangParams jiang_params() {
  UnbondedJiangParams p;  // Table 1 values and the documented defaults
  p.normal_stiffness = 6e8;
  p.plastic_ratio = 0.6;
  p.shear_stiffness = 4e8;
  p.friction = 0.5;
  p.rolling_width_ratio = 0.5;
  p.normal_damping_ratio = 0.1;
  p.shear_damping_ratio = 0.1;
  return p;
}
ContactKinematics kin(double overlap, double overlap_rate) {
  ContactKinematics k;
  k.overlap = overlap;
  k.overlap_rate = overlap_rate;
  k.effective_mass = 0.059;
  k.common_radius = 0.0038;
  return k;
}
}  // namespace

TEST_CASE("unbonded_jiang: loading force is spring plus normal dashpot", "[unit]") {
  const auto p = jiang_params();
  ContactHistory h;
  const ContactKinematics k = kin(1e-5, 0.3);
  const ContactForces f = unbonded_jiang(p, k, h);
  const double cn = 0.1 * 2 * std::sqrt(0.059 * 6e8);
  CHECK(f.normal == exact(6e8 * 1e-5 + cn * 0.3));
  CHECK(h.max_overlap == 1e-5);
  CHECK(f.dissipated_power == exact(cn * 0.3 * 0.3));
  CHECK(f.shear == 0.0);
  CHECK(f.moment == 0.0);
}

TEST_CASE("unbonded_jiang: total normal force clipped at zero while separating fast", "[unit]") {
  const auto p = jiang_params();
  ContactHistory h;
  h.max_overlap = 1e-5;
  const double cn = 0.1 * 2 * std::sqrt(0.059 * 6e8);
  // Unloading line at 0.8e-5: elastic 4000 N/m; a separation rate of -10 m/s would give -11900 N/m of
  // dashpot force: the total is clipped at 0 (no attraction).
  const ContactForces f = unbonded_jiang(p, kin(0.8e-5, -10.0), h);
  CHECK(f.normal == 0.0);
  // The dashpot then only cancels the elastic force; its power is elastic * |rate| = 4000 * 10.
  CHECK(f.dissipated_power == exact(4000.0 * 10.0));
  // A slow separation is not clipped: 4000 - cn * 1.
  ContactHistory h2;
  h2.max_overlap = 1e-5;
  const ContactForces g = unbonded_jiang(p, kin(0.8e-5, -1.0), h2);
  CHECK(g.normal == exact(4000.0 - cn * 1.0));
}

TEST_CASE("unbonded_jiang: no normal dashpot while the elastic force is zero", "[unit]") {
  const auto p = jiang_params();
  ContactHistory h;
  h.max_overlap = 1e-5;  // delta_0 = 0.4e-5
  // Re-approaching (rate > 0) with overlap below delta_0: the spring is slack, so no force at all,
  // although c_n * rate would be about 1190 N/m.
  const ContactForces f = unbonded_jiang(p, kin(0.3e-5, 1.0), h);
  CHECK(f.normal == 0.0);
  CHECK(f.dissipated_power == 0.0);
  CHECK(h.max_overlap == 1e-5);
}

TEST_CASE("unbonded_jiang: shear spring with dashpot while sticking, dashpot off while sliding", "[unit]") {
  auto p = jiang_params();
  const double cs = 0.1 * 2 * std::sqrt(0.059 * 4e8);
  {  // sticking: elastic increment plus dashpot, both along -du
    ContactHistory h;
    ContactKinematics k = kin(1e-5, 0.0);
    k.shear_increment = 1e-6;
    k.shear_rate = 0.1;
    const ContactForces f = unbonded_jiang(p, k, h);
    CHECK(h.shear_force == exact(-400.0));
    CHECK(f.shear == exact(-400.0 - cs * 0.1));
    CHECK(f.dissipated_power == exact(cs * 0.1 * 0.1));
  }
  {  // sliding: the force is the Coulomb cap mu * (elastic normal) = 0.5 * 6000, no dashpot
    ContactHistory h;
    ContactKinematics k = kin(1e-5, 0.0);
    k.shear_increment = 1e-4;
    k.shear_rate = 2.0;
    const ContactForces f = unbonded_jiang(p, k, h);
    CHECK(f.shear == exact(-3000.0));
    CHECK(f.dissipated_power == 0.0);  // friction work is booked by the ledger, not here
  }
  {  // sliding with the switch on: dashpot added outside the cap
    p.shear_dashpot_while_sliding = true;
    ContactHistory h;
    ContactKinematics k = kin(1e-5, 0.0);
    k.shear_increment = 1e-4;
    k.shear_rate = 2.0;
    const ContactForces f = unbonded_jiang(p, k, h);
    CHECK(f.shear == exact(-3000.0 - cs * 2.0));
  }
  {  // the Coulomb cap is taken on the elastic normal force (the dashpot part does not raise it)
    p.shear_dashpot_while_sliding = false;
    ContactHistory h;
    ContactKinematics k = kin(1e-5, 1.0);  // normal = 6000 + c_n * 1
    k.shear_increment = -1e-4;
    const ContactForces f = unbonded_jiang(p, k, h);
    CHECK(f.normal > 6000.0);
    CHECK(f.shear == exact(3000.0));
  }
}

TEST_CASE("unbonded_jiang: rolling spring, cap and rolling dashpot; beta = 0 switches all off", "[unit]") {
  auto p = jiang_params();
  const double km = 6e8 * std::pow(0.5 * 0.0038, 2) / 12.0;
  const double cn = 0.1 * 2 * std::sqrt(0.059 * 6e8);
  const double cr = std::pow(0.5 * 0.0038, 2) * cn / 12.0;
  {
    ContactHistory h;
    ContactKinematics k = kin(1e-5, 0.0);  // F_n = 6000: cap = 6000 * 0.5 * 0.0038/6 = 1.9 N m
    k.rotation_increment = 1e-3;
    k.rotation_rate = 5.0;
    const ContactForces f = unbonded_jiang(p, k, h);
    CHECK(h.rolling_moment == exact(-km * 1e-3));
    CHECK(f.moment == exact(-km * 1e-3 - cr * 5.0));
  }
  {
    ContactHistory h;
    ContactKinematics k = kin(1e-5, 0.0);
    k.rotation_increment = 1.0;  // far past the cap
    const ContactForces f = unbonded_jiang(p, k, h);
    CHECK(f.moment == exact(-6000.0 * 0.5 * 0.0038 / 6.0));
  }
  {
    p.rolling_width_ratio = 0.0;
    ContactHistory h;
    ContactKinematics k = kin(1e-5, 0.0);
    k.rotation_increment = 1e-3;
    k.rotation_rate = 5.0;
    const ContactForces f = unbonded_jiang(p, k, h);
    CHECK(f.moment == 0.0);
    CHECK(h.rolling_moment == 0.0);
  }
}

TEST_CASE("unbonded_jiang: critical stiffness is max(K_n/s_p, 3 K_s)", "[unit]") {
  auto p = jiang_params();
  CHECK(p.critical_stiffness() == exact(1.2e9));  // 3 * 4e8 > 6e8/0.6
  p.plastic_ratio = 0.4;
  CHECK(p.critical_stiffness() == exact(1.5e9));
}

TEST_CASE("linear_peer: unclipped spring-dashpot, Coulomb cap on |F_n|, no shear dashpot, no rolling", "[unit]") {
  const LinearPeerParams p{6e8, 0.1, 4e8, 0.5};
  const double eta = 2 * 0.1 * std::sqrt(6e8 * 0.059);
  {
    ContactHistory h;
    ContactKinematics k = kin(1e-5, 0.5);
    k.shear_increment = 1e-6;
    k.shear_rate = 3.0;
    k.rotation_increment = 1.0;
    k.rotation_rate = 10.0;
    const ContactForces f = linear_peer(p, k, h);
    CHECK(f.normal == exact(6000.0 + eta * 0.5));
    CHECK(f.shear == exact(-400.0));  // elastic only, no dashpot
    CHECK(f.moment == 0.0);
    CHECK(f.dissipated_power == exact(eta * 0.25));
    CHECK(h.max_overlap == 0.0);  // no hysteresis
  }
  {  // fast separation: the normal force goes negative (attraction), it is not clipped
    ContactHistory h;
    ContactKinematics k = kin(1e-6, -10.0);
    const ContactForces f = linear_peer(p, k, h);
    CHECK(f.normal == exact(600.0 - eta * 10.0));
    CHECK(f.normal < 0.0);
  }
  {  // cap on the total |F_n|: mu * |600 - 10 eta|
    ContactHistory h;
    ContactKinematics k = kin(1e-6, -10.0);
    k.shear_increment = -1e-3;
    const ContactForces f = linear_peer(p, k, h);
    CHECK(f.shear == exact(0.5 * std::fabs(600.0 - eta * 10.0)));
  }
  CHECK(p.critical_stiffness() == exact(1.2e9));
}
