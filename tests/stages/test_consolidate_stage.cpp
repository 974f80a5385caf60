// consolidate checkpoints and --resume on the shared tiny slope (the 1000 g stage with MH bonds):
// interrupted mid-ramp and mid-relaxation, resumed, it ends bit for bit as an uninterrupted run on
// one thread; a truncated checkpoint is refused with exit 2.
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "io/hdf5.hpp"
#include "stage_helpers.hpp"
#include "tiny_slope.hpp"

using namespace mhslide;
using namespace mhslide::testing;
namespace fs = std::filesystem;

namespace {
std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}
// The tiny 1000 g stage: 12,465 ramp steps and 3,000 of relaxation; a checkpoint whenever the step
// count passes a multiple of 4,500 falls at 4,500 and 9,000 (ramp) and 13,965 (relaxation).
std::string consolidate_options(const fs::path& dir, const std::string& out) {
  return bin("consolidate") + " --config " + (dir / "case.toml").string() + " --in " + (dir / "consolidate-500g.h5").string() +
         " --out " + out + " --threads 1 --checkpoint_every_steps 4500";
}
std::string checkpoint_phase(const std::string& path) {
  auto f = h5::open_file(path);
  return h5::read_string_attribute(h5::open_group(f, "/checkpoint"), "phase");
}
}  // namespace

TEST_CASE("consolidate --resume continues a checkpoint (ramp or relaxation) bit for bit; a truncated one is refused", "[stage]") {
  const auto dir = tiny_slope_dir();
  const auto work = scratch("consolidate-resume");
  const std::string whole = (work / "whole.h5").string(), parts = (work / "parts.h5").string();
  const std::string ckpt = (work / "parts.checkpoint.h5").string();
  REQUIRE(run(consolidate_options(dir, whole), (work / "log.whole").string()) == 0);
  CHECK(slurp((work / "log.whole").string()).find("checkpoint in the relaxation") != std::string::npos);
  CHECK_FALSE(fs::exists(work / "whole.checkpoint.h5"));  // removed once --out is written

  // Interrupted after its first checkpoint (in the ramp), then resumed and interrupted again at
  // each later checkpoint until one in the relaxation, then resumed to the end.
  REQUIRE(run(consolidate_options(dir, parts) + " --stop_after_checkpoint", (work / "log.1").string()) == 0);
  REQUIRE(fs::exists(ckpt));
  CHECK_FALSE(fs::exists(parts));
  CHECK(checkpoint_phase(ckpt) == "ramp");
  bool relax_seen = false;
  for (int k = 2; k < 10 && !relax_seen; ++k) {
    const std::string log = (work / ("log." + std::to_string(k))).string();
    REQUIRE(run(consolidate_options(dir, parts) + " --resume --stop_after_checkpoint", log) == 0);
    CHECK(slurp(log).find("resuming from") != std::string::npos);
    REQUIRE(fs::exists(ckpt));
    REQUIRE_FALSE(fs::exists(parts));
    relax_seen = checkpoint_phase(ckpt) == "relax";
  }
  REQUIRE(relax_seen);
  REQUIRE(run(consolidate_options(dir, parts) + " --resume", (work / "log.end").string()) == 0);
  CHECK(slurp((work / "log.end").string()).find("resuming the relaxation") != std::string::npos);
  REQUIRE(fs::exists(parts));
  CHECK_FALSE(fs::exists(ckpt));
  {
    auto a = h5::open_file(whole), b = h5::open_file(parts);
    for (const char* d : {"/particles/position", "/particles/velocity"}) {
      const auto va = h5::read_2d<double>(a, d).data, vb = h5::read_2d<double>(b, d).data;
      REQUIRE(va.size() == vb.size());
      CHECK(va == vb);  // bit for bit
    }
    CHECK(h5::read_1d<double>(a, "/particles/omega") == h5::read_1d<double>(b, "/particles/omega"));
    CHECK(h5::read_1d<uint64_t>(a, "/particles/id") == h5::read_1d<uint64_t>(b, "/particles/id"));
    // Bonds: every bond (broken ones too) and the bonded contacts' forces.
    for (const char* d : {"/state/bonds/normal_force", "/state/bonds/shear_force", "/state/bonds/moment",
                          "/contacts/bond_normal_force", "/contacts/shear_force"})
      CHECK(h5::read_1d<double>(a, d) == h5::read_1d<double>(b, d));
    CHECK(h5::read_1d<int32_t>(a, "/state/bonds/kind") == h5::read_1d<int32_t>(b, "/state/bonds/kind"));
    for (const char* d : {"/history/time", "/history/gravity", "/history/unbalanced_ratio", "/history/bonds_broken"})
      CHECK(h5::read_1d<double>(a, d) == h5::read_1d<double>(b, d));
    auto ra = h5::open_group(a, "/results/consolidate"), rb = h5::open_group(b, "/results/consolidate");
    for (const char* k : {"crest_settlement", "mean_settlement", "face_angle", "mean_q_max"})
      CHECK(h5::read_double_attribute(ra, k) == h5::read_double_attribute(rb, k));
    for (const char* k : {"bonds_installed", "bonds_replaced", "mh_bonds_zone1", "mh_bonds_zone1_installed", "breaks_mh_bond"})
      CHECK(h5::read_uint_attribute(ra, k) == h5::read_uint_attribute(rb, k));
    CHECK(h5::read_double_attribute(a, "time") == h5::read_double_attribute(b, "time"));
  }

  // A truncated checkpoint is refused with exit 2, naming the checkpoint; nothing is written.
  const std::string cut = (work / "cut.h5").string(), cut_ckpt = (work / "cut.checkpoint.h5").string();
  REQUIRE(run(consolidate_options(dir, cut) + " --stop_after_checkpoint", (work / "log.cut1").string()) == 0);
  REQUIRE(fs::exists(cut_ckpt));
  fs::resize_file(cut_ckpt, fs::file_size(cut_ckpt) / 2);
  CHECK(run(consolidate_options(dir, cut) + " --resume", (work / "log.cut").string()) == 2);
  CHECK(slurp((work / "log.cut").string()).find("checkpoint") != std::string::npos);
  CHECK_FALSE(fs::exists(cut));
  // A checkpoint of another command (another history interval) is refused too.
  fs::remove(cut_ckpt);
  REQUIRE(run(consolidate_options(dir, cut) + " --stop_after_checkpoint", (work / "log.5").string()) == 0);
  CHECK(run(consolidate_options(dir, cut) + " --resume --history_interval_steps 250", (work / "log.6").string()) == 2);
  CHECK(slurp((work / "log.6").string()).find("other inputs or options") != std::string::npos);
  fs::remove_all(work);
}

TEST_CASE("a stage takes the contact law its input was made with unless given one, and names both values when given another", "[stage]") {
  // Before, a normal_stiffness set for one stage was silently back at 6e8 N/m in the next (issue 16):
  // no state file recorded the law. Every state now carries /parameters/contact_law.
  const auto dir = tiny_slope_dir();
  const auto work = scratch("contact-law-record");
  const std::string cfg = (dir / "case.toml").string();
  const std::string carve = (work / "carve.h5").string(), adopted = (work / "adopted.h5").string(),
                    changed = (work / "changed.h5").string();
  REQUIRE(run(bin("carve-slope") + " --config " + cfg + " --in " + (dir / "deposit.h5").string() + " --out " + carve +
                  " --threads 1 --relax_crossings 0 --normal_stiffness 9e8",
              (work / "log.carve").string()) == 0);
  const auto recorded = [](const std::string& path) {
    auto f = h5::open_file(path);
    return h5::read_double_attribute(h5::open_group(f, "/parameters/contact_law"), "normal_stiffness");
  };
  CHECK(recorded(carve) == 9e8);
  const std::string c500 = bin("consolidate") + " --config " + cfg + " --section consolidate-500g --in " + carve + " --threads 1";
  REQUIRE(run(c500 + " --out " + adopted, (work / "log.adopted").string()) == 0);
  CHECK(slurp((work / "log.adopted").string()).find("normal_stiffness = 9e+08 N/m, as the input was made with") != std::string::npos);
  CHECK(recorded(adopted) == 9e8);
  REQUIRE(run(c500 + " --out " + changed + " --normal_stiffness 6e8", (work / "log.changed").string()) == 0);
  const std::string warned = slurp((work / "log.changed").string());
  INFO(warned);
  CHECK(warned.find("normal_stiffness = 6e+08 N/m here, but the input") != std::string::npos);
  CHECK(warned.find("was made with 9e+08 N/m") != std::string::npos);
  CHECK(recorded(changed) == 6e8);
  // The other material keys are recorded too (the tiny case's defaults).
  auto f = h5::open_file(changed);
  auto law = h5::open_group(f, "/parameters/contact_law");
  CHECK(h5::read_double_attribute(law, "friction") == 0.5);
  CHECK(h5::read_double_attribute(law, "shear_stiffness") == 4e8);
  f = {};
  fs::remove_all(work);
}
