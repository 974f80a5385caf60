#pragma once
// Biaxial calibration of the MH bond (docs/physics.md section 8; seed Fig 12, Eq 11-12; docs/biaxial.md).
//
// One rectangular specimen (UCM deposition without gravity, docs/physics.md section 7 step 1) between
// four frictionless rigid walls is consolidated isotropically by servo walls to the bonding stress.
// For every MH saturation S a copy of it gets MH bonds on all its disk-disk contacts (S = 0: none),
// is consolidated to sigma'_3 and then tested twice, each test on its own copy:
//   drained monotonic: lateral servo at sigma'_3, axial strain at constant rate to the target;
//   undrained cyclic: constant area (the 2D undrained condition, the lateral walls follow
//     W = A_0/H), deviator q(t) = q_0 + q_a sin(2 pi t/T) by an axial servo, in a compressed
//     period T; Delta u = sigma'_3,0 - sigma'_3; per cycle E_d (Eq 11) and lambda_d (Eq 12).
// Servo walls: v = G (sigma_meas - sigma_target) outward, G = alpha L/(K_n N_c dt) (docs/physics.md 8),
// plus an integral term (the wall's steady velocity in a test), capped at a speed.
// Stresses are measured from the wall reactions and, independently, by the Love-Weber average of
// the contact forces; both are averaged over each sampling interval.
#include <hdf5.h>

#include <cstddef>
#include <string>
#include <vector>

#include "integrate/dem_system.hpp"
#include "particles/size_distribution.hpp"
#include "scene/bonding.hpp"

namespace mhslide {

// ---- Loop measures (study Eq 11-12, docs/physics.md section 8) ---------------------------------------
// |signed area| of the closed polygon (x_k, y_k) (the last vertex joins the first): the shoelace
// formula A = |sum_k (x_k y_{k+1} - x_{k+1} y_k)| / 2.
double shoelace_area(const std::vector<double>& x, const std::vector<double>& y);

struct LoopMeasures {
  double q_up = 0, q_low = 0;      // largest and smallest deviator of the loop, Pa
  double eps_up = 0, eps_low = 0;  // axial strain at those two points
  double E_d = 0;                  // Eq 11: (q_up - q_low)/(eps_up - eps_low), Pa
  double loop_area = 0;            // A_L (shoelace), Pa
  double triangle_area = 0;        // A_T = (q_up - q_low)(eps_up - eps_low)/8, Pa
  double damping_ratio = 0;        // Eq 12: A_L/(4 pi A_T)
};
// The measures of one loop given as samples (eps_1, q) around it.
LoopMeasures loop_measures(const std::vector<double>& eps, const std::vector<double>& q);

// ---- Parameters -------------------------------------------------------------------------------
struct BiaxialSpecimenParams {
  double width = 0.25;   // m (docs/physics.md 8: 0.25 x 0.5 m)
  double height = 0.5;   // m
  SizeDistribution psd;  // the study's PSD (6-9 mm, d50 7.6 mm)
  double density = 2600.0;
  double target_void_ratio = 0.27;
  long layers = 5;
  double undercompaction_ratio = 0.10;
  long seed = 1;
  double compaction_friction = 0.3;  // as the deposit stage (docs/calibration.md)
};

struct ServoParams {
  double alpha = 0.5;            // docs/physics.md 8 [R: PFC practice]
  double integral_steps = 400;   // integral time of the servo in steps (0: proportional only)
  double max_speed = 1.0;        // m/s, cap of a wall's speed
  long contact_count_interval = 20;  // steps between recounts of the wall contacts N_c
};

struct BiaxialParams {
  BiaxialSpecimenParams specimen;
  ServoParams servo;
  std::vector<double> saturations{0.0, 0.25, 0.30, 0.40, 0.50};  // fractions
  double bonding_stress = 0.5e6;     // Pa, isotropic effective stress at which the bonds are installed
  double confining_stress = 1.0e6;   // Pa, sigma'_3
  double temperature = 283.0;        // K
  double back_pressure = 10.0e6;     // Pa, sigma_w in Eq 1-2
  MhBondParams mh;                   // saturation is set per run
  double reference_saturation = 0.0; // fraction: B_ref of the bond stiffness law is the d50-pair width at it (0: each run's own)
  // Isotropic consolidation (to the bonding stress, then to sigma'_3).
  double consolidation_local_damping = 0.7;
  double consolidation_tolerance = 0.005;    // |sigma - target|/target of both wall pairs
  double consolidation_ratio = 1e-3;         // mean unbalanced / mean contact force
  long consolidation_max_steps = 400000;
  long check_interval = 200;                 // steps
  // Drained monotonic test.
  double strain_target = 0.15;
  double axial_strain_rate = 0.0;    // 1/s; 0: from inertial_number at sigma'_3
  double inertial_number = 1e-3;     // I = eps_dot d50 sqrt(rho_s/p) aimed at (p = sigma'_3 for the rate)
  double drained_local_damping = 0.0;  // local damping in the drained test (0: only the contact dashpots)
  long drained_samples = 1500;
  double residual_window = 0.02;     // residual q: mean over the last this much axial strain
  double ramp_fraction = 0.02;       // of the drained steps over which the axial speed ramps up
  double early_strain = 0.01;        // the "early" servo and stress measures stop here (or at the peak)
  // Undrained cyclic test.
  double cyclic_amplitude = 0.6e6;   // Pa
  double frequency = 1.0 / 36.0;     // Hz, nominal (the study's)
  double time_compression = 1000.0;  // compressed period = 1/(frequency time_compression)
  long cycles = 10;
  long samples_per_cycle = 200;
  double cyclic_local_damping = 0.0;   // local damping in the cyclic test (0: the loops see only the contacts)
  double cyclic_servo_alpha = 0.05;    // alpha of the deviator servo (gentle: see run_cyclic_test)
  double cyclic_servo_filter_steps = 50;  // time constant (steps) of the filter on the servo's q
  double period_check_factor = 2.0;  // the check runs at this many times the compressed period
  long period_check_cycles = 3;      // 0: no check
  double period_check_saturation = -1.0;  // fraction; < 0: the highest saturation of the sweep
  double liquefaction_ratio = 0.05;  // the cyclic test stops once sigma'_3 < this x sigma'_3,0
};

void validate(const BiaxialParams& p);
// The saturation list "0,25,30,40,50" (percent) as fractions; InputError on anything else.
std::vector<double> parse_saturation_list(const std::string& text);
// Group name of a saturation: S00, S25, S100, S27p5.
std::string saturation_group_name(double saturation_fraction);

// ---- Specimen -------------------------------------------------------------------------------
enum BiaxialWallIndex : std::size_t { kWallBottom = 0, kWallLeft = 1, kWallRight = 2, kWallTop = 3 };

// UCM deposition without gravity in a box of the specimen's size (run_deposit), then the walls.
void make_biaxial_specimen(DemSystem& sys, const BiaxialSpecimenParams& p);
// A specimen cut from a deposit already in sys: the disks lying wholly inside a width x height
// window at the bottom centre of the deposit (clipped to the deposit), contact history dropped.
void cut_biaxial_specimen(DemSystem& sys, const BiaxialSpecimenParams& p);
// Four frictionless walls at the disks' extents (bottom, left, right, top, in this order), long
// enough for any strain of the tests.
void set_biaxial_walls(DemSystem& sys);

// Stresses (compression positive) and size of the specimen now.
struct BiaxialStress {
  double height = 0, width = 0;    // m, between the wall lines
  double sigma_1 = 0, sigma_3 = 0; // Pa, from the wall reactions (axial = y, lateral = x)
  double sigma_1_lw = 0, sigma_3_lw = 0;  // Pa, Love-Weber average over the area W H
  double q() const { return sigma_1 - sigma_3; }
};
BiaxialStress biaxial_stress(const DemSystem& sys);
double specimen_void_ratio(const DemSystem& sys);  // W H / solid area - 1
// Stops the disks that touch nothing (no overlap, no intact bond, no wall): without gravity a
// rattler kicked during consolidation would fly about its cage for ever (local damping acts only
// on forces) and its collisions would add noise to loops whose true area is small. Returns how many.
std::size_t quiet_rattlers(DemSystem& sys);

// ---- Results ----------------------------------------------------------------------------------
struct ConsolidationResult {
  long steps = 0;
  double sigma_1 = 0, sigma_3 = 0, void_ratio = 0, unbalanced_ratio = 0;
  std::size_t rattlers = 0;  // disks without a contact, stopped at the end (see quiet_rattlers)
};

struct DrainedResult {
  std::vector<double> eps_1, eps_3, eps_v, q, sigma_1, sigma_3, sigma_1_lw, sigma_3_lw, inertial_number;
  double peak_q = 0, eps_at_peak = 0, residual_q = 0;
  double strain_rate = 0;              // 1/s
  double inertial_number_max = 0;      // over the samples, with p = (sigma_1 + sigma_3)/2
  // Over the samples (interval means): |LW - wall|/wall, the worse of sigma_1 and sigma_3, and
  // |sigma_3 - target|/target; mean, 95th percentile, maximum, and the maximum over the early
  // part of the test, up to eps_1 = min(early_strain, strain at the peak), before bonds break in
  // avalanches or an unbonded specimen starts to slip.
  double stress_agreement_mean = 0, stress_agreement_p95 = 0, stress_agreement_max = 0, stress_agreement_early = 0;
  double servo_error_mean = 0, servo_error_p95 = 0, servo_error_max = 0, servo_error_early = 0;
  double modulus_at_amplitude = 0;     // secant q/eps_1 where q first reaches the cyclic amplitude, Pa
  double bond_strain_rate = 0;         // %/min entering Eq 1
  std::size_t bonds_before = 0, bonds_after = 0;
  long steps = 0;
  double seconds = 0;                  // wall-clock
};

struct CyclicResult {
  std::vector<double> time, eps_1, eps_3, q, q_target, sigma_3, excess_pore_pressure;  // samples
  std::vector<LoopMeasures> loops;     // per complete cycle
  std::vector<double> cycle_excess_pore_pressure;  // Delta u at the end of each cycle, Pa
  double period = 0;                   // compressed period (model s)
  double sigma_3_initial = 0, q_initial = 0;
  double area_error_max = 0;           // max |W H - A_0|/A_0 over every step
  double stress_agreement_mean = 0, stress_agreement_p95 = 0, stress_agreement_max = 0;
  double q_tracking_error_max = 0;     // max |q - q_target| / q_a over the samples
  double bond_strain_rate = 0;         // %/min (nominal) entering Eq 1
  double wave_crossings = 0;           // compressed period x wave speed / height (wave speed from E_d)
  bool liquefied = false;              // stopped at sigma'_3 < liquefaction_ratio x sigma'_3,0
  std::size_t bonds_before = 0, bonds_after = 0;
  long steps = 0;
  double seconds = 0;
};

struct SaturationRun {
  double saturation = 0;  // fraction
  BondInstallReport bonds;
  double reference_width = 0;  // B_ref of the bond stiffness, m
  ConsolidationResult consolidation;
  DrainedResult drained;
  CyclicResult cyclic;
  bool period_checked = false;
  CyclicResult check;                 // the run at period_check_factor x period
  double period_check_difference = 0; // |E_d(check) - E_d(main)|/E_d(main), mean of cycles 2..n
  double period_check_damping_ratio = 0;  // lambda_d(check)/lambda_d(main), the same cycles
};

struct BiaxialReport {
  std::size_t disks = 0;
  double d50 = 0, dt = 0, solid_area = 0;
  ConsolidationResult bonding_state;  // the shared specimen at the bonding stress
  std::vector<SaturationRun> runs;
  double seconds = 0;
};

// ---- Procedures -------------------------------------------------------------------------------
// Isotropic servo consolidation of the specimen in sys to target (Pa); RunError if it does not
// converge within the step budget.
ConsolidationResult consolidate_isotropic(DemSystem& sys, double target, const BiaxialParams& p,
                                          const std::string& label);
// Recomputes the MH bond strengths for the Eq 1 rate (%/min), keeping each bond's width.
void set_mh_bond_rate(DemSystem& sys, const BiaxialParams& p, double rate_percent_per_min);
DrainedResult run_drained_test(DemSystem& sys, const BiaxialParams& p, const std::string& label);
// feedforward_modulus (Pa, 0: none): the q-eps_1 modulus the feed-forward wall speed assumes.
CyclicResult run_cyclic_test(DemSystem& sys, const BiaxialParams& p, double period, long cycles,
                             double feedforward_modulus, const std::string& label);
// The whole procedure on the specimen in sys (walls set, sys initialized): sys is left at the
// bonding stress (the shared specimen), each saturation ran on copies.
BiaxialReport run_biaxial(DemSystem& sys, const BiaxialParams& p);

// /results/S<nn> groups and attributes (docs/state-format.md).
void write_biaxial_results(hid_t file, const BiaxialReport& r, const BiaxialParams& p);
// CSV tables, gnuplot scripts and (with gnuplot on the PATH) PNG figures in folder; returns the
// number of figures rendered.
int write_biaxial_figures(const std::string& folder, const BiaxialReport& r, const BiaxialParams& p);

// Mean of v[first..last] (0-based, clipped to v's size); NaN if empty.
double mean_of_range(const std::vector<double>& v, std::size_t first, std::size_t last);

}  // namespace mhslide
