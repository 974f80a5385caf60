// Carving geometry on a large lattice: the face angle of the carved particles, zone depths.
#include <catch2/catch.hpp>
#include <cmath>

#include "scene/slope.hpp"

using namespace mhslide;

namespace {
// A triangular lattice of equal disks (d = 7.6 mm) filling [0, w] x [0, h], touching.
void fill_lattice(DemSystem& sys, double w, double h, double d) {
  uint64_t id = 1;
  const double dy = d * std::sqrt(3.0) / 2.0;
  int row = 0;
  for (double y = 0.5 * d; y < h - 0.5 * d; y += dy, ++row)
    for (double x = 0.5 * d + (row % 2 ? 0.5 * d : 0.0); x < w - 0.5 * d; x += d) sys.particles.add(id++, x, y, 0.5 * d, 2600.0);
  sys.walls = make_box_walls(0, w, 0, h + 0.1, false);
  sys.gravity = {0, 0};
  sys.settings.threads = 1;
  sys.initialize();
}
}  // namespace

TEST_CASE("carving leaves a 45-degree face and a zone 1 at the layer's depth", "[unit]") {
  DemSystem sys;
  const double d = 0.0076;
  fill_lattice(sys, 1.2, 0.9, d);
  SlopeParams sp;
  sp.crest_height = 0.8;
  sp.toe_height = 0.4;
  sp.crest_plateau = 0.3;
  sp.mh_top_depth = 0.05;
  sp.mh_bottom_depth = 0.12;
  sp.monitor_a_depth = 0.05;
  sp.monitor_b_depth = 0.1;
  const SlopeGeometry g = make_slope(sp, 0.0, 1.2);
  CarveReport rep = carve_slope(sys, g);
  const auto& p = sys.particles;
  // Orthogonal fit through the disks within 2 d of the face line, 10-90 % of its height: about
  // 150 points scattered uniformly across a 2 d band; the angle's standard error is
  // ~ (2d/sqrt 12) sqrt(12/N)/L = 0.2 degree over L = 0.5 m, so 1 degree is four standard errors.
  const Vec2 crest = g.crest(), toe = g.toe();
  const double h = crest.y - toe.y, th = 45.0 * 3.14159265358979 / 180.0;
  double mx = 0, my = 0;
  std::vector<Vec2> pts;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const Vec2 q{p.x[i], p.y[i]};
    if (q.y < toe.y + 0.1 * h || q.y > toe.y + 0.9 * h) continue;
    const double depth = (toe.x - q.x) * std::sin(th) + (toe.y - q.y) * std::cos(th);
    if (depth < 0 || depth > 2 * d) continue;
    pts.push_back(q);
    mx += q.x;
    my += q.y;
  }
  REQUIRE(pts.size() > 100);
  mx /= pts.size();
  my /= pts.size();
  double sxy = 0, sxx = 0, syy = 0;
  for (auto q : pts) {
    sxy += (q.x - mx) * (q.y - my);
    sxx += (q.x - mx) * (q.x - mx);
    syy += (q.y - my) * (q.y - my);
  }
  const double angle = std::fabs(0.5 * std::atan2(2 * sxy, sxx - syy)) * 180.0 / 3.14159265358979;
  CHECK(std::fabs(angle - 45.0) < 1.0);
  // Nothing above the surface; the face is steep in the column-top measure too.
  for (std::size_t i = 0; i < p.size(); ++i) CHECK(p.y[i] <= g.surface_height(p.x[i]) + 1e-12);
  CHECK(std::fabs(measure_face_angle(p, g) - 45.0) < 2.0);
  // Zone 1: the disks 0.05-0.12 m below the surface, to within one diameter.
  CHECK(std::fabs(rep.zone1_top_depth - 0.05) < d);
  CHECK(std::fabs(rep.zone1_bottom_depth - 0.12) < d);
  CHECK(rep.monitor_ids[0].size() == 10);
  CHECK(rep.monitor_ids[3].size() == 1);
}
