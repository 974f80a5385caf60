#pragma once
// The coupled time loop of shake-couple (ARCHITECTURE.md): any valid state runs for a duration with
// the fluid on or off and each fluid force switchable; one fluid step per n_c DEM steps; frames at
// requested times (and always at the start and the end) and histories. A scene without the fluid
// allocates none. (Base shaking and the study's monitoring come with the shaking stage.)
#include <hdf5.h>

#include <string>
#include <vector>

#include "coupling/coupling.hpp"
#include "fluid/fluid.hpp"
#include "integrate/dem_system.hpp"

namespace mhslide {

struct CoupledRunParams {
  double duration = 2.0;          // s, prototype (model s = duration / scale_N)
  double scale_N = 1000.0;        // from the input state
  bool fluid = true;
  FluidParams fluid_params;
  CouplingParams coupling;
  long coupling_interval = 0;     // n_c DEM steps per fluid step (0: chosen, see choose_coupling_interval)
  double max_fluid_step = 1.7e-5; // s (model): 1/(20 f_m) of the study's 3 kHz model input
  bool static_buoyancy = true;    // used when the fluid is off
  double sea_level = 3.2;         // m
  std::vector<double> frame_times;  // prototype s, from the stage start
  double history_interval = 1e-4; // s (model) between /history rows
};

struct FrameRecord {
  double time = 0;
  std::vector<double> x, y, vx, vy, radius, omega;
  std::vector<int32_t> zone;
  std::vector<double> excess_pressure, velocity, porosity;  // (ny, nx), (ny, nx, 2), (ny, nx)
};

struct CoupledRunReport {
  long steps = 0, fluid_steps = 0, coupling_interval = 0;
  double fluid_seconds = 0, total_seconds = 0;
  std::vector<double> h_time, h_max_speed, h_pmin, h_pmax, h_kinetic, h_mass_residual, h_mh_intact;
  std::vector<FrameRecord> frames;
};

long choose_coupling_interval(const CoupledRunParams& p, double dem_dt);
CoupledRunReport run_coupled(DemSystem& sys, Fluid* fluid, Coupling* coupling, const CoupledRunParams& p);
void write_coupled_output(hid_t file, const CoupledRunReport& r, const Fluid* fluid);
// Restores /fluid of a state file into fluid if present (returns false otherwise).
bool read_fluid_state(const std::string& path, Fluid& fluid);

}  // namespace mhslide
