// Unit tests of the bond laws of lib/contact/ (docs/physics.md sections 2 and 3): the MH bond width
// from saturation (2.2), the MH strength of Eq 1-2 in both rate modes (2.3), the temperature of
// Eq 10, the strength mapping and envelope (2.4), the contact bond (3) and the hand-over of a
// broken bond to the unbonded law (2.5); last, one engine contract: a frozen-history force
// evaluation leaves the bonds alone. Apart from that case no integrator is involved. Every
// expected number is worked out by hand in the comments beside it (from the formulas of
// docs/physics.md, not from the code), so most tolerances are round-off or a hand value's rounding.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <vector>

#include "contact/bond_state.hpp"
#include "contact/bonded_jiang.hpp"
#include "contact/contact_bond.hpp"
#include "contact/contact_state.hpp"
#include "contact/mh_bond.hpp"
#include "contact/unbonded_jiang.hpp"
#include "integrate/dem_system.hpp"
#include "scene/bonding.hpp"

using namespace mhslide;
using Catch::Detail::Approx;

namespace {

constexpr double kPiHere = 3.14159265358979323846;
constexpr double kE = 2.71828182845904523536;

// Two evaluations of the same closed formula: only round-off separates them.
Approx exact(double v) { return Approx(v).epsilon(1e-12).margin(1e-300); }
// A hand value quoted to 7 significant digits in the comments: relative 1e-6 covers its rounding.
Approx hand(double v) { return Approx(v).epsilon(1e-6); }

// An MH bond with round numbers so the hand values stay simple: q_max = 4 MPa, B = 5 mm, unit
// thickness -> R_c = 4e6 * 5e-3 = 20000 N/m, R_t = 0.1 R_c = 2000 N/m, R_s0 = 0.5 R_c = 10000 N/m,
// R_m0 = R_c B/6 = 20000 * 5e-3/6 = 16.666667 N m/m.
BondState round_mh_bond() {
  BondState b;
  b.kind = kMhBond;
  b.normal_stiffness = 6e8;
  b.shear_stiffness = 4e8;
  b.rolling_stiffness = 6e8 * 5e-3 * 5e-3 / 12.0;  // K_n B^2/12 = 1250 N m/rad
  mh_bond_strengths(MhEnvelopeParams{}, 4e6, 5e-3, b);
  return b;
}

// Bisection for the smallest load lambda in [lo, hi] at which breaks(lambda) is true (breaks(lo)
// false, breaks(hi) true). 80 halvings take the bracket below 1e-20 of its width.
double threshold(double lo, double hi, const std::function<bool(double)>& breaks) {
  REQUIRE_FALSE(breaks(lo));
  REQUIRE(breaks(hi));
  for (int it = 0; it < 80; ++it) {
    const double mid = 0.5 * (lo + hi);
    (breaks(mid) ? hi : lo) = mid;
  }
  return hi;
}

BreakMode envelope(const BondState& b0, double fn, double fs, double m) {
  BondState b = b0;
  b.normal_force = fn;
  b.shear_force = fs;
  b.moment = m;
  return mh_envelope_breaks(b);
}

}  // namespace

// ---- 2.4 Strength mapping and envelope ---------------------------------------------------------
TEST_CASE("mh_bond_strengths: R_c = q_max B t_z, R_t = 0.1 R_c, R_s0 = 0.5 R_c, R_m0 = R_c B/6", "[unit]") {
  const BondState b = round_mh_bond();
  CHECK(b.width == 5e-3);
  CHECK(b.compressive_strength == exact(20000.0));
  CHECK(b.tensile_strength == exact(2000.0));
  CHECK(b.shear_strength == exact(10000.0));
  CHECK(b.moment_strength == exact(20000.0 * 5e-3 / 6.0));
  // kappa_c scales all four (the step 4 calibration handle).
  BondState c;
  MhEnvelopeParams p;
  p.compressive_factor = 2.5;
  mh_bond_strengths(p, 4e6, 5e-3, c);
  CHECK(c.compressive_strength == exact(50000.0));
  CHECK(c.tensile_strength == exact(5000.0));
  CHECK(c.moment_strength == exact(50000.0 * 5e-3 / 6.0));
}

TEST_CASE("mh_envelope_breaks: tension at -R_t, crushing at R_c, shear R_s0 g(x0), rolling R_m0 g(x0)", "[unit]") {
  const BondState b = round_mh_bond();
  // Hand values. x0 = R_t/(R_t + R_c) = 2000/22000 = 1/11 = 0.09090909.
  // g(x0) = -e x0 ln x0 = e ln(11)/11 = 2.7182818 * 2.3978953/11 = 0.5925596.
  const double g_x0 = 0.5925596;
  const double shear_limit = 10000.0 * g_x0;         // R_s0 g(x0) = 5925.596 N/m
  const double moment_limit = 16.666667 * g_x0;      // R_m0 g(x0) = 9.875993 N m/m
  // Each threshold is located by bisection on the load, then compared with the hand value at the
  // 0.5 % of the brief; the hand values are good to 1e-6, so the 0.5 % is all margin.
  const double loc = 0.005;

  SECTION("pure tension: F_n = -R_t = -2000 N/m") {
    const double t = threshold(0.0, 3000.0, [&](double f) { return envelope(b, -f, 0, 0) != kNoBreak; });
    CHECK(t == Approx(2000.0).epsilon(loc));
    CHECK(envelope(b, -0.995 * 2000.0, 0, 0) == kNoBreak);
    CHECK(envelope(b, -1.005 * 2000.0, 0, 0) == kBreakTension);
    CHECK(envelope(b, -2000.0, 0, 0) == kBreakTension);  // x = 0 exactly: on the boundary it breaks
  }
  SECTION("crushing: F_n = R_c = 20000 N/m") {
    const double t = threshold(0.0, 30000.0, [&](double f) { return envelope(b, f, 0, 0) != kNoBreak; });
    CHECK(t == Approx(20000.0).epsilon(loc));
    CHECK(envelope(b, 0.995 * 20000.0, 0, 0) == kNoBreak);
    CHECK(envelope(b, 1.005 * 20000.0, 0, 0) == kBreakCrushing);
  }
  SECTION("pure shear at F_n = 0: |F_s| = R_s0 g(x0) = 5925.6 N/m, either sign") {
    const double t = threshold(0.0, 10000.0, [&](double f) { return envelope(b, 0, f, 0) != kNoBreak; });
    CHECK(t == Approx(shear_limit).epsilon(loc));
    const double tn = threshold(0.0, 10000.0, [&](double f) { return envelope(b, 0, -f, 0) != kNoBreak; });
    CHECK(tn == Approx(shear_limit).epsilon(loc));
    CHECK(envelope(b, 0, 0.995 * shear_limit, 0) == kNoBreak);
    CHECK(envelope(b, 0, 1.005 * shear_limit, 0) == kBreakShearRolling);
    CHECK(envelope(b, 0, -1.005 * shear_limit, 0) == kBreakShearRolling);
    // The peak capacity R_s0 = 10000 N/m would be wrong at F_n = 0: 0.7 R_s0 already breaks.
    CHECK(envelope(b, 0, 0.7 * 10000.0, 0) == kBreakShearRolling);
  }
  SECTION("pure rolling at F_n = 0: |M| = R_m0 g(x0) = 9.876 N m/m, either sign") {
    const double t = threshold(0.0, 20.0, [&](double m) { return envelope(b, 0, 0, m) != kNoBreak; });
    CHECK(t == Approx(moment_limit).epsilon(loc));
    CHECK(envelope(b, 0, 0, 0.995 * moment_limit) == kNoBreak);
    CHECK(envelope(b, 0, 0, 1.005 * moment_limit) == kBreakShearRolling);
    CHECK(envelope(b, 0, 0, -1.005 * moment_limit) == kBreakShearRolling);
  }
  SECTION("a moment-free bond (R_m0 = 0) ignores M instead of dividing by zero") {
    BondState c = b;
    c.moment_strength = 0.0;
    CHECK(envelope(c, 0, 0.5 * shear_limit, 1e3) == kNoBreak);
  }
}

TEST_CASE("mh envelope shape g(x) = -e x ln x at x = 0.2, 1/e, 0.7 with combined shear and moment", "[unit]") {
  // Hand values: g(0.2) = e * 0.2 * ln 5 = 2.7182818 * 0.2 * 1.6094379 = 0.8749812
  //              g(1/e) = 1 (the peak)
  //              g(0.7) = -e * 0.7 * ln 0.7 = 2.7182818 * 0.7 * 0.3566749 = 0.6786801
  const double xs[3] = {0.2, 1.0 / kE, 0.7};
  const double gs[3] = {0.8749812, 1.0, 0.6786801};
  for (int k = 0; k < 3; ++k) CHECK(mh_envelope_shape(xs[k]) == hand(gs[k]));
  CHECK(mh_envelope_shape(0.0) == 0.0);
  CHECK(mh_envelope_shape(1.0) == 0.0);
  CHECK(mh_envelope_shape(-0.1) == 0.0);
  CHECK(mh_envelope_shape(1.3) == 0.0);
  // 1/e is the maximum: a little either side is lower.
  CHECK(mh_envelope_shape(1.0 / kE - 0.01) < 1.0);
  CHECK(mh_envelope_shape(1.0 / kE + 0.01) < 1.0);

  const BondState b = round_mh_bond();
  for (int k = 0; k < 3; ++k) {
    // F_n from x: F_n = x (R_t + R_c) - R_t = 22000 x - 2000 (x = 0.2: 2400; 1/e: 6093.348; 0.7: 13400).
    const double fn = xs[k] * 22000.0 - 2000.0;
    // With the moment at half its capacity, M = 0.5 R_m0 g(x), the quadratic interaction leaves
    // |F_s| = R_s0 g(x) sqrt(1 - 0.25) = 0.8660254 R_s0 g(x):
    // x = 0.2: 7577.44 N/m; x = 1/e: 8660.254 N/m; x = 0.7: 5877.54 N/m.
    const double m = 0.5 * 16.666667 * gs[k];
    const double expected = 0.8660254 * 10000.0 * gs[k];
    const double t = threshold(0.0, 20000.0, [&](double f) { return envelope(b, fn, f, m) != kNoBreak; });
    CAPTURE(xs[k], fn, m, expected);
    // 1e-5 covers the 7-digit hand values (g and R_m0 each rounded at ~1e-7).
    CHECK(t == Approx(expected).epsilon(1e-5));
    CHECK(envelope(b, fn, 0.995 * expected, m) == kNoBreak);
    CHECK(envelope(b, fn, 1.005 * expected, m) == kBreakShearRolling);
  }
}

// ---- 2.3 Strength of MH (Eq 1-2) ---------------------------------------------------------------
TEST_CASE("MH strength Eq 1-2: q*_max placeholder, xi, q_max in the clamped default and literal modes", "[unit]") {
  // Placeholder q*_max = (2.0 + 0.3 s)[1 + 0.035 (273.15 - T)] MPa, s = sigma_w in MPa.
  //   s = 10: 2 + 3.0 = 5.0 MPa;  s = 16: 2 + 4.8 = 6.8 MPa.
  //   T = 263.15: factor 1 + 0.35 = 1.35;  273.15: 1;  283.15: 1 - 0.35 = 0.65.
  //   q* (MPa):       s = 10   s = 16
  //     263.15 K       6.75     9.18
  //     273.15 K       5.00     6.80
  //     283.15 K       3.25     4.42
  // xi = a s (T/T* + b), a = -3.7, b = -1, T* = 273.15 K:
  //   263.15: T/T* - 1 = -10/273.15 = -0.03660992 -> xi = 0.1354567 s: 1.354567 (10), 2.167307 (16) MPa/decade
  //   273.15: 0
  //   283.15: +0.03660992 -> xi = -0.1354567 s: -1.354567 (10), -2.167307 (16); floored to 0 when clamped.
  // Rates 0.1, 1, 10 %/min -> log10 = -1, 0, +1 (inside the clamp [-2, 1]).
  const double temps[3] = {263.15, 273.15, 283.15};
  const double press[2] = {10e6, 16e6};
  const double qstar[3][2] = {{6.75, 9.18}, {5.0, 6.8}, {3.25, 4.42}};            // MPa
  const double xi_lit[3][2] = {{1.354567, 2.167307}, {0.0, 0.0}, {-1.354567, -2.167307}};  // MPa/decade
  const double rates[3] = {0.1, 1.0, 10.0};
  const double lr[3] = {-1.0, 0.0, 1.0};
  // Tolerance on MPa hand values: 1e-6 MPa absolute (7 digits) -> 1 Pa in Pa.
  const double pa = 1.0;

  MhStrengthParams clamped;  // the default
  REQUIRE(clamped.rate_mode == MhRateMode::clamped);
  REQUIRE(clamped.reference_temperature == 273.15);
  MhStrengthParams literal = clamped;
  literal.rate_mode = MhRateMode::literal;

  for (int it = 0; it < 3; ++it)
    for (int ip = 0; ip < 2; ++ip) {
      const double T = temps[it], s = press[ip];
      CAPTURE(T, s);
      CHECK(mh_reference_strength(clamped, T, s) == Approx(qstar[it][ip] * 1e6).margin(pa));
      CHECK(mh_rate_coefficient(literal, T, s) == Approx(xi_lit[it][ip] * 1e6).margin(pa));
      const double xi_c = std::max(0.0, xi_lit[it][ip]);  // clamped: xi floored at 0
      CHECK(mh_rate_coefficient(clamped, T, s) == Approx(xi_c * 1e6).margin(pa));
      for (int ir = 0; ir < 3; ++ir) {
        CAPTURE(rates[ir]);
        CHECK(mh_strength(clamped, T, s, rates[ir]) == Approx((qstar[it][ip] + xi_c * lr[ir]) * 1e6).margin(pa));
        CHECK(mh_strength(literal, T, s, rates[ir]) ==
              Approx((qstar[it][ip] + xi_lit[it][ip] * lr[ir]) * 1e6).margin(pa));
      }
    }
  // Spot values written out: 263.15 K, 10 MPa, 10 %/min: 6.75 + 1.354567 = 8.104567 MPa (both modes);
  // 283.15 K, 10 MPa, 10 %/min: clamped 3.25 MPa (no rate effect), literal 3.25 - 1.354567 = 1.895433 MPa.
  CHECK(mh_strength(clamped, 263.15, 10e6, 10.0) == Approx(8.104567e6).margin(pa));
  CHECK(mh_strength(clamped, 283.15, 10e6, 10.0) == Approx(3.25e6).margin(pa));
  CHECK(mh_strength(literal, 283.15, 10e6, 10.0) == Approx(1.895433e6).margin(pa));

  SECTION("the clamp limits log10(rate) to [-2, 1] in the default mode only") {
    // 263.15 K, 10 MPa: 1e-3 %/min (log -3) -> -2: 6.75 - 2 * 1.354567 = 4.040866 MPa;
    // 1e3 %/min (log 3) -> 1: 8.104567 MPa. Literal: 6.75 - 3 * 1.354567 = 2.686299 and
    // 6.75 + 3 * 1.354567 = 10.813701 MPa.
    CHECK(mh_strength(clamped, 263.15, 10e6, 1e-3) == Approx(4.040866e6).margin(pa));
    CHECK(mh_strength(clamped, 263.15, 10e6, 1e3) == Approx(8.104567e6).margin(pa));
    CHECK(mh_strength(literal, 263.15, 10e6, 1e-3) == Approx(2.686299e6).margin(pa));
    CHECK(mh_strength(literal, 263.15, 10e6, 1e3) == Approx(10.813701e6).margin(pa));
    // A zero rate is taken as the slowest: the clamp puts it at log10 = -2.
    CHECK(mh_strength(clamped, 263.15, 10e6, 0.0) == Approx(4.040866e6).margin(pa));
  }
  SECTION("Eq 2 as printed (T* = 237 K) gives xi < 0, a strength that falls with rate") {
    MhStrengthParams printed = literal;
    printed.reference_temperature = 237.0;
    // xi = -3.7 * 10 * (T/237 - 1): 263.15 -> -37 * 0.1103376 = -4.082489; 273.15 -> -37 * 0.1525316 =
    // -5.643671; 283.15 -> -37 * 0.1947257 = -7.204852 MPa/decade (10 MPa).
    CHECK(mh_rate_coefficient(printed, 263.15, 10e6) == Approx(-4.082489e6).margin(pa));
    CHECK(mh_rate_coefficient(printed, 273.15, 10e6) == Approx(-5.643671e6).margin(pa));
    CHECK(mh_rate_coefficient(printed, 283.15, 10e6) == Approx(-7.204852e6).margin(pa));
    for (double T : temps) CHECK(mh_strength(printed, T, 16e6, 10.0) < mh_strength(printed, T, 16e6, 0.1));
    // The same T* in the clamped mode: xi floored at 0, so no rate effect at all.
    MhStrengthParams printed_clamped = printed;
    printed_clamped.rate_mode = MhRateMode::clamped;
    CHECK(mh_rate_coefficient(printed_clamped, 263.15, 10e6) == 0.0);
    CHECK(mh_strength(printed_clamped, 263.15, 10e6, 10.0) == Approx(6.75e6).margin(pa));
  }
  SECTION("docs/physics.md 2.3 quotes: about 3.7 MPa at 283 K and 12 MPa, xi about -1.6 MPa/decade literal") {
    // (2 + 3.6)(1 + 0.035 (273.15 - 283)) = 5.6 * 0.65525 = 3.6694 MPa.
    CHECK(mh_reference_strength(clamped, 283.0, 12e6) == Approx(3.6694e6).margin(pa));
    CHECK(mh_reference_strength(clamped, 283.0, 12e6) == Approx(3.7e6).margin(0.05e6));  // "about 3.7"
    // -3.7 * 12 * (283/273.15 - 1) = -44.4 * 0.03606077 = -1.601098 MPa/decade ("about -1.6").
    CHECK(mh_rate_coefficient(literal, 283.0, 12e6) == Approx(-1.601098e6).margin(pa));
    CHECK(mh_rate_coefficient(clamped, 283.0, 12e6) == 0.0);
  }
  SECTION("q*_max is floored at 0.5 MPa") {
    // 300 K, 0 MPa: 2.0 * (1 + 0.035 * (273.15 - 300)) = 2.0 * 0.06025 = 0.1205 MPa -> 0.5 MPa.
    CHECK(mh_reference_strength(clamped, 300.0, 0.0) == Approx(0.5e6).margin(pa));
    // 320 K, 12 MPa: 5.6 * (1 - 1.63975) < 0 -> 0.5 MPa.
    CHECK(mh_reference_strength(clamped, 320.0, 12e6) == Approx(0.5e6).margin(pa));
    // Just above the floor it is not applied: 290 K, 0 MPa: 2 * (1 - 0.58975) = 0.8205 MPa.
    CHECK(mh_reference_strength(clamped, 290.0, 0.0) == Approx(0.8205e6).margin(pa));
  }
}

// ---- 2.2 Bond width ----------------------------------------------------------------------------
TEST_CASE("mh_bond_width: B = 4.1, 4.4, 4.8, 5.2 mm for S = 25-50 % (d50 disks, g = 0), cap, gap", "[unit]") {
  const MhWidthParams p;  // e = 0.27, Z = 4, cap 2 min(r_i, r_j), exponent 1
  REQUIRE(p.void_ratio == 0.27);
  REQUIRE(p.coordination == 4.0);
  const double r = 3.8e-3;
  const double area = kPiHere * r * r;  // A_s = 4.536460e-5 m^2
  // A_b = S e A_s/(Z/2) = S * 0.27 * 4.536460e-5/2 = S * 6.124221e-6 m^2; R* = r/2 = 1.9e-3 m;
  // g = 0: B = (24 R* A_b)^(1/3) = (0.0456 A_b)^(1/3):
  //   S = 0.25: A_b = 1.531055e-6 -> B = 4.117673 mm
  //   S = 0.30: A_b = 1.837266e-6 -> B = 4.375681 mm
  //   S = 0.40: A_b = 2.449688e-6 -> B = 4.816060 mm
  //   S = 0.50: A_b = 3.062110e-6 -> B = 5.187943 mm
  const double sat[4] = {0.25, 0.30, 0.40, 0.50};
  const double quoted[4] = {4.1e-3, 4.4e-3, 4.8e-3, 5.2e-3};      // docs/physics.md 2.2
  const double hand_b[4] = {4.117673e-3, 4.375681e-3, 4.816060e-3, 5.187943e-3};
  for (int k = 0; k < 4; ++k) {
    const double B = mh_bond_width(p, sat[k], area, r, r, 0.0);
    CAPTURE(sat[k], B);
    CHECK(B == Approx(quoted[k]).margin(0.1e-3));  // the brief: within 0.1 mm of the quoted value
    CHECK(B == hand(hand_b[k]));                    // and the 7-digit hand value
    CHECK(B / (2.0 * r * r / (r + r)) > 1.08 - 0.01);  // B/R_bar = 1.08-1.37 as quoted (rounded)
    CHECK(B / r < 1.37 + 0.01);
  }
  SECTION("monotone in saturation over a fine sweep, zero at S = 0") {
    CHECK(mh_bond_width(p, 0.0, area, r, r, 0.0) == 0.0);
    double prev = 0.0;
    for (int k = 1; k <= 1000; ++k) {  // S = 0.1 % ... 100 %: B(100 %) = 6.54 mm < cap 7.6 mm
      const double B = mh_bond_width(p, 0.001 * k, area, r, r, 0.0);
      REQUIRE(B > prev);
      prev = B;
    }
    // Also with a gap.
    prev = 0.0;
    for (int k = 1; k <= 1000; ++k) {
      const double B = mh_bond_width(p, 0.001 * k, area, r, r, 0.2e-3);
      REQUIRE(B > prev);
      prev = B;
    }
  }
  SECTION("cap at 2 min(r_i, r_j)") {
    // r_i = 3.8 mm, r_j = 1 mm: R* = 3.8/4.8 = 0.7916667 mm; S = 0.5: (24 * 7.916667e-4 * 3.062110e-6)^(1/3)
    // = (5.818010e-8)^(1/3) = 3.875 mm > 2 * 1 mm: capped at 2 mm.
    CHECK(mh_bond_width(p, 0.5, area, r, 1e-3, 0.0) == exact(2e-3));
    MhWidthParams q = p;
    q.max_width_ratio = 1.5;
    CHECK(mh_bond_width(q, 0.5, area, r, 1e-3, 0.0) == exact(1.5e-3));
    // Equal d50 disks at S = 1 stay below the cap (6.54 < 7.6 mm) ...
    CHECK(mh_bond_width(p, 1.0, area, r, r, 0.0) < 2.0 * r);
    // ... but not with a 2x larger area per bond: (24 * 1.9e-3 * 12.24844e-6)^(1/3) = 8.235 mm -> 7.6 mm.
    CHECK(mh_bond_width(p, 1.0, 2.0 * area, r, r, 0.0) == exact(2.0 * r));
  }
  SECTION("with a gap the fillet area B g + B^3/(24 R*) equals the target area") {
    const double r_star = 0.5 * r;
    for (double gap : {0.01e-3, 0.1e-3, 0.38e-3}) {  // up to g_max = 0.05 d50
      for (int k = 0; k < 4; ++k) {
        const double target = sat[k] * 0.27 * area / 2.0;
        const double B = mh_bond_width(p, sat[k], area, r, r, gap);
        CAPTURE(gap, sat[k], B);
        // Newton to 1e-14 relative on a smooth monotone cubic: the residual is round-off.
        CHECK(B * gap + B * B * B / (24.0 * r_star) == Approx(target).epsilon(1e-10));
        CHECK(B < hand_b[k]);  // a gap needs a narrower fillet for the same area
      }
    }
    // A negative gap (an overlap) is treated as g = 0.
    CHECK(mh_bond_width(p, 0.4, area, r, r, -1e-5) == exact(mh_bond_width(p, 0.4, area, r, r, 0.0)));
  }
  SECTION("width_exponent steepens B(S): A_b proportional to S^p") {
    MhWidthParams q = p;
    q.width_exponent = 3.0;  // A_b ~ S^3, so B ~ S: B(0.5)/B(0.25) = 2
    CHECK(mh_bond_width(q, 0.5, area, r, r, 0.0) / mh_bond_width(q, 0.25, area, r, r, 0.0) == exact(2.0));
  }
}

// ---- Eq 10 -------------------------------------------------------------------------------------
TEST_CASE("mh_temperature: Eq 10 gives 277.15, 280.75, 286.15 K at 0, 100, 250 m", "[unit]") {
  const MhTemperatureParams p;  // T_0 = 4 degC = 277.15 K, d_t = 36 degC/km
  // 277.15 + 0.036 * 100 = 280.75; 277.15 + 0.036 * 250 = 286.15.
  CHECK(mh_temperature(p, 0.0) == Approx(277.15).margin(1e-9));
  CHECK(mh_temperature(p, 100.0) == Approx(280.75).margin(1e-9));
  CHECK(mh_temperature(p, 250.0) == Approx(286.15).margin(1e-9));
  CHECK(mh_temperature(p, -10.0) == Approx(277.15).margin(1e-9));  // above the seabed: T_0
}

// ---- 3 Contact bond ----------------------------------------------------------------------------
TEST_CASE("contact_bond_update: tension break at -F_n > strength, shear break at |F_s| > strength, no moment",
          "[unit]") {
  auto fresh = [] {
    BondState b;
    b.kind = kContactBond;
    b.normal_stiffness = 6e8;
    b.shear_stiffness = 4e8;
    b.tensile_strength = 1000.0;
    b.shear_strength = 1000.0;
    return b;
  };
  SECTION("tension: F_n = K_n (delta - delta_zf), tension carried up to 1000 N/m") {
    BondState b = fresh();
    // delta = -999/6e8 -> F_n = -999 N/m: holds.
    CHECK(contact_bond_update(b, -999.0 / 6e8, 0.0) == kNoBreak);
    CHECK(b.normal_force == Approx(-999.0).epsilon(1e-12));
    CHECK(contact_bond_update(b, -1001.0 / 6e8, 0.0) == kBreakTension);
    // The zero-force overlap of a bond installed on a loaded contact: delta_zf = 1e-5 m.
    BondState c = fresh();
    c.zero_force_overlap = 1e-5;
    CHECK(contact_bond_update(c, 1e-5 - 999.0 / 6e8, 0.0) == kNoBreak);
    CHECK(contact_bond_update(c, 1e-5 - 1001.0 / 6e8, 0.0) == kBreakTension);
    // Compression is unlimited (no crushing in a contact bond).
    CHECK(contact_bond_update(c, 1e-3, 0.0) == kNoBreak);
    CHECK(c.normal_force == Approx(6e8 * (1e-3 - 1e-5)).epsilon(1e-12));
  }
  SECTION("shear: dF_s = -K_s du_s, incremental, either sign") {
    BondState b = fresh();
    CHECK(contact_bond_update(b, 0.0, 1.0e-6) == kNoBreak);  // -400 N/m
    CHECK(b.shear_force == Approx(-400.0).epsilon(1e-12));
    CHECK(contact_bond_update(b, 0.0, 1.49e-6) == kNoBreak);  // -400 - 596 = -996
    CHECK(b.shear_force == Approx(-996.0).epsilon(1e-12));
    CHECK(contact_bond_update(b, 0.0, 0.02e-6) == kBreakShear);  // -1004
    BondState c = fresh();
    CHECK(contact_bond_update(c, 0.0, -2.51e-6) == kBreakShear);  // +1004
  }
  SECTION("no moment; tension is checked before shear") {
    BondState b = fresh();
    b.moment = 5.0;
    b.rolling_stiffness = 1e3;  // even if set, a contact bond does not resist rotation
    CHECK(contact_bond_update(b, 0.0, 0.0) == kNoBreak);
    CHECK(b.moment == 0.0);
    BondState c = fresh();
    CHECK(contact_bond_update(c, -2000.0 / 6e8, 3e-6) == kBreakTension);
  }
}

// ---- 2.5 Hand-over on break --------------------------------------------------------------------
TEST_CASE("bonded_jiang hand-over: tension break zeroes forces, compressive break keeps the contact loaded",
          "[unit]") {
  const UnbondedJiangParams law;  // K_n 6e8, s_p 0.6, K_s 4e8, mu 0.5, beta 0.5, r_n = r_s = 0.1
  ContactKinematics k;
  k.effective_mass = 0.059;
  k.common_radius = 3.8e-3;  // R_bar of two d50 disks
  std::vector<BondState> bonds(1);

  SECTION("intact MH bond: tension carried, bonded springs plus dashpots") {
    bonds[0] = round_mh_bond();
    ContactHistory h;
    h.bond = 0;
    k.overlap = -1000.0 / 6e8;  // F_n = -1000 N/m, inside R_t = 2000
    k.overlap_rate = 0.01;
    const ContactForces f = bonded_jiang(law, k, h, bonds.data());
    const double c_n = 0.1 * 2.0 * std::sqrt(0.059 * 6e8);  // 1189.96 N s/m per metre
    CHECK(f.broken == kNoBreak);
    CHECK(f.normal == Approx(-1000.0 + c_n * 0.01).epsilon(1e-10));
    CHECK(h.bond == 0);
    CHECK(bonds[0].kind == kMhBond);
  }
  SECTION("MH tension break on an overlapping contact: all forces zero, unloading branch from zero") {
    bonds[0] = round_mh_bond();
    bonds[0].zero_force_overlap = 1e-5;  // installed on a loaded contact
    bonds[0].shear_force = 500.0;
    bonds[0].moment = 2.0;
    ContactHistory h;
    h.bond = 0;
    // Threshold overlap 1e-5 - R_t/K_n = 1e-5 - 3.333333e-6; go 1 % beyond: overlap 6.6333e-6 m > 0.
    k.overlap = 1e-5 - 1.01 * 2000.0 / 6e8;
    REQUIRE(k.overlap > 0.0);
    const ContactForces f = bonded_jiang(law, k, h, bonds.data());
    CHECK(f.broken == kBreakTension);
    CHECK(f.broken_kind == kMhBond);
    CHECK(bonds[0].kind == kUnbonded);
    CHECK(h.bond == -1);
    // The hysteretic branch starts at zero force: K_un (delta - delta_max (1 - s_p)) with
    // delta_max = delta/(1 - s_p); round-off of 1e9 * 1e-21 m at most.
    CHECK(f.normal == Approx(0.0).margin(1e-9));
    CHECK(f.shear == 0.0);
    CHECK(f.moment == 0.0);
    CHECK(h.shear_force == 0.0);
    CHECK(h.rolling_moment == 0.0);
    // Next step, reloading by 1e-7 m along K_un = 1e9 N/m: 100 N/m (the broken bond is not used).
    k.overlap += 1e-7;
    const ContactForces g = bonded_jiang(law, k, h, bonds.data());
    CHECK(g.broken == kNoBreak);
    CHECK(g.normal == Approx(100.0).epsilon(1e-6));
  }
  SECTION("MH compressive shear-rolling break: loaded contact, shear capped at mu F_n, moment at its cap") {
    bonds[0] = round_mh_bond();
    // x = 1/e: F_n = 22000/e - 2000 = 6093.348 N/m, g = 1; shear 1 % above R_s0 g = 10000.
    const double fn = 22000.0 / kE - 2000.0;
    bonds[0].shear_force = 10100.0;
    bonds[0].moment = -3.0;
    ContactHistory h;
    h.bond = 0;
    k.overlap = fn / 6e8;
    const ContactForces f = bonded_jiang(law, k, h, bonds.data());
    CHECK(f.broken == kBreakShearRolling);
    CHECK(f.broken_kind == kMhBond);
    CHECK(h.bond == -1);
    CHECK(h.max_overlap == k.overlap);  // delta_max = delta
    // Unbonded loading branch K_n delta = 6093.348 N/m (no jump: the bonded force was the same).
    CHECK(f.normal == Approx(fn).epsilon(1e-12));
    // mu F_n = 3046.674 N/m with the sign of the bond's shear.
    CHECK(f.shear == Approx(0.5 * fn).epsilon(1e-12));
    CHECK(h.shear_force == Approx(0.5 * fn).epsilon(1e-12));
    // Rolling cap beta R_bar F_n/6 = 0.5 * 3.8e-3 * 6093.348/6 = 1.929560 N m/m, sign kept.
    CHECK(f.moment == Approx(-1.929560).epsilon(1e-6));
    // From now on the unbonded law: a further shear increment slides at mu F_n.
    k.shear_increment = -1e-6;  // +400 N/m on the spring
    const ContactForces g = bonded_jiang(law, k, h, bonds.data());
    CHECK(g.shear == Approx(0.5 * fn).epsilon(1e-12));
  }
  SECTION("MH crushing break keeps the load; shear below mu F_n is kept as it was") {
    bonds[0] = round_mh_bond();
    bonds[0].shear_force = 100.0;
    ContactHistory h;
    h.bond = 0;
    k.overlap = 1.01 * 20000.0 / 6e8;  // 1 % beyond R_c
    const ContactForces f = bonded_jiang(law, k, h, bonds.data());
    CHECK(f.broken == kBreakCrushing);
    CHECK(f.normal == Approx(20200.0).epsilon(1e-12));
    CHECK(f.shear == Approx(100.0).epsilon(1e-12));
  }
  SECTION("contact bond tension break: forces zero") {
    BondState b;
    b.kind = kContactBond;
    b.normal_stiffness = 6e8;
    b.shear_stiffness = 4e8;
    b.tensile_strength = b.shear_strength = 1000.0;
    b.shear_force = 300.0;
    bonds[0] = b;
    ContactHistory h;
    h.bond = 0;
    k.overlap = -1.01 * 1000.0 / 6e8;
    const ContactForces f = bonded_jiang(law, k, h, bonds.data());
    CHECK(f.broken == kBreakTension);
    CHECK(f.broken_kind == kContactBond);
    CHECK(f.normal == 0.0);
    CHECK(f.shear == 0.0);
    CHECK(h.shear_force == 0.0);
  }
  SECTION("contact bond shear break under compression: shear kept up to mu F_n, never a moment") {
    BondState b;
    b.kind = kContactBond;
    b.normal_stiffness = 6e8;
    b.shear_stiffness = 4e8;
    b.tensile_strength = b.shear_strength = 1000.0;
    b.shear_force = 1001.0;
    // F_n = 3000 N/m: mu F_n = 1500 > 1001, the shear is kept.
    bonds[0] = b;
    ContactHistory h;
    h.bond = 0;
    k.overlap = 3000.0 / 6e8;
    k.rotation_increment = 0.0;
    ContactForces f = bonded_jiang(law, k, h, bonds.data());
    CHECK(f.broken == kBreakShear);
    CHECK(f.normal == Approx(3000.0).epsilon(1e-12));
    CHECK(f.shear == Approx(1001.0).epsilon(1e-12));
    CHECK(f.moment == 0.0);
    // F_n = 1000 N/m: mu F_n = 500 < 1001, capped at 500.
    bonds[0] = b;
    ContactHistory h2;
    h2.bond = 0;
    k.overlap = 1000.0 / 6e8;
    f = bonded_jiang(law, k, h2, bonds.data());
    CHECK(f.broken == kBreakShear);
    CHECK(f.shear == Approx(500.0).epsilon(1e-12));
  }
}

// ---- Bonds in the engine's frozen-history force evaluation --------------------------------------
TEST_CASE("evaluate_forces_frozen_history leaves the bonds and the break log as they were", "[unit]") {
  // initialize() calls it when a state file gives no forces (the /contacts path): it must not
  // advance any contact history, and the bond store is contact history. Two bonded d50 disks with a
  // tangential relative velocity (a shear increment each evaluation) and then stretched past the
  // tensile strength (a break on evaluation).
  DemSystem sys;
  sys.settings.threads = 1;
  sys.gravity = {0.0, 0.0};
  sys.particles.add(1, -3.8e-3, 0.0, 3.8e-3, 2600.0, 0.0, -0.05);
  sys.particles.add(2, 3.8e-3, 0.0, 3.8e-3, 2600.0, 0.0, 0.05);
  sys.initialize();
  REQUIRE(install_contact_bonds(sys, ContactBondParams{}, [](uint32_t, uint32_t) { return true; }).installed == 1);
  const BondState before = sys.bonds[0];
  sys.evaluate_forces_frozen_history();
  sys.evaluate_forces_frozen_history();
  // Without freezing, each evaluation adds K_s * 0.1 m/s * dt = 4e8 * 0.1 * 1.98e-6 = 79 N/m to the shear spring.
  CHECK(sys.bonds[0].shear_force == before.shear_force);
  CHECK(sys.bonds[0].kind == kContactBond);
  // Stretch the pair 1 % past the strength (gap 1.01 * 1000/K_n) and evaluate frozen: no break may
  // be logged or applied, the bond stays intact and referenced; the next real step breaks it once.
  const double gap = 1.01 * 1000.0 / 6e8;
  for (std::size_t i = 0; i < sys.particles.size(); ++i) {
    sys.particles.x[i] = (sys.particles.id[i] == 1 ? -1.0 : 1.0) * (3.8e-3 + 0.5 * gap);
    sys.particles.vy[i] = 0.0;
  }
  sys.evaluate_forces_frozen_history();
  CHECK(sys.breaks.empty());
  CHECK(sys.bonds[0].kind == kContactBond);
  sys.advance(1);
  REQUIRE(sys.breaks.size() == 1);
  CHECK(sys.breaks[0].mode == kBreakTension);
  CHECK(sys.bonds[0].kind == kUnbonded);
}

// ---- The bond store's order ------------------------------------------------------------------------
TEST_CASE("a neighbour rebuild puts the bond store in contact order and drops the broken bonds", "[unit]") {
  // The force loop reads the store as a stream only if it is in the order the loop visits the
  // contacts; rebuilds re-sort the disks, so each rebuild re-orders the store. A row of 8 touching
  // d50 disks, contact bonds on the 7 pairs, the store scrambled (reversed) by hand and one bond
  // marked broken (as remove_particles does): after a rebuild the store holds the 6 others, in
  // contact order, each still on its own pair (tagged through its width), and the forces are those
  // of before. (The disks overlap by 1e-4 of their diameter: every pair is a contact.)
  DemSystem sys;
  sys.settings.threads = 1;
  sys.gravity = {0.0, 0.0};
  const double r = 3.8e-3;
  for (int k = 0; k < 8; ++k) sys.particles.add(10 + k, 2.0 * r * k * (1.0 - 1e-4), 0.0, r, 2600.0);
  sys.initialize();
  REQUIRE(install_contact_bonds(sys, ContactBondParams{}, [](uint32_t, uint32_t) { return true; }).installed == 7);
  auto& c = sys.contacts;
  auto pair_tag = [&](uint32_t i, uint32_t e) {  // ids 10+k and 11+k: tag k + 1
    return static_cast<double>(std::min(sys.particles.id[i], sys.particles.id[c.partner[e]]) - 9);
  };
  for (uint32_t i = 0; i + 1 < c.start.size(); ++i)
    for (uint32_t e = c.start[i]; e < c.start[i + 1]; ++e)
      if (c.history[e].bond >= 0) sys.bonds[c.history[e].bond].width = pair_tag(i, e);
  // Reverse the store.
  const int32_t nb = static_cast<int32_t>(sys.bonds.size());
  std::reverse(sys.bonds.begin(), sys.bonds.end());
  for (auto& h : c.history)
    if (h.bond >= 0) h.bond = nb - 1 - h.bond;
  // Break the bond of the pair tagged 4 by hand, as a break does: the bond is marked unbonded and
  // its contact lets go of it (the store keeps it until the next rebuild).
  for (uint32_t i = 0; i + 1 < c.start.size(); ++i)
    for (uint32_t e = c.start[i]; e < c.start[i + 1]; ++e)
      if (c.history[e].bond >= 0 && pair_tag(i, e) == 4.0) {
        sys.bonds[c.history[e].bond].kind = kUnbonded;
        c.history[e].bond = -1;
      }
  REQUIRE(sys.bonds.size() == 7);
  sys.evaluate_forces_frozen_history();
  std::map<uint64_t, double> fx_before;
  for (std::size_t i = 0; i < sys.particles.size(); ++i) fx_before[sys.particles.id[i]] = sys.particles.fx[i];
  sys.remove_particles(std::vector<uint8_t>(sys.particles.size(), 1));  // removes none, rebuilds
  REQUIRE(sys.bonds.size() == 6);
  int32_t expected = 0;
  for (uint32_t i = 0; i + 1 < c.start.size(); ++i)
    for (uint32_t e = c.start[i]; e < c.start[i + 1]; ++e) {
      const int32_t b = c.history[e].bond;
      if (pair_tag(i, e) == 4.0) {
        CHECK(b == -1);
        continue;
      }
      if (b < 0) continue;
      CHECK(b == expected++);
      CHECK(sys.bonds[b].width == pair_tag(i, e));
      CHECK(sys.bonds[b].kind == kContactBond);
    }
  CHECK(expected == 6);
  CHECK(sys.intact_bonds(kContactBond) == 6);
  sys.evaluate_forces_frozen_history();
  for (std::size_t i = 0; i < sys.particles.size(); ++i) CHECK(sys.particles.fx[i] == fx_before.at(sys.particles.id[i]));
}
