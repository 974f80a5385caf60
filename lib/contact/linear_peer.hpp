#pragma once
// The benchmark scene's contact law (../shared/bench SCENE.md section 4), as the peers run it:
// linear spring-dashpot normal force F_n = k_n delta + eta_n d delta/dt, eta_n = 2 zeta sqrt(k_n m),
// unclipped; incremental tangential spring k_t with Coulomb limit mu |F_n| on the total normal
// force, truncated on slip; no tangential dashpot, no rolling resistance.
#include <algorithm>
#include <cmath>

#include "contact/contact_state.hpp"

namespace mhslide {

struct LinearPeerParams {
  double normal_stiffness = 6e8;   // k_n, N/m
  double damping_ratio = 0.1;      // zeta, for every pair
  double shear_stiffness = 4e8;    // k_t, N/m
  double friction = 0.5;           // mu
  double critical_stiffness() const { return std::max(normal_stiffness, 3.0 * shear_stiffness); }
};

// kLedger = true also fills ContactForces::friction; the forces are the same bits either way.
template <bool kLedger = false>
inline ContactForces linear_peer(const LinearPeerParams& p, const ContactKinematics& k, ContactHistory& h) {
  ContactForces f;
  const double eta = 2.0 * p.damping_ratio * std::sqrt(p.normal_stiffness * k.effective_mass);
  f.normal_viscous = eta * k.overlap_rate;
  f.normal = p.normal_stiffness * k.overlap + f.normal_viscous;
  [[maybe_unused]] const double shear_before = h.shear_force;
  h.shear_force -= p.shear_stiffness * k.shear_increment;
  const double cap = p.friction * std::fabs(f.normal);
  if (std::fabs(h.shear_force) > cap) {
    if constexpr (kLedger) {
      const double trial = h.shear_force;
      h.shear_force = std::copysign(cap, h.shear_force);
      f.friction = capped_spring_slip_energy(p.shear_stiffness, shear_before, trial, h.shear_force);
    } else {
      h.shear_force = std::copysign(cap, h.shear_force);
    }
  }
  f.shear = h.shear_force;
  f.dissipated_power = eta * k.overlap_rate * k.overlap_rate;  // the normal dashpot's alone
  return f;
}

// Elastic energy of the peer law's springs (normal k_n delta^2/2, tangential), J/m.
inline double linear_peer_energy(const LinearPeerParams& p, double overlap, const ContactHistory& h) {
  return (overlap > 0.0 ? 0.5 * p.normal_stiffness * overlap * overlap : 0.0) +
         spring_energy(p.shear_stiffness, h.shear_force);
}

}  // namespace mhslide
