#include "scene/deposit.hpp"

#include "io/hdf5.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <cstdio>

#include "core/constants.hpp"
#include "core/error.hpp"
#include "core/progress.hpp"
#include "core/random.hpp"

namespace mhslide {

void validate(const DepositParams& p) {
  p.psd.validate();
  if (p.gravity > 100.0 * kStandardGravity + 1e-9)
    throw InputError("gravity " + std::to_string(p.gravity) + " m/s^2 exceeds 100 g: deposit keeps overlaps small; "
                     "later stages do the consolidating");
  if (p.box_width < 4 * p.psd.d_max) throw InputError("box_width is less than four largest diameters");
  if (p.deposit_height < p.layers * p.psd.d_max)
    throw InputError("deposit_height is less than one largest diameter per layer: use fewer layers");
  if (p.box_height < p.deposit_height) throw InputError("box_height must be at least deposit_height");
}

namespace {

// Random sequential addition of disks in a band, avoiding existing disks. Returns false if the
// band is too full.
struct BandFiller {
  double x0, x1, y0, y1, cell;
  long ncx, ncy;
  std::vector<std::vector<uint32_t>> cells;
  std::vector<double> cx, cy, cr;
  BandFiller(double x0_, double x1_, double y0_, double y1_, double rmax)
      : x0(x0_), x1(x1_), y0(y0_), y1(y1_), cell(2 * rmax) {
    ncx = std::max(1L, static_cast<long>((x1 - x0) / cell) + 1);
    ncy = std::max(1L, static_cast<long>((y1 - y0) / cell) + 1);
    cells.assign(ncx * ncy, {});
  }
  long index(double x, double y) const {
    long ix = std::clamp(static_cast<long>((x - x0) / cell), 0L, ncx - 1);
    long iy = std::clamp(static_cast<long>((y - y0) / cell), 0L, ncy - 1);
    return iy * ncx + ix;
  }
  void insert(double x, double y, double r) {
    cx.push_back(x); cy.push_back(y); cr.push_back(r);
    cells[index(x, y)].push_back(static_cast<uint32_t>(cx.size() - 1));
  }
  bool free(double x, double y, double r) const {
    long ix = std::clamp(static_cast<long>((x - x0) / cell), 0L, ncx - 1);
    long iy = std::clamp(static_cast<long>((y - y0) / cell), 0L, ncy - 1);
    for (long jy = std::max(0L, iy - 1); jy <= std::min(ncy - 1, iy + 1); ++jy)
      for (long jx = std::max(0L, ix - 1); jx <= std::min(ncx - 1, ix + 1); ++jx)
        for (auto k : cells[jy * ncx + jx]) {
          const double dx = cx[k] - x, dy = cy[k] - y, s = cr[k] + r;
          if (dx * dx + dy * dy < s * s) return false;
        }
    return true;
  }
};

void set_friction(DemSystem& sys, double mu) { sys.settings.jiang.friction = mu; }

}  // namespace

double planar_void_ratio_window(const ParticleStore& ps, double x0, double x1, double y0, double y1, double h) {
  if (!(x1 > x0 && y1 > y0)) return 0;
  const long nx = std::max(1L, static_cast<long>((x1 - x0) / h)), ny = std::max(1L, static_cast<long>((y1 - y0) / h));
  std::vector<uint8_t> solid(static_cast<std::size_t>(nx * ny), 0);
  for (std::size_t i = 0; i < ps.size(); ++i) {
    const double r = ps.radius[i];
    if (ps.x[i] + r < x0 || ps.x[i] - r > x1 || ps.y[i] + r < y0 || ps.y[i] - r > y1) continue;
    long ix0 = std::max(0L, static_cast<long>((ps.x[i] - r - x0) / h)), ix1 = std::min(nx - 1, static_cast<long>((ps.x[i] + r - x0) / h) + 1);
    long iy0 = std::max(0L, static_cast<long>((ps.y[i] - r - y0) / h)), iy1 = std::min(ny - 1, static_cast<long>((ps.y[i] + r - y0) / h) + 1);
    for (long iy = iy0; iy <= iy1; ++iy) {
      const double py = y0 + (iy + 0.5) * h - ps.y[i];
      for (long ix = ix0; ix <= ix1; ++ix) {
        const double px = x0 + (ix + 0.5) * h - ps.x[i];
        if (px * px + py * py < r * r) solid[iy * nx + ix] = 1;
      }
    }
  }
  double s = 0;
  for (auto v : solid) s += v;
  const double frac = s / static_cast<double>(solid.size());
  return frac > 0 ? (1.0 - frac) / frac : INFINITY;
}

double mean_overlap_ratio(const DemSystem& sys) {
  const auto& p = sys.particles;
  const auto& c = sys.contacts;
  double sum = 0, rsum = 0;
  std::size_t n = 0;
  for (uint32_t i = 0; i + 1 < c.start.size(); ++i)
    for (uint32_t e = c.start[i]; e < c.start[i + 1]; ++e) {
      const uint32_t j = c.partner[e];
      const double dx = p.x[j] - p.x[i], dy = p.y[j] - p.y[i];
      const double ov = p.radius[i] + p.radius[j] - std::sqrt(dx * dx + dy * dy);
      if (ov > 0) { sum += ov; ++n; }
    }
  for (double r : p.radius) rsum += r;
  if (!n || p.size() == 0) return 0;
  return (sum / n) / (rsum / p.size());
}

DepositReport run_deposit(DemSystem& sys, const DepositParams& p, const std::function<void(const DepositCheckpoint&)>& on_layer_done,
                          const DepositCheckpoint* resume) {
  validate(p);
  DepositReport rep;
  Random rng(static_cast<uint64_t>(p.seed));
  const std::vector<Wall> resumed_walls = resume ? sys.walls : std::vector<Wall>{};
  const double W = p.box_width, x0 = 0.0, x1 = W;
  const double r_max = 0.5 * p.psd.d_max;
  // Side walls reach well above the deposit while layers are poured; cut back to box_height at the end.
  const double pour_top = p.deposit_height * 1.6 + 10 * r_max;
  sys.walls = make_box_walls(x0, x1, 0.0, pour_top, false);
  const std::size_t piston = sys.walls.size();
  sys.walls.push_back({"piston", {x0, pour_top}, {x1, pour_top}, {}, false, false, {}, {}});
  sys.gravity = {0.0, -p.gravity};
  sys.settings.local_damping = p.local_damping;
  const double final_friction = sys.settings.jiang.friction;

  const double h_final = p.deposit_height / static_cast<double>(p.layers);
  const double layer_solid = W * h_final / (1.0 + p.target_void_ratio);
  double base = 0.0;  // bottom of the current layer (target top of the previous one)
  uint64_t next_id = sys.particles.size() ? sys.particles.next_id() : 1;
  Progress prog("deposit", static_cast<double>(p.layers));
  long first_layer = 1;
  if (resume) {
    if (resumed_walls.size() != piston + 1)
      throw InputError("the deposit checkpoint's walls are not the box and piston; delete the checkpoint to start over");
    sys.walls = resumed_walls;
    rep = resume->report;
    base = resume->base;
    next_id = resume->next_id;
    rng.set_state(resume->rng_state);
    first_layer = resume->layers_done + 1;
    log_info("deposit: resuming after layer " + std::to_string(resume->layers_done) + " of " + std::to_string(p.layers));
  }

  for (long layer = first_layer; layer <= p.layers; ++layer) {
    const double U = p.layers > 1 ? p.undercompaction_ratio * static_cast<double>(p.layers - layer) / (p.layers - 1) : 0.0;
    const double e_i = p.target_void_ratio * (1.0 + U);
    const double target_top = base + layer_solid * (1.0 + e_i) / W;
    // Generate loose: the band starts above the highest disk already present.
    double top_now = base;
    for (std::size_t i = 0; i < sys.particles.size(); ++i) top_now = std::max(top_now, sys.particles.y[i] + sys.particles.radius[i]);
    double band_h = layer_solid / (W * p.generation_area_fraction);
    const double y0 = top_now, y1 = top_now + band_h * 2.0;
    BandFiller fill(x0, x1, y0 - 2 * r_max, y1, r_max);
    for (std::size_t i = 0; i < sys.particles.size(); ++i)
      if (sys.particles.y[i] + sys.particles.radius[i] > y0) fill.insert(sys.particles.x[i], sys.particles.y[i], sys.particles.radius[i]);
    auto records = sys.export_contacts();
    double placed = 0, band_top = y0 + band_h;
    long failures = 0;
    while (placed < layer_solid) {
      const double d = p.psd.draw_diameter(rng), r = 0.5 * d;
      bool ok = false;
      for (int attempt = 0; attempt < 200 && !ok; ++attempt) {
        const double x = rng.uniform(x0 + r, x1 - r), y = rng.uniform(y0 + r, band_top - r);
        if (fill.free(x, y, r)) {
          fill.insert(x, y, r);
          sys.particles.add(next_id++, x, y, r, p.density);
          placed += kPi * r * r;
          ok = true;
        }
      }
      if (!ok && ++failures > 0) band_top = std::min(y1, band_top + 2 * r_max);
      if (band_top >= y1 && !ok && failures > 10000)
        throw RunError("could not place the disks of layer " + std::to_string(layer) +
                       ": lower generation_area_fraction");
    }
    // Piston just above the new disks.
    double gen_top = 0;
    for (std::size_t i = 0; i < sys.particles.size(); ++i) gen_top = std::max(gen_top, sys.particles.y[i] + sys.particles.radius[i]);
    sys.walls[piston].a = {x0, gen_top + 0.1 * r_max};
    sys.walls[piston].b = {x1, gen_top + 0.1 * r_max};
    sys.walls[piston].active = true;
    sys.walls[piston].velocity = {0, 0};
    set_friction(sys, p.compaction_friction);
    sys.hold_below_y = p.hold_depth_layers > 0 ? base - p.hold_depth_layers * h_final : -std::numeric_limits<double>::infinity();
    sys.contacts.clear();
    sys.set_pending_contacts(records);
    sys.lists_restored = sys.forces_restored = false;
    sys.initialize();
    const long held_at_start = static_cast<long>(sys.held_count());

    // Press to target_top (servo on position, capped by stress), then relax to equilibrium.
    long steps = 0;
    const double t_servo = 0.02;  // s, position-servo time constant
    bool settled = false;
    while (steps < p.max_steps_per_layer) {
      Wall& pw = sys.walls[piston];
      const double err = pw.a.y - target_top;
      const double sigma = pw.reaction.y / W;  // disks push the piston up
      // Free descent at 10x the pressing speed until the piston touches the layer.
      const double vmax = sigma > 0.0 ? p.piston_speed : 10.0 * p.piston_speed;
      double v = -std::min(vmax, std::max(0.0, err) / t_servo);
      if (sigma > p.piston_max_stress) v = std::min(p.piston_speed, p.piston_speed * (sigma / p.piston_max_stress - 1.0));
      pw.velocity = {0.0, v};
      const bool check = steps % 200 == 199;
      StepMeasures m = sys.advance(1, check);
      ++steps;
      if (check) {
        // Done when pressed to e_i (or stalled at the stress cap) and nearly at rest.
        const bool at_target = err < 1e-2 * h_final || sigma > 0.5 * p.piston_max_stress;
        if (at_target && m.unbalanced_ratio() < p.layer_equilibrium_ratio) {
          settled = true;
          break;
        }
        char extra[160];
        std::snprintf(extra, sizeof extra, "layer %ld/%ld  N=%zu (%zu held)  piston gap %.3g m  stress %.3g Pa  ratio %.2e  vmax %.2e",
                      layer, p.layers, sys.particles.size(), sys.held_count(), err, sigma, m.unbalanced_ratio(), m.max_speed);
        prog.update(static_cast<double>(layer - 1), extra);
      }
    }
    if (!settled)
      log_warning("layer " + std::to_string(layer) + " did not reach equilibrium in max_steps_per_layer = " +
                  std::to_string(p.max_steps_per_layer) + " steps; continuing");
    // A lid keeps the last piston where it stopped (a weightless deposit would spring apart).
    sys.walls[piston].active = p.lid && layer == p.layers;
    sys.walls[piston].velocity = {0, 0};
    rep.layer_bottom.push_back(base);
    rep.layer_top.push_back(target_top);
    rep.layer_target_void_ratio.push_back(e_i);
    rep.layer_steps.push_back(steps);
    if (p.hold_depth_layers > 0)
      log_info("deposit: layer " + std::to_string(layer) + " pressed in " + std::to_string(steps) + " steps with " +
               std::to_string(held_at_start) + " of " + std::to_string(sys.particles.size()) + " disks held");
    rep.total_steps += steps;
    base = target_top;
    if (on_layer_done) {  // the last one too: a final relaxation that fails can be retried from it
      DepositCheckpoint c;
      c.layers_done = layer;
      c.base = base;
      c.next_id = next_id;
      for (int k = 0; k < 4; ++k) c.rng_state[k] = rng.state()[k];
      c.report = rep;
      on_layer_done(c);
    }
  }

  // Final relaxation under gravity with the study's friction, piston gone.
  set_friction(sys, final_friction);
  sys.hold_below_y = -std::numeric_limits<double>::infinity();
  sys.rebuild_neighbors();
  // Disks held until now carry the forces of their last free step: evaluate them all afresh so
  // the first half kick of the relaxation starts from the current contacts.
  if (p.hold_depth_layers > 0) sys.evaluate_forces_frozen_history();
  long steps = 0;
  bool settled = false;
  StepMeasures m;
  long fast = 0;
  while (steps < p.max_final_steps) {
    m = sys.advance(500, true);
    steps += 500;
    fast = 0;
    const double v2 = p.equilibrium_max_speed * p.equilibrium_max_speed;
    for (std::size_t i = 0; i < sys.particles.size(); ++i)
      fast += sys.particles.vx[i] * sys.particles.vx[i] + sys.particles.vy[i] * sys.particles.vy[i] >= v2 ? 1 : 0;
    const long allowed = static_cast<long>(p.equilibrium_rattler_fraction * static_cast<double>(sys.particles.size()));
    if (m.unbalanced_ratio() < p.equilibrium_ratio && fast <= allowed) { settled = true; break; }
    char extra[160];
    std::snprintf(extra, sizeof extra, "final relaxation  ratio %.2e  vmax %.2e  %ld disks above %.2g m/s (%ld allowed)",
                  m.unbalanced_ratio(), m.max_speed, fast, p.equilibrium_max_speed, allowed);
    prog.update(static_cast<double>(p.layers), extra);
  }
  rep.total_steps += steps;
  if (!settled) {
    char buf[200];
    std::snprintf(buf, sizeof buf, "deposit did not reach equilibrium in max_final_steps = %ld (ratio %.2e, vmax %.2e m/s): "
                  "raise max_final_steps or relax equilibrium_ratio", p.max_final_steps, m.unbalanced_ratio(), m.max_speed);
    throw RunError(buf);
  }
  // Walls back to the box height.
  for (auto& w : sys.walls) {
    if (w.name == "left" || w.name == "right") w.b.y = p.box_height;
    w.velocity = {0, 0};
  }
  if (p.lid) sys.walls[piston].name = "lid";
  else sys.walls.pop_back();  // the piston
  sys.rebuild_neighbors();
  sys.settings.local_damping = 0.0;

  // Report: void ratio per layer (between its bottom and the next layer's bottom) and inside.
  const double h = 0.05 * p.psd.d_min;
  for (std::size_t k = 0; k < rep.layer_bottom.size(); ++k) {
    const double lo = rep.layer_bottom[k] + (k == 0 ? 3 * r_max : 0.0);
    double hi = rep.layer_top[k];
    if (k + 1 == rep.layer_bottom.size()) {
      double top = 0;
      for (std::size_t i = 0; i < sys.particles.size(); ++i) top = std::max(top, sys.particles.y[i]);
      hi = std::min(hi, top - 4 * r_max);
    }
    rep.layer_void_ratio.push_back(planar_void_ratio_window(sys.particles, x0 + 3 * r_max, x1 - 3 * r_max, lo, hi, h));
  }
  double ymin = 1e300, ymax = -1e300;
  for (std::size_t i = 0; i < sys.particles.size(); ++i) { ymin = std::min(ymin, sys.particles.y[i]); ymax = std::max(ymax, sys.particles.y[i]); }
  rep.interior_void_ratio = planar_void_ratio_window(sys.particles, x0 + 3 * r_max, x1 - 3 * r_max, ymin + 3 * r_max, ymax - 4 * r_max, h);
  rep.final_unbalanced_ratio = m.unbalanced_ratio();
  rep.final_max_speed = m.max_speed;
  rep.final_fast_disks = fast;
  if (fast > 0)
    log_info("deposit: " + std::to_string(fast) + " rattler(s) above equilibrium_max_speed at the end (largest speed " +
             std::to_string(m.max_speed) + " m/s; equilibrium_rattler_fraction allows " +
             std::to_string(static_cast<long>(p.equilibrium_rattler_fraction * static_cast<double>(sys.particles.size()))) + ")");
  rep.mean_overlap_ratio = mean_overlap_ratio(sys);
  prog.finish();
  return rep;
}

void write_deposit_checkpoint(hid_t file, const DepositCheckpoint& c) {
  auto g = h5::create_group(file, "/checkpoint");
  h5::write_int_attribute(g, "layers_done", c.layers_done);
  h5::write_attribute(g, "base", c.base);
  h5::write_uint_attribute(g, "next_id", c.next_id);
  h5::write_1d(g, "rng_state", std::vector<uint64_t>(c.rng_state, c.rng_state + 4));
  h5::write_1d(g, "layer_bottom", c.report.layer_bottom);
  h5::write_1d(g, "layer_top", c.report.layer_top);
  h5::write_1d(g, "layer_target_void_ratio", c.report.layer_target_void_ratio);
  std::vector<int64_t> steps(c.report.layer_steps.begin(), c.report.layer_steps.end());
  std::vector<double> steps_d(steps.begin(), steps.end());
  h5::write_1d(g, "layer_steps", steps_d);
  h5::write_int_attribute(g, "total_steps", c.report.total_steps);
  h5::write_attribute(g, "complete", static_cast<int64_t>(1));
}

DepositCheckpoint read_deposit_checkpoint(const std::string& path) {
  auto f = h5::open_file(path);
  if (!h5::exists(f, "/checkpoint"))
    throw InputError(path + " is not a deposit checkpoint (no /checkpoint); delete it or run without --resume");
  auto g = h5::open_group(f, "/checkpoint");
  if (!h5::has_attribute(g, "complete")) throw InputError(path + " is an incomplete checkpoint; delete it to start over");
  DepositCheckpoint c;
  c.layers_done = h5::read_int_attribute(g, "layers_done");
  c.base = h5::read_double_attribute(g, "base");
  c.next_id = h5::read_uint_attribute(g, "next_id");
  const auto rs = h5::read_1d<uint64_t>(g, "rng_state");
  if (rs.size() != 4) throw InputError(path + ": /checkpoint/rng_state must hold 4 integers; delete the checkpoint");
  for (int k = 0; k < 4; ++k) c.rng_state[k] = rs[k];
  c.report.layer_bottom = h5::read_1d<double>(g, "layer_bottom");
  c.report.layer_top = h5::read_1d<double>(g, "layer_top");
  c.report.layer_target_void_ratio = h5::read_1d<double>(g, "layer_target_void_ratio");
  for (double v : h5::read_1d<double>(g, "layer_steps")) c.report.layer_steps.push_back(static_cast<long>(v));
  c.report.total_steps = h5::read_int_attribute(g, "total_steps");
  return c;
}

}  // namespace mhslide
