#pragma once
// Steps 3 and 4 of the study (docs/physics.md section 7): bonds installed at the contacts, gravity
// ramped to a target with static buoyancy, relaxation to equilibrium.
//   from a carve-slope state: contact bonds on every touching disk pair, then the ramp (500 g);
//   from a consolidate state: MH bonds replace the bonds between zone-1 disks, then the ramp (1000 g).
#include <hdf5.h>

#include <functional>
#include <string>
#include <vector>

#include "fluid/sea_water.hpp"
#include "integrate/equilibrium.hpp"
#include "io/state_file.hpp"
#include "scene/bonding.hpp"
#include "scene/slope.hpp"

namespace mhslide {

struct ConsolidateParams {
  double target_gravity = 1000 * 9.81;  // m/s^2
  double ramp_time = 0.05;              // s (model) for the gravity ramp
  double local_damping = 0.7;
  bool static_buoyancy = true;
  double fluid_density = sea_water::kDensity;            // kg/m^3 at the sea surface
  double bulk_modulus = sea_water::kBulkModulus;         // Pa
  double surface_pressure = sea_water::kSurfacePressure;  // Pa at the sea surface
  double scale_N = 1000.0;              // centrifuge factor: prototype depth = N x model depth
  ContactBondParams contact_bond;
  // The surface layer above the MH zone (disks less than the slope's mh_top_depth below the
  // surface) may take its own contact-bond strength, normal and shear (N/m; < 0: contact_bond's).
  // docs/calibration.md: the deep ground needs a strong bond for the 45-degree face to stand at
  // 1000 g, while the surface layer that slides in the study stands with a weak one.
  double surface_contact_bond_strength = -1.0;
  MhBondParams mh;
  bool install_mh = false;              // set from the input's stage
  EquilibriumCriterion equilibrium;
  long history_interval = 500;          // steps between /history rows
  // The face after the MH (1000 g) stage is checked against /slope's slope_angle within this
  // (degrees; a warning outside it; docs/physics.md 13.4).
  double face_angle_tolerance = 1.5;
  // Checkpoints (docs/shaking.md, "Checkpoints and resuming"): every checkpoint_minutes of wall
  // time (0: none) and, for tests, whenever the stage's step count passes a multiple of
  // checkpoint_every_steps (0: off); only at a /history row, never after the last ramp chunk or
  // the check that ends the relaxation.
  double checkpoint_minutes = 10.0;
  long checkpoint_every_steps = 0;
};

struct ZoneBondCounts {
  std::size_t contact_bonds[2] = {0, 0};  // zone 0 (ground), zone 1 (MH layer); a bond is in zone 1 if both disks are
  std::size_t mh_bonds[2] = {0, 0};
};

struct ConsolidateReport {
  BondInstallReport installed;
  ZoneBondCounts before, after;
  std::size_t breaks_contact = 0, breaks_mh = 0;  // during the stage
  double crest_settlement = 0;   // m, mean downward displacement of the crest surface disks
  double mean_settlement = 0;    // m, of all disks
  double face_angle = 0;         // degrees, after (measure_face_angle: d50 columns, carved heights' 20-80 %)
  double face_angle_surface_fit = 0;  // degrees, after (fit_surface_face_angle: the acceptance check's fit)
  double target_face_angle = 0;  // degrees, /slope's slope_angle
  double crest_surface = 0, toe_surface = 0;  // m above the base, after (measure_crest_toe_surface)
  // m, downward since the carve's relaxation (NaN for a carve file that did not record its surface)
  double crest_settlement_since_carve = NAN, toe_settlement_since_carve = NAN;
  std::vector<double> h_time, h_gravity, h_ratio, h_speed, h_breaks;
  long steps = 0;
};

// The stage's own state at a checkpoint: with the system's state file (particles, contacts with
// their history, bonds, breaks, walls, time, gravity, /state) it is all the rest of the run depends
// on, so a run resumed from it ends bit for bit as an uninterrupted one (same thread count).
struct ConsolidateCheckpoint {
  enum Phase : int64_t { ramp = 0, relax = 1 };
  Phase phase = ramp;
  uint64_t steps_done = 0;      // steps of the phase done
  uint64_t ramp_steps = 0;
  double gravity_start = 0;     // g0 of the ramp, m/s^2
  uint64_t breaks_at_start = 0;
  std::vector<uint64_t> id0;    // the disks' ids and heights after the bonds were installed (settlement)
  std::vector<double> y0;
  ConsolidateReport report;     // installed, before and the histories so far
};

// on_checkpoint, if set, is called at each checkpoint (see ConsolidateParams) with the system in
// the checkpoint's state; resume, if given, skips the bond installation and continues its phase
// (sys read from the checkpoint's state file, with its dt, and initialized).
ConsolidateReport run_consolidate(DemSystem& sys, const SlopeGeometry& g, const ConsolidateParams& p,
                                  const std::function<void(const ConsolidateCheckpoint&)>& on_checkpoint = {},
                                  const ConsolidateCheckpoint* resume = nullptr);
// /checkpoint of a consolidate checkpoint (the tool adds the fingerprint attribute).
void write_consolidate_checkpoint(hid_t file, const ConsolidateCheckpoint& c);
ConsolidateCheckpoint read_consolidate_checkpoint(const std::string& path);
ZoneBondCounts count_bonds(const DemSystem& sys);
// Temperature (Eq 10) and hydrostatic pore pressure at a point of the slope.
std::pair<double, double> slope_bond_environment(const SlopeGeometry& g, const ConsolidateParams& p, double x, double y);
void write_consolidate_report(hid_t file, const ConsolidateReport& r);
// One line: the face by both measures against the target, the crest and toe surfaces and their
// settlements since the carve.
std::string face_report_line(const ConsolidateReport& r);

// Resuming: sys, g and restored from the checkpoint, which must carry this run's fingerprint (its
// time step kept, so the run continues bit for bit).
void resume_consolidate(const std::string& checkpoint_path, const std::string& fingerprint, long threads,
                        const DemSettings& settings, DemSystem& sys, SlopeGeometry& g, ConsolidateCheckpoint& restored);
// Writes the checkpoint state file (stage consolidate-checkpoint, stamped with the fingerprint).
void write_consolidate_checkpoint_file(const std::string& checkpoint_path, const DemSystem& sys, const SlopeGeometry& g,
                                       const ConsolidateCheckpoint& c, double scale_N,
                                       const std::vector<ProvenanceEntry>& provenance, const std::string& fingerprint,
                                       long threads);
// The stage's report on stderr (settlement, face, bonds; the overlap warning above 0.1 of a radius).
void print_consolidate_report(const DemSystem& sys, const ConsolidateReport& rep, const ConsolidateParams& p, double saturation_percent);

}  // namespace mhslide
