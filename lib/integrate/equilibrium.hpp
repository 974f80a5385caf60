#pragma once
// Relaxation to static equilibrium (docs/physics.md section 7): mean unbalanced force over mean contact
// force below a ratio and no disk faster than a speed (but a counted share of rattlers). Used by every quasi-static stage.
#include <functional>
#include <string>

#include "integrate/dem_system.hpp"

namespace mhslide {

struct EquilibriumCriterion {
  double ratio = 1e-4;       // mean unbalanced / mean contact force
  double max_speed = 1e-4;   // m/s (0: not checked)
  // At most this share of the disks may exceed max_speed (rattlers: loose surface disks that keep
  // bouncing while the packing is at rest; counted and logged). floor(share x N) = 0 below 1e4 disks.
  double rattler_fraction = 1e-4;
  long max_steps = 2000000;  // budget; exceeded -> RunError (exit 1)
  long check_interval = 500; // steps between checks
};

// Advances until the criterion holds; on_check(measures) runs at every check (histories,
// progress). Throws RunError naming the criterion and the values reached if the budget runs out.
// steps_done: steps of this relaxation already taken (a resumed run; they count against the budget);
// on_continue(steps so far), if set, runs after every check that did not end the relaxation (the
// system is then where a resumed relaxation would start: checkpoints).
StepMeasures relax_to_equilibrium(DemSystem& sys, const EquilibriumCriterion& c, const std::string& label,
                                  const std::function<void(const StepMeasures&)>& on_check = {}, long steps_done = 0,
                                  const std::function<void(long)>& on_continue = {});

}  // namespace mhslide
