#include "scene/stage_options.hpp"

#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

#include "core/constants.hpp"
#include "core/error.hpp"
#include "params/common_params.hpp"

namespace mhslide {

void declare_deposit_options(ParameterSet& ps, DepositParams& p) {
  declare_packing(ps, {p.psd, p.density, p.target_void_ratio, p.layers, p.undercompaction_ratio, p.seed, p.compaction_friction});
  ps.real("box_width", p.box_width, "m", "Inner width of the box", 1e-3, 1e3);
  ps.real("box_height", p.box_height, "m", "Height of the box's side walls", 1e-3, 1e3);
  ps.real("deposit_height", p.deposit_height, "m", "Thickness of the deposit aimed at (sum of the layers)", 1e-3, 1e3);
  ps.real("gravity", p.gravity, "m/s^2", "Gravity during deposition (at most 100 g = 981 m/s^2)", 0.0, 100 * kStandardGravity);
  ps.real("local_damping", p.local_damping, "-", "Non-viscous local damping during deposition", 0.0, 0.99);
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
}

void declare_carve_options(ParameterSet& ps, SlopeParams& sp, CarveOptions& o) {
  ps.real("crest_height", sp.crest_height, "m", "Crest height above the box base (model scale)", 0, 1e3);
  ps.real("toe_height", sp.toe_height, "m", "Toe height above the box base", 0, 1e3);
  ps.real("slope_angle", sp.slope_angle, "deg", "Angle of the slope face wanted after the final (1000 g) consolidation", 1, 89);
  ps.text("carve_compensation", o.compensation,
          "How the carve anticipates the consolidation's settlement: off (carve at slope_angle) | one-d (carve at "
          "atan((H + ds)/L), ds = gamma' (H_c^2 - H_t^2)/(2 M)) | an angle in degrees to carve at")
      ->check(CLI::Validator(
          [](std::string& v) {
            try { parse_carve_compensation(v); } catch (const InputError& e) { return std::string(e.what()); }
            return std::string();
          },
          "off|one-d|DEGREES"));
  ps.real("constrained_modulus", o.constrained_modulus, "Pa",
          "1-D constrained modulus M of the packing (secant, carve to final gravity) for carve_compensation = one-d", 1e5, 1e13);
  ps.real("final_gravity", o.final_gravity, "m/s^2",
          "Gravity of the final consolidation, at which slope_angle is wanted (gamma' of one-d)", 1, 1e6);
  ps.real("fluid_density", o.fluid_density, "kg/m^3", "Pore-fluid density in gamma' = (rho_s - rho_f)(1 - n) g (one-d)", 0, 1e4);
  ps.real("crest_plateau", sp.crest_plateau, "m", "Length of the crest plateau from the left wall", 0, 1e3);
  ps.real("mh_top_depth", sp.mh_top_depth, "m", "Top of the MH-bearing layer (zone 1) below the surface", 0, 1e3);
  ps.real("mh_bottom_depth", sp.mh_bottom_depth, "m", "Bottom of the MH-bearing layer below the surface", 0, 1e3);
  ps.real("monitor_a_depth", sp.monitor_a_depth, "m", "Monitoring point A below the toe", 0, 1e3);
  ps.real("monitor_b_depth", sp.monitor_b_depth, "m", "Monitoring point B below the toe", 0, 1e3);
  ps.integer("monitor_count", sp.monitor_count, "-", "Disks averaged at A and at B", 1, 1000);
  ps.real("monitor_cd_depth", sp.monitor_cd_depth, "d50", "Depth of C and D below the face", 0, 100);
  ps.real("sea_level", sp.sea_level, "m", "Height of the sea surface above the box base", 0, 1e4);
  ps.real("local_damping", o.local_damping, "-", "Local damping during re-equilibration", 0, 0.99);
  ps.real("relax_crossings", o.relax_crossings, "-",
          "Length of the re-equilibration in elastic wave crossings of the box (0: none)", 0, 1e4);
}

void declare_consolidate_options(ParameterSet& ps, ConsolidateParams& p, double& saturation_percent, std::string& rate_mode) {
  ps.real("gravity", p.target_gravity, "m/s^2", "Target gravity of the ramp (500 g = 4905, 1000 g = 9810)", 0, 2e4);
  ps.real("ramp_time", p.ramp_time, "s", "Duration of the linear gravity ramp (model time)", 1e-6, 100);
  ps.real("local_damping", p.local_damping, "-", "Local damping during the ramp and relaxation", 0, 0.99);
  ps.flag("static_buoyancy", p.static_buoyancy, "Upward force V rho_h(y) g on submerged disks (docs/physics.md 7 step 3)");
  declare_sea_water(ps, p.fluid_density, p.bulk_modulus, p.surface_pressure);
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
  ps.integer("history_interval_steps", p.history_interval, "steps",
             "DEM steps between rows of /history (shake-couple's history_interval is model seconds)", 1);
  ps.real("face_angle_tolerance", p.face_angle_tolerance, "deg",
          "After the MH stage, warn when the face is further than this from the carve's slope_angle", 0, 90);
  ps.real("checkpoint_minutes", p.checkpoint_minutes, "min (wall)", "Wall time between checkpoints (<out>.checkpoint.h5; 0: none)", 0, 1e6);
  ps.integer("checkpoint_every_steps", p.checkpoint_every_steps, "steps",
             "Also checkpoint whenever the step count passes a multiple of this (testing; 0: off)", 0, 1L << 40);
}

void declare_biaxial_options(ParameterSet& ps, BiaxialParams& p, std::string& saturations, std::string& rate_mode,
                             double& reference_saturation_percent) {
  ps.text("saturations", saturations, "MH saturations S_MH to test, percent, comma-separated (0 = unbonded)");
  // Specimen.
  ps.real("specimen_width", p.specimen.width, "m", "Width of the specimen (docs/physics.md 8: 0.25 m)", 1e-3, 100);
  declare_packing(ps, {p.specimen.psd, p.specimen.density, p.specimen.target_void_ratio, p.specimen.layers,
                       p.specimen.undercompaction_ratio, p.specimen.seed, p.specimen.compaction_friction});
  ps.real("specimen_height", p.specimen.height, "m", "Height of the specimen (docs/physics.md 8: 0.5 m)", 1e-3, 100);
  // Stresses and environment.
  ps.real("bonding_stress", p.bonding_stress, "Pa", "Isotropic effective stress at which the MH bonds are installed",
          0, 1e9);
  ps.real("confining_stress", p.confining_stress, "Pa", "Effective confining stress sigma'_3 of both tests", 0, 1e9);
  ps.real("temperature", p.temperature, "K", "Temperature of the MH (Eq 1-2)", 200, 400);
  ps.real("back_pressure", p.back_pressure, "Pa", "Pore (back) pressure sigma_w entering Eq 1-2", 0, 1e9);
  // Servo and consolidation.
  ps.real("servo_alpha", p.servo.alpha, "-", "alpha in the servo gain G = alpha L/(K_n N_c dt)", 1e-4, 1.0);
  ps.real("servo_integral_steps", p.servo.integral_steps, "steps", "Integral time of the wall servo (0 = proportional)",
          0, 1e9);
  ps.real("servo_max_speed", p.servo.max_speed, "m/s", "Largest wall speed of the servo", 1e-6, 100);
  ps.real("consolidation_local_damping", p.consolidation_local_damping, "-", "Local damping while consolidating", 0, 0.99);
  ps.real("consolidation_tolerance", p.consolidation_tolerance, "-", "Consolidated when |sigma - target|/target is below",
          1e-6, 0.5);
  ps.real("consolidation_ratio", p.consolidation_ratio, "-", "... and mean unbalanced / mean contact force is below",
          1e-9, 1);
  ps.integer("consolidation_max_steps", p.consolidation_max_steps, "-", "Step budget of one consolidation (exit 1)", 1);
  // Drained monotonic test.
  ps.real("strain_target", p.strain_target, "-", "Axial strain of the drained test (0.15 = 15 %)", 1e-4, 0.5);
  ps.real("axial_strain_rate", p.axial_strain_rate, "1/s", "Axial strain rate (0 = from inertial_number)", 0, 1e4);
  ps.real("inertial_number", p.inertial_number, "-", "Inertial number eps_dot d50 sqrt(rho/sigma'_3) of the loading",
          1e-7, 1);
  ps.real("drained_local_damping", p.drained_local_damping, "-",
          "Local damping during the drained test (0 = contact dashpots only)", 0, 0.99);
  ps.integer("drained_samples", p.drained_samples, "-", "Points of the drained curves", 10, 1000000);
  ps.real("early_strain", p.early_strain, "-",
          "The early servo and stress measures cover eps_1 up to this (or the peak)", 1e-5, 0.5);
  ps.real("residual_window", p.residual_window, "-", "Residual q: mean over the last this much axial strain", 1e-4, 0.5);
  // Undrained cyclic test.
  ps.real("cyclic_amplitude", p.cyclic_amplitude, "Pa", "Deviator amplitude q_a of q = q_a sin(2 pi f t)", 0, 1e9);
  ps.real("frequency", p.frequency, "Hz", "Nominal loading frequency (the study's 1/36 Hz)", 1e-9, 1e6);
  ps.real("time_compression", p.time_compression, "-", "Compressed period = 1/(frequency x time_compression)", 1e-6, 1e12);
  ps.integer("cycles", p.cycles, "-", "Load cycles of the cyclic test (cycles 2-10 are averaged)", 3, 100000);
  ps.integer("samples_per_cycle", p.samples_per_cycle, "-", "Points per loop", 16, 100000);
  ps.real("cyclic_servo_alpha", p.cyclic_servo_alpha, "-", "alpha of the deviator servo of the cyclic test", 1e-5, 1.0);
  ps.real("cyclic_servo_filter_steps", p.cyclic_servo_filter_steps, "steps",
          "Time constant of the low-pass filter on the q the cyclic servo sees", 1, 1e7);
  ps.real("cyclic_local_damping", p.cyclic_local_damping, "-",
          "Local damping during the cyclic test (0 = the loops see only the contacts' own dissipation)", 0, 0.99);
  ps.real("period_check_factor", p.period_check_factor, "-", "The period check runs at this many times the period", 1.01,
          100);
  ps.integer("period_check_cycles", p.period_check_cycles, "-", "Cycles of the period check (0 = no check)", 0, 100000);
  ps.real("period_check_saturation", p.period_check_saturation, "%",
          "Saturation of the period check (negative = the highest of the sweep)", -1, 100);
  ps.real("liquefaction_ratio", p.liquefaction_ratio, "-", "The cyclic test stops once sigma'_3 < this x sigma'_3,0", 0,
          1);
  // MH bond (same keys as consolidate).
  declare_mh_bond(ps, p.mh, rate_mode);
  ps.real("mh_reference_saturation", reference_saturation_percent, "%",
          "B_ref of the bond stiffness is the d50-pair width at this saturation (0 = at each run's own, so m_b "
          "then acts only between pair sizes)",
          0, 100);
}

void print_biaxial_report(const BiaxialReport& rep) {
  std::fprintf(stderr, "calibrate-biaxial: %zu disks, %.0f s\n", rep.disks, rep.seconds);
  std::fprintf(stderr,
               "  S[%%]  peak_q[MPa]  resid_q[MPa]  E_d[MPa]  lambda_d  du_end[MPa]  I_max     servo_err  "
               "LW-wall   area_err  bonds start->drained/cyclic   (E_d, lambda_d: mean of cycles 2-10; servo error and "
               "LW-wall: means over the samples)\n");
  for (const auto& run : rep.runs) {
    std::vector<double> ed, lam;
    for (const auto& l : run.cyclic.loops) { ed.push_back(l.E_d); lam.push_back(l.damping_ratio); }
    std::fprintf(stderr, "  %4.0f  %11.4f  %12.4f  %8.1f  %.3e  %11.4f  %.2e  %.2e  %.2e  %.2e  %zu -> %zu / %zu\n",
                 100 * run.saturation, run.drained.peak_q * 1e-6, run.drained.residual_q * 1e-6,
                 mean_of_range(ed, 1, 9) * 1e-6, mean_of_range(lam, 1, 9),
                 run.cyclic.cycle_excess_pore_pressure.empty() ? 0.0 : run.cyclic.cycle_excess_pore_pressure.back() * 1e-6,
                 run.drained.inertial_number_max, run.drained.servo_error_mean,
                 std::max(run.drained.stress_agreement_mean, run.cyclic.stress_agreement_mean), run.cyclic.area_error_max,
                 run.drained.bonds_before, run.drained.bonds_after, run.cyclic.bonds_after);
  }
}

void declare_run_control(ParameterSet& ps, bool& resume, bool& stop_after_checkpoint, const char* resume_doc) {
  ps.flag("stop_after_checkpoint", stop_after_checkpoint, "Stop after the first checkpoint without writing --out (testing resume)");
  ps.flag("resume", resume, resume_doc);
}

}  // namespace mhslide
