// consolidate: steps 3-4 of the study (docs/physics.md section 7). On a carve-slope state: contact
// bonds on every touching pair, gravity ramp (500 g), relaxation. On a consolidate state: MH
// bonds replace the bonds of zone 1 at mh_saturation, gravity ramp (1000 g), relaxation.
// Checkpoints every checkpoint_minutes; --resume continues from the last one of the same --out.
#include <cstdio>
#include <filesystem>

#include "core/error.hpp"
#include "core/progress.hpp"
#include "io/hdf5.hpp"
#include "io/state_file.hpp"
#include "params/common_params.hpp"
#include "scene/consolidate.hpp"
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
    ps.real("gravity", p.target_gravity, "m/s^2", "Target gravity of the ramp (500 g = 4905, 1000 g = 9810)", 0, 2e4);
    ps.real("ramp_time", p.ramp_time, "s", "Duration of the linear gravity ramp (model time)", 1e-6, 100);
    ps.real("local_damping", p.local_damping, "-", "Local damping during the ramp and relaxation", 0, 0.99);
    ps.flag("static_buoyancy", p.static_buoyancy, "Upward force V rho_h(y) g on submerged disks (docs/physics.md 7 step 3)");
    ps.real("fluid_density", p.fluid_density, "kg/m^3", "Sea-water density at the surface (Table 1)", 1, 1e4);
    ps.real("bulk_modulus", p.bulk_modulus, "Pa", "Bulk modulus of the sea water", 1e5, 1e12);
    ps.real("surface_pressure", p.surface_pressure, "Pa", "Pressure at the sea surface", 0, 1e8);
    ps.real("scale_N", p.scale_N, "-", "Centrifuge factor: prototype depth = scale_N x model depth", 1, 1e5);
    ps.real("contact_bond_normal_strength", p.contact_bond.normal_strength, "N/m",
            "Contact-bond tensile strength (seed: 1 kN/m; scale with d50 in coarse cases)", 0, 1e12);
    ps.real("contact_bond_shear_strength", p.contact_bond.shear_strength, "N/m", "Contact-bond shear strength", 0, 1e12);
    ps.real("surface_contact_bond_strength", p.surface_contact_bond_strength, "N/m",
            "Contact-bond strength (normal and shear) in the surface layer above the MH zone (-1: as the others)", -1, 1e12);
    ps.real("mh_saturation", saturation_percent, "%", "MH saturation S_MH of zone 1 (MH bonds only)", 0, 100);
    declare_mh_bond(ps, p.mh, rate_mode);
    ps.real("seabed_temperature", p.mh.temperature.seabed_temperature, "K", "T_0 in Eq 10 (4 degC)", 200, 400);
    ps.real("geothermal_gradient", p.mh.temperature.gradient, "K/m", "d_t in Eq 10 (36 degC/km), prototype depth", 0, 1);
    ps.real("equilibrium_ratio", p.equilibrium.ratio, "-", "Equilibrium: mean unbalanced / mean contact force below this", 1e-9, 1);
    ps.real("equilibrium_max_speed", p.equilibrium.max_speed, "m/s", "Equilibrium: largest disk speed below this", 1e-9, 10);
    ps.real("equilibrium_rattler_fraction", p.equilibrium.rattler_fraction, "-",
            "Equilibrium: at most this fraction of the disks may exceed equilibrium_max_speed (rattlers; counted)", 0, 0.01);
    ps.integer("max_steps", p.equilibrium.max_steps, "-", "Step budget of the relaxation (exceeded: exit 1)", 1);
    ps.integer("history_interval", p.history_interval, "steps", "Steps between rows of /history", 1);
    ps.real("face_angle_tolerance", p.face_angle_tolerance, "deg",
            "After the MH stage, warn when the face is further than this from the carve's slope_angle", 0, 90);
    ps.real("checkpoint_minutes", p.checkpoint_minutes, "min (wall)", "Wall time between checkpoints (<out>.checkpoint.h5; 0: none)", 0, 1e6);
    ps.flag("resume", resume, "Continue from <out>.checkpoint.h5 if it exists (same command), else start from --in");
    ps.integer("checkpoint_every_steps", p.checkpoint_every_steps, "steps",
               "Also checkpoint whenever the step count passes a multiple of this (testing; 0: off)", 0, 1L << 40);
    ps.flag("stop_after_checkpoint", stop_after_checkpoint, "Stop after the first checkpoint without writing --out (testing resume)");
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
    const std::string fingerprint = std::to_string(sys.particles.size()) + "|" + std::to_string(in.header.time) + "|" +
                                    (in.provenance.empty() ? std::string() : in.provenance.back().finished) + "|" +
                                    checkpoint_fingerprint(ctx);
    p.install_mh = in.header.stage == "consolidate";
    p.mh.saturation = saturation_percent / 100.0;
    p.mh.strength.rate_mode = rate_mode == "literal" ? MhRateMode::literal : MhRateMode::clamped;
    SlopeGeometry g;
    ConsolidateCheckpoint restored;
    if (resuming) {
      sys = DemSystem{};
      sys.settings = settings;
      StateFile cf = read_state(checkpoint_path, sys, {"consolidate-checkpoint"});
      restored = read_consolidate_checkpoint(checkpoint_path);  // refuses a file without a complete /checkpoint
      check_checkpoint_stamp(h5::open_group(h5::open_file(checkpoint_path), "/checkpoint"), checkpoint_path, fingerprint,
                             static_cast<uint64_t>(ctx.threads));
      g = read_slope(checkpoint_path);
      // The time step of the run so far (a fresh run sets it before the bonds stiffen the assembly).
      if (cf.dt > 0) sys.settings.time_step = cf.dt;
      log_info("consolidate: resuming from " + checkpoint_path);
    } else {
      g = read_slope(ctx.in_path);
      sys.time = 0.0;
    }
    sys.initialize();
    auto on_checkpoint = [&](const ConsolidateCheckpoint& c) {
      StateHeader h{"consolidate-checkpoint", sys.time, norm(sys.gravity), p.scale_N};
      auto prov = in.provenance;
      prov.push_back(ctx.provenance("checkpoint"));
      write_state(checkpoint_path, sys, h, prov, [&](hid_t f) {
        write_slope(f, g);
        write_consolidate_checkpoint(f, c);
        auto cg = h5::open_group(f, "/checkpoint");
        stamp_checkpoint(cg, fingerprint, static_cast<uint64_t>(ctx.threads));
      });
      log_info(std::string("consolidate: checkpoint in the ") + (c.phase == ConsolidateCheckpoint::ramp ? "ramp" : "relaxation") +
               " after " + std::to_string(c.steps_done) + " steps (" + checkpoint_path + ")");
      if (stop_after_checkpoint) throw StopAfterCheckpoint{};
    };
    ConsolidateReport rep;
    try {
      rep = run_consolidate(sys, g, p, on_checkpoint, resuming ? &restored : nullptr);
    } catch (const StopAfterCheckpoint&) {
      log_info("consolidate: stopped after the checkpoint as asked (stop_after_checkpoint); rerun with --resume");
      return;
    }
    if (const double overlap = sys.max_overlap_ratio(); overlap > 0.1) {
      char line[200];
      std::snprintf(line, sizeof line, "largest overlap %.3g of the smaller radius (above 0.1) at %.4g m/s^2: the contacts are "
                    "too soft for this gravity; raise normal_stiffness", overlap, p.target_gravity);
      log_warning(line);
    }
    std::fprintf(stderr,
                 "consolidate: gravity %.4g m/s^2 reached in %ld steps; crest settlement %.4g m, mean %.4g m\n"
                 "  %s\n"
                 "  bonds after: contact %zu (ground) + %zu (zone 1), MH %zu (zone 1); broken during the stage: %zu "
                 "contact, %zu MH\n",
                 p.target_gravity, rep.steps, rep.crest_settlement, rep.mean_settlement, face_report_line(rep).c_str(),
                 rep.after.contact_bonds[0], rep.after.contact_bonds[1], rep.after.mh_bonds[1], rep.breaks_contact,
                 rep.breaks_mh);
    if (p.install_mh) {
      const double installed = static_cast<double>(rep.installed.installed + rep.installed.replaced);
      std::fprintf(stderr, "  MH bonds surviving at S_MH = %.0f %%: %zu of %.0f (%.2f %%)\n", saturation_percent,
                   rep.after.mh_bonds[1], installed, installed > 0 ? 100.0 * rep.after.mh_bonds[1] / installed : 0.0);
    }
    StateHeader h{"consolidate", sys.time, p.target_gravity, p.scale_N};
    auto prov = in.provenance;
    prov.push_back(ctx.provenance("ok"));
    write_state(ctx.out_path, sys, h, prov, [&](hid_t f) {
      write_slope(f, g);
      write_consolidate_report(f, rep);
    });
    std::error_code ec;
    std::filesystem::remove(checkpoint_path, ec);
    std::filesystem::remove(xdmf_path_for(checkpoint_path), ec);
  };
  return run_tool(argc, argv, spec, declare, body);
}
