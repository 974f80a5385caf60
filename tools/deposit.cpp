// deposit: step 1 of the study (docs/physics.md section 7), multilayer under-compaction of a
// polydisperse disk assembly in a box, to rest under gravity. Writes a state of stage `deposit`.
#include <cstdio>
#include <filesystem>

#include "core/constants.hpp"
#include "core/error.hpp"
#include "core/progress.hpp"
#include "io/hdf5.hpp"
#include "io/state_file.hpp"
#include "params/common_params.hpp"
#include "scene/deposit.hpp"
#include "scene/deposit_output.hpp"
#include "scene/stage_options.hpp"
#include "scene/tool_runner.hpp"

using namespace mhslide;

namespace {
struct StopAfterCheckpoint {};
}  // namespace

int main(int argc, char** argv) {
  DepositParams p;
  DemSettings settings;
  bool resume = false, stop_after_checkpoint = false;
  UnbondedJiangParams& law = settings.jiang;
  ToolSpec spec{"deposit", "deposit: multilayer under-compaction (UCM) of a polydisperse disk assembly in a box", {}, false};
  auto declare = [&](ParameterSet& ps, ToolContext&) {
    declare_deposit_options(ps, p);
    declare_run_control(ps, resume, stop_after_checkpoint,
                        "Continue from <out>.checkpoint.h5 (written after each layer) if it exists, else start over");
    declare_contact_law(ps, law);
    declare_integration(ps, settings);
  };
  auto body = [&](ToolContext& ctx) {
    validate(p);
    DemSystem sys;
    settings.threads = static_cast<int>(ctx.threads);
    sys.settings = settings;
    // A checkpoint after every layer (the last too, before the final relaxation): a paper-scale deposit takes hours.
    const std::string checkpoint_path = checkpoint_path_for(ctx.out_path);
    const std::string fingerprint = checkpoint_fingerprint(ctx);
    DepositCheckpoint resumed;
    const bool resuming = resume && std::filesystem::exists(checkpoint_path);
    if (resume && !resuming) log_info("deposit: no checkpoint at " + checkpoint_path + "; starting from the first layer");
    if (resuming) {
      StateFile cf = read_state(checkpoint_path, sys, {"deposit-checkpoint"});
      check_deposit_fingerprint(checkpoint_path, fingerprint);
      resumed = read_deposit_checkpoint(checkpoint_path);
      sys.initialize();
    }
    auto on_layer = [&](const DepositCheckpoint& c) {
      StateHeader h{"deposit-checkpoint", sys.time, p.gravity, 1.0};
      write_state(checkpoint_path, sys, h, {ctx.provenance("checkpoint")}, [&](hid_t file) {
        write_deposit_checkpoint(file, c);
        h5::write_attribute(h5::open_group(file, "/checkpoint"), "fingerprint", fingerprint);
      });
      log_info("deposit: checkpoint after layer " + std::to_string(c.layers_done) + " (" + checkpoint_path + ")");
      if (stop_after_checkpoint) throw StopAfterCheckpoint{};
    };
    DepositReport rep;
    try {
      rep = run_deposit(sys, p, on_layer, resuming ? &resumed : nullptr);
    } catch (const StopAfterCheckpoint&) {
      log_info("deposit: stopped after the checkpoint as asked (stop_after_checkpoint); rerun with --resume");
      return;
    }
    print_deposit_report(rep, sys.particles.size(), sys.dt(), p.target_void_ratio);
    StateHeader h;
    h.stage = "deposit";
    h.time = sys.time;
    h.gravity = p.gravity;
    h.scale_N = 1.0;
    std::vector<ProvenanceEntry> prov{ctx.provenance("ok")};
    write_state(ctx.out_path, sys, h, prov, [&](hid_t file) { write_deposit_report(file, rep); });
    remove_checkpoint_files(checkpoint_path);
  };
  return run_tool(argc, argv, spec, declare, body);
}
