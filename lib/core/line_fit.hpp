#pragma once
// The least-squares slope dy/dx of paired samples (the face fits of scene/slope.cpp, the lock-in
// profile's travel time in scene/lockin.hpp). NaN if the x do not vary.
#include <cstddef>
#include <limits>
#include <vector>

namespace mhslide {

inline double least_squares_slope(const std::vector<double>& x, const std::vector<double>& y) {
  const std::size_t n = x.size() < y.size() ? x.size() : y.size();
  if (n == 0) return std::numeric_limits<double>::quiet_NaN();
  double mx = 0, my = 0;
  for (std::size_t k = 0; k < n; ++k) { mx += x[k]; my += y[k]; }
  mx /= n;
  my /= n;
  double sxy = 0, sxx = 0;
  for (std::size_t k = 0; k < n; ++k) { sxy += (x[k] - mx) * (y[k] - my); sxx += (x[k] - mx) * (x[k] - mx); }
  return sxx > 0 ? sxy / sxx : std::numeric_limits<double>::quiet_NaN();
}

}  // namespace mhslide
