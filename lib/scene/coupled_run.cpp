#include "scene/coupled_run.hpp"
#include "scene/coupled_run_internal.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <unordered_map>

#include "contact/bond_state.hpp"
#include "core/checkpoint_clock.hpp"
#include "core/error.hpp"
#include "core/progress.hpp"
#include "params/parameter_set.hpp"
#include "scene/bonding.hpp"

namespace mhslide {

void declare_monitoring(ParameterSet& ps, MonitoringParams& m) {
  ps.real("soil_porosity", m.soil_porosity, "-",
          "3D porosity at or below which a fluid cell is soil for /history/soil_pressure_* (docs/shaking.md)", 0.0, 1.0);
  ps.real("monitor_row_length", m.row_length, "m",
          "Model length of the rows at A's and B's depths (amp_A, amp_B) and of the lock-in profile, from A's x into "
          "the level ground in front of the toe", 0.0, 1e4);
  ps.integer("lockin_profile_points", m.profile_points, "-",
             "Depths of the lock-in profile below the toe over the hold cycles, surface to base (0: none)", 0, 100000);
}

std::vector<double>& HistoryTable::column(const std::string& name) {
  for (std::size_t k = 0; k < names.size(); ++k)
    if (names[k] == name) return columns[k];
  names.push_back(name);
  columns.emplace_back();
  return columns.back();
}

const std::vector<double>* HistoryTable::find(const std::string& name) const {
  for (std::size_t k = 0; k < names.size(); ++k)
    if (names[k] == name) return &columns[k];
  return nullptr;
}

long choose_coupling_interval(const CoupledRunParams& p, double dem_dt, double max_drag_rate) {
  if (p.coupling_interval > 0) return p.coupling_interval;
  // docs/fluid.md, "Time-step limits": acoustics and drag are implicit within each solver, so the
  // limits are dt_f <= 1/(20 f_m) while shaking (the input's resolution), the advective CFL
  // (checked at run time), and the drag relaxation of the exchange: the disks relax toward a fluid
  // velocity held for a fluid step at the rate f k, which dt_f <= 1/(f k)max keeps below one e-fold.
  double limit = p.max_fluid_step;
  if (max_drag_rate > 0) limit = std::min(limit, 1.0 / max_drag_rate);
  return std::max(1L, static_cast<long>(std::floor(limit / dem_dt)));
}

namespace {

// Columns written only with the fluid on (absent without it).
bool fluid_only_column(const std::string& n) { return n.rfind("soil_", 0) == 0; }

FrameRecord make_frame(const DemSystem& sys, const Fluid* fluid, const Coupling* coupling, const MonitoringState& mon) {
  FrameRecord f;
  const auto& p = sys.particles;
  f.time = sys.time;
  f.x = p.x; f.y = p.y; f.vx = p.vx; f.vy = p.vy; f.radius = p.radius; f.omega = p.omega; f.zone = p.zone; f.id = p.id;
  const auto& c = sys.contacts;
  for (uint32_t i = 0; i + 1 < c.start.size(); ++i)
    for (uint32_t e = c.start[i]; e < c.start[i + 1]; ++e) {
      const int32_t b = c.history[e].bond;
      if (b < 0 || sys.bonds[static_cast<std::size_t>(b)].kind == kUnbonded) continue;
      f.bond_i.push_back(static_cast<int32_t>(i));
      f.bond_j.push_back(static_cast<int32_t>(c.partner[e]));
      f.bond_kind.push_back(sys.bonds[static_cast<std::size_t>(b)].kind);
    }
  if (fluid) {
    f.excess_pressure = fluid->state.p;
    f.velocity = fluid->cell_velocity();
    f.porosity = fluid->state.eps;
    f.excess_pressure_lowpass = mon.cell_mean;
    f.excess_pressure_amplitude = mon.cell_amplitude;
  }
  // |F_M|/W of the last fluid step (sys.external keeps it in the disks' order through rebuilds).
  if (coupling && coupling->params.magnus && sys.external.magnus_ratio.size() == p.size()) f.magnus_ratio = sys.external.magnus_ratio;
  return f;
}

// Mean horizontal acceleration of the disks with monitor == tag (A = 1, B = 2): contact force,
// the coupling's explicit force and its drag toward the fluid, per inertial mass (the disk's, with
// the pore water that rides with it where the fluid is drained).
inline double horizontal_acceleration(const DemSystem& sys, std::size_t i, bool ext) {
  const auto& p = sys.particles;
  const auto& e = sys.external;
  double f = p.fx[i];
  if (ext) f += e.fx[i] + p.mass[i] * e.drag_rate[i] * (e.ux[i] - p.vx[i]);
  const double inertia = ext && e.inertia_factor.size() == p.size() ? e.inertia_factor[i] : 1.0;
  return f * inertia / p.mass[i];
}
bool external_forces_on(const DemSystem& sys) { return sys.external.enabled && sys.external.fx.size() == sys.particles.size(); }

double monitored_acceleration(const DemSystem& sys, int32_t tag) {
  const auto& p = sys.particles;
  const bool ext = external_forces_on(sys);
  double sum = 0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.monitor[i] != tag) continue;
    sum += horizontal_acceleration(sys, i, ext);
    ++n;
  }
  return n ? sum / static_cast<double>(n) : std::nan("");
}

// ---- the lock-in monitoring (docs/shaking.md, "Monitoring: A, B, lock-in, soil pore pressure") ----

// Groups of disks by id (MonitoringState::group_ids): their indices, re-found after a rebuild
// re-sorts the disks (one pass over the disks then, none otherwise).
class GroupIndex {
 public:
  const std::vector<std::size_t>& indices(const DemSystem& sys, const std::vector<uint64_t>& ids) {
    const auto& p = sys.particles;
    bool ok = index_.size() == ids.size();
    for (std::size_t k = 0; ok && k < ids.size(); ++k)
      ok = index_[k] == kMissing || (index_[k] < p.size() && p.id[index_[k]] == ids[k]);
    if (ok && removed_seen_ == sys.removed_particles) return index_;
    index_.resize(ids.size());
    const uint64_t max_id = ids.empty() ? 0 : *std::max_element(ids.begin(), ids.end());
    if (max_id < 8 * (p.size() + 1024)) {  // ids of one deposit are dense: a table, no hashing
      slot_.assign(max_id + 1, kMissing);
      for (std::size_t i = 0; i < p.size(); ++i)
        if (p.id[i] <= max_id) slot_[p.id[i]] = i;
      for (std::size_t k = 0; k < ids.size(); ++k) index_[k] = slot_[ids[k]];
    } else {
      std::unordered_map<uint64_t, std::size_t> where;  // id -> index (a disk may sit in two groups)
      where.reserve(ids.size());
      for (uint64_t id : ids) where.emplace(id, kMissing);
      for (std::size_t i = 0; i < p.size(); ++i)
        if (auto it = where.find(p.id[i]); it != where.end()) it->second = i;
      for (std::size_t k = 0; k < ids.size(); ++k) index_[k] = where[ids[k]];
    }
    removed_seen_ = sys.removed_particles;
    return index_;
  }
  static constexpr std::size_t kMissing = static_cast<std::size_t>(-1);

 private:
  std::vector<std::size_t> index_, slot_;
  uint64_t removed_seen_ = 0;
};

// Mean horizontal acceleration of each group g in [g0, g1) (NaN for a group with no disk left).
void group_accelerations(const DemSystem& sys, const MonitoringState& M, GroupIndex& gi, std::size_t g0, std::size_t g1,
                         double* out) {
  const auto& idx = gi.indices(sys, M.group_ids);
  const bool ext = external_forces_on(sys);
  for (std::size_t g = g0; g < g1; ++g) {
    double sum = 0;
    std::size_t n = 0;
    for (uint64_t k = M.group_start[g]; k < M.group_start[g + 1]; ++k) {
      if (idx[k] == GroupIndex::kMissing) continue;
      sum += horizontal_acceleration(sys, idx[k], ext);
      ++n;
    }
    out[g - g0] = n ? sum / static_cast<double>(n) : lockin::kNaN;
  }
}

// The rows and the profile's depths (at the run start): the disks whose centres lie within half
// a median diameter of each height, with x from A's mean x over row_length into the level
// ground in front of the toe (the slope descends to +x: lib/scene/slope.cpp). Depths below the
// ground surface there, the mean over d50-wide columns of the highest disk top.
void build_groups(const DemSystem& sys, const MonitoringParams& mp, bool profile, MonitoringState& M) {
  const auto& p = sys.particles;
  double xa = 0, ya = 0, yb = 0;
  long na = 0, nb = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.monitor[i] == 1) { xa += p.x[i]; ya += p.y[i]; ++na; }
    if (p.monitor[i] == 2) { yb += p.y[i]; ++nb; }
  }
  M.disks_A = na;
  M.disks_B = nb;
  M.group_ids.clear();
  M.group_start.assign(1, 0);
  auto close_group = [&] { M.group_start.push_back(M.group_ids.size()); };
  if (na == 0 || p.size() == 0) {
    log_info("shake-couple: no disks tagged A (monitor 1): amp_A, amp_B and the lock-in profile stay NaN");
    return;
  }
  xa /= static_cast<double>(na);
  ya /= static_cast<double>(na);
  if (nb) yb /= static_cast<double>(nb);
  const double d50 = median_diameter(p);
  M.line_x0 = xa;
  M.line_x1 = xa + mp.row_length;
  const long columns = std::max(1L, static_cast<long>(std::ceil(mp.row_length / d50)));
  std::vector<double> top(static_cast<std::size_t>(columns), -1e300);
  double bottom = 1e300;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.x[i] < M.line_x0 || p.x[i] >= M.line_x1) continue;
    const auto k = std::min(columns - 1, static_cast<long>((p.x[i] - M.line_x0) / d50));
    top[static_cast<std::size_t>(k)] = std::max(top[static_cast<std::size_t>(k)], p.y[i] + p.radius[i]);
    bottom = std::min(bottom, p.y[i] - p.radius[i]);
  }
  double sum = 0;
  long n = 0;
  for (double t : top)
    if (t > -1e299) { sum += t; ++n; }
  M.ground_y = n ? sum / static_cast<double>(n) : lockin::kNaN;
  M.base_y = bottom < 1e299 ? bottom : lockin::kNaN;
  M.depth_A = M.ground_y - ya;
  M.depth_B = nb ? M.ground_y - yb : lockin::kNaN;
  auto add_row = [&](double y) {
    for (std::size_t i = 0; i < p.size(); ++i)
      if (p.x[i] >= M.line_x0 && p.x[i] < M.line_x1 && std::fabs(p.y[i] - y) <= 0.5 * d50) M.group_ids.push_back(p.id[i]);
    close_group();
  };
  add_row(ya);
  if (nb) add_row(yb);
  else close_group();
  M.profile_depth.clear();
  if (profile && mp.profile_points > 0 && std::isfinite(M.ground_y) && std::isfinite(M.base_y)) {
    const double H = M.ground_y - M.base_y;
    const long np = mp.profile_points;
    for (long k = 0; k < np; ++k) {
      const double z = np == 1 ? 0.5 * H : 0.5 * d50 + (H - d50) * static_cast<double>(k) / static_cast<double>(np - 1);
      M.profile_depth.push_back(z);
      add_row(M.ground_y - z);
    }
  }
  char line[300];
  std::snprintf(line, sizeof line,
                "shake-couple: A (%ld disks) %.4g m and B (%ld disks) %.4g m below the ground in front of the toe "
                "(model); rows of %llu and %llu disks over x %.4g..%.4g m; lock-in profile at %zu depths",
                na, M.depth_A, nb, M.depth_B, (unsigned long long)(M.group_start[1] - M.group_start[0]),
                (unsigned long long)(M.group_start[2] - M.group_start[1]), M.line_x0, M.line_x1, M.profile_depth.size());
  log_info(line);
}

// The amplitude ratio of a channel to the input's (NaN where the input has no amplitude).
double ratio_to_input(double amplitude, double input_amplitude) {
  return input_amplitude > 0 ? amplitude / input_amplitude : lockin::kNaN;
}

// At a /history row: the rows' and the profile's samples; closes their windows as they end.
void sample_disk_groups(const DemSystem& sys, double input_acc, MonitoringState& M, GroupIndex& gi) {
  const double t = sys.time;
  const std::size_t groups = M.group_start.size() - 1;
  auto& R = M.rows;
  if (lockin::ends_before(R, t)) {
    const auto s = lockin::solve(R);
    M.amp_input = lockin::fit(R, s, 0).amplitude;
    M.amp_A = ratio_to_input(lockin::fit(R, s, 1).amplitude, M.amp_input);
    M.amp_B = ratio_to_input(lockin::fit(R, s, 2).amplitude, M.amp_input);
    lockin::next_window(R, t);
  }
  double y[3] = {input_acc, lockin::kNaN, lockin::kNaN};
  if (groups >= 2) group_accelerations(sys, M, gi, 0, 2, y + 1);
  lockin::add_sample(R, t, y);
  auto& P = M.profile;
  if (M.profile_depth.empty() || P.length <= 0 || M.profile_done) return;
  if (lockin::ends_before(P, t)) {
    if (P.window == 0) {  // the hold cycles are over
      const auto s = lockin::solve(P);
      const lockin::Fit input = lockin::fit(P, s, 0);
      M.profile_input_amplitude = input.amplitude;
      M.profile_ratio.clear();
      M.profile_amplitude.clear();
      M.profile_phase.clear();
      for (std::size_t k = 0; k < M.profile_depth.size(); ++k) {
        const lockin::Fit row = lockin::fit(P, s, k + 1);
        M.profile_amplitude.push_back(row.amplitude);
        M.profile_ratio.push_back(ratio_to_input(row.amplitude, M.profile_input_amplitude));
        M.profile_phase.push_back(lockin::phase_lag(input.phase, row.phase));
      }
      M.profile_done = true;
      return;
    }
    lockin::next_window(P, t);
  }
  if (P.window != 0) return;
  std::vector<double> v(1 + M.profile_depth.size());
  v[0] = input_acc;
  group_accelerations(sys, M, gi, 2, groups, v.data() + 1);
  lockin::add_sample(P, t, v.data());
}

// After a fluid step: every cell's p' (flag: soil at this sample); closes the period as it ends.
void sample_cells(const FluidState& st, double t, double soil_porosity, MonitoringState& M, std::vector<uint8_t>& soil) {
  auto& C = M.cells;
  const std::size_t n = st.p.size();
  if (C.channels() != n) return;  // a grid of another size (never: the grid is fixed for the run)
  if (lockin::ends_before(C, t)) {
    const auto s = lockin::solve(C);
    std::vector<double> means, amps;
    for (std::size_t c = 0; c < n; ++c) {
      const auto f = lockin::fit(C, s, c);
      M.cell_mean[c] = f.mean;
      M.cell_amplitude[c] = f.amplitude;
      if (s.valid && C.flag[c]) { means.push_back(f.mean); amps.push_back(f.amplitude); }
    }
    if (s.valid) {
      M.soil_cells = static_cast<double>(means.size());
      M.soil_p01 = lockin::percentile(means, 1);
      M.soil_p50 = lockin::percentile(means, 50);
      M.soil_p99 = lockin::percentile(means, 99);
      M.soil_amp_p50 = lockin::percentile(amps, 50);
      M.soil_amp_p99 = lockin::percentile(amps, 99);
    } else {
      M.soil_cells = M.soil_p01 = M.soil_p50 = M.soil_p99 = M.soil_amp_p50 = M.soil_amp_p99 = lockin::kNaN;
    }
    lockin::next_window(C, t);
  }
  soil.resize(n);
  for (std::size_t c = 0; c < n; ++c) soil[c] = st.eps[c] <= soil_porosity ? 1 : 0;
  lockin::add_sample(C, t, st.p.data(), soil.data());
}

// At the run start (not on a resume): groups and accumulators; windows on the input's clock.
void start_monitoring(const DemSystem& sys, const Fluid* fluid, const CoupledRunParams& p, double N, MonitoringState& M) {
  M = MonitoringState{};
  M.started = true;
  const double f = p.shaking.frequency * N, T = 1.0 / f, t0 = p.shaking.start_time / N;
  // The profile over the sine's hold cycles (none for a record: it has no hold).
  const bool profile = p.shaking.enabled && p.shaking.record.empty() && p.shaking.hold_cycles > 0;
  build_groups(sys, p.monitoring, profile, M);
  lockin::start(M.rows, f, t0, T, 3, false, sys.time);
  if (profile && !M.profile_depth.empty())
    lockin::start(M.profile, f, t0 + p.shaking.ramp_up_cycles * T, p.shaking.hold_cycles * T, 1 + M.profile_depth.size(),
                  false, sys.time);
  if (fluid) {
    const std::size_t n = fluid->state.p.size();
    lockin::start(M.cells, f, t0, T, n, true, sys.time);
    M.cell_mean.assign(n, lockin::kNaN);
    M.cell_amplitude.assign(n, lockin::kNaN);
  }
}

uint64_t count_bonds(const DemSystem& sys, int32_t kind) { return sys.intact_bonds(kind); }

// Intact bonds by kind at every /history row without scanning the bond store each time (on the
// paper slope a scan costs most of a step, and the rows come every 6 steps while shaking): an exact
// count at the start and whenever disks were removed (their bonds go unlogged), less the breaks
// logged since (every break is logged). Nothing installs bonds during shake-couple.
class IntactBondCounter {
 public:
  explicit IntactBondCounter(const DemSystem& sys) { recount(sys); }
  void update(const DemSystem& sys) {
    if (sys.removed_particles != removed_seen_ || sys.breaks.size() < breaks_seen_) return recount(sys);
    for (std::size_t k = breaks_seen_; k < sys.breaks.size(); ++k) {
      if (sys.breaks[k].kind == kMhBond) --mh_;
      else if (sys.breaks[k].kind == kContactBond) --contact_;
    }
    breaks_seen_ = sys.breaks.size();
  }
  uint64_t mh() const { return mh_; }
  uint64_t contact() const { return contact_; }

 private:
  void recount(const DemSystem& sys) {
    mh_ = count_bonds(sys, kMhBond);
    contact_ = count_bonds(sys, kContactBond);
    breaks_seen_ = sys.breaks.size();
    removed_seen_ = sys.removed_particles;
  }
  uint64_t mh_ = 0, contact_ = 0;
  std::size_t breaks_seen_ = 0;
  uint64_t removed_seen_ = 0;
};

}  // namespace

CoupledRunReport run_coupled(DemSystem& sys, Fluid* fluid, Coupling* coupling, const CoupledRunParams& p,
                             const CoupledRunReport* resume, const std::function<void(const CoupledRunReport&)>& write_checkpoint) {
  const auto t_start = std::chrono::steady_clock::now();
  const double dt = sys.dt();
  const double N = p.scale_N > 0 ? p.scale_N : 1.0;
  const BaseMotion motion = make_base_motion(p.shaking, N);
  if (motion.enabled()) log_info("shake-couple: " + motion.describe());
  // Disks that leave the fluid domain sideways, or fall or fly a domain height beyond it, are
  // removed at the next neighbour rebuild, logged and counted (/history/particles_removed): outside
  // the grid they would feel no water and, beside the box, fall for ever. With the fluid off the
  // case's grid is the domain all the same.
  sys.settings.use_domain = true;
  sys.settings.domain_x0 = p.fluid_params.x0;
  sys.settings.domain_x1 = p.fluid_params.x0 + p.fluid_params.width;
  sys.settings.domain_y0 = p.fluid_params.y0 - p.fluid_params.height;
  sys.settings.domain_y1 = p.fluid_params.y0 + 2.0 * p.fluid_params.height;
  sys.buoyancy.enabled = !fluid && p.static_buoyancy;
  sys.buoyancy.sea_level = p.sea_level;
  // The sea water of the case, fluid or not (with the fluid off these were the struct's defaults,
  // whatever --fluid_density and --bulk_modulus said: issue 16).
  sys.buoyancy.surface_density = p.fluid_params.properties.density;
  sys.buoyancy.bulk_modulus = p.fluid_params.bulk_modulus;
  sys.settings.local_damping = 0.0;
  // The ledger is best switched on before sys.initialize() (the first kick then knows the dashpot
  // part of its forces); switched on here, the first half step misses that part.
  sys.energy.enabled = p.energy_ledger;

  CoupledRunReport rep;
  CoupledLoopState& L = rep.loop;
  if (resume) {
    rep = *resume;
    rep.resumed = true;
    if (coupling) {
      coupling->report.magnus_max_ratio = L.magnus_max_ratio;
      coupling->report.magnus_fraction_above_005 = L.magnus_fraction_above_005;
      coupling->report.max_drag_rate = L.max_drag_rate;
    }
  } else {
    for (const char* name : kHistoryNames) {
      const std::string n = name;
      if (!p.energy_ledger && n.rfind("energy_", 0) == 0 && n != "energy_kinetic") continue;  // not booked
      if (!fluid && fluid_only_column(n)) continue;  // no soil pressure without the fluid
      rep.history.column(name);
    }
    L.steps_total = static_cast<uint64_t>(std::llround(p.duration / N / dt));
    if (L.steps_total == 0) {
      char line[220];
      std::snprintf(line, sizeof line, "duration %.3g s (prototype) is shorter than one DEM step (%.3g s prototype): give a longer "
                    "duration", p.duration, dt * N);
      throw InputError(line);
    }
    L.coupling_interval = fluid ? choose_coupling_interval(p, dt) : 0;
    L.next_history_time = sys.time;
    L.face_angle_before = p.face_angle_before;
    L.mh_at_start = count_bonds(sys, kMhBond);
    L.contact_bonds_at_start = count_bonds(sys, kContactBond);
    sys.energy.reset();
    L.energy_at_start = sys.kinetic_energy() + sys.elastic_energy();
    for (int32_t tag : {3, 4})
      for (std::size_t i = 0; i < sys.particles.size(); ++i)
        if (sys.particles.monitor[i] == tag) {
          L.monitor_ids.push_back(sys.particles.id[i]);
          L.monitor_origin.push_back(sys.particles.x[i]);
          L.monitor_origin.push_back(sys.particles.y[i]);
          break;
        }
    if (fluid) {
      coupling->map_particles_to_fluid(sys, *fluid);
      fluid->state.eps_old = fluid->state.eps;  // start from rest: no porosity change yet
      coupling->fluid_forces_on_particles(sys, *fluid);
      L.coupling_interval = choose_coupling_interval(p, dt, coupling->report.max_drag_rate);
    }
    start_monitoring(sys, fluid, p, N, rep.monitoring);
  }
  if (resume && !rep.monitoring.started) {
    // A checkpoint of a shake-couple before the lock-in monitoring: it starts here, its columns
    // NaN for the rows before.
    log_info("shake-couple: the checkpoint has no lock-in monitoring state; it starts at the resume time");
    start_monitoring(sys, fluid, p, N, rep.monitoring);
    const std::size_t rows = rep.history.rows();
    for (const char* name : kHistoryNames) {
      const std::string n = name;
      if ((!fluid && fluid_only_column(n)) || rep.history.find(n)) continue;
      if (n == "amp_input" || n == "amp_A" || n == "amp_B" || fluid_only_column(n)) rep.history.column(n).assign(rows, lockin::kNaN);
    }
  }
  rep.coupling_interval = L.coupling_interval;
  if (fluid) {
    char line[240];
    std::snprintf(line, sizeof line,
                  "shake-couple: fluid grid %ld x %ld (cells %.3g x %.3g m); one fluid step per %ld DEM steps while shaking "
                  "(dt_f = %.3g s), up to %.3g s once the input has ended",
                  fluid->state.nx, fluid->state.ny, fluid->state.dx, fluid->state.dy, L.coupling_interval,
                  L.coupling_interval * dt, p.max_fluid_step_quiet);
    log_info(line);
  }
  const double t_end = sys.time + static_cast<double>(L.steps_total - L.steps_done) * dt;
  std::vector<double> frame_model_times;
  for (double t : p.frame_times) frame_model_times.push_back(t / N);
  std::sort(frame_model_times.begin(), frame_model_times.end());
  if (!resume) {
    // frames already behind the stage clock (a continued shake-couple) are not repeated
    while (L.next_frame < frame_model_times.size() && frame_model_times[L.next_frame] < sys.time + 0.5 * dt) ++L.next_frame;
    rep.frames.push_back(make_frame(sys, fluid, coupling, rep.monitoring));
  }
  const double proto_total = static_cast<double>(L.steps_total) * dt * N;
  const double t_run0 = sys.time - static_cast<double>(L.steps_done) * dt;
  Progress prog("shake-couple", proto_total);
  double fluid_seconds = 0.0;
  CheckpointClock checkpoint_clock(p.checkpoint_minutes, p.checkpoint_every_steps);
  // A monitored disk's index: where it was last time unless a rebuild has re-sorted the disks.
  std::vector<std::size_t> monitor_index(L.monitor_ids.size(), 0);
  auto index_of = [&](std::size_t k) -> std::size_t {
    const uint64_t id = L.monitor_ids[k];
    const std::size_t n = sys.particles.size();
    if (monitor_index[k] < n && sys.particles.id[monitor_index[k]] == id) return monitor_index[k];
    for (std::size_t i = 0; i < n; ++i)
      if (sys.particles.id[i] == id) return monitor_index[k] = i;
    return n;
  };
  IntactBondCounter intact_bonds(sys);
  GroupIndex monitor_groups;
  std::vector<uint8_t> soil_flags;
  double max_term = 0;
  while (L.steps_done < L.steps_total) {
    if (motion.enabled()) {
      // Secant velocity: the walls land exactly on x_w(t + dt), so the box cannot drift.
      const double vx = (motion.displacement(sys.time + dt) - motion.displacement(sys.time)) / dt;
      for (auto& w : sys.walls) w.velocity = {vx, 0.0};
    }
    const bool last = L.steps_done + 1 == L.steps_total;
    const bool record = last || sys.time + dt >= L.next_history_time - 0.5 * dt;
    StepMeasures m = sys.advance(1, record);
    ++L.steps_done;
    ++L.steps_since_fluid;
    const uint64_t fluid_steps_before = L.fluid_steps;
    if (fluid && L.steps_since_fluid >= static_cast<uint64_t>(L.coupling_interval)) {
      const auto tf = std::chrono::steady_clock::now();
      coupling->map_particles_to_fluid(sys, *fluid);
      const double dt_f = static_cast<double>(L.steps_since_fluid) * dt;
      fluid->step(dt_f);
      coupling->fluid_forces_on_particles(sys, *fluid);
      L.steps_since_fluid = 0;
      ++L.fluid_steps;
      L.mass_residual_max = std::max(L.mass_residual_max, std::fabs(fluid->state.last_mass_residual));
      // The next interval: 1/(20 f_m) while the input acts, the CFL-bounded quiet step after it.
      if (p.coupling_interval > 0) {
        L.coupling_interval = p.coupling_interval;
      } else if (motion.active(sys.time + L.coupling_interval * dt) || (motion.enabled() && sys.time < motion.end_time())) {
        L.coupling_interval = choose_coupling_interval(p, dt, coupling->report.max_drag_rate);
      } else {
        double limit = std::min(p.max_fluid_step_quiet, p.fluid_cfl * fluid->advective_time_step_limit());
        if (coupling->report.max_drag_rate > 0) limit = std::min(limit, 1.0 / coupling->report.max_drag_rate);
        L.coupling_interval = std::max(1L, static_cast<long>(std::floor(limit / dt)));
      }
      if (fluid->advective_time_step_limit() < dt_f)
        log_warning("the fluid's advective CFL limit is below the fluid step; lower coupling_interval or max_fluid_step");
      fluid_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - tf).count();
    }
    // The soil cells' p', once per fluid step (docs/shaking.md, "Monitoring: A, B, lock-in, soil pore pressure").
    if (fluid && L.fluid_steps != fluid_steps_before)
      sample_cells(fluid->state, sys.time, p.monitoring.soil_porosity, rep.monitoring, soil_flags);
    if (record) {
      auto& H = rep.history;
      const double t = sys.time;
      H.column("time").push_back(t);
      H.column("max_particle_speed").push_back(m.max_speed);
      H.column("input_acc").push_back(motion.acceleration(t));
      H.column("input_acc_nominal").push_back(motion.nominal_acceleration(t));
      H.column("base_displacement").push_back(motion.displacement(t));
      H.column("acc_A").push_back(monitored_acceleration(sys, 1));
      H.column("acc_B").push_back(monitored_acceleration(sys, 2));
      const char* dx_names[2] = {"disp_C", "disp_D"};
      const char* dy_names[2] = {"disp_C_y", "disp_D_y"};
      for (std::size_t k = 0; k < 2; ++k) {
        double dx = std::nan(""), dy = std::nan("");
        if (k < L.monitor_ids.size()) {
          const std::size_t i = index_of(k);
          if (i < sys.particles.size()) {
            dx = sys.particles.x[i] - L.monitor_origin[2 * k];
            dy = sys.particles.y[i] - L.monitor_origin[2 * k + 1];
          }
        }
        H.column(dx_names[k]).push_back(dx);
        H.column(dy_names[k]).push_back(dy);
      }
      intact_bonds.update(sys);
      const uint64_t mh = intact_bonds.mh();
      H.column("mh_bonds_intact_fraction").push_back(L.mh_at_start ? static_cast<double>(mh) / L.mh_at_start : 1.0);
      H.column("mh_bonds_intact").push_back(static_cast<double>(mh));
      H.column("contact_bonds_intact").push_back(static_cast<double>(intact_bonds.contact()));
      if (fluid) {
        const auto [mn, mx] = std::minmax_element(fluid->state.p.begin(), fluid->state.p.end());
        H.column("excess_pressure_min").push_back(*mn);
        H.column("excess_pressure_max").push_back(*mx);
        H.column("fluid_mass_residual").push_back(fluid->state.last_mass_residual);
        H.column("magnus_fraction_above_005").push_back(coupling->report.magnus_fraction_above_005);
        H.column("magnus_max_ratio").push_back(coupling->report.magnus_max_ratio);
      } else {
        for (const char* n : {"excess_pressure_min", "excess_pressure_max", "fluid_mass_residual", "magnus_fraction_above_005",
                              "magnus_max_ratio"})
          H.column(n).push_back(0.0);
      }
      const auto& E = sys.energy;
      const double kin = sys.kinetic_energy(), el = p.energy_ledger ? sys.elastic_energy() : 0.0;
      H.column("energy_kinetic").push_back(kin);
      // With the ledger off only the kinetic energy is known: no columns of zeros that read as a ledger.
      if (p.energy_ledger) {
        H.column("energy_elastic").push_back(el);
        H.column("energy_work_gravity").push_back(E.work_gravity);
        H.column("energy_work_walls").push_back(E.work_walls);
        H.column("energy_work_fluid").push_back(E.work_external);
        H.column("energy_dashpot").push_back(E.dashpot);
        H.column("energy_friction").push_back(E.friction);
        H.column("energy_hysteresis").push_back(E.hysteresis);
        H.column("energy_rolling").push_back(E.rolling);
        H.column("energy_bond_breakage").push_back(E.bond_breakage);
        H.column("energy_local_damping").push_back(E.local_damping);
        const double residual = kin + el - L.energy_at_start - (E.work_gravity + E.work_walls + E.work_external) + E.dissipated();
        H.column("energy_residual").push_back(residual);
      }
      if (p.energy_ledger) {
        max_term = std::max({max_term, std::fabs(kin - rep.history.column("energy_kinetic").front()),
                             std::fabs(E.work_gravity), std::fabs(E.work_walls), std::fabs(E.work_external),
                             std::fabs(E.dissipated())});
        const double residual = H.column("energy_residual").back();
        if (max_term > 0) rep.energy_residual_max_relative = std::max(rep.energy_residual_max_relative, std::fabs(residual) / max_term);
      }
      H.column("coupling_interval").push_back(static_cast<double>(fluid ? L.coupling_interval : 0));
      H.column("particles_removed").push_back(static_cast<double>(sys.removed_particles));
      {
        auto& M = rep.monitoring;
        sample_disk_groups(sys, motion.acceleration(t), M, monitor_groups);
        H.column("amp_input").push_back(M.amp_input);
        H.column("amp_A").push_back(M.amp_A);
        H.column("amp_B").push_back(M.amp_B);
        if (fluid) {
          H.column("soil_pressure_p01").push_back(M.soil_p01);
          H.column("soil_pressure_p50").push_back(M.soil_p50);
          H.column("soil_pressure_p99").push_back(M.soil_p99);
          H.column("soil_pressure_amp_p50").push_back(M.soil_amp_p50);
          H.column("soil_pressure_amp_p99").push_back(M.soil_amp_p99);
          H.column("soil_cells").push_back(M.soil_cells);
        }
      }
      while (L.next_history_time <= sys.time + 0.5 * dt)
        L.next_history_time += motion.active(sys.time) ? p.history_interval_shaking : p.history_interval;
      char extra[200];
      std::snprintf(extra, sizeof extra, "prototype t = %.4g s  vmax %.3g m/s  input %.3g g  MH bonds %.1f %%  p_ex %.3g..%.3g Pa",
                    sys.time * N, m.max_speed, motion.acceleration(t) / (9.81 * N),
                    100.0 * H.column("mh_bonds_intact_fraction").back(), H.column("excess_pressure_min").back(),
                    H.column("excess_pressure_max").back());
      prog.update((sys.time - t_run0) * N, extra);
    }
    while (L.next_frame < frame_model_times.size() && sys.time >= frame_model_times[L.next_frame] - 0.5 * dt) {
      rep.frames.push_back(make_frame(sys, fluid, coupling, rep.monitoring));
      ++L.next_frame;
    }
    // Checkpoint at a fluid-step boundary, where the loop's state is smallest.
    if (write_checkpoint && L.steps_done < L.steps_total && (!fluid || L.steps_since_fluid == 0)) {
      const bool stop_here = p.stop_at > 0 && (sys.time - t_run0) * N >= p.stop_at - 0.5 * dt * N;
      if (checkpoint_clock.due(L.steps_done) || stop_here) {
        rep.steps = static_cast<long>(L.steps_done);
        rep.fluid_steps = static_cast<long>(L.fluid_steps);
        if (coupling) {
          L.magnus_max_ratio = coupling->report.magnus_max_ratio;
          L.magnus_fraction_above_005 = coupling->report.magnus_fraction_above_005;
          L.max_drag_rate = coupling->report.max_drag_rate;
        }
        write_checkpoint(rep);
        checkpoint_clock.written();
        if (p.stop_after_checkpoint || stop_here) throw StopRequested{};
      }
    }
  }
  (void)t_end;
  if (rep.frames.empty() || rep.frames.back().time != sys.time) rep.frames.push_back(make_frame(sys, fluid, coupling, rep.monitoring));
  rep.steps = static_cast<long>(L.steps_done);
  rep.fluid_steps = static_cast<long>(L.fluid_steps);
  rep.coupling_interval = L.coupling_interval;
  rep.fluid_seconds = fluid_seconds;
  rep.total_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  prog.finish();
  return rep;
}

}  // namespace mhslide
