#include "io/postprocess.hpp"

#include <hdf5.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <unordered_map>

#include "core/error.hpp"
#include "io/figures.hpp"
#include "io/hdf5.hpp"
#include "io/state_file.hpp"
#include "scene/biaxial.hpp"  // Fig 12: the biaxial figure code lives beside the tests that make the data
#include "scene/lockin.hpp"   // the lock-in profile's travel-time shear speed

namespace mhslide::post {

namespace fs = std::filesystem;
using figures::Multiplot;
using figures::Plot;
using figures::Series;
using figures::Table;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kKPa = 1e-3;  // Pa -> kPa

std::string fmt(const char* f, double v) {
  char b[96];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

// Text for gnuplot's enhanced mode: underscores, carets and braces literal.
std::string enh(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '_' || c == '^' || c == '{' || c == '}' || c == '@' || c == '&' || c == '~') o += '\\';
    o += c;
  }
  return o;
}

// A readable time: "12.0 s", "0.0450 s".
std::string fmt_time(double t) {
  const double a = std::abs(t);
  if (a == 0) return "0 s";
  if (a >= 100) return fmt("%.0f s", t);
  if (a >= 1) return fmt("%.2f s", t);
  return fmt("%.3g s", t);
}

template <class T>
std::vector<T> optional_1d(hid_t f, const std::string& path) {
  return h5::exists(f, path) ? h5::read_1d<T>(f, path) : std::vector<T>{};
}

// Any-rank dataset as a flat array of doubles (C order), with its dimensions.
std::vector<double> read_flat(hid_t f, const std::string& path, std::vector<hsize_t>& dims) {
  dims = h5::shape(f, path);
  h5::Handle ds(H5Dopen2(f, path.c_str(), H5P_DEFAULT), H5Dclose);
  if (!ds.valid()) throw InputError(h5::file_name(f) + ": cannot open dataset " + path);
  std::size_t n = 1;
  for (auto d : dims) n *= static_cast<std::size_t>(d);
  std::vector<double> v(n);
  if (n > 0 && H5Dread(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) < 0)
    throw InputError(h5::file_name(f) + ": cannot read dataset " + path + " as numbers");
  return v;
}

std::string file_stem(const std::string& path) { return fs::path(path).stem().string(); }

// ---- rendering -----------------------------------------------------------------------------

template <class P>
void render(Output& out, const std::string& stem, const P& plot) {
  const std::string gp = out.folder + "/" + stem + ".gp";
  figures::write_gnuplot_script(gp, plot);
  out.figures.push_back(figures::image_name(plot.png));
  if (!figures::gnuplot_available()) return;
  if (figures::run_gnuplot(gp)) {
    ++out.rendered;
  } else {
    ++out.failed;
    out.note("gnuplot failed on " + stem + ".gp (its messages are in " + stem + ".gp.log)");
  }
}

Plot plot(const std::string& stem, const std::string& title, const std::string& xlabel, const std::string& ylabel) {
  Plot p;
  p.png = stem + ".png";
  p.title = title;
  p.xlabel = xlabel;
  p.ylabel = ylabel;
  return p;
}

const char* kProtoTime = "time [s, prototype]";

// Palettes: sequential for speeds, diverging for pressures, light-to-dark red for F_M/W.
// Speeds: pale yellow at rest to dark blue (the bonds in black and the arrows in red stay visible).
const char* kSpeedPalette =
    "set palette defined (0 '#ffffd9', 0.25 '#c7e9b4', 0.5 '#41b6c4', 0.75 '#225ea8', 1 '#081d58')";
const char* kPressurePalette =
    "set palette defined (-1 '#2166ac', -0.5 '#67a9cf', 0 '#f7f7f7', 0.5 '#ef8a62', 1 '#b2182b')";
// On the log scale 1e-4..1: 0.01 at 0.5, 0.05 at 0.675, 0.1 at 0.75; blues below 0.01, pale to
// 0.05, orange to dark red above.
const char* kMagnusPalette =
    "set palette defined (0 '#eff3ff', 0.5 '#6baed6', 0.6 '#f0f0f0', 0.675 '#fdae6b', 0.75 '#e6550d', 0.9 '#a50f15', "
    "1 '#67000d')";
// Zone colours (linetype zone + 1).
const char* kZoneColours[] = {"#d8c69c", "#86c5a3", "#8cc084", "#e6a15c", "#b58bc9", "#d46a6a", "#7fc7c9", "#a0a0a0"};
const char* kZoneNames[] = {"ground", "MH-bearing layer"};
// Break modes (docs/state-format.md): colours and names.
const char* kModeColours[] = {"#000000", "#d62728", "#7b2cbf", "#ff7f0e", "#1f3fbf"};
const char* kModeNames[] = {"", "tension", "crushing", "shear-rolling (MH)", "shear (contact bond)"};

// The proto time column of a history, or null (with a note) if it has no time.
std::vector<double> proto_time(const History& h, const Scale& s) {
  std::vector<double> t;
  if (const auto* tm = h.find("time"))
    for (double v : *tm) t.push_back(s.time(v));
  return t;
}

// The extent (prototype m) of the snapshot's disks and the fluid grid.
struct Box {
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  void add(double x, double y) {
    x0 = std::min(x0, x);
    x1 = std::max(x1, x);
    y0 = std::min(y0, y);
    y1 = std::max(y1, y);
  }
  bool valid() const { return x1 > x0 && y1 > y0; }
  std::vector<std::string> ranges() const {
    if (!valid()) return {};
    const double mx = 0.01 * (x1 - x0), my = 0.01 * (y1 - y0);
    return {fmt("set xrange [%.9g:", x0 - mx) + fmt("%.9g]", x1 + mx), fmt("set yrange [%.9g:", y0 - my) + fmt("%.9g]", y1 + my)};
  }
};

Box snapshot_box(const Snapshot& snap, const Input& in, bool with_grid) {
  Box b;
  const Scale& s = in.scale;
  for (std::size_t k = 0; k < snap.size(); ++k) {
    b.add(s.length(snap.x[k] - snap.radius[k]), s.length(snap.y[k] - snap.radius[k]));
    b.add(s.length(snap.x[k] + snap.radius[k]), s.length(snap.y[k] + snap.radius[k]));
  }
  if (with_grid && in.grid.present && snap.has_fluid) {
    const Grid& g = in.grid;
    b.add(s.length(g.x0), s.length(g.y0));
    b.add(s.length(g.x0 + g.nx * g.dx), s.length(g.y0 + g.ny * g.dy));
  }
  return b;
}

// Map panels share these settings: equal scales, prototype metres, no grid lines.
std::vector<std::string> map_settings(const Box& box) {
  std::vector<std::string> e = {"unset grid", "set size ratio -1", "set style fill solid noborder",
                                "set key inside top right opaque box"};
  for (auto& r : box.ranges()) e.push_back(r);
  return e;
}

Series profile_series(const Input& in) {
  return {"slope_profile.csv", 1, 2, in.profile_x.empty() ? "" : "initial surface", "lines dt 2 lw 1.5 lc rgb '#000000'"};
}

std::string snapshot_title(const Snapshot& snap, const Scale& s) {
  const std::string n = fmt("N = %g", s.N);
  if (snap.group.empty()) return "final state, t = " + fmt_time(s.time(snap.time)) + " (prototype, " + n + ")";
  return "t = " + fmt_time(s.time(snap.time)) + " (prototype, " + n + "; model " + fmt("%.4g s)", snap.time);
}

// The top of a colour scale for values v >= 0: the largest, unless a few outliers (a disk thrown
// clear, a pressure spike in one cell) would wash out the rest; then the 99th percentile
// (clipped = true: values above it take the top colour).
double colour_top(std::vector<double> v, bool& clipped) {
  clipped = false;
  std::erase_if(v, [](double x) { return !std::isfinite(x); });
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double top = v.back(), p = v[static_cast<std::size_t>(0.99 * static_cast<double>(v.size() - 1))];
  if (p > 0 && p < 0.8 * top) {
    clipped = true;
    return p;
  }
  return top;
}

std::string particles_csv(const Snapshot& snap) { return snap.tag + "_particles.csv"; }

bool has_mh_bonds(const Snapshot& snap) {
  return snap.has_bonds && std::find(snap.bond_kind.begin(), snap.bond_kind.end(), 2) != snap.bond_kind.end();
}

// The first row of the stage's own breaks in the log (which runs across stages, each row timed by
// its stage's clock). The stage's rows are a tail of the log, in time order, inside the stage's
// clock window [t_lo, t_hi]; when the file says how many bonds broke in the stage (/results/
// consolidate, or the intact-bond counts at the ends of /history), the tail is that long.
std::size_t stage_start_of(const std::vector<double>& t, double t_lo, double t_hi, long counted) {
  const double tol = 1e-9 * std::max(1.0, std::abs(t_hi));
  std::size_t start = t.size();
  while (start > 0 && t[start - 1] >= t_lo - tol && t[start - 1] <= t_hi + tol &&
         (start == t.size() || t[start - 1] <= t[start]))
    --start;
  if (counted >= 0) start = std::max(start, t.size() - std::min<std::size_t>(t.size(), static_cast<std::size_t>(counted)));
  return start;
}

}  // namespace

// ---------------------------------------------------------------- data

const std::vector<double>* History::find(const std::string& name) const {
  for (std::size_t k = 0; k < names.size(); ++k)
    if (names[k] == name) return &columns[k];
  return nullptr;
}

double Snapshot::speed(std::size_t k) const { return std::hypot(vx[k], vy[k]); }

SnapshotInfo info_of(const Snapshot& snap) {
  SnapshotInfo i;
  i.tag = snap.tag;
  i.group = snap.group;
  i.time = snap.time;
  i.n = snap.size();
  i.particle_sets = snap.particle_sets;
  i.fluid_sets = snap.fluid_sets;
  for (std::size_t k = 0; k < snap.size(); ++k) i.speed.push_back(snap.speed(k));
  return i;
}

void Output::note(const std::string& line) {
  if (std::find(notes.begin(), notes.end(), line) == notes.end()) notes.push_back(line);
}

Input read_input(const std::string& path) {
  Input in;
  in.path = path;
  in.stage = read_stage(path);  // existence, HDF5, format, version, stage: one-line InputErrors
  h5::Handle f = h5::open_file(path);
  for (const char* a : {"time", "gravity", "scale_N"})
    if (!h5::has_attribute(f, a))
      throw InputError(path + " has no root attribute '" + a + "', which every state file needs (docs/state-format.md)");
  in.time = h5::read_double_attribute(f, "time");
  in.gravity = h5::read_double_attribute(f, "gravity");
  in.scale.N = h5::read_double_attribute(f, "scale_N");
  if (!(in.scale.N > 0))
    throw InputError(path + ": root attribute scale_N = " + fmt("%g", in.scale.N) + " is not positive");
  if (h5::exists(f, "/history")) {
    std::vector<std::string> names = h5::child_names(f, "/history");
    // `time` first, then the rest in name order.
    std::stable_partition(names.begin(), names.end(), [](const std::string& n) { return n == "time"; });
    for (const auto& n : names) {
      const std::string p = "/history/" + n;
      if (h5::shape(f, p).size() != 1) continue;
      in.history.names.push_back(n);
      in.history.columns.push_back(h5::read_1d<double>(f, p));
    }
  }
  if (h5::exists(f, "/frames")) in.frames = h5::child_names(f, "/frames");
  if (h5::exists(f, "/fluid")) {
    h5::Handle g = h5::open_group(f, "/fluid");
    bool ok = true;
    for (const char* a : {"origin_x", "origin_y", "spacing_x", "spacing_y", "nx", "ny"}) ok = ok && h5::has_attribute(g, a);
    if (ok) {
      Grid& gr = in.grid;
      gr.x0 = h5::read_double_attribute(g, "origin_x");
      gr.y0 = h5::read_double_attribute(g, "origin_y");
      gr.dx = h5::read_double_attribute(g, "spacing_x");
      gr.dy = h5::read_double_attribute(g, "spacing_y");
      const int64_t nx = h5::read_int_attribute(g, "nx"), ny = h5::read_int_attribute(g, "ny");
      // At most 2^24 cells a side: nx ny then cannot wrap, and no grid of a real case comes near it.
      constexpr int64_t kMaxSide = int64_t{1} << 24;
      gr.present = nx > 0 && ny > 0 && nx <= kMaxSide && ny <= kMaxSide && std::isfinite(gr.x0) && std::isfinite(gr.y0) &&
                   gr.dx > 0 && gr.dy > 0 && std::isfinite(gr.dx) && std::isfinite(gr.dy);
      gr.nx = static_cast<std::size_t>(std::max<int64_t>(nx, 0));
      gr.ny = static_cast<std::size_t>(std::max<int64_t>(ny, 0));
    }
  }
  if (h5::exists(f, "/slope/profile")) {
    const auto m = h5::read_2d<double>(f, "/slope/profile");
    if (m.cols == 2)
      for (std::size_t r = 0; r < m.rows; ++r) {
        in.profile_x.push_back(m(r, 0));
        in.profile_y.push_back(m(r, 1));
      }
  }
  if (h5::exists(f, "/bonds/breaks/time") && h5::exists(f, "/bonds/breaks/position")) {
    in.has_breaks = true;
    Breaks& b = in.breaks;
    b.time = h5::read_1d<double>(f, "/bonds/breaks/time");
    const auto pos = h5::read_2d<double>(f, "/bonds/breaks/position");
    if (pos.rows != b.time.size() || (pos.rows > 0 && pos.cols != 2))
      throw InputError(path + ": /bonds/breaks/position has " + std::to_string(pos.rows) + " rows, /bonds/breaks/time " +
                       std::to_string(b.time.size()) + " (docs/state-format.md)");
    for (std::size_t r = 0; r < pos.rows; ++r) {
      b.x.push_back(pos(r, 0));
      b.y.push_back(pos(r, 1));
    }
    b.mode = optional_1d<int32_t>(f, "/bonds/breaks/mode");
    b.kind = optional_1d<int32_t>(f, "/bonds/breaks/kind");
    b.mode.resize(b.time.size(), 0);
    b.kind.resize(b.time.size(), 0);
    long counted = -1;
    if (h5::exists(f, "/results/consolidate")) {
      h5::Handle rc = h5::open_group(f, "/results/consolidate");
      if (h5::has_attribute(rc, "breaks_contact_bond") && h5::has_attribute(rc, "breaks_mh_bond"))
        counted = static_cast<long>(h5::read_double_attribute(rc, "breaks_contact_bond") +
                                    h5::read_double_attribute(rc, "breaks_mh_bond"));
    }
    const auto* mh = in.history.find("mh_bonds_intact");
    const auto* cb = in.history.find("contact_bonds_intact");
    if (counted < 0 && mh && cb && !mh->empty() && !cb->empty())
      counted = std::lround(mh->front() - mh->back() + cb->front() - cb->back());
    double t_lo = 0.0;  // the stage clock starts at 0, or continues (shake-couple on its own output)
    if (!in.frames.empty()) {
      h5::Handle g0 = h5::open_group(f, "/frames/" + in.frames.front());
      if (h5::has_attribute(g0, "time")) t_lo = h5::read_double_attribute(g0, "time");
    }
    b.stage_start = stage_start_of(b.time, t_lo, in.time, counted);
  }
  in.biaxial = h5::exists(f, "/results/saturations");
  if (h5::exists(f, "/results/shake-couple/lockin_profile")) {
    const auto m = h5::read_2d<double>(f, "/results/shake-couple/lockin_profile");
    if (m.cols != 2)
      throw InputError(path + ": /results/shake-couple/lockin_profile is not (n, 2) (docs/state-format.md)");
    for (std::size_t r = 0; r < m.rows; ++r) {
      in.lockin_depth.push_back(m(r, 0));
      in.lockin_ratio.push_back(m(r, 1));
    }
    h5::Handle ds = h5::open_object(f, "/results/shake-couple/lockin_profile");
    if (h5::has_attribute(ds, "frequency")) in.lockin_frequency = h5::read_double_attribute(ds, "frequency");
    if (h5::has_attribute(ds, "column_height")) in.lockin_column_height = h5::read_double_attribute(ds, "column_height");
    if (h5::exists(f, "/results/shake-couple/lockin_profile_phase")) {
      in.lockin_phase = h5::read_1d<double>(f, "/results/shake-couple/lockin_profile_phase");
      if (in.lockin_phase.size() != in.lockin_depth.size())
        throw InputError(path + ": /results/shake-couple/lockin_profile_phase does not match the profile's rows (docs/state-format.md)");
    }
  }
  return in;
}

namespace {

// Bonds of the state's /contacts (intact: kind 1 or 2 with a bond stiffness) as rows of snap.
void bonds_from_contacts(hid_t f, const std::vector<uint64_t>& ids, Snapshot& snap) {
  if (!h5::exists(f, "/contacts/i") || !h5::exists(f, "/contacts/j")) {
    snap.has_bonds = true;  // no contact records: no bonds
    snap.bonds_from = "/contacts";
    return;
  }
  const auto ci = h5::read_1d<uint64_t>(f, "/contacts/i");
  const auto cj = h5::read_1d<uint64_t>(f, "/contacts/j");
  auto kind = optional_1d<int32_t>(f, "/contacts/kind");
  auto stiff = optional_1d<double>(f, "/contacts/bond_normal_stiffness");
  kind.resize(ci.size(), 0);
  std::unordered_map<uint64_t, std::size_t> row;
  for (std::size_t k = 0; k < ids.size(); ++k) row[ids[k]] = k;
  for (std::size_t k = 0; k < ci.size() && k < cj.size(); ++k) {
    if (kind[k] != 1 && kind[k] != 2) continue;
    if (k < stiff.size() && !(stiff[k] > 0)) continue;
    if (cj[k] >= kWallIdOffset) continue;
    const auto a = row.find(ci[k]), b = row.find(cj[k]);
    if (a == row.end() || b == row.end()) continue;
    snap.bond_i.push_back(a->second);
    snap.bond_j.push_back(b->second);
    snap.bond_kind.push_back(kind[k]);
  }
  snap.has_bonds = true;
  snap.bonds_from = "/contacts";
}

// Particles of group g (a frame's "particles/" or the root "/particles/").
void read_particles(hid_t f, const std::string& pp, Snapshot& snap, std::vector<std::string>& notes,
                    const std::string& what) {
  const auto pos = h5::read_2d<double>(f, pp + "position");
  if (pos.cols != 2) throw InputError(h5::file_name(f) + ": " + pp + "position is not (N, 2)");
  const std::size_t n = pos.rows;
  snap.particle_sets.push_back("position");
  for (std::size_t k = 0; k < n; ++k) {
    snap.x.push_back(pos(k, 0));
    snap.y.push_back(pos(k, 1));
  }
  auto column = [&](const std::string& name, std::vector<double>& v) {
    if (!h5::exists(f, pp + name)) return false;
    v = h5::read_1d<double>(f, pp + name);
    if (v.size() != n) throw InputError(h5::file_name(f) + ": " + pp + name + " has " + std::to_string(v.size()) +
                                        " rows, position " + std::to_string(n));
    snap.particle_sets.push_back(name);
    return true;
  };
  if (h5::exists(f, pp + "velocity")) {
    const auto vel = h5::read_2d<double>(f, pp + "velocity");
    if (vel.rows != n || vel.cols != 2) throw InputError(h5::file_name(f) + ": " + pp + "velocity is not (N, 2)");
    for (std::size_t k = 0; k < n; ++k) {
      snap.vx.push_back(vel(k, 0));
      snap.vy.push_back(vel(k, 1));
    }
    snap.particle_sets.push_back("velocity");
  } else {
    snap.vx.assign(n, 0.0);
    snap.vy.assign(n, 0.0);
    notes.push_back(what + ": no particles/velocity; speeds drawn as 0");
  }
  if (!column("radius", snap.radius)) {
    notes.push_back(what + ": no particles/radius; disks drawn with the state's radii where they match, else 1 mm");
    snap.radius.clear();
  }
  if (!column("omega", snap.omega)) snap.omega.assign(n, 0.0);
  if (h5::exists(f, pp + "zone")) {
    snap.zone = h5::read_1d<int32_t>(f, pp + "zone");
    if (snap.zone.size() != n) throw InputError(h5::file_name(f) + ": " + pp + "zone has the wrong length");
    snap.particle_sets.push_back("zone");
  } else {
    snap.zone.assign(n, 0);
  }
  if (h5::exists(f, pp + "id")) {
    snap.id = h5::read_1d<uint64_t>(f, pp + "id");
    if (snap.id.size() != n) throw InputError(h5::file_name(f) + ": " + pp + "id has the wrong length");
    snap.particle_sets.push_back("id");
  }
  if (h5::exists(f, pp + "monitor") && h5::shape(f, pp + "monitor").size() == 1) snap.particle_sets.push_back("monitor");
  column("magnus_ratio", snap.magnus);
}

void read_fluid(hid_t f, const std::string& fp, const Grid& grid, Snapshot& snap, std::vector<std::string>& notes) {
  if (!h5::exists(f, fp + "excess_pressure")) return;
  if (!grid.present) {
    notes.push_back("fluid fields present but /fluid has no grid attributes (origin_x, spacing_x, nx, ...): fluid not drawn");
    return;
  }
  const std::size_t cells = grid.nx * grid.ny;
  std::vector<hsize_t> dims;
  snap.excess_pressure = read_flat(f, fp + "excess_pressure", dims);
  if (snap.excess_pressure.size() != cells) {
    notes.push_back(fp + "excess_pressure does not match the /fluid grid (" + std::to_string(grid.ny) + " x " +
                    std::to_string(grid.nx) + "): fluid not drawn");
    snap.excess_pressure.clear();
    return;
  }
  snap.fluid_sets.push_back("excess_pressure");
  if (h5::exists(f, fp + "porosity")) {
    snap.porosity = read_flat(f, fp + "porosity", dims);
    if (snap.porosity.size() == cells) snap.fluid_sets.push_back("porosity");
    else {
      notes.push_back(fp + "porosity does not match the /fluid grid: porosity not drawn");
      snap.porosity.clear();
    }
  }
  if (h5::exists(f, fp + "velocity")) {
    snap.velocity = read_flat(f, fp + "velocity", dims);
    if (snap.velocity.size() == 2 * cells && dims.size() == 3) snap.fluid_sets.push_back("velocity");
    else snap.velocity.clear();
  }
  if (snap.velocity.empty()) notes.push_back("fluid: no velocity (ny, nx, 2) with the fields; arrows not drawn");
  for (auto [name, field] : {std::pair{"excess_pressure_lowpass", &snap.excess_pressure_lowpass},
                             std::pair{"excess_pressure_amplitude", &snap.excess_pressure_amplitude}}) {
    if (!h5::exists(f, fp + name)) continue;
    *field = read_flat(f, fp + name, dims);
    if (field->size() == cells) snap.fluid_sets.push_back(name);
    else field->clear();
  }
  snap.has_fluid = true;
}

}  // namespace

Snapshot read_snapshot(const Input& in, std::size_t k, std::vector<std::string>& notes) {
  Snapshot snap;
  h5::Handle f = h5::open_file(in.path);
  std::vector<uint64_t> root_ids;
  std::vector<double> root_radius;
  if (h5::exists(f, "/particles/id")) root_ids = h5::read_1d<uint64_t>(f, "/particles/id");
  if (h5::exists(f, "/particles/radius")) root_radius = h5::read_1d<double>(f, "/particles/radius");
  if (in.frames.empty()) {
    snap.tag = "state";
    snap.group = "";
    snap.time = in.time;
    read_particles(f, "/particles/", snap, notes, "/particles");
    if (snap.id.empty()) snap.id = root_ids;
    bonds_from_contacts(f, snap.id, snap);
    read_fluid(f, "/fluid/", in.grid, snap, notes);
  } else {
    const std::string name = in.frames.at(k);
    snap.tag = "frame" + name;
    snap.group = "/frames/" + name;
    h5::Handle g = h5::open_group(f, snap.group);
    if (h5::has_attribute(g, "time")) {
      snap.time = h5::read_double_attribute(g, "time");
    } else {
      notes.push_back("frames: a frame without a time attribute is drawn at the file's time");
      snap.time = in.time;
    }
    if (!h5::exists(f, snap.group + "/particles/position")) {
      notes.push_back(snap.group + ": no particles/position; frame skipped");
      return snap;
    }
    read_particles(f, snap.group + "/particles/", snap, notes, "frames");
    const bool same_as_state = k + 1 == in.frames.size() && std::abs(snap.time - in.time) <= 1e-12 * std::max(1.0, std::abs(in.time)) &&
                               snap.size() == root_ids.size();
    if (snap.radius.empty() && root_radius.size() == snap.size()) snap.radius = root_radius;
    const std::string bp = snap.group + "/bonds/";
    if (h5::exists(f, bp + "i") && h5::exists(f, bp + "j")) {
      const auto bi = h5::read_1d<uint64_t>(f, bp + "i"), bj = h5::read_1d<uint64_t>(f, bp + "j");
      auto kind = optional_1d<int32_t>(f, bp + "kind");
      if (kind.empty()) {
        notes.push_back("frames: bonds without bonds/kind are drawn as MH bonds");
        kind.assign(bi.size(), 2);
      }
      for (std::size_t b = 0; b < bi.size() && b < bj.size() && b < kind.size(); ++b) {
        if (bi[b] >= snap.size() || bj[b] >= snap.size()) continue;
        snap.bond_i.push_back(bi[b]);
        snap.bond_j.push_back(bj[b]);
        snap.bond_kind.push_back(kind[b]);
      }
      snap.has_bonds = true;
      snap.bonds_from = "frame";
    } else if (same_as_state) {
      bonds_from_contacts(f, snap.id.empty() ? root_ids : snap.id, snap);
      notes.push_back("frames: no bonds/ in the frames; the last frame (the final state) takes its bonds from /contacts");
    } else {
      notes.push_back("frames: no bonds/ in the frames; bond lines and counts skipped for them");
    }
    read_fluid(f, snap.group + "/fluid/", in.grid, snap, notes);
  }
  if (snap.radius.empty()) snap.radius.assign(snap.size(), 1e-3);
  return snap;
}

// ---------------------------------------------------------------- time-series figures

void fig08_accelerations(const History& h, const Scale& s, Output& out) {
  const std::vector<std::pair<std::string, std::string>> want = {
      {"input_acc_nominal", "input, nominal"}, {"input_acc", "input (base)"}, {"acc_A", "A"}, {"acc_B", "B"}};
  const auto t = proto_time(h, s);
  Table tab;
  tab.add("time_model_s", h.find("time") ? *h.find("time") : std::vector<double>{});
  tab.add("time_proto_s", t);
  Plot p = plot("fig08_accelerations",
                "Fig 8a: input acceleration and accelerations at A and B (prototype scale: a / (N g), N = " +
                    fmt("%g)", s.N),
                kProtoTime, "acceleration [g]");
  int col = 2;
  for (const auto& [name, label] : want) {
    const auto* v = h.find(name);
    if (!v) continue;
    std::vector<double> g;
    for (double a : *v) g.push_back(s.acceleration_g(a));
    tab.add(name + "_g", g);
    ++col;
    const std::string style = name == "input_acc_nominal" ? "lines lw 1 dt 2 lc rgb '#000000'"
                              : name == "input_acc"       ? "lines lw 1 lc rgb '#888888'"
                              : name == "acc_A"           ? "lines lw 1.5 lc rgb '#d62728'"
                                                          : "lines lw 1.5 lc rgb '#1f77b4'";
    p.series.push_back({"fig08_accelerations.csv", 2, col, label, style});
  }
  if (p.series.empty() || t.empty()) {
    out.note("Fig 8a skipped: /history has no time or none of input_acc, acc_A, acc_B");
    return;
  }
  if (!h.find("input_acc") || !h.find("acc_A") || !h.find("acc_B"))
    out.note("Fig 8a: /history lacks some of input_acc, acc_A, acc_B; drawn without them");
  figures::write_csv(out.folder + "/fig08_accelerations.csv", tab);
  render(out, "fig08_accelerations", p);
}

void fig08_displacements(const History& h, const Scale& s, Output& out) {
  const std::vector<std::pair<std::string, std::string>> want = {
      {"disp_C", "C, horizontal"}, {"disp_D", "D, horizontal"}, {"disp_C_y", "C, vertical"}, {"disp_D_y", "D, vertical"}};
  const auto t = proto_time(h, s);
  Table tab;
  tab.add("time_model_s", h.find("time") ? *h.find("time") : std::vector<double>{});
  tab.add("time_proto_s", t);
  Plot p = plot("fig08_displacements",
                "Fig 8b: displacements of C and D since the stage start (prototype m = model m x N, N = " + fmt("%g)", s.N),
                kProtoTime, "displacement [m, prototype]");
  int col = 2;
  for (const auto& [name, label] : want) {
    const auto* v = h.find(name);
    if (!v) continue;
    std::vector<double> d;
    for (double x : *v) d.push_back(s.length(x));
    tab.add(name + "_proto_m", d);
    ++col;
    const bool vertical = name.back() == 'y';
    const bool is_c = name[5] == 'C';
    const std::string colour = is_c ? "lc rgb '#1f77b4'" : "lc rgb '#d62728'";
    p.series.push_back({"fig08_displacements.csv", 2, col, label, std::string("lines lw 1.5 ") + (vertical ? "dt 2 " : "") + colour});
  }
  if (p.series.empty() || t.empty()) {
    out.note("Fig 8b skipped: /history has no time or none of disp_C, disp_D");
    return;
  }
  figures::write_csv(out.folder + "/fig08_displacements.csv", tab);
  render(out, "fig08_displacements", p);
}

void seismic_monitoring(const History& h, const Scale& s, Output& out) {
  const auto t = proto_time(h, s);
  if (t.empty() || (!h.find("amp_A") && !h.find("soil_pressure_p50"))) return;  // not a shake-couple with the lock-in monitoring
  Table tab;
  tab.add("time_model_s", *h.find("time"));
  tab.add("time_proto_s", t);
  Multiplot m;
  m.png = "seismic.png";
  m.title = "Lock-in monitoring, updated once per input period (docs/shaking.md)";
  struct Panel {
    const char* title;
    const char* ylabel;
    double factor;
    std::vector<std::pair<std::string, std::string>> columns;  // name, legend
  };
  const std::vector<Panel> panels = {
      {"amplification: lock-in amplitude of the rows at A and B over the input's", "amplitude / input's [-]", 1.0,
       {{"amp_A", "row at A's depth"}, {"amp_B", "row at B's depth"}}},
      {"soil excess pore pressure, one-period mean: percentiles over the soil cells", "p' [kPa]", kKPa,
       {{"soil_pressure_p01", "p1"}, {"soil_pressure_p50", "p50"}, {"soil_pressure_p99", "p99"}}},
      {"soil excess pore pressure: 3 Hz amplitude over each period", "amplitude [kPa]", kKPa,
       {{"soil_pressure_amp_p50", "median"}, {"soil_pressure_amp_p99", "p99"}}}};
  for (const auto& panel : panels) {
    Plot p = plot("", panel.title, kProtoTime, panel.ylabel);
    for (const auto& [name, legend] : panel.columns) {
      const auto* v = h.find(name);
      if (!v) continue;
      std::vector<double> scaled;
      for (double x : *v) scaled.push_back(panel.factor * x);
      tab.add(name, scaled);
      p.series.push_back({"seismic.csv", 2, static_cast<int>(tab.names.size()), legend, "lines lw 1.5"});
    }
    if (p.series.empty()) continue;
    p.extra.push_back("set key inside top left");
    m.panels.push_back(p);
  }
  if (!h.find("soil_pressure_p50")) out.note("seismic: no /history/soil_pressure_* (the fluid was off): amplification only");
  m.rows = static_cast<int>(m.panels.size());
  m.width = 1100;
  m.height = 380 * m.rows + 60;
  figures::write_csv(out.folder + "/seismic.csv", tab);
  render(out, "seismic", m);
}

double one_d_amplification(double depth, double column_height, double frequency, double shear_speed, double damping_ratio) {
  const double k = 2.0 * 3.14159265358979323846 * frequency / shear_speed;
  return 2.0 * std::exp(-damping_ratio * k * column_height) * std::abs(std::cos(k * depth));
}

void lockin_profile(const Input& in, double shear_speed, double damping_ratio, Output& out) {
  if (in.lockin_depth.empty()) return;
  const Scale& s = in.scale;
  Table tab;
  std::vector<double> z_model, z_proto, reference;
  const double f_proto = in.lockin_frequency / s.N, H = s.length(in.lockin_column_height);
  for (double z : in.lockin_depth) {
    z_model.push_back(z);
    z_proto.push_back(s.length(z));
    reference.push_back(shear_speed > 0 && f_proto > 0 ? one_d_amplification(s.length(z), H, f_proto, shear_speed, damping_ratio)
                                                        : kNaN);
  }
  tab.add("depth_model_m", z_model);
  tab.add("depth_proto_m", z_proto);
  tab.add("amplitude_over_input", in.lockin_ratio);
  tab.add("reference_1d", reference);
  if (!in.lockin_phase.empty()) {
    tab.add("phase_lag_rad", in.lockin_phase);
    // The travel-time shear speed from the lags, the rows taken from the base up (lockin.hpp).
    std::vector<double> z_up, lag_up, ratio_up;
    for (std::size_t k = in.lockin_depth.size(); k-- > 0;) {
      z_up.push_back(H - s.length(in.lockin_depth[k]));
      lag_up.push_back(in.lockin_phase[k]);
      ratio_up.push_back(in.lockin_ratio[k]);
    }
    std::size_t used = 0;
    const double v = lockin::travel_time_shear_speed(z_up, lag_up, ratio_up, f_proto, 0.1, &used);
    out.note("lock-in profile: travel-time shear speed from the lags of the lowest " + std::to_string(used) +
             " rows (amplitude at least 0.1 of the input's): " +
             (std::isfinite(v) ? fmt("%.0f m/s", v) : std::string("not measurable (fewer than 3 rows)")));
  }
  figures::write_csv(out.folder + "/lockin_profile.csv", tab);
  Plot p = plot("lockin_profile",
                "Lock-in amplitude at " + fmt("%g Hz", f_proto) + " (prototype) over the input's, over the hold cycles,\n"
                "on a vertical line below the toe (rows from A's x into the level ground)",
                "amplitude / input's [-]", "depth below the toe [m, prototype]");
  p.extra = {"set yrange [*:*] reverse", "set key inside bottom right", "set grid"};
  p.series.push_back({"lockin_profile.csv", 3, 2, "measured", "linespoints lw 1.5 pt 7 lc rgb '#d62728'"});
  if (shear_speed > 0) {
    p.series.push_back({"lockin_profile.csv", 4, 2,
                        "2 e^{-{/Symbol x} k H}|cos kz|, V_s = " + fmt("%g m/s", shear_speed) + ", {/Symbol x} = " +
                            fmt("%g", damping_ratio) + ", H = " + fmt("%.0f m", H),
                        "lines lw 1.5 dt 2 lc rgb '#000000'"});
  } else {
    out.note("lock-in profile: no --reference_shear_speed, so the 1-D reference 2 e^(-xi k H)|cos kz| is not drawn");
  }
  render(out, "lockin_profile", p);
}

void fig11_max_speed(const std::vector<Curve>& curves, Output& out) {
  if (curves.empty()) {
    out.note("Fig 11 skipped: no file has /history/time and /history/max_particle_speed");
    return;
  }
  Table tab;
  Plot p = plot("fig11_max_speed", "Fig 11: maximum particle speed against time", kProtoTime,
                "maximum particle speed [m/s] (same at both scales)");
  int col = 0;
  for (const auto& c : curves) {
    std::string key;
    for (char ch : c.label) key += std::isalnum(static_cast<unsigned char>(ch)) ? ch : '_';
    tab.add("time_proto_s_" + key, c.t);
    tab.add("max_speed_m_s_" + key, c.v);
    p.series.push_back({"fig11_max_speed.csv", col + 1, col + 2, enh(c.label), "lines lw 1.5"});
    col += 2;
  }
  p.extra = {"set yrange [0:*]"};
  figures::write_csv(out.folder + "/fig11_max_speed.csv", tab);
  render(out, "fig11_max_speed", p);
}

void energy_ledger(const History& h, const Scale& s, Output& out) {
  const auto t = proto_time(h, s);
  std::vector<std::string> terms;
  for (const auto& n : h.names)
    if (n.rfind("energy_", 0) == 0 && n != "energy_residual") terms.push_back(n);
  if (terms.empty() || t.empty()) {
    out.note("energy ledger skipped: /history has no energy_* columns");
    return;
  }
  Table tab;
  tab.add("time_model_s", *h.find("time"));
  tab.add("time_proto_s", t);
  // Each term as its change since the stage start (a stored energy's initial value is no part of
  // the balance), in its own colour: stored energies thick, work done dashed, dissipation thin.
  static const char* colours[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b",
                                  "#e377c2", "#7f7f7f", "#bcbd22", "#17becf", "#000000", "#aec7e8"};
  Plot terms_plot = plot("", "each term: change since the stage start (work done dashed, dissipation thin)", kProtoTime,
                         "energy change [J/m, model scale]");
  terms_plot.extra = {"set format y '%.3g'"};
  double scale = 0;  // the largest change of any term
  std::size_t k = 0;
  for (const auto& n : terms) {
    const auto& v = *h.find(n);
    std::vector<double> change;
    const double v0 = v.empty() ? 0.0 : v.front();
    for (double x : v) {
      change.push_back(x - v0);
      if (std::isfinite(x)) scale = std::max(scale, std::abs(x - v0));
    }
    tab.add(n + "_J_m", v);
    tab.add(n + "_change_J_m", change);
    const std::string term = n.substr(7);
    const bool stored = term == "kinetic" || term == "elastic";
    const bool work = term.rfind("work_", 0) == 0;
    const std::string style = std::string("lines lw ") + (stored ? "2.5" : work ? "2 dt 2" : "1.5") + " lc rgb '" +
                              colours[k++ % 12] + "'";
    terms_plot.series.push_back({"energy.csv", 2, static_cast<int>(tab.names.size()), enh(term), style});
  }
  Multiplot m;
  m.png = "energy.png";
  m.title = "Energy ledger (J/m of thickness, model scale; time prototype)";
  m.panels.push_back(terms_plot);
  if (const auto* r = h.find("energy_residual")) {
    std::vector<double> rel;
    for (double x : *r) rel.push_back(scale > 0 ? x / scale : kNaN);
    tab.add("energy_residual_J_m", *r);
    tab.add("energy_residual_relative", rel);
    const int c = static_cast<int>(tab.names.size());
    Plot rp = plot("", "closure residual energy\\_residual; right axis: divided by the largest change of a term (" +
                           fmt("%.3g J/m)", scale),
                   kProtoTime, "residual [J/m]");
    rp.y2label = "residual / largest change [-]";
    rp.extra = {"set format y '%.3g'", "set format y2 '%.2g'"};
    rp.series.push_back({"energy.csv", 2, c - 1, "residual", "lines lw 1.5 lc rgb '#d62728'"});
    rp.series.push_back({"energy.csv", 2, c, "relative (right axis)", "lines lw 1 dt 2 lc rgb '#555555'", true});
    m.panels.push_back(rp);
  } else {
    out.note("energy ledger: no /history/energy_residual; the closure residual is not drawn");
  }
  m.rows = static_cast<int>(m.panels.size());
  m.height = 480 * m.rows;
  figures::write_csv(out.folder + "/energy.csv", tab);
  render(out, "energy", m);
}

void other_histories(const History& h, const Scale& s, Output& out) {
  static const std::set<std::string> shown = {"time",   "input_acc", "input_acc_nominal", "acc_A",
                                              "acc_B",  "disp_C",    "disp_D",            "disp_C_y",
                                              "disp_D_y", "max_particle_speed", "amp_A", "amp_B",
                                              "soil_pressure_p01", "soil_pressure_p50", "soil_pressure_p99",
                                              "soil_pressure_amp_p50", "soil_pressure_amp_p99"};
  struct Known {
    double factor;  // applied to the stored values; 0: a prototype length, -1: an acceleration in g
    const char* label;
  };
  static const std::map<std::string, Known> known = {
      {"excess_pressure", {kKPa, "excess pore pressure [kPa]"}},
      {"mh_bonds_intact_fraction", {1.0, "intact MH bonds [fraction of the stage start]"}},
      {"mh_bonds_intact", {1.0, "intact MH bonds [-]"}},
      {"contact_bonds_intact", {1.0, "intact contact bonds [-]"}},
      {"magnus_fraction_above_005", {100.0, "disks with F_M/W > 0.05 [%]"}},
      {"magnus_max_ratio", {1.0, "largest F_M/W [-]"}},
      {"gravity", {1.0 / Scale::g, "gravity [g, model]"}},
      {"unbalanced_ratio", {1.0, "mean unbalanced / mean contact force [-]"}},
      {"bonds_broken", {1.0, "bonds broken [-]"}},
      {"fluid_mass_residual", {1.0, "fluid mass residual [-]"}},
      {"base_displacement", {0.0, "base displacement [m, prototype]"}},
      {"coupling_interval", {1.0, "DEM steps per fluid step [-]"}},
      {"particles_removed", {1.0, "disks removed [-]"}},
      {"amp_input", {-1.0, "input's lock-in amplitude [g, prototype]"}},
      {"soil_cells", {1.0, "soil cells in the period [-]"}},
  };
  const auto t = proto_time(h, s);
  if (t.empty()) {
    if (!h.names.empty()) out.note("/history has no time column: its histories are not drawn");
    return;
  }
  Table tab;
  tab.add("time_model_s", *h.find("time"));
  tab.add("time_proto_s", t);
  Multiplot m;
  m.png = "histories.png";
  m.title = "Other /history columns against time";
  std::set<std::string> done;
  for (const auto& n : h.names) {
    if (shown.count(n) || n.rfind("energy_", 0) == 0 || done.count(n)) continue;
    std::vector<std::string> group = {n};
    std::string base = n;
    // name_min with name_max: one panel.
    if (n.size() > 4 && (n.ends_with("_min") || n.ends_with("_max"))) {
      base = n.substr(0, n.size() - 4);
      const std::string other = base + (n.ends_with("_min") ? "_max" : "_min");
      if (h.find(other)) group.push_back(other);
      else base = n;
    }
    auto it = known.find(base);
    double factor = it == known.end() ? 1.0 : it->second.factor;
    if (factor == 0.0) factor = s.N;
    if (factor == -1.0) factor = 1.0 / (s.N * Scale::g);
    const std::string label = it == known.end() ? enh(n) : it->second.label;
    Plot p = plot("", enh(group.size() > 1 ? base + " (min and max)" : n), kProtoTime, label);
    for (const auto& g : group) {
      std::vector<double> v;
      for (double x : *h.find(g)) v.push_back(factor * x);
      tab.add(g, v);
      done.insert(g);
      p.series.push_back({"histories.csv", 2, static_cast<int>(tab.names.size()), enh(g), "lines lw 1.5"});
    }
    p.extra.push_back(group.size() > 1 ? "set key inside top left" : "unset key");
    if (base == "unbalanced_ratio") p.extra.insert(p.extra.end(), {"set logscale y", "set format y '10^{%L}'"});
    m.panels.push_back(p);
  }
  if (m.panels.empty()) return;
  m.cols = m.panels.size() > 1 ? 2 : 1;
  m.rows = static_cast<int>((m.panels.size() + m.cols - 1) / m.cols);
  m.width = 700 * m.cols;
  m.height = 360 * m.rows + 60;
  figures::write_csv(out.folder + "/histories.csv", tab);
  render(out, "histories", m);
}

// ---------------------------------------------------------------- maps

void write_slope_profile(const Input& in, Output& out) {
  Table t;
  std::vector<double> x, y;
  for (std::size_t k = 0; k < in.profile_x.size(); ++k) {
    x.push_back(in.scale.length(in.profile_x[k]));
    y.push_back(in.scale.length(in.profile_y[k]));
  }
  if (x.empty()) {  // an empty table keeps the scripts valid (gnuplot warns and draws nothing)
    x.push_back(kNaN);
    y.push_back(kNaN);
  }
  t.add("x_proto_m", x);
  t.add("y_proto_m", y);
  figures::write_csv(out.folder + "/slope_profile.csv", t);
}

void write_snapshot_data(const Snapshot& snap, const Input& in, Output& out) {
  const Scale& s = in.scale;
  {
    Table t;
    std::vector<double> x, y, r, v, z, mc, mr;
    for (std::size_t k = 0; k < snap.size(); ++k) {
      x.push_back(s.length(snap.x[k]));
      y.push_back(s.length(snap.y[k]));
      r.push_back(s.length(snap.radius[k]));
      v.push_back(snap.speed(k));
      z.push_back(snap.zone[k]);
      if (!snap.magnus.empty()) {
        mr.push_back(snap.magnus[k]);
        mc.push_back(std::clamp(snap.magnus[k], 1e-4, 1.0));
      }
    }
    t.add("x_proto_m", x);
    t.add("y_proto_m", y);
    t.add("radius_proto_m", r);
    t.add("speed_m_s", v);
    t.add("zone", z);
    if (!snap.magnus.empty()) {
      t.add("magnus_ratio_clipped", mc);
      t.add("magnus_ratio", mr);
    }
    figures::write_csv(out.folder + "/" + particles_csv(snap), t);
  }
  if (snap.has_bonds) {
    Table t;
    std::vector<double> x, y, dx, dy;
    for (std::size_t b = 0; b < snap.bond_i.size(); ++b) {
      if (snap.bond_kind[b] != 2) continue;
      const std::size_t i = snap.bond_i[b], j = snap.bond_j[b];
      x.push_back(s.length(snap.x[i]));
      y.push_back(s.length(snap.y[i]));
      dx.push_back(s.length(snap.x[j] - snap.x[i]));
      dy.push_back(s.length(snap.y[j] - snap.y[i]));
    }
    if (x.empty()) {
      for (auto* c : {&x, &y, &dx, &dy}) c->push_back(kNaN);
    }
    t.add("x1_proto_m", x);
    t.add("y1_proto_m", y);
    t.add("dx_proto_m", dx);
    t.add("dy_proto_m", dy);
    figures::write_csv(out.folder + "/" + snap.tag + "_mh_bonds.csv", t);
  }
  if (snap.has_fluid) {
    const Grid& g = in.grid;
    Table p;
    std::vector<double> x, y, kpa, por, low, amp;
    for (std::size_t j = 0; j < g.ny; ++j)
      for (std::size_t i = 0; i < g.nx; ++i) {
        const std::size_t c = j * g.nx + i;
        x.push_back(s.length(g.x0 + (i + 0.5) * g.dx));
        y.push_back(s.length(g.y0 + (j + 0.5) * g.dy));
        kpa.push_back(snap.excess_pressure[c] * kKPa);
        por.push_back(snap.porosity.empty() ? kNaN : snap.porosity[c]);
        low.push_back(snap.excess_pressure_lowpass.empty() ? kNaN : snap.excess_pressure_lowpass[c] * kKPa);
        amp.push_back(snap.excess_pressure_amplitude.empty() ? kNaN : snap.excess_pressure_amplitude[c] * kKPa);
      }
    p.add("x_proto_m", x);
    p.add("y_proto_m", y);
    p.add("excess_pressure_kPa", kpa);
    p.add("porosity", por);
    p.add("excess_pressure_lowpass_kPa", low);     // column 5: one-period mean
    p.add("excess_pressure_amplitude_kPa", amp);   // column 6: 3 Hz amplitude over that period
    figures::write_csv_blocks(out.folder + "/" + snap.tag + "_fluid_pressure.csv", p, g.nx);
    // Arrows on every stride-th cell (about 40 across), the longest 0.9 strides long.
    Table a;
    std::vector<double> ax, ay, adx, ady, av;
    if (!snap.velocity.empty()) {
      const std::size_t stride = std::max<std::size_t>(1, g.nx / 40);
      double vmax = 0;
      for (std::size_t c = 0; c < g.nx * g.ny; ++c)
        vmax = std::max(vmax, std::hypot(snap.velocity[2 * c], snap.velocity[2 * c + 1]));
      const double len = vmax > 0 ? 0.9 * stride * s.length(std::min(g.dx, g.dy)) / vmax : 0.0;
      for (std::size_t j = stride / 2; j < g.ny; j += stride)
        for (std::size_t i = stride / 2; i < g.nx; i += stride) {
          const std::size_t c = j * g.nx + i;
          const double u = snap.velocity[2 * c], v = snap.velocity[2 * c + 1];
          ax.push_back(s.length(g.x0 + (i + 0.5) * g.dx));
          ay.push_back(s.length(g.y0 + (j + 0.5) * g.dy));
          adx.push_back(u * len);
          ady.push_back(v * len);
          av.push_back(std::hypot(u, v));
        }
    }
    if (ax.empty())
      for (auto* c : {&ax, &ay, &adx, &ady, &av}) c->push_back(kNaN);
    a.add("x_proto_m", ax);
    a.add("y_proto_m", ay);
    a.add("dx_plot_m", adx);
    a.add("dy_plot_m", ady);
    a.add("speed_m_s", av);
    figures::write_csv(out.folder + "/" + snap.tag + "_fluid_arrows.csv", a);
  }
}

PressureMap parse_pressure_map(const std::string& name) {
  if (name == "unfiltered") return PressureMap::unfiltered;
  if (name == "lowpass") return PressureMap::lowpass;
  if (name == "amplitude") return PressureMap::amplitude;
  throw InputError("--pressure_map " + name + ": choose unfiltered, lowpass or amplitude");
}

void fig09_speed_map(const Snapshot& snap, const Input& in, Output& out, PressureMap map) {
  const Scale& s = in.scale;
  double vmax = 0, fmax = 0, pmax = 0;
  for (std::size_t k = 0; k < snap.size(); ++k) vmax = std::max(vmax, snap.speed(k));
  // The pressure panel's field: the unfiltered p', or the frame's one-period low-pass or 3 Hz
  // amplitude (shake-couple frames; a frame without them, or before the first complete period,
  // is drawn unfiltered with a note).
  const std::vector<double>* field = &snap.excess_pressure;
  int column = 3;
  std::string field_name = "excess pore pressure";
  if (snap.has_fluid && map != PressureMap::unfiltered) {
    const auto& f = map == PressureMap::lowpass ? snap.excess_pressure_lowpass : snap.excess_pressure_amplitude;
    const bool any = std::any_of(f.begin(), f.end(), [](double v) { return std::isfinite(v); });
    if (any) {
      field = &f;
      column = map == PressureMap::lowpass ? 5 : 6;
      field_name = map == PressureMap::lowpass ? "excess pore pressure, one-period mean" : "3 Hz amplitude of the excess pore pressure";
    } else {
      out.note("Fig 9 " + snap.tag + ": no " + std::string(map == PressureMap::lowpass ? "low-passed" : "3 Hz amplitude") +
               " pressure in the frame (none before the first complete input period, or an older file): drawn unfiltered");
    }
  }
  if (snap.has_fluid) {
    for (double p : *field)
      if (std::isfinite(p)) pmax = std::max(pmax, std::abs(p));
    for (std::size_t c = 0; 2 * c + 1 < snap.velocity.size(); ++c)
      fmax = std::max(fmax, std::hypot(snap.velocity[2 * c], snap.velocity[2 * c + 1]));
  }
  const Box box = snapshot_box(snap, in, true);
  const std::string stem = "fig09_" + snap.tag;
  std::string what = "disks coloured by speed";
  if (has_mh_bonds(snap)) what += ", intact MH bonds (black lines)";
  if (snap.has_fluid && fmax > 0) what += ", fluid velocity (arrows, the longest " + fmt("%.3g m/s)", fmax);
  Plot top = plot("", what, "x [m, prototype]", "y [m, prototype]");
  top.extra = map_settings(box);
  top.extra.push_back(kSpeedPalette);
  top.series.push_back({particles_csv(snap), 1, 2, "", "circles lc palette fs solid noborder", false, "1:2:3:4"});
  if (has_mh_bonds(snap))
    top.series.push_back({snap.tag + "_mh_bonds.csv", 1, 2, "", "vectors nohead lw 0.5 lc rgb '#000000'", false, "1:2:3:4"});
  if (snap.has_fluid && fmax > 0)
    top.series.push_back({snap.tag + "_fluid_arrows.csv", 1, 2, "", "vectors head size screen 0.006,20 filled lw 1 lc rgb '#c00000'",
                          false, "1:2:3:4"});
  top.series.push_back(profile_series(in));
  std::vector<double> speeds(snap.size());
  for (std::size_t k = 0; k < snap.size(); ++k) speeds[k] = snap.speed(k);
  bool vclip = false;
  const double vtop = colour_top(speeds, vclip);
  top.extra.push_back(fmt("set cbrange [0:%.6g]", std::max(vtop, 1e-9)));
  if (vclip) top.extra.push_back(fmt("set cblabel 'particle speed [m/s] (clipped at p99 = %.3g)'", vtop));
  else top.extra.push_back("set cblabel 'particle speed [m/s]'");
  const std::string title = "Fig 9: " + snapshot_title(snap, s) + "; maximum disk speed " + fmt("%.3g m/s", vmax);
  if (!snap.has_fluid) {
    top.png = stem + ".png";
    top.title = title + "\n" + what;
    const double aspect = box.valid() ? (box.y1 - box.y0) / (box.x1 - box.x0) : 0.5;
    top.width = 1400;
    top.height = std::clamp(static_cast<int>(1150 * aspect) + 160, 400, 1400);
    render(out, stem, top);
    return;
  }
  Plot bottom = plot("", field_name + " (|max| " + fmt("%.3g kPa)", pmax * kKPa), "x [m, prototype]", "y [m, prototype]");
  bottom.extra = map_settings(box);
  bottom.extra.push_back(kPressurePalette);
  std::vector<double> magnitude;
  for (double p : *field)
    if (std::isfinite(p)) magnitude.push_back(std::abs(p) * kKPa);
  bool pclip = false;
  const double range = std::max(magnitude.empty() ? 0.0 : colour_top(magnitude, pclip), 1e-6);
  // An amplitude is never negative: the palette's upper half.
  if (column == 6) bottom.extra.push_back(fmt("set cbrange [0:%.6g]", range));
  else bottom.extra.push_back(fmt("set cbrange [-%.6g:", range) + fmt("%.6g]", range));
  if (column == 6) bottom.extra.push_back("set palette defined (0 '#f7f7f7', 0.5 '#ef8a62', 1 '#b2182b')");
  const std::string label = field_name + " [kPa]";
  if (pclip) bottom.extra.push_back("set cblabel '" + label + fmt(" (clipped at p99 = %.3g)'", range));
  else bottom.extra.push_back("set cblabel '" + label + "'");
  bottom.series.push_back({snap.tag + "_fluid_pressure.csv", 1, 2, "", "image", false, "1:2:" + std::to_string(column)});
  bottom.series.push_back(profile_series(in));
  Multiplot m;
  m.png = stem + ".png";
  m.title = title;
  m.rows = 2;
  m.panels = {top, bottom};
  const double aspect = box.valid() ? (box.y1 - box.y0) / (box.x1 - box.x0) : 0.5;
  m.width = 1400;
  m.height = std::clamp(static_cast<int>(2 * 1150 * aspect) + 200, 600, 2400);
  render(out, stem, m);
}

void fig10_magnus(const Snapshot& snap, const Input& in, Output& out) {
  if (snap.magnus.empty()) {
    out.note("Fig 10 skipped: no particles/magnus_ratio (F_M/W) in the " +
             std::string(snap.group.empty() ? "state" : "frames") + " (the Magnus force off, or not recorded)");
    return;
  }
  const Scale& s = in.scale;
  const std::string stem = "fig10_" + snap.tag;
  // Histogram over log10(F_M/W) in quarter decades from 1e-6 to 10 (smaller values, and 0, in the first bin).
  const double lo = -6, hi = 1, w = 0.25;
  const int nb = static_cast<int>((hi - lo) / w);
  std::vector<double> count(nb, 0.0);
  std::size_t above = 0, finite = 0;
  for (double m : snap.magnus) {
    if (!std::isfinite(m)) continue;
    ++finite;
    if (m > 0.05) ++above;
    const double l = m > 0 ? std::log10(m) : lo;
    const int b = std::clamp(static_cast<int>(std::floor((l - lo) / w)), 0, nb - 1);
    count[b] += 1;
  }
  const double fraction = finite ? static_cast<double>(above) / finite : kNaN;
  Table h;
  std::vector<double> left, right, c, pct;
  for (int b = 0; b < nb; ++b) {
    left.push_back(std::pow(10.0, lo + b * w));
    right.push_back(std::pow(10.0, lo + (b + 1) * w));
    c.push_back(count[b] > 0 ? count[b] : kNaN);
    pct.push_back(finite ? 100.0 * count[b] / finite : kNaN);
  }
  h.add("bin_low", left);
  h.add("bin_high", right);
  h.add("count", c);
  h.add("percent", pct);
  figures::write_csv(out.folder + "/" + stem + "_histogram.csv", h);
  const Box box = snapshot_box(snap, in, false);
  Plot map = plot("", "F_M/W per disk (log colour scale, clipped to 10^{-4} - 1)", "x [m, prototype]", "y [m, prototype]");
  map.extra = map_settings(box);
  map.extra.push_back(kMagnusPalette);
  map.extra.insert(map.extra.end(), {"set logscale cb", "set cbrange [1e-4:1]", "set format cb '10^{%L}'",
                                     "set cblabel 'F_M/W [-]'"});
  map.series.push_back({particles_csv(snap), 1, 2, "", "circles lc palette fs solid noborder", false, "1:2:3:6"});
  map.series.push_back(profile_series(in));
  Plot hist = plot("", "histogram of F_M/W (" + std::to_string(finite) + " disks)", "F_M/W [-]", "disks [-]");
  hist.extra = {"set logscale x", "set logscale y", "set format x '10^{%L}'", "set xrange [1e-6:10]", "set yrange [0.7:*]",
                "set style fill solid 0.6 border lc rgb '#333333'",
                "set arrow from 0.05, graph 0 to 0.05, graph 1 nohead dt 2 lw 1.5 lc rgb '#d62728'",
                "set label 'F_M/W = 0.05' at 0.06, graph 0.92 tc rgb '#d62728'", "unset key"};
  hist.series.push_back({stem + "_histogram.csv", 1, 2, "", "boxxyerror lc rgb '#fd8d3c'", false,
                         "(sqrt($1*$2)):3:1:2:(0.7):3"});
  Multiplot m;
  m.png = stem + ".png";
  m.title = "Fig 10: F_M/W, " + snapshot_title(snap, s) + "; fraction above 0.05: " + fmt("%.3f %%", 100 * fraction) + " (" +
            std::to_string(above) + " disks)";
  m.rows = 2;
  m.panels = {map, hist};
  const double aspect = box.valid() ? (box.y1 - box.y0) / (box.x1 - box.x0) : 0.5;
  m.width = 1400;
  m.height = std::clamp(static_cast<int>(1150 * aspect) + 700, 800, 2000);
  render(out, stem, m);
}

void bond_map(const Snapshot& snap, const Input& in, Output& out) {
  const Scale& s = in.scale;
  const std::string stem = "bonds_" + snap.tag;
  std::set<int32_t> zones(snap.zone.begin(), snap.zone.end());
  std::size_t mh = 0;
  for (auto k : snap.bond_kind) mh += k == 2;
  // Breaks: every row of earlier stages; this stage's rows up to the snapshot's time.
  Table br;
  std::vector<double> bx, by, bmode, bnow, bt;
  std::size_t now = 0, before = 0;
  if (in.has_breaks) {
    const Breaks& b = in.breaks;
    const double tol = 1e-12 * std::max(1.0, std::abs(snap.time));
    for (std::size_t k = 0; k < b.time.size(); ++k) {
      const bool this_stage = k >= b.stage_start;
      if (this_stage && b.time[k] > snap.time + tol) continue;
      bx.push_back(s.length(b.x[k]));
      by.push_back(s.length(b.y[k]));
      bmode.push_back(b.mode[k]);
      bnow.push_back(this_stage ? 1 : 0);
      bt.push_back(b.time[k]);
      (this_stage ? now : before) += 1;
    }
  }
  if (bx.empty())
    for (auto* c : {&bx, &by, &bmode, &bnow, &bt}) c->push_back(kNaN);
  br.add("x_proto_m", bx);
  br.add("y_proto_m", by);
  br.add("mode", bmode);
  br.add("this_stage", bnow);
  br.add("time_model_s", bt);
  figures::write_csv(out.folder + "/" + stem + "_breaks.csv", br);

  const Box box = snapshot_box(snap, in, false);
  Plot p = plot(stem, "", "x [m, prototype]", "y [m, prototype]");
  std::string title = "Bonds: " + snapshot_title(snap, s) + "\ndisks by zone";
  const bool breaks = in.has_breaks && !in.breaks.time.empty();
  if (snap.has_bonds) title += mh ? ", " + std::to_string(mh) + " intact MH bonds (lines)" : ", no intact MH bonds";
  else title += " (no bond data)";
  if (!breaks) title += in.has_breaks ? ", no bond breaks" : "";
  else title += ", " + std::to_string(now) + " breaks in this stage so far (points by mode), " + std::to_string(before) +
                              " in earlier stages (grey)";
  p.title = title;
  p.extra = map_settings(box);
  p.extra.push_back("set key outside right top noopaque nobox");
  for (int z = 0; z < 8; ++z) p.extra.push_back("set linetype " + std::to_string(z + 1) + " lc rgb '" + kZoneColours[z] + "'");
  p.series.push_back({particles_csv(snap), 1, 2, "", "circles lc variable fs solid noborder", false,
                      "1:2:3:(($5 < 0 || $5 > 7) ? 8 : $5 + 1)"});
  for (int32_t z : zones) {  // a key entry per zone, in the zone's colour
    const int lt = (z < 0 || z > 7) ? 7 : z;
    const std::string name = z >= 0 && z < 2 ? kZoneNames[z] : "";
    p.series.push_back({"", 1, 2, "zone " + std::to_string(z) + (name.empty() ? "" : " (" + name + ")"),
                        std::string("boxes fs solid lc rgb '") + kZoneColours[lt] + "'"});
  }
  if (has_mh_bonds(snap))
    p.series.push_back({snap.tag + "_mh_bonds.csv", 1, 2, "intact MH bond", "vectors nohead lw 0.6 lc rgb '#000000'", false, "1:2:3:4"});
  if (breaks) {
    p.series.push_back({stem + "_breaks.csv", 1, 2, "break, earlier stage", "points pt 7 ps 0.6 lc rgb '#909090'", false,
                        "1:($4 == 0 ? $2 : NaN)"});
    for (int mode = 1; mode <= 4; ++mode)
      p.series.push_back({stem + "_breaks.csv", 1, 2, std::string("break: ") + kModeNames[mode],
                          std::string("points pt 7 ps 1 lc rgb '") + kModeColours[mode] + "'", false,
                          "1:($4 == 1 && $3 == " + std::to_string(mode) + " ? $2 : NaN)"});
  }
  p.series.push_back(profile_series(in));
  const double aspect = box.valid() ? (box.y1 - box.y0) / (box.x1 - box.x0) : 0.5;
  p.width = 1500;
  p.height = std::clamp(static_cast<int>(1150 * aspect) + 180, 400, 1400);
  render(out, stem, p);
}

BondCount count_bonds(const Snapshot& snap) {
  BondCount c;
  c.time = snap.time;
  std::map<int32_t, std::pair<std::size_t, std::size_t>> per;  // zone -> (mh, contact)
  for (int32_t z : snap.zone) per[z];
  for (std::size_t b = 0; b < snap.bond_i.size(); ++b) {
    const int32_t zi = snap.zone[snap.bond_i[b]], zj = snap.zone[snap.bond_j[b]];
    auto& slot = per[zi == zj ? zi : kMixedZone];
    (snap.bond_kind[b] == 2 ? slot.first : slot.second) += 1;
  }
  for (const auto& [z, n] : per) {
    c.zones.push_back(z);
    c.mh.push_back(n.first);
    c.contact.push_back(n.second);
  }
  return c;
}

void bond_counts(const std::vector<BondCount>& counts, const Scale& s, Output& out) {
  if (counts.empty()) {
    out.note("intact-bond counts skipped: no bond data (frames without bonds/, no /contacts)");
    return;
  }
  std::set<int32_t> zones;
  for (const auto& c : counts) zones.insert(c.zones.begin(), c.zones.end());
  Table t;
  std::vector<double> tm, tp;
  for (const auto& c : counts) {
    tm.push_back(c.time);
    tp.push_back(s.time(c.time));
  }
  t.add("time_model_s", tm);
  t.add("time_proto_s", tp);
  Plot p = plot("bond_counts", "Intact bonds per zone (a bond counts in a zone when both disks are in it)", kProtoTime,
                "intact bonds [-]");
  for (int kind = 2; kind >= 1; --kind)
    for (int32_t z : zones) {
      std::vector<double> v;
      for (const auto& c : counts) {
        double n = 0;
        for (std::size_t k = 0; k < c.zones.size(); ++k)
          if (c.zones[k] == z) n = static_cast<double>(kind == 2 ? c.mh[k] : c.contact[k]);
        v.push_back(n);
      }
      const std::string zname = z == kMixedZone ? "between_zones" : "zone" + std::to_string(z);
      t.add(std::string(kind == 2 ? "mh_bonds_" : "contact_bonds_") + zname, v);
      bool any = false;
      for (double x : v) any = any || x > 0;
      if (any)
        p.series.push_back({"bond_counts.csv", 2, static_cast<int>(t.names.size()),
                            std::string(kind == 2 ? "MH bonds, " : "contact bonds, ") +
                                (z == kMixedZone ? "between zones" : "zone " + std::to_string(z)),
                            kind == 2 ? "linespoints lw 2 pt 7" : "linespoints lw 1 dt 2 pt 6"});
    }
  figures::write_csv(out.folder + "/bond_counts.csv", t);
  if (p.series.empty()) {
    out.note("bond_counts.csv written; no intact bonds, so no bond_counts figure");
    return;
  }
  p.extra = {"set yrange [0:*]", "set offsets graph 0.02, graph 0.02, graph 0.05, 0"};
  render(out, "bond_counts", p);
}

// ---------------------------------------------------------------- Fig 12

void fig12_biaxial(const Input& in, Output& out) {
  h5::Handle f = h5::open_file(in.path);
  BiaxialReport rep;
  BiaxialParams p;
  h5::Handle res = h5::open_group(f, "/results");
  auto attr = [&](hid_t g, const char* name, double fallback) {
    return h5::has_attribute(g, name) ? h5::read_double_attribute(g, name) : fallback;
  };
  p.confining_stress = attr(res, "confining_stress", p.confining_stress);
  p.cyclic_amplitude = attr(res, "cyclic_amplitude", p.cyclic_amplitude);
  p.bonding_stress = attr(res, "bonding_stress", p.bonding_stress);
  rep.d50 = attr(res, "d50", 0.0);
  const auto sats = h5::read_1d<double>(f, "/results/saturations");
  auto col = [&](const std::string& g, const char* name) { return optional_1d<double>(f, g + "/" + name); };
  long samples_per_cycle = 0;
  for (double sat : sats) {
    const std::string g = "/results/" + saturation_group_name(sat / 100.0);
    if (!h5::exists(f, g)) {
      out.note("Fig 12: /results/saturations lists " + fmt("%g %%", sat) + " but " + g + " is missing; left out");
      continue;
    }
    SaturationRun run;
    run.saturation = sat / 100.0;
    auto& d = run.drained;
    d.eps_1 = col(g, "eps_1");
    d.eps_3 = col(g, "eps_3");
    d.eps_v = col(g, "eps_v");
    d.q = col(g, "q");
    d.sigma_1 = col(g, "sigma_1");
    d.sigma_3 = col(g, "sigma_3");
    d.sigma_1_lw = col(g, "sigma_1_love_weber");
    d.sigma_3_lw = col(g, "sigma_3_love_weber");
    d.inertial_number = col(g, "inertial_number");
    const auto pk = col(g, "peak_q"), rq = col(g, "residual_q");
    d.peak_q = pk.empty() ? kNaN : pk[0];
    d.residual_q = rq.empty() ? kNaN : rq[0];
    auto& c = run.cyclic;
    c.time = col(g, "cyclic_time");
    c.eps_1 = col(g, "cyclic_eps_1");
    c.eps_3 = col(g, "cyclic_eps_3");
    c.q = col(g, "cyclic_q");
    c.q_target = col(g, "cyclic_q_target");
    c.sigma_3 = col(g, "cyclic_sigma_3");
    c.excess_pore_pressure = col(g, "cyclic_excess_pore_pressure");
    c.cycle_excess_pore_pressure = col(g, "excess_pore_pressure");
    c.q_initial = c.q_target.empty() ? 0.0 : c.q_target[0];
    h5::Handle grp = h5::open_group(f, g);
    c.period = attr(grp, "cyclic_period_model", 0.0);
    c.liquefied = attr(grp, "liquefied", 0.0) != 0.0;
    const auto ed = col(g, "E_d"), lam = col(g, "damping_ratio"), la = col(g, "loop_area"), ta = col(g, "triangle_area"),
               qu = col(g, "q_up"), ql = col(g, "q_low"), eu = col(g, "eps_up"), el = col(g, "eps_low");
    for (std::size_t k = 0; k < ed.size(); ++k) {
      LoopMeasures m;
      m.E_d = ed[k];
      m.damping_ratio = k < lam.size() ? lam[k] : kNaN;
      m.loop_area = k < la.size() ? la[k] : kNaN;
      m.triangle_area = k < ta.size() ? ta[k] : kNaN;
      m.q_up = k < qu.size() ? qu[k] : kNaN;
      m.q_low = k < ql.size() ? ql[k] : kNaN;
      m.eps_up = k < eu.size() ? eu[k] : kNaN;
      m.eps_low = k < el.size() ? el[k] : kNaN;
      c.loops.push_back(m);
    }
    // Samples per cycle (not stored): the period over the sampling interval.
    if (samples_per_cycle == 0 && c.period > 0 && c.time.size() > 2 && c.time[2] > c.time[1])
      samples_per_cycle = std::lround(c.period / (c.time[2] - c.time[1]));
    rep.runs.push_back(std::move(run));
  }
  if (rep.runs.empty()) {
    out.note("Fig 12 skipped: /results lists no saturation group");
    return;
  }
  if (samples_per_cycle > 0) p.samples_per_cycle = samples_per_cycle;
  const std::string folder = out.folder + "/fig12_biaxial";
  fs::create_directories(folder);
  const int n = write_biaxial_figures(folder, rep, p);
  out.rendered += n;
  for (const char* name : {"q_eps1.png", "epsv_eps1.png", "pore_pressure.png", "Ed_damping.png", "strength.png", "loops.png",
                           "loops_opening.png"})
    if (fs::exists(folder + "/" + figures::image_name(name))) out.figures.push_back("fig12_biaxial/" + figures::image_name(name));
}

// ---------------------------------------------------------------- XDMF

namespace {

std::string xml_escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '&': o += "&amp;"; break;
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '"': o += "&quot;"; break;
      default: o += c;
    }
  }
  return o;
}

}  // namespace

void write_frames_xdmf(const Input& in, const std::vector<SnapshotInfo>& snaps, const std::string& h5_reference,
                       Output& out) {
  const std::string file = xml_escape(h5_reference);
  const std::string speed_file = "frames_speed.h5";
  {
    h5::Handle sf = h5::create_file(out.folder + "/" + speed_file);
    for (const auto& s : snaps) h5::write_1d(sf, "/" + s.tag + "/speed", s.speed);
    sf.close();
  }
  auto item = [](const std::string& f, const std::string& dims, const char* type, int precision, const std::string& ds) {
    return "<DataItem Dimensions=\"" + dims + "\" NumberType=\"" + type + "\" Precision=\"" + std::to_string(precision) +
           "\" Format=\"HDF\">" + f + ":" + ds + "</DataItem>";
  };
  auto has = [](const std::vector<std::string>& v, const char* name) { return std::find(v.begin(), v.end(), name) != v.end(); };
  std::ostringstream x;
  x << "<?xml version=\"1.0\" ?>\n<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n<Xdmf Version=\"3.0\">\n  <Domain>\n";
  x << "    <Information Name=\"mhslide\" Value=\"" << xml_escape(in.stage) << " state " << xml_escape(fs::path(in.path).filename().string())
    << "; model scale (lengths m, times s): multiply by scale_N = " << fmt("%g", in.scale.N)
    << " for prototype lengths and times\"/>\n";
  x << "    <Grid Name=\"frames\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  for (const auto& s : snaps) {
    const std::string n = std::to_string(s.n);
    const std::string pp = (s.group.empty() ? std::string("/particles/") : s.group + "/particles/");
    x << "      <Grid Name=\"" << s.tag << "\" GridType=\"Collection\" CollectionType=\"Spatial\">\n";
    x << "        <Time Value=\"" << fmt("%.17g", s.time) << "\"/>\n";
    x << "        <Grid Name=\"particles\" GridType=\"Uniform\">\n";
    x << "          <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" << n << "\" NodesPerElement=\"1\"/>\n";
    x << "          <Geometry GeometryType=\"XY\">\n            " << item(file, n + " 2", "Float", 8, pp + "position")
      << "\n          </Geometry>\n";
    auto attribute = [&](const std::string& name, const char* kind, const std::string& dims, const char* type, int precision,
                         const std::string& f, const std::string& ds) {
      x << "          <Attribute Name=\"" << name << "\" AttributeType=\"" << kind << "\" Center=\"Node\">\n            "
        << item(f, dims, type, precision, ds) << "\n          </Attribute>\n";
    };
    if (has(s.particle_sets, "radius")) attribute("radius", "Scalar", n, "Float", 8, file, pp + "radius");
    if (has(s.particle_sets, "velocity")) attribute("velocity", "Vector", n + " 2", "Float", 8, file, pp + "velocity");
    attribute("speed", "Scalar", n, "Float", 8, speed_file, "/" + s.tag + "/speed");
    if (has(s.particle_sets, "zone")) attribute("zone", "Scalar", n, "Int", 4, file, pp + "zone");
    if (has(s.particle_sets, "omega")) attribute("omega", "Scalar", n, "Float", 8, file, pp + "omega");
    if (has(s.particle_sets, "monitor")) attribute("monitor", "Scalar", n, "Int", 4, file, pp + "monitor");
    if (has(s.particle_sets, "magnus_ratio")) attribute("magnus_ratio", "Scalar", n, "Float", 8, file, pp + "magnus_ratio");
    x << "        </Grid>\n";
    if (!s.fluid_sets.empty() && in.grid.present) {
      const Grid& g = in.grid;
      const std::string fp = (s.group.empty() ? std::string("/fluid/") : s.group + "/fluid/");
      const std::string cells = std::to_string(g.ny) + " " + std::to_string(g.nx);
      x << "        <Grid Name=\"fluid\" GridType=\"Uniform\">\n";
      x << "          <Topology TopologyType=\"2DCoRectMesh\" Dimensions=\"" << g.ny + 1 << " " << g.nx + 1 << "\"/>\n";
      x << "          <Geometry GeometryType=\"ORIGIN_DXDY\">\n";
      x << "            <DataItem Dimensions=\"2\" NumberType=\"Float\" Precision=\"8\" Format=\"XML\">" << fmt("%.17g", g.y0)
        << " " << fmt("%.17g", g.x0) << "</DataItem>\n";
      x << "            <DataItem Dimensions=\"2\" NumberType=\"Float\" Precision=\"8\" Format=\"XML\">" << fmt("%.17g", g.dy)
        << " " << fmt("%.17g", g.dx) << "</DataItem>\n";
      x << "          </Geometry>\n";
      for (const char* name : {"excess_pressure", "excess_pressure_lowpass", "excess_pressure_amplitude", "porosity", "velocity"}) {
        if (!has(s.fluid_sets, name)) continue;
        const bool vec = std::string(name) == "velocity";
        x << "          <Attribute Name=\"" << name << "\" AttributeType=\"" << (vec ? "Vector" : "Scalar")
          << "\" Center=\"Cell\">\n            " << item(file, vec ? cells + " 2" : cells, "Float", 8, fp + name)
          << "\n          </Attribute>\n";
      }
      x << "        </Grid>\n";
    }
    x << "      </Grid>\n";
  }
  x << "    </Grid>\n  </Domain>\n</Xdmf>\n";
  std::ofstream f(out.folder + "/frames.xdmf");
  if (!f) throw InputError("cannot write " + out.folder + "/frames.xdmf");
  f << x.str();
  if (!f) throw InputError("writing " + out.folder + "/frames.xdmf failed (disk full?)");
}

// ---------------------------------------------------------------- the stage

std::vector<std::string> split_list(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    const auto a = item.find_first_not_of(" \t"), b = item.find_last_not_of(" \t");
    if (a != std::string::npos) out.push_back(item.substr(a, b - a + 1));
  }
  return out;
}

namespace {

Curve max_speed_curve(const Input& in, const std::string& label) {
  Curve c;
  c.label = label;
  const auto* t = in.history.find("time");
  const auto* v = in.history.find("max_particle_speed");
  if (!t || !v) return c;
  for (std::size_t k = 0; k < t->size() && k < v->size(); ++k) {
    c.t.push_back(in.scale.time((*t)[k]));
    c.v.push_back((*v)[k]);
  }
  return c;
}

void write_notes(const Input& in, const Options& opts, const Output& out) {
  std::ofstream f(out.folder + "/notes.txt");
  f << "postprocess of " << in.path << " (stage " << in.stage << ", scale_N " << in.scale.N << ", model time " << in.time
    << " s)\n";
  if (!opts.provenance.empty()) f << opts.provenance << "\n";
  f << "\nfigures:\n";
  for (const auto& fig : out.figures) f << "  " << fig << "\n";
  f << "\nnotes (what the file does not hold, and so was skipped):\n";
  for (const auto& n : out.notes) f << "  " << n << "\n";
  if (out.notes.empty()) f << "  none\n";
}

}  // namespace

Output run_postprocess(const Options& opts) {
  // Every check before anything is written.
  if (opts.format != "png" && opts.format != "svg")
    throw InputError("--format " + opts.format + ": choose png or svg");
  const PressureMap pressure_map = parse_pressure_map(opts.pressure_map);
  if (opts.reference_shear_speed < 0 || opts.reference_damping_ratio < 0)
    throw InputError("--reference_shear_speed and --reference_damping_ratio must not be negative");
  const Input in = read_input(opts.in);
  std::vector<Input> others;
  for (const auto& c : opts.compare) others.push_back(read_input(c));
  if (!opts.labels.empty() && opts.labels.size() != 1 + opts.compare.size())
    throw InputError("--labels has " + std::to_string(opts.labels.size()) + " names for " +
                     std::to_string(1 + opts.compare.size()) + " files (the input, then each --compare file)");
  std::string out_dir = opts.out;
  while (out_dir.size() > 1 && out_dir.back() == '/') out_dir.pop_back();
  if (out_dir.empty()) throw InputError("--out is empty: give the folder to write the figures into");
  const fs::path final_dir = fs::absolute(out_dir);
  std::error_code ec;
  if (fs::exists(final_dir, ec) && !fs::is_directory(final_dir, ec))
    throw InputError("--out " + out_dir + " exists and is not a folder; give a folder name");
  const fs::path parent = final_dir.parent_path();
  if (!fs::is_directory(parent, ec)) throw InputError("--out " + out_dir + ": folder " + parent.string() + " does not exist");
  const fs::path in_abs = fs::absolute(opts.in);
  // An existing folder is replaced only if an earlier postprocess wrote it (its notes.txt says
  // so) and it holds none of the inputs: never a folder of other things.
  if (fs::exists(final_dir, ec)) {
    std::ifstream notes(final_dir / "notes.txt");
    std::string first;
    std::getline(notes, first);
    if (first.rfind("postprocess of ", 0) != 0)
      throw InputError("--out " + out_dir +
                       " exists and is not a postprocess folder (no notes.txt of ours); remove it or give a new name");
    std::vector<std::string> inputs = opts.compare;
    inputs.push_back(opts.in);
    for (const auto& i : inputs) {
      const std::string a = fs::weakly_canonical(fs::absolute(i)).string(), d = fs::weakly_canonical(final_dir).string() + "/";
      if (a.rfind(d, 0) == 0)
        throw InputError("--out " + out_dir + " holds the input " + i + "; give another folder for the figures");
    }
  }

  const std::string pid = std::to_string(::getpid());
  const fs::path tmp = parent / ("." + final_dir.filename().string() + ".tmp." + pid);
  fs::remove_all(tmp, ec);
  fs::create_directories(tmp);
  Output out;
  out.folder = tmp.string();
  try {
    figures::ScopedImageFormat format(opts.format == "svg" ? figures::ImageFormat::svg : figures::ImageFormat::png);
    if (!figures::gnuplot_available()) out.note("gnuplot is not on the PATH: the CSV tables and scripts are written, no images");
    const Scale& s = in.scale;
    // Histories.
    if (in.history.names.empty()) out.note("no /history: Fig 8, Fig 11, the energy ledger and the histories skipped");
    if (!in.history.names.empty()) {
      fig08_accelerations(in.history, s, out);
      fig08_displacements(in.history, s, out);
      energy_ledger(in.history, s, out);
      other_histories(in.history, s, out);
      seismic_monitoring(in.history, s, out);
    }
    lockin_profile(in, opts.reference_shear_speed, opts.reference_damping_ratio, out);
    std::vector<Curve> curves;
    auto label = [&](std::size_t k, const std::string& path) {
      return opts.labels.empty() ? file_stem(path) : opts.labels[k];
    };
    if (Curve c = max_speed_curve(in, label(0, in.path)); !c.t.empty()) curves.push_back(c);
    else if (!in.history.names.empty()) out.note("Fig 11: the input has no /history/max_particle_speed");
    for (std::size_t k = 0; k < others.size(); ++k) {
      Curve c = max_speed_curve(others[k], label(k + 1, others[k].path));
      if (c.t.empty()) out.note("Fig 11: " + others[k].path + " has no /history/time and max_particle_speed; left out");
      else curves.push_back(c);
    }
    fig11_max_speed(curves, out);
    // Snapshots.
    write_slope_profile(in, out);
    if (in.profile_x.empty()) out.note("no /slope/profile: maps drawn without the initial surface");
    if (in.frames.empty()) out.note("no /frames: the maps and frames.xdmf show the file's own (final) state");
    std::vector<SnapshotInfo> infos;
    std::vector<BondCount> counts;
    for (std::size_t k = 0; k < in.snapshot_count(); ++k) {
      std::vector<std::string> notes;
      Snapshot snap = read_snapshot(in, k, notes);
      for (const auto& n : notes) out.note(n);
      if (snap.size() == 0) continue;
      write_snapshot_data(snap, in, out);
      fig09_speed_map(snap, in, out, pressure_map);
      fig10_magnus(snap, in, out);
      bond_map(snap, in, out);
      if (snap.has_bonds) counts.push_back(count_bonds(snap));
      infos.push_back(info_of(snap));
    }
    if (!counts.empty() || in.has_breaks || !in.frames.empty()) bond_counts(counts, s, out);
    if (in.biaxial) fig12_biaxial(in, out);
    else if (in.stage == "calibrate-biaxial") out.note("Fig 12 skipped: the calibrate-biaxial file has no /results/saturations");
    // XDMF, referencing the input relative to the final folder (absolute if no relative path exists).
    fs::path ref = fs::relative(in_abs, final_dir, ec);
    if (ec || ref.empty()) ref = in_abs;
    write_frames_xdmf(in, infos, ref.string(), out);
    write_notes(in, opts, out);
  } catch (...) {
    fs::remove_all(tmp, ec);
    throw;
  }
  // Into place: an existing folder is moved aside first and removed once the new one is in.
  const fs::path old = parent / ("." + final_dir.filename().string() + ".old." + pid);
  const bool replace = fs::exists(final_dir, ec);
  if (replace) fs::rename(final_dir, old);
  try {
    fs::rename(tmp, final_dir);
  } catch (...) {
    if (replace) fs::rename(old, final_dir, ec);
    fs::remove_all(tmp, ec);
    throw;
  }
  if (replace) fs::remove_all(old, ec);
  out.folder = final_dir.string();
  return out;
}

}  // namespace mhslide::post
