#include "scene/slope.hpp"

#include <algorithm>
#include <cmath>

#include "core/constants.hpp"
#include "core/error.hpp"
#include "io/hdf5.hpp"
#include "scene/bonding.hpp"

namespace mhslide {

SlopeGeometry make_slope(const SlopeParams& p, double x_left, double x_right) {
  SlopeGeometry g;
  g.params = p;
  g.x_left = x_left;
  g.x_right = x_right;
  const double run = (p.crest_height - p.toe_height) / std::tan(p.slope_angle * kPi / 180.0);
  const double x_crest = x_left + p.crest_plateau, x_toe = x_crest + run;
  g.profile = {{x_left, p.crest_height}, {x_crest, p.crest_height}, {x_toe, p.toe_height}, {x_right, p.toe_height}};
  return g;
}

void validate(const SlopeParams& p, double box_width) {
  if (!(p.crest_height > p.toe_height)) throw InputError("crest_height must be above toe_height");
  if (!(p.slope_angle > 0 && p.slope_angle < 90)) throw InputError("slope_angle must be in (0, 90) degrees");
  const double run = (p.crest_height - p.toe_height) / std::tan(p.slope_angle * kPi / 180.0);
  if (p.crest_plateau + run >= box_width)
    throw InputError("crest_plateau plus the slope's horizontal run exceeds the box width: no ground right of the toe");
  if (!(p.mh_bottom_depth > p.mh_top_depth && p.mh_top_depth >= 0))
    throw InputError("the MH layer needs 0 <= mh_top_depth < mh_bottom_depth");
  if (p.toe_height - p.monitor_b_depth <= 0) throw InputError("monitor B lies below the box base");
}

double SlopeGeometry::surface_height(double x) const {
  for (std::size_t k = 0; k + 1 < profile.size(); ++k) {
    const Vec2 a = profile[k], b = profile[k + 1];
    if (x <= b.x || k + 2 == profile.size()) {
      const double s = b.x > a.x ? std::clamp((x - a.x) / (b.x - a.x), 0.0, 1.0) : 0.0;
      return a.y + s * (b.y - a.y);
    }
  }
  return profile.empty() ? 0.0 : profile.back().y;
}

double SlopeGeometry::depth_below_surface(Vec2 p) const {
  double d = 1e300;
  for (std::size_t k = 0; k + 1 < profile.size(); ++k) {
    const Vec2 q = closest_point_on_segment(profile[k], profile[k + 1], p);
    d = std::min(d, norm(p - q));
  }
  return p.y <= surface_height(p.x) ? d : -d;
}

double measure_face_angle(const ParticleStore& p, const SlopeGeometry& g) {
  const double d50 = median_diameter(p);
  const Vec2 crest = g.crest(), toe = g.toe();
  const double h = crest.y - toe.y;
  std::vector<double> xs, ys;
  for (double x = crest.x; x < toe.x; x += d50) {
    double top = -1e300;
    for (std::size_t i = 0; i < p.size(); ++i)
      if (p.x[i] >= x && p.x[i] < x + d50) top = std::max(top, p.y[i]);
    if (top > toe.y + 0.2 * h && top < toe.y + 0.8 * h) { xs.push_back(x + 0.5 * d50); ys.push_back(top); }
  }
  if (xs.size() < 3) return 0.0;
  double mx = 0, my = 0;
  for (std::size_t k = 0; k < xs.size(); ++k) { mx += xs[k]; my += ys[k]; }
  mx /= xs.size(); my /= ys.size();
  double sxy = 0, sxx = 0;
  for (std::size_t k = 0; k < xs.size(); ++k) { sxy += (xs[k] - mx) * (ys[k] - my); sxx += (xs[k] - mx) * (xs[k] - mx); }
  return std::atan(std::fabs(sxy / sxx)) * 180.0 / kPi;
}

CarveReport carve_slope(DemSystem& sys, const SlopeGeometry& g) {
  CarveReport rep;
  auto& p = sys.particles;
  std::vector<uint8_t> keep(p.size(), 1);
  for (std::size_t i = 0; i < p.size(); ++i)
    if (p.y[i] > g.surface_height(p.x[i])) { keep[i] = 0; ++rep.removed; }
  sys.remove_particles(keep);
  rep.kept = p.size();
  const auto& sp = g.params;
  double top = 1e300, bottom = -1e300;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const double d = g.depth_below_surface({p.x[i], p.y[i]});
    p.zone[i] = (d >= sp.mh_top_depth && d <= sp.mh_bottom_depth) ? 1 : 0;
    p.monitor[i] = 0;
    if (p.zone[i] == 1) { ++rep.zone1; top = std::min(top, d); bottom = std::max(bottom, d); }
  }
  rep.zone1_top_depth = rep.zone1 ? top : 0;
  rep.zone1_bottom_depth = rep.zone1 ? bottom : 0;
  // Monitoring: the monitor_count disks nearest A and B; the disk nearest C and D.
  const double d50 = median_diameter(p);
  const Vec2 toe = g.toe(), crest = g.crest();
  const double th = sp.slope_angle * kPi / 180.0;
  const Vec2 inward{-std::sin(th), -std::cos(th)};
  const double h = crest.y - toe.y;
  auto face_point = [&](double frac) {  // on the face at toe + frac h
    const double y = toe.y + frac * h;
    return Vec2{toe.x - (y - toe.y) / std::tan(th), y};
  };
  const Vec2 targets[4] = {{toe.x, toe.y - sp.monitor_a_depth}, {toe.x, toe.y - sp.monitor_b_depth},
                           face_point(1.0 / 3.0) + sp.monitor_cd_depth * d50 * inward,
                           face_point(2.0 / 3.0) + sp.monitor_cd_depth * d50 * inward};
  for (int m = 0; m < 4; ++m) {
    const std::size_t count = m < 2 ? static_cast<std::size_t>(sp.monitor_count) : 1;
    std::vector<std::pair<double, uint32_t>> dist;
    for (uint32_t i = 0; i < p.size(); ++i)
      if (p.monitor[i] == 0) dist.push_back({norm(Vec2{p.x[i], p.y[i]} - targets[m]), i});
    std::partial_sort(dist.begin(), dist.begin() + std::min(count, dist.size()), dist.end());
    for (std::size_t k = 0; k < std::min(count, dist.size()); ++k) {
      p.monitor[dist[k].second] = m + 1;
      rep.monitor_ids[m].push_back(p.id[dist[k].second]);
    }
  }
  rep.measured_face_angle = measure_face_angle(p, g);
  return rep;
}

void box_x_range(const DemSystem& sys, const std::string& source, double& x0, double& x1) {
  x0 = 1e300;
  x1 = -1e300;
  for (const auto& w : sys.walls)
    if (w.name == "left" || w.name == "right") { x0 = std::min(x0, w.a.x); x1 = std::max(x1, w.a.x); }
  if (!(x1 > x0)) throw InputError(source + " has no left and right walls: carve-slope needs the deposit's box");
}

StepMeasures relax_carved_slope(DemSystem& sys, double crossings, double local_damping, uint64_t* steps_run) {
  const double d50 = median_diameter(sys.particles);
  const double m50 = disk_mass(0.5 * d50, sys.particles.density.empty() ? 2600.0 : sys.particles.density[0]);
  const double wave_speed = d50 * std::sqrt(sys.settings.jiang.normal_stiffness / m50);
  double size = 0;
  for (const auto& w : sys.walls) size = std::max({size, std::fabs(w.b.y - w.a.y), std::fabs(w.b.x - w.a.x)});
  const auto steps = static_cast<uint64_t>(std::ceil(crossings * size / wave_speed / sys.dt()));
  sys.settings.local_damping = local_damping;
  StepMeasures m = steps ? sys.advance(steps, true) : sys.measure();
  sys.settings.local_damping = 0.0;
  if (steps_run) *steps_run = steps;
  return m;
}

void write_slope(hid_t file, const SlopeGeometry& g) {
  auto grp = h5::create_group(file, "/slope");
  std::vector<double> prof;
  for (const auto& v : g.profile) { prof.push_back(v.x); prof.push_back(v.y); }
  h5::write_2d(grp, "profile", prof, 2);
  const auto& p = g.params;
  h5::write_attribute(grp, "crest_height", p.crest_height);
  h5::write_attribute(grp, "toe_height", p.toe_height);
  h5::write_attribute(grp, "slope_angle", p.slope_angle);
  h5::write_attribute(grp, "crest_plateau", p.crest_plateau);
  h5::write_attribute(grp, "mh_top_depth", p.mh_top_depth);
  h5::write_attribute(grp, "mh_bottom_depth", p.mh_bottom_depth);
  h5::write_attribute(grp, "sea_level", p.sea_level);
  h5::write_attribute(grp, "x_left", g.x_left);
  h5::write_attribute(grp, "x_right", g.x_right);
}

SlopeGeometry read_slope(const std::string& path) {
  auto f = h5::open_file(path);
  if (!h5::exists(f, "/slope/profile"))
    throw InputError(path + " has no /slope group: it was not made by carve-slope (run the stages in order)");
  auto grp = h5::open_group(f, "/slope");
  SlopeParams p;
  p.crest_height = h5::read_double_attribute(grp, "crest_height");
  p.toe_height = h5::read_double_attribute(grp, "toe_height");
  p.slope_angle = h5::read_double_attribute(grp, "slope_angle");
  p.crest_plateau = h5::read_double_attribute(grp, "crest_plateau");
  p.mh_top_depth = h5::read_double_attribute(grp, "mh_top_depth");
  p.mh_bottom_depth = h5::read_double_attribute(grp, "mh_bottom_depth");
  p.sea_level = h5::read_double_attribute(grp, "sea_level");
  return make_slope(p, h5::read_double_attribute(grp, "x_left"), h5::read_double_attribute(grp, "x_right"));
}

}  // namespace mhslide
