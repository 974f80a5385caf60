#pragma once
// Hysteretic (Walton-Braun type) normal spring, PHYSICS.md section 1 (seed Fig 2 concept):
// loading along K_n, unloading and reloading along K_un = K_n/s_p, with plastic overlap memory
// delta_0 = delta_max (1 - s_p). Without dashpots the restitution is sqrt(s_p).
#include <algorithm>

namespace mhslide {

struct HystereticNormalParams {
  double normal_stiffness_loading = 6e8;  // K_n, N/m (Table 1)
  double plastic_ratio = 0.6;             // s_p = K_n/K_un, 0 < s_p <= 1 (1: elastic)
  double unloading_stiffness() const { return normal_stiffness_loading / plastic_ratio; }
};

// Elastic normal force (>= 0, no attraction) for the current overlap; updates max_overlap.
inline double hysteretic_normal_force(const HystereticNormalParams& p, double overlap, double& max_overlap) {
  if (overlap <= 0.0) return 0.0;
  if (overlap >= max_overlap) {
    max_overlap = overlap;
    return p.normal_stiffness_loading * overlap;
  }
  const double plastic_overlap = max_overlap * (1.0 - p.plastic_ratio);
  return std::max(0.0, p.unloading_stiffness() * (overlap - plastic_overlap));
}

}  // namespace mhslide
