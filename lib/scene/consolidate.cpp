#include "scene/consolidate.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <unordered_map>

#include "core/constants.hpp"
#include "core/checkpoint_clock.hpp"
#include "core/error.hpp"
#include "core/progress.hpp"
#include "io/hdf5.hpp"
#include "io/state_file.hpp"
#include "scene/tool_runner.hpp"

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
  const double rho = sea_water::density_at_depth(p.fluid_density, kStandardGravity, z, p.bulk_modulus);
  const double pressure = sea_water::pressure_of_density(p.surface_pressure, p.fluid_density, rho, p.bulk_modulus);
  return {temperature, pressure};
}

ConsolidateReport run_consolidate(DemSystem& sys, const SlopeGeometry& g, const ConsolidateParams& p,
                                  const std::function<void(const ConsolidateCheckpoint&)>& on_checkpoint,
                                  const ConsolidateCheckpoint* resume) {
  ConsolidateReport rep;
  auto& ps = sys.particles;
  std::size_t breaks_at_start = 0;
  std::vector<double> y0;
  std::vector<uint64_t> id0;
  double g0 = 0;
  uint64_t ramp_steps = 0;
  if (resume) {
    rep = resume->report;
    breaks_at_start = static_cast<std::size_t>(resume->breaks_at_start);
    y0 = resume->y0;
    id0 = resume->id0;
    g0 = resume->gravity_start;
    ramp_steps = resume->ramp_steps;
    char line[200];
    std::snprintf(line, sizeof line, "consolidate: resuming the %s after %llu steps (bonds installed before the checkpoint)",
                  resume->phase == ConsolidateCheckpoint::ramp ? "gravity ramp" : "relaxation",
                  static_cast<unsigned long long>(resume->steps_done));
    log_info(line);
  } else {
    rep.before = count_bonds(sys);
    breaks_at_start = sys.breaks.size();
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
    y0 = ps.y;
    id0 = ps.id;
    g0 = norm(sys.gravity);
    ramp_steps = static_cast<uint64_t>(std::ceil(p.ramp_time / sys.dt()));
  }

  sys.settings.local_damping = p.local_damping;
  sys.buoyancy.enabled = p.static_buoyancy;
  sys.buoyancy.sea_level = g.params.sea_level;
  sys.buoyancy.surface_density = p.fluid_density;
  sys.buoyancy.bulk_modulus = p.bulk_modulus;

  auto record = [&](const StepMeasures& m) {
    rep.h_time.push_back(sys.time);
    rep.h_gravity.push_back(norm(sys.gravity));
    rep.h_ratio.push_back(m.unbalanced_ratio());
    rep.h_speed.push_back(m.max_speed);
    rep.h_breaks.push_back(static_cast<double>(sys.breaks.size() - breaks_at_start));
  };
  // Checkpoints at /history rows: by wall time, or when the stage's step count passes a multiple
  // of checkpoint_every_steps (the same rows in a resumed run as in an uninterrupted one).
  CheckpointClock checkpoint_clock(p.checkpoint_minutes, p.checkpoint_every_steps);
  auto maybe_checkpoint = [&](ConsolidateCheckpoint::Phase phase, uint64_t steps_done, uint64_t stage_steps, uint64_t n) {
    if (!on_checkpoint || !checkpoint_clock.due(stage_steps, n)) return;
    ConsolidateCheckpoint c;
    c.phase = phase;
    c.steps_done = steps_done;
    c.ramp_steps = ramp_steps;
    c.gravity_start = g0;
    c.breaks_at_start = breaks_at_start;
    c.id0 = id0;
    c.y0 = y0;
    c.report = rep;
    on_checkpoint(c);
    checkpoint_clock.written();
  };
  const bool resume_relax = resume && resume->phase == ConsolidateCheckpoint::relax;
  // Gravity ramp, linear in time.
  const double g1 = p.target_gravity;
  if (!resume_relax) {
    Progress prog("consolidate ramp", static_cast<double>(ramp_steps));
    for (uint64_t s = resume ? resume->steps_done : 0; s < ramp_steps; s += static_cast<uint64_t>(p.history_interval)) {
      const uint64_t n = std::min<uint64_t>(p.history_interval, ramp_steps - s);
      const double frac = static_cast<double>(s + n) / static_cast<double>(ramp_steps);
      sys.gravity = {0.0, -(g0 + (g1 - g0) * frac)};
      StepMeasures m = sys.advance(n, true);
      record(m);
      char extra[160];
      std::snprintf(extra, sizeof extra, "g = %.4g m/s^2  ratio %.2e  vmax %.2e m/s  breaks %zu", norm(sys.gravity),
                    m.unbalanced_ratio(), m.max_speed, sys.breaks.size() - breaks_at_start);
      prog.update(static_cast<double>(s + n), extra);
      if (s + n < ramp_steps) maybe_checkpoint(ConsolidateCheckpoint::ramp, s + n, s + n, n);
    }
    prog.finish();
  }
  sys.gravity = {0.0, -g1};
  rep.steps = static_cast<long>(ramp_steps);
  EquilibriumCriterion crit = p.equilibrium;
  crit.check_interval = p.history_interval;
  long relax_steps = resume_relax ? static_cast<long>(resume->steps_done) : 0;
  relax_to_equilibrium(
      sys, crit, "consolidate relax",
      [&](const StepMeasures& m) {
        record(m);
        relax_steps += crit.check_interval;
      },
      relax_steps,
      [&](long steps) {
        maybe_checkpoint(ConsolidateCheckpoint::relax, static_cast<uint64_t>(steps), ramp_steps + static_cast<uint64_t>(steps),
                         static_cast<uint64_t>(crit.check_interval));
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
  rep.face_angle_surface_fit = fit_surface_face_angle(ps);
  rep.target_face_angle = g.params.slope_angle;
  const CrestToeSurface surface = measure_crest_toe_surface(ps, g);
  rep.crest_surface = surface.crest;
  rep.toe_surface = surface.toe;
  rep.crest_settlement_since_carve = g.carve.crest_surface - surface.crest;  // NaN if not recorded
  rep.toe_settlement_since_carve = g.carve.toe_surface - surface.toe;
  // slope_angle is the face wanted after the MH (1000 g) stage (docs/physics.md 13.4).
  if (p.install_mh) {
    const double off_by = std::max(std::fabs(rep.face_angle - rep.target_face_angle),
                                   std::fabs(rep.face_angle_surface_fit - rep.target_face_angle));
    if (off_by > p.face_angle_tolerance) {
      // Either the carve did not anticipate the settlement, or the face slumped beyond it.
      char why[400];
      if (g.carve.recorded)
        std::snprintf(why, sizeof why, "carved at %.2f deg with carve_compensation = %s", g.params.carved_angle(),
                      g.carve.compensation.c_str());
      else
        std::snprintf(why, sizeof why, "the carve predates carve_compensation");
      const std::string fix = "; re-carve (carve_compensation = one-d or an angle), or, if the face slumped beyond the 1-D "
                              "settlement, strengthen the 500 g contact bonds (docs/models.md, \"Carving\")";
      char line[200];
      std::snprintf(line, sizeof line, "the face after this stage is outside slope_angle %.1f +- %.1f deg (face_angle_tolerance): ",
                    rep.target_face_angle, p.face_angle_tolerance);
      log_warning(line + face_report_line(rep) + "; " + why + fix);
    }
  }
  return rep;
}

std::string face_report_line(const ConsolidateReport& r) {
  char line[400];
  std::snprintf(line, sizeof line, "face %.1f deg (surface fit %.1f deg), target %.1f deg; crest surface %.4f m, toe %.4f m",
                r.face_angle, r.face_angle_surface_fit, r.target_face_angle, r.crest_surface, r.toe_surface);
  std::string out = line;
  if (std::isnan(r.crest_settlement_since_carve) || std::isnan(r.toe_settlement_since_carve)) {
    out += " (the carve recorded no surface heights: settlements since the carve unknown)";
  } else {
    std::snprintf(line, sizeof line, " (settled %.1f and %.1f mm since the carve)", 1e3 * r.crest_settlement_since_carve,
                  1e3 * r.toe_settlement_since_carve);
    out += line;
  }
  return out;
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
  h5::write_attribute(g, "face_angle_surface_fit", r.face_angle_surface_fit);
  h5::write_attribute(g, "target_face_angle", r.target_face_angle);
  h5::write_attribute(g, "crest_surface", r.crest_surface);
  h5::write_attribute(g, "toe_surface", r.toe_surface);
  h5::write_attribute(g, "crest_settlement_since_carve", r.crest_settlement_since_carve);
  h5::write_attribute(g, "toe_settlement_since_carve", r.toe_settlement_since_carve);
  h5::write_attribute(g, "mean_bond_width", r.installed.mean_width);
  h5::write_attribute(g, "mean_q_max", r.installed.mean_q_max);
  h5::write_attribute(g, "mean_compressive_strength", r.installed.mean_compressive_strength);
}

void write_consolidate_checkpoint(hid_t file, const ConsolidateCheckpoint& c) {
  auto g = h5::create_group(file, "/checkpoint");
  h5::write_attribute(g, "phase", c.phase == ConsolidateCheckpoint::ramp ? "ramp" : "relax");
  h5::write_uint_attribute(g, "steps_done", c.steps_done);
  h5::write_uint_attribute(g, "ramp_steps", c.ramp_steps);
  h5::write_attribute(g, "gravity_start", c.gravity_start);
  h5::write_uint_attribute(g, "breaks_at_start", c.breaks_at_start);
  h5::write_1d(g, "start_id", c.id0);
  h5::write_1d(g, "start_y", c.y0);
  const auto& r = c.report;
  h5::write_1d(g, "h_time", r.h_time);
  h5::write_1d(g, "h_gravity", r.h_gravity);
  h5::write_1d(g, "h_ratio", r.h_ratio);
  h5::write_1d(g, "h_speed", r.h_speed);
  h5::write_1d(g, "h_breaks", r.h_breaks);
  h5::write_uint_attribute(g, "installed", r.installed.installed);
  h5::write_uint_attribute(g, "replaced", r.installed.replaced);
  h5::write_attribute(g, "mean_width", r.installed.mean_width);
  h5::write_attribute(g, "mean_compressive_strength", r.installed.mean_compressive_strength);
  h5::write_attribute(g, "mean_q_max", r.installed.mean_q_max);
  h5::write_1d(g, "before", std::vector<uint64_t>{r.before.contact_bonds[0], r.before.contact_bonds[1], r.before.mh_bonds[0],
                                                  r.before.mh_bonds[1]});
  h5::write_attribute(g, "complete", static_cast<int64_t>(1));
}

ConsolidateCheckpoint read_consolidate_checkpoint(const std::string& path) {
  auto f = h5::open_file(path);
  if (!h5::exists(f, "/checkpoint"))
    throw InputError(path + " is not a consolidate checkpoint (no /checkpoint); delete it or run without --resume");
  auto g = h5::open_group(f, "/checkpoint");
  if (!h5::has_attribute(g, "complete")) throw InputError(path + " is an incomplete checkpoint; delete it to start over");
  ConsolidateCheckpoint c;
  const std::string phase = h5::read_string_attribute(g, "phase");
  if (phase != "ramp" && phase != "relax")
    throw InputError(path + ": /checkpoint phase '" + phase + "' is neither ramp nor relax; delete the checkpoint");
  c.phase = phase == "ramp" ? ConsolidateCheckpoint::ramp : ConsolidateCheckpoint::relax;
  c.steps_done = h5::read_uint_attribute(g, "steps_done");
  c.ramp_steps = h5::read_uint_attribute(g, "ramp_steps");
  c.gravity_start = h5::read_double_attribute(g, "gravity_start");
  c.breaks_at_start = h5::read_uint_attribute(g, "breaks_at_start");
  c.id0 = h5::read_1d<uint64_t>(g, "start_id");
  c.y0 = h5::read_1d<double>(g, "start_y");
  if (c.id0.size() != c.y0.size())
    throw InputError(path + ": /checkpoint start_id and start_y differ in length; delete the checkpoint");
  auto& r = c.report;
  r.h_time = h5::read_1d<double>(g, "h_time");
  r.h_gravity = h5::read_1d<double>(g, "h_gravity");
  r.h_ratio = h5::read_1d<double>(g, "h_ratio");
  r.h_speed = h5::read_1d<double>(g, "h_speed");
  r.h_breaks = h5::read_1d<double>(g, "h_breaks");
  r.installed.installed = h5::read_uint_attribute(g, "installed");
  r.installed.replaced = h5::read_uint_attribute(g, "replaced");
  r.installed.mean_width = h5::read_double_attribute(g, "mean_width");
  r.installed.mean_compressive_strength = h5::read_double_attribute(g, "mean_compressive_strength");
  r.installed.mean_q_max = h5::read_double_attribute(g, "mean_q_max");
  const auto before = h5::read_1d<uint64_t>(g, "before");
  if (before.size() != 4) throw InputError(path + ": /checkpoint/before must hold 4 counts; delete the checkpoint");
  r.before.contact_bonds[0] = before[0];
  r.before.contact_bonds[1] = before[1];
  r.before.mh_bonds[0] = before[2];
  r.before.mh_bonds[1] = before[3];
  return c;
}

void resume_consolidate(const std::string& checkpoint_path, const std::string& fingerprint, long threads,
                        const DemSettings& settings, DemSystem& sys, SlopeGeometry& g, ConsolidateCheckpoint& restored) {
  sys = DemSystem{};
  sys.settings = settings;
  StateFile cf = read_state(checkpoint_path, sys, {"consolidate-checkpoint"});
  restored = read_consolidate_checkpoint(checkpoint_path);  // refuses a file without a complete /checkpoint
  check_checkpoint_stamp(h5::open_group(h5::open_file(checkpoint_path), "/checkpoint"), checkpoint_path, fingerprint,
                         static_cast<uint64_t>(threads));
  g = read_slope(checkpoint_path);
  // The time step of the run so far (a fresh run sets it before the bonds stiffen the assembly).
  if (cf.dt > 0) sys.settings.time_step = cf.dt;
  log_info("consolidate: resuming from " + checkpoint_path);
}

void write_consolidate_checkpoint_file(const std::string& checkpoint_path, const DemSystem& sys, const SlopeGeometry& g,
                                       const ConsolidateCheckpoint& c, double scale_N,
                                       const std::vector<ProvenanceEntry>& provenance, const std::string& fingerprint,
                                       long threads) {
  StateHeader h{"consolidate-checkpoint", sys.time, norm(sys.gravity), scale_N};
  write_state(checkpoint_path, sys, h, provenance, [&](hid_t f) {
    write_slope(f, g);
    write_consolidate_checkpoint(f, c);
    auto cg = h5::open_group(f, "/checkpoint");
    stamp_checkpoint(cg, fingerprint, static_cast<uint64_t>(threads));
  });
  log_info(std::string("consolidate: checkpoint in the ") + (c.phase == ConsolidateCheckpoint::ramp ? "ramp" : "relaxation") +
           " after " + std::to_string(c.steps_done) + " steps (" + checkpoint_path + ")");
}

void print_consolidate_report(const DemSystem& sys, const ConsolidateReport& rep, const ConsolidateParams& p, double saturation_percent) {
  if (const double overlap = sys.max_overlap_ratio(); overlap > 0.1) {
    char line[200];
    std::snprintf(line, sizeof line, "largest overlap %.3g of the smaller radius (above 0.1) at %.4g m/s^2: the contacts are "
                  "too soft for this gravity; raise normal_stiffness", overlap, p.target_gravity);
    log_warning(line);
  }
  std::fprintf(stderr,
               "consolidate: gravity %.4g m/s^2 reached in %ld steps; crest settlement %.4g m, mean %.4g m\n"
               "  %s\n"
               "  bonds after: contact %zu (ground) + %zu (zone 1), MH %zu (zone 1); broken during the stage: %zu "
               "contact, %zu MH\n",
               p.target_gravity, rep.steps, rep.crest_settlement, rep.mean_settlement, face_report_line(rep).c_str(),
               rep.after.contact_bonds[0], rep.after.contact_bonds[1], rep.after.mh_bonds[1], rep.breaks_contact,
               rep.breaks_mh);
  if (p.install_mh) {
    const double installed = static_cast<double>(rep.installed.installed + rep.installed.replaced);
    std::fprintf(stderr, "  MH bonds surviving at S_MH = %.0f %%: %zu of %.0f (%.2f %%)\n", saturation_percent,
                 rep.after.mh_bonds[1], installed, installed > 0 ? 100.0 * rep.after.mh_bonds[1] / installed : 0.0);
  }
}

}  // namespace mhslide
