// shake-couple: the coupled time loop (docs/architecture.md). Runs any valid state for --duration
// prototype seconds with base shaking (docs/physics.md section 4), the fluid on or off and each fluid
// force switchable, writing /history, /frames and the final state; checkpoints every
// checkpoint_minutes, and --resume continues from the last checkpoint of the same --out.
#include "scene/shake_couple_stage.hpp"
#include "scene/tool_runner.hpp"

using namespace mhslide;

int main(int argc, char** argv) {
  CoupledRunParams p;
  DemSettings settings;
  ShakeCoupleOptions o;
  ToolSpec spec{"shake-couple",
                "shake-couple: base shaking of the box with the coupled DEM-fluid time loop on any state (fluid on or off, "
                "each force switchable; checkpoints and --resume)",
                {"deposit", "carve-slope", "consolidate", "shake-couple"}, true};
  auto declare = [&](ParameterSet& ps, ToolContext&) { declare_shake_couple_options(ps, p, settings, o); };
  auto body = [&](ToolContext& ctx) { run_shake_couple_stage(ctx, p, settings, o); };
  return run_tool(argc, argv, spec, declare, body);
}
