#include "particles/overlap_check.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <utility>
#include <vector>

namespace mhslide {

DeepOverlap find_deep_overlap(const ParticleStore& p, double share) {
  DeepOverlap out;
  const std::size_t n = p.size();
  if (n < 2) return out;
  double r_max = 0, x_min = p.x[0], y_min = p.y[0];
  for (std::size_t i = 0; i < n; ++i) {
    r_max = std::max(r_max, p.radius[i]);
    x_min = std::min(x_min, p.x[i]);
    y_min = std::min(y_min, p.y[i]);
  }
  const double h = 2 * r_max;
  const auto cell_of = [&](std::size_t i) {
    return std::pair<int64_t, int64_t>{static_cast<int64_t>(std::floor((p.x[i] - x_min) / h)),
                                       static_cast<int64_t>(std::floor((p.y[i] - y_min) / h))};
  };
  std::vector<std::pair<std::pair<int64_t, int64_t>, uint32_t>> keyed(n);
  for (std::size_t i = 0; i < n; ++i) keyed[i] = {cell_of(i), static_cast<uint32_t>(i)};
  std::sort(keyed.begin(), keyed.end());
  for (std::size_t i = 0; i < n; ++i) {
    const auto [cx, cy] = cell_of(i);
    for (int64_t ox = -1; ox <= 1; ++ox)
      for (int64_t oy = -1; oy <= 1; ++oy) {
        const std::pair<int64_t, int64_t> key{cx + ox, cy + oy};
        auto it = std::lower_bound(keyed.begin(), keyed.end(), std::make_pair(key, uint32_t{0}));
        for (; it != keyed.end() && it->first == key; ++it) {
          const std::size_t j = it->second;
          if (j <= i) continue;
          const double dx = p.x[j] - p.x[i], dy = p.y[j] - p.y[i], rs = p.radius[i] + p.radius[j];
          const double d2 = dx * dx + dy * dy;
          if (d2 >= rs * rs) continue;
          const double ratio = (rs - std::sqrt(d2)) / std::min(p.radius[i], p.radius[j]);
          if (ratio > share) return {true, i, j, ratio};
        }
      }
  }
  return out;
}

}  // namespace mhslide
