// DemSystem's set-up (the time step, the first lists), neighbour lists, removal of disks, energies
// and measures; the time step itself (forces, kicks, drift) is in integrate/dem_forces.cpp.
#include "integrate/dem_system.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>

#include "contact/bonded_jiang.hpp"
#include "core/error.hpp"
#include "core/progress.hpp"

namespace mhslide {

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
