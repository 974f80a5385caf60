#pragma once
// Viscous dashpots of the seed, Eq 5-7: c_n = r_n 2 sqrt(m K_n), c_s = r_s 2 sqrt(m K_s),
// c_r = (beta R_bar)^2 c_n / 12, with m the effective mass (the disk's mass at a wall).
#include <cmath>

namespace mhslide {

struct DashpotParams {
  double normal_damping_ratio = 0.1;  // r_n (PHYSICS.md default)
  double shear_damping_ratio = 0.1;   // r_s
};

struct DashpotCoefficients {
  double normal = 0;   // c_n, N s/m per metre
  double shear = 0;    // c_s
  double rolling = 0;  // c_r, N m s/rad per metre
};

inline DashpotCoefficients viscous_dashpot_coefficients(const DashpotParams& p, double effective_mass,
                                                        double normal_stiffness, double shear_stiffness,
                                                        double rolling_width_ratio, double common_radius) {
  DashpotCoefficients c;
  // sqrt(m) sqrt(K): one square root per contact when K is a law constant (hoisted by the compiler).
  const double root_mass = std::sqrt(effective_mass);
  c.normal = p.normal_damping_ratio * 2.0 * root_mass * std::sqrt(normal_stiffness);
  c.shear = p.shear_damping_ratio * 2.0 * root_mass * std::sqrt(shear_stiffness);
  const double b = rolling_width_ratio * common_radius;
  c.rolling = b * b * c.normal / 12.0;
  return c;
}

}  // namespace mhslide
