#pragma once
// The slope of the study (PHYSICS.md section 7 geometry, step 2): the surface polyline, carving,
// zones and monitoring particles. Lengths are model-scale metres measured from the box base.
#include <hdf5.h>

#include <string>
#include <vector>

#include "core/vec2.hpp"
#include "integrate/dem_system.hpp"

namespace mhslide {

struct SlopeParams {
  double crest_height = 2.2;      // m above the base (crest 1000 m deep, base 3200 m, N = 1000)
  double toe_height = 1.6;        // m (toe 1600 m deep)
  double slope_angle = 45.0;      // degrees
  double crest_plateau = 1.4;     // m from the left wall to the crest edge
  double mh_top_depth = 0.10;     // m below the surface (100 m prototype)
  double mh_bottom_depth = 0.25;  // m (250 m prototype: a 150 m thick layer)
  double monitor_a_depth = 0.10;  // m below the toe (A)
  double monitor_b_depth = 0.20;  // m below the toe (B)
  long monitor_count = 10;        // disks averaged at A and at B
  double monitor_cd_depth = 1.0;  // C and D: depth below the face in d50
  double sea_level = 3.2;         // m above the base (the top of the fluid domain)
};

// The surface as a polyline from the left wall to the right wall.
struct SlopeGeometry {
  std::vector<Vec2> profile;
  SlopeParams params;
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
// equilibrium criterion is applied (PHYSICS.md section 7 step 2-3). Returns the last measures.
StepMeasures relax_carved_slope(DemSystem& sys, double crossings, double local_damping, uint64_t* steps_run = nullptr);

// Removes disks above the surface, tags zones and monitors (sys must be initialized).
CarveReport carve_slope(DemSystem& sys, const SlopeGeometry& g);
// Angle of the face fitted to the highest disk of each d50-wide column between 20 and 80 % of its height.
double measure_face_angle(const ParticleStore& p, const SlopeGeometry& g);

void write_slope(hid_t file, const SlopeGeometry& g);
// Reads /slope of a state file (InputError naming the file if absent).
SlopeGeometry read_slope(const std::string& path);

}  // namespace mhslide
