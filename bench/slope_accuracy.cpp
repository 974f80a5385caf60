// slope-accuracy: speed against error on the demo slope itself (issue 7, item (e);
// docs/accuracy.md). bench/slope-accuracy.sh runs shake-couple on the demo's consolidated slope at
// four resolutions (time_step_factor and fluid grid) for seed 1 and at the default resolution for
// seeds 2 and 3, and writes a manifest; this program reads the runs and writes, in --out,
//   e-slope.csv (+ e-slope-default.csv, e-slope-spread.csv), e-slope.gp, e-slope.png: profile and
//     runout error against wall time (log-log), the default circled, the seed spread as lines;
//   e-slope-profiles.csv, e-slope-profiles.gp, e-slope-profiles.png: the surfaces themselves;
//   e-slope.md: the docs section (what was measured, the table, the plots, a reading, the cost).
//
//   slope-accuracy --manifest FILE --out DIR [--d50 M]
//   slope-accuracy --splice DOC --section FILE   put FILE in DOC between the slope-accuracy markers
//                                                (or in place of the "## Not run: the demo slope's"
//                                                section); the rest of DOC is left as it is
//   slope-accuracy --check-input STATE --config CASE --seed K
//                                                exit 0 if STATE is the demo pipeline's consolidate
//                                                output of CASE (as it is now) from a deposit of
//                                                seed K, else 3 with the reason
//
// The measures (model-scale files; lengths reported at prototype scale, x scale_N):
//   surface y_s(x): in bins of 2 d50 from the box's left to its right wall, the top of the disks
//     whose centre lies in the bin (max of y + r); d50 is the number median of the diameters of the
//     reference's input state (--d50 overrides);
//   profile error: RMS over the bins of (y_s - y_s,ref), over the slope height H = crest - toe
//     (/slope of the input); bins empty in either run are left out;
//   runout R: from the right wall toward the toe, the first bin whose final surface departs from
//     the input's (the initial surface of the same seed) by more than one d50; the crossing of the
//     departure through one d50 is interpolated between that bin's centre and the next one's, and
//     R = that x minus the initial toe x (/slope/profile), prototype m; error abs(R - R_ref)/R_ref;
//   seed spread (the runs at the default resolution, one per seed): runout (max - min)/mean; profile
//     RMS over seeds and bins of (y_s - mean over the seeds) over H. The RMS of the pairwise
//     differences, sqrt(n/(n-1)) sqrt(2) times that (sqrt(3) for three seeds), is what a difference
//     of two independent realisations, such as a run against the reference, shows as noise.
// Manifest: one record a line, tab-separated key=value fields after a kind, '#' comments:
//   run  seed= time_step_factor= nx= ny= role=coarse|default|fine|reference|seed threads=
//        wall= (the driver's summed wall time over sessions, used when the run was resumed)
//        shake= (shake-couple output) initial= (its input consolidate state) note=
//   prep seed= seconds= note=      (the preparation of a seed's slope, for the cost line)
// Relative paths are relative to the manifest's folder.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/error.hpp"
#include "integrate/dem_system.hpp"
#include "io/figures.hpp"
#include "io/hdf5.hpp"
#include "io/state_file.hpp"
#include "params/case_file.hpp"
#include "scene/slope.hpp"

using namespace mhslide;
namespace fs = std::filesystem;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
const char* const kBegin = "<!-- slope-accuracy: begin (written by `make -f Makefile.cases slope-accuracy`, bench/slope_accuracy.cpp; edit there) -->";
const char* const kEnd = "<!-- slope-accuracy: end -->";
const char* const kNotRunHeading = "## Not run: the demo slope's surface profile and runout";

std::string fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}
std::string sci(double v) { return std::isfinite(v) ? fmt("%.3e", v) : std::string("n/a"); }
std::string g4(double v) { return std::isfinite(v) ? fmt("%.4g", v) : std::string("n/a"); }

std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("slope-accuracy: cannot read " + path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}
void write_text_atomic(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp.slope-accuracy";
  {
    std::ofstream out(tmp, std::ios::binary);
    if (!out) throw InputError("slope-accuracy: cannot write " + tmp);
    out << text;
    if (!out) throw InputError("slope-accuracy: writing " + tmp + " failed");
  }
  fs::rename(tmp, path);
}

// ---- the runs -------------------------------------------------------------------------------
struct Run {
  // from the manifest
  int seed = 0;
  double factor = 0;
  long nx = 0, ny = 0;
  std::string role, shake, initial, note;
  int threads = 0;
  double logged_wall = kNaN;
  // from the files
  double wall = kNaN, wall_attribute = kNaN;
  bool resumed = false;
  double dt = 0, duration = 0;  // model s; prototype s
  double N = 1;
  std::size_t disks = 0, removed = 0;
  double cell_x = kNaN, cell_y = kNaN;  // fluid cell, model m
  long coupling_interval = 0;           // DEM steps per fluid step at the end
  double fluid_step() const { return coupling_interval * dt; }
  double face_before = kNaN, face_after = kNaN;
  std::vector<double> surface, surface0;  // final and initial y_s per bin, model m (NaN: empty)
  double toe_x = 0;                       // model m
  double runout = kNaN;                   // prototype m
  bool runout_at_wall = false;
  // against the reference
  double profile_error = kNaN, profile_max_error = kNaN, runout_error = kNaN;
  bool is_reference() const { return role == "reference"; }
  bool is_default() const { return role == "default"; }
  bool at_default_resolution() const { return role == "default" || role == "seed"; }
  std::string grid() const { return std::to_string(nx) + " x " + std::to_string(ny); }
};

struct Prep {
  int seed = 0;
  double seconds = 0;
  std::string note;
};

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::string item;
  std::istringstream in(s);
  while (std::getline(in, item, sep)) out.push_back(item);
  return out;
}

double to_double(const std::string& v, const std::string& what) {
  std::size_t used = 0;
  double d = 0;
  try { d = std::stod(v, &used); } catch (...) { used = 0; }
  if (used == 0 || used != v.size()) throw InputError("slope-accuracy: manifest: " + what + " = '" + v + "' is not a number");
  return d;
}

void read_manifest(const std::string& path, std::vector<Run>& runs, std::vector<Prep>& preps) {
  std::ifstream in(path);
  if (!in) throw InputError("slope-accuracy: cannot read the manifest " + path);
  const fs::path base = fs::path(path).parent_path();
  auto resolve = [&](const std::string& p) { return fs::path(p).is_absolute() || base.empty() ? p : (base / p).string(); };
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    auto fields = split(line, '\t');
    std::map<std::string, std::string> kv;
    for (std::size_t k = 1; k < fields.size(); ++k) {
      const auto eq = fields[k].find('=');
      if (eq == std::string::npos) throw InputError(path + ":" + std::to_string(n) + ": field '" + fields[k] + "' is not key=value");
      kv[fields[k].substr(0, eq)] = fields[k].substr(eq + 1);
    }
    auto need = [&](const char* key) -> const std::string& {
      auto it = kv.find(key);
      if (it == kv.end() || it->second.empty())
        throw InputError(path + ":" + std::to_string(n) + ": missing " + key + "=");
      return it->second;
    };
    if (fields[0] == "run") {
      Run r;
      r.seed = static_cast<int>(to_double(need("seed"), "seed"));
      r.factor = to_double(need("time_step_factor"), "time_step_factor");
      r.nx = static_cast<long>(to_double(need("nx"), "nx"));
      r.ny = static_cast<long>(to_double(need("ny"), "ny"));
      r.role = need("role");
      if (r.role != "coarse" && r.role != "default" && r.role != "fine" && r.role != "reference" && r.role != "seed")
        throw InputError(path + ":" + std::to_string(n) + ": role '" + r.role + "' is not coarse, default, fine, reference or seed");
      r.shake = resolve(need("shake"));
      r.initial = resolve(need("initial"));
      if (kv.count("threads")) r.threads = static_cast<int>(to_double(kv["threads"], "threads"));
      if (kv.count("wall") && !kv["wall"].empty()) r.logged_wall = to_double(kv["wall"], "wall");
      if (kv.count("note")) r.note = kv["note"];
      runs.push_back(r);
    } else if (fields[0] == "prep") {
      Prep p;
      p.seed = static_cast<int>(to_double(need("seed"), "seed"));
      p.seconds = to_double(need("seconds"), "seconds");
      if (kv.count("note")) p.note = kv["note"];
      preps.push_back(p);
    } else {
      throw InputError(path + ":" + std::to_string(n) + ": a record starts with run or prep, not '" + fields[0] + "'");
    }
  }
}

// The bins: n equal bins of about 2 d50 over [x0, x1].
struct Bins {
  double x0 = 0, x1 = 0;
  std::size_t n = 0;
  double width() const { return (x1 - x0) / static_cast<double>(n); }
  double centre(std::size_t k) const { return x0 + (static_cast<double>(k) + 0.5) * width(); }
};

std::vector<double> surface_of(const ParticleStore& p, const Bins& b) {
  std::vector<double> s(b.n, kNaN);
  for (std::size_t i = 0; i < p.size(); ++i) {
    const double f = (p.x[i] - b.x0) / b.width();
    if (!(f >= 0) || f >= static_cast<double>(b.n)) continue;
    const auto k = static_cast<std::size_t>(f);
    const double top = p.y[i] + p.radius[i];
    if (!(s[k] >= top)) s[k] = top;  // NaN compares false: the first disk sets it
  }
  return s;
}

// Runout (model m beyond the toe): see the header.
double runout_of(const std::vector<double>& s1, const std::vector<double>& s0, const Bins& b, double toe_x, double d50,
                 bool& at_wall) {
  at_wall = false;
  for (std::size_t k = b.n; k-- > 0;) {
    if (b.centre(k) <= toe_x) break;
    if (!std::isfinite(s1[k]) || !std::isfinite(s0[k])) continue;
    const double dev = std::fabs(s1[k] - s0[k]);
    if (dev <= d50) continue;
    // The next bin to the right (k + 1) departs by at most d50 (or is empty, or k is the last).
    if (k + 1 == b.n) {
      at_wall = true;
      return b.x1 - toe_x;
    }
    double dev_r = 0.0;
    if (std::isfinite(s1[k + 1]) && std::isfinite(s0[k + 1])) dev_r = std::fabs(s1[k + 1] - s0[k + 1]);
    const double t = (dev - d50) / (dev - dev_r);
    return b.centre(k) + std::clamp(t, 0.0, 1.0) * b.width() - toe_x;
  }
  return 0.0;
}

double attribute_or(hid_t g, const char* name, double fallback) {
  return h5::has_attribute(g, name) ? h5::read_double_attribute(g, name) : fallback;
}

void load_run(Run& r, const Bins& bins, double d50) {
  {
    DemSystem sys;
    StateFile sf = read_state(r.shake, sys, {"shake-couple"});
    r.N = sf.header.scale_N > 0 ? sf.header.scale_N : 1.0;
    r.duration = sf.header.time * r.N;
    r.dt = sf.dt;
    r.disks = sys.particles.size();
    r.surface = surface_of(sys.particles, bins);
  }
  auto f = h5::open_file(r.shake);
  if (!h5::exists(f, "/results/shake-couple"))
    throw InputError(r.shake + " has no /results/shake-couple: not a finished shake-couple output");
  auto g = h5::open_group(f, "/results/shake-couple");
  r.wall_attribute = h5::read_double_attribute(g, "total_wall_seconds");
  r.resumed = h5::has_attribute(g, "resumed") && h5::read_int_attribute(g, "resumed") != 0;
  r.removed = h5::has_attribute(g, "particles_removed") ? static_cast<std::size_t>(h5::read_int_attribute(g, "particles_removed")) : 0;
  r.coupling_interval = h5::has_attribute(g, "coupling_interval") ? h5::read_int_attribute(g, "coupling_interval") : 0;
  r.face_before = attribute_or(g, "face_angle_before", kNaN);
  r.face_after = attribute_or(g, "face_angle_after", kNaN);
  // total_wall_seconds counts the last session only: a resumed run takes the driver's sum.
  r.wall = r.resumed && std::isfinite(r.logged_wall) ? r.logged_wall : r.wall_attribute;
  if (h5::exists(f, "/fluid")) {
    auto fl = h5::open_group(f, "/fluid");
    const long nx = static_cast<long>(h5::read_int_attribute(fl, "nx")), ny = static_cast<long>(h5::read_int_attribute(fl, "ny"));
    r.cell_x = attribute_or(fl, "spacing_x", kNaN);
    r.cell_y = attribute_or(fl, "spacing_y", kNaN);
    if (nx != r.nx || ny != r.ny)
      throw InputError(r.shake + ": its fluid grid is " + std::to_string(nx) + " x " + std::to_string(ny) + ", the manifest says " +
                       r.grid());
  } else {
    throw InputError(r.shake + " has no /fluid: the study runs shake-couple with the fluid on");
  }
  {
    DemSystem sys;
    read_state(r.initial, sys, {"consolidate"});
    r.surface0 = surface_of(sys.particles, bins);
  }
  r.toe_x = read_slope(r.initial).toe().x;
  double run_model = runout_of(r.surface, r.surface0, bins, r.toe_x, d50, r.runout_at_wall);
  r.runout = run_model * r.N;
}

// RMS over bins finite in both, and the largest difference (model m).
void profile_difference(const std::vector<double>& a, const std::vector<double>& b, double& rms, double& mx) {
  double s = 0;
  std::size_t n = 0;
  mx = 0;
  for (std::size_t k = 0; k < a.size(); ++k)
    if (std::isfinite(a[k]) && std::isfinite(b[k])) {
      const double d = a[k] - b[k];
      s += d * d;
      mx = std::max(mx, std::fabs(d));
      ++n;
    }
  rms = n ? std::sqrt(s / static_cast<double>(n)) : kNaN;
  if (!n) mx = kNaN;
}

struct Spread {
  std::size_t seeds = 0;
  double runout = kNaN;            // (max - min)/mean
  double profile = kNaN;           // RMS deviation from the seeds' mean over H
  double profile_pairwise = kNaN;  // RMS of the pairwise differences over H
  double initial_pairwise = kNaN;  // the same of the seeds' initial surfaces (their packings)
  double runout_mean = kNaN;       // prototype m
  std::vector<int> seed_list;
};

Spread seed_spread(const std::vector<const Run*>& at_default, double H) {
  Spread s;
  s.seeds = at_default.size();
  for (const Run* r : at_default) s.seed_list.push_back(r->seed);
  if (s.seeds < 2) return s;
  double mx = -1e300, mn = 1e300, mean = 0;
  for (const Run* r : at_default) {
    mx = std::max(mx, r->runout);
    mn = std::min(mn, r->runout);
    mean += r->runout / static_cast<double>(s.seeds);
  }
  s.runout_mean = mean;
  s.runout = mean > 0 ? (mx - mn) / mean : kNaN;
  const std::size_t nb = at_default.front()->surface.size();
  double dev2 = 0, pair2 = 0, init2 = 0;
  std::size_t ndev = 0, npair = 0, ninit = 0;
  for (std::size_t k = 0; k < nb; ++k)
    for (std::size_t i = 0; i < s.seeds; ++i)
      for (std::size_t j = i + 1; j < s.seeds; ++j) {
        const double a = at_default[i]->surface0[k], b = at_default[j]->surface0[k];
        if (!std::isfinite(a) || !std::isfinite(b)) continue;
        init2 += (a - b) * (a - b);
        ++ninit;
      }
  if (ninit) s.initial_pairwise = std::sqrt(init2 / static_cast<double>(ninit)) / H;
  for (std::size_t k = 0; k < nb; ++k) {
    bool all = true;
    double m = 0;
    for (const Run* r : at_default) {
      all = all && std::isfinite(r->surface[k]);
      m += r->surface[k] / static_cast<double>(s.seeds);
    }
    if (!all) continue;
    for (std::size_t i = 0; i < s.seeds; ++i) {
      const double d = at_default[i]->surface[k] - m;
      dev2 += d * d;
      ++ndev;
      for (std::size_t j = i + 1; j < s.seeds; ++j) {
        const double p = at_default[i]->surface[k] - at_default[j]->surface[k];
        pair2 += p * p;
        ++npair;
      }
    }
  }
  if (ndev) s.profile = std::sqrt(dev2 / static_cast<double>(ndev)) / H;
  if (npair) s.profile_pairwise = std::sqrt(pair2 / static_cast<double>(npair)) / H;
  return s;
}

// ---- the outputs -----------------------------------------------------------------------------
std::string run_label(const Run& r) {
  if (r.role == "seed") return "default, seed " + std::to_string(r.seed);
  if (r.role == "reference") return "reference";
  return r.role;
}

void write_plots(const std::vector<Run>& runs, const Spread& sp, const Bins& bins, const std::string& out) {
  figures::Table t;
  std::vector<double> factor, wall, ep, er, R, emax, nx, ny, seed, def, ref, res, dtv;
  for (const Run& r : runs) {
    factor.push_back(r.factor);
    wall.push_back(r.wall);
    // The reference's own errors are zero: NaN keeps it off the log axes.
    ep.push_back(r.is_reference() ? kNaN : r.profile_error);
    er.push_back(r.is_reference() || !(r.runout_error > 0) ? kNaN : r.runout_error);
    R.push_back(r.runout);
    emax.push_back(r.is_reference() ? kNaN : r.profile_max_error);
    nx.push_back(static_cast<double>(r.nx));
    ny.push_back(static_cast<double>(r.ny));
    seed.push_back(r.seed);
    def.push_back(r.is_default() ? 1.0 : 0.0);
    ref.push_back(r.is_reference() ? 1.0 : 0.0);
    res.push_back(r.resumed ? 1.0 : 0.0);
    dtv.push_back(r.dt);
  }
  t.add("time_step_factor", factor);          // 1
  t.add("wall_s", wall);                      // 2
  t.add("profile_error", ep);                 // 3
  t.add("runout_error", er);                  // 4
  t.add("runout_prototype_m", R);             // 5
  t.add("profile_max_error", emax);           // 6
  t.add("fluid_nx", nx);                      // 7
  t.add("fluid_ny", ny);                      // 8
  t.add("seed", seed);                        // 9
  t.add("is_default", def);                   // 10
  t.add("is_reference", ref);                 // 11
  t.add("resumed", res);                      // 12
  t.add("dt_model_s", dtv);                   // 13
  std::vector<double> dtf;
  for (const Run& r : runs) dtf.push_back(r.fluid_step());
  t.add("fluid_step_model_s", dtf);           // 14
  figures::write_csv(out + "/e-slope.csv", t);
  // Seed 1's resolutions and the other seeds, apart, for their styles.
  auto subset = [&](auto keep) {
    figures::Table s;
    for (std::size_t c = 0; c < t.columns.size(); ++c) {
      std::vector<double> v;
      for (std::size_t r = 0; r < runs.size(); ++r)
        if (keep(runs[r])) v.push_back(t.columns[c][r]);
      s.add(t.names[c], v);
    }
    return s;
  };
  figures::write_csv(out + "/e-slope-default.csv", subset([](const Run& r) { return r.is_default(); }));
  figures::write_csv(out + "/e-slope-resolutions.csv", subset([](const Run& r) { return r.role != "seed"; }));
  figures::write_csv(out + "/e-slope-seeds.csv", subset([](const Run& r) { return r.role == "seed"; }));
  double wmin = 1e300, wmax = 0;
  for (const Run& r : runs)
    if (r.wall > 0) { wmin = std::min(wmin, r.wall); wmax = std::max(wmax, r.wall); }
  if (!(wmax > 0)) { wmin = 1; wmax = 10; }
  figures::Table band;
  band.add("wall_s", {wmin / 1.6, wmax * 1.6});
  band.add("profile_seed_spread", {sp.profile, sp.profile});
  band.add("profile_seed_pairwise", {sp.profile_pairwise, sp.profile_pairwise});
  band.add("runout_seed_spread", {sp.runout, sp.runout});
  figures::write_csv(out + "/e-slope-spread.csv", band);

  figures::Plot plot;
  plot.png = "e-slope.png";
  plot.title = "(e) demo slope: final surface and runout error against the reference, vs wall time";
  plot.xlabel = "wall time of shake-couple [s] (" + std::to_string(runs.front().threads) + " thread(s))";
  plot.ylabel = "error against the reference";
  plot.width = 1100;
  plot.height = 760;
  plot.extra = {"set logscale xy", "set format x '10^{%L}'", "set format y '10^{%L}'", "set key below box",
                "set offsets graph 0.05, graph 0.05, graph 0.1, graph 0.1",
                "set label 1 'time\\_step\\_factor beside each point' at graph 0.02, graph 0.04 left font ',9'"};
  if (std::isfinite(sp.profile))
    plot.extra.push_back("set object 1 rect from graph 0, graph 0 to graph 1, first " + fmt("%.6g", sp.profile) +
                         " fc rgb '#1f77b4' fs transparent solid 0.10 noborder behind");
  if (std::isfinite(sp.runout) && sp.runout > 0)
    plot.extra.push_back("set object 2 rect from graph 0, graph 0 to graph 1, first " + fmt("%.6g", sp.runout) +
                         " fc rgb '#ff7f0e' fs transparent solid 0.10 noborder behind");
  auto series = [](const std::string& csv, int x, int y, const std::string& title, const std::string& style) {
    figures::Series s;
    s.csv = csv;
    s.x = x;
    s.y = y;
    s.title = title;
    s.style = style;
    return s;
  };
  plot.series.push_back(series("e-slope-resolutions.csv", 2, 3, "profile: RMS(y_s - y_{s,ref})/H", "linespoints lw 2 pt 7 ps 1.3 lc rgb '#1f77b4'"));
  plot.series.push_back(series("e-slope-resolutions.csv", 2, 4, "runout: |R - R_{ref}|/R_{ref}", "linespoints lw 2 pt 5 ps 1.3 dt 2 lc rgb '#ff7f0e'"));
  figures::Series lab;
  lab.csv = "e-slope-resolutions.csv";
  lab.columns = "2:3:(sprintf('%g', $1))";
  lab.style = "labels offset 1.5,0.9 font ',9'";
  plot.series.push_back(lab);
  if (!sp.seed_list.empty() && sp.seeds >= 2) {
    plot.series.push_back(series("e-slope-seeds.csv", 2, 3, "profile, seeds 2, 3 (default) against the seed-1 reference",
                                 "points pt 6 ps 1.6 lw 2 lc rgb '#1f77b4'"));
    plot.series.push_back(series("e-slope-seeds.csv", 2, 4, "runout, seeds 2, 3 against the seed-1 reference",
                                 "points pt 4 ps 1.6 lw 2 lc rgb '#ff7f0e'"));
    if (std::isfinite(sp.profile))
      plot.series.push_back(series("e-slope-spread.csv", 1, 2, "profile seed spread (RMS from the seeds' mean)/H", "lines lw 2 lc rgb '#1f77b4'"));
    if (std::isfinite(sp.profile_pairwise))
      plot.series.push_back(series("e-slope-spread.csv", 1, 3, "profile seed spread, pairwise RMS/H (noise of a two-run difference)",
                                   "lines lw 1.5 dt 3 lc rgb '#1f77b4'"));
    if (std::isfinite(sp.runout) && sp.runout > 0)
      plot.series.push_back(series("e-slope-spread.csv", 1, 4, "runout seed spread (max - min)/mean", "lines lw 2 lc rgb '#ff7f0e'"));
  }
  plot.series.push_back(series("e-slope-default.csv", 2, 3, "default setting (0.2, the demo's grid)", "points pt 6 ps 3.5 lw 3 lc rgb 'red'"));
  plot.series.push_back(series("e-slope-default.csv", 2, 4, "", "points pt 6 ps 3.5 lw 3 lc rgb 'red'"));
  figures::write_gnuplot_script(out + "/e-slope.gp", plot);
  if (!figures::run_gnuplot(out + "/e-slope.gp"))
    std::fprintf(stderr, "slope-accuracy: gnuplot failed or missing for e-slope (see e-slope.gp.log)\n");

  // The surfaces, prototype m.
  figures::Table prof;
  std::vector<double> xs;
  for (std::size_t k = 0; k < bins.n; ++k) xs.push_back(bins.centre(k) * runs.front().N);
  prof.add("x_prototype_m", xs);
  const Run* reference = nullptr;
  for (const Run& r : runs)
    if (r.is_reference()) reference = &r;
  auto scaled = [&](const std::vector<double>& v, double N) {
    std::vector<double> o;
    for (double y : v) o.push_back(y * N);
    return o;
  };
  prof.add("initial_seed1", scaled(reference->surface0, reference->N));
  figures::Plot pp;
  pp.png = "e-slope-profiles.png";
  pp.title = "(e) demo slope: surface y_s (top of the disks, bins of 2 d_{50}) at the end of each run";
  pp.xlabel = "x [m, prototype]";
  pp.ylabel = "y_s [m, prototype, above the base]";
  pp.width = 1100;
  pp.height = 720;
  pp.extra = {"set key below box"};
  {
    figures::Series s;
    s.csv = "e-slope-profiles.csv";
    s.x = 1;
    s.y = 2;
    s.title = "initial (seed 1)";
    s.style = "lines lw 3 lc rgb 'black'";
    pp.series.push_back(s);
  }
  int col = 3;
  for (const Run& r : runs) {
    std::string name = "s" + std::to_string(r.seed) + "_f" + fmt("%g", r.factor) + "_" + std::to_string(r.nx) + "x" + std::to_string(r.ny);
    prof.add(name, scaled(r.surface, r.N));
    figures::Series s;
    s.csv = "e-slope-profiles.csv";
    s.x = 1;
    s.y = col++;
    s.title = run_label(r) + " (" + fmt("%g", r.factor) + ", " + r.grid() + ")";
    s.style = r.is_reference() ? "lines lw 2.5 lc rgb 'red'" : (r.role == "seed" ? "lines lw 1.2 dt 2" : "lines lw 1.5");
    pp.series.push_back(s);
  }
  figures::write_csv(out + "/e-slope-profiles.csv", prof);
  figures::write_gnuplot_script(out + "/e-slope-profiles.gp", pp);
  if (!figures::run_gnuplot(out + "/e-slope-profiles.gp"))
    std::fprintf(stderr, "slope-accuracy: gnuplot failed or missing for e-slope-profiles (see e-slope-profiles.gp.log)\n");
}

// "<what> <err>, <err/spread> (times) the <spread_name>: <verdict>" for one measure.
std::string judged(const std::string& what, double err, double spread, const std::string& spread_name) {
  if (!std::isfinite(err)) return what + " not comparable (the reference has no runout beyond one d50)";
  std::string s = what + " " + sci(err);
  if (!std::isfinite(spread) || spread <= 0) return s;
  const double q = err / spread;
  if (q < 0.7) return s + ", " + fmt("%.2g", q) + " of the " + spread_name + ": noise";
  if (q <= 1.5) return s + ", " + fmt("%.2g", q) + " times the " + spread_name + ": not distinguishable from noise";
  return s + ", " + fmt("%.2g", q) + " times the " + spread_name + ": a resolution error";
}
// Within the noise: at most 1.5 times the spread (an unknown measure does not count against).
bool within_noise(const Run& r, const Spread& sp) {
  const bool p = !std::isfinite(r.profile_error) || r.profile_error <= 1.5 * sp.profile_pairwise;
  const bool q = !std::isfinite(r.runout_error) || !std::isfinite(sp.runout) || r.runout_error <= 1.5 * sp.runout;
  return p && q;
}

std::string markdown(const std::vector<Run>& runs, const Spread& sp, const Bins& bins, double d50, double H,
                     const std::vector<Prep>& preps, const std::string& rel) {
  const Run* ref = nullptr;
  const Run* def = nullptr;
  for (const Run& r : runs) {
    if (r.is_reference()) ref = &r;
    if (r.is_default()) def = &r;
  }
  const double N = ref->N;
  std::ostringstream s;
  s << "## (e) The demo slope: final surface profile and runout against the time step and the fluid grid\n\n"
    << "Written by `slope-accuracy` (`make -f Makefile.cases slope-accuracy`: bench/slope-accuracy.sh runs the demo's "
       "shake-couple stage at each resolution, bench/slope_accuracy.cpp measures). The demo slope (pipelines/demo.toml, "
    << ref->disks << " disks, N = " << fmt("%g", N) << ") is shaken with the fluid by the study's input for "
    << fmt("%.4g", ref->duration) << " s prototype (at 100 s the demo's slide has made almost all its runout: the disk C has "
       "220 of its 225 m), from the same consolidated state per seed, at four resolutions for seed 1 and at the default "
       "one for the other seeds (seed = the deposit's; each seed is its own deposit, carve and consolidation). Reference: "
       "seed 1 at time_step_factor " << fmt("%g", ref->factor) << " and the fluid grid " << ref->grid()
    << ". The fluid step is n_c dt with n_c = floor(max_fluid_step/dt): it stays near max_fluid_step while the DEM step "
       "shrinks (";
  for (std::size_t k = 0; k < runs.size(); ++k)
    if (runs[k].role != "seed")
      s << (k ? ", " : "") << fmt("%g", runs[k].factor) << ": dt " << fmt("%.3g", runs[k].dt) << " s, n_c "
        << runs[k].coupling_interval << ", dt_f " << fmt("%.3g", runs[k].fluid_step()) << " s";
  s << "; model seconds), so a resolution here is the DEM step and the fluid cells.\n\n"
    << "Measures: the final surface y_s(x) is the top of the disks (max y + r) in " << bins.n << " bins of "
    << fmt("%.1f", bins.width() * N) << " m (about 2 d50, d50 = " << fmt("%.4g", d50 * 1e3) << " mm model) from wall to "
       "wall; the profile error is the RMS over the bins of y_s - y_s,ref over the slope height H = "
    << fmt("%g", H * N) << " m (crest - toe). The runout R is the farthest x beyond the initial toe (x = "
    << fmt("%.4g", ref->toe_x * N) << " m) where the final surface departs from the initial one by more than one d50 "
       "(interpolated between bin centres), minus the toe x; the runout error is abs(R - R_ref)/R_ref. A slide is chaotic: "
       "the seeds at the default resolution give the spread against which an error is to be read, for the runout "
       "(max - min)/mean, for the profile the RMS of the seeds' profiles about their mean over H (an error between two "
       "independent runs, such as a run against the reference, is noise up to the pairwise RMS, sqrt(3) times that for "
       "three seeds). Wall time: shake-couple's own (`/results/shake-couple total_wall_seconds`, summed over sessions "
       "for a resumed run) on " << ref->threads << " thread(s) of a shared machine; indicative.\n\n";
  s << "| run | time_step_factor | fluid grid nx x ny (cell, m prototype) | seed | wall time [s] | profile error RMS(y_s - y_s,ref)/H "
       "| runout R [m, prototype] | runout error abs(R - R_ref)/R_ref | seed spread (profile; runout) |\n"
    << "| --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
  std::string seeds_text;
  for (int k : sp.seed_list) seeds_text += (seeds_text.empty() ? "" : ", ") + std::to_string(k);
  for (const Run& r : runs) {
    const std::string cell = r.grid() + " (" + fmt("%.0f", r.cell_x * r.N) + " x " + fmt("%.0f", r.cell_y * r.N) + ")";
    s << "| " << run_label(r) << (r.is_default() ? " **(default)**" : "") << " | " << fmt("%g", r.factor)
      << (r.note.empty() || r.note == "-" ? "" : " (" + r.note + ")") << " | " << cell << " | " << r.seed << " | "
      << g4(r.wall) << (r.resumed ? " (resumed)" : "") << " | "
      << (r.is_reference() ? std::string("(reference)") : sci(r.profile_error)) << " | " << fmt("%.1f", r.runout)
      << (r.runout_at_wall ? " (at the wall)" : "") << " | "
      << (r.is_reference() ? std::string("(reference)") : sci(r.runout_error)) << " | ";
    if (r.is_default())
      s << (sp.seeds >= 2 ? sci(sp.profile) + "; " + sci(sp.runout) + " (seeds " + seeds_text + ")"
                          : std::string("one seed: not measured"));
    else
      s << "-";
    s << " |\n";
  }
  s << "\n";
  if (sp.seeds >= 2)
    s << "The seed rows' errors are against the seed-1 reference: the difference of another realisation. Pairwise RMS of the seeds' profiles over H: " << sci(sp.profile_pairwise) << "; mean runout over the seeds "
      << fmt("%.1f", sp.runout_mean) << " m.";
  s << (sp.seeds >= 2 ? " " : "") << "Data: `" << rel << "/e-slope.csv` (and `e-slope-profiles.csv`, the surfaces).\n\n"
    << "![(e) demo slope: profile and runout error against wall time](" << rel << "/e-slope.png)\n\n"
    << "![(e) demo slope: the final surfaces](" << rel << "/e-slope-profiles.png)\n\n";
  // Reading.
  const std::string pn = "seeds' pairwise RMS", rn = "seed spread";
  const bool spread = sp.seeds >= 2;
  s << "Reading: ";
  if (spread)
    s << "The seeds at the default resolution differ by " << sci(sp.profile) << " in the profile (about their mean; pairwise "
      << sci(sp.profile_pairwise) << ") and by " << sci(sp.runout) << " in the runout (mean R " << fmt("%.1f", sp.runout_mean)
      << " m). Their initial surfaces, different packings carved alike, already differ by " << sci(sp.initial_pairwise)
      << " (pairwise RMS over H): that much of the profile spread is the packing's roughness at the grain scale, not the "
         "slide's chaos, while seed 1's runs all start from the same packing. ";
  if (spread) {
    // A seed without runout stood through the input: the runout spread is then that between a slope
    // that slides and one that stands (a marginal slope), not a scatter about one outcome.
    std::vector<int> stood, slid;
    for (const Run& r : runs)
      if (r.at_default_resolution()) (r.runout > 0 ? slid : stood).push_back(r.seed);
    if (!stood.empty() && !slid.empty()) {
      auto list = [](const std::vector<int>& v) {
        std::string t;
        for (std::size_t k = 0; k < v.size(); ++k) t += (k ? (k + 1 == v.size() ? " and " : ", ") : "") + std::to_string(v[k]);
        return t;
      };
      s << "**Seed" << (stood.size() > 1 ? "s " : " ") << list(stood) << (stood.size() > 1 ? " do" : " does")
        << " not slide at all** (no runout beyond one d50) while seed" << (slid.size() > 1 ? "s " : " ") << list(slid)
        << (slid.size() > 1 ? " slide" : " slides") << ": the demo slope is marginal (docs/calibration.md, \"The demo is "
           "marginal\"), so the runout spread is that between a slope that fails and one that stands, and whether one run "
           "of the demo slides at all is less certain than anything the resolution changes. ";
    }
  }
  if (!spread)
    s << "With one seed the spread was not measured, so the errors below cannot be told from noise. ";
  for (const Run& r : runs) {
    if (r.role != "default" && r.role != "coarse" && r.role != "fine") continue;
    s << "At " << fmt("%g", r.factor) << " with " << r.grid()
      << (r.is_default() ? " (the default" : r.role == "coarse" ? " (coarser" : " (finer");
    if (!r.is_default() && def && def->wall > 0) s << ", " << fmt("%.2g", r.wall / def->wall) << " times the default's wall time";
    s << "; R = " << fmt("%.1f", r.runout) << " m against the reference's " << fmt("%.1f", ref->runout) << " m): "
      << judged("profile error", r.profile_error, sp.profile_pairwise, pn) << "; "
      << judged("runout error", r.runout_error, sp.runout, rn) << ". ";
  }
  if (def && ref && def->wall > 0) s << "The reference cost " << fmt("%.2g", ref->wall / def->wall) << " times the default. ";
  if (def && spread) {
    const Run* coarse = nullptr;
    for (const Run& r : runs)
      if (r.role == "coarse") coarse = &r;
    if (within_noise(*def, sp)) {
      s << "At the default the resolution error is within the noise: a finer step or grid buys nothing measurable in "
           "where the demo's slide ends, and one run's final profile and runout are uncertain by the seed spread whatever "
           "the resolution.";
      if (coarse)
        s << (within_noise(*coarse, sp) ? " The coarse run stays within it too, at " : " The coarse run leaves it, at ")
          << fmt("%.2g", def->wall > 0 ? coarse->wall / def->wall : kNaN) << " times the cost.";
    } else {
      s << "The default's error stands above the seed spread: the final profile or runout depends on the resolution, and "
           "a finer step or grid than the default changes where the slide ends.";
    }
    s << " Three seeds give a rough spread (the range of three samples is itself uncertain by tens of per cent), and the "
         "reference refines the step and the grid together, so the table does not say which of the two an error comes from.";
  }
  s << "\n\n";
  // Cost.
  double shake_total = 0, prep_total = 0;
  for (const Run& r : runs)
    if (std::isfinite(r.wall)) shake_total += r.wall;
  for (const Prep& p : preps) prep_total += p.seconds;
  s << "Cost of this study on this machine: the shake-couple runs " << fmt("%.4g", shake_total) << " s of wall time together";
  if (!preps.empty()) {
    s << ", the preparation of the seeds' slopes (deposit to consolidate) " << fmt("%.4g", prep_total) << " s (";
    for (std::size_t k = 0; k < preps.size(); ++k)
      s << (k ? "; " : "") << "seed " << preps[k].seed << ": " << (preps[k].note.empty() ? fmt("%.4g s", preps[k].seconds) : preps[k].note);
    s << ")";
  }
  s << ".\n";
  return s.str();
}

// ---- modes ----------------------------------------------------------------------------------
int analyse(const std::string& manifest, const std::string& out, double d50_override) {
  std::vector<Run> runs;
  std::vector<Prep> preps;
  read_manifest(manifest, runs, preps);
  Run* ref = nullptr;
  for (Run& r : runs)
    if (r.is_reference()) {
      if (ref) throw InputError("slope-accuracy: the manifest has two reference runs");
      ref = &r;
    }
  if (!ref) throw InputError("slope-accuracy: the manifest has no run with role=reference");
  // Order: seed 1's resolutions from coarse to fine, then the other seeds.
  auto rank = [](const Run& r) {
    const char* order[] = {"coarse", "default", "fine", "reference", "seed"};
    for (int k = 0; k < 5; ++k)
      if (r.role == order[k]) return k;
    return 5;
  };
  std::stable_sort(runs.begin(), runs.end(), [&](const Run& a, const Run& b) {
    return rank(a) != rank(b) ? rank(a) < rank(b) : a.seed < b.seed;
  });
  for (Run& r : runs)
    if (r.is_reference()) ref = &r;
  // Bins and scales from the reference's input.
  const SlopeGeometry slope = read_slope(ref->initial);
  const double H = slope.params.crest_height - slope.params.toe_height;
  if (!(H > 0)) throw InputError(ref->initial + ": /slope has crest_height <= toe_height");
  double d50 = d50_override;
  if (!(d50 > 0)) {
    DemSystem sys;
    read_state(ref->initial, sys, {"consolidate"});
    std::vector<double> d(sys.particles.radius);
    if (d.empty()) throw InputError(ref->initial + " holds no disks");
    std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
    d50 = 2.0 * d[d.size() / 2];
  }
  Bins bins;
  bins.x0 = slope.x_left;
  bins.x1 = slope.x_right;
  bins.n = std::max<std::size_t>(1, static_cast<std::size_t>(std::llround((bins.x1 - bins.x0) / (2.0 * d50))));
  for (Run& r : runs) {
    load_run(r, bins, d50);
    std::printf("slope-accuracy: %-22s factor %-5g grid %-9s seed %d: %zu disks, %.4g s prototype, dt %.3e s, wall %.1f s%s, "
                "runout %.1f m%s\n",
                run_label(r).c_str(), r.factor, r.grid().c_str(), r.seed, r.disks, r.duration, r.dt, r.wall,
                r.resumed ? " (resumed)" : "", r.runout, r.runout_at_wall ? " (at the wall)" : "");
  }
  // A run ends at the step nearest its duration: the runs agree to within a step of the coarsest.
  for (const Run& r : runs)
    if (std::fabs(r.duration - ref->duration) > 1.01 * std::max(r.dt, ref->dt) * r.N + 1e-9 * ref->duration)
      throw InputError("slope-accuracy: " + r.shake + " ran " + fmt("%g", r.duration) + " s prototype, the reference " +
                       fmt("%g", ref->duration) + " s: every run must have the same duration");
  for (Run& r : runs) {
    double rms = 0, mx = 0;
    profile_difference(r.surface, ref->surface, rms, mx);
    r.profile_error = rms / H;
    r.profile_max_error = mx / H;
    r.runout_error = ref->runout > 0 ? std::fabs(r.runout - ref->runout) / ref->runout : kNaN;
  }
  std::vector<const Run*> at_default;
  std::set<int> seeds_seen;
  for (const Run& r : runs)
    if (r.at_default_resolution() && seeds_seen.insert(r.seed).second) at_default.push_back(&r);
  const Spread sp = seed_spread(at_default, H);
  fs::create_directories(out);
  write_plots(runs, sp, bins, out);
  const std::string rel = fs::path(out).filename().string();
  const std::string md = markdown(runs, sp, bins, d50, H, preps, rel);
  write_text_atomic(out + "/e-slope.md", md);
  std::printf("slope-accuracy: seeds at the default %zu: profile spread %s (pairwise %s), runout spread %s\n", sp.seeds,
              sci(sp.profile).c_str(), sci(sp.profile_pairwise).c_str(), sci(sp.runout).c_str());
  for (const Run& r : runs)
    std::printf("slope-accuracy: %-22s wall %8.1f s  profile error %s  runout %.1f m  runout error %s\n", run_label(r).c_str(),
                r.wall, r.is_reference() ? "(reference)" : sci(r.profile_error).c_str(), r.runout,
                r.is_reference() ? "(reference)" : sci(r.runout_error).c_str());
  std::printf("slope-accuracy: wrote %s/e-slope.{csv,gp,png,md} and e-slope-profiles.{csv,gp,png}\n", out.c_str());
  return 0;
}

// Replaces the marked section of doc (or the "Not run" section: from its heading to the next "## "
// heading or the "Total bench wall time" line) by the section file, between markers.
int splice(const std::string& doc, const std::string& section) {
  std::string text = read_text(doc);
  std::string body = read_text(section);
  while (!body.empty() && body.back() == '\n') body.pop_back();
  const std::string block = std::string(kBegin) + "\n" + body + "\n" + kEnd;
  const auto b = text.find("<!-- slope-accuracy: begin");
  if (b != std::string::npos) {
    const auto e = text.find(kEnd, b);
    if (e == std::string::npos) throw InputError(doc + ": a slope-accuracy begin marker without its end marker");
    text.replace(b, e + std::string(kEnd).size() - b, block);
  } else {
    const auto h = text.find(kNotRunHeading);
    if (h == std::string::npos)
      throw InputError(doc + " has neither the slope-accuracy markers nor the section '" + kNotRunHeading + "'");
    std::size_t end = text.size();
    for (const char* stop : {"\n## ", "\nTotal bench wall time"}) {
      const auto p = text.find(stop, h + 1);
      if (p != std::string::npos) end = std::min(end, p + 1);
    }
    std::string tail = text.substr(end);
    text = text.substr(0, h) + block + "\n\n" + tail;
  }
  write_text_atomic(doc, text);
  std::printf("slope-accuracy: %s now holds %s\n", doc.c_str(), section.c_str());
  return 0;
}

// Exit 0 if state is the consolidate (1000 g) output of the demo pipeline run with the case file
// as it is now and a deposit of the given seed; 3 otherwise (the reason on stdout).
int check_input(const std::string& state, const std::string& config, long seed) {
  auto no = [&](const std::string& why) {
    std::printf("slope-accuracy: %s does not match (%s)\n", state.c_str(), why.c_str());
    return 3;
  };
  if (!fs::exists(state)) return no("no such file");
  const std::string want = read_text(config);
  DemSystem sys;
  StateFile sf;
  try {
    sf = read_state(state, sys, {"consolidate"});
  } catch (const std::exception& e) {
    return no(e.what());
  }
  std::vector<std::string> stages;
  for (const auto& p : sf.provenance) stages.push_back(p.stage.empty() ? p.tool : p.stage);
  const std::vector<std::string> expect{"deposit", "carve-slope", "consolidate", "consolidate"};
  if (stages != expect) {
    std::string got;
    for (const auto& s : stages) got += (got.empty() ? "" : ", ") + s;
    return no("its stages are " + got + ", not deposit, carve-slope, consolidate, consolidate");
  }
  for (const auto& p : sf.provenance) {
    if (p.status != "ok") return no(p.stage + " ended with status '" + p.status + "'");
    if (p.config != want) return no(p.stage + " ran with another text of " + config);
  }
  if (sf.provenance[2].command.find("--section consolidate-500g") == std::string::npos)
    return no("its first consolidate did not run the consolidate-500g section");
  if (sf.provenance[3].command.find("--section") != std::string::npos) return no("its second consolidate ran another section");
  long used = 1;
  for (const auto& e : case_section_entries(want, "deposit", config))
    if (e.key == "seed") used = std::stol(e.value);
  const std::string& cmd = sf.provenance[0].command;
  const auto k = cmd.find("--seed");
  if (k != std::string::npos) {
    std::string rest = cmd.substr(k + 6);
    const auto v = rest.find_first_not_of(" =");
    if (v != std::string::npos) used = std::stol(rest.substr(v));
  }
  if (used != seed) return no("its deposit used seed " + std::to_string(used));
  std::printf("slope-accuracy: %s matches (%s, seed %ld)\n", state.c_str(), config.c_str(), seed);
  return 0;
}

void usage(FILE* f) {
  std::fprintf(f,
               "slope-accuracy --manifest FILE --out DIR [--d50 M]   the demo slope's profile and runout error against wall "
               "time (docs/accuracy.md, (e))\n"
               "slope-accuracy --splice DOC --section FILE           put FILE into DOC's slope-accuracy section\n"
               "slope-accuracy --check-input STATE --config CASE --seed K   exit 0 if STATE is CASE's consolidate output of seed K\n");
}

}  // namespace

int main(int argc, char** argv) {
  std::string manifest, out = "accuracy-data", doc, section, state, config;
  double d50 = 0;
  long seed = 1;
  try {
    for (int i = 1; i < argc; ++i) {
      const std::string a = argv[i];
      auto value = [&]() -> std::string {
        if (i + 1 >= argc) throw InputError("slope-accuracy: " + a + " needs a value");
        return argv[++i];
      };
      if (a == "--manifest") manifest = value();
      else if (a == "--out") out = value();
      else if (a == "--d50") d50 = std::stod(value());
      else if (a == "--splice") doc = value();
      else if (a == "--section") section = value();
      else if (a == "--check-input") state = value();
      else if (a == "--config") config = value();
      else if (a == "--seed") seed = std::stol(value());
      else if (a == "--help" || a == "-h") {
        usage(stdout);
        return 0;
      } else {
        usage(stderr);
        std::fprintf(stderr, "slope-accuracy: unknown option %s\n", a.c_str());
        return 2;
      }
    }
    if (!state.empty()) {
      if (config.empty()) throw InputError("slope-accuracy: --check-input needs --config");
      return check_input(state, config, seed);
    }
    if (!doc.empty()) {
      if (section.empty()) throw InputError("slope-accuracy: --splice needs --section");
      return splice(doc, section);
    }
    if (manifest.empty()) {
      usage(stderr);
      return 2;
    }
    return analyse(manifest, out, d50);
  } catch (const InputError& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "slope-accuracy: %s\n", e.what());
    return 1;
  }
}
