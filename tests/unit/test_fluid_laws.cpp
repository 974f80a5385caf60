// Unit tests of the fluid-coupling laws (docs/physics.md sections 5 and 6, docs/fluid.md): the drag
// laws (Ergun, Wen-Yu with its Stokes limit, their continuity at eps = 0.8, Di Felice), the Magnus
// lift (direction, C_M = 0.26 Gamma^0.45 with d the diameter, cut-off), and the Xu-Yu 2D -> 3D
// porosity mapping. Every expected number is a hand value (arithmetic shown), not a call of the
// code under test. Each law returns k = beta/(1 - eps); the force on the sphere is k V_s (u - v).
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>

#include "core/constants.hpp"
#include "coupling/drag_laws.hpp"
#include "coupling/magnus.hpp"
#include "coupling/porosity_mapping.hpp"

using namespace mhslide;
using Catch::Detail::Approx;

namespace {
// Table 1 water.
FluidProperties water() { return FluidProperties{1000.0, 1e-3}; }
}  // namespace

TEST_CASE("Ergun drag at eps <= 0.8 against hand values", "[unit]") {
  const FluidProperties f = water();
  // eps = 0.5, d = 1 mm, w = 0.01 m/s:
  //   beta = 150 (0.5)^2 1e-3/(0.5 1e-6) + 1.75 (0.5) 1000 0.01/1e-3 = 75000 + 8750 = 83750
  //   k = beta/(1 - eps) = 167500 kg m^-3 s^-1
  CHECK(drag_ergun_wen_yu(f, 0.5, 1e-3, 0.01) == Approx(167500.0).epsilon(1e-12));
  // eps = 0.4, d = 7.6 mm (d50), w = 0.05 m/s:
  //   beta = 150 (0.36) 1e-3/(0.4 5.776e-5) + 1.75 (0.6) 1000 0.05/7.6e-3 = 2337.26 + 6907.89 = 9245.15
  //   k = 9245.15/0.6 = 15408.59
  CHECK(drag_ergun_wen_yu(f, 0.4, 7.6e-3, 0.05) == Approx(15408.587257617728).epsilon(1e-12));
  // The Darcy (w -> 0) limit: k = 150 (1 - eps) mu/(eps d^2), which gives the permeability
  // kappa = eps^3 d^2/(150 (1 - eps)^2) of docs/fluid.md: at eps = 0.401, d = 7.6 mm, 1 g,
  // K = kappa rho g/mu = 0.68 m/s (docs/physics.md section 6 consistency check).
  const double eps = 0.401, d = 7.6e-3;
  const double k0 = drag_ergun_wen_yu(f, eps, d, 0.0);
  CHECK(k0 == Approx(150.0 * (1 - eps) * 1e-3 / (eps * d * d)).epsilon(1e-12));
  const double kappa = eps * eps * eps * d * d / (150.0 * (1 - eps) * (1 - eps));
  // Darcy: mu U/kappa = -dp/dx = beta u/eps = (1 - eps) k0 U/eps^2 (U = eps u)  =>  kappa = mu eps^2/((1-eps) k0)
  CHECK(1e-3 * eps * eps / ((1 - eps) * k0) == Approx(kappa).epsilon(1e-12));
  CHECK(kappa * 1000.0 * 9.81 / 1e-3 == Approx(0.68).epsilon(0.01));
  // The same law through the dispatcher.
  CHECK(drag_force_coefficient(DragLaw::ergun_wen_yu, f, 0.5, 1e-3, 0.01) == Approx(167500.0).epsilon(1e-12));
}

TEST_CASE("Wen-Yu drag: Stokes limit 18 mu eps^-2.65/d^2, intermediate and Newton regimes", "[unit]") {
  const FluidProperties f = water();
  // Re -> 0: C_d = 24/Re, so beta = 0.75 (24 mu/(eps rho w d)) rho eps (1-eps) w eps^-2.65/d
  //   = 18 mu (1 - eps) eps^-2.65/d^2, i.e. k = 18 mu eps^-2.65/d^2.
  for (double eps : {0.85, 0.95, 1.0}) {
    const double d = 1e-4;
    const double k = drag_ergun_wen_yu(f, eps, d, 1e-12);  // Re = 1e-10: 0.15 Re^0.687 = 2e-8
    CHECK(k == Approx(18.0 * 1e-3 * std::pow(eps, -2.65) / (d * d)).epsilon(1e-6));
    // Exactly at w = 0 the law keeps its limit (no 0/0).
    CHECK(drag_ergun_wen_yu(f, eps, d, 0.0) == Approx(18.0 * 1e-3 * std::pow(eps, -2.65) / (d * d)).epsilon(1e-12));
  }
  // eps -> 1 is Stokes drag on the sphere: F = k V_s w = 18 mu/d^2 (pi d^3/6) w = 3 pi mu d w.
  {
    const double d = 2e-4, w = 1e-12;  // Re = 2e-10
    const double F = drag_ergun_wen_yu(f, 1.0, d, w) * kPi * d * d * d / 6.0 * w;
    CHECK(F == Approx(3.0 * kPi * 1e-3 * d * w).epsilon(1e-6));
  }
  // Intermediate: eps = 0.9, d = 1 mm, w = 0.1: Re = 90, C_d = 24/90 (1 + 0.15 90^0.687) = 0.82657,
  // k = 0.75 C_d rho eps w eps^-2.65/d = 102354.57.
  CHECK(drag_ergun_wen_yu(f, 0.9, 1e-3, 0.1) == Approx(102354.56869463452).epsilon(1e-10));
  // Newton: eps = 0.95, d = 1 cm, w = 1 m/s: Re = 9500 > 1000, C_d = 0.44,
  // k = 0.75 0.44 1000 0.95 1 0.95^-2.65/0.01 = 35914.51.
  CHECK(drag_ergun_wen_yu(f, 0.95, 0.01, 1.0) == Approx(35914.513774498875).epsilon(1e-10));
}

TEST_CASE("Ergun / Wen-Yu continuity at eps = 0.8 (reported, not required equal)", "[unit]") {
  // The Gidaspow switch is discontinuous in eps (a known property of the combination, docs/physics.md 6);
  // the code must take Ergun at exactly 0.8 and Wen-Yu just above. Hand values at d = 1 mm:
  //   w = 1 mm/s: Ergun k = 39250, Wen-Yu k = 36699 (ratio 0.935);
  //   w = 0.1 m/s: Ergun k = 212500, Wen-Yu k = 131507 (ratio 0.619).
  const FluidProperties f = water();
  const double d = 1e-3;
  const double ke1 = drag_ergun_wen_yu(f, 0.8, d, 1e-3), kw1 = drag_ergun_wen_yu(f, 0.8 + 1e-12, d, 1e-3);
  const double ke2 = drag_ergun_wen_yu(f, 0.8, d, 0.1), kw2 = drag_ergun_wen_yu(f, 0.8 + 1e-12, d, 0.1);
  CHECK(ke1 == Approx(39250.0).epsilon(1e-10));
  CHECK(kw1 == Approx(36699.08313581184).epsilon(1e-8));
  CHECK(ke2 == Approx(212500.0).epsilon(1e-10));
  CHECK(kw2 == Approx(131506.56997212858).epsilon(1e-8));
  WARN("Ergun/Wen-Yu at eps = 0.8, d = 1 mm: w = 1 mm/s  k_E = " << ke1 << ", k_WY = " << kw1 << " (ratio "
       << kw1 / ke1 << ");  w = 0.1 m/s  k_E = " << ke2 << ", k_WY = " << kw2 << " (ratio " << kw2 / ke2 << ")");
}

TEST_CASE("Di Felice drag against a hand value", "[unit]") {
  // eps = 0.9, d = 1 mm, w = 0.1 m/s: Re = eps rho w d/mu = 90,
  //   C_d = (0.63 + 4.8/sqrt(90))^2 = 1.290415, chi = 3.7 - 0.65 exp(-(1.5 - log10 90)^2/2) = 3.113716,
  //   F = 0.5 C_d rho (pi d^2/4) eps^(2 - chi) w^2 = 5.698364e-6 N, k = F/(V_s w) = 108830.74.
  const FluidProperties f = water();
  CHECK(drag_di_felice(f, 0.9, 1e-3, 0.1) == Approx(108830.73868410948).epsilon(1e-10));
  CHECK(drag_force_coefficient(DragLaw::di_felice, f, 0.9, 1e-3, 0.1) == Approx(108830.73868410948).epsilon(1e-10));
  // Its Stokes-like limit stays finite (the form without 1/w): k(w -> 0) tends to a constant.
  const double k_small = drag_di_felice(f, 1.0, 1e-3, 1e-12);
  CHECK(std::isfinite(k_small));
  CHECK(k_small > 0);
}

TEST_CASE("Magnus lift: backspin lifts, C_M = 0.26 Gamma^0.45, F_M = C_M (pi/8) rho d^2 |w_r|^2", "[unit]") {
  const MagnusParams mp;
  const double rho = 1000.0, mu = 1e-3, d = 7.6e-3;
  SECTION("direction: a disk moving +x relative to the fluid with backspin (omega > 0, counter-clockwise) lifts") {
    const Vec2 f = magnus_force(mp, rho, mu, d, {1.0, 0.0}, 100.0);
    CHECK(f.y > 0);
    CHECK(std::fabs(f.x) < 1e-15);
    const Vec2 g = magnus_force(mp, rho, mu, d, {1.0, 0.0}, -100.0);  // topspin pushes down
    CHECK(g.y < 0);
    CHECK(g.y == Approx(-f.y).epsilon(1e-14));
    // Moving -x with omega < 0 is the mirror image: lifts again.
    CHECK(magnus_force(mp, rho, mu, d, {-1.0, 0.0}, -100.0).y == Approx(f.y).epsilon(1e-14));
  }
  SECTION("magnitude and direction against hand values") {
    // w_r = (3, -1) m/s, omega = 200 rad/s: |w_r| = 3.16228, Gamma = 200 7.6e-3/(2 3.16228) = 0.240333,
    // C_M = 0.26 Gamma^0.45 = 0.136880, F = C_M (pi/8) 1000 (7.6e-3)^2 10 = 0.0310475 N along
    // (-w_r,y, w_r,x)/|w_r| = (0.316228, 0.948683): (0.00981808, 0.0294542).
    const Vec2 f = magnus_force(mp, rho, mu, d, {3.0, -1.0}, 200.0);
    CHECK(norm(f) == Approx(0.031047492779968943).epsilon(1e-12));
    CHECK(f.x == Approx(0.009818079282233484).epsilon(1e-12));
    CHECK(f.y == Approx(0.02945423784670045).epsilon(1e-12));
    // Perpendicular to the relative velocity.
    CHECK(std::fabs(f.x * 3.0 + f.y * (-1.0)) < 1e-15);
  }
  SECTION("d is the diameter: the low-Re branch C_M = 2 Gamma reproduces Rubinow-Keller pi a^3 rho omega |w|") {
    MagnusParams low;
    low.low_re_branch = true;
    const double dd = 1e-4, w = 1e-3, om = 10.0;  // Re = 0.1
    const double a = 0.5 * dd;
    const Vec2 f = magnus_force(low, rho, mu, dd, {w, 0.0}, om);
    CHECK(f.y == Approx(kPi * a * a * a * rho * om * w).epsilon(1e-12));
    // Without the branch the same case uses the 0.26 Gamma^0.45 fit: Gamma = 10 1e-4/(2 1e-3) = 0.5.
    const Vec2 g = magnus_force(mp, rho, mu, dd, {w, 0.0}, om);
    CHECK(g.y == Approx(0.26 * std::pow(0.5, 0.45) * kPi / 8.0 * rho * dd * dd * w * w).epsilon(1e-12));
  }
  SECTION("zero below 1e-8 m/s relative speed and without spin") {
    const Vec2 f = magnus_force(mp, rho, mu, d, {0.9e-8, 0.0}, 200.0);
    CHECK(f.x == 0.0);
    CHECK(f.y == 0.0);
    const Vec2 g = magnus_force(mp, rho, mu, d, {1.1e-8, 0.0}, 200.0);
    CHECK(g.y > 0.0);
    const Vec2 h = magnus_force(mp, rho, mu, d, {5.0, 1.0}, 0.0);
    CHECK(h.x == 0.0);
    CHECK(h.y == 0.0);
  }
}

TEST_CASE("Xu-Yu porosity mapping: hexagonal 2D packing to fcc, e_2D = 0.27 to eps_3D = 0.401", "[unit]") {
  // 2D hexagonal close packing, solid pi/(2 sqrt 3) = 0.9069, maps to the fcc solid fraction
  // pi/(3 sqrt 2) = 0.7405: the coefficient is 0.7405/0.9069^1.5 = 2/sqrt(pi sqrt 3) = 0.857383.
  const double hex2 = kPi / (2.0 * std::sqrt(3.0)), fcc = kPi / (3.0 * std::sqrt(2.0));
  const double solid3 = 1.0 - porosity_3d_from_2d(1.0 - hex2);
  CHECK(solid3 == Approx(0.7405).margin(5e-5));
  // Tolerance 1e-4 relative: docs/physics.md gives the coefficient as 0.8574 (4 digits).
  CHECK(solid3 == Approx(fcc).epsilon(1e-4));
  const double exact_coefficient = 2.0 / std::sqrt(kPi * std::sqrt(3.0));
  WARN("Xu-Yu: hexagonal 0.9069 -> 3D solid " << solid3 << " (fcc " << fcc << "); coefficient in code "
       << kXuYuCoefficient << ", exact 2/sqrt(pi sqrt 3) = " << exact_coefficient << " (relative difference "
       << (kXuYuCoefficient - exact_coefficient) / exact_coefficient << ")");
  // e_2D = 0.27: eps_2D = 0.27/1.27 = 0.212598, eps_3D = 1 - 0.857383 (0.787402)^1.5 = 0.400942.
  const double eps2 = 0.27 / 1.27;
  CHECK(eps2 == Approx(0.2126).margin(1e-4));
  CHECK(porosity_3d_from_2d(eps2) == Approx(0.401).margin(5e-4));
  CHECK(porosity_3d_from_2d(eps2) == Approx(0.4009415972711766).epsilon(1e-4));
  // Limits: no solid -> 1; full solid -> 1 - 0.857 (the floor of docs/physics.md 5, 0.25, sits above it).
  CHECK(porosity_3d_from_2d(1.0) == 1.0);
  CHECK(porosity_3d_from_2d(0.0) == Approx(1.0 - exact_coefficient).margin(1e-4));
  // Monotone: a denser 2D packing is a denser 3D one.
  CHECK(porosity_3d_from_2d(0.15) < porosity_3d_from_2d(0.25));
}
