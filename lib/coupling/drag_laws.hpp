#pragma once
// Drag laws on a fictitious sphere of diameter d (docs/physics.md section 6), with w = |u - v| the
// speed of the fluid relative to the particle and eps the 3D porosity. Each returns
//   k = beta / (1 - eps)  (kg m^-3 s^-1):  the force on the sphere is F = k V_s (u - v),
// and the interphase coefficient beta = k (1 - eps): the force per unit volume on the fluid is
// beta (v - u). Returning k avoids 0/0 for an isolated particle (eps -> 1).
#include <algorithm>
#include <cmath>

#include "fluid/sea_water.hpp"

namespace mhslide {

// Ergun (eps <= 0.8) and Wen & Yu (eps > 0.8), the Gidaspow (1994) combination (Tsuji et al. 1993):
//   beta = 150 (1-eps)^2 mu/(eps d^2) + 1.75 (1-eps) rho w/d                    (eps <= 0.8)
//   beta = 0.75 C_d rho eps (1-eps) w eps^-2.65 / d, C_d = 24/Re (1 + 0.15 Re^0.687) or 0.44
inline double drag_ergun_wen_yu(const FluidProperties& f, double eps, double d, double w) {
  eps = std::clamp(eps, 1e-6, 1.0);
  const double solid = 1.0 - eps;
  // (1.75 rho/d) w: the divisions do not wait for w (the coupling evaluates this for every disk).
  if (eps <= 0.8) return 150.0 * solid * f.viscosity / (eps * d * d) + 1.75 * f.density / d * w;
  const double re = eps * f.density * w * d / f.viscosity;
  // Written without the division by w so that it keeps its Stokes limit at w = 0.
  if (re < 1000.0) return 18.0 * f.viscosity * std::pow(eps, -2.65) * (1.0 + 0.15 * std::pow(re, 0.687)) / (d * d);
  return 0.75 * 0.44 * f.density * eps * w * std::pow(eps, -2.65) / d;
}

// Di Felice (1994): F = 0.5 C_d rho (pi d^2/4) eps^{2 - chi} |w| w, C_d = (0.63 + 4.8/sqrt(Re))^2,
// chi = 3.7 - 0.65 exp(-(1.5 - log10 Re)^2 / 2), Re = eps rho |w| d / mu.
inline double drag_di_felice(const FluidProperties& f, double eps, double d, double w) {
  eps = std::clamp(eps, 1e-6, 1.0);
  const double re = std::max(eps * f.density * w * d / f.viscosity, 1e-12);
  const double chi = 3.7 - 0.65 * std::exp(-0.5 * std::pow(1.5 - std::log10(re), 2.0));
  // 0.5 C_d rho A w = 0.5 (0.63 sqrt(Re) + 4.8)^2 / Re rho A w: finite as w -> 0.
  const double cdw = std::pow(0.63 * std::sqrt(re) + 4.8, 2.0) * f.viscosity / (eps * f.density * d);
  const double force_per_w = 0.5 * cdw * f.density * (M_PI * d * d / 4.0) * std::pow(eps, 2.0 - chi);
  return force_per_w / (M_PI * d * d * d / 6.0);
}

enum class DragLaw { ergun_wen_yu, di_felice };

inline double drag_force_coefficient(DragLaw law, const FluidProperties& f, double eps, double d, double w) {
  return law == DragLaw::di_felice ? drag_di_felice(f, eps, d, w) : drag_ergun_wen_yu(f, eps, d, w);
}

}  // namespace mhslide
