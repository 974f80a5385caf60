#pragma once
// Step 1 of the study (docs/physics.md section 7): multilayer under-compaction (UCM, Jiang, Konrad &
// Leroueil 2003) of a polydisperse disk assembly in a rectangular box under gravity. Each of n_L
// layers holds the solid area of a final thickness H/n_L at the target void ratio e_t; it is
// generated loose above the previous layer and pressed by a servo piston to e_i = e_t (1 + U_i),
// U_i = U_1 (n_L - i)/(n_L - 1), so lower layers are left looser and are densified by the
// compaction of the layers above. Then the piston is removed and the deposit relaxes to rest.
#include <hdf5.h>

#include <functional>
#include <string>
#include <vector>

#include "integrate/dem_system.hpp"
#include "particles/size_distribution.hpp"

namespace mhslide {

struct DepositParams {
  double box_width = 3.4;          // m (model scale; 3400 m prototype)
  double box_height = 2.4;         // m, wall height
  double deposit_height = 2.35;    // m, final thickness aimed at
  SizeDistribution psd;
  double density = 2600.0;         // kg/m^3 (Table 1)
  double target_void_ratio = 0.27; // e_t, planar (Table 1)
  long layers = 12;                // n_L
  double undercompaction_ratio = 0.10;  // U_1
  double gravity = 9.81;           // m/s^2 (at most 100 g)
  long seed = 1;
  double local_damping = 0.7;      // quasi-static deposition
  double compaction_friction = 0.3;     // mu while layers are generated and pressed (docs/models.md)
  double generation_area_fraction = 0.45;  // solid fraction of a freshly generated layer
  double piston_speed = 0.5;       // m/s, largest piston speed
  double piston_max_stress = 1e6;  // Pa, the piston stops pushing above this stress
  double equilibrium_ratio = 1e-3; // mean unbalanced force / mean contact force, final state
  double layer_equilibrium_ratio = 1e-2;  // the same, for ending one layer's compaction
  double equilibrium_max_speed = 1e-3;  // m/s
  // The final speed criterion tolerates at most this fraction of the disks above
  // equilibrium_max_speed (rattlers bouncing at the free surface after the piston is lifted; a
  // paper-scale deposit of 1.5e5 disks kept a few at 0.2-1 m/s while the unbalanced ratio fell to
  // 3e-7). Their number and top speed are reported. floor(fraction x N) = 0 for the demo.
  double equilibrium_rattler_fraction = 1e-4;
  // Disks deeper than this many layer thicknesses below the bottom of the layer being poured are
  // held fixed while it is poured and pressed (DemSystem::hold_below_y); the final relaxation
  // frees them all. 0: none held (every disk integrated throughout).
  double hold_depth_layers = 0.0;
  long max_steps_per_layer = 400000;
  long max_final_steps = 2000000;
  // Keep the last layer's piston as a fixed lid through the final relaxation and in the result
  // (wall "lid"); off by default. A deposit without gravity (the biaxial specimen) needs it.
  bool lid = false;
};

struct DepositReport {
  std::vector<double> layer_bottom, layer_top;  // m
  std::vector<double> layer_target_void_ratio;  // e_i at its own compaction
  std::vector<double> layer_void_ratio;         // at the end of deposit
  std::vector<long> layer_steps;
  double interior_void_ratio = 0;  // away from the walls and the free surface
  double final_unbalanced_ratio = 0, final_max_speed = 0;
  long final_fast_disks = 0;       // disks above equilibrium_max_speed when the criterion was met (rattlers)
  double mean_overlap_ratio = 0;   // mean overlap / mean radius over touching pairs
  long total_steps = 0;
};

// The deposition's own state after a completed layer: with the system's state file it is all the
// next layer depends on, so a deposit resumed from it continues as if uninterrupted.
struct DepositCheckpoint {
  long layers_done = 0;
  double base = 0;      // m, the bottom of the next layer
  uint64_t next_id = 1;
  uint64_t rng_state[4] = {0, 0, 0, 0};
  DepositReport report; // layer_* and total_steps so far
};

void validate(const DepositParams& p);
// on_layer_done, if set, is called after each layer but the last with the system in the
// checkpoint state; resume, if given, continues after its layers_done (sys read from the
// checkpoint's state file and initialized).
DepositReport run_deposit(DemSystem& sys, const DepositParams& p,
                          const std::function<void(const DepositCheckpoint&)>& on_layer_done = {},
                          const DepositCheckpoint* resume = nullptr);
void write_deposit_checkpoint(hid_t file, const DepositCheckpoint& c);
DepositCheckpoint read_deposit_checkpoint(const std::string& path);

// Void ratio of the disks whose area lies in [x0,x1]x[y0,y1], by exact-in-the-limit sampling on a
// regular grid of spacing h (area inside any disk / window area).
double planar_void_ratio_window(const ParticleStore& ps, double x0, double x1, double y0, double y1, double h);
double mean_overlap_ratio(const DemSystem& sys);

}  // namespace mhslide
