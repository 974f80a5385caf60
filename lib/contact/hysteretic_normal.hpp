#pragma once
// Hysteretic (Walton-Braun type) normal spring, docs/physics.md section 1 (seed Fig 2 concept):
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

// Elastic (recoverable) energy stored on the current branch, J/m: the unloading line through
// delta_max, K_un (delta - delta_0)^2 / 2 above delta_0 = delta_max (1 - s_p), else 0. On the
// loading branch (delta = delta_max) that is s_p K_n delta^2 / 2: the rest of the work K_n delta^2/2
// is the plastic (hysteretic) loss.
inline double hysteretic_normal_energy(const HystereticNormalParams& p, double overlap, double max_overlap) {
  if (overlap <= 0.0) return 0.0;
  const double dmax = std::max(max_overlap, overlap);
  const double e = overlap - dmax * (1.0 - p.plastic_ratio);
  return e > 0.0 ? 0.5 * p.unloading_stiffness() * e * e : 0.0;
}

// Energy dissipated by plastic loading when the overlap grows past the previous maximum, J/m:
// (1 - s_p) K_n (delta^2 - delta_max^2) / 2 (the work along K_n less the stored part). Zero on the
// unloading/reloading line.
inline double hysteretic_loading_dissipation(const HystereticNormalParams& p, double overlap,
                                             double max_overlap_before) {
  if (!(overlap > max_overlap_before) || overlap <= 0.0) return 0.0;
  const double d0 = std::max(0.0, max_overlap_before);
  return 0.5 * (1.0 - p.plastic_ratio) * p.normal_stiffness_loading * (overlap * overlap - d0 * d0);
}

}  // namespace mhslide
