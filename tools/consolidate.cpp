// consolidate: steps 3-4 of the study (docs/physics.md section 7). On a carve-slope state: contact
// bonds on every touching pair, gravity ramp (500 g), relaxation. On a consolidate state: MH
// bonds replace the bonds of zone 1 at mh_saturation, gravity ramp (1000 g), relaxation.
// Checkpoints every checkpoint_minutes; --resume continues from the last one of the same --out.
#include <filesystem>

#include "core/progress.hpp"
#include "io/state_file.hpp"
#include "params/common_params.hpp"
#include "scene/consolidate.hpp"
#include "scene/stage_options.hpp"
#include "scene/tool_runner.hpp"

using namespace mhslide;

namespace {
struct StopAfterCheckpoint {};
}  // namespace

int main(int argc, char** argv) {
  ConsolidateParams p;
  DemSettings settings;
  double saturation_percent = 25.0;
  std::string rate_mode = "clamped";
  bool resume = false, stop_after_checkpoint = false;
  ToolSpec spec{"consolidate",
                "consolidate: install bonds (contact bonds on a carve-slope state, MH bonds in zone 1 on a consolidate "
                "state), ramp gravity, relax to equilibrium",
                {"carve-slope", "consolidate"}, true};
  auto declare = [&](ParameterSet& ps, ToolContext&) {
    declare_consolidate_options(ps, p, saturation_percent, rate_mode);
    declare_run_control(ps, resume, stop_after_checkpoint,
                        "Continue from <out>.checkpoint.h5 if it exists (same command), else start from --in");
    declare_contact_law(ps, settings.jiang);
    declare_integration(ps, settings);
  };
  auto body = [&](ToolContext& ctx) {
    DemSystem sys;
    settings.threads = static_cast<int>(ctx.threads);
    sys.settings = settings;
    const std::string checkpoint_path = checkpoint_path_for(ctx.out_path);
    const bool resuming = resume && std::filesystem::exists(checkpoint_path);
    if (resume && !resuming) log_info("consolidate: no checkpoint at " + checkpoint_path + "; starting from --in");
    // The input is checked (format, stage) before the checkpoint, so a wrong --in is named as such.
    StateFile in = read_state(ctx.in_path, sys, {"carve-slope", "consolidate"});
    reconcile_contact_law(in, ctx, settings.jiang);
    sys.settings.jiang = settings.jiang;
    const std::string fingerprint = input_identity(in, sys.particles.size()) + "|" + checkpoint_fingerprint(ctx);
    p.install_mh = in.header.stage == "consolidate";
    p.mh.saturation = saturation_percent / 100.0;
    p.mh.strength.rate_mode = rate_mode == "literal" ? MhRateMode::literal : MhRateMode::clamped;
    SlopeGeometry g;
    ConsolidateCheckpoint restored;
    if (resuming) {
      resume_consolidate(checkpoint_path, fingerprint, ctx.threads, settings, sys, g, restored);
    } else {
      g = read_slope(ctx.in_path);
      sys.time = 0.0;
    }
    sys.initialize();
    auto on_checkpoint = [&](const ConsolidateCheckpoint& c) {
      auto prov = in.provenance;
      prov.push_back(ctx.provenance("checkpoint"));
      write_consolidate_checkpoint_file(checkpoint_path, sys, g, c, p.scale_N, prov, fingerprint, ctx.threads);
      if (stop_after_checkpoint) throw StopAfterCheckpoint{};
    };
    ConsolidateReport rep;
    try {
      rep = run_consolidate(sys, g, p, on_checkpoint, resuming ? &restored : nullptr);
    } catch (const StopAfterCheckpoint&) {
      log_info("consolidate: stopped after the checkpoint as asked (stop_after_checkpoint); rerun with --resume");
      return;
    }
    print_consolidate_report(sys, rep, p, saturation_percent);
    StateHeader h{"consolidate", sys.time, p.target_gravity, p.scale_N};
    auto prov = in.provenance;
    prov.push_back(ctx.provenance("ok"));
    write_state(ctx.out_path, sys, h, prov, [&](hid_t f) {
      write_slope(f, g);
      write_consolidate_report(f, rep);
    });
    remove_checkpoint_files(checkpoint_path);
  };
  return run_tool(argc, argv, spec, declare, body);
}
