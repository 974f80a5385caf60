// Exact disk-cell overlap areas of the porosity mapping (docs/physics.md section 5).
#include <catch2/catch.hpp>
#include <cmath>

#include "coupling/porosity_mapping.hpp"
#include "core/random.hpp"

using namespace mhslide;

TEST_CASE("disk-rectangle overlap areas are exact and sum to the disk area", "[unit]") {
  const double r = 0.0038, pi = 3.14159265358979323846;
  // Whole disk inside, half-planes and quarter-planes through the centre: exact fractions.
  CHECK(disk_rectangle_overlap(0, 0, r, -1, 1, -1, 1) == Approx(pi * r * r).epsilon(1e-12));
  CHECK(disk_rectangle_overlap(0, 0, r, 0, 1, -1, 1) == Approx(0.5 * pi * r * r).epsilon(1e-12));
  CHECK(disk_rectangle_overlap(0, 0, r, 0, 1, 0, 1) == Approx(0.25 * pi * r * r).epsilon(1e-12));
  CHECK(disk_rectangle_overlap(0, 0, r, 2 * r, 3 * r, -1, 1) == 0.0);
  // A circular segment cut by a vertical line at x = a: r^2 acos(a/r) - a sqrt(r^2 - a^2).
  const double a = 0.3 * r;
  CHECK(disk_rectangle_overlap(0, 0, r, a, 1, -1, 1) == Approx(r * r * std::acos(a / r) - a * std::sqrt(r * r - a * a)).epsilon(1e-12));
  // Random disks on a grid of 10 mm cells: the cell areas sum to the disk area (to round-off), and
  // agree with a fine Monte-Carlo-free sampling (1000 x 1000 midpoints, error ~ 1e-4 relative).
  Random rng(5);
  for (int k = 0; k < 20; ++k) {
    const double cx = rng.uniform(0.0, 0.01), cy = rng.uniform(0.0, 0.01);
    double sum = 0;
    for (int i = -1; i <= 1; ++i)
      for (int j = -1; j <= 1; ++j) sum += disk_rectangle_overlap(cx, cy, r, i * 0.01, (i + 1) * 0.01, j * 0.01, (j + 1) * 0.01);
    CHECK(sum == Approx(pi * r * r).epsilon(1e-12));
  }
  const double cx = 0.0071, cy = 0.0093;
  const double exact = disk_rectangle_overlap(cx, cy, r, 0.005, 0.01, 0.0, 0.01);
  const int n = 1000;
  double sampled = 0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const double x = 0.005 + (i + 0.5) * 0.005 / n, y = (j + 0.5) * 0.01 / n;
      if ((x - cx) * (x - cx) + (y - cy) * (y - cy) < r * r) sampled += 0.005 * 0.01 / (double(n) * n);
    }
  CHECK(exact == Approx(sampled).epsilon(1e-3));
}
