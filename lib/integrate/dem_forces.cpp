// DemSystem's time step: the contact forces (the disk-disk and disk-wall loops over the contact
// laws, with the energy ledger's share of them), the velocity-Verlet kicks and drift that integrate
// them, and the step loop (advance, the neighbour rebuild criterion). They share one translation
// unit so the compiler inlines the laws into the force loops as before (its inlining budget is per
// unit). The set-up, neighbour lists, energies and measures are in integrate/dem_system.cpp.
#include "integrate/dem_system.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#ifdef _OPENMP
#include <omp.h>
#endif

#include "contact/bonded_jiang.hpp"
#include "core/error.hpp"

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

}  // namespace mhslide
