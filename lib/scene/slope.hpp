#pragma once
// The slope of the study (docs/physics.md section 7 geometry, step 2): the surface polyline, carving,
// zones and monitoring particles. Lengths are model-scale metres measured from the box base.
#include <hdf5.h>

#include <cmath>
#include <string>
#include <vector>

#include "core/vec2.hpp"
#include "fluid/sea_water.hpp"
#include "integrate/dem_system.hpp"

namespace mhslide {

struct SlopeParams {
  double crest_height = 2.2;      // m above the base (crest 1000 m deep, base 3200 m, N = 1000)
  double toe_height = 1.6;        // m (toe 1600 m deep)
  double slope_angle = 45.0;      // degrees: the face wanted after the final (1000 g) consolidation
  double carve_angle = 0.0;       // degrees the face is carved at (0: slope_angle, no compensation)
  double crest_plateau = 1.4;     // m from the left wall to the crest edge
  double mh_top_depth = 0.10;     // m below the surface (100 m prototype)
  double mh_bottom_depth = 0.25;  // m (250 m prototype: a 150 m thick layer)
  double monitor_a_depth = 0.10;  // m below the toe (A)
  double monitor_b_depth = 0.20;  // m below the toe (B)
  long monitor_count = 10;        // disks averaged at A and at B
  double monitor_cd_depth = 1.0;  // C and D: depth below the face in d50
  double sea_level = 3.2;         // m above the base (the top of the fluid domain)
  double carved_angle() const { return carve_angle > 0 ? carve_angle : slope_angle; }
};

// How the carve anticipated the settlement of the consolidation stages (docs/physics.md 13.4), as
// recorded in /slope; files older than carve_compensation read as "off" with nothing recorded.
struct CarveRecord {
  bool recorded = false;              // false: a file from before carve_compensation
  std::string compensation = "off";   // off | one-d | <degrees>
  double settlement_difference = 0;   // m, ds of one-d (0 otherwise)
  double constrained_modulus = 0;     // Pa, M of one-d (0 otherwise)
  double submerged_unit_weight = 0;   // N/m^3, gamma' of one-d (0 otherwise)
  double crest_surface = NAN, toe_surface = NAN;  // m, measured after the carve's relaxation
};

// carve-slope's procedure beyond the geometry. The carved face is not stable without cement, so
// no equilibrium criterion can be met before consolidate bonds it (docs/physics.md section 7 step
// 3): the relaxation releases the carved body's unloading over a fixed number of elastic wave
// crossings of the box (c = d50 sqrt(K_n / m_50)). The one-d estimate's inputs (docs/physics.md
// 13.4): M, the secant 1-D modulus of the Table 1 packing from the carve to 1000 g, back-computed
// from the demo's crest and toe settlements (docs/models.md, "Carving"; it scales with
// normal_stiffness, not with d50), the final gravity and the pore fluid's density.
struct CarveOptions {
  double relax_crossings = 1.0;
  double local_damping = 0.7;
  std::string compensation = "off";   // off | one-d | <degrees>
  double constrained_modulus = 2.7e8;  // Pa
  double final_gravity = 1000 * 9.81;  // m/s^2
  double fluid_density = sea_water::kDensity;  // kg/m^3
};

// carve_compensation = off | one-d | <degrees> (docs/physics.md 13.4).
struct CarveCompensation {
  enum class Kind { off, one_d, fixed_angle };
  Kind kind = Kind::off;
  double angle = 0;  // degrees, for fixed_angle
};
// Parses carve_compensation; InputError naming the accepted forms otherwise.
CarveCompensation parse_carve_compensation(const std::string& text);
// gamma' = (rho_s - rho_f)(1 - n) g: submerged unit weight of a packing of porosity n (N/m^3).
double submerged_unit_weight(double solid_density, double fluid_density, double porosity, double gravity);
// ds = gamma' (H_c^2 - H_t^2) / (2 M): the crest column's 1-D self-weight compression
// (gamma' H^2 / (2M) for a column of height H) less the toe column's (m).
double one_d_settlement_difference(double crest_column, double toe_column, double submerged_unit_weight,
                                   double constrained_modulus);
// atan((H + ds) / L) with L = H / tan(target): the carve angle whose face, after the crest has
// settled ds more than the toe, stands at the target to first order in ds/H (degrees).
double one_d_carve_angle(double face_height, double target_angle, double settlement_difference);

// The surface as a polyline from the left wall to the right wall.
struct SlopeGeometry {
  std::vector<Vec2> profile;
  SlopeParams params;
  CarveRecord carve;
  double x_left = 0, x_right = 0;
  Vec2 toe() const { return profile.size() >= 3 ? profile[2] : Vec2{}; }
  Vec2 crest() const { return profile.size() >= 2 ? profile[1] : Vec2{}; }
  double surface_height(double x) const;
  double depth_below_surface(Vec2 p) const;  // distance to the polyline (>0 below it)
};

SlopeGeometry make_slope(const SlopeParams& p, double x_left, double x_right);
void validate(const SlopeParams& p, double box_width);

struct CarveReport {
  std::size_t removed = 0, kept = 0, zone1 = 0;
  std::vector<uint64_t> monitor_ids[4];  // A, B, C, D
  double measured_face_angle = 0;        // degrees, from the top disks of the face
  double zone1_top_depth = 0, zone1_bottom_depth = 0;  // m, measured
};

// The box's inner x range from its left and right walls (InputError naming the file if absent).
void box_x_range(const DemSystem& sys, const std::string& source, double& x0, double& x1);
// Releases the unloading of the carved body: `crossings` elastic wave crossings of the box
// (wave speed d50 sqrt(K_n/m_50)) with local damping; the uncemented face is not stable, so no
// equilibrium criterion is applied (docs/physics.md section 7 step 2-3). Returns the last measures.
StepMeasures relax_carved_slope(DemSystem& sys, double crossings, double local_damping, uint64_t* steps_run = nullptr);

// Sets sp.carve_angle as carve_compensation asks (one-d: gamma' from the deposit's own solid density
// and its porosity below the toe, away from the walls) and returns the carve record; prints the
// estimate's inputs and the angle.
CarveRecord compensate_carve(const DemSystem& sys, SlopeParams& sp, const CarveOptions& o, double x_left, double x_right);

// Removes disks above the surface, tags zones and monitors (sys must be initialized).
CarveReport carve_slope(DemSystem& sys, const SlopeGeometry& g);
// Angle of the face fitted to the highest disk of each d50-wide column between 20 and 80 % of its height.
double measure_face_angle(const ParticleStore& p, const SlopeGeometry& g);
// The acceptance check's surface fit (check_consolidate.py surface_angle), without the geometry:
// the highest disk of each 2 d50-wide bin across the box, a linear fit through those between 20
// and 80 % of the way from the 5th to the 95th percentile of their heights (degrees; 0 if fewer
// than 4 points).
double fit_surface_face_angle(const ParticleStore& p);
// Mean surface height (top of the highest disk of each d50 column) over the middle half of the
// crest plateau and of the ground right of the toe (m above the base).
struct CrestToeSurface { double crest = 0, toe = 0; };
CrestToeSurface measure_crest_toe_surface(const ParticleStore& p, const SlopeGeometry& g);

void write_slope(hid_t file, const SlopeGeometry& g);
// Reads /slope of a state file (InputError naming the file if absent).
SlopeGeometry read_slope(const std::string& path);

}  // namespace mhslide
