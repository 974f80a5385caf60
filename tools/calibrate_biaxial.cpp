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
#include "scene/stage_options.hpp"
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
    declare_biaxial_options(ps, p, saturations, rate_mode, reference_saturation_percent);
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
    print_biaxial_report(rep);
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
