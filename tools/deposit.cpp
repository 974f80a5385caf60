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
    ps.real("box_width", p.box_width, "m", "Inner width of the box", 1e-3, 1e3);
    ps.real("box_height", p.box_height, "m", "Height of the box's side walls", 1e-3, 1e3);
    ps.real("deposit_height", p.deposit_height, "m", "Thickness of the deposit aimed at (sum of the layers)", 1e-3, 1e3);
    ps.real("d_min", p.psd.d_min, "m", "Smallest disk diameter", 1e-6, 10);
    ps.real("d50", p.psd.d50, "m", "Median diameter by area (50 % passing)", 1e-6, 10);
    ps.real("d_max", p.psd.d_max, "m", "Largest disk diameter", 1e-6, 10);
    ps.integer("size_classes", p.psd.classes, "-", "Number of size classes between d_min and d_max", 1, 1000);
    ps.real("density", p.density, "kg/m^3", "Grain density (Table 1)", 1, 1e5);
    ps.real("target_void_ratio", p.target_void_ratio, "-", "Target planar void ratio e_t (Table 1: 0.27)", 0.05, 2.0);
    ps.integer("layers", p.layers, "-", "Number of UCM layers n_L", 1, 1000);
    ps.real("undercompaction_ratio", p.undercompaction_ratio, "-", "U_1: bottom layer pressed to e_t (1 + U_1)", 0.0, 1.0);
    ps.real("gravity", p.gravity, "m/s^2", "Gravity during deposition (at most 100 g = 981 m/s^2)", 0.0, 100 * kStandardGravity);
    ps.integer("seed", p.seed, "-", "Random seed of the disk generation", 0);
    ps.real("local_damping", p.local_damping, "-", "Non-viscous local damping during deposition", 0.0, 0.99);
    ps.real("compaction_friction", p.compaction_friction, "-",
            "Friction while layers are generated and pressed (the study's mu is restored for the final relaxation)", 0.0, 10.0);
    ps.real("generation_area_fraction", p.generation_area_fraction, "-", "Solid fraction of a freshly generated layer", 0.05, 0.5);
    ps.real("piston_speed", p.piston_speed, "m/s", "Largest speed of the compaction piston", 1e-6, 100);
    ps.real("piston_max_stress", p.piston_max_stress, "Pa", "The piston stops pressing above this stress", 1, 1e9);
    ps.real("equilibrium_ratio", p.equilibrium_ratio, "-", "Equilibrium: mean unbalanced force / mean contact force below this", 1e-8, 1.0);
    ps.real("layer_equilibrium_ratio", p.layer_equilibrium_ratio, "-", "Ends a layer's compaction: unbalanced-force ratio below this", 1e-8, 1.0);
    ps.real("equilibrium_max_speed", p.equilibrium_max_speed, "m/s", "Equilibrium: largest disk speed below this", 1e-9, 10);
    ps.real("equilibrium_rattler_fraction", p.equilibrium_rattler_fraction, "-",
            "Final equilibrium: at most this fraction of the disks may exceed equilibrium_max_speed (rattlers; counted)", 0, 0.01);
    ps.real("hold_depth_layers", p.hold_depth_layers, "layers",
            "Hold the disks deeper than this many layer thicknesses below the layer being poured fixed while it is "
            "pressed (the final relaxation frees them; 0: integrate every disk throughout)", 0, 1000);
    ps.integer("max_steps_per_layer", p.max_steps_per_layer, "-", "Step budget of one layer's compaction", 1);
    ps.integer("max_final_steps", p.max_final_steps, "-", "Step budget of the final relaxation (exceeded: exit 1)", 1);
    ps.flag("stop_after_checkpoint", stop_after_checkpoint, "Stop after the first checkpoint without writing --out (testing resume)");
    ps.flag("resume", resume, "Continue from <out>.checkpoint.h5 (written after each layer) if it exists, else start over");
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
      {
        auto f = h5::open_file(checkpoint_path);
        auto g = h5::open_group(f, "/checkpoint");
        if (!h5::has_attribute(g, "fingerprint") || h5::read_string_attribute(g, "fingerprint") != fingerprint)
          throw InputError("the checkpoint " + checkpoint_path + " was written with another case or options; delete it to "
                           "start over, or rerun with the same command");
      }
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
    std::fprintf(stderr, "deposit: %zu disks, %ld steps of %.3g s\n", sys.particles.size(), rep.total_steps, sys.dt());
    std::fprintf(stderr, "  layer  bottom[m]  top[m]  e_i(compaction)  e(final)\n");
    for (std::size_t k = 0; k < rep.layer_void_ratio.size(); ++k)
      std::fprintf(stderr, "  %5zu  %9.4f  %6.4f  %15.4f  %8.4f\n", k + 1, rep.layer_bottom[k], rep.layer_top[k],
                   rep.layer_target_void_ratio[k], rep.layer_void_ratio[k]);
    std::fprintf(stderr, "  interior void ratio %.4f (target %.4f), mean overlap %.3f %% of mean radius, vmax %.2e m/s\n",
                 rep.interior_void_ratio, p.target_void_ratio, 100 * rep.mean_overlap_ratio, rep.final_max_speed);
    StateHeader h;
    h.stage = "deposit";
    h.time = sys.time;
    h.gravity = p.gravity;
    h.scale_N = 1.0;
    std::vector<ProvenanceEntry> prov{ctx.provenance("ok")};
    write_state(ctx.out_path, sys, h, prov, [&](hid_t file) { write_deposit_report(file, rep); });
    std::error_code ec;
    std::filesystem::remove(checkpoint_path, ec);
    std::filesystem::remove(xdmf_path_for(checkpoint_path), ec);
  };
  return run_tool(argc, argv, spec, declare, body);
}
