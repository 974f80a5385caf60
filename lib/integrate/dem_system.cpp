#include "integrate/dem_system.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>

#ifdef _OPENMP
#include <omp.h>
#endif

#include "contact/bonded_jiang.hpp"
#include "core/error.hpp"
#include "core/progress.hpp"

namespace mhslide {

namespace {

inline int omp_threads_now() {
#ifdef _OPENMP
  return omp_get_num_threads();
#else
  return 1;
#endif
}
inline int omp_thread_id() {
#ifdef _OPENMP
  return omp_get_thread_num();
#else
  return 0;
#endif
}

// Adapters so the kernel can call either law through one interface. kLedger selects the law's
// instantiation that also reports its energy terms. release() books the springs of an unbonded
// contact whose disks separate (its history is dropped: the stored shear and rolling energy goes).
// The law's dashpot constants (square roots of the stiffnesses, or the Kelvin-Voigt coefficients)
// are evaluated once per force loop, here, not per contact.
template <bool kLedger>
struct JiangLaw {
  UnbondedJiangParams p;
  DashpotConstants dashpots = unbonded_jiang_dashpots(p);
  ContactForces operator()(const ContactKinematics& k, ContactHistory& h) const {
    return unbonded_jiang<kLedger>(p, dashpots, k, h);
  }
  void release(const ContactHistory& h, double common_radius, double& friction, double& rolling) const {
    friction += spring_energy(p.shear_stiffness, h.shear_force);
    if (p.rolling_width_ratio > 0.0)
      rolling += jiang_rolling_energy({p.normal_stiffness, p.rolling_width_ratio}, common_radius, h.rolling_moment);
  }
};
template <bool kLedger>
struct JiangBondedLaw : JiangLaw<kLedger> {
  BondState* bonds;
  JiangBondedLaw(const UnbondedJiangParams& law, BondState* b) : JiangLaw<kLedger>{law}, bonds(b) {}
  ContactForces operator()(const ContactKinematics& k, ContactHistory& h) const {
    return bonded_jiang<kLedger>(this->p, this->dashpots, k, h, bonds);
  }
};
template <bool kLedger>
struct PeerLaw {
  LinearPeerParams p;
  ContactForces operator()(const ContactKinematics& k, ContactHistory& h) const { return linear_peer<kLedger>(p, k, h); }
  void release(const ContactHistory& h, double, double& friction, double&) const {
    friction += spring_energy(p.shear_stiffness, h.shear_force);
  }
};

}  // namespace

int DemSystem::threads() const {
  int t = settings.threads;
#ifdef _OPENMP
  if (t <= 0) t = omp_get_max_threads();
#else
  t = 1;
#endif
  // A thread needs enough disks to pay for the parallel regions of a step (three per step):
  // below min_particles_per_thread disks each, fewer threads are used (measured: 1,100 disks on
  // two threads of this machine run slower than on one).
  const long by_size = std::max<long>(1, static_cast<long>(particles.size()) / std::max<long>(1, settings.min_particles_per_thread));
  return static_cast<int>(std::max<long>(1, std::min<long>(t, by_size)));
}

double DemSystem::critical_time_step() const {
  double m_min = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < particles.size(); ++i) m_min = std::min(m_min, disk_mass(particles.radius[i], particles.density[i]));
  double k_max = settings.law == ContactLaw::linear_peer ? settings.peer.critical_stiffness()
                                                          : settings.jiang.critical_stiffness();
  for (const auto& b : bonds)
    if (b.kind != kUnbonded) k_max = std::max({k_max, b.normal_stiffness, 3.0 * b.shear_stiffness});
  return std::sqrt(m_min / k_max);
}

void DemSystem::initialize() {
  const std::size_t n = particles.size();
  if (n == 0) throw InputError("the scene has no particles: check the input file or the generation options");
  for (std::size_t i = 0; i < n; ++i) {
    if (!(particles.radius[i] > 0)) throw InputError("particle id " + std::to_string(particles.id[i]) + " has non-positive radius");
    if (!(particles.density[i] > 0)) throw InputError("particle id " + std::to_string(particles.id[i]) + " has non-positive density");
  }
  {
    // update_derived() resets the working arrays; keep restored forces (exact resume).
    std::vector<double> fx, fy, tq;
    if (forces_restored) { fx = particles.fx; fy = particles.fy; tq = particles.torque; }
    particles.update_derived();
    if (forces_restored && fx.size() == n) { particles.fx = fx; particles.fy = fy; particles.torque = tq; }
    else forces_restored = false;
  }
  const double crit = critical_time_step();
  dt_ = settings.time_step > 0 ? settings.time_step : settings.time_step_factor * crit;
  if (!(dt_ > 0) || dt_ > crit) {
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  "time step %.4g s is above the critical step %.4g s (sqrt(m_min/k_max)); lower time_step or "
                  "time_step_factor below 1 (default 0.2)",
                  dt_, crit);
    throw InputError(buf);
  }
  double r_max = *std::max_element(particles.radius.begin(), particles.radius.end());
  skin_ = settings.skin > 0 ? settings.skin : 0.2 * r_max;
  if (lists_restored && contacts.start.size() == n + 1 && contacts.reference_x.size() == n) {
    // keep the restored lists; the skin criterion continues from the stored reference positions
    max_disp2_ = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const double dx = particles.x[i] - contacts.reference_x[i], dy = particles.y[i] - contacts.reference_y[i];
      max_disp2_ = std::max(max_disp2_, dx * dx + dy * dy);
    }
  } else {
    rebuild_neighbors();  // imports pending records (file order) before sorting
  }
  pending_records_.clear();
  if (!forces_restored) evaluate_forces_frozen_history();
}

void DemSystem::set_pending_contacts(std::vector<ContactRecord> records) { pending_records_ = std::move(records); }

void DemSystem::evaluate_forces_frozen_history() {
  auto saved = contacts.history;
  auto saved_w = contacts.wall_history;
  // The bond store is contact history too: a frozen evaluation must neither advance a bond's
  // springs nor break (and log) it, or the restored history would point at a broken bond.
  auto saved_bonds = bonds;
  const std::size_t saved_breaks = breaks.size();
  compute_forces_dispatch(/*book=*/false, /*measure=*/true);  // the ledger keeps the dashpot forces, books nothing
  contacts.history.swap(saved);
  contacts.wall_history.swap(saved_w);
  bonds.swap(saved_bonds);
  breaks.resize(saved_breaks);
}

bool DemSystem::needs_rebuild() const {
  double wall_max = 0;
  for (const auto& w : walls) wall_max = std::max(wall_max, norm(w.displacement_since_build));
  double pmax = std::sqrt(max_disp2_);
  return 2.0 * pmax > skin_ || pmax + wall_max > skin_;
}

void DemSystem::remove_escaped() {
  if (!settings.use_domain) return;
  auto& p = particles;
  std::vector<uint8_t> keep(p.size(), 1);
  std::size_t gone = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (!(p.x[i] >= settings.domain_x0 && p.x[i] <= settings.domain_x1 && p.y[i] >= settings.domain_y0 &&
          p.y[i] <= settings.domain_y1)) {
      keep[i] = 0;
      ++gone;
      char buf[200];
      std::snprintf(buf, sizeof buf, "particle id %llu left the domain at (%.4g, %.4g) m, t = %.6g s: removed",
                    (unsigned long long)p.id[i], p.x[i], p.y[i], time);
      log_warning(buf);
    }
  }
  if (!gone) return;
  removed_particles += remove_particles(keep);
}

std::vector<ContactRecord> DemSystem::export_contacts() const {
  std::vector<ContactRecord> out;
  const auto& c = contacts;
  for (uint32_t i = 0; i + 1 < c.start.size(); ++i) {
    for (uint32_t e = c.start[i]; e < c.start[i + 1]; ++e)
      if (history_is_active(c.history[e])) out.push_back({i, c.partner[e], false, c.history[e]});
    for (uint32_t e = c.wall_start[i]; e < c.wall_start[i + 1]; ++e)
      if (history_is_active(c.wall_history[e])) out.push_back({i, c.wall_id[e], true, c.wall_history[e]});
  }
  return out;
}

void DemSystem::import_contacts(const std::vector<ContactRecord>& records) {
  auto& c = contacts;
  for (const auto& r0 : records) {
    ContactRecord r = r0;
    if (!r.is_wall && r.j < r.i) std::swap(r.i, r.j);
    if (r.i + 1 >= c.start.size()) continue;
    bool found = false;
    if (r.is_wall) {
      for (uint32_t e = c.wall_start[r.i]; e < c.wall_start[r.i + 1]; ++e)
        if (c.wall_id[e] == r.j) { c.wall_history[e] = r.history; found = true; break; }
    } else {
      for (uint32_t e = c.start[r.i]; e < c.start[r.i + 1]; ++e)
        if (c.partner[e] == r.j) { c.history[e] = r.history; found = true; break; }
    }
    (void)found;  // a record beyond the cutoff carries no force: it is dropped
  }
}

void DemSystem::rebuild_neighbors() {
  auto& p = particles;
  const std::size_t n = p.size();
  // 1. Keep the history of the old lists, addressed by particle index.
  std::vector<ContactRecord> old = contacts.start.size() == n + 1 ? export_contacts() : std::vector<ContactRecord>{};
  old.insert(old.end(), pending_records_.begin(), pending_records_.end());
  pending_records_.clear();

  // 2. Cell grid over the particles' bounding box; cells >= 2 r_max + skin (exact search).
  double r_max = 0, x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  for (std::size_t i = 0; i < n; ++i) {
    r_max = std::max(r_max, p.radius[i]);
    x0 = std::min(x0, p.x[i]); x1 = std::max(x1, p.x[i]);
    y0 = std::min(y0, p.y[i]); y1 = std::max(y1, p.y[i]);
  }
  const double cell = 2.0 * r_max + skin_;
  const long ncx = std::max(1L, static_cast<long>((x1 - x0) / cell) + 1);
  const long ncy = std::max(1L, static_cast<long>((y1 - y0) / cell) + 1);
  if (static_cast<double>(ncx) * static_cast<double>(ncy) > 4e8)
    throw RunError("particles are spread over too large an area for the cell grid: a particle has escaped; set a domain");
  std::vector<uint32_t> cell_of(n);
  for (std::size_t i = 0; i < n; ++i) {
    long cx = static_cast<long>((p.x[i] - x0) / cell), cy = static_cast<long>((p.y[i] - y0) / cell);
    cx = std::clamp(cx, 0L, ncx - 1); cy = std::clamp(cy, 0L, ncy - 1);
    cell_of[i] = static_cast<uint32_t>(cy * ncx + cx);
  }
  // Counting sort by cell (stable, so deterministic).
  const std::size_t ncell = static_cast<std::size_t>(ncx * ncy);
  std::vector<uint32_t> cell_start(ncell + 1, 0);
  for (auto c : cell_of) cell_start[c + 1]++;
  for (std::size_t c = 0; c < ncell; ++c) cell_start[c + 1] += cell_start[c];
  std::vector<uint32_t> order(n);
  {
    std::vector<uint32_t> fill(cell_start.begin(), cell_start.end() - 1);
    for (uint32_t i = 0; i < n; ++i) order[fill[cell_of[i]]++] = i;
  }
  if (settings.sort_particles) {
    std::vector<uint32_t> new_index(n);
    for (uint32_t k = 0; k < n; ++k) new_index[order[k]] = k;
    p.permute(order);
    if (external.fx.size() == n) {  // the coupling's per-disk forces follow their disks
      for (auto* v : {&external.fx, &external.fy, &external.drag_rate, &external.ux, &external.uy, &external.magnus_ratio, &external.inertia_factor}) {
        if (v->size() != n) continue;  // a diagnostic not filled yet
        std::vector<double> t(n);
        for (uint32_t k = 0; k < n; ++k) t[k] = (*v)[order[k]];
        v->swap(t);
      }
    }
    for (auto& r : old) {
      r.i = new_index[r.i];
      if (!r.is_wall) r.j = new_index[r.j];
    }
    std::vector<uint32_t> new_cell(n);
    for (uint32_t k = 0; k < n; ++k) new_cell[k] = cell_of[order[k]];
    cell_of.swap(new_cell);
    std::iota(order.begin(), order.end(), 0u);  // particles are now in cell order
  }
  // cell_members: the particles of each cell, in ascending index.
  std::vector<uint32_t>& members = order;
  // The held prefix: the cell rows wholly below hold_below_y (sorted order: a prefix of the arrays).
  held_ = held_boundary_ = 0;
  if (settings.sort_particles && std::isfinite(hold_below_y) && hold_below_y > y0) {
    const long row = std::min(ncy, static_cast<long>(std::floor((hold_below_y - y0) / cell)));
    if (row >= 1) {
      held_ = cell_start[static_cast<std::size_t>(row * ncx)];
      held_boundary_ = cell_start[static_cast<std::size_t>((row - 1) * ncx)];
      for (uint32_t i = 0; i < held_; ++i) { p.vx[i] = p.vy[i] = p.omega[i] = 0.0; }
    }
  }

  // 3. Pair list (half stencil: own cell with j > i, then the four forward cells).
  auto& c = contacts;
  c.start.assign(n + 1, 0);
  c.partner.clear();
  c.partner.reserve(n * 3);
  const int sx[4] = {1, -1, 0, 1}, sy[4] = {0, 1, 1, 1};
  std::vector<uint32_t> tmp;
  for (uint32_t i = 0; i < n; ++i) {
    tmp.clear();
    const uint32_t ci = cell_of[i];
    const long cx = ci % ncx, cy = ci / ncx;
    const double xi = p.x[i], yi = p.y[i], ri = p.radius[i];
    auto scan = [&](long cxx, long cyy, bool same) {
      if (cxx < 0 || cxx >= ncx || cyy >= ncy) return;
      const std::size_t cc = static_cast<std::size_t>(cyy * ncx + cxx);
      for (uint32_t m = cell_start[cc]; m < cell_start[cc + 1]; ++m) {
        const uint32_t j = members[m];
        if (same && j <= i) continue;
        const double dx = p.x[j] - xi, dy = p.y[j] - yi, cut = ri + p.radius[j] + skin_;
        if (dx * dx + dy * dy < cut * cut) tmp.push_back(j);
      }
    };
    scan(cx, cy, true);
    for (int s = 0; s < 4; ++s) scan(cx + sx[s], cy + sy[s], false);
    std::sort(tmp.begin(), tmp.end());
    // With sorting on, partners are > i; otherwise store the pair under the smaller index.
    for (auto j : tmp) c.partner.push_back(j);
    c.start[i + 1] = static_cast<uint32_t>(c.partner.size());
  }
  if (!settings.sort_particles) {
    // Normalise to j > i: rebuild from the (i, j) pairs.
    std::vector<std::pair<uint32_t, uint32_t>> pairs;
    pairs.reserve(c.partner.size());
    for (uint32_t i = 0; i < n; ++i)
      for (uint32_t e = c.start[i]; e < c.start[i + 1]; ++e) pairs.emplace_back(std::min(i, c.partner[e]), std::max(i, c.partner[e]));
    std::sort(pairs.begin(), pairs.end());
    c.start.assign(n + 1, 0);
    c.partner.clear();
    for (auto& pr : pairs) { c.start[pr.first + 1]++; c.partner.push_back(pr.second); }
    for (std::size_t i = 0; i < n; ++i) c.start[i + 1] += c.start[i];
  }
  c.history.assign(c.partner.size(), ContactHistory{});

  // 4. Wall candidates.
  c.wall_start.assign(n + 1, 0);
  c.wall_id.clear();
  for (uint32_t i = 0; i < n; ++i) {
    for (uint32_t w = 0; w < walls.size(); ++w) {
      if (!walls[w].active) continue;
      Vec2 q = closest_point_on_segment(walls[w].a, walls[w].b, {p.x[i], p.y[i]});
      double dx = q.x - p.x[i], dy = q.y - p.y[i], cut = p.radius[i] + skin_;
      if (dx * dx + dy * dy < cut * cut) c.wall_id.push_back(w);
    }
    c.wall_start[i + 1] = static_cast<uint32_t>(c.wall_id.size());
  }
  c.wall_history.assign(c.wall_id.size(), ContactHistory{});
  for (auto& w : walls) w.displacement_since_build = {};
  dash_valid_ = false;  // the ledger's per-disk dashpot forces are in the old order

  // 5. Carry the history over.
  import_contacts(old);
  compact_bonds();
  c.reference_x = p.x;
  c.reference_y = p.y;
  max_disp2_ = 0;
  c.builds++;
}

// The bond store in the order the force loop visits the contacts, without the broken bonds: the
// loop then reads it as a stream (on the paper slope the scattered reads cost a quarter of the
// force loop). A bond no contact refers to any more (its record dropped) goes too.
void DemSystem::compact_bonds() {
  if (bonds.empty()) return;
  std::vector<BondState> ordered;
  ordered.reserve(bonds.size());
  auto take = [&](std::vector<ContactHistory>& hist) {
    for (auto& h : hist) {
      if (h.bond < 0) continue;
      const BondState& b = bonds[static_cast<std::size_t>(h.bond)];
      if (b.kind == kUnbonded) { h.bond = -1; continue; }
      h.bond = static_cast<int32_t>(ordered.size());
      ordered.push_back(b);
    }
  };
  take(contacts.history);
  take(contacts.wall_history);
  bonds.swap(ordered);
}

std::size_t DemSystem::touching_contacts() const { return touching_; }

void DemSystem::check_time_step() const {
  const double crit = critical_time_step();
  if (dt_ > crit) {
    char buf[256];
    std::snprintf(buf, sizeof buf, "time step %.4g s is above the critical step %.4g s of the bonded assembly; lower "
                  "time_step_factor or the bond stiffness", dt_, crit);
    throw InputError(buf);
  }
}

std::size_t DemSystem::intact_bonds(int32_t kind) const {
  std::size_t n = 0;
  for (const auto& b : bonds) n += b.kind == kind;
  return n;
}

std::size_t DemSystem::remove_particles(const std::vector<uint8_t>& keep) {
  auto& p = particles;
  auto records = export_contacts();
  std::vector<int64_t> new_index(p.size(), -1);
  int64_t k = 0;
  for (std::size_t i = 0; i < p.size(); ++i)
    if (keep[i]) new_index[i] = k++;
  std::vector<ContactRecord> kept;
  for (auto r : records) {
    const bool gone = new_index[r.i] < 0 || (!r.is_wall && new_index[r.j] < 0);
    if (gone) {
      if (r.history.bond >= 0) bonds[r.history.bond].kind = kUnbonded;  // removed with its disk
      continue;
    }
    r.i = static_cast<uint32_t>(new_index[r.i]);
    if (!r.is_wall) r.j = static_cast<uint32_t>(new_index[r.j]);
    kept.push_back(r);
  }
  if (external.fx.size() == keep.size()) {
    for (auto* v : {&external.fx, &external.fy, &external.drag_rate, &external.ux, &external.uy, &external.magnus_ratio, &external.inertia_factor}) {
      if (v->size() != keep.size()) continue;
      std::size_t w = 0;
      for (std::size_t k = 0; k < keep.size(); ++k)
        if (keep[k]) (*v)[w++] = (*v)[k];
      v->resize(w);
    }
  }
  const std::size_t gone = p.compact(keep);
  contacts.clear();
  pending_records_ = std::move(kept);
  rebuild_neighbors();
  return gone;
}

template <bool kLedger, class Law>
void DemSystem::compute_forces(const Law& law, bool book, bool measure) {
  auto& p = particles;
  auto& c = contacts;
  const uint32_t n = static_cast<uint32_t>(p.size());
  const int nthreads = threads();
  if (ghosts_.size() != static_cast<std::size_t>(nthreads)) ghosts_.assign(nthreads, {});
  if (breaks_thread_.size() != static_cast<std::size_t>(nthreads)) breaks_thread_.assign(nthreads, {});
  const double time = this->time + dt_;  // the forces are those at the end of the step
  if (wall_reaction_thread_.size() != static_cast<std::size_t>(nthreads)) wall_reaction_thread_.assign(nthreads, {});
  for (auto& v : wall_reaction_thread_) v.assign(walls.size(), Vec2{});
  if constexpr (kLedger) {
    if (dash_ghosts_.size() != static_cast<std::size_t>(nthreads)) dash_ghosts_.assign(nthreads, {});
    if (wall_dash_thread_.size() != static_cast<std::size_t>(nthreads)) wall_dash_thread_.assign(nthreads, {});
    for (auto& v : wall_dash_thread_) v.assign(walls.size(), Vec2{});
    if (ledger_thread_.size() != static_cast<std::size_t>(nthreads)) ledger_thread_.assign(nthreads, {});
    for (auto& v : ledger_thread_) v = LedgerSums{};
    dash_.resize(n);
  }
  const double dt = dt_;
  const bool predicted = settings.dashpot_velocity == DashpotVelocity::predicted;
  const double* __restrict rvx = predicted ? p.vx_pred.data() : p.vx.data();
  const double* __restrict rvy = predicted ? p.vy_pred.data() : p.vy.data();
  const double* __restrict rom = predicted ? p.omega_pred.data() : p.omega.data();
  const double* __restrict X = p.x.data();
  const double* __restrict Y = p.y.data();
  const double* __restrict VX = p.vx.data();
  const double* __restrict VY = p.vy.data();
  const double* __restrict OM = p.omega.data();
  const double* __restrict R = p.radius.data();
  const double* __restrict M = p.mass.data();
  double* __restrict FX = p.fx.data();
  double* __restrict FY = p.fy.data();
  double* __restrict TQ = p.torque.data();
  [[maybe_unused]] Dash* __restrict DS = dash_.data();
  const uint32_t* __restrict start = c.start.data();
  const uint32_t* __restrict partner = c.partner.data();
  ContactHistory* __restrict hist = c.history.data();
  double force_sum = 0;
  std::size_t touching = 0;
  const bool stress = settings.accumulate_stress;
  double sxx = 0, sxy = 0, syx = 0, syy = 0;

#pragma omp parallel num_threads(nthreads) reduction(+ : force_sum, touching, sxx, sxy, syx, syy)
  {
    // A private copy: nothing the loop writes can alias the law's constants, so the compiler keeps
    // their derived values (square roots of the stiffnesses) out of the contact loop.
    const Law law_local = law;
    const uint32_t held = held_;
    const int tid = omp_thread_id();
    const int nt = omp_threads_now();
    // Each thread takes a run of disks with an equal share of the neighbour pairs (the work), not
    // of the disks: on a slope the dense, bonded ground has more pairs per disk than the surface.
    // (Held disks below held_boundary_ pair only with held disks: skipped.)
    const uint32_t b0 = held_boundary_ <= n ? held_boundary_ : 0;
    auto split = [&](int t) -> uint32_t {
      if (t <= 0) return b0;
      if (t >= nt) return n;
      const uint64_t w0 = static_cast<uint64_t>(start[b0]) + b0;
      const uint64_t target = w0 + (static_cast<uint64_t>(start[n]) + n - w0) * t / nt;  // pairs + one per disk
      uint32_t lo = b0, hi = n;
      while (lo < hi) {
        const uint32_t mid = lo + (hi - lo) / 2;
        if (static_cast<uint64_t>(start[mid]) + mid < target) lo = mid + 1;
        else hi = mid;
      }
      return lo;
    };
    const uint32_t i0 = split(tid), i1 = split(tid + 1);
    auto& ghosts = ghosts_[tid];
    ghosts.clear();
    auto& wreact = wall_reaction_thread_[tid];
    auto& breaks = breaks_thread_[tid];
    breaks.clear();
    // Ledger: this thread's energy sums and dashpot contributions to later threads' disks.
    [[maybe_unused]] double e_friction = 0, e_hysteresis = 0, e_rolling = 0, e_breakage = 0;
    [[maybe_unused]] std::vector<Ghost>* dghosts = nullptr;
    [[maybe_unused]] std::vector<Vec2>* wdash = nullptr;
    if constexpr (kLedger) {
      dghosts = &dash_ghosts_[tid];
      dghosts->clear();
      wdash = &wall_dash_thread_[tid];
      for (uint32_t i = i0; i < i1; ++i) DS[i] = Dash{0.0, 0.0, 0.0};
    }
    for (uint32_t i = i0; i < i1; ++i) { FX[i] = 0; FY[i] = 0; TQ[i] = 0; }
    for (uint32_t i = i0; i < i1; ++i) {
      const double xi = X[i], yi = Y[i], ri = R[i], mi = M[i];
      const double vxi = VX[i], vyi = VY[i], omi = OM[i];
      const double rvxi = rvx[i], rvyi = rvy[i], romi = rom[i];
      double fxi = 0, fyi = 0, tqi = 0;
      [[maybe_unused]] double dfxi = 0, dfyi = 0, dtqi = 0;
      const bool held_i = i < held;
      for (uint32_t e = start[i]; e < start[i + 1]; ++e) {
        const uint32_t j = partner[e];
        if (held_i && j < held) continue;  // both held: the contact keeps its state
        const double dx = X[j] - xi, dy = Y[j] - yi;
        const double rj = R[j], rsum = ri + rj;
        const double d2 = dx * dx + dy * dy;
        ContactHistory& h = hist[e];
        if (d2 >= rsum * rsum && h.bond < 0) {  // a bond holds its disks also across a gap
          if (history_is_active(h)) {
            if constexpr (kLedger) law_local.release(h, 2.0 * ri * rj / rsum, e_friction, e_rolling);
            h = ContactHistory{};
          }
          continue;
        }
        const double d = std::sqrt(d2);
        const double inv = 1.0 / d;
        const double nx = dx * inv, ny = dy * inv, tx = -ny, ty = nx;
        ContactKinematics k;
        k.overlap = rsum - d;
        const double dvx = VX[j] - vxi, dvy = VY[j] - vyi;
        k.shear_increment = ((dvx * tx + dvy * ty) - (omi * ri + OM[j] * rj)) * dt;
        k.rotation_increment = (omi - OM[j]) * dt;
        const double pvx = rvx[j] - rvxi, pvy = rvy[j] - rvyi;
        k.overlap_rate = -(pvx * nx + pvy * ny);
        k.shear_rate = (pvx * tx + pvy * ty) - (romi * ri + rom[j] * rj);
        k.rotation_rate = romi - rom[j];
        const double mj = M[j];
        const double inv_sums = 1.0 / ((mi + mj) * rsum);  // one division for both
        k.effective_mass = mi * mj * rsum * inv_sums;
        k.common_radius = 2.0 * ri * rj * (mi + mj) * inv_sums;
        const ContactForces f = law_local(k, h);
        if (f.broken) breaks.push_back({time, xi + ri * nx, yi + ri * ny, f.broken, f.broken_kind, i, j});
        const double Fx = f.normal * nx + f.shear * tx, Fy = f.normal * ny + f.shear * ty;
        const double tqj = -rj * f.shear - f.moment;
        fxi -= Fx; fyi -= Fy; tqi += -ri * f.shear + f.moment;
        if (j < i1) { FX[j] += Fx; FY[j] += Fy; TQ[j] += tqj; }
        else ghosts.push_back({j, Fx, Fy, tqj});
        if constexpr (kLedger) {
          e_friction += f.friction;
          e_hysteresis += f.hysteresis;
          e_rolling += f.rolling;
          e_breakage += f.breakage;
          const double Vx = f.normal_viscous * nx + f.shear_viscous * tx, Vy = f.normal_viscous * ny + f.shear_viscous * ty;
          const double vtqj = -rj * f.shear_viscous - f.moment_viscous;
          dfxi -= Vx; dfyi -= Vy; dtqi += -ri * f.shear_viscous + f.moment_viscous;
          if (j < i1) { DS[j].fx += Vx; DS[j].fy += Vy; DS[j].tq += vtqj; }
          else dghosts->push_back({j, Vx, Vy, vtqj});
        }
        if (stress) { sxx += dx * Fx; sxy += dx * Fy; syx += dy * Fx; syy += dy * Fy; }
        if (measure) force_sum += std::sqrt(f.normal * f.normal + f.shear * f.shear);
        ++touching;
      }
      // Disk-wall contacts: the wall plays j, with the disk's mass and R_bar = r_i (none for a held disk).
      for (uint32_t e = held_i ? c.wall_start[i + 1] : c.wall_start[i]; e < c.wall_start[i + 1]; ++e) {
        const uint32_t w = c.wall_id[e];
        const Wall& wall = walls[w];
        ContactHistory& h = c.wall_history[e];
        const Vec2 q = closest_point_on_segment(wall.a, wall.b, {xi, yi});
        const double dx = q.x - xi, dy = q.y - yi, d2 = dx * dx + dy * dy;
        if (d2 >= ri * ri || d2 == 0.0) {
          if (history_is_active(h)) {
            if constexpr (kLedger) law_local.release(h, ri, e_friction, e_rolling);
            h = ContactHistory{};
          }
          continue;
        }
        const double d = std::sqrt(d2), inv = 1.0 / d;
        const double nx = dx * inv, ny = dy * inv, tx = -ny, ty = nx;
        ContactKinematics k;
        k.overlap = ri - d;
        const double dvx = wall.velocity.x - vxi, dvy = wall.velocity.y - vyi;
        k.shear_increment = ((dvx * tx + dvy * ty) - omi * ri) * dt;
        k.rotation_increment = omi * dt;
        const double pvx = wall.velocity.x - rvxi, pvy = wall.velocity.y - rvyi;
        k.overlap_rate = -(pvx * nx + pvy * ny);
        k.shear_rate = (pvx * tx + pvy * ty) - romi * ri;
        k.rotation_rate = romi;
        k.effective_mass = mi;
        k.common_radius = ri;
        ContactForces f = law_local(k, h);
        if (wall.frictionless) {  // normal force only
          f.shear = f.moment = 0.0;
          h.shear_force = h.rolling_moment = 0.0;
          // The shear and rolling springs never act: nothing slips, no dashpot works.
          f.shear_viscous = f.moment_viscous = 0.0;
          f.friction = f.rolling = 0.0;
        }
        const double Fx = f.normal * nx + f.shear * tx, Fy = f.normal * ny + f.shear * ty;
        fxi -= Fx; fyi -= Fy; tqi += -ri * f.shear + f.moment;
        wreact[w].x += Fx; wreact[w].y += Fy;
        if constexpr (kLedger) {
          e_friction += f.friction;
          e_hysteresis += f.hysteresis;
          e_rolling += f.rolling;
          e_breakage += f.breakage;
          const double Vx = f.normal_viscous * nx + f.shear_viscous * tx, Vy = f.normal_viscous * ny + f.shear_viscous * ty;
          dfxi -= Vx; dfyi -= Vy; dtqi += -ri * f.shear_viscous + f.moment_viscous;
          (*wdash)[w].x += Vx; (*wdash)[w].y += Vy;
        }
        if (stress) { sxx += dx * Fx; sxy += dx * Fy; syx += dy * Fx; syy += dy * Fy; }
        if (measure) force_sum += std::sqrt(f.normal * f.normal + f.shear * f.shear);
        ++touching;
      }
      FX[i] += fxi; FY[i] += fyi; TQ[i] += tqi;
      if constexpr (kLedger) { DS[i].fx += dfxi; DS[i].fy += dfyi; DS[i].tq += dtqi; }
    }
    if constexpr (kLedger) {
      auto& sums = ledger_thread_[tid].s;
      sums[0] = e_friction; sums[1] = e_hysteresis; sums[2] = e_rolling; sums[3] = e_breakage;
    }
  }
  // Contributions to particles owned by later threads, applied in a fixed order.
  for (int t = 0; t < nthreads; ++t)
    for (const auto& g : ghosts_[t]) { FX[g.j] += g.fx; FY[g.j] += g.fy; TQ[g.j] += g.tq; }
  for (std::size_t w = 0; w < walls.size(); ++w) {
    Vec2 s{};
    for (int t = 0; t < nthreads; ++t) s = s + wall_reaction_thread_[t][w];
    walls[w].reaction = s;
  }
  if constexpr (kLedger) {
    for (int t = 0; t < nthreads; ++t)
      for (const auto& g : dash_ghosts_[t]) { DS[g.j].fx += g.fx; DS[g.j].fy += g.fy; DS[g.j].tq += g.tq; }
    wall_dash_.assign(walls.size(), Vec2{});
    for (std::size_t w = 0; w < walls.size(); ++w)
      for (int t = 0; t < nthreads; ++t) wall_dash_[w] = wall_dash_[w] + wall_dash_thread_[t][w];
    dash_valid_ = true;
    if (book) {
      double fr = 0, hy = 0, ro = 0, br = 0;
      for (int t = 0; t < nthreads; ++t) {
        const auto& sums = ledger_thread_[t].s;
        fr += sums[0]; hy += sums[1]; ro += sums[2]; br += sums[3];
      }
      energy.friction += fr;
      energy.hysteresis += hy;
      energy.rolling += ro;
      energy.bond_breakage += br;
    }
  } else {
    dash_valid_ = false;
  }
  if (measure) contact_force_sum_ = force_sum;
  touching_ = touching;
  if (stress) {
    contact_stress_sum[0] = sxx; contact_stress_sum[1] = sxy; contact_stress_sum[2] = syx; contact_stress_sum[3] = syy;
  }
  for (int t = 0; t < nthreads; ++t)
    for (auto b : breaks_thread_[t]) {
      b.id_i = p.id[b.id_i];  // the kernel stored indices
      b.id_j = p.id[b.id_j];
      breaks.push_back(b);
    }
}

void DemSystem::compute_forces_dispatch(bool book, bool measure) {
  if (energy.enabled) {
    if (settings.law == ContactLaw::linear_peer) compute_forces<true>(PeerLaw<true>{settings.peer}, book, measure);
    else if (bonds.empty()) compute_forces<true>(JiangLaw<true>{settings.jiang}, book, measure);
    else compute_forces<true>(JiangBondedLaw<true>{settings.jiang, bonds.data()}, book, measure);
  } else {
    if (settings.law == ContactLaw::linear_peer) compute_forces<false>(PeerLaw<false>{settings.peer}, book, measure);
    else if (bonds.empty()) compute_forces<false>(JiangLaw<false>{settings.jiang}, book, measure);
    else compute_forces<false>(JiangBondedLaw<false>{settings.jiang, bonds.data()}, book, measure);
  }
}

namespace {
// The coupling's per-disk forces as the kicks see them (all zero when there are none).
struct ExternalView {
  const double *fx = nullptr, *fy = nullptr, *rate = nullptr, *ux = nullptr, *uy = nullptr, *inertia = nullptr;
  ExternalView(const ExternalForces& e, std::size_t n) {
    if (!e.enabled || e.fx.size() != n) return;
    fx = e.fx.data(); fy = e.fy.data(); rate = e.drag_rate.data(); ux = e.ux.data(); uy = e.uy.data();
    if (e.inertia_factor.size() == n) inertia = e.inertia_factor.data();
  }
  double force_x(uint32_t i) const { return fx ? fx[i] : 0.0; }
  double force_y(uint32_t i) const { return fy ? fy[i] : 0.0; }
  // m/(m + m_w) of the disk's translation (the pore water riding with it; 1 without).
  double inertia_factor(uint32_t i) const { return inertia ? inertia[i] : 1.0; }
  // v <- v + h a, with the linear drag k (u - v) taken implicitly (stable for any k h); a already
  // holds the inertia factor f, and the drag's acceleration is f k (u - v).
  void kick(uint32_t i, double h, double ax, double ay, double& vx, double& vy) const {
    if (rate && rate[i] > 0.0) {
      const double k = rate[i] * inertia_factor(i), inv = 1.0 / (1.0 + h * k);
      vx = (vx + h * (ax + k * ux[i])) * inv;
      vy = (vy + h * (ay + k * uy[i])) * inv;
    } else {
      vx += h * ax;
      vy += h * ay;
    }
  }
  // The drag force per unit (disk) mass the implicit kick applied, k (u - v_new): the kick is
  // exactly v_new = v + h (a + f k (u - v_new)).
  double drag_x(uint32_t i, double vx_new) const { return rate && rate[i] > 0.0 ? rate[i] * (ux[i] - vx_new) : 0.0; }
  double drag_y(uint32_t i, double vy_new) const { return rate && rate[i] > 0.0 ? rate[i] * (uy[i] - vy_new) : 0.0; }
};

// Non-viscous local damping (PFC's): F - alpha |F| sign(v), per component.
inline double locally_damped(double f, double v, double alpha) {
  return alpha > 0 ? f - alpha * std::fabs(f) * (v > 0 ? 1.0 : (v < 0 ? -1.0 : 0.0)) : f;
}
// The local damping force itself, -alpha |F| sign(v).
inline double local_damping_force(double f, double v, double alpha) {
  return alpha > 0 ? -alpha * std::fabs(f) * (v > 0 ? 1.0 : (v < 0 ? -1.0 : 0.0)) : 0.0;
}

// The ledger's share of the half kicks: each force's work over a kick is F . (v_before + v_after)/2
// x h, the exact change of kinetic energy it makes (gravity; external incl. the implicit drag at
// the new velocity; local damping and dashpots, positive when dissipated). The optional terms are
// behind flags hoisted out of the loop.
struct KickLedger {
  double gravity = 0, external = 0, damping = 0, dashpot = 0;
  void store(double* s) const { s[0] = gravity; s[1] = external; s[2] = damping; s[3] = dashpot; }
};
}  // namespace

template <bool kLedger>
void DemSystem::first_half_kick_and_drift() {
  auto& p = particles;
  const uint32_t n = static_cast<uint32_t>(p.size());
  const double dt = dt_, h = 0.5 * dt, gx = gravity.x, gy = gravity.y, alpha = settings.local_damping;
  const bool predicted = settings.dashpot_velocity == DashpotVelocity::predicted;
  double* __restrict X = p.x.data();
  double* __restrict Y = p.y.data();
  double* __restrict VX = p.vx.data();
  double* __restrict VY = p.vy.data();
  double* __restrict OM = p.omega.data();
  double* __restrict AN = p.angle.data();
  const double* __restrict FX = p.fx.data();
  const double* __restrict FY = p.fy.data();
  const double* __restrict TQ = p.torque.data();
  const double* __restrict IM = p.inv_mass.data();
  const double* __restrict II = p.inv_inertia.data();
  const double* __restrict MS = p.mass.data();
  double* __restrict PX = p.vx_pred.data();
  double* __restrict PY = p.vy_pred.data();
  double* __restrict PO = p.omega_pred.data();
  const double* __restrict RX = contacts.reference_x.data();
  const double* __restrict RY = contacts.reference_y.data();
  double maxd2 = 0;
  const StaticBuoyancy buoy = buoyancy;
  const double gmag = std::sqrt(gx * gx + gy * gy);
  const double* __restrict RHO = p.density.data();
  const ExternalView ext(external, n);
  const int nthreads = threads();
  const uint32_t held = std::min<uint32_t>(held_, n);
  [[maybe_unused]] const Dash* DS = nullptr;
  [[maybe_unused]] const bool has_ext = ext.fx != nullptr;
  [[maybe_unused]] const double hh = 0.5 * h;
  if constexpr (kLedger) {
    if (ledger_thread_.size() < static_cast<std::size_t>(nthreads)) ledger_thread_.resize(nthreads);
    for (auto& v : ledger_thread_) v = LedgerSums{};
    if (dash_valid_ && dash_.size() == n) DS = dash_.data();
  }
#pragma omp parallel num_threads(nthreads)
  {
    [[maybe_unused]] KickLedger led;
#pragma omp for schedule(static) reduction(max : maxd2)
    for (uint32_t i = held; i < n; ++i) {  // held disks stay put
      // Gravity less the static buoyancy (if on): the body force per unit mass.
      const double bf = buoy.enabled ? 1.0 - buoy.density_at(Y[i], gmag) / RHO[i] : 1.0;
      const double fgx = MS[i] * gx * bf, fgy = MS[i] * gy * bf;
      const double Fx = FX[i] + fgx + ext.force_x(i), Fy = FY[i] + fgy + ext.force_y(i);
      [[maybe_unused]] const double vx0 = VX[i], vy0 = VY[i], om0 = OM[i];
      const double im = IM[i] * ext.inertia_factor(i);
      const double ax = locally_damped(Fx, VX[i], alpha) * im;
      const double ay = locally_damped(Fy, VY[i], alpha) * im;
      const double aw = locally_damped(TQ[i], OM[i], alpha) * II[i];
      ext.kick(i, h, ax, ay, VX[i], VY[i]);
      OM[i] += h * aw;
      if constexpr (kLedger) {
        const double mx = hh * (vx0 + VX[i]), my = hh * (vy0 + VY[i]), mw = hh * (om0 + OM[i]);
        led.gravity += fgx * mx + fgy * my;
        if (DS) led.dashpot -= DS[i].fx * mx + DS[i].fy * my + DS[i].tq * mw;
        if (has_ext)
          led.external += (ext.force_x(i) + MS[i] * ext.drag_x(i, VX[i])) * mx +
                          (ext.force_y(i) + MS[i] * ext.drag_y(i, VY[i])) * my;
        if (alpha > 0)
          led.damping -= local_damping_force(Fx, vx0, alpha) * mx + local_damping_force(Fy, vy0, alpha) * my +
                         local_damping_force(TQ[i], om0, alpha) * mw;
      }
      X[i] += dt * VX[i]; Y[i] += dt * VY[i]; AN[i] += dt * OM[i];
      if (predicted) { PX[i] = VX[i] + h * ax; PY[i] = VY[i] + h * ay; PO[i] = OM[i] + h * aw; }
      const double ddx = X[i] - RX[i], ddy = Y[i] - RY[i];
      maxd2 = std::max(maxd2, ddx * ddx + ddy * ddy);
    }
    if constexpr (kLedger) led.store(ledger_thread_[omp_thread_id()].s);
  }
  max_disp2_ = maxd2;
  if constexpr (kLedger) {
    double g = 0, x = 0, d = 0, v = 0;
    for (int t = 0; t < nthreads; ++t) {
      const auto& s = ledger_thread_[t].s;
      g += s[0]; x += s[1]; d += s[2]; v += s[3];
    }
    energy.work_gravity += g;
    energy.work_external += x;
    energy.local_damping += d;
    energy.dashpot += v;
    wall_step_.assign(walls.size(), Vec2{});
  }
  for (std::size_t w = 0; w < walls.size(); ++w) {
    Wall& wl = walls[w];
    Vec2 d = dt * wl.velocity;
    wl.a = wl.a + d; wl.b = wl.b + d;
    wl.displacement_since_build = wl.displacement_since_build + d;
    if constexpr (kLedger) wall_step_[w] = d;
  }
  if constexpr (kLedger) book_wall_work_half();  // with the reactions before the step
}

// Half the trapezoid of each wall's work over this step, -(reaction) . displacement / 2, and of
// the work its dashpot reaction takes out; called with the reactions before and after the step.
void DemSystem::book_wall_work_half() {
  if (wall_step_.size() != walls.size()) return;
  const bool dash = dash_valid_ && wall_dash_.size() == walls.size();
  for (std::size_t w = 0; w < walls.size(); ++w) {
    energy.work_walls -= 0.5 * dot(walls[w].reaction, wall_step_[w]);
    // Dashpot loss at a wall contact: R_v . (v_disk - v_wall) dt; the disk side is in the kicks.
    if (dash) energy.dashpot -= 0.5 * dot(wall_dash_[w], wall_step_[w]);
  }
}

template <bool kLedger>
void DemSystem::second_half_kick(bool measure_now, StepMeasures* out) {
  auto& p = particles;
  const uint32_t n = static_cast<uint32_t>(p.size());
  const double h = 0.5 * dt_, gx = gravity.x, gy = gravity.y, alpha = settings.local_damping;
  double* __restrict VX = p.vx.data();
  double* __restrict VY = p.vy.data();
  double* __restrict OM = p.omega.data();
  const double* __restrict FX = p.fx.data();
  const double* __restrict FY = p.fy.data();
  const double* __restrict TQ = p.torque.data();
  const double* __restrict IM = p.inv_mass.data();
  const double* __restrict II = p.inv_inertia.data();
  const double* __restrict MS = p.mass.data();
  double maxv2 = 0, unbalanced = 0;
  int bad = 0;
  const StaticBuoyancy buoy = buoyancy;
  const double gmag = std::sqrt(gx * gx + gy * gy);
  const double* __restrict RHO = p.density.data();
  const double* __restrict Y = p.y.data();
  const ExternalView ext(external, n);
  const int nthreads = threads();
  const uint32_t held = std::min<uint32_t>(held_, n);
  [[maybe_unused]] const Dash* DS = nullptr;
  [[maybe_unused]] const bool has_ext = ext.fx != nullptr;
  [[maybe_unused]] const double hh = 0.5 * h;
  if constexpr (kLedger) {
    if (ledger_thread_.size() < static_cast<std::size_t>(nthreads)) ledger_thread_.resize(nthreads);
    for (auto& v : ledger_thread_) v = LedgerSums{};
    if (dash_valid_ && dash_.size() == n) DS = dash_.data();
  }
#pragma omp parallel num_threads(nthreads)
  {
    [[maybe_unused]] KickLedger led;
#pragma omp for schedule(static) reduction(max : maxv2) reduction(+ : unbalanced, bad)
    for (uint32_t i = held; i < n; ++i) {
      const double bf = buoy.enabled ? 1.0 - buoy.density_at(Y[i], gmag) / RHO[i] : 1.0;
      const double fgx = MS[i] * gx * bf, fgy = MS[i] * gy * bf;
      const double Fx = FX[i] + fgx + ext.force_x(i), Fy = FY[i] + fgy + ext.force_y(i);
      [[maybe_unused]] const double vx0 = VX[i], vy0 = VY[i], om0 = OM[i];
      const double im = IM[i] * ext.inertia_factor(i);
      const double ax = locally_damped(Fx, VX[i], alpha) * im, ay = locally_damped(Fy, VY[i], alpha) * im;
      ext.kick(i, h, ax, ay, VX[i], VY[i]);
      OM[i] += h * locally_damped(TQ[i], OM[i], alpha) * II[i];
      if constexpr (kLedger) {
        const double mx = hh * (vx0 + VX[i]), my = hh * (vy0 + VY[i]), mw = hh * (om0 + OM[i]);
        led.gravity += fgx * mx + fgy * my;
        if (DS) led.dashpot -= DS[i].fx * mx + DS[i].fy * my + DS[i].tq * mw;
        if (has_ext)
          led.external += (ext.force_x(i) + MS[i] * ext.drag_x(i, VX[i])) * mx +
                          (ext.force_y(i) + MS[i] * ext.drag_y(i, VY[i])) * my;
        if (alpha > 0)
          led.damping -= local_damping_force(Fx, vx0, alpha) * mx + local_damping_force(Fy, vy0, alpha) * my +
                         local_damping_force(TQ[i], om0, alpha) * mw;
      }
      const double v2 = VX[i] * VX[i] + VY[i] * VY[i];
      if (!(v2 == v2)) bad++;
      maxv2 = std::max(maxv2, v2);
      if (measure_now) unbalanced += std::sqrt(Fx * Fx + Fy * Fy);
    }
    if constexpr (kLedger) led.store(ledger_thread_[omp_thread_id()].s);
  }
  if constexpr (kLedger) {
    double g = 0, x = 0, d = 0, v = 0;
    for (int t = 0; t < nthreads; ++t) {
      const auto& s = ledger_thread_[t].s;
      g += s[0]; x += s[1]; d += s[2]; v += s[3];
    }
    energy.work_gravity += g;
    energy.work_external += x;
    energy.local_damping += d;
    energy.dashpot += v;
  }
  if (bad) {
    char buf[200];
    std::snprintf(buf, sizeof buf, "NaN velocity in %d particles at t = %.6g s (step %llu): the run is unstable; lower "
                  "the time step factor or check the stiffnesses", bad, time, (unsigned long long)step_count);
    throw RunError(buf);
  }
  if (maxv2 > settings.max_speed * settings.max_speed) {
    char buf[200];
    std::snprintf(buf, sizeof buf, "particle speed %.4g m/s exceeds max_speed %.4g m/s at t = %.6g s: the run is "
                  "unstable or the loading too violent; lower the time step or raise max_speed", std::sqrt(maxv2),
                  settings.max_speed, time);
    throw RunError(buf);
  }
  if (out) {
    out->max_speed = std::sqrt(maxv2);
    out->mean_unbalanced_force = n > held ? unbalanced / (n - held) : 0;
    out->mean_contact_force = touching_ ? contact_force_sum_ / static_cast<double>(touching_) : 0;
    out->touching_contacts = touching_;
  }
}

StepMeasures DemSystem::advance(uint64_t nsteps, bool measure_last) {
  StepMeasures m;
  for (uint64_t s = 0; s < nsteps; ++s) {
    const bool ledger = energy.enabled;
    if (ledger) first_half_kick_and_drift<true>();
    else first_half_kick_and_drift<false>();
    if (needs_rebuild()) {
      remove_escaped();
      rebuild_neighbors();
    }
    const bool last = measure_last && s + 1 == nsteps;
    compute_forces_dispatch(/*book=*/true, /*measure=*/last);
    if (ledger) {
      book_wall_work_half();  // with the reactions after the step
      second_half_kick<true>(last, last ? &m : nullptr);
    } else {
      second_half_kick<false>(last, last ? &m : nullptr);
    }
    time += dt_;
    ++step_count;
  }
  return m;
}

double DemSystem::kinetic_energy() const {
  double e = particles.kinetic_energy_translational() + particles.kinetic_energy_rotational();
  // The pore water riding with the disks (drained fluid) moves with them: (1/f - 1) m v^2/2 more.
  const auto& f = external.inertia_factor;
  if (external.enabled && f.size() == particles.size())
    for (std::size_t i = 0; i < f.size(); ++i)
      if (f[i] < 1.0) {
        const double v2 = particles.vx[i] * particles.vx[i] + particles.vy[i] * particles.vy[i];
        e += 0.5 * particles.mass[i] * (1.0 / f[i] - 1.0) * v2;
      }
  return e;
}

double DemSystem::elastic_energy() const {
  const auto& p = particles;
  const auto& c = contacts;
  const bool peer = settings.law == ContactLaw::linear_peer;
  const UnbondedJiangParams& jl = settings.jiang;
  const BondState* bs = bonds.empty() ? nullptr : bonds.data();
  double e = 0;
  for (uint32_t i = 0; i + 1 < c.start.size() && i < p.size(); ++i) {
    const double xi = p.x[i], yi = p.y[i], ri = p.radius[i];
    for (uint32_t e2 = c.start[i]; e2 < c.start[i + 1]; ++e2) {
      const ContactHistory& h = c.history[e2];
      const uint32_t j = c.partner[e2];
      const double dx = p.x[j] - xi, dy = p.y[j] - yi, rj = p.radius[j];
      const double overlap = ri + rj - std::sqrt(dx * dx + dy * dy);
      if (overlap <= 0.0 && h.bond < 0 && !history_is_active(h)) continue;
      const double rbar = 2.0 * ri * rj / (ri + rj);
      e += peer ? linear_peer_energy(settings.peer, overlap, h) : bonded_jiang_energy(jl, overlap, rbar, h, bs);
    }
    for (uint32_t e2 = c.wall_start[i]; e2 < c.wall_start[i + 1]; ++e2) {
      const ContactHistory& h = c.wall_history[e2];
      const Wall& wall = walls[c.wall_id[e2]];
      const Vec2 q = closest_point_on_segment(wall.a, wall.b, {xi, yi});
      const double dx = q.x - xi, dy = q.y - yi;
      const double overlap = ri - std::sqrt(dx * dx + dy * dy);
      if (overlap <= 0.0 && !history_is_active(h)) continue;
      e += peer ? linear_peer_energy(settings.peer, overlap, h) : unbonded_jiang_energy(jl, overlap, ri, h);
    }
  }
  return e;
}

void DemSystem::reset_energy_ledger() {
  energy.reset();
  energy_kinetic0_ = kinetic_energy();
  energy_elastic0_ = elastic_energy();
}

double DemSystem::energy_residual() const {
  return energy.residual(kinetic_energy(), elastic_energy(), energy_kinetic0_, energy_elastic0_);
}

StepMeasures DemSystem::measure() const {
  StepMeasures m;
  const auto& p = particles;
  double maxv2 = 0, unb = 0;
  const std::size_t held = std::min<std::size_t>(held_, p.size());  // held disks: no current forces
  for (std::size_t i = held; i < p.size(); ++i) {
    maxv2 = std::max(maxv2, p.vx[i] * p.vx[i] + p.vy[i] * p.vy[i]);
    const double bf = buoyancy.enabled ? 1.0 - buoyancy.density_at(p.y[i], norm(gravity)) / p.density[i] : 1.0;
    const double Fx = p.fx[i] + p.mass[i] * gravity.x * bf, Fy = p.fy[i] + p.mass[i] * gravity.y * bf;
    unb += std::sqrt(Fx * Fx + Fy * Fy);
  }
  m.max_speed = std::sqrt(maxv2);
  m.mean_unbalanced_force = p.size() > held ? unb / static_cast<double>(p.size() - held) : 0;
  m.mean_contact_force = touching_ ? contact_force_sum_ / static_cast<double>(touching_) : 0;
  m.touching_contacts = touching_;
  return m;
}

std::vector<double> DemSystem::energy_ledger_state() const {
  // [valid, n, walls, kinetic0, elastic0, dash (3 n), wall_dash (2 walls)]
  std::vector<double> s{dash_valid_ ? 1.0 : 0.0, static_cast<double>(dash_.size()), static_cast<double>(wall_dash_.size()),
                        energy_kinetic0_, energy_elastic0_};
  for (const auto& d : dash_) { s.push_back(d.fx); s.push_back(d.fy); s.push_back(d.tq); }
  for (const auto& w : wall_dash_) { s.push_back(w.x); s.push_back(w.y); }
  return s;
}

void DemSystem::restore_energy_ledger_state(const std::vector<double>& s) {
  if (s.size() < 5) throw InputError("energy ledger state: too short");
  const std::size_t n = static_cast<std::size_t>(s[1]), w = static_cast<std::size_t>(s[2]);
  if (s.size() != 5 + 3 * n + 2 * w) throw InputError("energy ledger state: inconsistent length");
  dash_valid_ = s[0] != 0.0;
  energy_kinetic0_ = s[3];
  energy_elastic0_ = s[4];
  dash_.resize(n);
  for (std::size_t i = 0; i < n; ++i) dash_[i] = {s[5 + 3 * i], s[6 + 3 * i], s[7 + 3 * i]};
  wall_dash_.resize(w);
  for (std::size_t k = 0; k < w; ++k) wall_dash_[k] = {s[5 + 3 * n + 2 * k], s[6 + 3 * n + 2 * k]};
}

double DemSystem::max_overlap_ratio() const {
  const auto& p = particles;
  const auto& c = contacts;
  double worst = 0;
  for (uint32_t i = 0; i + 1 < c.start.size(); ++i) {
    for (uint32_t e = c.start[i]; e < c.start[i + 1]; ++e) {
      const uint32_t j = c.partner[e];
      const double dx = p.x[j] - p.x[i], dy = p.y[j] - p.y[i], rs = p.radius[i] + p.radius[j];
      const double d2 = dx * dx + dy * dy;
      if (d2 >= rs * rs) continue;
      worst = std::max(worst, (rs - std::sqrt(d2)) / std::min(p.radius[i], p.radius[j]));
    }
    for (uint32_t e = c.wall_start[i]; e < c.wall_start[i + 1]; ++e) {
      const Wall& w = walls[c.wall_id[e]];
      const Vec2 q = closest_point_on_segment(w.a, w.b, {p.x[i], p.y[i]});
      const double d = norm(Vec2{q.x - p.x[i], q.y - p.y[i]});
      if (d < p.radius[i]) worst = std::max(worst, (p.radius[i] - d) / p.radius[i]);
    }
  }
  return worst;
}

}  // namespace mhslide
