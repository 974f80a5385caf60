#pragma once
// Porosity of disks read as fictitious spheres (docs/physics.md section 5): the 2D solid fraction per
// cell from the exact disk-cell overlap areas (or an n x n subsample of each disk's bounding
// square, an option), then the Xu & Yu (1997) / Hoomans (1996) mapping
//   eps_3D = 1 - (2/sqrt(pi sqrt 3)) (1 - eps_2D)^{3/2}
// which maps hexagonal close packing in 2D (0.9069 solid) to fcc in 3D (0.7405 solid).
#include <algorithm>
#include <cmath>

namespace mhslide {

inline const double kXuYuCoefficient = 2.0 / std::sqrt(3.14159265358979323846 * std::sqrt(3.0));  // 0.857383

// Area of the disk of radius r centred at the origin inside the quadrant {X <= x, Y <= y}:
//   A = int_{-r}^{x} [clamp(y, -h, h) + h] dt,  h(t) = sqrt(r^2 - t^2),
// in closed form with H(t) = (t h(t) + r^2 asin(t/r))/2, the antiderivative of h.
inline double disk_quadrant_area(double r, double x, double y) {
  if (x <= -r || y <= -r) return 0.0;
  const double xc = std::min(x, r);
  auto H = [r](double t) {
    t = std::clamp(t, -r, r);
    return 0.5 * (t * std::sqrt(std::max(0.0, r * r - t * t)) + r * r * std::asin(t / r));
  };
  const double h_left = H(-r);
  const double full = H(xc) - h_left;  // int h over [-r, xc]
  if (y >= r) return 2.0 * full;
  const double s = std::sqrt(std::max(0.0, r * r - y * y));  // |t| < s: the chord at height y cuts the disk
  const double inner = std::max(0.0, std::min(s, xc) + s);     // length of [-s, s] within [-r, xc]
  const double outer = (H(std::min(-s, xc)) - h_left) + (xc > s ? H(xc) - H(s) : 0.0);
  return full + y * inner + (y > 0 ? outer : -outer);
}

// Exact area of the disk (cx, cy, r) inside the rectangle [x0, x1] x [y0, y1].
inline double disk_rectangle_overlap(double cx, double cy, double r, double x0, double x1, double y0, double y1) {
  return disk_quadrant_area(r, x1 - cx, y1 - cy) - disk_quadrant_area(r, x0 - cx, y1 - cy) -
         disk_quadrant_area(r, x1 - cx, y0 - cy) + disk_quadrant_area(r, x0 - cx, y0 - cy);
}

// Area of the disk of radius r beyond a chord at distance h >= 0 from its centre (the circular
// segment r^2 acos(h/r) - h sqrt(r^2 - h^2); 0 for h >= r). Computed directly, not as the
// difference of two large areas, so that a thin sliver keeps its relative accuracy.
inline double disk_cap_area(double r, double h) {
  if (h >= r) return 0.0;
  h = std::max(h, 0.0);
  return r * r * std::acos(h / r) - h * std::sqrt(std::max(0.0, (r - h) * (r + h)));
}

// Area of the disk of radius r centred at the origin in the half-plane {X <= a}, with the disk's
// total area `full` (the caller's pi r^2): the cap itself when a < 0, else full minus the cap.
inline double disk_half_plane_area(double r, double a, double full) {
  return a < 0.0 ? disk_cap_area(r, -a) : full - disk_cap_area(r, a);
}

inline double porosity_3d_from_2d(double eps_2d) {
  const double solid = std::max(0.0, 1.0 - eps_2d);
  return 1.0 - kXuYuCoefficient * solid * std::sqrt(solid);
}

}  // namespace mhslide
