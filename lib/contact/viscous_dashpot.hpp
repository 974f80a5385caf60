#pragma once
// Viscous dashpots in parallel with a contact's springs, in one of two forms (docs/models.md):
//
//  - critical_ratio, the study's Eq 5-7: c_n = r_n 2 sqrt(m K_n), c_s = r_s 2 sqrt(m K_s),
//    c_r = (beta R_bar)^2 c_n / 12, with m the effective mass (the disk's mass at a wall). r is a
//    fraction of the contact's own critical damping; for a wave of angular frequency w it acts as a
//    damping ratio of about r w sqrt(m/K) (1-2 % at the study's 3 Hz prototype, docs/physics.md 13.2).
//  - kelvin_voigt, docs/physics.md 13.2: c = 2 xi K / w_0 for every spring K, with w_0 the input's
//    angular frequency (model scale). A spring K with a dashpot c in parallel, strained at w, loses
//    pi c w u^2 = 4 pi (c w / 2K) (K u^2 / 2) per cycle: a damping ratio c w/(2K) = xi w/w_0, so a
//    wave at the input frequency is damped with the stated ratio xi, and the damping rises in
//    proportion to frequency (a Kelvin-Voigt solid; stiffness-proportional Rayleigh damping
//    beta = 2 xi / w_0 of the assembly). K is the stiffness the spring has on its elastic branch:
//    K_n/s_p for the hysteretic normal spring (unloading-reloading, what a small-amplitude wave sees
//    once its first cycle has set delta_max; s_p = 1 for a bond), K_s, and the rolling spring
//    K_m = K_n (beta R_bar)^2 / 12 (Jiang et al. 2005). No square root: c_n and c_s are constants of
//    the law (of the bond for bonded springs).
//
// Pure functions of plain values: the force loop evaluates a law's DashpotConstants once and the
// per-contact coefficients from them; bonds call it once per bond (cached in BondState).
#include <cmath>

namespace mhslide {

enum class DashpotForm : int { critical_ratio = 0, kelvin_voigt = 1 };

struct DashpotParams {
  double normal_damping_ratio = 0.1;  // r_n, critical_ratio form (docs/physics.md default)
  double shear_damping_ratio = 0.1;   // r_s, critical_ratio form
  DashpotForm form = DashpotForm::critical_ratio;
  double wave_damping_ratio = 0.003;  // xi at the input frequency, kelvin_voigt form (fraction)
  double wave_angular_frequency = 0;  // w_0 = 2 pi f_model, rad/s; must be > 0 in the kelvin_voigt form
};

struct DashpotCoefficients {
  double normal = 0;   // c_n, N s/m per metre
  double shear = 0;    // c_s
  double rolling = 0;  // c_r, N m s/rad per metre
};

// The parts of the coefficients that are constants of a law (its stiffnesses and dashpot set),
// evaluated once per force loop rather than per contact (std::sqrt may set errno, so the compiler
// does not hoist it out of the contact loop by itself). One shape serves both forms, so that only
// the square root of the mass depends on the form in the contact loop and few constants stay live:
//   c_n = normal_scale [sqrt(m)] normal_part,  c_s = shear_scale [sqrt(m)] shear_part,
//   c_r = b^2 c_n rolling_factor / 12,
// with sqrt(m) only in the critical_ratio form (the study's order of operations, so its results are
// unchanged to the bit). kelvin_voigt: scales 1, parts 2 xi K_un/w_0 and 2 xi K_s/w_0, and
// rolling_factor s_p, so that c_r = b^2 (2 xi K_n/w_0)/12 = 2 xi K_m/w_0.
// normal_stiffness K_n is the loading stiffness and plastic_ratio s_p = K_n/K_un the hysteretic
// spring's (1 for an elastic bond spring).
struct DashpotConstants {
  bool per_root_mass = true;                // critical_ratio: the coefficients scale with sqrt(m)
  double normal_scale = 0, normal_part = 0;  // 2 r_n and sqrt(K_n), or 1 and 2 xi K_un / w_0
  double shear_scale = 0, shear_part = 0;    // 2 r_s and sqrt(K_s), or 1 and 2 xi K_s / w_0
  double rolling_factor = 1;                 // 1, or s_p
};

inline DashpotConstants dashpot_constants(const DashpotParams& p, double normal_stiffness, double shear_stiffness,
                                          double plastic_ratio = 1.0) {
  DashpotConstants c;
  if (p.form == DashpotForm::kelvin_voigt) {
    const double per_stiffness = 2.0 * p.wave_damping_ratio / p.wave_angular_frequency;  // 2 xi / w_0, s
    c.per_root_mass = false;
    c.normal_scale = 1.0;
    c.normal_part = per_stiffness * (normal_stiffness / plastic_ratio);
    c.shear_scale = 1.0;
    c.shear_part = per_stiffness * shear_stiffness;
    c.rolling_factor = plastic_ratio;
  } else {
    c.normal_scale = p.normal_damping_ratio * 2.0;
    c.normal_part = std::sqrt(normal_stiffness);
    c.shear_scale = p.shear_damping_ratio * 2.0;
    c.shear_part = std::sqrt(shear_stiffness);
  }
  return c;
}

// The coefficients of one contact: effective_mass m, rolling width b = beta R_bar. One square root
// (critical_ratio) or none (kelvin_voigt), and the one division by 12 the study's form has always had.
inline DashpotCoefficients viscous_dashpot_coefficients(const DashpotConstants& k, double effective_mass,
                                                        double rolling_width) {
  DashpotCoefficients c;
  const double b = rolling_width;
  const double mass_part = k.per_root_mass ? std::sqrt(effective_mass) : 1.0;
  c.normal = k.normal_scale * mass_part * k.normal_part;
  c.shear = k.shear_scale * mass_part * k.shear_part;
  c.rolling = b * b * c.normal * k.rolling_factor / 12.0;
  return c;
}

// The same in one call (tests, bonds: once per bond).
inline DashpotCoefficients viscous_dashpot_coefficients(const DashpotParams& p, double effective_mass,
                                                        double normal_stiffness, double shear_stiffness,
                                                        double rolling_width_ratio, double common_radius,
                                                        double plastic_ratio = 1.0) {
  return viscous_dashpot_coefficients(dashpot_constants(p, normal_stiffness, shear_stiffness, plastic_ratio),
                                      effective_mass, rolling_width_ratio * common_radius);
}

// The damping ratio a kelvin_voigt dashpot set gives a wave of angular frequency w: xi w / w_0.
inline double kelvin_voigt_damping_at(const DashpotParams& p, double angular_frequency) {
  return p.wave_damping_ratio * angular_frequency / p.wave_angular_frequency;
}

// Stability of the explicit step with Kelvin-Voigt dashpots: the damping ratio c w/(2K) of a mode
// grows with its frequency, and velocity Verlet with explicit dashpots goes unstable once the
// fastest modes are damped too hard. Measure: c dt/m for the stiffest spring k_max on the lightest
// disk, c_max dt/m_min = 2 xi (k_max/m_min) dt / w_0 = 2 xi dt / (w_0 dt_crit^2), dt_crit =
// sqrt(m_min/k_max). Packings of Table 1 disks went unstable at 0.2-0.28 (a disk's Z springs add
// up; one spring alone at about 0.9); kKelvinVoigtStepRatioLimit keeps a factor 2 below that.
inline constexpr double kKelvinVoigtStepRatioLimit = 0.1;
inline double kelvin_voigt_step_ratio(const DashpotParams& p, double time_step, double critical_time_step) {
  return 2.0 * p.wave_damping_ratio * time_step / (p.wave_angular_frequency * critical_time_step * critical_time_step);
}

// Empty when the set is usable, else what is wrong (the caller refuses the input with it):
// ratios must be finite and >= 0, and the kelvin_voigt form needs w_0 > 0.
inline const char* dashpot_params_problem(const DashpotParams& p) {
  if (!(p.normal_damping_ratio >= 0.0) || !(p.shear_damping_ratio >= 0.0) || !std::isfinite(p.normal_damping_ratio) ||
      !std::isfinite(p.shear_damping_ratio))
    return "normal_damping_ratio and shear_damping_ratio must be finite and >= 0";
  if (p.form == DashpotForm::kelvin_voigt) {
    if (!(p.wave_damping_ratio >= 0.0) || !std::isfinite(p.wave_damping_ratio))
      return "wave_damping_ratio must be finite and >= 0";
    if (!(p.wave_angular_frequency > 0.0) || !std::isfinite(p.wave_angular_frequency))
      return "the kelvin-voigt dashpots need the input's angular frequency w_0 > 0 (base_frequency x scale_N)";
  }
  return "";
}

}  // namespace mhslide
