#pragma once
// Steps 3 and 4 of the study (PHYSICS.md section 7): bonds installed at the contacts, gravity
// ramped to a target with static buoyancy, relaxation to equilibrium.
//   from a carve-slope state: contact bonds on every touching disk pair, then the ramp (500 g);
//   from a consolidate state: MH bonds replace the bonds between zone-1 disks, then the ramp (1000 g).
#include <hdf5.h>

#include <string>
#include <vector>

#include "integrate/equilibrium.hpp"
#include "scene/bonding.hpp"
#include "scene/slope.hpp"

namespace mhslide {

struct ConsolidateParams {
  double target_gravity = 1000 * 9.81;  // m/s^2
  double ramp_time = 0.05;              // s (model) for the gravity ramp
  double local_damping = 0.7;
  bool static_buoyancy = true;
  double fluid_density = 1000.0;        // kg/m^3 at the sea surface (Table 1)
  double bulk_modulus = 2.2e9;          // Pa
  double surface_pressure = 101325.0;   // Pa at the sea surface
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
  double face_angle = 0;         // degrees, after
  std::vector<double> h_time, h_gravity, h_ratio, h_speed, h_breaks;
  long steps = 0;
};

ConsolidateReport run_consolidate(DemSystem& sys, const SlopeGeometry& g, const ConsolidateParams& p);
ZoneBondCounts count_bonds(const DemSystem& sys);
// Temperature (Eq 10) and hydrostatic pore pressure at a point of the slope.
std::pair<double, double> slope_bond_environment(const SlopeGeometry& g, const ConsolidateParams& p, double x, double y);
void write_consolidate_report(hid_t file, const ConsolidateReport& r);

}  // namespace mhslide
