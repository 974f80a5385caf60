#pragma once
// Particle size distribution of the study (docs/physics.md section 7, "PSD"): n classes over
// [d_min, d_max]; the cumulative area (mass) passing is piecewise linear, 0 at d_min, 50 % at d50,
// 100 % at d_max. Each class is represented by its mid diameter; classes are drawn by number
// fraction (area fraction / d^2), so the assembly's area fractions follow the curve.
#include <vector>

#include "core/random.hpp"

namespace mhslide {

struct SizeDistribution {
  double d_min = 0.006;  // m
  double d50 = 0.0076;   // m
  double d_max = 0.009;  // m
  long classes = 10;

  void validate() const;  // InputError on d_min > d50, d50 > d_max, classes < 1
  double area_passing(double d) const;  // cumulative area fraction passing d
  std::vector<double> class_diameters() const;
  std::vector<double> class_area_fractions() const;
  std::vector<double> class_number_fractions() const;
  double mean_disk_area() const;  // by number, m^2
  double draw_diameter(Random& rng) const;
};

}  // namespace mhslide
