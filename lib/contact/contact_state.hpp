#pragma once
#include <cstdint>
// Plain state shared by the contact laws. Conventions (docs/physics.md section 1): n is the unit normal
// from i to j, t = (-n_y, n_x). Forces are reported as acting on j (normal along n, repulsive
// positive; shear along t); i takes the opposite. The moment acts +M on i and -M on j.

namespace mhslide {

// Kinematics of one contact over one step, as the integrator supplies them.
struct ContactKinematics {
  double overlap = 0;             // delta = r_i + r_j - |x_j - x_i|, m
  double overlap_rate = 0;        // d delta/dt at the end of the step (dashpot velocity), m/s
  double shear_increment = 0;     // du_s over the step (exact displacement increment), m
  double shear_rate = 0;          // du_s/dt at the end of the step (dashpot velocity), m/s
  double rotation_increment = 0;  // d theta = (omega_i - omega_j) dt, rad
  double rotation_rate = 0;       // omega_i - omega_j at the end of the step, rad/s
  double effective_mass = 0;      // m_i m_j/(m_i + m_j), or m_i at a wall, kg/m
  double common_radius = 0;       // R_bar = 2 r_i r_j/(r_i + r_j), or r_i at a wall, m
};

// History carried by a contact from step to step (survives neighbour-list rebuilds).
struct ContactHistory {
  double shear_force = 0;     // elastic tangential force, N/m
  double rolling_moment = 0;  // elastic rolling moment, N m/m
  double max_overlap = 0;     // largest overlap reached (hysteretic normal law), m
  int32_t bond = -1;          // index into the bond store, -1 when the contact is not cemented
};

// The forces a law returns for one contact.
struct ContactForces {
  double normal = 0;  // on j along n (repulsive positive), N/m
  double shear = 0;   // on j along t, N/m
  double moment = 0;  // +moment on i, -moment on j, N m/m
  // Power of the dashpots alone (normal, shear, rolling) at the dashpot velocities, W/m. Sliding,
  // plastic loading and rolling slip are not in it (they are the energy terms below).
  double dissipated_power = 0;
  // The dashpot parts of normal, shear and moment (already included in them). The energy ledger
  // books their work in the kicks, with the velocities the integrator actually uses.
  double normal_viscous = 0, shear_viscous = 0, moment_viscous = 0;
  // Energy dissipated over this step by the spring parts, J/m. Filled only by the ledger
  // instantiations of the laws (template argument true); zero otherwise.
  double friction = 0;    // Coulomb sliding: mean of old and new shear force x slip increment
  double hysteresis = 0;  // plastic normal loading (K_n vs K_un)
  double rolling = 0;     // rolling-cap slip: mean of old and new moment x slip rotation
  double breakage = 0;    // bond spring energy released by a break, less what the unbonded springs take over
  int32_t broken = 0;           // BreakMode of a bond that broke this step (0: none)
  int32_t broken_kind = 0;      // the kind of that bond
};

// Energy stored in a linear spring carrying force (or moment) f with stiffness k: f^2/(2k), J/m.
inline double spring_energy(double stiffness, double force) {
  return stiffness > 0.0 ? 0.5 * force * force / stiffness : 0.0;
}

// Energy dissipated by one update of an incremental spring with a cap (Coulomb or rolling): the
// trial force old - k du was cut back to new, so the slip increment is (trial - new)/k; the
// energy is the mean of the old and new forces times that slip (PFC's slip-energy convention, the
// trapezoid the velocity-Verlet kicks integrate the spring force with). Zero when not capped.
inline double capped_spring_slip_energy(double stiffness, double old_force, double trial_force, double new_force) {
  return stiffness > 0.0 ? 0.5 * (old_force + new_force) * (trial_force - new_force) / stiffness : 0.0;
}

}  // namespace mhslide
