#pragma once
// A contact that may be cemented: while its bond (contact bond, docs/physics.md section 3, or MH bond,
// section 2) is intact the bonded springs carry the load, with the section 1 dashpots in parallel;
// when it breaks the forces are handed to the unbonded law by the rules of section 2.5 (and 3),
// and from then on the contact is the unbonded one of section 1 (no re-bonding).
#include <algorithm>
#include <cmath>
#include <cstddef>

#include "contact/bond_state.hpp"
#include "contact/contact_bond.hpp"
#include "contact/mh_bond.hpp"
#include "contact/unbonded_jiang.hpp"

namespace mhslide {

// Hands a broken bond's forces to the unbonded history (section 2.5): tension zeroes everything
// (the plastic overlap is set so the unloading branch starts at zero force); compression keeps
// the contact loaded (delta_max = delta) with shear and moment capped at the unbonded limits.
inline void hand_over_broken_bond(const UnbondedJiangParams& p, const BondState& b, const ContactKinematics& k,
                                  BreakMode mode, ContactHistory& h) {
  h.bond = -1;
  const bool zero_all = b.normal_force <= 0.0 || (b.kind == kContactBond && mode == kBreakTension);
  if (zero_all || k.overlap <= 0.0) {
    h.shear_force = 0.0;
    h.rolling_moment = 0.0;
    h.max_overlap = (k.overlap > 0.0 && p.plastic_ratio < 1.0) ? k.overlap / (1.0 - p.plastic_ratio) : 0.0;
    return;
  }
  h.max_overlap = k.overlap;
  const double fn = p.normal_stiffness * k.overlap;
  h.shear_force = std::copysign(std::min(std::fabs(b.shear_force), p.friction * fn), b.shear_force);
  const double cap = jiang_rolling_cap({p.normal_stiffness, p.rolling_width_ratio}, k.common_radius, fn);
  h.rolling_moment = b.kind == kMhBond ? std::copysign(std::min(std::fabs(b.moment), cap), b.moment) : 0.0;
}

// The dashpot coefficients of an intact bond (the law's dashpot form with the bond's own springs:
// study Eq 5-7, or c = 2 xi K^b / w_0 for the Kelvin-Voigt form; the MH bond's rolling dashpot is
// B^2 c_n / 12, so 2 xi K_m^b / w_0 with K_m^b = K_n^b B^2/12), kept in the bond after its first step.
// Out of line: once per bond. A caller that changes the law's dashpots while bonds hold cached
// coefficients clears them first (clear_bond_dashpot_cache).
[[gnu::noinline]] inline void cache_bond_dashpots(const UnbondedJiangParams& p, const ContactKinematics& k, BondState& b) {
  const DashpotCoefficients c = viscous_dashpot_coefficients(
      p.dashpots(), k.effective_mass, b.normal_stiffness, b.shear_stiffness,
      b.kind == kMhBond ? b.width / std::max(k.common_radius, 1e-300) : 0.0, k.common_radius, 1.0);
  b.dashpot_normal = c.normal;
  b.dashpot_shear = c.shear;
  b.dashpot_rolling = c.rolling;
}

// Forgets the bonds' cached dashpot coefficients (recomputed at each bond's next step): needed when
// the law's dashpot parameters change while the bonds live (a state read from file has none cached).
inline void clear_bond_dashpot_cache(BondState* bonds, std::size_t count) {
  for (std::size_t i = 0; i < count; ++i) bonds[i].dashpot_normal = -1.0;
}

// The step a bond breaks: its forces go to the unbonded history (section 2.5) and the contact
// continues as the unbonded law. Out of line: once per bond. before: the bond at the step's start.
template <bool kLedger>
[[gnu::noinline]] ContactForces break_bond(const UnbondedJiangParams& p, const ContactKinematics& k, ContactHistory& h,
                                           BondState& b, const BondState& before, BreakMode mode) {
  // The overlap increment of this step, exact from the bond's normal spring.
  [[maybe_unused]] const double d_overlap =
      kLedger && b.normal_stiffness > 0.0 ? (b.normal_force - before.normal_force) / b.normal_stiffness : 0.0;
  hand_over_broken_bond(p, b, k, mode, h);
  const int32_t kind = b.kind;
  b.kind = kUnbonded;
  // The increments of this step are already in the handed-over forces.
  ContactKinematics k0 = k;
  k0.shear_increment = 0.0;
  k0.rotation_increment = 0.0;
  ContactForces f = unbonded_jiang<kLedger>(p, k0, h);
  // Released by the break: what the bond's springs stored at the start of this step, plus the work
  // the forces actually applied (the bond's before, the handed-over springs' after: the trapezoid
  // the kicks integrate) did on the contact over the step, less what the unbonded springs carry on.
  // This is the bond energy at the break in step with the integrator: booking the springs' energy
  // at this step's end instead (the broken trial state, never applied) would overstate the loss by
  // (F_bond - F_after) du / 2, a first-order error at fast breaks. It can be negative when the
  // hand-over loads the unbonded spring beyond the bond's (K_n delta > K_n^b (delta - delta_z)).
  if constexpr (kLedger) {
    const double fn = f.normal - f.normal_viscous, fs = f.shear - f.shear_viscous, m = f.moment - f.moment_viscous;
    const double work = 0.5 * ((before.normal_force + fn) * d_overlap - (before.shear_force + fs) * k.shear_increment -
                               (before.moment + m) * k.rotation_increment);
    f.breakage = bond_spring_energy(before) + work - unbonded_jiang_energy(p, k.overlap, k.common_radius, h);
  }
  f.broken = mode;
  f.broken_kind = kind;
  return f;
}

// kLedger = true also fills the energy terms of ContactForces (an intact bond's springs are elastic:
// only its dashpots dissipate; a break books breakage); the forces are the same bits either way.
// The intact bond's step is the hot path (inlined into the force loop); the rest is out of line.
// dc: unbonded_jiang_dashpots(p), evaluated once by the caller's loop (for the unbonded contacts).
template <bool kLedger = false>
[[gnu::always_inline]] inline ContactForces bonded_jiang(const UnbondedJiangParams& p, const DashpotConstants& dc,
                                                         const ContactKinematics& k, ContactHistory& h,
                                                         BondState* bonds) {
  if (h.bond < 0) return unbonded_jiang<kLedger>(p, dc, k, h);
  BondState& b = bonds[h.bond];
  // The bond at the step's start (the break's energy needs it; only the springs' forces change).
  const double normal0 = b.normal_force, shear0 = b.shear_force, moment0 = b.moment;
  const BreakMode mode = b.kind == kContactBond ? contact_bond_update(b, k.overlap, k.shear_increment)
                                                : mh_bond_update(b, k.overlap, k.shear_increment, k.rotation_increment);
  if (mode != kNoBreak) [[unlikely]] {
    BondState before = b;
    before.normal_force = normal0;
    before.shear_force = shear0;
    before.moment = moment0;
    return break_bond<kLedger>(p, k, h, b, before, mode);
  }
  if (b.dashpot_normal < 0.0) [[unlikely]] cache_bond_dashpots(p, k, b);
  ContactForces f;
  const double nv = b.dashpot_normal * k.overlap_rate, sv = -b.dashpot_shear * k.shear_rate,
               mv = -b.dashpot_rolling * k.rotation_rate;
  f.normal = b.normal_force + nv;
  f.shear = b.shear_force + sv;
  f.moment = b.moment + mv;
  f.normal_viscous = nv;
  f.shear_viscous = sv;
  f.moment_viscous = mv;
  f.dissipated_power = nv * k.overlap_rate - sv * k.shear_rate - mv * k.rotation_rate;
  return f;
}

// The same with the law's dashpot constants evaluated here, for an unbonded contact only.
template <bool kLedger = false>
[[gnu::always_inline]] inline ContactForces bonded_jiang(const UnbondedJiangParams& p, const ContactKinematics& k,
                                                         ContactHistory& h, BondState* bonds) {
  if (h.bond < 0) return unbonded_jiang<kLedger>(p, k, h);
  return bonded_jiang<kLedger>(p, DashpotConstants{}, k, h, bonds);  // an intact or breaking bond needs none
}

// Elastic energy of a contact that may be cemented: the bond's springs while intact, else the
// unbonded ones, J/m.
inline double bonded_jiang_energy(const UnbondedJiangParams& p, double overlap, double common_radius,
                                  const ContactHistory& h, const BondState* bonds) {
  if (h.bond >= 0 && bonds && bonds[h.bond].kind != kUnbonded) return bond_spring_energy(bonds[h.bond]);
  return unbonded_jiang_energy(p, overlap, common_radius, h);
}

}  // namespace mhslide
