#include "walls/base_motion.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "core/error.hpp"

namespace mhslide {

namespace {
constexpr double kPi = 3.14159265358979323846;

struct Sample { double t, a; };

std::vector<Sample> read_record(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError("base_record: cannot open '" + path + "'; give a CSV of prototype time (s), acceleration (g)");
  std::vector<Sample> out;
  std::string line;
  long lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    for (auto& c : line) if (c == ',' || c == ';' || c == '\t') c = ' ';
    std::istringstream ss(line);
    double t = 0, a = 0;
    if (!(ss >> t >> a)) {
      if (out.empty()) continue;  // a header line
      throw InputError("base_record: " + path + " line " + std::to_string(lineno) +
                       " is not 'time, acceleration'; the record needs two numeric columns (s, g)");
    }
    if (!std::isfinite(t) || !std::isfinite(a))
      throw InputError("base_record: " + path + " line " + std::to_string(lineno) + " holds a non-finite number");
    if (!out.empty() && !(t > out.back().t))
      throw InputError("base_record: " + path + " line " + std::to_string(lineno) + ": times must increase");
    out.push_back({t, a});
  }
  if (out.size() < 3) throw InputError("base_record: " + path + " has fewer than 3 samples");
  return out;
}
}  // namespace

double BaseMotion::amplitude_at(double tau) const {
  if (tau <= 0) return 0;
  if (tau < t_up_) return peak_ * tau / t_up_;
  if (tau <= t_up_ + t_hold_) return peak_;
  const double td = tau - t_up_ - t_hold_;
  if (td < t_down_) return peak_ * (1.0 - td / t_down_);
  return 0;
}

double BaseMotion::amplitude_rate(double tau) const {
  if (tau <= 0) return 0;
  if (tau < t_up_) return peak_ / t_up_;
  if (tau <= t_up_ + t_hold_) return 0;
  if (tau - t_up_ - t_hold_ < t_down_) return -peak_ / t_down_;
  return 0;
}

namespace {
// Uniform-grid record lookups: index and fraction of t (t from the input start).
inline bool locate(double t, double dt, std::size_t n, std::size_t& k, double& s) {
  if (t <= 0 || n < 2) return false;
  const double x = t / dt;
  if (x >= static_cast<double>(n - 1)) return false;
  k = static_cast<std::size_t>(x);
  s = x - static_cast<double>(k);
  return true;
}
}  // namespace

double BaseMotion::displacement(double t) const {
  if (!enabled_) return 0;
  const double tau = t - start_;
  if (from_record_) {
    std::size_t k;
    double s;
    if (!locate(tau, record_dt_, rec_disp_.size(), k, s)) return 0;
    // Cubic Hermite with the integrated velocity as slope: C1 and consistent with velocity().
    const double h00 = (1 + 2 * s) * (1 - s) * (1 - s), h10 = s * (1 - s) * (1 - s), h01 = s * s * (3 - 2 * s),
                 h11 = s * s * (s - 1);
    return h00 * rec_disp_[k] + h10 * record_dt_ * rec_vel_[k] + h01 * rec_disp_[k + 1] + h11 * record_dt_ * rec_vel_[k + 1];
  }
  if (tau <= 0 || tau >= t_up_ + t_hold_ + t_down_) return 0;
  return -amplitude_at(tau) / (omega_ * omega_) * std::sin(omega_ * tau);
}

double BaseMotion::velocity(double t) const {
  if (!enabled_) return 0;
  const double tau = t - start_;
  if (from_record_) {
    std::size_t k;
    double s;
    if (!locate(tau, record_dt_, rec_vel_.size(), k, s)) return 0;
    return (1 - s) * rec_vel_[k] + s * rec_vel_[k + 1];
  }
  if (tau <= 0 || tau >= t_up_ + t_hold_ + t_down_) return 0;
  const double w = omega_;
  return -amplitude_rate(tau) / (w * w) * std::sin(w * tau) - amplitude_at(tau) / w * std::cos(w * tau);
}

double BaseMotion::acceleration(double t) const {
  if (!enabled_) return 0;
  const double tau = t - start_;
  if (from_record_) {
    std::size_t k;
    double s;
    if (!locate(tau, record_dt_, rec_acc_.size(), k, s)) return 0;
    return (1 - s) * rec_acc_[k] + s * rec_acc_[k + 1];
  }
  if (tau <= 0 || tau >= t_up_ + t_hold_ + t_down_) return 0;
  const double w = omega_;
  // x = -(A/w^2) sin: x'' = A sin - 2 (A'/w) cos (A'' = 0 between the kinks).
  return amplitude_at(tau) * std::sin(w * tau) - 2.0 * amplitude_rate(tau) / w * std::cos(w * tau);
}

double BaseMotion::nominal_acceleration(double t) const {
  if (!enabled_) return 0;
  const double tau = t - start_;
  if (from_record_) {
    std::size_t k;
    double s;
    if (!locate(tau, record_dt_, rec_nominal_.size(), k, s)) return 0;
    return (1 - s) * rec_nominal_[k] + s * rec_nominal_[k + 1];
  }
  return amplitude_at(tau) * std::sin(omega_ * tau);
}

std::string BaseMotion::describe() const { return description_; }

BaseMotion make_base_motion(const BaseShakingParams& p, double scale_N, double g) {
  BaseMotion m;
  m.enabled_ = p.enabled;
  if (!p.enabled) {
    m.description_ = "no base shaking";
    return m;
  }
  const double N = scale_N > 0 ? scale_N : 1.0;
  m.start_ = p.start_time / N;
  char buf[400];
  if (p.record.empty()) {
    if (!(p.frequency > 0)) throw InputError("base_frequency must be positive (Hz, prototype)");
    if (p.ramp_up_cycles < 0 || p.hold_cycles < 0 || p.ramp_down_cycles < 0)
      throw InputError("base shaking cycle counts must be >= 0");
    const double f_model = p.frequency * N;
    m.omega_ = 2 * kPi * f_model;
    m.peak_ = p.amplitude * g * N;
    m.t_up_ = p.ramp_up_cycles / f_model;
    m.t_hold_ = p.hold_cycles / f_model;
    m.t_down_ = p.ramp_down_cycles / f_model;
    m.end_ = m.start_ + m.t_up_ + m.t_hold_ + m.t_down_;
    std::snprintf(buf, sizeof buf,
                  "base shaking: %.4g Hz (model %.4g Hz), peak %.3g g (model %.4g m/s^2), %.4g/%.4g/%.4g cycles up/hold/down, "
                  "prototype %.4g-%.4g s; displacement amplitude %.3g m model",
                  p.frequency, f_model, p.amplitude, m.peak_, p.ramp_up_cycles, p.hold_cycles, p.ramp_down_cycles,
                  p.start_time, m.end_ * N, m.peak_ / (m.omega_ * m.omega_));
    m.description_ = buf;
    return m;
  }
  // Record: resample on a uniform grid at the smallest interval, convert, integrate, correct.
  auto rec = read_record(p.record);
  double dt_min = 1e300;
  for (std::size_t k = 1; k < rec.size(); ++k) dt_min = std::min(dt_min, rec[k].t - rec[k - 1].t);
  const double t0 = rec.front().t, T = rec.back().t - t0;
  const std::size_t n = static_cast<std::size_t>(std::ceil(T / dt_min - 1e-9)) + 1;
  if (n > 50'000'000) throw InputError("base_record: the record's smallest interval is too small for its length");
  const double dt_p = T / static_cast<double>(n - 1);
  std::vector<double> acc(n);
  std::size_t j = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const double t = t0 + dt_p * static_cast<double>(k);
    while (j + 2 < rec.size() && rec[j + 1].t < t) ++j;
    const double s = std::clamp((t - rec[j].t) / (rec[j + 1].t - rec[j].t), 0.0, 1.0);
    acc[k] = ((1 - s) * rec[j].a + s * rec[j + 1].a) * g * N;  // g (prototype) -> m/s^2 (model)
  }
  const double dt = dt_p / N;  // model s
  m.record_dt_ = dt;
  m.rec_nominal_ = acc;
  std::vector<double> vel(n, 0.0), disp(n, 0.0);
  for (std::size_t k = 1; k < n; ++k) {
    vel[k] = vel[k - 1] + 0.5 * dt * (acc[k - 1] + acc[k]);
    disp[k] = disp[k - 1] + 0.5 * dt * (vel[k - 1] + vel[k]) + dt * dt / 12.0 * (acc[k - 1] - acc[k]);
  }
  // Baseline: subtract c2 t^2 + c3 t^3, which keeps rest at the start and brings the box to rest
  // at its starting position at the end (x(T) = v(T) = 0).
  const double Tm = dt * static_cast<double>(n - 1), dT = disp.back(), vT = vel.back();
  const double c3 = (vT * Tm - 2.0 * dT) / (Tm * Tm * Tm);
  const double c2 = (dT - c3 * Tm * Tm * Tm) / (Tm * Tm);
  for (std::size_t k = 0; k < n; ++k) {
    const double t = dt * static_cast<double>(k);
    disp[k] -= c2 * t * t + c3 * t * t * t;
    vel[k] -= 2 * c2 * t + 3 * c3 * t * t;
    acc[k] -= 2 * c2 + 6 * c3 * t;
  }
  m.from_record_ = true;
  m.rec_disp_ = std::move(disp);
  m.rec_vel_ = std::move(vel);
  m.rec_acc_ = std::move(acc);
  m.end_ = m.start_ + Tm;
  double peak = 0;
  for (double a : m.rec_nominal_) peak = std::max(peak, std::fabs(a));
  std::snprintf(buf, sizeof buf,
                "base shaking from record %s: %zu samples, %.4g s prototype, peak %.3g g; baseline correction "
                "%.3g m/s^2 model at most",
                p.record.c_str(), rec.size(), T, peak / (g * N), std::max(std::fabs(2 * c2), std::fabs(2 * c2 + 6 * c3 * Tm)));
  m.description_ = buf;
  return m;
}

}  // namespace mhslide
