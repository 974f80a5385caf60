#include "scene/slope.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <utility>

#include "core/constants.hpp"
#include "core/error.hpp"
#include "core/line_fit.hpp"
#include "io/hdf5.hpp"
#include "scene/bonding.hpp"
#include "scene/deposit.hpp"

namespace mhslide {

SlopeGeometry make_slope(const SlopeParams& p, double x_left, double x_right) {
  SlopeGeometry g;
  g.params = p;
  g.x_left = x_left;
  g.x_right = x_right;
  const double run = (p.crest_height - p.toe_height) / std::tan(p.carved_angle() * kPi / 180.0);
  const double x_crest = x_left + p.crest_plateau, x_toe = x_crest + run;
  g.profile = {{x_left, p.crest_height}, {x_crest, p.crest_height}, {x_toe, p.toe_height}, {x_right, p.toe_height}};
  return g;
}

void validate(const SlopeParams& p, double box_width) {
  if (!(p.crest_height > p.toe_height)) throw InputError("crest_height must be above toe_height");
  if (!(p.slope_angle > 0 && p.slope_angle < 90)) throw InputError("slope_angle must be in (0, 90) degrees");
  if (!(p.carved_angle() > 0 && p.carved_angle() < 90))
    throw InputError("the carve angle " + std::to_string(p.carved_angle()) +
                     " deg is outside (0, 90): lower slope_angle or choose another carve_compensation");
  const double run = (p.crest_height - p.toe_height) / std::tan(p.carved_angle() * kPi / 180.0);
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

CarveCompensation parse_carve_compensation(const std::string& text) {
  CarveCompensation c;
  if (text == "off") return c;
  if (text == "one-d") { c.kind = CarveCompensation::Kind::one_d; return c; }
  const char* begin = text.c_str();
  char* end = nullptr;
  const double angle = std::strtod(begin, &end);
  if (text.empty() || end == begin || *end != '\0')
    throw InputError("carve_compensation '" + text + "' is none of off, one-d or an angle in degrees: give one of these "
                     "(e.g. carve_compensation = one-d)");
  if (!(angle > 0 && angle < 90))
    throw InputError("carve_compensation = " + text + ": a carve angle must lie in (0, 90) degrees; give one there, "
                     "or off or one-d");
  c.kind = CarveCompensation::Kind::fixed_angle;
  c.angle = angle;
  return c;
}

double submerged_unit_weight(double solid_density, double fluid_density, double porosity, double gravity) {
  return (solid_density - fluid_density) * (1.0 - porosity) * gravity;
}

double one_d_settlement_difference(double crest_column, double toe_column, double unit_weight, double constrained_modulus) {
  // A column of height H under its own weight: strain gamma' z / M at depth z, settlement gamma' H^2 / (2M).
  return unit_weight * (crest_column * crest_column - toe_column * toe_column) / (2.0 * constrained_modulus);
}

double one_d_carve_angle(double face_height, double target_angle, double settlement_difference) {
  const double run = face_height / std::tan(target_angle * kPi / 180.0);
  return std::atan((face_height + settlement_difference) / run) * 180.0 / kPi;
}

namespace {
// Highest disk centre (x, y) of each bin [x0 + k w, x0 + (k+1) w) holding a disk, in x order;
// surface: the top of the disk (y + r) and the bin's centre as x.
std::vector<Vec2> column_tops(const ParticleStore& p, double x0, double x1, double w, bool surface) {
  const long n = std::max(0L, static_cast<long>(std::ceil((x1 - x0) / w)));
  std::vector<Vec2> top(static_cast<std::size_t>(n), Vec2{0.0, -1e300});
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.x[i] < x0 || p.x[i] >= x1) continue;
    const long k = std::min(n - 1, static_cast<long>((p.x[i] - x0) / w));
    const double y = surface ? p.y[i] + p.radius[i] : p.y[i];
    if (y > top[k].y) top[k] = {surface ? x0 + (k + 0.5) * w : p.x[i], y};
  }
  std::vector<Vec2> out;
  for (const auto& t : top)
    if (t.y > -1e299) out.push_back(t);
  return out;
}

// Least-squares slope dy/dx of the points.
double fitted_slope(const std::vector<Vec2>& pts) {
  std::vector<double> xs, ys;
  for (auto q : pts) { xs.push_back(q.x); ys.push_back(q.y); }
  return least_squares_slope(xs, ys);
}

// numpy.percentile's default (linear between the order statistics).
double percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  const double pos = (v.size() - 1) * q / 100.0;
  const auto k = static_cast<std::size_t>(pos);
  return k + 1 < v.size() ? v[k] + (pos - k) * (v[k + 1] - v[k]) : v.back();
}
}  // namespace

double fit_surface_face_angle(const ParticleStore& p) {
  if (p.size() < 4) return 0.0;
  const double d50 = median_diameter(p);
  const auto [xmin, xmax] = std::minmax_element(p.x.begin(), p.x.end());
  // Bins of 2 d50 from the leftmost centre (np.digitize over arange(xmin, xmax + 2d, 2d)).
  const std::vector<Vec2> tops = column_tops(p, *xmin, *xmax + 2 * d50, 2 * d50, false);
  std::vector<double> ys;
  for (auto t : tops) ys.push_back(t.y);
  if (ys.size() < 4) return 0.0;
  const double top = percentile(ys, 95), low = percentile(ys, 5);
  std::vector<Vec2> band;
  for (auto t : tops)
    if (t.y > low + 0.2 * (top - low) && t.y < low + 0.8 * (top - low)) band.push_back(t);
  if (band.size() < 4) return 0.0;
  return std::atan(std::fabs(fitted_slope(band))) * 180.0 / kPi;
}

CrestToeSurface measure_crest_toe_surface(const ParticleStore& p, const SlopeGeometry& g) {
  const double d50 = median_diameter(p);
  auto mean_top = [&](double a, double b) {
    const auto tops = column_tops(p, a + 0.25 * (b - a), a + 0.75 * (b - a), d50, true);
    double s = 0;
    for (auto t : tops) s += t.y;
    return tops.empty() ? NAN : s / tops.size();
  };
  return {mean_top(g.x_left, g.crest().x), mean_top(g.toe().x, g.x_right)};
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
  return std::atan(std::fabs(least_squares_slope(xs, ys))) * 180.0 / kPi;
}

CarveRecord compensate_carve(const DemSystem& sys, SlopeParams& sp, const CarveOptions& o, double x_left, double x_right) {
  const CarveCompensation comp = parse_carve_compensation(o.compensation);
  CarveRecord record;
  record.recorded = true;
  record.compensation = o.compensation;
  if (comp.kind == CarveCompensation::Kind::fixed_angle) sp.carve_angle = comp.angle;
  if (comp.kind == CarveCompensation::Kind::one_d) {
    // gamma' from the deposit's own packing: solid density and the porosity below the toe, away
    // from the walls (sampled on a 0.05 d50 grid, as the deposit reports it).
    const auto& ps = sys.particles;
    double r_max = 0, mass = 0, area = 0;
    for (std::size_t i = 0; i < ps.size(); ++i) {
      r_max = std::max(r_max, ps.radius[i]);
      const double a = ps.radius[i] * ps.radius[i];
      mass += ps.density[i] * a;
      area += a;
    }
    const double solid_density = mass / area;
    const double e = planar_void_ratio_window(ps, x_left + 3 * r_max, x_right - 3 * r_max, 3 * r_max, sp.toe_height - 4 * r_max,
                                              0.05 * median_diameter(ps));
    const double porosity = e / (1.0 + e);
    record.constrained_modulus = o.constrained_modulus;
    record.submerged_unit_weight = submerged_unit_weight(solid_density, o.fluid_density, porosity, o.final_gravity);
    record.settlement_difference =
        one_d_settlement_difference(sp.crest_height, sp.toe_height, record.submerged_unit_weight, o.constrained_modulus);
    sp.carve_angle = one_d_carve_angle(sp.crest_height - sp.toe_height, sp.slope_angle, record.settlement_difference);
    std::fprintf(stderr,
                 "carve-slope: one-d: gamma' = (%.0f - %.0f)(1 - %.4f) %.4g = %.4g N/m^3, M = %.3g Pa: ds = gamma' (H_c^2 - "
                 "H_t^2)/(2M) = %.4g m (H_c %.3g m, H_t %.3g m)\n",
                 solid_density, o.fluid_density, porosity, o.final_gravity, record.submerged_unit_weight, o.constrained_modulus,
                 record.settlement_difference, sp.crest_height, sp.toe_height);
  }
  std::fprintf(stderr, "carve-slope: carve_compensation %s: carved at %.2f deg for %.2f deg after the final consolidation\n",
               o.compensation.c_str(), sp.carved_angle(), sp.slope_angle);
  return record;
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
  const double th = sp.carved_angle() * kPi / 180.0;  // the face as carved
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
  // How the carve anticipated the consolidation's settlement (docs/physics.md 13.4; docs/models.md).
  const auto& c = g.carve;
  h5::write_attribute(grp, "carve_compensation", c.compensation);
  h5::write_attribute(grp, "carve_angle", p.carved_angle());
  h5::write_attribute(grp, "carve_settlement_difference", c.settlement_difference);
  h5::write_attribute(grp, "carve_constrained_modulus", c.constrained_modulus);
  h5::write_attribute(grp, "carve_submerged_unit_weight", c.submerged_unit_weight);
  h5::write_attribute(grp, "carved_crest_surface", c.crest_surface);
  h5::write_attribute(grp, "carved_toe_surface", c.toe_surface);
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
  // Files from before carve_compensation carved at slope_angle and record nothing more.
  CarveRecord c;
  if (h5::has_attribute(grp, "carve_compensation")) {
    c.recorded = true;
    c.compensation = h5::read_string_attribute(grp, "carve_compensation");
    p.carve_angle = h5::read_double_attribute(grp, "carve_angle");
    c.settlement_difference = h5::read_double_attribute(grp, "carve_settlement_difference");
    c.constrained_modulus = h5::read_double_attribute(grp, "carve_constrained_modulus");
    c.submerged_unit_weight = h5::read_double_attribute(grp, "carve_submerged_unit_weight");
    c.crest_surface = h5::read_double_attribute(grp, "carved_crest_surface");
    c.toe_surface = h5::read_double_attribute(grp, "carved_toe_surface");
  }
  const double x_left = h5::read_double_attribute(grp, "x_left"), x_right = h5::read_double_attribute(grp, "x_right");
  // A damaged or hand-edited /slope must not reach the geometry: an angle of 0 sends the face's toe
  // to infinity (measure_face_angle then never ends), a NaN poisons every later measure.
  const auto refuse = [&](const std::string& what) {
    throw InputError(path + ": /slope " + what + " (the file is damaged or not carve-slope's; rerun carve-slope)");
  };
  for (const auto& [name, v] : {std::pair<const char*, double>{"crest_height", p.crest_height}, {"toe_height", p.toe_height},
                                {"slope_angle", p.slope_angle}, {"crest_plateau", p.crest_plateau},
                                {"mh_top_depth", p.mh_top_depth}, {"mh_bottom_depth", p.mh_bottom_depth},
                                {"sea_level", p.sea_level}, {"carve_angle", p.carve_angle}, {"x_left", x_left},
                                {"x_right", x_right}})
    if (!std::isfinite(v)) refuse(std::string(name) + " is not finite");
  // carve-slope's own range for the face (1-89 degrees), the carve angle 0 (none recorded) or in it.
  if (!(p.slope_angle >= 1.0 && p.slope_angle <= 89.0)) refuse("slope_angle " + std::to_string(p.slope_angle) + " deg is outside 1-89");
  if (p.carve_angle != 0.0 && !(p.carve_angle >= 1.0 && p.carve_angle <= 89.0))
    refuse("carve_angle " + std::to_string(p.carve_angle) + " deg is outside 1-89");
  if (!(p.crest_height > p.toe_height && p.toe_height > 0.0)) refuse("heights: the crest must stand above the toe, the toe above 0");
  if (!(x_right > x_left)) refuse("x_right must lie right of x_left");
  SlopeGeometry g = make_slope(p, x_left, x_right);
  g.carve = c;
  return g;
}

}  // namespace mhslide
