#pragma once
// Contact bond outside the hydrate zone (docs/physics.md section 3; PFC2D's linear contact bond,
// seed: 1 kN/m). While intact: linear springs K_n, K_s, tension carried, no slip, no resistance to
// rotation. It breaks in tension when -F_n exceeds the normal (tensile) strength, or in shear when
// |F_s| exceeds the shear strength.
#include <cmath>

#include "contact/bond_state.hpp"

namespace mhslide {

// Updates the bond's springs over one step; returns the break mode (kNoBreak while intact).
inline BreakMode contact_bond_update(BondState& b, double overlap, double shear_increment) {
  b.normal_force = b.normal_stiffness * (overlap - b.zero_force_overlap);
  b.shear_force -= b.shear_stiffness * shear_increment;
  b.moment = 0.0;
  if (-b.normal_force > b.tensile_strength) return kBreakTension;
  if (std::fabs(b.shear_force) > b.shear_strength) return kBreakShear;
  return kNoBreak;
}

}  // namespace mhslide
