#pragma once
// Two failure kinds map to the tools' exit codes (docs/architecture.md): InputError -> 2 (bad options,
// files, stage order, a step above critical), RunError -> 1 (NaN, speed above max_speed, no
// equilibrium). Messages are one line naming the cause and the fix.
#include <stdexcept>
#include <string>

namespace mhslide {

struct InputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct RunError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace mhslide
