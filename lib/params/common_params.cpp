#include "params/common_params.hpp"

#include <cstdio>

#include "core/constants.hpp"
#include "core/error.hpp"

namespace mhslide {

void declare_contact_law(ParameterSet& ps, UnbondedJiangParams& p) {
  ps.real("normal_stiffness", p.normal_stiffness, "N/m", "Loading normal stiffness K_n (Table 1)", 1e3, 1e13);
  ps.real("plastic_ratio", p.plastic_ratio, "-", "s_p = K_n/K_un; restitution without dashpots sqrt(s_p)", 0.05, 1.0);
  ps.real("shear_stiffness", p.shear_stiffness, "N/m", "Tangential stiffness K_s (Table 1)", 1e3, 1e13);
  ps.real("friction", p.friction, "-", "Inter-particle friction coefficient mu (Table 1)", 0.0, 10.0);
  ps.real("rolling_width_ratio", p.rolling_width_ratio, "-",
          "Jiang rolling width beta: B_r = beta R_bar (Table 1; 0 = no rolling resistance)", 0.0, 2.0);
  ps.real("normal_damping_ratio", p.normal_damping_ratio, "-", "r_n in c_n = r_n 2 sqrt(m K_n) (study Eq 5; critical-ratio dashpots)", 0.0, 1.0);
  ps.real("shear_damping_ratio", p.shear_damping_ratio, "-", "r_s in c_s = r_s 2 sqrt(m K_s) (study Eq 6; critical-ratio dashpots)", 0.0, 1.0);
}

void declare_shaking_dashpots(ParameterSet& ps, UnbondedJiangParams& law) {
  law.dashpot_form = DashpotForm::kelvin_voigt;
  // The choice's text must outlive the parse; the enum follows it as each value is parsed.
  static std::string form_key;
  form_key = "kelvin-voigt";
  ps.choice("dashpot_form", form_key,
            "Dashpots while shaking: kelvin-voigt, c = 2 xi K/w_0 at the input frequency (damping rises with "
            "frequency), or critical-ratio, c = r 2 sqrt(m K) with the r keys (study Eq 5-7)",
            {"kelvin-voigt", "critical-ratio"})
      ->each([&law](const std::string& v) {
        law.dashpot_form = v == "critical-ratio" ? DashpotForm::critical_ratio : DashpotForm::kelvin_voigt;
      });
  // Default: Darendeli (2001) D_min of sand at the slope's confining stress (docs/shaking.md).
  ps.real("wave_damping_ratio", law.wave_damping_ratio, "-",
          "xi of the kelvin-voigt dashpots: the damping ratio of a wave at base_frequency (default: sand's small-strain "
          "D_min, Darendeli 2001, at sigma'_m = 7 MPa)",
          0.0, 0.2);
}

void set_wave_damping_frequency(DemSystem& sys, double model_frequency) {
  UnbondedJiangParams& law = sys.settings.jiang;
  law.wave_angular_frequency = 2.0 * kPi * model_frequency;
  const DashpotParams d = law.dashpots();
  const std::string problem = dashpot_params_problem(d);
  if (!problem.empty()) throw InputError(problem + " (base_frequency x scale_N = " + std::to_string(model_frequency) + " Hz)");
  if (d.form != DashpotForm::kelvin_voigt || sys.particles.size() == 0) return;
  const double crit = sys.critical_time_step();
  const double dt = sys.settings.time_step > 0 ? sys.settings.time_step : sys.settings.time_step_factor * crit;
  const double ratio = kelvin_voigt_step_ratio(d, dt, crit);
  if (ratio > kKelvinVoigtStepRatioLimit) {
    char buf[400];
    std::snprintf(buf, sizeof buf,
                  "wave_damping_ratio %.3g at %.4g Hz (model) gives the stiffest spring on the lightest disk c dt/m = %.3g, "
                  "above %.2g: the explicit step would go unstable (docs/shaking.md); lower time_step_factor to %.3g "
                  "or below, or wave_damping_ratio",
                  d.wave_damping_ratio, model_frequency, ratio, kKelvinVoigtStepRatioLimit,
                  (dt / crit) * kKelvinVoigtStepRatioLimit / ratio);
    throw InputError(buf);
  }
}

void declare_integration(ParameterSet& ps, DemSettings& s) {
  ps.real("time_step_factor", s.time_step_factor, "-", "Time step as a fraction of dt_crit = sqrt(m_min/k_max)", 1e-4, 1.0);
  ps.real("time_step", s.time_step, "s", "Explicit time step (0 = time_step_factor * dt_crit); refused above dt_crit",
          0.0, 1.0);
  ps.real("max_speed", s.max_speed, "m/s", "A disk faster than this stops the run with exit 1", 1e-6, 1e6);
  ps.real("skin", s.skin, "m", "Neighbour-list skin (0 = 0.2 r_max)", 0.0, 1.0);
}

void declare_mh_bond(ParameterSet& ps, MhBondParams& mh, std::string& rate_mode) {
  ps.real("mh_void_ratio", mh.width.void_ratio, "-", "e_2D in the hydrate area per bond (docs/physics.md 2.2)", 0.01, 2);
  ps.real("mh_coordination", mh.width.coordination, "-", "Coordination number Z in the hydrate area per bond", 1, 12);
  ps.real("mh_width_exponent", mh.width.width_exponent, "-", "Hydrate area per bond grows as S^this (calibration)", 0.1, 10);
  ps.real("mh_max_width_ratio", mh.width.max_width_ratio, "-", "Cap of B in units of min(r_i, r_j)", 0.01, 2);
  ps.real("mh_max_gap_ratio", mh.max_gap_ratio, "d50", "Bond pairs whose gap is at most this", 0, 1);
  ps.real("mh_a", mh.strength.a, "1/MPa", "a in xi = a sigma_w (T/T* + b) (study Eq 2)", -1e3, 1e3);
  ps.real("mh_b", mh.strength.b, "-", "b in Eq 2", -1e3, 1e3);
  ps.real("mh_reference_temperature", mh.strength.reference_temperature, "K",
          "T* in Eq 2 (the study prints 237 K; 273.15 K by default, docs/bonds.md)", 1, 1e4);
  ps.choice("mh_rate_mode", rate_mode, "Eq 2 as clamped (xi >= 0, rate in the tested range) or literal",
            {"clamped", "literal"});
  ps.real("mh_qstar_c0", mh.strength.qstar_c0, "MPa", "q*_max = (c0 + c1 sigma_w)[1 + c2 (273.15 - T)]", -1e3, 1e3);
  ps.real("mh_qstar_c1", mh.strength.qstar_c1, "1/MPa", "c1 of q*_max", -1e3, 1e3);
  ps.real("mh_qstar_c2", mh.strength.qstar_c2, "1/K", "c2 of q*_max", -1e3, 1e3);
  ps.real("mh_qstar_floor", mh.strength.qstar_floor, "MPa", "Floor of q*_max", 0, 1e3);
  ps.real("mh_compressive_factor", mh.envelope.compressive_factor, "-", "kappa_c: R_c = kappa_c q_max B t_z", 0, 1e6);
  ps.real("mh_tensile_ratio", mh.envelope.tensile_ratio, "-", "kappa_t: R_t = kappa_t R_c", 0, 10);
  ps.real("mh_shear_ratio", mh.envelope.shear_ratio, "-", "kappa_s: R_s0 = kappa_s R_c", 0, 10);
  ps.real("mh_stiffness_exponent", mh.stiffness_exponent, "-", "m_b in K_n^b = K_n (B/B_ref)^m_b", -10, 10);
}

void declare_packing(ParameterSet& ps, const PackingKeys& k) {
  ps.real("d_min", k.psd.d_min, "m", "Smallest disk diameter", 1e-6, 10);
  ps.real("d50", k.psd.d50, "m", "Median diameter by area (50 % passing)", 1e-6, 10);
  ps.real("d_max", k.psd.d_max, "m", "Largest disk diameter", 1e-6, 10);
  ps.integer("size_classes", k.psd.classes, "-", "Number of size classes between d_min and d_max", 1, 1000);
  ps.real("density", k.density, "kg/m^3", "Grain density (Table 1)", 1, 1e5);
  ps.real("target_void_ratio", k.target_void_ratio, "-", "Target planar void ratio e_t of the UCM packing (Table 1: 0.27)", 0.05, 2.0);
  ps.integer("layers", k.layers, "-", "Number of UCM layers n_L", 1, 1000);
  ps.real("undercompaction_ratio", k.undercompaction_ratio, "-", "U_1: bottom layer pressed to e_t (1 + U_1)", 0.0, 1.0);
  ps.integer("seed", k.seed, "-", "Random seed of the disk generation", 0);
  ps.real("compaction_friction", k.compaction_friction, "-",
          "Friction while layers are generated and pressed (the study's mu is restored afterwards)", 0.0, 10.0);
}

void declare_sea_water(ParameterSet& ps, double& density, double& bulk_modulus, double& surface_pressure) {
  ps.real("fluid_density", density, "kg/m^3", "Sea-water density at the surface, 1 atm (Table 1)", 1, 1e5);
  ps.real("bulk_modulus", bulk_modulus, "Pa", "Bulk modulus of the sea water", 1e5, sea_water::kMaxBulkModulus);
  ps.real("surface_pressure", surface_pressure, "Pa", "Pressure at the sea surface (the top of the fluid domain)", 0, 1e9);
}

}  // namespace mhslide
