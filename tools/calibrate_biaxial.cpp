// calibrate-biaxial: the biaxial calibration of the MH bond (docs/physics.md section 8, docs/biaxial.md).
// One specimen (its own UCM deposit without gravity, or cut from a `deposit` state), consolidated
// to the bonding stress; per MH saturation a copy is bonded, consolidated to sigma'_3 and tested
// drained (monotonic, strain control) and undrained (cyclic, constant area, stress control).
// Writes a state of stage `calibrate-biaxial` with /results/S<nn>, and CSV tables, gnuplot scripts
// and PNG figures in <out without .h5>-figures/.
#include <cstdio>
#include <filesystem>

#include "io/figures.hpp"
#include "io/state_file.hpp"
#include "params/common_params.hpp"
#include "scene/biaxial.hpp"
#include "scene/tool_runner.hpp"

using namespace mhslide;

int main(int argc, char** argv) {
  BiaxialParams p;
  DemSettings settings;
  std::string saturations = "0,25,30,40,50";
  std::string rate_mode = "clamped";
  double reference_saturation_percent = 0.0;
  bool figures = true;
  ToolSpec spec{"calibrate-biaxial",
                "calibrate-biaxial: drained monotonic and undrained cyclic biaxial tests of MH-bonded specimens over a "
                "sweep of MH saturations (docs/physics.md section 8)",
                {"deposit"}, false};
  auto declare = [&](ParameterSet& ps, ToolContext&) {
    ps.text("saturations", saturations, "MH saturations S_MH to test, percent, comma-separated (0 = unbonded)");
    // Specimen.
    ps.real("specimen_width", p.specimen.width, "m", "Width of the specimen (docs/physics.md 8: 0.25 m)", 1e-3, 100);
    ps.real("specimen_height", p.specimen.height, "m", "Height of the specimen (docs/physics.md 8: 0.5 m)", 1e-3, 100);
    ps.real("d_min", p.specimen.psd.d_min, "m", "Smallest disk diameter", 1e-6, 10);
    ps.real("d50", p.specimen.psd.d50, "m", "Median diameter by area (50 % passing)", 1e-6, 10);
    ps.real("d_max", p.specimen.psd.d_max, "m", "Largest disk diameter", 1e-6, 10);
    ps.integer("size_classes", p.specimen.psd.classes, "-", "Number of size classes between d_min and d_max", 1, 1000);
    ps.real("density", p.specimen.density, "kg/m^3", "Grain density (Table 1)", 1, 1e5);
    ps.real("target_void_ratio", p.specimen.target_void_ratio, "-", "Target planar void ratio of the UCM deposit", 0.05, 2.0);
    ps.integer("layers", p.specimen.layers, "-", "UCM layers of the specimen (docs/physics.md 8: 5)", 1, 1000);
    ps.real("undercompaction_ratio", p.specimen.undercompaction_ratio, "-", "U_1 of the UCM deposit", 0.0, 1.0);
    ps.integer("seed", p.specimen.seed, "-", "Random seed of the disk generation", 0);
    ps.real("compaction_friction", p.specimen.compaction_friction, "-", "Friction while the layers are pressed", 0.0, 10.0);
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
    ps.flag("figures", figures, "Write CSV tables, gnuplot scripts and PNG figures beside the output");
    declare_contact_law(ps, settings.jiang);
    declare_integration(ps, settings);
  };
  auto body = [&](ToolContext& ctx) {
    // Every input check before any work, so bad input writes nothing.
    p.saturations = parse_saturation_list(saturations);
    p.mh.strength.rate_mode = rate_mode == "literal" ? MhRateMode::literal : MhRateMode::clamped;
    p.reference_saturation = reference_saturation_percent / 100.0;
    if (p.period_check_saturation >= 0) p.period_check_saturation /= 100.0;
    validate(p);
    DemSystem sys;
    settings.threads = static_cast<int>(ctx.threads);
    sys.settings = settings;
    std::vector<ProvenanceEntry> prov;
    if (!ctx.in_path.empty()) {
      StateFile in = read_state(ctx.in_path, sys, {"deposit"});
      reconcile_contact_law(in, ctx, settings.jiang);
      prov = in.provenance;
      sys.settings = settings;
      cut_biaxial_specimen(sys, p.specimen);
      sys.time = 0.0;
      sys.initialize();
    } else {
      make_biaxial_specimen(sys, p.specimen);
      sys.time = 0.0;
    }
    BiaxialReport rep = run_biaxial(sys, p);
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
    StateHeader h{"calibrate-biaxial", sys.time, 0.0, 1.0};
    prov.push_back(ctx.provenance("ok"));
    write_state(ctx.out_path, sys, h, prov, [&](hid_t f) { write_biaxial_results(f, rep, p); });
    if (figures) {
      const std::string folder = figures::figures_folder_for(ctx.out_path);
      std::filesystem::create_directories(folder);
      const int n = write_biaxial_figures(folder, rep, p);
      std::fprintf(stderr, "calibrate-biaxial: tables and scripts in %s (%d figures rendered%s)\n", folder.c_str(), n,
                   figures::gnuplot_available() ? "" : "; gnuplot is not on the PATH");
    }
  };
  return run_tool(argc, argv, spec, declare, body);
}
