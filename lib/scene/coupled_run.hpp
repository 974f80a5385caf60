#pragma once
// The coupled time loop of shake-couple (docs/architecture.md): any valid state runs for a duration with
// base shaking (docs/physics.md section 4) or none, the fluid on or off and each fluid force switchable;
// one fluid step per n_c DEM steps; the study's monitoring (accelerations at A and B, displacements
// of C and D, bond counts, excess pressure, F_M/W, the energy ledger) as /history rows; frames at
// requested times (and always at the start and the end); checkpoints every few minutes of wall
// time from which a run resumes bit for bit. A scene without the fluid allocates none.
#include <hdf5.h>

#include <functional>
#include <string>
#include <vector>

#include "coupling/coupling.hpp"
#include "fluid/fluid.hpp"
#include "integrate/dem_system.hpp"
#include "scene/lockin.hpp"
#include "walls/base_motion.hpp"

namespace mhslide {

class ParameterSet;

// The monitoring beyond the study's tagged disks (docs/shaking.md, "Monitoring: A, B, lock-in,
// soil pore pressure"; docs/physics.md 13.1-13.3).
struct MonitoringParams {
  // 3D porosity at or below which a fluid cell counts as soil (ground) for the soil_pressure_*
  // columns; the packed slope sits near 0.40, a cell about three quarters full of it near 0.60.
  double soil_porosity = 0.60;
  // m (model): the rows at the depths of A and B, and the lock-in profile's depths, take the disks
  // from A's x this far into the level ground in front of the toe (0.2 m: 200 m prototype, about
  // two shear wavelengths at 3 Hz).
  double row_length = 0.2;
  long profile_points = 16;  // depths of the lock-in profile, from just below the surface to the base
};
// Declares the keys above (soil_porosity, monitor_row_length, lockin_profile_points).
void declare_monitoring(ParameterSet& ps, MonitoringParams& m);

struct CoupledRunParams {
  double duration = 2.0;          // s, prototype (model s = duration / scale_N)
  double scale_N = 1000.0;        // from the input state
  bool fluid = true;
  FluidParams fluid_params;
  CouplingParams coupling;
  BaseShakingParams shaking;
  long coupling_interval = 0;     // n_c DEM steps per fluid step (0: chosen, see choose_coupling_interval)
  double max_fluid_step = 1.7e-5; // s (model): 1/(20 f_m) of the study's 3 kHz model input, while shaking
  // s (model): the fluid step once the input has ended. Kept equal to max_fluid_step by default: at
  // 5e-5 s the hydrostatic-rest test's fluid outruns the disks (1.9x), so a longer quiet step needs
  // the accuracy study of issue 7 first.
  double max_fluid_step_quiet = 1.7e-5;
  double fluid_cfl = 0.5;         // fluid step <= fluid_cfl x the advective limit (quiet phase)
  bool static_buoyancy = true;    // used when the fluid is off
  double sea_level = 3.2;         // m
  std::vector<double> frame_times;  // prototype s on the stage clock
  double history_interval = 1e-4;   // s (model) between /history rows
  double history_interval_shaking = 1e-5;  // s (model) while the input acts (resolves the 3 kHz input)
  bool energy_ledger = true;      // book the energy terms (about 25 % more per DEM step); set sys.energy.enabled to it before initialize()
  // Checkpoints: every checkpoint_minutes of wall time (0: never) to checkpoint_path.
  double checkpoint_minutes = 10.0;
  std::string checkpoint_path;
  long checkpoint_every_steps = 0;   // for tests: also every so many DEM steps (0: off)
  bool stop_after_checkpoint = false;  // for tests: stop (StopRequested) after the first checkpoint
  // Prototype s on the stage clock: checkpoint and stop (StopRequested) once this is reached (0: off).
  // A long run is cut into sessions; its checkpoint holds every history row and frame so far.
  double stop_at = 0.0;
  double face_angle_before = 0;   // degrees, measured by the caller at the start (reported)
  std::string fingerprint;        // identifies the inputs and options; a checkpoint must match it
  MonitoringParams monitoring;
};

// One snapshot (docs/architecture.md /frames/<k>).
struct FrameRecord {
  double time = 0;
  std::vector<double> x, y, vx, vy, radius, omega;
  std::vector<int32_t> zone;
  std::vector<uint64_t> id;
  std::vector<double> magnus_ratio;               // |F_M|/W per disk (empty when Magnus is off)
  std::vector<int32_t> bond_i, bond_j, bond_kind;  // intact bonds, indices into this frame
  std::vector<double> excess_pressure, velocity, porosity;  // (ny, nx), (ny, nx, 2), (ny, nx)
  // (ny, nx): the last complete input period's per-cell mean of p' and 3 Hz amplitude (NaN before)
  std::vector<double> excess_pressure_lowpass, excess_pressure_amplitude;
};

// Named time series, written as /history/<name>; time first.
struct HistoryTable {
  std::vector<std::string> names;
  std::vector<std::vector<double>> columns;
  std::vector<double>& column(const std::string& name);
  const std::vector<double>* find(const std::string& name) const;
  std::size_t rows() const { return columns.empty() ? 0 : columns.front().size(); }
};

// Everything of the loop itself that the next step depends on (the checkpoint's /checkpoint).
struct CoupledLoopState {
  uint64_t steps_total = 0, steps_done = 0;
  uint64_t steps_since_fluid = 0;
  long coupling_interval = 0;    // current n_c
  uint64_t fluid_steps = 0;
  std::size_t next_frame = 0;
  double next_history_time = 0;  // model s (stage clock)
  uint64_t mh_at_start = 0, contact_bonds_at_start = 0;
  double energy_at_start = 0;    // kinetic + elastic at the run start, J/m
  double mass_residual_max = 0;
  double face_angle_before = 0;  // degrees, measured by the tool at the run start
  // The coupling's last Magnus and drag measures (Coupling::report), which /history rows between
  // fluid steps repeat: kept so the first rows after a resume are the uninterrupted run's.
  double magnus_max_ratio = 0, magnus_fraction_above_005 = 0, max_drag_rate = 0;
  std::vector<uint64_t> monitor_ids;    // C and D disks (ids), in that order
  std::vector<double> monitor_origin;   // their (x, y) at the stage start
};

// The lock-in monitoring's own state (the checkpoint's /checkpoint/monitoring): the disk groups, the
// accumulators of the window being summed and the last results, held between updates.
struct MonitoringState {
  bool started = false;
  // Disk groups by id, fixed at the run start: row A, row B, then each depth of the profile.
  std::vector<uint64_t> group_ids;
  std::vector<uint64_t> group_start;  // group g holds group_ids[group_start[g] .. group_start[g + 1])
  std::vector<double> profile_depth;  // m (model) below the ground surface in front of the toe
  double ground_y = lockin::kNaN;     // m: that surface (mean top of the disks of each d50 column)
  double base_y = lockin::kNaN;       // m: the lowest disk bottom under the rows
  double line_x0 = lockin::kNaN, line_x1 = lockin::kNaN;  // m: the rows' x range
  double depth_A = lockin::kNaN, depth_B = lockin::kNaN;  // m: the A (B) disks' mean depth below ground_y
  long disks_A = 0, disks_B = 0;
  lockin::Accumulator rows;     // one input period; channels: the input, row A, row B (at /history rows)
  lockin::Accumulator cells;    // one input period; channels: the fluid cells (at fluid steps; flag: soil throughout)
  lockin::Accumulator profile;  // the hold cycles (window 0); channels: the input, then each depth
  // Results of the last complete window (NaN before).
  double amp_input = lockin::kNaN, amp_A = lockin::kNaN, amp_B = lockin::kNaN;
  double soil_p01 = lockin::kNaN, soil_p50 = lockin::kNaN, soil_p99 = lockin::kNaN;
  double soil_amp_p50 = lockin::kNaN, soil_amp_p99 = lockin::kNaN, soil_cells = lockin::kNaN;
  std::vector<double> cell_mean, cell_amplitude;  // per fluid cell
  bool profile_done = false;
  double profile_input_amplitude = lockin::kNaN;  // m/s^2
  std::vector<double> profile_ratio, profile_amplitude;
  std::vector<double> profile_phase;  // rad: each depth's lag behind the input, wrapped to (-pi, pi]
};

struct CoupledRunReport {
  long steps = 0, fluid_steps = 0, coupling_interval = 0;
  double fluid_seconds = 0, total_seconds = 0;
  bool resumed = false;
  HistoryTable history;
  std::vector<FrameRecord> frames;
  CoupledLoopState loop;
  MonitoringState monitoring;
  double energy_residual_max_relative = 0;  // max |residual| / max |term| over the run
};

// Thrown when stop_after_checkpoint asks the loop to stop after writing a checkpoint.
struct StopRequested {};

// n_c from the input's resolution and the drag relaxation (max_drag_rate: Coupling's report, 1/s).
long choose_coupling_interval(const CoupledRunParams& p, double dem_dt, double max_drag_rate = 0.0);

// Runs the loop. If resume is given (a checkpoint's loop state and report read by
// read_checkpoint), the run continues from it; write_checkpoint(report, fluid) is called at each
// checkpoint with the system in the checkpoint state.
CoupledRunReport run_coupled(DemSystem& sys, Fluid* fluid, Coupling* coupling, const CoupledRunParams& p,
                             const CoupledRunReport* resume = nullptr,
                             const std::function<void(const CoupledRunReport&)>& write_checkpoint = {});
void write_coupled_output(hid_t file, const CoupledRunReport& r, const Fluid* fluid);
// Restores /fluid of a state file into fluid if present (returns false otherwise).
bool read_fluid_state(const std::string& path, Fluid& fluid);

// Checkpoint extras (beyond write_coupled_output): /checkpoint with the loop state, the coupling's
// per-disk forces, the fluid's previous porosity and the fingerprint.
void write_checkpoint_extras(hid_t file, const CoupledRunReport& r, const DemSystem& sys, const Fluid* fluid,
                             const std::string& fingerprint);
// Reads a checkpoint written by shake-couple: history, frames and loop state into rep, the
// per-disk forces into sys.external and the fluid's previous porosity. Refuses (InputError) a
// file that is not a complete checkpoint or whose fingerprint differs.
void read_checkpoint(const std::string& path, CoupledRunReport& rep, DemSystem& sys, Fluid* fluid,
                     const std::string& fingerprint);

}  // namespace mhslide
