// deposit: step 1 of the study (PHYSICS.md section 7), multilayer under-compaction of a
// polydisperse disk assembly in a box, to rest under gravity. Writes a state of stage `deposit`.
#include <cstdio>

#include "core/constants.hpp"
#include "io/state_file.hpp"
#include "params/common_params.hpp"
#include "scene/deposit.hpp"
#include "scene/deposit_output.hpp"
#include "scene/tool_runner.hpp"

using namespace mhslide;

int main(int argc, char** argv) {
  DepositParams p;
  DemSettings settings;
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
    ps.integer("max_steps_per_layer", p.max_steps_per_layer, "-", "Step budget of one layer's compaction", 1);
    ps.integer("max_final_steps", p.max_final_steps, "-", "Step budget of the final relaxation (exceeded: exit 1)", 1);
    declare_contact_law(ps, law);
    declare_integration(ps, settings);
  };
  auto body = [&](ToolContext& ctx) {
    validate(p);
    DemSystem sys;
    settings.threads = static_cast<int>(ctx.threads);
    sys.settings = settings;
    DepositReport rep = run_deposit(sys, p);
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
  };
  return run_tool(argc, argv, spec, declare, body);
}
