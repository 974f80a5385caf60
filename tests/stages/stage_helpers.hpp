#pragma once
// Helpers for [stage] tests: run a tool of the build as a new user would, capture its exit code.
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

namespace mhslide::testing {

inline std::string bin(const std::string& tool) { return std::string(MHSLIDE_BIN_DIR) + "/" + tool; }

// Runs a shell command (stdout and stderr to log) and returns its exit status.
inline int run(const std::string& cmd, const std::string& log = "/dev/null") {
  int rc = std::system((cmd + " >" + log + " 2>&1").c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

// A fresh scratch folder for one test.
inline std::filesystem::path scratch(const std::string& name) {
  auto d = std::filesystem::temp_directory_path() / ("mhslide-test-" + name + "-" + std::to_string(::getpid()));
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

// A tiny deposit case (about 100 disks) that runs in a few seconds.
inline std::string tiny_deposit_options() {
  return " --box_width 0.1 --box_height 0.08 --deposit_height 0.06 --layers 3 --gravity 98.1 --threads 1"
         " --seed 7";
}

}  // namespace mhslide::testing
