// carve-slope: step 2 of the study (PHYSICS.md section 7): cuts the slope out of a deposit, tags
// zone 1 (the MH-bearing layer) and the monitoring disks A-D, and re-equilibrates.
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "core/error.hpp"
#include "integrate/equilibrium.hpp"
#include "io/state_file.hpp"
#include "params/common_params.hpp"
#include "scene/bonding.hpp"
#include "scene/slope.hpp"
#include "scene/tool_runner.hpp"

using namespace mhslide;

int main(int argc, char** argv) {
  SlopeParams sp;
  DemSettings settings;
  // The carved 45-degree face is not stable without cement (mu = 0.5, weak rolling resistance), so
  // no equilibrium criterion can be met before consolidate bonds it (PHYSICS.md section 7 step 3).
  // The relaxation here releases the unloading of the carved body: a fixed number of elastic wave
  // crossings of the box (c = d50 sqrt(K_n / m_50)), then the unbalanced-force ratio is reported.
  double relax_crossings = 1.0;
  double local_damping = 0.7;
  ToolSpec spec{"carve-slope", "carve-slope: cut the slope out of a deposit, tag the MH layer and the monitoring disks",
                {"deposit"}, true};
  auto declare = [&](ParameterSet& ps, ToolContext&) {
    ps.real("crest_height", sp.crest_height, "m", "Crest height above the box base (model scale)", 0, 1e3);
    ps.real("toe_height", sp.toe_height, "m", "Toe height above the box base", 0, 1e3);
    ps.real("slope_angle", sp.slope_angle, "deg", "Angle of the slope face", 1, 89);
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
    sys.time = 0.0;
    double x0 = 0, x1 = 0;
    box_x_range(sys, ctx.in_path, x0, x1);
    validate(sp, x1 - x0);
    sys.initialize();
    const SlopeGeometry g = make_slope(sp, x0, x1);
    CarveReport rep = carve_slope(sys, g);
    std::fprintf(stderr, "carve-slope: removed %zu disks, kept %zu, zone 1: %zu disks (depth %.3f-%.3f m), face %.1f deg\n",
                 rep.removed, rep.kept, rep.zone1, rep.zone1_top_depth, rep.zone1_bottom_depth, rep.measured_face_angle);
    uint64_t steps = 0;
    const StepMeasures m = relax_carved_slope(sys, relax_crossings, local_damping, &steps);
    std::fprintf(stderr, "carve-slope: relaxed %llu steps (%.3g s): unbalanced-force ratio %.2e, vmax %.3g m/s\n",
                 (unsigned long long)steps, steps * sys.dt(), m.unbalanced_ratio(), m.max_speed);
    const double angle = measure_face_angle(sys.particles, g);
    std::fprintf(stderr, "carve-slope: after re-equilibration the face is at %.1f deg\n", angle);
    StateHeader h{"carve-slope", sys.time, norm(sys.gravity), in.header.scale_N};
    auto prov = in.provenance;
    prov.push_back(ctx.provenance("ok"));
    write_state(ctx.out_path, sys, h, prov, [&](hid_t f) { write_slope(f, g); });
  };
  return run_tool(argc, argv, spec, declare, body);
}
