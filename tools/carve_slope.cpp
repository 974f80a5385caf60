// carve-slope: step 2 of the study (docs/physics.md section 7): cuts the slope out of a deposit, tags
// zone 1 (the MH-bearing layer) and the monitoring disks A-D, and re-equilibrates. slope_angle is
// the face wanted after the final (1000 g) consolidation; carve_compensation chooses the angle
// carved to anticipate the consolidation's settlement (docs/physics.md 13.4, docs/models.md).
#include <cstdio>

#include "io/state_file.hpp"
#include "params/common_params.hpp"
#include "scene/slope.hpp"
#include "scene/stage_options.hpp"
#include "scene/tool_runner.hpp"

using namespace mhslide;

int main(int argc, char** argv) {
  SlopeParams sp;
  DemSettings settings;
  CarveOptions o;
  ToolSpec spec{"carve-slope", "carve-slope: cut the slope out of a deposit, tag the MH layer and the monitoring disks",
                {"deposit"}, true};
  auto declare = [&](ParameterSet& ps, ToolContext&) {
    declare_carve_options(ps, sp, o);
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
    CarveRecord record = compensate_carve(sys, sp, o, x0, x1);
    validate(sp, x1 - x0);
    sys.initialize();
    SlopeGeometry g = make_slope(sp, x0, x1);
    CarveReport rep = carve_slope(sys, g);
    std::fprintf(stderr, "carve-slope: removed %zu disks, kept %zu, zone 1: %zu disks (depth %.3f-%.3f m), face %.1f deg\n",
                 rep.removed, rep.kept, rep.zone1, rep.zone1_top_depth, rep.zone1_bottom_depth, rep.measured_face_angle);
    uint64_t steps = 0;
    const StepMeasures m = relax_carved_slope(sys, o.relax_crossings, o.local_damping, &steps);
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
