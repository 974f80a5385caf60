#pragma once
// Parameters every DEM stage shares: the contact law of PHYSICS.md section 1 (Table 1 defaults)
// and the integration settings. Declared once here, used by every tool.
#include "integrate/dem_system.hpp"
#include "params/parameter_set.hpp"

namespace mhslide {

void declare_contact_law(ParameterSet& ps, UnbondedJiangParams& p);
void declare_integration(ParameterSet& ps, DemSettings& s);

}  // namespace mhslide
