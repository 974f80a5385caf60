#pragma once
// The MH (methane hydrate) cement bond, docs/physics.md section 2 (study Eq 1, 2, 10; Jiang et al. 2013
// ICSMGE Eq 2a-c for the bonded response). Each part is a small pure function:
//   mh_bond_width          bond width B from MH saturation (section 2.2)
//   mh_strength            q_max = q*_max(T, sigma_w) + xi log10(rate), xi = a sigma_w (T/T* + b) (Eq 1-2)
//   mh_temperature         T = T_0 + d_t h (Eq 10)
//   mh_bond_strengths      R_c, R_t, R_s0, R_m0 from q_max and B (section 2.4)
//   mh_envelope_breaks     the strength envelope in (F_n, F_s, M) and the break mode (section 2.4)
//   mh_bond_update         the bonded springs over one step
#include <algorithm>
#include <cmath>

#include "contact/bond_state.hpp"

namespace mhslide {

// ---- 2.2 Bond width ---------------------------------------------------------------------------
struct MhWidthParams {
  double void_ratio = 0.27;         // e_2D of the assembly
  double coordination = 4.0;        // Z
  double max_width_ratio = 2.0;     // B <= max_width_ratio * min(r_i, r_j)
  double width_exponent = 1.0;      // calibration handle: A_b scales with S^width_exponent
};

// Hydrate area per bond A_b = S^p e A_s / (Z/2) shared as a fillet of area B g + B^3/(24 R*),
// solved for B (Newton on a monotone cubic), then capped. saturation in [0, 1].
inline double mh_bond_width(const MhWidthParams& p, double saturation, double mean_disk_area, double r_i, double r_j,
                            double gap) {
  if (saturation <= 0.0) return 0.0;
  const double area = std::pow(saturation, p.width_exponent) * p.void_ratio * mean_disk_area / (0.5 * p.coordination);
  const double r_star = r_i * r_j / (r_i + r_j);
  const double g = std::max(0.0, gap);
  double b = std::cbrt(24.0 * r_star * area);  // exact for g = 0, an upper bound otherwise
  for (int it = 0; it < 50 && g > 0.0; ++it) {
    const double f = b * g + b * b * b / (24.0 * r_star) - area;
    const double df = g + b * b / (8.0 * r_star);
    const double step = f / df;
    b -= step;
    if (std::fabs(step) < 1e-14 * b) break;
  }
  return std::min(b, p.max_width_ratio * std::min(r_i, r_j));
}

// ---- 2.3 Strength of MH -----------------------------------------------------------------------
enum class MhRateMode { clamped, literal };  // section 2.3 default / Eq 2 as printed
struct MhStrengthParams {
  double a = -3.7;                 // Eq 2, per MPa
  double b = -1.0;                 // Eq 2
  double reference_temperature = 273.15;  // T*, K (the study prints 237 K; see docs/bonds.md)
  MhRateMode rate_mode = MhRateMode::clamped;
  double min_log_rate = -2.0, max_log_rate = 1.0;  // clamped mode: the experimental range of log10(%/min)
  // q*_max placeholder fit (section 2.3): (c0 + c1 sigma_w)[1 + c2 (273.15 - T)] MPa, floored.
  double qstar_c0 = 2.0;           // MPa
  double qstar_c1 = 0.3;           // per MPa of sigma_w
  double qstar_c2 = 0.035;         // per K
  double qstar_floor = 0.5;        // MPa
};

// q*_max(T, sigma_w) in Pa at the reference rate 1 %/min. T in K, sigma_w in Pa.
inline double mh_reference_strength(const MhStrengthParams& p, double temperature, double pore_pressure) {
  const double s = pore_pressure * 1e-6;
  const double q = (p.qstar_c0 + p.qstar_c1 * s) * (1.0 + p.qstar_c2 * (273.15 - temperature));
  return std::max(q, p.qstar_floor) * 1e6;
}

// xi = a sigma_w (T/T* + b) in Pa per decade (Eq 2); floored at 0 in the clamped mode.
inline double mh_rate_coefficient(const MhStrengthParams& p, double temperature, double pore_pressure) {
  const double xi = p.a * (pore_pressure * 1e-6) * (temperature / p.reference_temperature + p.b) * 1e6;
  return p.rate_mode == MhRateMode::clamped ? std::max(0.0, xi) : xi;
}

// q_max (Pa) at axial strain rate rate_percent_per_min (prototype-equivalent, %/min), Eq 1.
inline double mh_strength(const MhStrengthParams& p, double temperature, double pore_pressure,
                          double rate_percent_per_min) {
  double lr = std::log10(std::max(rate_percent_per_min, 1e-300));
  if (p.rate_mode == MhRateMode::clamped) lr = std::clamp(lr, p.min_log_rate, p.max_log_rate);
  return mh_reference_strength(p, temperature, pore_pressure) + mh_rate_coefficient(p, temperature, pore_pressure) * lr;
}

// ---- Eq 10: temperature below the seabed ------------------------------------------------------
struct MhTemperatureParams {
  double seabed_temperature = 277.15;  // T_0, K (4 degC)
  double gradient = 0.036;             // d_t, K per metre of prototype depth (36 degC/km)
};
inline double mh_temperature(const MhTemperatureParams& p, double prototype_depth_below_seabed) {
  return p.seabed_temperature + p.gradient * std::max(0.0, prototype_depth_below_seabed);
}

// ---- 2.4 Strength mapping and envelope --------------------------------------------------------
struct MhEnvelopeParams {
  double compressive_factor = 1.0;  // kappa_c: R_c = kappa_c q_max B t_z
  double tensile_ratio = 0.1;       // kappa_t: R_t = kappa_t R_c
  double shear_ratio = 0.5;         // kappa_s: R_s0 = kappa_s R_c
  double moment_width_ratio = 1.0 / 6.0;  // R_m0 = R_c B * this
};

inline void mh_bond_strengths(const MhEnvelopeParams& p, double q_max, double width, BondState& b) {
  b.width = width;
  b.compressive_strength = p.compressive_factor * q_max * width * 1.0;  // unit thickness t_z = 1 m
  b.tensile_strength = p.tensile_ratio * b.compressive_strength;
  b.shear_strength = p.shear_ratio * b.compressive_strength;
  b.moment_strength = b.compressive_strength * width * p.moment_width_ratio;
}

// g(x) = -e x ln x: 0 at pure tension (x = 0) and at crushing (x = 1), 1 at x = 1/e.
inline double mh_envelope_shape(double x) { return x > 0.0 && x < 1.0 ? -std::exp(1.0) * x * std::log(x) : 0.0; }

// The break mode of the bonded forces (kNoBreak inside the envelope).
inline BreakMode mh_envelope_breaks(const BondState& b) {
  const double x = (b.normal_force + b.tensile_strength) / (b.tensile_strength + b.compressive_strength);
  if (x <= 0.0) return kBreakTension;
  if (x >= 1.0) return kBreakCrushing;
  const double g = mh_envelope_shape(x);
  const double s = std::fabs(b.shear_force) / (b.shear_strength * g);
  const double m = b.moment_strength > 0 ? std::fabs(b.moment) / (b.moment_strength * g) : 0.0;
  return s * s + m * m >= 1.0 ? kBreakShearRolling : kNoBreak;
}

// Bonded springs over one step (ICSMGE 2013 Eq 2a-c): linear in normal (tension allowed), shear
// (no slip) and rotation (no rolling cap), then the envelope check.
inline BreakMode mh_bond_update(BondState& b, double overlap, double shear_increment,
                                double rotation_increment) {
  b.normal_force = b.normal_stiffness * (overlap - b.zero_force_overlap);
  b.shear_force -= b.shear_stiffness * shear_increment;
  b.moment -= b.rolling_stiffness * rotation_increment;
  return mh_envelope_breaks(b);
}

}  // namespace mhslide
