#pragma once
// Rigid walls as line segments (box walls, pistons). A wall translates with a velocity set by its
// driver (fixed, servo, base motion); it does not rotate. Disk-wall contacts use the same law as
// disk-disk contacts with the disk's mass and R_bar = r_i (docs/physics.md section 1).
#include <string>
#include <vector>

#include "core/vec2.hpp"

namespace mhslide {

struct Wall {
  std::string name;   // "floor", "left", "right", "lid", "piston"
  Vec2 a, b;          // end points, m
  Vec2 velocity;      // m/s (translation)
  bool active = true; // inactive walls are skipped by contact detection
  bool frictionless = false;  // carries normal force only (biaxial platens): no shear, no rolling moment
  // Reaction accumulated over the last force evaluation: force exerted BY the disks ON the wall.
  Vec2 reaction;      // N/m
  Vec2 displacement_since_build;  // for the neighbour-list skin criterion, m
};

// Closest point of segment [a, b] to p.
inline Vec2 closest_point_on_segment(Vec2 a, Vec2 b, Vec2 p) {
  Vec2 ab = b - a;
  double len2 = dot(ab, ab);
  double s = len2 > 0 ? dot(p - a, ab) / len2 : 0.0;
  s = s < 0 ? 0 : (s > 1 ? 1 : s);
  return a + s * ab;
}

// The four walls of a rectangular box [x0, x1] x [y0, y1]; the lid is optional.
std::vector<Wall> make_box_walls(double x0, double x1, double y0, double y1, bool with_lid);

}  // namespace mhslide
