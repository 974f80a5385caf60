#pragma once
// Magnus lift on a spinning sphere (seed Eq 8-9; Tsuji, Morikawa & Mizuno 1985): with
// w_r = v - u the particle velocity relative to the fluid and Gamma = |omega| d / (2 |w_r|),
// F_M = C_M (pi/8) rho d^2 |w_r|^2, C_M = 0.26 Gamma^0.45 (d is the diameter; PHYSICS.md 6),
// directed along sign(omega) (-w_r,y, w_r,x)/|w_r| (backspin lifts). Optional low-Re branch
// C_M = 2 Gamma (Rubinow & Keller 1961) when Re < 1. Zero below 1e-8 m/s relative speed.
#include <cmath>

#include "core/vec2.hpp"

namespace mhslide {

struct MagnusParams {
  bool low_re_branch = false;
  double min_relative_speed = 1e-8;  // m/s
};

inline Vec2 magnus_force(const MagnusParams& p, double fluid_density, double viscosity, double d, Vec2 w_r,
                         double omega) {
  const double s = norm(w_r);
  if (s < p.min_relative_speed || omega == 0.0) return {0.0, 0.0};
  const double gamma = std::fabs(omega) * d / (2.0 * s);
  const double re = fluid_density * s * d / viscosity;
  const double cm = (p.low_re_branch && re < 1.0) ? 2.0 * gamma : 0.26 * std::pow(gamma, 0.45);
  const double f = cm * (M_PI / 8.0) * fluid_density * d * d * s * s;
  const double sg = omega > 0 ? 1.0 : -1.0;
  return {sg * (-w_r.y) / s * f, sg * w_r.x / s * f};
}

}  // namespace mhslide
