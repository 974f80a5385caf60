// postprocess: figures (PNG or SVG with their gnuplot scripts and CSV data), tables and an XDMF
// time series of the frames, from any mhslide state file (docs/architecture.md; docs/postprocess.md).
// Whatever the file holds is drawn, whatever it lacks is skipped with a one-line note; the folder
// appears complete or not at all (written beside --out under a temporary name, then renamed).
#include <cstdio>
#include <string>

#include "core/error.hpp"
#include "io/figures.hpp"
#include "io/postprocess.hpp"
#include "io/state_file.hpp"
#include "scene/tool_runner.hpp"

using namespace mhslide;

namespace {
// The value of --name VALUE or --name=VALUE in argv, if present.
bool prescan(int argc, char** argv, const std::string& name, std::string& value) {
  for (int k = 1; k < argc; ++k) {
    const std::string a = argv[k];
    if (a == name && k + 1 < argc) { value = argv[k + 1]; return true; }
    if (a.rfind(name + "=", 0) == 0) { value = a.substr(name.size() + 1); return true; }
  }
  return false;
}
}  // namespace

int main(int argc, char** argv) {
  post::Options o;
  std::string compare, labels;
  // Any stage is accepted, so --in is declared here rather than by the tool frame (which checks a
  // list of stages); the file is checked first all the same, in declare, before the options parse.
  ToolSpec spec{"postprocess",
                "postprocess: figures (PNG or SVG, each with its gnuplot script and CSV data), tables and frames.xdmf "
                "(ParaView) from any mhslide state file, into the folder --out (not a state file: a folder, "
                "replaced whole if an earlier postprocess wrote it)",
                {}, false, true};
  auto declare = [&](ParameterSet& ps, ToolContext&) {
    std::string in;
    if (prescan(argc, argv, "--in", in)) (void)read_stage(in);  // missing, foreign or non-mhslide: exit 2 now
    ps.text("in", o.in, "Input state file (HDF5) of any stage")->required();
    ps.choice("format", o.format, "Image format of the figures", {"png", "svg"});
    ps.text("compare", compare,
            "Further state files whose maximum particle speed joins Fig 11 (comma list; shake-couple outputs)");
    ps.text("labels", labels, "Legend labels of Fig 11: the input's, then each --compare file's (comma list; "
                              "default: the file names)");
    ps.choice("pressure_map", o.pressure_map,
              "Fig 9's pressure panel: the unfiltered excess pore pressure, its one-period low-pass, or its 3 Hz amplitude "
              "(shake-couple frames)", {"unfiltered", "lowpass", "amplitude"});
    ps.real("reference_shear_speed", o.reference_shear_speed, "m/s",
            "Shear-wave speed V_s of the lock-in profile's 1-D reference 2 e^(-xi k H)|cos kz| (0: not drawn)", 0, 1e6);
    ps.real("reference_damping_ratio", o.reference_damping_ratio, "-", "Damping ratio xi of that reference", 0, 1);
  };
  auto body = [&](ToolContext& ctx) {
    o.out = ctx.out_path;
    o.compare = post::split_list(compare);
    o.labels = post::split_list(labels);
    const ProvenanceEntry prov = ctx.provenance();
    o.provenance = "written by " + prov.tool + " (mhslide " + prov.version + ", git " + prov.git + ") at " + prov.finished +
                   "\ncommand: " + prov.command;
    const post::Output out = post::run_postprocess(o);
    for (const auto& n : out.notes) std::fprintf(stderr, "postprocess: note: %s\n", n.c_str());
    std::fprintf(stderr, "postprocess: %zu figures in %s (%d rendered%s%s); notes.txt lists them\n", out.figures.size(),
                 out.folder.c_str(), out.rendered, out.failed ? ", some failed" : "",
                 figures::gnuplot_available() ? "" : "; gnuplot is not on the PATH");
    if (out.failed) throw RunError(std::to_string(out.failed) + " figure(s) failed in gnuplot; see the .gp.log files in " +
                                   out.folder);
  };
  return run_tool(argc, argv, spec, declare, body);
}
