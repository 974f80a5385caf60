#include "params/common_params.hpp"

namespace mhslide {

void declare_contact_law(ParameterSet& ps, UnbondedJiangParams& p) {
  ps.real("normal_stiffness", p.normal_stiffness, "N/m", "Loading normal stiffness K_n (Table 1)", 1e3, 1e13);
  ps.real("plastic_ratio", p.plastic_ratio, "-", "s_p = K_n/K_un; restitution without dashpots sqrt(s_p)", 0.05, 1.0);
  ps.real("shear_stiffness", p.shear_stiffness, "N/m", "Tangential stiffness K_s (Table 1)", 1e3, 1e13);
  ps.real("friction", p.friction, "-", "Inter-particle friction coefficient mu (Table 1)", 0.0, 10.0);
  ps.real("rolling_width_ratio", p.rolling_width_ratio, "-",
          "Jiang rolling width beta: B_r = beta R_bar (Table 1; 0 = no rolling resistance)", 0.0, 2.0);
  ps.real("normal_damping_ratio", p.normal_damping_ratio, "-", "r_n in c_n = r_n 2 sqrt(m K_n) (seed Eq 5)", 0.0, 1.0);
  ps.real("shear_damping_ratio", p.shear_damping_ratio, "-", "r_s in c_s = r_s 2 sqrt(m K_s) (seed Eq 6)", 0.0, 1.0);
}

void declare_integration(ParameterSet& ps, DemSettings& s) {
  ps.real("time_step_factor", s.time_step_factor, "-", "Time step as a fraction of dt_crit = sqrt(m_min/k_max)", 1e-4, 1.0);
  ps.real("time_step", s.time_step, "s", "Explicit time step (0 = time_step_factor * dt_crit); refused above dt_crit",
          0.0, 1.0);
  ps.real("max_speed", s.max_speed, "m/s", "A disk faster than this stops the run with exit 1", 1e-6, 1e6);
  ps.real("skin", s.skin, "m", "Neighbour-list skin (0 = 0.2 r_max)", 0.0, 1.0);
}

}  // namespace mhslide
