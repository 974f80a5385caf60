#pragma once
// Helpers shared by the fluid and hard-case verification tests: a small fluid grid of Table 1's
// water, and a guard that runs the fluid's OpenMP loops on one thread for the test's lifetime.
#ifdef _OPENMP
#include <omp.h>
#endif

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "fluid/fluid.hpp"
#include "particles/particle_store.hpp"

namespace mhslide::testing {

inline FluidParams water_grid(double x0, double y0, double w, double h, long nx, long ny) {
  FluidParams p;
  p.x0 = x0;
  p.y0 = y0;
  p.width = w;
  p.height = h;
  p.nx = nx;
  p.ny = ny;
  p.properties = FluidProperties{1000.0, 1e-3};  // Table 1: 1000 kg/m^3, 1e-3 Pa s
  return p;
}

// The fluid's loops take the OpenMP default thread count (they have no thread setting of their
// own); tiny grids run one thread (on a loaded 2-core machine a two-thread step of 100 cells
// measured 200 times slower: the parallel regions' start-up costs far more than the work).
class OneOmpThread {
 public:
  OneOmpThread() {
#ifdef _OPENMP
    saved_ = omp_get_max_threads();
    omp_set_num_threads(1);
#endif
  }
  ~OneOmpThread() {
#ifdef _OPENMP
    omp_set_num_threads(saved_);
#endif
  }
  OneOmpThread(const OneOmpThread&) = delete;
  OneOmpThread& operator=(const OneOmpThread&) = delete;

 private:
  int saved_ = 1;
};

// A square lattice of touching equal disks, nxd x nyd, lower-left corner (x0, y0).
inline void add_square_lattice(ParticleStore& p, double x0, double y0, long nxd, long nyd, double d, double rho) {
  uint64_t id = p.size() + 1;
  for (long j = 0; j < nyd; ++j)
    for (long i = 0; i < nxd; ++i) p.add(id++, x0 + (i + 0.5) * d, y0 + (j + 0.5) * d, 0.5 * d, rho);
}

// A hexagonal (close-packed) block of touching equal disks, rows offset by d/2 (even rows start
// at x0 + d/2).
inline void add_hex_block(ParticleStore& p, double x0, double y0, long per_row, long rows, double d, double rho) {
  uint64_t id = p.size() + 1;
  for (long j = 0; j < rows; ++j)
    for (long i = 0; i < per_row; ++i)
      p.add(id++, x0 + (i + 0.5 + 0.5 * (j % 2)) * d, y0 + 0.5 * d + j * d * std::sqrt(3.0) / 2.0, 0.5 * d, rho);
}

inline double max_abs(const std::vector<double>& v) {
  double m = 0;
  for (double a : v) m = std::max(m, std::fabs(a));
  return m;
}

}  // namespace mhslide::testing
