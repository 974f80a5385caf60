#pragma once
// The stages' own parameters and the tables they print. One declaration per key with its unit,
// default, range and meaning, shared by the tool that runs the stage and its tests; with the shared
// groups of params/common_params.hpp they generate docs/parameters.md.
#include <string>

#include "params/parameter_set.hpp"
#include "scene/biaxial.hpp"
#include "scene/consolidate.hpp"
#include "scene/deposit.hpp"
#include "scene/slope.hpp"

namespace mhslide {

// deposit: the box, the grading, the UCM layers and their relaxation (docs/physics.md 7 step 1).
void declare_deposit_options(ParameterSet& ps, DepositParams& p);
// carve-slope: the slope geometry, zones, monitors, the carve compensation and the relaxation
// (docs/physics.md 7 step 2, 13.4).
void declare_carve_options(ParameterSet& ps, SlopeParams& sp, CarveOptions& o);
// consolidate: gravity ramp, sea water, bonds (contact bonds at 500 g, MH bonds at mh_saturation %),
// the relaxation criteria and checkpoints (docs/physics.md 7 steps 3-4).
void declare_consolidate_options(ParameterSet& ps, ConsolidateParams& p, double& saturation_percent, std::string& rate_mode);
// calibrate-biaxial: the specimen, stresses, servo, the drained and the undrained cyclic tests and the
// MH bond (docs/physics.md 8); saturations and rate_mode as text, parsed by the stage.
void declare_biaxial_options(ParameterSet& ps, BiaxialParams& p, std::string& saturations, std::string& rate_mode,
                             double& reference_saturation_percent);
// calibrate-biaxial's table on stderr: per saturation the drained peak and residual, the cyclic
// loops' E_d and damping ratio, the servo and wall-stress checks, the bonds.
void print_biaxial_report(const BiaxialReport& rep);
// The run controls of a checkpointed stage: --resume and --stop_after_checkpoint.
void declare_run_control(ParameterSet& ps, bool& resume, bool& stop_after_checkpoint, const char* resume_doc);

}  // namespace mhslide
