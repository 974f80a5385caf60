#include "io/postprocess.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <map>
#include <set>

#include "io/figures.hpp"
#include "io/postprocess_common.hpp"
#include "scene/lockin.hpp"   // the lock-in profile's travel-time shear speed

namespace mhslide::post {

using figures::Multiplot;
using figures::Plot;
using figures::Table;

using namespace detail;

namespace {

// Text for gnuplot's enhanced mode: underscores, carets and braces literal.
std::string enh(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '_' || c == '^' || c == '{' || c == '}' || c == '@' || c == '&' || c == '~') o += '\\';
    o += c;
  }
  return o;
}

// The proto time column of a history, or null (with a note) if it has no time.
std::vector<double> proto_time(const History& h, const Scale& s) {
  std::vector<double> t;
  if (const auto* tm = h.find("time"))
    for (double v : *tm) t.push_back(s.time(v));
  return t;
}

}  // namespace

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
      // A run shorter than an input period has no lock-in value yet (all NaN): gnuplot cannot draw
      // a series without a point, so it is left out with a note.
      if (std::none_of(v->begin(), v->end(), [](double x) { return std::isfinite(x); })) {
        out.note("seismic: /history/" + name + " has no finite value yet (the run is shorter than its window): not drawn");
        continue;
      }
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
      done.insert(g);
      if (std::none_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); })) {
        out.note("histories: /history/" + g + " has no finite value (e.g. a run shorter than its window): not drawn");
        continue;
      }
      tab.add(g, v);
      p.series.push_back({"histories.csv", 2, static_cast<int>(tab.names.size()), enh(g), "lines lw 1.5"});
    }
    if (p.series.empty()) continue;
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

}  // namespace mhslide::post
