// Biaxial calibration (scene/biaxial.hpp): the loop measures, the parameters, the specimen and the
// output; the stresses, servo walls, consolidation and the tests are in scene/biaxial_procedures.cpp.
#include "scene/biaxial.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

#include "core/constants.hpp"
#include "core/error.hpp"
#include "io/figures.hpp"
#include "io/hdf5.hpp"
#include "scene/deposit.hpp"

namespace mhslide {

// ---- Loop measures ------------------------------------------------------------------------------

double shoelace_area(const std::vector<double>& x, const std::vector<double>& y) {
  const std::size_t n = std::min(x.size(), y.size());
  if (n < 3) return 0.0;
  // Shifted to the first vertex: the same area, less cancellation for strains of 1e-4.
  double s = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t m = (k + 1) % n;
    const double xk = x[k] - x[0], yk = y[k] - y[0], xm = x[m] - x[0], ym = y[m] - y[0];
    s += xk * ym - xm * yk;
  }
  return 0.5 * std::fabs(s);
}

LoopMeasures loop_measures(const std::vector<double>& eps, const std::vector<double>& q) {
  LoopMeasures m;
  const std::size_t n = std::min(eps.size(), q.size());
  if (n < 3) return m;
  std::size_t up = 0, low = 0;
  for (std::size_t k = 1; k < n; ++k) {
    if (q[k] > q[up]) up = k;
    if (q[k] < q[low]) low = k;
  }
  m.q_up = q[up];
  m.q_low = q[low];
  m.eps_up = eps[up];
  m.eps_low = eps[low];
  const double dq = m.q_up - m.q_low, de = m.eps_up - m.eps_low;
  m.E_d = de != 0.0 ? dq / de : std::numeric_limits<double>::quiet_NaN();
  m.loop_area = shoelace_area(eps, q);
  m.triangle_area = dq * de / 8.0;
  m.damping_ratio = m.triangle_area != 0.0 ? m.loop_area / (4.0 * kPi * std::fabs(m.triangle_area))
                                           : std::numeric_limits<double>::quiet_NaN();
  return m;
}

double mean_of_range(const std::vector<double>& v, std::size_t first, std::size_t last) {
  double s = 0;
  std::size_t n = 0;
  for (std::size_t k = first; k <= last && k < v.size(); ++k) {
    if (!std::isfinite(v[k])) continue;
    s += v[k];
    ++n;
  }
  return n ? s / static_cast<double>(n) : std::numeric_limits<double>::quiet_NaN();
}

// ---- Parameters ---------------------------------------------------------------------------------

void validate(const BiaxialParams& p) {
  p.specimen.psd.validate();
  auto need = [](bool ok, const std::string& msg) {
    if (!ok) throw InputError(msg);
  };
  need(p.saturations.size() >= 1, "saturations: give at least one saturation, e.g. 0,25,30,40,50");
  for (double s : p.saturations)
    need(s >= 0.0 && s <= 1.0, "saturations: every value must lie in [0, 100] %");
  need(p.confining_stress > 0, "confining_stress must be positive (effective sigma'_3, Pa)");
  need(p.bonding_stress > 0, "bonding_stress must be positive (Pa)");
  need(p.bonding_stress <= p.confining_stress * 1.000001,
       "bonding_stress must not exceed confining_stress: the bonds are installed, then the specimen is consolidated to "
       "sigma'_3");
  need(p.strain_target > 0 && p.strain_target < 0.5, "strain_target must lie in (0, 0.5)");
  need(p.cyclic_amplitude > 0, "cyclic_amplitude must be positive (Pa)");
  need(p.cycles >= 3, "cycles must be at least 3 (the loop measures are reported for cycles 2-10)");
  need(p.frequency > 0 && p.time_compression > 0, "frequency and time_compression must be positive");
  need(p.specimen.width >= 4 * p.specimen.psd.d_max && p.specimen.height >= 4 * p.specimen.psd.d_max,
       "the specimen must be at least four largest diameters wide and high");
  need(p.specimen.height >= p.specimen.layers * p.specimen.psd.d_max,
       "specimen_height is less than one largest diameter per layer: use fewer layers");
}

std::vector<double> parse_saturation_list(const std::string& text) {
  std::vector<double> out;
  std::string item;
  std::stringstream ss(text);
  auto bad = [&](const std::string& why) {
    return InputError("saturations '" + text + "': " + why +
                      " (give percentages separated by commas, e.g. --saturations 0,25,30,40,50)");
  };
  while (std::getline(ss, item, ',')) {
    // trim spaces and an optional trailing '%' or surrounding brackets/quotes
    auto strip = [](std::string s) {
      const char* ws = " \t[]\"'";
      s.erase(0, s.find_first_not_of(ws));
      const auto e = s.find_last_not_of(ws);
      s = e == std::string::npos ? std::string() : s.substr(0, e + 1);
      if (!s.empty() && s.back() == '%') {
        s.pop_back();
        const auto f = s.find_last_not_of(ws);
        s = f == std::string::npos ? std::string() : s.substr(0, f + 1);
      }
      return s;
    };
    item = strip(item);
    if (item.empty()) throw bad("empty entry");
    std::size_t used = 0;
    double v = 0;
    try {
      v = std::stod(item, &used);
    } catch (const std::exception&) {
      throw bad("'" + item + "' is not a number");
    }
    if (used != item.size()) throw bad("'" + item + "' is not a number");
    if (!(v >= 0.0 && v <= 100.0)) throw bad("'" + item + "' is outside [0, 100] %");
    for (double o : out)
      if (std::fabs(o - v / 100.0) < 1e-12) throw bad("'" + item + "' appears twice");
    out.push_back(v / 100.0);
  }
  if (out.empty()) throw bad("no saturation given");
  return out;
}

std::string saturation_group_name(double s) {
  const double pct = 100.0 * s;
  const double r = std::round(pct);
  char buf[32];
  if (std::fabs(pct - r) < 1e-9) {
    std::snprintf(buf, sizeof buf, "S%02ld", static_cast<long>(r));
  } else {
    std::snprintf(buf, sizeof buf, "S%g", pct);
    for (char* c = buf; *c; ++c)
      if (*c == '.') *c = 'p';
  }
  return buf;
}

// ---- Specimen -----------------------------------------------------------------------------------

void set_biaxial_walls(DemSystem& sys) {
  const auto& p = sys.particles;
  if (p.size() == 0) throw InputError("the specimen has no disks");
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  for (std::size_t i = 0; i < p.size(); ++i) {
    x0 = std::min(x0, p.x[i] - p.radius[i]);
    x1 = std::max(x1, p.x[i] + p.radius[i]);
    y0 = std::min(y0, p.y[i] - p.radius[i]);
    y1 = std::max(y1, p.y[i] + p.radius[i]);
  }
  const double W = x1 - x0, H = y1 - y0;
  // Wall history refers to wall indices: drop it before the walls change.
  for (auto& h : sys.contacts.wall_history) h = ContactHistory{};
  sys.walls.clear();
  auto wall = [](const char* name, Vec2 a, Vec2 b) {
    Wall w;
    w.name = name;
    w.a = a;
    w.b = b;
    w.frictionless = true;
    return w;
  };
  sys.walls.push_back(wall("bottom", {x0 - W, y0}, {x1 + W, y0}));
  sys.walls.push_back(wall("left", {x0, y0 - H}, {x0, y1 + H}));
  sys.walls.push_back(wall("right", {x1, y0 - H}, {x1, y1 + H}));
  sys.walls.push_back(wall("top", {x0 - W, y1}, {x1 + W, y1}));
}

void make_biaxial_specimen(DemSystem& sys, const BiaxialSpecimenParams& sp) {
  DepositParams dp;
  dp.box_width = sp.width;
  dp.box_height = sp.height;
  dp.deposit_height = sp.height;
  dp.psd = sp.psd;
  dp.density = sp.density;
  dp.target_void_ratio = sp.target_void_ratio;
  dp.layers = sp.layers;
  dp.undercompaction_ratio = sp.undercompaction_ratio;
  dp.gravity = 0.0;  // docs/physics.md 8: no gravity; the piston compacts each layer against the floor
  dp.seed = sp.seed;
  dp.compaction_friction = sp.compaction_friction;
  dp.lid = true;  // without gravity the pressed layers would spring apart once the piston left
  // The specimen is consolidated by the servo walls next: the deposit need only come to rest
  // roughly (rattlers without contacts keep their speed in zero gravity).
  dp.equilibrium_ratio = 1e-2;
  dp.equilibrium_max_speed = 0.05;
  run_deposit(sys, dp);
  sys.gravity = {0.0, 0.0};
  auto& ps = sys.particles;
  for (std::size_t i = 0; i < ps.size(); ++i) ps.vx[i] = ps.vy[i] = ps.omega[i] = 0.0;
  set_biaxial_walls(sys);
  sys.rebuild_neighbors();
}

void cut_biaxial_specimen(DemSystem& sys, const BiaxialSpecimenParams& sp) {
  auto& p = sys.particles;
  if (p.size() == 0) throw InputError("the input deposit has no disks");
  double x0 = 1e300, x1 = -1e300, y0 = 1e300;
  for (std::size_t i = 0; i < p.size(); ++i) {
    x0 = std::min(x0, p.x[i] - p.radius[i]);
    x1 = std::max(x1, p.x[i] + p.radius[i]);
    y0 = std::min(y0, p.y[i] - p.radius[i]);
  }
  const double xc = 0.5 * (x0 + x1);
  const double wx0 = std::max(x0, xc - 0.5 * sp.width), wx1 = std::min(x1, xc + 0.5 * sp.width);
  const double wy0 = y0, wy1 = y0 + sp.height;
  std::vector<uint8_t> keep(p.size(), 0);
  std::size_t kept = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const double r = p.radius[i];
    keep[i] = p.x[i] - r >= wx0 && p.x[i] + r <= wx1 && p.y[i] - r >= wy0 && p.y[i] + r <= wy1;
    kept += keep[i];
  }
  if (kept < 50)
    throw InputError("the input deposit yields only " + std::to_string(kept) +
                     " disks for the specimen window: give a larger deposit or a smaller specimen");
  // A new specimen: the deposit's contact history and bonds are dropped.
  sys.contacts.clear();
  sys.set_pending_contacts({});
  sys.bonds.clear();
  sys.breaks.clear();
  sys.lists_restored = sys.forces_restored = false;
  p.compact(keep);
  for (std::size_t i = 0; i < p.size(); ++i) {
    p.vx[i] = p.vy[i] = p.omega[i] = 0.0;
  }
  sys.gravity = {0.0, 0.0};
  set_biaxial_walls(sys);
}

std::size_t quiet_rattlers(DemSystem& sys) {
  auto& p = sys.particles;
  const auto& c = sys.contacts;
  std::vector<uint8_t> touching(p.size(), 0);
  for (uint32_t i = 0; i + 1 < c.start.size(); ++i) {
    for (uint32_t e = c.start[i]; e < c.start[i + 1]; ++e) {
      const uint32_t j = c.partner[e];
      const double dx = p.x[j] - p.x[i], dy = p.y[j] - p.y[i], rs = p.radius[i] + p.radius[j];
      const int32_t b = c.history[e].bond;
      if (dx * dx + dy * dy < rs * rs || (b >= 0 && sys.bonds[b].kind != kUnbonded)) touching[i] = touching[j] = 1;
    }
    for (uint32_t e = c.wall_start[i]; e < c.wall_start[i + 1]; ++e) {
      const Wall& w = sys.walls[c.wall_id[e]];
      const Vec2 q = closest_point_on_segment(w.a, w.b, {p.x[i], p.y[i]});
      const double dx = q.x - p.x[i], dy = q.y - p.y[i];
      if (dx * dx + dy * dy < p.radius[i] * p.radius[i]) touching[i] = 1;
    }
  }
  std::size_t n = 0;
  for (std::size_t i = 0; i < p.size(); ++i)
    if (!touching[i]) {
      p.vx[i] = p.vy[i] = p.omega[i] = 0.0;
      ++n;
    }
  return n;
}

// ---- Output -------------------------------------------------------------------------------------

namespace {

std::vector<double> loop_field(const std::vector<LoopMeasures>& loops, double LoopMeasures::*f) {
  std::vector<double> v;
  for (const auto& l : loops) v.push_back(l.*f);
  return v;
}

double cycles_mean(const std::vector<LoopMeasures>& loops, double LoopMeasures::*f) {
  return mean_of_range(loop_field(loops, f), 1, 9);  // cycles 2-10 (docs/physics.md 8)
}

figures::Plot make_plot(const std::string& png, const std::string& title, const std::string& xlabel,
                        const std::string& ylabel, const std::string& y2label) {
  figures::Plot p;
  p.png = png;
  p.title = title;
  p.xlabel = xlabel;
  p.ylabel = ylabel;
  p.y2label = y2label;
  return p;
}

std::string fmt_mpa(double pa) {
  char b[32];
  std::snprintf(b, sizeof b, "%g MPa", pa * 1e-6);
  return b;
}

std::vector<double> scaled(const std::vector<double>& v, double k) {
  std::vector<double> out(v.size());
  for (std::size_t i = 0; i < v.size(); ++i) out[i] = v[i] * k;
  return out;
}

}  // namespace

void write_biaxial_results(hid_t file, const BiaxialReport& r, const BiaxialParams& p) {
  h5::Handle res = h5::create_group(file, "/results");
  h5::write_attribute(res, "procedure", "calibrate-biaxial (docs/physics.md section 8, docs/biaxial.md)");
  h5::write_attribute(res, "disks", static_cast<uint64_t>(r.disks));
  h5::write_attribute(res, "d50", r.d50);
  h5::write_attribute(res, "time_step", r.dt);
  h5::write_attribute(res, "bonding_stress", p.bonding_stress);
  h5::write_attribute(res, "confining_stress", p.confining_stress);
  h5::write_attribute(res, "temperature", p.temperature);
  h5::write_attribute(res, "back_pressure", p.back_pressure);
  h5::write_attribute(res, "cyclic_amplitude", p.cyclic_amplitude);
  h5::write_attribute(res, "frequency", p.frequency);
  h5::write_attribute(res, "time_compression", p.time_compression);
  h5::write_attribute(res, "bonding_state_void_ratio", r.bonding_state.void_ratio);
  h5::write_attribute(res, "wall_clock_seconds", r.seconds);
  std::vector<double> sats;
  for (const auto& run : r.runs) sats.push_back(100.0 * run.saturation);
  h5::write_1d(file, "/results/saturations", sats);
  for (const auto& run : r.runs) {
    const std::string g = "/results/" + saturation_group_name(run.saturation);
    const auto& d = run.drained;
    const auto& c = run.cyclic;
    h5::write_1d(file, g + "/peak_q", std::vector<double>{d.peak_q});
    h5::write_1d(file, g + "/residual_q", std::vector<double>{d.residual_q});
    h5::write_1d(file, g + "/E_d", loop_field(c.loops, &LoopMeasures::E_d));
    h5::write_1d(file, g + "/damping_ratio", loop_field(c.loops, &LoopMeasures::damping_ratio));
    h5::write_1d(file, g + "/excess_pore_pressure", c.cycle_excess_pore_pressure);
    h5::write_1d(file, g + "/loop_area", loop_field(c.loops, &LoopMeasures::loop_area));
    h5::write_1d(file, g + "/triangle_area", loop_field(c.loops, &LoopMeasures::triangle_area));
    h5::write_1d(file, g + "/q_up", loop_field(c.loops, &LoopMeasures::q_up));
    h5::write_1d(file, g + "/q_low", loop_field(c.loops, &LoopMeasures::q_low));
    h5::write_1d(file, g + "/eps_up", loop_field(c.loops, &LoopMeasures::eps_up));
    h5::write_1d(file, g + "/eps_low", loop_field(c.loops, &LoopMeasures::eps_low));
    h5::write_1d(file, g + "/eps_1", d.eps_1);
    h5::write_1d(file, g + "/eps_3", d.eps_3);
    h5::write_1d(file, g + "/eps_v", d.eps_v);
    h5::write_1d(file, g + "/q", d.q);
    h5::write_1d(file, g + "/sigma_1", d.sigma_1);
    h5::write_1d(file, g + "/sigma_3", d.sigma_3);
    h5::write_1d(file, g + "/sigma_1_love_weber", d.sigma_1_lw);
    h5::write_1d(file, g + "/sigma_3_love_weber", d.sigma_3_lw);
    h5::write_1d(file, g + "/inertial_number", d.inertial_number);
    h5::write_1d(file, g + "/cyclic_time", c.time);
    h5::write_1d(file, g + "/cyclic_eps_1", c.eps_1);
    h5::write_1d(file, g + "/cyclic_eps_3", c.eps_3);
    h5::write_1d(file, g + "/cyclic_q", c.q);
    h5::write_1d(file, g + "/cyclic_q_target", c.q_target);
    h5::write_1d(file, g + "/cyclic_sigma_3", c.sigma_3);
    h5::write_1d(file, g + "/cyclic_excess_pore_pressure", c.excess_pore_pressure);
    h5::Handle grp = h5::open_group(file, g);
    h5::write_attribute(grp, "saturation", 100.0 * run.saturation);
    h5::write_attribute(grp, "inertial_number", d.inertial_number_max);
    h5::write_attribute(grp, "axial_strain_rate", d.strain_rate);
    h5::write_attribute(grp, "eps_at_peak", d.eps_at_peak);
    h5::write_attribute(grp, "stress_agreement", std::max(d.stress_agreement_mean, c.stress_agreement_mean));
    h5::write_attribute(grp, "stress_agreement_drained_mean", d.stress_agreement_mean);
    h5::write_attribute(grp, "stress_agreement_drained_p95", d.stress_agreement_p95);
    h5::write_attribute(grp, "stress_agreement_drained_max", d.stress_agreement_max);
    h5::write_attribute(grp, "stress_agreement_drained_early", d.stress_agreement_early);
    h5::write_attribute(grp, "stress_agreement_cyclic_mean", c.stress_agreement_mean);
    h5::write_attribute(grp, "stress_agreement_cyclic_p95", c.stress_agreement_p95);
    h5::write_attribute(grp, "stress_agreement_cyclic_max", c.stress_agreement_max);
    h5::write_attribute(grp, "servo_error", d.servo_error_mean);
    h5::write_attribute(grp, "servo_error_p95", d.servo_error_p95);
    h5::write_attribute(grp, "servo_error_max", d.servo_error_max);
    h5::write_attribute(grp, "servo_error_early", d.servo_error_early);
    h5::write_attribute(grp, "area_error", c.area_error_max);
    h5::write_attribute(grp, "q_tracking_error", c.q_tracking_error_max);
    h5::write_attribute(grp, "cyclic_period_model", c.period);
    h5::write_attribute(grp, "wave_crossings_per_period", c.wave_crossings);
    h5::write_attribute(grp, "cycles_completed", static_cast<int64_t>(c.loops.size()));
    h5::write_attribute(grp, "liquefied", static_cast<int64_t>(c.liquefied ? 1 : 0));
    h5::write_attribute(grp, "E_d_mean", cycles_mean(c.loops, &LoopMeasures::E_d));
    h5::write_attribute(grp, "damping_ratio_mean", cycles_mean(c.loops, &LoopMeasures::damping_ratio));
    h5::write_attribute(grp, "period_check_difference",
                        run.period_checked ? run.period_check_difference : std::numeric_limits<double>::quiet_NaN());
    h5::write_attribute(grp, "period_check_period",
                        run.period_checked ? run.check.period : std::numeric_limits<double>::quiet_NaN());
    h5::write_attribute(grp, "period_check_damping_ratio",
                        run.period_checked ? run.period_check_damping_ratio : std::numeric_limits<double>::quiet_NaN());
    h5::write_attribute(grp, "rattlers_stopped", static_cast<uint64_t>(run.consolidation.rattlers));
    h5::write_attribute(grp, "bond_strain_rate_drained", d.bond_strain_rate);
    h5::write_attribute(grp, "bond_strain_rate_cyclic", c.bond_strain_rate);
    h5::write_attribute(grp, "bonds_installed", static_cast<uint64_t>(run.bonds.installed));
    h5::write_attribute(grp, "bonds_intact_start", static_cast<uint64_t>(d.bonds_before));
    h5::write_attribute(grp, "bonds_intact_after_drained", static_cast<uint64_t>(d.bonds_after));
    h5::write_attribute(grp, "bonds_intact_after_cyclic", static_cast<uint64_t>(c.bonds_after));
    h5::write_attribute(grp, "mean_bond_width", run.bonds.mean_width);
    h5::write_attribute(grp, "bond_reference_width", run.reference_width);
    h5::write_attribute(grp, "mean_q_max", run.bonds.mean_q_max);
    h5::write_attribute(grp, "mean_compressive_strength", run.bonds.mean_compressive_strength);
    h5::write_attribute(grp, "void_ratio", run.consolidation.void_ratio);
    h5::write_attribute(grp, "consolidation_steps", static_cast<int64_t>(run.consolidation.steps));
    h5::write_attribute(grp, "drained_steps", static_cast<int64_t>(d.steps));
    h5::write_attribute(grp, "cyclic_steps", static_cast<int64_t>(c.steps));
  }
}

int write_biaxial_figures(const std::string& folder, const BiaxialReport& r, const BiaxialParams& p) {
  using namespace figures;
  const double MPa = 1e-6, pct = 100.0, nan = std::numeric_limits<double>::quiet_NaN();
  const std::string eps1 = "axial strain {/Symbol e}_1 [%]", qlab = "deviator q = {/Symbol s}_1 - {/Symbol s}_3 [MPa]";
  Table drained, cyclic, cycles, summary;
  Plot q_plot = make_plot("q_eps1.png", "Drained tests at {/Symbol s}'_3 = " + fmt_mpa(p.confining_stress) +
                                            ": deviator stress against axial strain, all saturations",
                          eps1, qlab, "");
  Plot v_plot = make_plot("epsv_eps1.png", "Drained tests: volumetric (area) strain against axial strain (compression positive)",
                          eps1, "volumetric strain {/Symbol e}_v [%]", "");
  Plot du_plot = make_plot("pore_pressure.png",
                           "Undrained cyclic tests: excess pore pressure {/Symbol D}u = {/Symbol s}'_{3,0} - {/Symbol s}'_3 against time",
                           "time / period (cycles)", "{/Symbol D}u [MPa]", "");
  Plot ed_plot = make_plot("Ed_damping.png",
                           "Cyclic E_d (Eq 11) and damping ratio {/Symbol l}_d (Eq 12) against MH saturation (mean of cycles 2-10)",
                           "MH saturation S_{MH} [%]", "E_d [MPa]", "{/Symbol l}_d [-]");
  Plot s_plot = make_plot("strength.png", "Drained peak and residual deviator stress against MH saturation",
                          "MH saturation S_{MH} [%]", "deviator q [MPa]", "");
  Multiplot loops, opening;
  loops.png = "loops.png";
  loops.title = "Undrained cyclic tests (constant area): q - {/Symbol e}_1 loops, q_a = " + fmt_mpa(p.cyclic_amplitude) +
                ", every cycle";
  opening.png = "loops_opening.png";
  opening.title = "Loop opening, cycles 2 on: q against {/Symbol e}_1 - q/E_d (a shear of the loop: same area, the secant removed)";
  std::vector<double> sat, peak, resid, ed_mean, lam_mean, du_last;
  int col = 0, ccol = 0;
  for (const auto& run : r.runs) {
    const std::string n = saturation_group_name(run.saturation);
    char lab[64];
    std::snprintf(lab, sizeof lab, "S_{MH} = %g %%", 100 * run.saturation);
    const std::string label = lab;
    const auto& d = run.drained;
    const auto& c = run.cyclic;
    drained.add("eps_1_pct_" + n, scaled(d.eps_1, pct));
    drained.add("q_MPa_" + n, scaled(d.q, MPa));
    drained.add("eps_v_pct_" + n, scaled(d.eps_v, pct));
    drained.add("sigma_3_MPa_" + n, scaled(d.sigma_3, MPa));
    q_plot.series.push_back({"drained.csv", col + 1, col + 2, label, "lines lw 2"});
    v_plot.series.push_back({"drained.csv", col + 1, col + 3, label, "lines lw 2"});
    col += 4;
    const double e_mean = cycles_mean(c.loops, &LoopMeasures::E_d);
    std::vector<double> open(c.eps_1.size(), nan);
    if (std::isfinite(e_mean) && e_mean > 0)
      for (std::size_t k = static_cast<std::size_t>(p.samples_per_cycle); k < c.eps_1.size(); ++k)  // from cycle 2
        open[k] = 1e6 * (c.eps_1[k] - (c.q[k] - c.q_initial) / e_mean);
    cyclic.add("time_s_" + n, c.time);
    cyclic.add("eps_1_pct_" + n, scaled(c.eps_1, pct));
    cyclic.add("q_MPa_" + n, scaled(c.q, MPa));
    cyclic.add("du_MPa_" + n, scaled(c.excess_pore_pressure, MPa));
    cyclic.add("eps_open_micro_" + n, open);
    std::vector<double> t_over_T;
    for (double t : c.time) t_over_T.push_back(c.period > 0 ? t / c.period : 0.0);
    cyclic.add("t_over_T_" + n, t_over_T);
    Plot panel = make_plot("", label + (c.liquefied ? " (liquefied: stopped)" : ""), eps1, "q [MPa]", "");
    panel.series.push_back({"cyclic.csv", ccol + 2, ccol + 3, label, "lines lw 1.5"});
    panel.extra = {"unset key"};
    loops.panels.push_back(panel);
    if (std::isfinite(e_mean) && run.saturation > 0) {
      char t[160];
      std::snprintf(t, sizeof t, "%s: E_d = %.0f MPa, {/Symbol l}_d = %.2e", label.c_str(), e_mean * MPa,
                    cycles_mean(c.loops, &LoopMeasures::damping_ratio));
      Plot op = make_plot("", t, "{/Symbol e}_1 - q/E_d [10^{-6}]", "q [MPa]", "");
      op.series.push_back({"cyclic.csv", ccol + 5, ccol + 3, label, "lines lw 1.5"});
      op.extra = {"unset key"};
      opening.panels.push_back(op);
    }
    du_plot.series.push_back({"cyclic.csv", ccol + 6, ccol + 4, label, "lines lw 2"});
    ccol += 6;
    std::vector<double> idx;
    for (std::size_t k = 0; k < c.loops.size(); ++k) idx.push_back(static_cast<double>(k + 1));
    cycles.add("cycle_" + n, idx);
    cycles.add("E_d_MPa_" + n, scaled(loop_field(c.loops, &LoopMeasures::E_d), MPa));
    cycles.add("damping_ratio_" + n, loop_field(c.loops, &LoopMeasures::damping_ratio));
    cycles.add("du_MPa_" + n, scaled(c.cycle_excess_pore_pressure, MPa));
    sat.push_back(100 * run.saturation);
    peak.push_back(d.peak_q * MPa);
    resid.push_back(d.residual_q * MPa);
    const bool bonded = run.saturation > 0;
    ed_mean.push_back(bonded ? e_mean * MPa : nan);
    lam_mean.push_back(bonded ? cycles_mean(c.loops, &LoopMeasures::damping_ratio) : nan);
    du_last.push_back(c.cycle_excess_pore_pressure.empty() ? nan : c.cycle_excess_pore_pressure.back() * MPa);
  }
  double s_lo = 1e9, s_hi = -1e9, b_lo = 1e9, b_hi = -1e9;
  for (double v : sat) {
    s_lo = std::min(s_lo, v);
    s_hi = std::max(s_hi, v);
    if (v > 0) { b_lo = std::min(b_lo, v); b_hi = std::max(b_hi, v); }
  }
  char xr[64];
  std::snprintf(xr, sizeof xr, "set xrange [%g:%g]", s_lo - 5, s_hi + 5);
  s_plot.extra.push_back(xr);
  if (b_hi >= b_lo) {
    std::snprintf(xr, sizeof xr, "set xrange [%g:%g]", b_lo - 5, b_hi + 5);
    ed_plot.extra.push_back(xr);
  }
  auto layout = [](Multiplot& m) {
    const int n = static_cast<int>(m.panels.size());
    m.cols = n <= 1 ? 1 : (n <= 4 ? 2 : 3);
    m.rows = std::max(1, (n + m.cols - 1) / m.cols);
    m.width = 520 * m.cols;
    m.height = 420 * m.rows + 60;
  };
  layout(loops);
  layout(opening);
  summary.add("saturation_pct", sat);
  summary.add("peak_q_MPa", peak);
  summary.add("residual_q_MPa", resid);
  summary.add("E_d_MPa_cycles_2_10", ed_mean);
  summary.add("damping_ratio_cycles_2_10", lam_mean);
  summary.add("du_last_cycle_MPa", du_last);
  ed_plot.series.push_back({"summary.csv", 1, 4, "E_d (left axis)", "linespoints lw 2 pt 7 ps 1.5"});
  ed_plot.series.push_back({"summary.csv", 1, 5, "{/Symbol l}_d (right axis)", "linespoints lw 2 pt 5 ps 1.5", true});
  ed_plot.extra.insert(ed_plot.extra.end(), {"set offsets 0, 0, graph 0.1, graph 0.1", "set format y2 '%.2e'",
                                             "set key inside left center"});
  s_plot.series.push_back({"summary.csv", 1, 2, "peak q", "linespoints lw 2 pt 7 ps 1.5"});
  char rw[80];
  std::snprintf(rw, sizeof rw, "residual q (mean over the last %g %% of strain)", 100 * p.residual_window);
  s_plot.series.push_back({"summary.csv", 1, 3, rw, "linespoints lw 2 pt 5 ps 1.5"});
  s_plot.extra.insert(s_plot.extra.end(), {"set yrange [0:*]", "set key inside left top"});
  write_csv(folder + "/drained.csv", drained);
  write_csv(folder + "/cyclic.csv", cyclic);
  write_csv(folder + "/cycles.csv", cycles);
  write_csv(folder + "/summary.csv", summary);
  int rendered = 0;
  for (const Plot* pl : {&q_plot, &v_plot, &du_plot, &ed_plot, &s_plot}) {
    const std::string gp = folder + "/" + pl->png.substr(0, pl->png.size() - 4) + ".gp";
    write_gnuplot_script(gp, *pl);
    rendered += run_gnuplot(gp) ? 1 : 0;
  }
  for (const Multiplot* m : {&loops, &opening}) {
    if (m->panels.empty()) continue;
    const std::string gp = folder + "/" + m->png.substr(0, m->png.size() - 4) + ".gp";
    write_gnuplot_script(gp, *m);
    rendered += run_gnuplot(gp) ? 1 : 0;
  }
  return rendered;
}

}  // namespace mhslide
