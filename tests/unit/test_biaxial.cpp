// Unit tests of the biaxial calibration's arithmetic (lib/scene/biaxial.hpp; docs/physics.md section 8,
// study Eq 11-12): the shoelace area, E_d and lambda_d on loops whose values are worked out by
// hand, the saturation list and group names, and the two stress measures (wall reactions and the
// Love-Weber average) on a small static assembly where both are exact.
#include <catch2/catch.hpp>

#include <cmath>
#include <vector>

#include "core/error.hpp"
#include "integrate/dem_system.hpp"
#include "scene/biaxial.hpp"

using namespace mhslide;
using Catch::Detail::Approx;

namespace {

constexpr double kPiHere = 3.14159265358979323846;

// Closed-form values evaluated twice: only round-off separates them.
Approx exact(double v) { return Approx(v).epsilon(1e-12).margin(1e-15); }

// The edges of a polygon sampled with n points per edge (the vertices once each), as a loop.
void sample_polygon(const std::vector<double>& vx, const std::vector<double>& vy, int n, std::vector<double>& x,
                    std::vector<double>& y) {
  x.clear();
  y.clear();
  for (std::size_t k = 0; k < vx.size(); ++k) {
    const std::size_t m = (k + 1) % vx.size();
    for (int s = 0; s < n; ++s) {
      const double t = static_cast<double>(s) / n;
      x.push_back(vx[k] + t * (vx[m] - vx[k]));
      y.push_back(vy[k] + t * (vy[m] - vy[k]));
    }
  }
}

}  // namespace

TEST_CASE("shoelace area of simple polygons, either orientation, any start", "[unit]") {
  // Unit square: 1. Right triangle with legs 3 and 4: 6. Both orientations give the same area.
  CHECK(shoelace_area({0, 1, 1, 0}, {0, 0, 1, 1}) == exact(1.0));
  CHECK(shoelace_area({0, 0, 1, 1}, {0, 1, 1, 0}) == exact(1.0));
  CHECK(shoelace_area({0, 3, 0}, {0, 0, 4}) == exact(6.0));
  // A square far from the origin at strain-like scales: side 1e-4 at (0.05, 2e6) -> area 1e-8 x 1
  // (x in strain, y in Pa with side 1): shifting to the first vertex keeps this to round-off.
  CHECK(shoelace_area({0.05, 0.05 + 1e-4, 0.05 + 1e-4, 0.05}, {2e6, 2e6, 2e6 + 1, 2e6 + 1}) ==
        Approx(1e-4).epsilon(1e-9));
  // Degenerate input: fewer than three points has no area.
  CHECK(shoelace_area({0, 1}, {0, 1}) == 0.0);
}

TEST_CASE("loop measures of a parallelogram loop (Eq 11-12) by hand", "[unit]") {
  // Vertices (eps, q): (-1e-3, -2e6), (2e-4, 0), (1e-3, 2e6), (-2e-4, 0); opposite vertices sum to
  // zero, so it is a parallelogram. Diagonals d1 = (2e-3, 4e6), d2 = (-4e-4, 0): area |d1 x d2|/2
  // = |2e-3*0 - 4e6*(-4e-4)|/2 = 800 Pa.
  // Extreme points: q_up = 2e6 at eps 1e-3, q_low = -2e6 at eps -1e-3, so E_d = 4e6/2e-3 = 2e9 Pa,
  // A_T = 4e6 * 2e-3/8 = 1000 Pa, lambda_d = 800/(4 pi 1000) = 0.0636619772.
  std::vector<double> e, q;
  sample_polygon({-1e-3, 2e-4, 1e-3, -2e-4}, {-2e6, 0, 2e6, 0}, 50, e, q);
  const LoopMeasures m = loop_measures(e, q);
  CHECK(m.q_up == exact(2e6));
  CHECK(m.q_low == exact(-2e6));
  CHECK(m.eps_up == exact(1e-3));
  CHECK(m.eps_low == exact(-1e-3));
  CHECK(m.E_d == Approx(2e9).epsilon(1e-12));
  // The sampled edges are straight, so the polygon of samples is the parallelogram itself.
  CHECK(m.loop_area == Approx(800.0).epsilon(1e-9));
  CHECK(m.triangle_area == Approx(1000.0).epsilon(1e-12));
  CHECK(m.damping_ratio == Approx(800.0 / (4 * kPiHere * 1000.0)).epsilon(1e-9));
  CHECK(m.damping_ratio == Approx(0.0636619772).epsilon(1e-9));
}

TEST_CASE("loop measures of an elliptical (viscoelastic) loop: E_d = q_a/(eps_a cos phi), lambda_d = tan(phi)/2", "[unit]") {
  // eps = eps_a sin(t), q = q_a sin(t + phi): the loop of a linear viscoelastic solid. Largest q
  // at t = pi/2 - phi where eps = eps_a cos(phi), so E_d = 2 q_a/(2 eps_a cos phi); the ellipse's
  // area is pi q_a eps_a sin(phi); A_T = (2 q_a)(2 eps_a cos phi)/8, so
  // lambda_d = pi q_a eps_a sin(phi)/(4 pi q_a eps_a cos(phi)/2) = tan(phi)/2.
  const double eps_a = 9e-4, q_a = 6e5, phi = 0.1;
  // N samples starting on the largest-q point (t0 = pi/2 - phi) so that the extreme points are
  // samples. The inscribed N-gon's area is the ellipse's times sin(2 pi/N)/(2 pi/N): for N = 4000
  // that is 1 - 4.1e-7, and the tolerance 1e-6 covers it.
  const int n = 4000;
  std::vector<double> e, q;
  const double t0 = kPiHere / 2 - phi;
  for (int k = 0; k < n; ++k) {
    const double t = t0 + 2 * kPiHere * k / n;
    e.push_back(eps_a * std::sin(t));
    q.push_back(q_a * std::sin(t + phi));
  }
  const LoopMeasures m = loop_measures(e, q);
  CHECK(m.q_up == Approx(q_a).epsilon(1e-12));
  CHECK(m.q_low == Approx(-q_a).epsilon(1e-12));
  CHECK(m.E_d == Approx(q_a / (eps_a * std::cos(phi))).epsilon(1e-9));
  CHECK(m.loop_area == Approx(kPiHere * q_a * eps_a * std::sin(phi)).epsilon(1e-6));
  CHECK(m.damping_ratio == Approx(std::tan(phi) / 2).epsilon(1e-6));
  // A closed purely elastic line (phi = 0) has no area and no damping.
  std::vector<double> e0, q0;
  for (int k = 0; k < n; ++k) {
    const double t = kPiHere / 2 + 2 * kPiHere * k / n;
    e0.push_back(eps_a * std::sin(t));
    q0.push_back(q_a * std::sin(t));
  }
  const LoopMeasures m0 = loop_measures(e0, q0);
  CHECK(m0.E_d == Approx(q_a / eps_a).epsilon(1e-12));
  CHECK(m0.damping_ratio == Approx(0.0).margin(1e-12));
}

TEST_CASE("saturation list: percent to fractions, bad lists are input errors", "[unit]") {
  const auto s = parse_saturation_list("0,25,30,40,50");
  REQUIRE(s.size() == 5);
  CHECK(s[0] == 0.0);
  CHECK(s[1] == exact(0.25));
  CHECK(s[4] == exact(0.5));
  // Spaces, brackets and a trailing % as a TOML array or a hand-typed list may carry.
  const auto t = parse_saturation_list("[0, 27.5 %, 100]");
  REQUIRE(t.size() == 3);
  CHECK(t[1] == exact(0.275));
  CHECK(t[2] == exact(1.0));
  CHECK_THROWS_AS(parse_saturation_list("abc"), InputError);
  CHECK_THROWS_AS(parse_saturation_list("25,abc"), InputError);
  CHECK_THROWS_AS(parse_saturation_list("25,,50"), InputError);
  CHECK_THROWS_AS(parse_saturation_list("-5"), InputError);
  CHECK_THROWS_AS(parse_saturation_list("120"), InputError);
  CHECK_THROWS_AS(parse_saturation_list("25,25"), InputError);
  CHECK_THROWS_AS(parse_saturation_list("25x"), InputError);
  CHECK_THROWS_AS(parse_saturation_list(""), InputError);
  CHECK(saturation_group_name(0.0) == "S00");
  CHECK(saturation_group_name(0.25) == "S25");
  CHECK(saturation_group_name(0.5) == "S50");
  CHECK(saturation_group_name(1.0) == "S100");
  CHECK(saturation_group_name(0.275) == "S27p5");
}

TEST_CASE("wall and Love-Weber stresses agree exactly on a static 2 x 2 assembly", "[unit]") {
  // Four equal disks (r = 5 mm) at (+-a, +-a) with a = 4.99 mm touch their neighbours with
  // overlap 2r - 2a = 0.02 mm and four frictionless walls at +-w, w = a + r - 0.02 mm, with the
  // same overlap 0.02 mm. Each disk is pushed by one neighbour and one wall along each axis with
  // the same force, so it is in equilibrium, and the boundary stress (wall reaction over the side)
  // equals the Love-Weber average over W H exactly: along x, the pair terms 2 x (2a F) and the
  // wall terms 4 x (w - a) F sum to 4 w F, over (2w)^2 that is F/w, as the wall's 2F/(2w).
  // By hand (K_n = 6e8 N/m, loading branch): F = 6e8 * 2e-5 = 12000 N/m, w = 9.97e-3 m,
  // sigma = 12000/9.97e-3 = 1203610.8 Pa on both axes.
  DemSystem sys;
  sys.settings.accumulate_stress = true;
  sys.settings.threads = 1;
  sys.gravity = {0.0, 0.0};
  const double r = 5e-3, a = 4.99e-3, w = a + r - 2e-5;
  uint64_t id = 1;
  for (double sx : {-1.0, 1.0})
    for (double sy : {-1.0, 1.0}) sys.particles.add(id++, sx * a, sy * a, r, 2600.0);
  sys.particles.add(id++, 0.0, 0.0, 1e-3, 2600.0);  // a rattler in the middle touches nothing
  set_biaxial_walls(sys);
  // set_biaxial_walls puts the walls at the disks' extents (+-(a + r)): press them in by 0.02 mm.
  sys.walls[kWallBottom].a.y = sys.walls[kWallBottom].b.y = -w;
  sys.walls[kWallTop].a.y = sys.walls[kWallTop].b.y = w;
  sys.walls[kWallLeft].a.x = sys.walls[kWallLeft].b.x = -w;
  sys.walls[kWallRight].a.x = sys.walls[kWallRight].b.x = w;
  for (const auto& wall : sys.walls) CHECK(wall.frictionless);
  sys.initialize();  // evaluates the forces of this state
  const BiaxialStress s = biaxial_stress(sys);
  CHECK(s.width == Approx(2 * w).epsilon(1e-12));
  CHECK(s.height == Approx(2 * w).epsilon(1e-12));
  const double sigma = 6e8 * 2e-5 / w;
  CHECK(s.sigma_1 == Approx(sigma).epsilon(1e-9));
  CHECK(s.sigma_3 == Approx(sigma).epsilon(1e-9));
  CHECK(s.sigma_1 == Approx(1203610.8).epsilon(1e-6));
  CHECK(s.sigma_1_lw == Approx(s.sigma_1).epsilon(1e-9));
  CHECK(s.sigma_3_lw == Approx(s.sigma_3).epsilon(1e-9));
  // The shear parts of the Love-Weber sum vanish by symmetry.
  CHECK(std::fabs(sys.contact_stress_sum[1]) < 1e-9 * std::fabs(sys.contact_stress_sum[0]));
  // The rattler is found and stopped.
  for (std::size_t i = 0; i < sys.particles.size(); ++i)
    if (sys.particles.radius[i] < 2e-3) sys.particles.vx[i] = 0.3;
  CHECK(quiet_rattlers(sys) == 1);
  for (std::size_t i = 0; i < sys.particles.size(); ++i)
    if (sys.particles.radius[i] < 2e-3) CHECK(sys.particles.vx[i] == 0.0);
}
