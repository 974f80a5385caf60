// carve-slope: step 2 of the study (docs/physics.md section 7): cuts the slope out of a deposit, tags
// zone 1 (the MH-bearing layer) and the monitoring disks A-D, and re-equilibrates. slope_angle is
// the face wanted after the final (1000 g) consolidation; carve_compensation chooses the angle
// carved to anticipate the consolidation's settlement (docs/physics.md 13.4, docs/models.md).
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "core/error.hpp"
#include "integrate/equilibrium.hpp"
#include "io/state_file.hpp"
#include "params/common_params.hpp"
#include "scene/bonding.hpp"
#include "scene/deposit.hpp"
#include "scene/slope.hpp"
#include "scene/tool_runner.hpp"

using namespace mhslide;

int main(int argc, char** argv) {
  SlopeParams sp;
  DemSettings settings;
  // The carved 45-degree face is not stable without cement (mu = 0.5, weak rolling resistance), so
  // no equilibrium criterion can be met before consolidate bonds it (docs/physics.md section 7 step 3).
  // The relaxation here releases the unloading of the carved body: a fixed number of elastic wave
  // crossings of the box (c = d50 sqrt(K_n / m_50)), then the unbalanced-force ratio is reported.
  double relax_crossings = 1.0;
  double local_damping = 0.7;
  std::string carve_compensation = "off";
  // The one-d estimate's inputs (docs/physics.md 13.4). M: the secant 1-D modulus of the Table 1
  // packing from the carve to 1000 g, back-computed from the demo's crest and toe settlements
  // (docs/models.md, "Carving"); it scales with normal_stiffness, not with d50.
  double constrained_modulus = 2.7e8;
  double final_gravity = 1000 * 9.81;
  double fluid_density = 1000.0;
  ToolSpec spec{"carve-slope", "carve-slope: cut the slope out of a deposit, tag the MH layer and the monitoring disks",
                {"deposit"}, true};
  auto declare = [&](ParameterSet& ps, ToolContext&) {
    ps.real("crest_height", sp.crest_height, "m", "Crest height above the box base (model scale)", 0, 1e3);
    ps.real("toe_height", sp.toe_height, "m", "Toe height above the box base", 0, 1e3);
    ps.real("slope_angle", sp.slope_angle, "deg", "Angle of the slope face wanted after the final (1000 g) consolidation", 1, 89);
    ps.text("carve_compensation", carve_compensation,
            "How the carve anticipates the consolidation's settlement: off (carve at slope_angle) | one-d (carve at "
            "atan((H + ds)/L), ds = gamma' (H_c^2 - H_t^2)/(2 M)) | an angle in degrees to carve at")
        ->check(CLI::Validator(
            [](std::string& v) {
              try { parse_carve_compensation(v); } catch (const InputError& e) { return std::string(e.what()); }
              return std::string();
            },
            "off|one-d|DEGREES"));
    ps.real("constrained_modulus", constrained_modulus, "Pa",
            "1-D constrained modulus M of the packing (secant, carve to final gravity) for carve_compensation = one-d", 1e5, 1e13);
    ps.real("final_gravity", final_gravity, "m/s^2",
            "Gravity of the final consolidation, at which slope_angle is wanted (gamma' of one-d)", 1, 1e6);
    ps.real("fluid_density", fluid_density, "kg/m^3", "Pore-fluid density in gamma' = (rho_s - rho_f)(1 - n) g (one-d)", 0, 1e4);
    ps.real("crest_plateau", sp.crest_plateau, "m", "Length of the crest plateau from the left wall", 0, 1e3);
    ps.real("mh_top_depth", sp.mh_top_depth, "m", "Top of the MH-bearing layer (zone 1) below the surface", 0, 1e3);
    ps.real("mh_bottom_depth", sp.mh_bottom_depth, "m", "Bottom of the MH-bearing layer below the surface", 0, 1e3);
    ps.real("monitor_a_depth", sp.monitor_a_depth, "m", "Monitoring point A below the toe", 0, 1e3);
    ps.real("monitor_b_depth", sp.monitor_b_depth, "m", "Monitoring point B below the toe", 0, 1e3);
    ps.integer("monitor_count", sp.monitor_count, "-", "Disks averaged at A and at B", 1, 1000);
    ps.real("monitor_cd_depth", sp.monitor_cd_depth, "d50", "Depth of C and D below the face", 0, 100);
    ps.real("sea_level", sp.sea_level, "m", "Height of the sea surface above the box base", 0, 1e4);
    ps.real("local_damping", local_damping, "-", "Local damping during re-equilibration", 0, 0.99);
    ps.real("relax_crossings", relax_crossings, "-",
            "Length of the re-equilibration in elastic wave crossings of the box (0: none)", 0, 1e4);
    declare_contact_law(ps, settings.jiang);
    declare_integration(ps, settings);
  };
  auto body = [&](ToolContext& ctx) {
    DemSystem sys;
    settings.threads = static_cast<int>(ctx.threads);
    sys.settings = settings;
    StateFile in = read_state(ctx.in_path, sys, {"deposit"});
    reconcile_contact_law(in, ctx, settings.jiang);
    sys.settings.jiang = settings.jiang;
    sys.time = 0.0;
    double x0 = 0, x1 = 0;
    box_x_range(sys, ctx.in_path, x0, x1);
    const CarveCompensation comp = parse_carve_compensation(carve_compensation);
    CarveRecord record;
    record.recorded = true;
    record.compensation = carve_compensation;
    if (comp.kind == CarveCompensation::Kind::fixed_angle) sp.carve_angle = comp.angle;
    if (comp.kind == CarveCompensation::Kind::one_d) {
      // gamma' from the deposit's own packing: solid density and the porosity below the toe, away
      // from the walls (sampled on a 0.05 d50 grid, as the deposit reports it).
      const auto& ps = sys.particles;
      double r_max = 0, mass = 0, area = 0;
      for (std::size_t i = 0; i < ps.size(); ++i) {
        r_max = std::max(r_max, ps.radius[i]);
        const double a = ps.radius[i] * ps.radius[i];
        mass += ps.density[i] * a;
        area += a;
      }
      const double solid_density = mass / area;
      const double e = planar_void_ratio_window(ps, x0 + 3 * r_max, x1 - 3 * r_max, 3 * r_max, sp.toe_height - 4 * r_max,
                                                0.05 * median_diameter(ps));
      const double porosity = e / (1.0 + e);
      record.constrained_modulus = constrained_modulus;
      record.submerged_unit_weight = submerged_unit_weight(solid_density, fluid_density, porosity, final_gravity);
      record.settlement_difference =
          one_d_settlement_difference(sp.crest_height, sp.toe_height, record.submerged_unit_weight, constrained_modulus);
      sp.carve_angle = one_d_carve_angle(sp.crest_height - sp.toe_height, sp.slope_angle, record.settlement_difference);
      std::fprintf(stderr,
                   "carve-slope: one-d: gamma' = (%.0f - %.0f)(1 - %.4f) %.4g = %.4g N/m^3, M = %.3g Pa: ds = gamma' (H_c^2 - "
                   "H_t^2)/(2M) = %.4g m (H_c %.3g m, H_t %.3g m)\n",
                   solid_density, fluid_density, porosity, final_gravity, record.submerged_unit_weight, constrained_modulus,
                   record.settlement_difference, sp.crest_height, sp.toe_height);
    }
    std::fprintf(stderr, "carve-slope: carve_compensation %s: carved at %.2f deg for %.2f deg after the final consolidation\n",
                 carve_compensation.c_str(), sp.carved_angle(), sp.slope_angle);
    validate(sp, x1 - x0);
    sys.initialize();
    SlopeGeometry g = make_slope(sp, x0, x1);
    CarveReport rep = carve_slope(sys, g);
    std::fprintf(stderr, "carve-slope: removed %zu disks, kept %zu, zone 1: %zu disks (depth %.3f-%.3f m), face %.1f deg\n",
                 rep.removed, rep.kept, rep.zone1, rep.zone1_top_depth, rep.zone1_bottom_depth, rep.measured_face_angle);
    uint64_t steps = 0;
    const StepMeasures m = relax_carved_slope(sys, relax_crossings, local_damping, &steps);
    std::fprintf(stderr, "carve-slope: relaxed %llu steps (%.3g s): unbalanced-force ratio %.2e, vmax %.3g m/s\n",
                 (unsigned long long)steps, steps * sys.dt(), m.unbalanced_ratio(), m.max_speed);
    const double angle = measure_face_angle(sys.particles, g);
    const CrestToeSurface surface = measure_crest_toe_surface(sys.particles, g);
    record.crest_surface = surface.crest;
    record.toe_surface = surface.toe;
    g.carve = record;
    std::fprintf(stderr,
                 "carve-slope: after re-equilibration the face is at %.1f deg (surface fit %.1f deg); crest surface %.4f m, "
                 "toe surface %.4f m\n",
                 angle, fit_surface_face_angle(sys.particles), surface.crest, surface.toe);
    StateHeader h{"carve-slope", sys.time, norm(sys.gravity), in.header.scale_N};
    auto prov = in.provenance;
    prov.push_back(ctx.provenance("ok"));
    write_state(ctx.out_path, sys, h, prov, [&](hid_t f) { write_slope(f, g); });
  };
  return run_tool(argc, argv, spec, declare, body);
}
