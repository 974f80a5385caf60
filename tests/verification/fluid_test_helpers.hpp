#pragma once
// Helpers shared by the fluid and hard-case verification tests: a small fluid grid of Table 1's
// water, and a guard that runs the fluid's OpenMP loops on one thread for the test's lifetime.
#ifdef _OPENMP
#include <omp.h>
#endif

#include "fluid/fluid.hpp"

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

}  // namespace mhslide::testing
