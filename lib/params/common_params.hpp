#pragma once
// Parameters every DEM stage shares: the contact law of PHYSICS.md section 1 (Table 1 defaults)
// and the integration settings. Declared once here, used by every tool.
#include <string>

#include "integrate/dem_system.hpp"
#include "scene/bonding.hpp"
#include "params/parameter_set.hpp"

namespace mhslide {

void declare_contact_law(ParameterSet& ps, UnbondedJiangParams& p);
void declare_integration(ParameterSet& ps, DemSettings& s);
// The MH bond's parameters (PHYSICS.md section 2), shared by consolidate and calibrate-biaxial so
// that one parameter set serves the slope and the calibration. rate_mode: "clamped" | "literal".
void declare_mh_bond(ParameterSet& ps, MhBondParams& mh, std::string& rate_mode);

}  // namespace mhslide
