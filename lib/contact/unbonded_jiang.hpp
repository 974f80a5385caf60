#pragma once
// The study's unbonded contact (docs/physics.md section 1, study Eq 3-7): hysteretic normal spring,
// tangential spring with Coulomb cap, Jiang rolling spring with cap, and viscous dashpots acting in
// parallel outside the caps. The total normal force is clipped at >= 0 (no attraction), the normal
// dashpot acts only while the elastic force is positive, and the shear dashpot is off while
// sliding (PFC "slip" mode). Used for disk-disk and disk-wall contacts alike. The dashpots are the
// study's r form or the Kelvin-Voigt form of a stated wave damping ratio (contact/viscous_dashpot.hpp).
#include <algorithm>
#include <cmath>

#include "contact/contact_state.hpp"
#include "contact/hysteretic_normal.hpp"
#include "contact/jiang_rolling.hpp"
#include "contact/tangential_coulomb.hpp"
#include "contact/viscous_dashpot.hpp"

namespace mhslide {

struct UnbondedJiangParams {
  double normal_stiffness = 6e8;    // K_n, N/m
  double plastic_ratio = 0.6;       // s_p = K_n/K_un
  double shear_stiffness = 4e8;     // K_s, N/m
  double friction = 0.5;            // mu
  double rolling_width_ratio = 0.5; // beta
  double normal_damping_ratio = 0.1;  // r_n (critical_ratio dashpots)
  double shear_damping_ratio = 0.1;   // r_s (critical_ratio dashpots)
  bool shear_dashpot_while_sliding = false;
  // The dashpots' form (contact/viscous_dashpot.hpp): the study's r form unless a stage sets the
  // Kelvin-Voigt form with its wave damping ratio xi and input angular frequency w_0 (shake-couple).
  DashpotForm dashpot_form = DashpotForm::critical_ratio;
  double wave_damping_ratio = 0.003;   // xi, fraction
  double wave_angular_frequency = 0;   // w_0, rad/s (model)

  // Largest spring stiffness seen by a disk (docs/physics.md section 1): max(K_un, 3 K_s).
  double critical_stiffness() const { return std::max(normal_stiffness / plastic_ratio, 3.0 * shear_stiffness); }
  DashpotParams dashpots() const {
    return {normal_damping_ratio, shear_damping_ratio, dashpot_form, wave_damping_ratio, wave_angular_frequency};
  }
};

// The law's material constants by their case-file keys: what every state file records of the law
// it was made with (/parameters/contact_law, docs/state-format.md) and a later stage adopts unless
// it is given the key itself. The dashpots are stage settings and are not recorded.
struct ContactLawKey {
  const char* key;
  double UnbondedJiangParams::*member;
  const char* unit;
};
inline constexpr ContactLawKey kContactLawMaterialKeys[] = {
    {"normal_stiffness", &UnbondedJiangParams::normal_stiffness, "N/m"},
    {"plastic_ratio", &UnbondedJiangParams::plastic_ratio, "-"},
    {"shear_stiffness", &UnbondedJiangParams::shear_stiffness, "N/m"},
    {"friction", &UnbondedJiangParams::friction, "-"},
    {"rolling_width_ratio", &UnbondedJiangParams::rolling_width_ratio, "-"},
};

// kLedger = true also fills the energy terms of ContactForces (friction, hysteresis, rolling);
// the forces and the history are the same bits either way.
// The law's dashpot constants (contact/viscous_dashpot.hpp), for a force loop to evaluate once.
inline DashpotConstants unbonded_jiang_dashpots(const UnbondedJiangParams& p) {
  return dashpot_constants(p.dashpots(), p.normal_stiffness, p.shear_stiffness, p.plastic_ratio);
}

// dc: unbonded_jiang_dashpots(p), evaluated once by the caller's loop.
template <bool kLedger = false>
inline ContactForces unbonded_jiang(const UnbondedJiangParams& p, const DashpotConstants& dc, const ContactKinematics& k,
                                    ContactHistory& h) {
  ContactForces f;
  const HystereticNormalParams np{p.normal_stiffness, p.plastic_ratio};
  [[maybe_unused]] const double max_overlap_before = h.max_overlap;
  const double elastic_normal = hysteretic_normal_force(np, k.overlap, h.max_overlap);
  const DashpotCoefficients c =
      viscous_dashpot_coefficients(dc, k.effective_mass, p.rolling_width_ratio * k.common_radius);

  double normal_viscous = elastic_normal > 0.0 ? c.normal * k.overlap_rate : 0.0;
  double normal = elastic_normal + normal_viscous;
  if (normal < 0.0) {  // no attraction: clip the total
    normal_viscous = -elastic_normal;
    normal = 0.0;
  }

  [[maybe_unused]] const double shear_before = h.shear_force;
  const bool sliding = tangential_coulomb_update({p.shear_stiffness, p.friction}, k.shear_increment, elastic_normal,
                                                 h.shear_force);
  // A slack contact (no elastic normal force) transmits nothing, dashpots included.
  const bool loaded = elastic_normal > 0.0;
  double shear_viscous = loaded && (!sliding || p.shear_dashpot_while_sliding) ? -c.shear * k.shear_rate : 0.0;

  double moment_viscous = 0.0;
  if (p.rolling_width_ratio > 0.0) {
    const JiangRollingParams rp{p.normal_stiffness, p.rolling_width_ratio};
    [[maybe_unused]] const double moment_before = h.rolling_moment;
    [[maybe_unused]] const bool rolling = jiang_rolling_update(rp, k.common_radius, k.rotation_increment, elastic_normal, h.rolling_moment);
    moment_viscous = loaded ? -c.rolling * k.rotation_rate : 0.0;
    if constexpr (kLedger) {
      if (rolling) {
        const double km = jiang_rolling_stiffness(rp, k.common_radius);
        f.rolling = capped_spring_slip_energy(km, moment_before, moment_before - km * k.rotation_increment,
                                              h.rolling_moment);
      }
    }
  }
  if constexpr (kLedger) {
    f.hysteresis = hysteretic_loading_dissipation(np, k.overlap, max_overlap_before);
    if (sliding)
      f.friction = capped_spring_slip_energy(p.shear_stiffness, shear_before,
                                             shear_before - p.shear_stiffness * k.shear_increment, h.shear_force);
  }

  f.normal = normal;
  f.shear = h.shear_force + shear_viscous;
  f.moment = h.rolling_moment + moment_viscous;
  f.normal_viscous = normal_viscous;
  f.shear_viscous = shear_viscous;
  f.moment_viscous = moment_viscous;
  // Power of the dashpots (always dissipative); friction and hysteresis are the energy terms above.
  f.dissipated_power = normal_viscous * k.overlap_rate - shear_viscous * k.shear_rate - moment_viscous * k.rotation_rate;
  return f;
}

template <bool kLedger = false>
inline ContactForces unbonded_jiang(const UnbondedJiangParams& p, const ContactKinematics& k, ContactHistory& h) {
  return unbonded_jiang<kLedger>(p, unbonded_jiang_dashpots(p), k, h);
}

// Elastic energy stored in an unbonded contact's springs (hysteretic normal on its current branch,
// tangential, rolling), J/m, for the current overlap and history.
inline double unbonded_jiang_energy(const UnbondedJiangParams& p, double overlap, double common_radius,
                                    const ContactHistory& h) {
  double e = hysteretic_normal_energy({p.normal_stiffness, p.plastic_ratio}, overlap, h.max_overlap) +
             spring_energy(p.shear_stiffness, h.shear_force);
  if (p.rolling_width_ratio > 0.0)
    e += jiang_rolling_energy({p.normal_stiffness, p.rolling_width_ratio}, common_radius, h.rolling_moment);
  return e;
}

}  // namespace mhslide
