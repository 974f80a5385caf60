#include "scene/shake_couple_stage.hpp"

#include <cstdio>
#include <filesystem>
#include <sstream>

#include "core/error.hpp"
#include "core/progress.hpp"
#include "io/hdf5.hpp"
#include "io/state_file.hpp"
#include "params/common_params.hpp"
#include "scene/slope.hpp"

namespace mhslide {

namespace {
std::vector<double> parse_times(const std::string& text) {
  std::vector<double> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (item.find_first_not_of(" \t") == std::string::npos) continue;
    std::size_t used = 0;
    double v = 0;
    try { v = std::stod(item, &used); } catch (...) { used = 0; }
    if (used == 0 || v < 0) throw InputError("frame_times: '" + item + "' is not a non-negative time in prototype seconds");
    out.push_back(v);
  }
  return out;
}

}  // namespace

void declare_shake_couple_options(ParameterSet& ps, CoupledRunParams& p, DemSettings& settings, ShakeCoupleOptions& o) {
  ps.real("duration", p.duration, "s (prototype)", "Time to run; model seconds = duration / scale_N", 0, 1e7);
  ps.choice("shaking", o.shaking_switch, "Base shaking of the box (docs/physics.md 4)", {"on", "off"});
  ps.real("base_frequency", p.shaking.frequency, "Hz (prototype)", "Input frequency (the study: 3 Hz; model x scale_N)", 1e-6, 1e6);
  ps.real("base_amplitude", p.shaking.amplitude, "g (prototype)", "Peak input acceleration (the study: 0.5 g)", 0, 100);
  ps.real("base_ramp_up_cycles", p.shaking.ramp_up_cycles, "cycles", "Linear rise to the peak (the study: 15)", 0, 1e6);
  ps.real("base_hold_cycles", p.shaking.hold_cycles, "cycles", "Cycles at the peak (the study: 20)", 0, 1e6);
  ps.real("base_ramp_down_cycles", p.shaking.ramp_down_cycles, "cycles", "Linear fall to zero (the study: 10)", 0, 1e6);
  ps.real("base_start_time", p.shaking.start_time, "s (prototype)", "Stage time at which the input begins", 0, 1e7);
  ps.text("base_record", p.shaking.record,
          "Acceleration record replacing the sine: CSV of prototype time (s), acceleration (g); baseline-corrected");
  ps.choice("fluid", o.fluid_switch, "Pore fluid on or off (off: static buoyancy stays on)", {"on", "off"});
  ps.flag("drag", p.coupling.drag, "Fluid drag on the disks (and its reaction)");
  ps.choice("drag_law", o.drag_law, "Drag law (docs/physics.md 6)", {"ergun-wen-yu", "di-felice"});
  ps.flag("pressure_gradient", p.coupling.pressure_gradient, "Pressure-gradient force -V grad p (includes buoyancy)");
  ps.flag("magnus", p.coupling.magnus, "Magnus lift, C_M = 0.26 Gamma^0.45 (study Eq 8-9)");
  ps.flag("magnus_low_re", p.coupling.magnus_params.low_re_branch, "Magnus C_M = 2 Gamma below Re = 1");
  ps.choice("force_mapping", o.mapping, "2D/3D force mapping (docs/physics.md 6)", {"sphere-to-disk", "conservative"});
  ps.choice("fluid_model", o.fluid_model, "Locally averaged equations: A (-eps grad p, pressure force on the disks) or B "
            "(-grad p, drag over eps; docs/fluid.md)", {"A", "B"});
  ps.choice("fluid_regime", o.fluid_regime,
            "Fluid momentum form: auto (drained below drained_porosity, dynamic above dynamic_porosity, blended "
            "between), dynamic (full locally averaged equations everywhere), drained (no fluid inertia wherever there "
            "is solid); docs/fluid.md, \"Regimes\"", {"auto", "dynamic", "drained"});
  ps.choice("drained_interaction", o.drained_interaction,
            "Fluid-particle forces in drained cells: darcy (the drag law at the slip times the inertia weight w, so "
            "Darcy's limit where the fluid has no inertia, and Magnus lift times w) or full (the law and Magnus at each "
            "disk's own slip everywhere, before 2026-12-18); docs/fluid.md, \"Regimes\"", {"darcy", "full"});
  ps.real("drained_porosity", p.fluid_params.regime.drained_porosity, "-",
          "3D porosity at and below which a cell is drained (auto; the packed slope is near 0.40)", 0.0, 1.0);
  ps.real("dynamic_porosity", p.fluid_params.regime.dynamic_porosity, "-",
          "3D porosity at and above which a cell keeps the full fluid inertia (auto)", 0.0, 1.0);
  {
    const char* side_names[4] = {"left", "right", "bottom", "top"};
    for (int side = 0; side < 4; ++side) {
      const std::string n = side_names[side];
      ps.choice("fluid_boundary_" + n, o.boundary_kind[side],
                "Fluid boundary on the " + n + " side: static (p' = 0, the hydraulic pressure), excess (p' = fluid_" + n +
                    "_excess_pressure: seepage, heave) or impervious (no flow)",
                {"static", "excess", "impervious"});
      ps.real("fluid_" + n + "_excess_pressure", p.fluid_params.boundary[side].excess_pressure, "Pa",
              "Excess pore pressure imposed on the " + n + " side when fluid_boundary_" + n + " = excess", -1e12, 1e12);
    }
  }
  ps.real("max_excess_pressure", p.fluid_params.max_excess_pressure, "Pa",
          "|p'| above this stops the run with exit 1 (0: twice the weight of a grain column as tall as the fluid domain)",
          0.0, 1e15);
  ps.real("max_fluid_speed", p.fluid_params.max_fluid_speed, "m/s", "A fluid speed above this stops the run with exit 1",
          1e-6, 1e9);
  declare_monitoring(ps, p.monitoring);  // soil_porosity, monitor_row_length, lockin_profile_points
  ps.flag("exact_porosity", p.coupling.exact_porosity, "Porosity from exact disk-cell overlap areas (else the subsample)");
  ps.integer("porosity_subsample", p.coupling.subsample, "-", "n x n points per disk for the subsampled porosity", 1, 64);
  ps.real("fluid_x0", p.fluid_params.x0, "m", "Left edge of the fluid domain (model)", -1e4, 1e4);
  ps.real("fluid_y0", p.fluid_params.y0, "m", "Bottom of the fluid domain (model)", -1e4, 1e4);
  ps.real("fluid_width", p.fluid_params.width, "m", "Width of the fluid domain (the study: 7 m)", 1e-6, 1e4);
  ps.real("fluid_height", p.fluid_params.height, "m", "Height of the fluid domain; its top is the sea surface (3.2 m)", 1e-6, 1e4);
  ps.integer("fluid_nx", p.fluid_params.nx, "-", "Fluid cells across (the study: 269)", 2, 100000);
  ps.integer("fluid_ny", p.fluid_params.ny, "-", "Fluid cells up (the study: 123)", 2, 100000);
  ps.real("fluid_viscosity", p.fluid_params.properties.viscosity, "Pa s", "Dynamic viscosity (Table 1)", 1e-9, 1e6);
  declare_sea_water(ps, p.fluid_params.properties.density, p.fluid_params.bulk_modulus, p.fluid_params.surface_pressure);
  ps.real("porosity_floor", p.fluid_params.porosity_floor, "-", "Floor of the 3D porosity (hits counted)", 0.01, 0.99);
  ps.integer("coupling_interval", p.coupling_interval, "steps", "DEM steps per fluid step (0: from max_fluid_step)", 0, 100000);
  ps.real("max_fluid_step", p.max_fluid_step, "s", "Largest fluid step while shaking (model; 1/(20 f_m))", 1e-12, 1);
  ps.real("max_fluid_step_quiet", p.max_fluid_step_quiet, "s", "Largest fluid step once the input has ended (model)", 1e-12, 1);
  ps.real("fluid_cfl", p.fluid_cfl, "-", "Quiet fluid step <= fluid_cfl x the advective limit", 1e-3, 1);
  ps.flag("static_buoyancy", p.static_buoyancy, "With the fluid off: upward V rho_h(y) g on submerged disks");
  ps.real("sea_level", o.sea_level, "m", "Sea surface above the box base (-1: from the input's /slope, else the fluid top)", -1, 1e4);
  ps.text("frame_times", o.frames, "Frame times, prototype s on the stage clock (comma list; the start and end always)");
  ps.real("history_interval", p.history_interval, "s", "Model time between /history rows", 1e-12, 1e3);
  ps.real("history_interval_shaking", p.history_interval_shaking, "s", "Model time between /history rows while shaking", 1e-12, 1e3);
  ps.flag("energy_ledger", p.energy_ledger, "Book the energy terms (/history/energy_*)");
  ps.real("checkpoint_minutes", p.checkpoint_minutes, "min (wall)", "Wall time between checkpoints (<out>.checkpoint.h5; 0: none)", 0, 1e6);
  ps.flag("resume", o.resume, "Continue from <out>.checkpoint.h5 if it exists (same command), else start from --in");
  ps.integer("checkpoint_every_steps", p.checkpoint_every_steps, "steps", "Also checkpoint every so many DEM steps (testing; 0: off)", 0, 1L << 40);
  ps.flag("stop_after_checkpoint", p.stop_after_checkpoint, "Stop after the first checkpoint without writing --out (testing resume)");
  ps.real("stop_at", p.stop_at, "s (prototype)", "Checkpoint and stop at this stage time without writing --out; --resume continues to --duration "
          "(postprocess reads the checkpoint meanwhile; 0: off)", 0, 1e9);
  declare_contact_law(ps, settings.jiang);
  declare_integration(ps, settings);
  declare_shaking_dashpots(ps, settings.jiang);  // dashpot_form, wave_damping_ratio (docs/physics.md 13.2)
}

void run_shake_couple_stage(ToolContext& ctx, CoupledRunParams& p, DemSettings& settings, ShakeCoupleOptions& o) {
  p.frame_times = parse_times(o.frames);
  p.fluid = o.fluid_switch == "on";
  p.shaking.enabled = o.shaking_switch == "on";
  p.coupling.drag_law = o.drag_law == "di-felice" ? DragLaw::di_felice : DragLaw::ergun_wen_yu;
  p.coupling.mapping = o.mapping == "conservative" ? ForceMapping::conservative : ForceMapping::sphere_to_disk;
  p.fluid_params.model = o.fluid_model == "B" ? FluidModel::B : FluidModel::A;
  p.checkpoint_path = checkpoint_path_for(ctx.out_path);
  p.fluid_params.regime.regime = parse_fluid_regime(o.fluid_regime);
  p.coupling.drained_darcy = o.drained_interaction == "darcy";
  if (!(p.fluid_params.regime.drained_porosity < p.fluid_params.regime.dynamic_porosity))
    throw InputError("drained_porosity must be below dynamic_porosity (the band in which the two forms blend)");
  const char* side_label[4] = {"left", "right", "bottom", "top"};
  for (int side = 0; side < 4; ++side) {
    auto& b = p.fluid_params.boundary[side];
    b.kind = o.boundary_kind[side] == "impervious" ? BoundaryKind::impervious : BoundaryKind::pressure;
    if (o.boundary_kind[side] == "static") {
      if (b.excess_pressure != 0.0)
        throw InputError(std::string("fluid_") + side_label[side] + "_excess_pressure is set on a static side: set fluid_boundary_" +
                         side_label[side] + " = excess to impose it");
      b.excess_pressure = 0.0;
    }
  }
  const bool resuming = o.resume && std::filesystem::exists(p.checkpoint_path);
  if (o.resume && !resuming) log_info("shake-couple: no checkpoint at " + p.checkpoint_path + "; starting from --in");
  DemSystem sys;
  settings.threads = static_cast<int>(ctx.threads);
  sys.settings = settings;
  // The input is checked (format, stage) before the checkpoint, so a wrong --in is named as such.
  StateFile in = read_state(ctx.in_path, sys, {"deposit", "carve-slope", "consolidate", "shake-couple"});
  reconcile_contact_law(in, ctx, settings.jiang);
  sys.settings.jiang = settings.jiang;
  p.fingerprint = input_identity(in, sys.particles.size()) + "|" + checkpoint_fingerprint(ctx);
  std::string source = ctx.in_path;
  if (resuming) {
    sys = DemSystem{};
    sys.settings = settings;
    in = read_state(p.checkpoint_path, sys, {"shake-couple"});
    source = p.checkpoint_path;
    log_info("shake-couple: resuming from " + p.checkpoint_path);
  }
  if (in.header.stage != "shake-couple") sys.time = 0.0;
  p.scale_N = in.header.scale_N;
  set_wave_damping_frequency(sys, p.shaking.frequency * p.scale_N);  // w_0 of wave_damping_ratio
  bool have_slope = false;
  SlopeGeometry slope;
  {
    auto f = h5::open_file(source);
    have_slope = h5::exists(f, "/slope/profile");
  }
  if (have_slope) slope = read_slope(source);
  p.sea_level = o.sea_level >= 0 ? o.sea_level : (have_slope ? slope.params.sea_level : p.fluid_params.y0 + p.fluid_params.height);
  sys.energy.enabled = p.energy_ledger;  // before initialize(): the first kick books the dashpot part
  sys.initialize();
  Fluid fluid;
  Coupling coupling;
  coupling.params = p.coupling;
  if (p.fluid) {
    p.fluid_params.threads = ctx.threads;
    fluid.initialize(p.fluid_params, norm(sys.gravity));
    if (!resuming && in.header.stage == "shake-couple" && read_fluid_state(ctx.in_path, fluid))
      log_info("shake-couple: the fluid continues from the input's /fluid");
  }
  CoupledRunReport restored;
  if (resuming) read_checkpoint(p.checkpoint_path, restored, sys, p.fluid ? &fluid : nullptr, p.fingerprint);
  const double face_start = have_slope ? measure_face_angle(sys.particles, slope) : 0.0;
  p.face_angle_before = face_start;
  auto provenance = in.provenance;
  if (resuming && !provenance.empty() && provenance.back().status == "checkpoint") provenance.pop_back();
  auto checkpoint = [&](const CoupledRunReport& r) {
    StateHeader h{"shake-couple", sys.time, norm(sys.gravity), p.scale_N};
    auto prov = provenance;
    prov.push_back(ctx.provenance("checkpoint"));
    write_state(p.checkpoint_path, sys, h, prov, [&](hid_t f) {
      if (have_slope) write_slope(f, slope);
      write_coupled_output(f, r, p.fluid ? &fluid : nullptr);
      write_checkpoint_extras(f, r, sys, p.fluid ? &fluid : nullptr, p.fingerprint);
    });
    char line[200];
    std::snprintf(line, sizeof line, "shake-couple: checkpoint at prototype t = %.5g s (%s)", sys.time * p.scale_N,
                  p.checkpoint_path.c_str());
    log_info(line);
  };
  CoupledRunReport rep;
  try {
    rep = run_coupled(sys, p.fluid ? &fluid : nullptr, p.fluid ? &coupling : nullptr, p, resuming ? &restored : nullptr,
                      checkpoint);
  } catch (const StopRequested&) {
    log_info("shake-couple: stopped after the checkpoint as asked (stop_at or stop_after_checkpoint): " + p.checkpoint_path +
             " holds the run so far (postprocess reads it); rerun with --resume to continue");
    return;
  }
  const double face_before = rep.loop.face_angle_before;
  const double face_after = have_slope ? measure_face_angle(sys.particles, slope) : 0.0;
  std::fprintf(stderr, "shake-couple: %ld DEM steps, %ld fluid steps (last n_c = %ld); wall time %.1f s, of which fluid %.1f s (%.1f %%)\n",
               rep.steps, rep.fluid_steps, rep.coupling_interval, rep.total_seconds, rep.fluid_seconds,
               rep.total_seconds > 0 ? 100 * rep.fluid_seconds / rep.total_seconds : 0.0);
  if (p.fluid)
    std::fprintf(stderr, "  porosity %.3f..%.3f, floor hits %llu, largest mass residual %.2e\n", coupling.report.min_porosity,
                 coupling.report.max_porosity, (unsigned long long)fluid.state.porosity_floor_hits, rep.loop.mass_residual_max);
  if (p.energy_ledger)
    std::fprintf(stderr, "  energy ledger: largest |residual| %.3g %% of the largest term\n", 100 * rep.energy_residual_max_relative);
  if (have_slope)
    std::fprintf(stderr, "  face angle %.1f deg before, %.1f deg after; MH bonds intact %.1f %%; %llu disks removed\n", face_before,
                 face_after, 100 * (rep.history.find("mh_bonds_intact_fraction") && !rep.history.find("mh_bonds_intact_fraction")->empty()
                        ? rep.history.find("mh_bonds_intact_fraction")->back() : 1.0),
                 (unsigned long long)sys.removed_particles);
  const double overlap = sys.max_overlap_ratio();
  if (overlap > 0.1) {
    char line[200];
    std::snprintf(line, sizeof line, "largest overlap %.3g of the smaller radius (above 0.1): the contacts are too soft "
                  "for the load; raise normal_stiffness or check the scene", overlap);
    log_warning(line);
  }
  StateHeader h{"shake-couple", sys.time, norm(sys.gravity), p.scale_N};
  provenance.push_back(ctx.provenance("ok"));
  write_state(ctx.out_path, sys, h, provenance, [&](hid_t f) {
    if (have_slope) write_slope(f, slope);
    write_coupled_output(f, rep, p.fluid ? &fluid : nullptr);
    auto g = h5::create_group(f, "/results/shake-couple");
    h5::write_attribute(g, "static_buoyancy", static_cast<int64_t>(sys.buoyancy.enabled ? 1 : 0));
    h5::write_attribute(g, "sea_level", p.sea_level);
    h5::write_attribute(g, "fluid", static_cast<int64_t>(p.fluid ? 1 : 0));
    h5::write_attribute(g, "shaking", static_cast<int64_t>(p.shaking.enabled ? 1 : 0));
    h5::write_attribute(g, "coupling_interval", static_cast<int64_t>(rep.coupling_interval));
    h5::write_attribute(g, "fluid_wall_seconds", rep.fluid_seconds);
    h5::write_attribute(g, "total_wall_seconds", rep.total_seconds);
    h5::write_attribute(g, "resumed", static_cast<int64_t>(rep.resumed ? 1 : 0));
    h5::write_attribute(g, "energy_residual_max_relative", rep.energy_residual_max_relative);
    h5::write_attribute(g, "fluid_mass_residual_max", rep.loop.mass_residual_max);
    h5::write_attribute(g, "particles_removed", static_cast<int64_t>(sys.removed_particles));
    h5::write_attribute(g, "max_overlap_ratio", overlap);
    if (have_slope) {
      h5::write_attribute(g, "face_angle_before", face_before);
      h5::write_attribute(g, "face_angle_after", face_after);
    }
  });
  remove_checkpoint_files(p.checkpoint_path);
}

}  // namespace mhslide
