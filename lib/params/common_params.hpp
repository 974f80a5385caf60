#pragma once
// Parameters every DEM stage shares: the contact law of docs/physics.md section 1 (Table 1 defaults)
// and the integration settings. Declared once here, used by every tool.
#include <string>

#include "integrate/dem_system.hpp"
#include "particles/size_distribution.hpp"
#include "scene/bonding.hpp"
#include "params/parameter_set.hpp"

namespace mhslide {

void declare_contact_law(ParameterSet& ps, UnbondedJiangParams& p);
void declare_integration(ParameterSet& ps, DemSettings& s);
// The shaking stage's dashpots (docs/physics.md 13.2, docs/shaking.md): `dashpot_form` (kelvin-voigt,
// the default here, or critical-ratio, the r form consolidation and deposit keep) and
// `wave_damping_ratio` xi. Sets law.dashpot_form to the stage's default before declaring.
void declare_shaking_dashpots(ParameterSet& ps, UnbondedJiangParams& law);
// Sets the Kelvin-Voigt dashpots' reference frequency of sys.settings.jiang: w_0 = 2 pi f_model,
// f_model = base_frequency x scale_N (Hz, model). Call once the disks (and bonds) are loaded, before
// initialize(). Throws InputError when the dashpot set is unusable (w_0 not > 0 in the kelvin-voigt
// form) or would make the explicit step unstable (kelvin_voigt_step_ratio above its limit: the
// message names the time_step_factor that would do).
void set_wave_damping_frequency(DemSystem& sys, double model_frequency);
// The MH bond's parameters (docs/physics.md section 2), shared by consolidate and calibrate-biaxial so
// that one parameter set serves the slope and the calibration. rate_mode: "clamped" | "literal".
void declare_mh_bond(ParameterSet& ps, MhBondParams& mh, std::string& rate_mode);

// The grains and their UCM packing, for the deposit and for a biaxial specimen (docs/physics.md 7
// step 1, 8): grading, grain density, target void ratio, layers, under-compaction, seed and the
// friction while the layers are pressed.
struct PackingKeys {
  SizeDistribution& psd;
  double& density;
  double& target_void_ratio;
  long& layers;
  double& undercompaction_ratio;
  long& seed;
  double& compaction_friction;
};
void declare_packing(ParameterSet& ps, const PackingKeys& k);
// The sea water (fluid/sea_water.hpp): density at the surface, bulk modulus, surface pressure.
void declare_sea_water(ParameterSet& ps, double& density, double& bulk_modulus, double& surface_pressure);

}  // namespace mhslide
