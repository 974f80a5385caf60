#include "scene/consolidate.hpp"

#include <cmath>
#include <cstdio>
#include <unordered_map>

#include "core/constants.hpp"
#include "core/progress.hpp"
#include "io/hdf5.hpp"

namespace mhslide {

ZoneBondCounts count_bonds(const DemSystem& sys) {
  ZoneBondCounts c;
  const auto& cl = sys.contacts;
  const auto& p = sys.particles;
  for (uint32_t i = 0; i + 1 < cl.start.size(); ++i)
    for (uint32_t e = cl.start[i]; e < cl.start[i + 1]; ++e) {
      const int32_t b = cl.history[e].bond;
      if (b < 0) continue;
      const int zone = (p.zone[i] == 1 && p.zone[cl.partner[e]] == 1) ? 1 : 0;
      if (sys.bonds[b].kind == kContactBond) c.contact_bonds[zone]++;
      else if (sys.bonds[b].kind == kMhBond) c.mh_bonds[zone]++;
    }
  return c;
}

std::pair<double, double> slope_bond_environment(const SlopeGeometry& g, const ConsolidateParams& p, double x,
                                                 double y) {
  // Eq 10 with the prototype depth below the local seabed.
  const double depth_model = std::max(0.0, g.depth_below_surface({x, y}));
  const double temperature = mh_temperature(p.mh.temperature, p.scale_N * depth_model);
  // Hydrostatic pressure of the compressible sea water at prototype gravity (the in-situ sigma_w):
  // rho(z) = 1/(1/rho_0 - g z/K), p = p_0 + K ln(rho/rho_0).
  const double z = std::max(0.0, g.params.sea_level - y) * p.scale_N;  // prototype depth below the sea surface
  const double rho = 1.0 / (1.0 / p.fluid_density - kStandardGravity * z / p.bulk_modulus);
  const double pressure = p.surface_pressure + p.bulk_modulus * std::log(rho / p.fluid_density);
  return {temperature, pressure};
}

ConsolidateReport run_consolidate(DemSystem& sys, const SlopeGeometry& g, const ConsolidateParams& p) {
  ConsolidateReport rep;
  auto& ps = sys.particles;
  rep.before = count_bonds(sys);
  const std::size_t breaks_at_start = sys.breaks.size();
  if (!p.install_mh) {
    if (p.surface_contact_bond_strength >= 0) {
      std::vector<uint8_t> surface(ps.size(), 0);
      for (std::size_t i = 0; i < ps.size(); ++i) surface[i] = g.depth_below_surface({ps.x[i], ps.y[i]}) < g.params.mh_top_depth;
      const ContactBondParams weak{p.surface_contact_bond_strength, p.surface_contact_bond_strength};
      const auto a = install_contact_bonds(sys, weak, [&](uint32_t i, uint32_t j) { return surface[i] && surface[j]; });
      rep.installed = install_contact_bonds(sys, p.contact_bond, [&](uint32_t i, uint32_t j) { return !(surface[i] && surface[j]); });
      rep.installed.installed += a.installed;
      char line[160];
      std::snprintf(line, sizeof line, "consolidate: %zu contact bonds of the surface layer (above %.3g m depth) at %.4g N/m",
                    a.installed, g.params.mh_top_depth, p.surface_contact_bond_strength);
      log_info(line);
    } else {
      rep.installed = install_contact_bonds(sys, p.contact_bond, [](uint32_t, uint32_t) { return true; });
    }
  } else {
    rep.installed = install_mh_bonds(
        sys, p.mh, [&](uint32_t i, uint32_t j) { return ps.zone[i] == 1 && ps.zone[j] == 1; },
        [&](double x, double y) { return slope_bond_environment(g, p, x, y); });
  }
  sys.check_time_step();
  const ZoneBondCounts installed = count_bonds(sys);
  char line[256];
  std::snprintf(line, sizeof line,
                "consolidate: %s bonds installed: %zu new, %zu replaced; contact bonds %zu (ground) %zu (zone 1), MH "
                "bonds %zu (zone 1); mean B %.3g m, mean q_max %.3g Pa, mean R_c %.3g N/m",
                p.install_mh ? "MH" : "contact", rep.installed.installed, rep.installed.replaced,
                installed.contact_bonds[0], installed.contact_bonds[1], installed.mh_bonds[1], rep.installed.mean_width,
                rep.installed.mean_q_max, rep.installed.mean_compressive_strength);
  log_info(line);

  sys.settings.local_damping = p.local_damping;
  sys.buoyancy.enabled = p.static_buoyancy;
  sys.buoyancy.sea_level = g.params.sea_level;
  sys.buoyancy.surface_density = p.fluid_density;
  sys.buoyancy.bulk_modulus = p.bulk_modulus;
  std::vector<double> y0 = ps.y;
  std::vector<uint64_t> id0 = ps.id;

  auto record = [&](const StepMeasures& m) {
    rep.h_time.push_back(sys.time);
    rep.h_gravity.push_back(norm(sys.gravity));
    rep.h_ratio.push_back(m.unbalanced_ratio());
    rep.h_speed.push_back(m.max_speed);
    rep.h_breaks.push_back(static_cast<double>(sys.breaks.size() - breaks_at_start));
  };
  // Gravity ramp, linear in time.
  const double g0 = norm(sys.gravity), g1 = p.target_gravity;
  const uint64_t ramp_steps = static_cast<uint64_t>(std::ceil(p.ramp_time / sys.dt()));
  Progress prog("consolidate ramp", static_cast<double>(ramp_steps));
  for (uint64_t s = 0; s < ramp_steps; s += static_cast<uint64_t>(p.history_interval)) {
    const uint64_t n = std::min<uint64_t>(p.history_interval, ramp_steps - s);
    const double frac = static_cast<double>(s + n) / static_cast<double>(ramp_steps);
    sys.gravity = {0.0, -(g0 + (g1 - g0) * frac)};
    StepMeasures m = sys.advance(n, true);
    record(m);
    char extra[160];
    std::snprintf(extra, sizeof extra, "g = %.4g m/s^2  ratio %.2e  vmax %.2e m/s  breaks %zu", norm(sys.gravity),
                  m.unbalanced_ratio(), m.max_speed, sys.breaks.size() - breaks_at_start);
    prog.update(static_cast<double>(s + n), extra);
  }
  sys.gravity = {0.0, -g1};
  prog.finish();
  rep.steps = static_cast<long>(ramp_steps);
  EquilibriumCriterion crit = p.equilibrium;
  crit.check_interval = p.history_interval;
  long relax_steps = 0;
  relax_to_equilibrium(sys, crit, "consolidate relax", [&](const StepMeasures& m) {
    record(m);
    relax_steps += crit.check_interval;
  });
  rep.steps += relax_steps;
  sys.settings.local_damping = 0.0;

  // Settlement: by id (the engine reorders disks).
  std::unordered_map<uint64_t, double> start_y;
  for (std::size_t k = 0; k < id0.size(); ++k) start_y[id0[k]] = y0[k];
  const double d50 = median_diameter(ps);
  double s_all = 0, s_crest = 0;
  std::size_t n_all = 0, n_crest = 0;
  for (std::size_t i = 0; i < ps.size(); ++i) {
    auto it = start_y.find(ps.id[i]);
    if (it == start_y.end()) continue;
    const double dy = it->second - ps.y[i];
    s_all += dy;
    ++n_all;
    if (ps.x[i] < g.crest().x && g.depth_below_surface({ps.x[i], it->second}) < 2 * d50) { s_crest += dy; ++n_crest; }
  }
  rep.mean_settlement = n_all ? s_all / n_all : 0;
  rep.crest_settlement = n_crest ? s_crest / n_crest : 0;
  rep.after = count_bonds(sys);
  for (std::size_t k = breaks_at_start; k < sys.breaks.size(); ++k)
    (sys.breaks[k].kind == kMhBond ? rep.breaks_mh : rep.breaks_contact)++;
  rep.face_angle = measure_face_angle(ps, g);
  return rep;
}

void write_consolidate_report(hid_t file, const ConsolidateReport& r) {
  h5::write_1d(file, "/history/time", r.h_time);
  h5::write_1d(file, "/history/gravity", r.h_gravity);
  h5::write_1d(file, "/history/unbalanced_ratio", r.h_ratio);
  h5::write_1d(file, "/history/max_particle_speed", r.h_speed);
  h5::write_1d(file, "/history/bonds_broken", r.h_breaks);
  auto g = h5::create_group(file, "/results/consolidate");
  h5::write_attribute(g, "bonds_installed", static_cast<uint64_t>(r.installed.installed));
  h5::write_attribute(g, "bonds_replaced", static_cast<uint64_t>(r.installed.replaced));
  h5::write_attribute(g, "contact_bonds_ground", static_cast<uint64_t>(r.after.contact_bonds[0]));
  h5::write_attribute(g, "contact_bonds_zone1", static_cast<uint64_t>(r.after.contact_bonds[1]));
  h5::write_attribute(g, "mh_bonds_zone1", static_cast<uint64_t>(r.after.mh_bonds[1]));
  h5::write_attribute(g, "mh_bonds_zone1_installed", static_cast<uint64_t>(r.before.mh_bonds[1] + r.installed.installed + r.installed.replaced));
  h5::write_attribute(g, "breaks_contact_bond", static_cast<uint64_t>(r.breaks_contact));
  h5::write_attribute(g, "breaks_mh_bond", static_cast<uint64_t>(r.breaks_mh));
  h5::write_attribute(g, "crest_settlement", r.crest_settlement);
  h5::write_attribute(g, "mean_settlement", r.mean_settlement);
  h5::write_attribute(g, "face_angle", r.face_angle);
  h5::write_attribute(g, "mean_bond_width", r.installed.mean_width);
  h5::write_attribute(g, "mean_q_max", r.installed.mean_q_max);
  h5::write_attribute(g, "mean_compressive_strength", r.installed.mean_compressive_strength);
}

}  // namespace mhslide
