// [stage] tests of calibrate-biaxial, run as an executable on a tiny sweep (about 320 disks,
// saturations 0 and 50 %, three cycles; about 20 s on one core).
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "io/figures.hpp"
#include "io/hdf5.hpp"
#include "io/state_file.hpp"
#include "stage_helpers.hpp"

using namespace mhslide;
using namespace mhslide::testing;

namespace {

// 0.0925 x 0.185 m holds about 320 of the study's disks (6-9 mm) at e = 0.27. The drained test
// runs to 15 % at I = 3e-4 (the case files' rate), the cyclic test three cycles with a period
// check of two.
std::string tiny_biaxial_options() {
  return " --threads 1 --specimen_width 0.0925 --specimen_height 0.185 --layers 3 --saturations 0,50"
         " --cycles 3 --period_check_cycles 2 --inertial_number 3e-4 --mh_compressive_factor 6";
}

double scalar(hid_t f, const std::string& path) {
  const auto v = h5::read_1d<double>(f, path);
  REQUIRE(v.size() == 1);
  return v[0];
}

double attribute(hid_t f, const std::string& group, const std::string& name) {
  h5::Handle g = h5::open_group(f, group);
  return h5::read_double_attribute(g, name);
}

}  // namespace

TEST_CASE("calibrate-biaxial: a tiny sweep holds its servo, area and stress measures, and bonds raise the peak", "[stage]") {
  auto dir = scratch("biaxial");
  const std::string out = (dir / "biaxial.h5").string();
  const std::string log = (dir / "log.txt").string();
  REQUIRE(run(bin("calibrate-biaxial") + tiny_biaxial_options() + " --out " + out, log) == 0);
  REQUIRE(std::filesystem::exists(out));
  CHECK(std::filesystem::exists(dir / "biaxial.xdmf"));
  CHECK(read_stage(out) == "calibrate-biaxial");
  h5::Handle f = h5::open_file(out);
  for (const std::string s : {"/results/S00", "/results/S50"}) {
    INFO(s);
    REQUIRE(h5::exists(f, s + "/peak_q"));
    // The drained servo holds sigma'_3 = 1 MPa within 2 %: on average over the test, and at every
    // sample of its early part (up to 1 % axial strain or the peak, whichever comes first). Later,
    // bonds break in avalanches and an unbonded specimen slips in bursts; each unloads the walls
    // within a few hundred steps, and single samples stray further (measured: the worst 5 % of
    // the samples above 1 % and 3 %, the worst about 10-20 %); the 95th percentile is held to 5 %.
    CHECK(attribute(f, s, "servo_error") < 0.02);
    CHECK(attribute(f, s, "servo_error_early") < 0.02);
    CHECK(attribute(f, s, "servo_error_p95") < 0.05);
    // Wall stress against the Love-Weber average of the contact forces: within 5 % on average, at
    // every early sample and for 95 % of all samples (the two differ by the disks' inertia only).
    CHECK(attribute(f, s, "stress_agreement_drained_mean") < 0.05);
    CHECK(attribute(f, s, "stress_agreement_drained_early") < 0.05);
    CHECK(attribute(f, s, "stress_agreement_drained_p95") < 0.05);
    // Quasi-static loading.
    CHECK(attribute(f, s, "inertial_number") < 1e-3);
    // Constant area in the undrained test within 0.1 % (the lateral walls follow W = A_0/H exactly;
    // what remains is round-off).
    CHECK(attribute(f, s, "area_error") < 1e-3);
    const auto eps = h5::read_1d<double>(f, s + "/eps_1");
    REQUIRE(eps.size() > 100);
    // The strain target; the last sample is the mean over its interval, a few steps short of it.
    CHECK(eps.back() > 0.149);
    CHECK(h5::read_1d<double>(f, s + "/q").size() == eps.size());
    CHECK(h5::read_1d<double>(f, s + "/eps_v").size() == eps.size());
    CHECK(h5::read_1d<double>(f, s + "/cyclic_q").size() == h5::read_1d<double>(f, s + "/cyclic_eps_1").size());
  }
  // Bonds at 50 % raise the drained peak well above the unbonded one (measured about 1.7 times).
  const double p0 = scalar(f, "/results/S00/peak_q"), p50 = scalar(f, "/results/S50/peak_q");
  CHECK(p0 > 1e6);
  CHECK(p50 > 1.3 * p0);
  CHECK(scalar(f, "/results/S50/residual_q") > 0);
  // The bonded specimen completes its three cycles; its loops are near-elastic, so cycles 2 and 3
  // give the same E_d within 1 %, and the two periods of the check agree within 5 %.
  const auto ed = h5::read_1d<double>(f, "/results/S50/E_d");
  const auto lam = h5::read_1d<double>(f, "/results/S50/damping_ratio");
  REQUIRE(ed.size() == 3);
  REQUIRE(lam.size() == 3);
  CHECK(h5::read_1d<double>(f, "/results/S50/excess_pore_pressure").size() == 3);
  CHECK(ed[1] > 1e8);
  CHECK(ed[2] == Approx(ed[1]).epsilon(0.01));
  CHECK(lam[1] > 0);
  CHECK(lam[1] < 0.05);
  CHECK(attribute(f, "/results/S50", "period_check_difference") < 0.05);
  CHECK(attribute(f, "/results/S50", "stress_agreement_cyclic_mean") < 0.05);
  // Tables, scripts and (with gnuplot) figures beside the output.
  const auto figs = dir / "biaxial-figures";
  CHECK(std::filesystem::exists(figs / "summary.csv"));
  CHECK(std::filesystem::exists(figs / "drained.csv"));
  CHECK(std::filesystem::exists(figs / "q_eps1.gp"));
  CHECK(std::filesystem::exists(figs / "Ed_damping.gp"));
  if (figures::gnuplot_available()) {
    CHECK(std::filesystem::exists(figs / "q_eps1.png"));
    CHECK(std::filesystem::exists(figs / "loops.png"));
    CHECK(std::filesystem::exists(figs / "Ed_damping.png"));
  }
  f.reset();

  // Bad input exits 2 and writes nothing: an unknown saturation list, a value outside [0, 100],
  // a negative confining stress, an input of the wrong stage (this run's output).
  const std::string bad = (dir / "bad.h5").string();
  CHECK(run(bin("calibrate-biaxial") + tiny_biaxial_options() + " --saturations abc --out " + bad, log) == 2);
  CHECK(run(bin("calibrate-biaxial") + tiny_biaxial_options() + " --saturations 0,120 --out " + bad, log) == 2);
  CHECK(run(bin("calibrate-biaxial") + tiny_biaxial_options() + " --confining_stress -1e6 --out " + bad, log) == 2);
  CHECK(run(bin("calibrate-biaxial") + tiny_biaxial_options() + " --in " + out + " --out " + bad, log) == 2);
  CHECK_FALSE(std::filesystem::exists(bad));
  CHECK_FALSE(std::filesystem::exists(dir / "bad-figures"));
  std::filesystem::remove_all(dir);
}

TEST_CASE("calibrate-biaxial: a specimen cut from a deposit state, and --help lists units", "[stage]") {
  auto dir = scratch("biaxial-in");
  const std::string dep = (dir / "deposit.h5").string(), out = (dir / "biaxial.h5").string();
  const std::string log = (dir / "log.txt").string();
  REQUIRE(run(bin("deposit") + tiny_deposit_options() + " --out " + dep, log) == 0);
  // The tiny deposit (0.1 x 0.06 m, about 100 disks) is smaller than the window asked for: the
  // specimen is the whole deposit. A short run: 25 % only, 2 % strain, three cycles, no check.
  REQUIRE(run(bin("calibrate-biaxial") + " --threads 1 --in " + dep +
                  " --specimen_width 0.2 --specimen_height 0.2 --saturations 25 --strain_target 0.02 --cycles 3"
                  " --period_check_cycles 0 --mh_compressive_factor 6 --no-figures --out " + out,
              log) == 0);
  DemSystem sys;
  StateFile f = read_state(out, sys, {"calibrate-biaxial"});
  REQUIRE(f.provenance.size() == 2);
  CHECK(f.provenance[0].tool == "deposit");
  CHECK(f.provenance[1].tool == "calibrate-biaxial");
  CHECK(sys.particles.size() > 50);
  CHECK(sys.particles.size() < 200);
  REQUIRE(sys.walls.size() == 4);
  for (const auto& w : sys.walls) CHECK(w.frictionless);
  CHECK_FALSE(std::filesystem::exists(dir / "biaxial-figures"));
  {
    h5::Handle h = h5::open_file(out);
    CHECK(h5::read_1d<double>(h, "/results/S25/E_d").size() == 3);
  }
  REQUIRE(run(bin("calibrate-biaxial") + " --help", log) == 0);
  std::ifstream in(log);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  CHECK(text.find("--saturations") != std::string::npos);
  CHECK(text.find("[Pa]") != std::string::npos);
  CHECK(text.find("mh_compressive_factor") != std::string::npos);
  std::filesystem::remove_all(dir);
}
