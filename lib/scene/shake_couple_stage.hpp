#pragma once
// The shaking stage as the shake-couple tool runs it (docs/architecture.md, "The stages"): its
// options, and the stage itself: read the state (or resume the checkpoint), set up the fluid and
// the coupling, run the coupled loop (scene/coupled_run.hpp), report and write the result.
#include <string>

#include "params/parameter_set.hpp"
#include "scene/coupled_run.hpp"
#include "scene/tool_runner.hpp"

namespace mhslide {

// The options parsed as text or read before the parameters exist (choices, lists, the sea level).
struct ShakeCoupleOptions {
  std::string fluid_switch = "on", drag_law = "ergun-wen-yu", mapping = "sphere-to-disk", fluid_model = "A";
  std::string frames = "5,12,15,50,500,2000";
  std::string shaking_switch = "on", fluid_regime = "auto", drained_interaction = "darcy";
  std::string boundary_kind[4] = {"static", "static", "static", "static"};
  double sea_level = -1.0;  // m; -1: from the input's /slope, else the fluid domain's top
  bool resume = false;
};

// Every shake-couple key: the input, the fluid, the coupling, monitoring, output and checkpoints,
// the contact law and the shaking dashpots.
void declare_shake_couple_options(ParameterSet& ps, CoupledRunParams& p, DemSettings& settings, ShakeCoupleOptions& o);
// The stage: everything between the parsed options and the written --out (or the checkpoint).
void run_shake_couple_stage(ToolContext& ctx, CoupledRunParams& p, DemSettings& settings, ShakeCoupleOptions& o);

}  // namespace mhslide
