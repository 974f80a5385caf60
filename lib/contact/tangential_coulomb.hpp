#pragma once
// Incremental tangential spring with a Coulomb cap, docs/physics.md section 1 (study Eq 3-7 family):
// dF_s = -K_s du_s, |F_s| <= mu F_n. No hysteresis. Returns true while sliding.
#include <cmath>

namespace mhslide {

struct TangentialCoulombParams {
  double shear_stiffness = 4e8;  // K_s, N/m (Table 1)
  double friction = 0.5;         // mu (Table 1)
};

// Updates the elastic shear force with the increment du_s and caps it at mu * normal_force.
inline bool tangential_coulomb_update(const TangentialCoulombParams& p, double shear_increment,
                                      double normal_force, double& shear_force) {
  shear_force -= p.shear_stiffness * shear_increment;
  const double cap = p.friction * normal_force;
  if (std::fabs(shear_force) > cap) {
    shear_force = std::copysign(cap, shear_force);
    return true;
  }
  return false;
}

}  // namespace mhslide
