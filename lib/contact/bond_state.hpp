#pragma once
// State of one cemented contact: a contact bond (docs/physics.md section 3) or an MH bond (section 2).
// Bonds live in a store indexed from the contact history (ContactHistory::bond), so an unbonded
// contact carries no bond data and pays no bond checks.
#include <cstdint>

namespace mhslide {

enum ContactKind : int32_t { kUnbonded = 0, kContactBond = 1, kMhBond = 2 };
enum BreakMode : int32_t { kNoBreak = 0, kBreakTension = 1, kBreakCrushing = 2, kBreakShearRolling = 3, kBreakShear = 4 };

struct BondState {
  int32_t kind = kUnbonded;  // kContactBond or kMhBond while intact; kUnbonded once broken
  // Elastic forces carried by the bond (incremental; a bond installed on a loaded contact keeps
  // its forces). Normal positive in compression, as the unbonded law.
  double normal_force = 0;  // N/m
  double shear_force = 0;   // N/m, on j along t
  double moment = 0;        // N m/m, +M on i
  // The bonded normal force is K_n^b (delta - zero_force_overlap): exact in the overlap, so it
  // does not drift. Installing on a loaded contact sets zero_force_overlap = delta - F_n/K_n^b.
  double zero_force_overlap = 0;  // m
  // Stiffnesses of the bonded springs.
  double normal_stiffness = 0;   // K_n^b, N/m
  double shear_stiffness = 0;    // K_s^b, N/m
  double rolling_stiffness = 0;  // K_m^b, N m/rad per metre (0 for a contact bond)
  // Strengths. Contact bond: tensile_strength and shear_strength (N/m). MH bond: R_t, R_c, R_s0
  // (N/m), R_m0 (N m/m) of the envelope of docs/physics.md section 2.4, and the width B.
  double tensile_strength = 0;
  double compressive_strength = 0;
  double shear_strength = 0;
  double moment_strength = 0;
  double width = 0;  // B, m
  // The dashpot coefficients of the bonded contact (study Eq 5-7 with the bond's stiffnesses), c_n,
  // c_s (N s/m per metre), c_r (N m s/rad per metre): constant over the bond's life, so computed at
  // its first step and kept (a cache, not state: never written, recomputed to the same bits after a
  // restart). dashpot_normal < 0: not yet computed.
  double dashpot_normal = -1, dashpot_shear = 0, dashpot_rolling = 0;
};

// Energy stored in the bond's springs (normal, shear and, for an MH bond, rolling), J/m.
inline double bond_spring_energy(const BondState& b) {
  double e = 0.0;
  if (b.normal_stiffness > 0.0) e += 0.5 * b.normal_force * b.normal_force / b.normal_stiffness;
  if (b.shear_stiffness > 0.0) e += 0.5 * b.shear_force * b.shear_force / b.shear_stiffness;
  if (b.rolling_stiffness > 0.0) e += 0.5 * b.moment * b.moment / b.rolling_stiffness;
  return e;
}

}  // namespace mhslide
