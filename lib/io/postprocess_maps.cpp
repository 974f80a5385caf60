#include "io/postprocess.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <set>

#include "core/error.hpp"
#include "io/figures.hpp"
#include "io/hdf5.hpp"
#include "io/postprocess_common.hpp"
#include "scene/biaxial.hpp"  // Fig 12: the biaxial figure code lives beside the tests that make the data

namespace mhslide::post {

namespace fs = std::filesystem;
using figures::Multiplot;
using figures::Plot;
using figures::Series;
using figures::Table;

using namespace detail;

namespace {

// A readable time: "12.0 s", "0.0450 s".
std::string fmt_time(double t) {
  const double a = std::abs(t);
  if (a == 0) return "0 s";
  if (a >= 100) return fmt("%.0f s", t);
  if (a >= 1) return fmt("%.2f s", t);
  return fmt("%.3g s", t);
}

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

}  // namespace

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

}  // namespace mhslide::post
