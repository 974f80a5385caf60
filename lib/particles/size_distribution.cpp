#include "particles/size_distribution.hpp"

#include <cmath>

#include "core/constants.hpp"
#include "core/error.hpp"

namespace mhslide {

void SizeDistribution::validate() const {
  if (!(d_min > 0)) throw InputError("d_min must be positive (got " + std::to_string(d_min) + " m)");
  if (!(d_min <= d50 && d50 <= d_max))
    throw InputError("the size distribution needs d_min <= d50 <= d_max (got " + std::to_string(d_min) + ", " +
                     std::to_string(d50) + ", " + std::to_string(d_max) + " m)");
  if (classes < 1) throw InputError("size_classes must be at least 1");
}

double SizeDistribution::area_passing(double d) const {
  if (d <= d_min) return 0.0;
  if (d >= d_max) return 1.0;
  if (d <= d50) return d50 > d_min ? 0.5 * (d - d_min) / (d50 - d_min) : 0.5;
  return d_max > d50 ? 0.5 + 0.5 * (d - d50) / (d_max - d50) : 1.0;
}

std::vector<double> SizeDistribution::class_diameters() const {
  std::vector<double> d(classes);
  const double w = (d_max - d_min) / static_cast<double>(classes);
  for (long k = 0; k < classes; ++k) d[k] = classes == 1 ? d50 : d_min + (k + 0.5) * w;
  return d;
}

std::vector<double> SizeDistribution::class_area_fractions() const {
  std::vector<double> a(classes);
  if (classes == 1) { a[0] = 1.0; return a; }
  const double w = (d_max - d_min) / static_cast<double>(classes);
  for (long k = 0; k < classes; ++k) a[k] = area_passing(d_min + (k + 1) * w) - area_passing(d_min + k * w);
  return a;
}

std::vector<double> SizeDistribution::class_number_fractions() const {
  auto a = class_area_fractions();
  auto d = class_diameters();
  double s = 0;
  for (long k = 0; k < classes; ++k) { a[k] /= d[k] * d[k]; s += a[k]; }
  for (auto& v : a) v /= s;
  return a;
}

double SizeDistribution::mean_disk_area() const {
  auto f = class_number_fractions();
  auto d = class_diameters();
  double s = 0;
  for (long k = 0; k < classes; ++k) s += f[k] * kPi * d[k] * d[k] / 4.0;
  return s;
}

double SizeDistribution::draw_diameter(Random& rng) const {
  auto f = class_number_fractions();
  auto d = class_diameters();
  double u = rng.uniform(), c = 0;
  for (long k = 0; k < classes; ++k) {
    c += f[k];
    if (u < c) return d[k];
  }
  return d.back();
}

}  // namespace mhslide
