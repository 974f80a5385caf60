// Carving geometry on a large lattice: the face angle of the carved particles, zone depths.
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>
#include <unistd.h>

#include "core/error.hpp"
#include "io/hdf5.hpp"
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

// A /slope group as carve-slope wrote it before carve_compensation (no carve record): a 0.6 m face
// at 46 degrees; `key`, if given, is written as `value` instead.
void write_plain_slope(const std::filesystem::path& path, const std::string& key = "", double value = 0.0) {
  auto f = h5::create_file(path.string());
  auto grp = h5::create_group(f, "/slope");
  h5::write_2d(grp, "profile", std::vector<double>{0, 2.2, 1.4, 2.2, 1.98, 1.6, 3.4, 1.6}, 2);
  for (auto [k, v] : std::vector<std::pair<const char*, double>>{{"crest_height", 2.2}, {"toe_height", 1.6},
                                                               {"slope_angle", 46.0}, {"crest_plateau", 1.4},
                                                               {"mh_top_depth", 0.1}, {"mh_bottom_depth", 0.25},
                                                               {"sea_level", 3.2}, {"x_left", 0.0}, {"x_right", 3.4}})
    h5::write_attribute(grp, k, key == k ? value : v);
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

// docs/physics.md 13.4 by hand, for the paper slope (crest column 2.2 m, toe column 1.6 m above the
// base) at e_2D = 0.27 (n = 0.27/1.27 = 0.212598), 1000 g, M = 2.7e8 Pa:
//   gamma' = (2600 - 1000)(1 - 0.212598) 9810 = 1600 x 0.787402 x 9810 = 1.235906e7 N/m^3
//   ds     = 1.235906e7 (2.2^2 - 1.6^2) / (2 x 2.7e8) = 1.235906e7 x 2.28 / 5.4e8 = 0.0521827 m
//   angle  = atan((0.6 + 0.0521827) / (0.6 / tan 45)) = atan(1.0869711) = 47.3863 deg
TEST_CASE("carve compensation one-d: gamma', ds and the carve angle against a hand computation", "[unit]") {
  const double gamma = submerged_unit_weight(2600.0, 1000.0, 0.27 / 1.27, 9810.0);
  CHECK(gamma == Approx(1.235906e7).epsilon(1e-6));
  const double ds = one_d_settlement_difference(2.2, 1.6, gamma, 2.7e8);
  CHECK(ds == Approx(0.0521827).epsilon(1e-5));
  CHECK(one_d_carve_angle(0.6, 45.0, ds) == Approx(47.3863).epsilon(1e-5));
  // No settlement difference: the target itself; a 30-degree target with ds = H: atan(2 tan 30).
  CHECK(one_d_carve_angle(0.6, 45.0, 0.0) == Approx(45.0));
  CHECK(one_d_carve_angle(0.6, 30.0, 0.6) == Approx(std::atan(2.0 / std::sqrt(3.0)) * 180.0 / 3.14159265358979));
}

TEST_CASE("carve_compensation parses off, one-d and degrees, and refuses anything else naming the forms", "[unit]") {
  CHECK(parse_carve_compensation("off").kind == CarveCompensation::Kind::off);
  CHECK(parse_carve_compensation("one-d").kind == CarveCompensation::Kind::one_d);
  const auto fixed = parse_carve_compensation("47.5");
  CHECK(fixed.kind == CarveCompensation::Kind::fixed_angle);
  CHECK(fixed.angle == 47.5);
  CHECK(parse_carve_compensation("48").angle == 48.0);
  for (const char* bad : {"", "one_d", "onED", "47deg", "47.5 ", "0", "90", "-3", "120", "nan", "inf"}) {
    INFO("carve_compensation = '" << bad << "'");
    try {
      parse_carve_compensation(bad);
      FAIL("accepted");
    } catch (const InputError& e) {
      const std::string msg = e.what();
      CHECK(msg.find('\n') == std::string::npos);  // one line
      CHECK(msg.find("one-d") != std::string::npos);  // names the accepted forms
      CHECK(msg.find("off") != std::string::npos);
    }
  }
}

TEST_CASE("a compensated carve cuts the profile at the carve angle and keeps slope_angle as the target", "[unit]") {
  SlopeParams sp;  // the paper slope: crest 2.2 m, toe 1.6 m, plateau 1.4 m
  sp.slope_angle = 45.0;
  sp.carve_angle = 47.3863;
  CHECK(sp.carved_angle() == 47.3863);
  const SlopeGeometry g = make_slope(sp, 0.0, 3.4);
  const double run = g.toe().x - g.crest().x;
  CHECK(std::atan(0.6 / run) * 180.0 / 3.14159265358979 == Approx(47.3863));
  CHECK(g.params.slope_angle == 45.0);
  sp.carve_angle = 0;  // off
  CHECK(make_slope(sp, 0.0, 3.4).toe().x - make_slope(sp, 0.0, 3.4).crest().x == Approx(0.6));
  // A carve angle outside (0, 90) is refused, naming the fix.
  sp.carve_angle = 95;
  CHECK_THROWS_AS(validate(sp, 3.4), InputError);
}

TEST_CASE("the surface fit and the crest/toe surface heights on a carved lattice", "[unit]") {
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
  sp.carve_angle = 50.0;
  const SlopeGeometry g = make_slope(sp, 0.0, 1.2);
  carve_slope(sys, g);
  // The lattice's face follows the 50-degree cut; the column tops scatter by under a diameter
  // about it, which over the 0.4 m face is below 1 degree for either fit.
  CHECK(std::fabs(fit_surface_face_angle(sys.particles) - 50.0) < 1.0);
  CHECK(std::fabs(measure_face_angle(sys.particles, g) - 50.0) < 1.0);
  // Surface heights: the top of the highest disk lies within one diameter below the cut.
  const CrestToeSurface s = measure_crest_toe_surface(sys.particles, g);
  CHECK(s.crest <= 0.8 + 0.5 * d);
  CHECK(s.crest > 0.8 - d);
  CHECK(s.toe <= 0.4 + 0.5 * d);
  CHECK(s.toe > 0.4 - d);
}

TEST_CASE("a /slope from before carve_compensation reads as carved at slope_angle, nothing recorded", "[unit]") {
  const auto path = std::filesystem::temp_directory_path() / ("mhslide-old-slope-" + std::to_string(::getpid()) + ".h5");
  write_plain_slope(path);
  const SlopeGeometry g = read_slope(path.string());
  CHECK_FALSE(g.carve.recorded);
  CHECK(g.carve.compensation == "off");
  CHECK(g.params.carved_angle() == 46.0);
  CHECK(std::isnan(g.carve.crest_surface));
  CHECK(g.toe().x - g.crest().x == Approx(0.6 / std::tan(46.0 * 3.14159265358979 / 180.0)));
  std::filesystem::remove(path);
}

TEST_CASE("a damaged /slope is refused naming the value: an angle of 0 or 1e-9, a NaN height, crest below toe", "[unit]") {
  // An angle of 0 put the face's toe at infinity and measure_face_angle walked there for ever
  // (issue 17); a NaN went on into every later measure.
  const auto path = std::filesystem::temp_directory_path() / ("mhslide-bad-slope-" + std::to_string(::getpid()) + ".h5");
  const auto message = [&](const char* key, double value) -> std::string {
    std::filesystem::remove(path);
    write_plain_slope(path, key, value);
    try {
      read_slope(path.string());
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  };
  CHECK(message("none", 0.0).empty());
  CHECK(message("slope_angle", 0.0).find("slope_angle") != std::string::npos);
  CHECK(message("slope_angle", 1e-9).find("outside 1-89") != std::string::npos);
  CHECK(message("crest_height", std::nan("")).find("crest_height is not finite") != std::string::npos);
  CHECK(message("crest_height", 1.0).find("crest must stand above the toe") != std::string::npos);
  CHECK(message("x_right", -1.0).find("x_right") != std::string::npos);
  std::filesystem::remove(path);
}
