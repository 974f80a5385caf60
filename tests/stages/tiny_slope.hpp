#pragma once
// The shared tiny slope of the [stage] tests: deposit -> carve -> 500 g -> 1000 g with MH bonds,
// built once per build folder (a file lock keeps parallel ctest processes from racing) and reused.
#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <filesystem>
#include <stdexcept>
#include <string>

#include "stage_helpers.hpp"

namespace mhslide::testing {

// Geometry: a 0.40 m box, crest 0.20 m, toe 0.10 m, 45 degrees, MH layer 0.02-0.05 m deep
// (about 1,300 disks of 6-9 mm).
inline std::string tiny_slope_case() {
  return "[deposit]\nbox_width = 0.40\nbox_height = 0.23\ndeposit_height = 0.22\nlayers = 4\ngravity = 98.1\nseed = 3\n"
         "\n[carve-slope]\ncrest_height = 0.20\ntoe_height = 0.10\nslope_angle = 45.0\ncrest_plateau = 0.14\n"
         "mh_top_depth = 0.02\nmh_bottom_depth = 0.05\nmonitor_a_depth = 0.02\nmonitor_b_depth = 0.04\nsea_level = 0.30\n"
         "\n[consolidate-500g]\ngravity = 4905.0\ncontact_bond_normal_strength = 100000.0\n"
         "contact_bond_shear_strength = 100000.0\nramp_time = 0.02\n"
         "\n[consolidate]\ngravity = 9810.0\nmh_saturation = 40.0\nmh_compressive_factor = 6.0\nramp_time = 0.02\n";
}

inline std::filesystem::path tiny_slope_dir() {
  namespace fs = std::filesystem;
  const fs::path dir = fs::path(MHSLIDE_BIN_DIR).parent_path() / "test-fixtures" / "tiny-slope";
  fs::create_directories(dir);
  const std::string lock = (dir / "lock").string();
  int fd = ::open(lock.c_str(), O_CREAT | O_RDWR, 0644);
  if (fd < 0) throw std::runtime_error("cannot open " + lock);
  ::flock(fd, LOCK_EX);
  const fs::path done = dir / "consolidate.h5";
  if (!fs::exists(done)) {
    const std::string cfg = (dir / "case.toml").string();
    { std::ofstream(cfg) << tiny_slope_case(); }
    const std::string d = dir.string(), log = (dir / "log.txt").string();
    const std::string common = " --config " + cfg + " --threads 2";
    bool ok = run(bin("deposit") + common + " --out " + d + "/deposit.h5", log) == 0 &&
              run(bin("carve-slope") + common + " --in " + d + "/deposit.h5 --out " + d + "/carve.h5", log + ".carve") == 0 &&
              run(bin("consolidate") + common + " --section consolidate-500g --in " + d + "/carve.h5 --out " + d +
                      "/consolidate-500g.h5", log + ".500g") == 0 &&
              run(bin("consolidate") + common + " --in " + d + "/consolidate-500g.h5 --out " + d + "/consolidate.h5",
                  log + ".1000g") == 0;
    if (!ok) {
      ::flock(fd, LOCK_UN);
      ::close(fd);
      throw std::runtime_error("the tiny slope chain failed; see " + d + "/log.txt*");
    }
  }
  ::flock(fd, LOCK_UN);
  ::close(fd);
  return dir;
}

}  // namespace mhslide::testing
