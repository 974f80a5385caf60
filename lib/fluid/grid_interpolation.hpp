#pragma once
// Bilinear interpolation of a face field of the MAC grid, in grid coordinates (ai, aj) measured in
// cells from the field's first node; clamped to the field's extent. The one home of the formula:
// Fluid::velocity_at and the coupling's per-disk fluid velocity both use it.
#include <algorithm>

namespace mhslide {

// f: ni x nj nodes, row-major (index j ni + i).
inline double bilinear_on_grid(const double* f, long ni, long nj, double ai, double aj) {
  ai = std::clamp(ai, 0.0, static_cast<double>(ni - 1));
  aj = std::clamp(aj, 0.0, static_cast<double>(nj - 1));
  const long i0 = std::min(static_cast<long>(ai), ni - 2 < 0 ? 0 : ni - 2);
  const long j0 = std::min(static_cast<long>(aj), nj - 2 < 0 ? 0 : nj - 2);
  const double wa = ai - i0, wb = aj - j0;
  const double* row0 = f + j0 * ni + i0;
  const double* row1 = row0 + ni;
  return (1 - wa) * (1 - wb) * row0[0] + wa * (1 - wb) * row0[1] + (1 - wa) * wb * row1[0] + wa * wb * row1[1];
}

}  // namespace mhslide
