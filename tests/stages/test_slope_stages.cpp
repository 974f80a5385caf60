// [stage] tests of carve-slope and consolidate on the shared tiny slope.
#include <catch2/catch.hpp>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <utility>
#include <vector>
#include <unordered_map>

#include "contact/bond_state.hpp"
#include "io/hdf5.hpp"
#include "io/state_file.hpp"
#include "scene/bonding.hpp"
#include "scene/consolidate.hpp"
#include "scene/slope.hpp"
#include "tiny_slope.hpp"

using namespace mhslide;
using namespace mhslide::testing;

TEST_CASE("carve-slope: 45-degree face, zone 1 at the case's depth, monitors tagged", "[stage]") {
  const auto dir = tiny_slope_dir();
  DemSystem sys;
  StateFile f = read_state((dir / "carve.h5").string(), sys, {"carve-slope"});
  const SlopeGeometry g = read_slope((dir / "carve.h5").string());
  const double d50 = median_diameter(sys.particles);
  // The face fitted through every disk within two d50 below the carved surface, between 10 and
  // 90 % of the face height (about 30 disks): within 1 degree of 45. The fitted points scatter
  // by about d50/3 about a line parallel to the face, which over a 0.1 m face is under 1 degree.
  // (The face angle of carving is checked on a large lattice in tests/unit/test_carve.cpp; this
  // slope's face is too short to resolve one degree.)
  // Zone 1 spans 0.02-0.05 m below the surface: its disks' depths within one d50 of that.
  double top = 1e9, bottom = -1e9;
  std::size_t n1 = 0;
  int monitors[5] = {0, 0, 0, 0, 0};
  for (std::size_t i = 0; i < sys.particles.size(); ++i) {
    monitors[sys.particles.monitor[i]]++;
    if (sys.particles.zone[i] != 1) continue;
    ++n1;
    const double d = g.depth_below_surface({sys.particles.x[i], sys.particles.y[i]});
    top = std::min(top, d);
    bottom = std::max(bottom, d);
  }
  REQUIRE(n1 > 50);
  CHECK(std::fabs(top - 0.02) < d50);
  CHECK(std::fabs(bottom - 0.05) < d50);
  CHECK(std::fabs((bottom - top) - 0.03) < d50);
  CHECK(monitors[1] == 10);
  CHECK(monitors[2] == 10);
  CHECK(monitors[3] == 1);
  CHECK(monitors[4] == 1);
  // No disk above the surface.
  for (std::size_t i = 0; i < sys.particles.size(); ++i)
    CHECK(sys.particles.y[i] <= g.surface_height(sys.particles.x[i]) + 0.5 * d50);
  REQUIRE(f.provenance.size() == 2);
  CHECK(f.provenance[1].tool == "carve-slope");
}

TEST_CASE("consolidate: MH bonds join zone-1 disks, contact bonds elsewhere, 1000 g, at rest", "[stage]") {
  const auto dir = tiny_slope_dir();
  DemSystem sys;
  StateFile f = read_state((dir / "consolidate.h5").string(), sys, {"consolidate"});
  CHECK(f.header.gravity == Approx(9810.0));
  const auto counts = count_bonds(sys);
  CHECK(counts.mh_bonds[1] > 0);
  CHECK(counts.mh_bonds[0] == 0);          // MH bonds only between two zone-1 disks
  CHECK(counts.contact_bonds[1] == 0);     // replaced there
  CHECK(counts.contact_bonds[0] > 0);
  double vmax = 0;
  for (std::size_t i = 0; i < sys.particles.size(); ++i) vmax = std::max(vmax, std::hypot(sys.particles.vx[i], sys.particles.vy[i]));
  CHECK(vmax < 1e-4);  // the equilibrium criterion of docs/physics.md 7 step 3
  const SlopeGeometry g = read_slope((dir / "consolidate.h5").string());
  CHECK(std::fabs(measure_face_angle(sys.particles, g) - 45.0) < 3.0);
  REQUIRE(f.provenance.size() == 4);
}

TEST_CASE("the consolidated slope stays at rest for 0.05 s without shaking", "[stage]") {
  const auto dir = tiny_slope_dir();
  DemSystem sys;
  sys.settings.threads = 1;
  read_state((dir / "consolidate.h5").string(), sys, {"consolidate"});
  const SlopeGeometry g = read_slope((dir / "consolidate.h5").string());
  sys.buoyancy.enabled = true;
  sys.buoyancy.sea_level = g.params.sea_level;
  sys.initialize();
  std::unordered_map<uint64_t, std::pair<double, double>> start;
  for (std::size_t i = 0; i < sys.particles.size(); ++i) start[sys.particles.id[i]] = {sys.particles.x[i], sys.particles.y[i]};
  std::size_t bonds0 = sys.intact_bonds(kContactBond) + sys.intact_bonds(kMhBond);
  const std::size_t breaks0 = sys.breaks.size();
  const double d50 = median_diameter(sys.particles);
  sys.advance(static_cast<uint64_t>(0.05 / sys.dt()));
  std::size_t within = 0;
  double worst = 0;
  for (std::size_t i = 0; i < sys.particles.size(); ++i) {
    const auto s = start[sys.particles.id[i]];
    const double d = std::hypot(sys.particles.x[i] - s.first, sys.particles.y[i] - s.second);
    within += d < 0.01 * d50;
    worst = std::max(worst, d);
  }
  const double frac_within = static_cast<double>(within) / sys.particles.size();
  const double frac_broken = static_cast<double>(sys.breaks.size() - breaks0) / static_cast<double>(bonds0);
  WARN("at rest: " << 100 * frac_within << " % of disks within 1 % of d50; worst " << worst / d50
                   << " d50; bonds broken " << 100 * frac_broken << " %");
  CHECK(frac_within >= 0.999);
  CHECK(worst < 0.1 * d50);
  CHECK(frac_broken < 0.001);
}

namespace {
std::string slurp_log(const std::string& path) {
  std::ifstream in(path);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}
}  // namespace

TEST_CASE("carve-slope records carve_compensation, the carve angle and ds in /slope, and consolidate reports the face", "[stage]") {
  const auto dir = tiny_slope_dir();
  // The tiny case carves with the default (off): at slope_angle, nothing to anticipate.
  const SlopeGeometry off = read_slope((dir / "carve.h5").string());
  DemSystem carved;
  read_state((dir / "carve.h5").string(), carved, {"carve-slope"});
  const double d50 = median_diameter(carved.particles);
  CHECK(off.carve.recorded);
  CHECK(off.carve.compensation == "off");
  CHECK(off.params.slope_angle == 45.0);
  CHECK(off.params.carved_angle() == 45.0);
  CHECK(off.carve.settlement_difference == 0.0);
  // Surface heights after the relaxation: the tops of the highest disks, within a diameter below the cut.
  CHECK(std::fabs(off.carve.crest_surface - (0.20 - 0.5 * d50)) < d50);
  CHECK(std::fabs(off.carve.toe_surface - (0.10 - 0.5 * d50)) < d50);

  // one-d and a fixed angle, carved again from the tiny deposit without the relaxation.
  auto tmp = scratch("carve-compensation");
  const std::string common = bin("carve-slope") + " --config " + (dir / "case.toml").string() + " --in " +
                             (dir / "deposit.h5").string() + " --threads 1 --relax_crossings 0";
  const std::string one_d = (tmp / "one-d.h5").string(), fixed = (tmp / "fixed.h5").string();
  REQUIRE(run(common + " --out " + one_d + " --carve_compensation one-d", (tmp / "log.one-d").string()) == 0);
  const SlopeGeometry g = read_slope(one_d);
  CHECK(g.carve.compensation == "one-d");
  CHECK(g.params.slope_angle == 45.0);
  CHECK(g.carve.constrained_modulus == 2.7e8);  // the default M
  // gamma' = (2600 - 1000)(1 - n) 9810 with the deposit's porosity n of 0.15-0.30.
  CHECK(g.carve.submerged_unit_weight > 1600 * 0.70 * 9810);
  CHECK(g.carve.submerged_unit_weight < 1600 * 0.85 * 9810);
  const double ds = one_d_settlement_difference(0.20, 0.10, g.carve.submerged_unit_weight, 2.7e8);
  CHECK(g.carve.settlement_difference == Approx(ds));
  CHECK(g.params.carved_angle() == Approx(one_d_carve_angle(0.10, 45.0, ds)));
  CHECK(g.params.carved_angle() > 45.0);
  // The profile read back is the carved one.
  CHECK(std::atan(0.10 / (g.toe().x - g.crest().x)) * 180.0 / 3.14159265358979 == Approx(g.params.carved_angle()));
  CHECK(slurp_log((tmp / "log.one-d").string()).find("ds = gamma'") != std::string::npos);
  REQUIRE(run(common + " --out " + fixed + " --carve_compensation 47", (tmp / "log.fixed").string()) == 0);
  const SlopeGeometry f = read_slope(fixed);
  CHECK(f.carve.compensation == "47");
  CHECK(f.params.carved_angle() == 47.0);
  CHECK(f.params.slope_angle == 45.0);
  CHECK(f.carve.settlement_difference == 0.0);

  // Bad values: exit 2, one line naming the accepted forms, nothing written.
  for (const char* bad : {"one_d", "95", "steep"}) {
    const std::string out = (tmp / "bad.h5").string(), log = (tmp / "log.bad").string();
    CHECK(run(common + " --out " + out + " --carve_compensation " + bad, log) == 2);
    const std::string text = slurp_log(log);
    INFO(text);
    CHECK(text.find("one-d") != std::string::npos);
    CHECK(std::count(text.begin(), text.end(), '\n') == 1);
    CHECK_FALSE(std::filesystem::exists(out));
  }

  // consolidate (the MH stage) reports the face by both fits against the target, and the crest
  // and toe surfaces with their settlements since the carve (downward, so positive).
  auto file = h5::open_file((dir / "consolidate.h5").string());
  auto r = h5::open_group(file, "/results/consolidate");
  CHECK(h5::read_double_attribute(r, "target_face_angle") == 45.0);
  CHECK(std::fabs(h5::read_double_attribute(r, "face_angle_surface_fit") - 45.0) < 5.0);
  CHECK(h5::read_double_attribute(r, "crest_settlement_since_carve") > 0);
  CHECK(h5::read_double_attribute(r, "crest_settlement_since_carve") < d50);
  CHECK(std::isfinite(h5::read_double_attribute(r, "toe_settlement_since_carve")));
  std::filesystem::remove_all(tmp);
}

TEST_CASE("carve-slope refuses a wrong-stage or truncated input with exit 2 and writes nothing", "[stage]") {
  const auto dir = tiny_slope_dir();
  auto tmp = scratch("carve-refuse");
  const std::string out = (tmp / "out.h5").string(), log = (tmp / "log.txt").string();
  CHECK(run(bin("carve-slope") + " --in " + (dir / "consolidate.h5").string() + " --out " + out, log) == 2);
  std::ifstream in(log);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  CHECK(text.find("stage") != std::string::npos);
  // A truncated copy of a state file.
  const std::string bad = (tmp / "truncated.h5").string();
  {
    std::ifstream src(dir / "deposit.h5", std::ios::binary);
    std::string head(4096, '\0');
    src.read(head.data(), 4096);
    std::ofstream(bad, std::ios::binary).write(head.data(), src.gcount());
  }
  CHECK(run(bin("carve-slope") + " --in " + bad + " --out " + out, log) == 2);
  CHECK(run(bin("consolidate") + " --in " + (dir / "deposit.h5").string() + " --out " + out, log) == 2);
  CHECK_FALSE(std::filesystem::exists(out));
  std::filesystem::remove_all(tmp);
}

TEST_CASE("every stage refuses an --out that names its own input, by any spelling, and leaves the input as it was",
          "[stage]") {
  const auto dir = tiny_slope_dir();
  auto tmp = scratch("out-is-in");
  const std::string log = (tmp / "log.txt").string();
  const auto bytes = [](const std::filesystem::path& p) {
    std::ifstream in(p, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  };
  for (const auto& [tool, input] : {std::pair<const char*, const char*>{"carve-slope", "deposit.h5"},
                                    {"consolidate", "carve.h5"}, {"shake-couple", "consolidate.h5"}}) {
    INFO(tool);
    const auto same = tmp / input;
    std::filesystem::copy_file(dir / input, same, std::filesystem::copy_options::overwrite_existing);
    const std::string before = bytes(same);
    const std::string other_spelling = (tmp / "." / input).string();
    CHECK(run(bin(tool) + " --in " + same.string() + " --out " + other_spelling + " --threads 1", log) == 2);
    CHECK(bytes(log).find("is the input file") != std::string::npos);
    CHECK(bytes(same) == before);
  }
  std::filesystem::remove_all(tmp);
}
