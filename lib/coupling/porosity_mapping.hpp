#pragma once
// Porosity of disks read as fictitious spheres (PHYSICS.md section 5): the 2D solid fraction per
// cell from disk areas (each disk's area split over the cells by an n x n subsample of its
// bounding square), then the Xu & Yu (1997) / Hoomans (1996) mapping
//   eps_3D = 1 - (2/sqrt(pi sqrt 3)) (1 - eps_2D)^{3/2}
// which maps hexagonal close packing in 2D (0.9069 solid) to fcc in 3D (0.7405 solid).
#include <cmath>

namespace mhslide {

inline constexpr double kXuYuCoefficient = 0.857398;  // 2/sqrt(pi sqrt(3))

inline double porosity_3d_from_2d(double eps_2d) {
  const double solid = std::max(0.0, 1.0 - eps_2d);
  return 1.0 - kXuYuCoefficient * solid * std::sqrt(solid);
}

}  // namespace mhslide
