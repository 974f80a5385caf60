// Biaxial calibration (scene/biaxial.hpp): the specimen's stresses, the servo walls, isotropic
// consolidation, the drained and undrained cyclic tests and the whole procedure (run_biaxial); the
// loop measures, parameters, specimen preparation and output are in scene/biaxial.cpp.
#include "scene/biaxial.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "core/constants.hpp"
#include "core/error.hpp"
#include "core/progress.hpp"

namespace mhslide {

BiaxialStress biaxial_stress(const DemSystem& sys) {
  BiaxialStress s;
  const auto& w = sys.walls;
  s.height = w[kWallTop].a.y - w[kWallBottom].a.y;
  s.width = w[kWallRight].a.x - w[kWallLeft].a.x;
  s.sigma_1 = 0.5 * (w[kWallTop].reaction.y - w[kWallBottom].reaction.y) / s.width;
  s.sigma_3 = 0.5 * (w[kWallRight].reaction.x - w[kWallLeft].reaction.x) / s.height;
  const double area = s.height * s.width;
  s.sigma_3_lw = sys.contact_stress_sum[0] / area;
  s.sigma_1_lw = sys.contact_stress_sum[3] / area;
  return s;
}

double specimen_void_ratio(const DemSystem& sys) {
  double solid = 0;
  for (double r : sys.particles.radius) solid += kPi * r * r;
  const BiaxialStress s = biaxial_stress(sys);
  return s.height * s.width / solid - 1.0;
}

namespace {

double elapsed_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Number of disks touching each wall.
struct WallContacts {
  double bottom = 0, left = 0, right = 0, top = 0;
  double axial() const { return 0.5 * (bottom + top); }
  double lateral() const { return 0.5 * (left + right); }
};

WallContacts count_wall_contacts(const DemSystem& sys) {
  WallContacts c;
  const auto& p = sys.particles;
  const auto& w = sys.walls;
  const double yb = w[kWallBottom].a.y, yt = w[kWallTop].a.y, xl = w[kWallLeft].a.x, xr = w[kWallRight].a.x;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const double r = p.radius[i];
    c.bottom += p.y[i] - r < yb;
    c.top += p.y[i] + r > yt;
    c.left += p.x[i] - r < xl;
    c.right += p.x[i] + r > xr;
  }
  return c;
}

// A servo for a pair of opposite walls moving symmetrically: outward speed for a stress error
// (measured - target). Proportional part G e with G = alpha L/(K_n N_c dt) (docs/physics.md 8), so one
// step's wall motion changes the wall-contact stress by alpha e; the integral part accumulates
// G e / integral_steps per step and carries the steady speed a test needs (dilation, loading),
// which a proportional servo would buy with a lasting error.
// The wall-contact dashpots (c_n = 2 r_n sqrt(m K_n)) answer a wall speed at once, so the stress
// a wall's contacts gain in one step is (K_n dt + c_n) v N_c / L: the gain uses K_n dt + c_n in place
// of K_n dt (with the dashpot left out, alpha = 0.5 acts as about 1.5 here and the servo keeps the
// specimen ringing).
class PairServo {
 public:
  PairServo(const ServoParams& p, const DemSystem& sys) : p_(p) {
    const auto& law = sys.settings.jiang;
    double m = 0;
    for (std::size_t i = 0; i < sys.particles.size(); ++i) m += disk_mass(sys.particles.radius[i], sys.particles.density[i]);
    m /= std::max<std::size_t>(1, sys.particles.size());
    k_dt_ = law.normal_stiffness * sys.dt() + 2.0 * law.normal_damping_ratio * std::sqrt(m * law.normal_stiffness);
  }
  double operator()(double error, double length, double contacts) {
    const double g = p_.alpha * length / (k_dt_ * std::max(1.0, contacts));
    const double vp = g * error;
    if (p_.integral_steps > 0) integral_ = std::clamp(integral_ + vp / p_.integral_steps, -p_.max_speed, p_.max_speed);
    return std::clamp(vp + integral_, -p_.max_speed, p_.max_speed);
  }

 private:
  ServoParams p_;
  double k_dt_ = 0;  // K_n dt + c_n, N s/m
  double integral_ = 0;
};

void set_wall_speeds(DemSystem& sys, double axial_out, double lateral_out) {
  auto& w = sys.walls;
  w[kWallBottom].velocity = {0.0, -axial_out};
  w[kWallTop].velocity = {0.0, axial_out};
  w[kWallLeft].velocity = {-lateral_out, 0.0};
  w[kWallRight].velocity = {lateral_out, 0.0};
}

// Running mean of the stresses and sizes over a sampling interval.
struct StressMean {
  double n = 0, h = 0, w = 0, s1 = 0, s3 = 0, l1 = 0, l3 = 0, extra = 0;
  void add(const BiaxialStress& s, double x = 0) {
    n += 1; h += s.height; w += s.width; s1 += s.sigma_1; s3 += s.sigma_3; l1 += s.sigma_1_lw; l3 += s.sigma_3_lw;
    extra += x;
  }
  BiaxialStress mean() const {
    BiaxialStress s;
    if (n == 0) return s;
    s.height = h / n; s.width = w / n; s.sigma_1 = s1 / n; s.sigma_3 = s3 / n; s.sigma_1_lw = l1 / n; s.sigma_3_lw = l3 / n;
    return s;
  }
  double extra_mean() const { return n ? extra / n : 0.0; }
};

// Mean, 95th percentile and maximum of v (zeros if empty).
void summarize(std::vector<double> v, double& mean, double& p95, double& max) {
  mean = p95 = max = 0.0;
  if (v.empty()) return;
  double s = 0;
  for (double x : v) s += x;
  mean = s / static_cast<double>(v.size());
  std::sort(v.begin(), v.end());
  max = v.back();
  p95 = v[std::min(v.size() - 1, static_cast<std::size_t>(std::ceil(0.95 * static_cast<double>(v.size()))) - 1)];
}

double relative(double a, double b) { return std::fabs(a - b) / std::max(std::fabs(b), 1e-300); }

// |Love-Weber - wall|/wall of the worse of sigma_1 and sigma_3; the denominator is floored at a
// tenth of the reference stress, so a specimen near zero stress (liquefied) does not blow it up.
double stress_agreement(const BiaxialStress& s, double reference) {
  const double floor = 0.1 * reference;
  return std::max(std::fabs(s.sigma_1_lw - s.sigma_1) / std::max(std::fabs(s.sigma_1), floor),
                  std::fabs(s.sigma_3_lw - s.sigma_3) / std::max(std::fabs(s.sigma_3), floor));
}

double mean_density(const ParticleStore& p) {
  double s = 0;
  for (double d : p.density) s += d;
  return p.size() ? s / static_cast<double>(p.size()) : 0.0;
}

double solid_area(const ParticleStore& p) {
  double s = 0;
  for (double r : p.radius) s += kPi * r * r;
  return s;
}

}  // namespace

// ---- Procedures ---------------------------------------------------------------------------------

ConsolidationResult consolidate_isotropic(DemSystem& sys, double target, const BiaxialParams& p,
                                          const std::string& label) {
  ConsolidationResult res;
  sys.settings.local_damping = p.consolidation_local_damping;
  const double dt = sys.dt();
  PairServo axial(p.servo, sys), lateral(p.servo, sys);
  WallContacts nc = count_wall_contacts(sys);
  StressMean acc;
  Progress prog(label, static_cast<double>(p.consolidation_max_steps) * dt);
  const double t0 = sys.time;
  long steps = 0;
  while (true) {
    if (steps % p.servo.contact_count_interval == 0) nc = count_wall_contacts(sys);
    const BiaxialStress s = biaxial_stress(sys);
    set_wall_speeds(sys, axial(s.sigma_1 - target, s.width, nc.axial()),
                    lateral(s.sigma_3 - target, s.height, nc.lateral()));
    const bool check = (steps + 1) % p.check_interval == 0;
    const StepMeasures m = sys.advance(1, check);
    ++steps;
    acc.add(biaxial_stress(sys));
    if (!check) continue;
    const BiaxialStress a = acc.mean();
    acc = StressMean{};
    const double e1 = relative(a.sigma_1, target), e3 = relative(a.sigma_3, target);
    if (e1 < p.consolidation_tolerance && e3 < p.consolidation_tolerance && m.unbalanced_ratio() < p.consolidation_ratio) {
      res.steps = steps;
      res.sigma_1 = a.sigma_1;
      res.sigma_3 = a.sigma_3;
      res.unbalanced_ratio = m.unbalanced_ratio();
      break;
    }
    if (steps >= p.consolidation_max_steps) {
      char buf[300];
      std::snprintf(buf, sizeof buf,
                    "%s: the servo did not reach %.4g Pa within %ld steps (sigma_1 %.4g, sigma_3 %.4g Pa, unbalanced "
                    "ratio %.2e): raise consolidation_max_steps or loosen consolidation_tolerance",
                    label.c_str(), target, p.consolidation_max_steps, a.sigma_1, a.sigma_3, m.unbalanced_ratio());
      throw RunError(buf);
    }
    char extra[160];
    std::snprintf(extra, sizeof extra, "sigma_1 %.4g  sigma_3 %.4g Pa (target %.4g)  ratio %.2e", a.sigma_1, a.sigma_3,
                  target, m.unbalanced_ratio());
    prog.update(sys.time - t0, extra);
  }
  set_wall_speeds(sys, 0.0, 0.0);
  res.rattlers = quiet_rattlers(sys);
  res.void_ratio = specimen_void_ratio(sys);
  char extra[160];
  std::snprintf(extra, sizeof extra, "%ld steps, sigma_1 %.4g, sigma_3 %.4g Pa, e = %.4f, %zu rattlers stopped",
                res.steps, res.sigma_1, res.sigma_3, res.void_ratio, res.rattlers);
  prog.finish(extra);
  return res;
}

void set_mh_bond_rate(DemSystem& sys, const BiaxialParams& p, double rate) {
  const double q = mh_strength(p.mh.strength, p.temperature, p.back_pressure, rate);
  for (auto& b : sys.bonds)
    if (b.kind == kMhBond) mh_bond_strengths(p.mh.envelope, q, b.width, b);
}

DrainedResult run_drained_test(DemSystem& sys, const BiaxialParams& p, const std::string& label) {
  const auto t_start = std::chrono::steady_clock::now();
  DrainedResult r;
  sys.settings.local_damping = p.drained_local_damping;
  const double dt = sys.dt();
  const BiaxialStress s0 = biaxial_stress(sys);
  const double H0 = s0.height, W0 = s0.width, A0 = H0 * W0;
  const double d50 = median_diameter(sys.particles), rho = mean_density(sys.particles);
  r.strain_rate = p.axial_strain_rate > 0 ? p.axial_strain_rate
                                          : p.inertial_number / (d50 * std::sqrt(rho / p.confining_stress));
  const double v_full = 0.5 * r.strain_rate * H0;
  const long nominal = static_cast<long>(std::ceil(p.strain_target / (r.strain_rate * dt)));
  const long ramp = std::max(1L, static_cast<long>(p.ramp_fraction * static_cast<double>(nominal)));
  const long every = std::max(1L, nominal / std::max(1L, p.drained_samples));
  const long max_steps = 2 * nominal + ramp + 1000;
  r.bonds_before = sys.intact_bonds(kMhBond);
  PairServo lateral(p.servo, sys);
  WallContacts nc = count_wall_contacts(sys);
  StressMean acc;
  auto record = [&](const BiaxialStress& a) {
    const double e1 = (H0 - a.height) / H0, e3 = (W0 - a.width) / W0, ev = 1.0 - a.height * a.width / A0;
    r.eps_1.push_back(e1);
    r.eps_3.push_back(e3);
    r.eps_v.push_back(ev);
    r.q.push_back(a.sigma_1 - a.sigma_3);
    r.sigma_1.push_back(a.sigma_1);
    r.sigma_3.push_back(a.sigma_3);
    r.sigma_1_lw.push_back(a.sigma_1_lw);
    r.sigma_3_lw.push_back(a.sigma_3_lw);
    const double pm = 0.5 * (a.sigma_1 + a.sigma_3);
    r.inertial_number.push_back(pm > 0 ? r.strain_rate * d50 * std::sqrt(rho / pm) : 0.0);
  };
  record(s0);
  Progress prog(label, p.strain_target);
  long steps = 0;
  while (true) {
    if (steps % p.servo.contact_count_interval == 0) nc = count_wall_contacts(sys);
    const BiaxialStress s = biaxial_stress(sys);
    const double va = -v_full * std::min(1.0, static_cast<double>(steps + 1) / static_cast<double>(ramp));
    set_wall_speeds(sys, va, lateral(s.sigma_3 - p.confining_stress, s.height, nc.lateral()));
    sys.advance(1, false);
    ++steps;
    const BiaxialStress now = biaxial_stress(sys);
    acc.add(now);
    const double e1_now = (H0 - now.height) / H0;
    const bool done = e1_now >= p.strain_target;
    if (steps % every == 0 || done) {
      record(acc.mean());
      acc = StressMean{};
      char extra[160];
      std::snprintf(extra, sizeof extra, "eps_1 %.3f %%  q %.4g Pa  sigma_3 %.4g Pa", 100 * r.eps_1.back(), r.q.back(),
                    r.sigma_3.back());
      prog.update(e1_now, extra);
    }
    if (done) break;
    if (steps >= max_steps) {
      char buf[200];
      std::snprintf(buf, sizeof buf, "%s: axial strain %.4g after %ld steps, short of %.4g: the walls stalled",
                    label.c_str(), e1_now, steps, p.strain_target);
      throw RunError(buf);
    }
  }
  set_wall_speeds(sys, 0.0, 0.0);
  r.steps = steps;
  r.bonds_after = sys.intact_bonds(kMhBond);
  // Peak, residual, quality measures (the first sample is the state before loading).
  std::size_t ipk = 0;
  for (std::size_t k = 0; k < r.q.size(); ++k)
    if (r.q[k] > r.q[ipk]) ipk = k;
  r.peak_q = r.q[ipk];
  r.eps_at_peak = r.eps_1[ipk];
  const double eps_end = r.eps_1.back();
  double sres = 0, nres = 0;
  for (std::size_t k = 0; k < r.q.size(); ++k)
    if (r.eps_1[k] >= eps_end - p.residual_window) { sres += r.q[k]; nres += 1; }
  r.residual_q = nres > 0 ? sres / nres : r.q.back();
  std::vector<double> ags, ers;
  for (std::size_t k = 1; k < r.q.size(); ++k) {
    BiaxialStress a;
    a.sigma_1 = r.sigma_1[k]; a.sigma_3 = r.sigma_3[k]; a.sigma_1_lw = r.sigma_1_lw[k]; a.sigma_3_lw = r.sigma_3_lw[k];
    const double ag = stress_agreement(a, p.confining_stress), er = relative(r.sigma_3[k], p.confining_stress);
    ags.push_back(ag);
    ers.push_back(er);
    r.inertial_number_max = std::max(r.inertial_number_max, r.inertial_number[k]);
    if (r.eps_1[k] <= std::min(r.eps_at_peak, p.early_strain)) {
      r.stress_agreement_early = std::max(r.stress_agreement_early, ag);
      r.servo_error_early = std::max(r.servo_error_early, er);
    }
  }
  summarize(ags, r.stress_agreement_mean, r.stress_agreement_p95, r.stress_agreement_max);
  summarize(ers, r.servo_error_mean, r.servo_error_p95, r.servo_error_max);
  const double q0 = r.q.front();
  for (std::size_t k = 1; k < r.q.size(); ++k)
    if (r.q[k] - q0 >= p.cyclic_amplitude && r.eps_1[k] > 0) {
      r.modulus_at_amplitude = (r.q[k] - q0) / r.eps_1[k];
      break;
    }
  r.seconds = elapsed_since(t_start);
  char extra[200];
  std::snprintf(extra, sizeof extra, "peak q %.4g Pa at eps_1 %.2f %%, residual %.4g Pa; %ld steps; MH bonds %zu -> %zu",
                r.peak_q, 100 * r.eps_at_peak, r.residual_q, r.steps, r.bonds_before, r.bonds_after);
  prog.finish(extra);
  return r;
}

CyclicResult run_cyclic_test(DemSystem& sys, const BiaxialParams& p, double period, long cycles,
                             double feedforward_modulus, const std::string& label) {
  const auto t_start = std::chrono::steady_clock::now();
  CyclicResult r;
  sys.settings.local_damping = p.cyclic_local_damping;
  const double dt = sys.dt();
  const BiaxialStress s0 = biaxial_stress(sys);
  const double H0 = s0.height, W0 = s0.width, A0 = H0 * W0;
  r.sigma_3_initial = s0.sigma_3;
  r.q_initial = s0.q();
  const long every = std::max(1L, static_cast<long>(std::llround(period / dt / static_cast<double>(p.samples_per_cycle))));
  const long per_cycle = every * p.samples_per_cycle;
  r.period = static_cast<double>(per_cycle) * dt;
  const double qa = p.cyclic_amplitude, omega = 2.0 * kPi / r.period;
  r.bonds_before = sys.intact_bonds(kMhBond);
  // The deviator servo is gentle (cyclic_servo_alpha) and acts on the wall q filtered over
  // cyclic_servo_filter_steps; a feed-forward wall speed, the one an elastic specimen of modulus
  // feedforward_modulus needs to follow q(t), does most of the work. A stiff servo on the raw wall
  // reaction makes the walls jitter, and the dashpot work of that jitter shows up as loop area.
  ServoParams sp = p.servo;
  sp.alpha = p.cyclic_servo_alpha;
  PairServo axial(sp, sys);
  const double filter = 1.0 / std::max(1.0, p.cyclic_servo_filter_steps);
  double q_filtered = s0.q();
  double ff_old = feedforward_modulus, ff_switch_time = 0.0, ff_modulus_now = feedforward_modulus;
  WallContacts nc = count_wall_contacts(sys);
  StressMean acc;
  std::vector<double> ags;
  auto record = [&](double t, const BiaxialStress& a, double q_target) {
    r.time.push_back(t);
    r.eps_1.push_back((H0 - a.height) / H0);
    r.eps_3.push_back((W0 - a.width) / W0);
    r.q.push_back(a.sigma_1 - a.sigma_3);
    r.q_target.push_back(q_target);
    r.sigma_3.push_back(a.sigma_3);
    r.excess_pore_pressure.push_back(r.sigma_3_initial - a.sigma_3);
    ags.push_back(stress_agreement(a, p.confining_stress));
  };
  record(0.0, s0, r.q_initial);
  Progress prog(label, static_cast<double>(cycles) * r.period);
  const long total = cycles * per_cycle;
  long steps = 0;
  for (; steps < total;) {
    if (steps % p.servo.contact_count_interval == 0) nc = count_wall_contacts(sys);
    const BiaxialStress s = biaxial_stress(sys);
    const double t_next = static_cast<double>(steps + 1) * dt;
    const double q_target = r.q_initial + qa * std::sin(omega * t_next);
    q_filtered += filter * (s.q() - q_filtered);
    // The feed-forward speed is ramped in over the first 5 % of the period: a wall speed switched
    // on at once would send an elastic wave through the specimen.
    // A new modulus (measured on the cycle just ended) is blended in over 10 % of the next period,
    // for the same reason.
    const double ramp = std::min(1.0, t_next / (0.05 * r.period));
    const double blend = std::min(1.0, (t_next - ff_switch_time) / (0.1 * r.period));
    const double ff_modulus = ff_old + (feedforward_modulus - ff_old) * blend;
    ff_modulus_now = ff_modulus;
    const double v_ff = ff_modulus > 0 ? -0.5 * H0 * qa * omega * std::cos(omega * t_next) / ff_modulus * ramp : 0.0;
    const double va = std::clamp(v_ff + axial(q_filtered - q_target, s.width, nc.axial()), -p.servo.max_speed,
                                 p.servo.max_speed);
    // Constant area: the lateral walls go where W H = A_0 after this step's axial motion.
    const double h_next = s.height + 2.0 * va * dt;
    const double vl = 0.5 * (A0 / h_next - s.width) / dt;
    set_wall_speeds(sys, va, vl);
    sys.advance(1, false);
    ++steps;
    const BiaxialStress now = biaxial_stress(sys);
    r.area_error_max = std::max(r.area_error_max, relative(now.height * now.width, A0));
    acc.add(now, q_target);
    if (steps % every != 0) continue;
    record(static_cast<double>(steps) * dt, acc.mean(), acc.extra_mean());
    acc = StressMean{};
    r.q_tracking_error_max = std::max(r.q_tracking_error_max, std::fabs(r.q.back() - r.q_target.back()) / qa);
    if (steps % per_cycle == 0) {
      const std::size_t c = static_cast<std::size_t>(steps / per_cycle) - 1;
      const std::size_t a = c * static_cast<std::size_t>(p.samples_per_cycle), b = a + p.samples_per_cycle;
      std::vector<double> e(r.eps_1.begin() + a, r.eps_1.begin() + b + 1), q(r.q.begin() + a, r.q.begin() + b + 1);
      r.loops.push_back(loop_measures(e, q));
      // The feed-forward follows the specimen: the modulus of the cycle just measured.
      if (std::isfinite(r.loops.back().E_d) && r.loops.back().E_d > 0) {
        ff_old = ff_modulus_now;
        feedforward_modulus = r.loops.back().E_d;
        ff_switch_time = static_cast<double>(steps) * dt;
      }
      r.cycle_excess_pore_pressure.push_back(r.excess_pore_pressure.back());
      char extra[200];
      std::snprintf(extra, sizeof extra, "cycle %zu: E_d %.4g Pa, lambda_d %.3e, du %.4g Pa", c + 1, r.loops.back().E_d,
                    r.loops.back().damping_ratio, r.cycle_excess_pore_pressure.back());
      prog.update(static_cast<double>(steps) * dt, extra, true);
    }
    if (r.sigma_3.back() < p.liquefaction_ratio * r.sigma_3_initial) {
      r.liquefied = true;
      char buf[200];
      std::snprintf(buf, sizeof buf, "%s: sigma'_3 fell to %.3g Pa (below %.2g of %.4g Pa) in cycle %ld: liquefied, stopped",
                    label.c_str(), r.sigma_3.back(), p.liquefaction_ratio, r.sigma_3_initial, steps / per_cycle + 1);
      log_info(buf);
      break;
    }
  }
  set_wall_speeds(sys, 0.0, 0.0);
  r.steps = steps;
  r.bonds_after = sys.intact_bonds(kMhBond);
  summarize(ags, r.stress_agreement_mean, r.stress_agreement_p95, r.stress_agreement_max);
  // Elastic wave crossings of the specimen height per period, with the wave speed sqrt(E_d/rho_bulk).
  std::vector<double> ed;
  for (const auto& l : r.loops) ed.push_back(l.E_d);
  const double e_mean = mean_of_range(ed, 1, 9);
  const double rho_bulk = mean_density(sys.particles) * solid_area(sys.particles) / A0;
  if (std::isfinite(e_mean) && e_mean > 0) r.wave_crossings = r.period * std::sqrt(e_mean / rho_bulk) / H0;
  r.seconds = elapsed_since(t_start);
  char extra[200];
  std::snprintf(extra, sizeof extra, "%zu cycles of %.4g s, %ld steps; area error %.2e; MH bonds %zu -> %zu",
                r.loops.size(), r.period, r.steps, r.area_error_max, r.bonds_before, r.bonds_after);
  prog.finish(extra);
  return r;
}

BiaxialReport run_biaxial(DemSystem& sys, const BiaxialParams& p) {
  validate(p);
  const auto t_start = std::chrono::steady_clock::now();
  BiaxialReport rep;
  sys.settings.accumulate_stress = true;
  sys.gravity = {0.0, 0.0};
  rep.disks = sys.particles.size();
  rep.d50 = median_diameter(sys.particles);
  rep.dt = sys.dt();
  rep.solid_area = solid_area(sys.particles);
  {
    char line[200];
    std::snprintf(line, sizeof line, "calibrate-biaxial: %zu disks, d50 %.4g m, dt %.4g s, e = %.4f before consolidation",
                  rep.disks, rep.d50, rep.dt, specimen_void_ratio(sys));
    log_info(line);
  }
  rep.bonding_state = consolidate_isotropic(sys, p.bonding_stress, p, "biaxial: consolidation to the bonding stress");
  const double area = mean_disk_area(sys.particles);
  double check_s = p.period_check_saturation;
  if (check_s < 0) check_s = *std::max_element(p.saturations.begin(), p.saturations.end());
  const double period = 1.0 / (p.frequency * p.time_compression);
  for (double S : p.saturations) {
    SaturationRun run;
    run.saturation = S;
    const std::string name = saturation_group_name(S);
    DemSystem spec = sys;  // every saturation starts from the same specimen
    if (S > 0) {
      MhBondParams mh = p.mh;
      mh.saturation = S;
      mh.strain_rate = 1.0;  // reference rate; each test sets its own below
      if (p.reference_saturation > 0)
        mh.reference_width = mh_bond_width(mh.width, p.reference_saturation, area, 0.5 * rep.d50, 0.5 * rep.d50, 0.0);
      run.reference_width = mh.reference_width > 0 ? mh.reference_width
                                                   : mh_bond_width(mh.width, S, area, 0.5 * rep.d50, 0.5 * rep.d50, 0.0);
      run.bonds = install_mh_bonds(
          spec, mh, [](uint32_t, uint32_t) { return true; },
          [&](double, double) { return std::make_pair(p.temperature, p.back_pressure); });
      spec.check_time_step();
      char line[240];
      std::snprintf(line, sizeof line,
                    "%s: %zu MH bonds installed at %.4g Pa: mean B %.4g m, q_max %.4g Pa, R_c %.4g N/m; B_ref %.4g m",
                    name.c_str(), run.bonds.installed, p.bonding_stress, run.bonds.mean_width, run.bonds.mean_q_max,
                    run.bonds.mean_compressive_strength, run.reference_width);
      log_info(line);
    }
    run.consolidation = consolidate_isotropic(spec, p.confining_stress, p, name + ": consolidation to sigma'_3");
    {
      DemSystem d = spec;
      set_mh_bond_rate(d, p, 1.0);  // docs/physics.md 8: the reference rate in Eq 1 (log term 0)
      run.drained = run_drained_test(d, p, name + ": drained");
      run.drained.bond_strain_rate = 1.0;
    }
    // Nominal (uncompressed) strain rate of the cyclic test for Eq 1: 4 f eps_a, with eps_a from
    // the drained secant modulus at the cyclic amplitude.
    double rate = 1.0;
    if (run.drained.modulus_at_amplitude > 0)
      rate = 4.0 * p.frequency * (p.cyclic_amplitude / run.drained.modulus_at_amplitude) * 100.0 * 60.0;
    {
      DemSystem c = spec;
      set_mh_bond_rate(c, p, rate);
      run.cyclic = run_cyclic_test(c, p, period, p.cycles, run.drained.modulus_at_amplitude, name + ": undrained cyclic");
      run.cyclic.bond_strain_rate = rate;
    }
    if (p.period_check_cycles >= 2 && std::fabs(S - check_s) < 1e-12 && !run.cyclic.liquefied) {
      DemSystem c = spec;
      set_mh_bond_rate(c, p, rate);
      run.check = run_cyclic_test(c, p, period * p.period_check_factor, p.period_check_cycles,
                                  run.drained.modulus_at_amplitude,
                                  name + ": cyclic period check");
      run.check.bond_strain_rate = rate;
      std::vector<double> e_main, e_check;
      for (const auto& l : run.cyclic.loops) e_main.push_back(l.E_d);
      for (const auto& l : run.check.loops) e_check.push_back(l.E_d);
      const std::size_t last = static_cast<std::size_t>(p.period_check_cycles) - 1;
      const double a = mean_of_range(e_main, 1, last), b = mean_of_range(e_check, 1, last);
      run.period_checked = std::isfinite(a) && std::isfinite(b);
      run.period_check_difference = run.period_checked ? std::fabs(b - a) / std::fabs(a) : 0.0;
      std::vector<double> l_main, l_check;
      for (const auto& l : run.cyclic.loops) l_main.push_back(l.damping_ratio);
      for (const auto& l : run.check.loops) l_check.push_back(l.damping_ratio);
      run.period_check_damping_ratio = mean_of_range(l_check, 1, last) / mean_of_range(l_main, 1, last);
      char line[300];
      std::snprintf(line, sizeof line,
                    "%s: period check: E_d %.4g Pa (T = %.4g s) vs %.4g Pa (T = %.4g s): %.2f %%%s; lambda_d ratio %.3f",
                    name.c_str(), a, run.cyclic.period, b, run.check.period, 100 * run.period_check_difference,
                    run.period_check_difference > 0.05 ? " (above 5 %: lower time_compression)" : "",
                    run.period_check_damping_ratio);
      log_info(line);
    }
    rep.runs.push_back(std::move(run));
  }
  rep.seconds = elapsed_since(t_start);
  return rep;
}

}  // namespace mhslide
