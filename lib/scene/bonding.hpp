#pragma once
// Installing bonds on an assembly (docs/physics.md sections 2-3, section 7 steps 3-4). A bond
// installed on a loaded contact keeps its current forces; one installed across a small gap starts
// unloaded.
#include <functional>
#include <utility>

#include "contact/mh_bond.hpp"
#include "integrate/dem_system.hpp"

namespace mhslide {

struct ContactBondParams {
  double normal_strength = 1000.0;  // N/m, tension (seed: 1 kN/m)
  double shear_strength = 1000.0;   // N/m
};

struct MhBondParams {
  double saturation = 0.25;        // S_MH, fraction (0.25 = 25 %)
  MhWidthParams width;
  MhStrengthParams strength;
  MhTemperatureParams temperature;
  MhEnvelopeParams envelope;
  double max_gap_ratio = 0.05;     // bond contacts whose gap <= max_gap_ratio * d50
  double stiffness_exponent = 0.0; // m_b in K_n^b = K_n (B/B_ref)^m_b
  double reference_width = 0.0;    // B_ref, m (0: the width of a d50 pair at this saturation)
  double strain_rate = 1.0;        // %/min (prototype) entering Eq 1; 1 = the reference rate
};

// Which disk pairs to bond (indices into the particle store).
using PairFilter = std::function<bool(uint32_t i, uint32_t j)>;
// Temperature (K) and pore pressure sigma_w (Pa) at a point (model coordinates).
using BondEnvironment = std::function<std::pair<double, double>(double x, double y)>;

struct BondInstallReport {
  std::size_t installed = 0;  // new bonds
  std::size_t replaced = 0;   // contact bonds turned into MH bonds
  double mean_width = 0, mean_compressive_strength = 0, mean_q_max = 0;
};

// Contact bonds on every touching disk-disk contact the filter accepts (walls are not bonded).
BondInstallReport install_contact_bonds(DemSystem& sys, const ContactBondParams& p, const PairFilter& filter);
// MH bonds on the accepted disk-disk pairs within the gap limit, replacing contact bonds there.
BondInstallReport install_mh_bonds(DemSystem& sys, const MhBondParams& p, const PairFilter& filter,
                                   const BondEnvironment& env);

double median_diameter(const ParticleStore& p);
double mean_disk_area(const ParticleStore& p);

}  // namespace mhslide
