#pragma once
// The deepest overlap a set of disks may hold is a sanity bound on stored states (io/state_file.cpp
// refuses a file beyond it): the first pair, in index order, overlapping by more than `share` of the
// smaller radius, found with a sorted cell list of side 2 r_max (O(n log n)).
#include <cstddef>

#include "particles/particle_store.hpp"

namespace mhslide {

struct DeepOverlap {
  bool found = false;
  std::size_t i = 0, j = 0;  // indices into the store, i < j
  double ratio = 0;          // overlap / smaller radius
};
DeepOverlap find_deep_overlap(const ParticleStore& p, double share);

}  // namespace mhslide
