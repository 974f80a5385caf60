#pragma once
// Rolling resistance of Jiang et al. (2005), study Eq 3-4: contact width B_r = beta R_bar,
// rolling stiffness K_m = K_n (beta R_bar)^2 / 12, perfectly plastic cap |M| <= F_n beta R_bar / 6.
#include <cmath>

namespace mhslide {

struct JiangRollingParams {
  double normal_stiffness = 6e8;      // K_n, N/m
  double rolling_width_ratio = 0.5;   // beta (Table 1); 0 switches rolling resistance off
};

inline double jiang_rolling_stiffness(const JiangRollingParams& p, double common_radius) {
  const double b = p.rolling_width_ratio * common_radius;
  return p.normal_stiffness * b * b / 12.0;
}

inline double jiang_rolling_cap(const JiangRollingParams& p, double common_radius, double normal_force) {
  return normal_force * p.rolling_width_ratio * common_radius / 6.0;
}

// Energy stored in the rolling spring, M^2 / (2 K_m), J/m.
inline double jiang_rolling_energy(const JiangRollingParams& p, double common_radius, double moment) {
  const double k = jiang_rolling_stiffness(p, common_radius);
  return k > 0.0 ? 0.5 * moment * moment / k : 0.0;
}

// M <- M - K_m dtheta, then capped; returns true while at the cap (rolling).
inline bool jiang_rolling_update(const JiangRollingParams& p, double common_radius, double rotation_increment,
                                 double normal_force, double& moment) {
  moment -= jiang_rolling_stiffness(p, common_radius) * rotation_increment;
  const double cap = jiang_rolling_cap(p, common_radius, normal_force);
  if (std::fabs(moment) > cap) {
    moment = std::copysign(cap, moment);
    return true;
  }
  return false;
}

}  // namespace mhslide
