#pragma once
// Lock-in demodulation at the input frequency, window means and percentiles: the arithmetic behind
// shake-couple's amp_A/amp_B, soil_pressure_* columns and lock-in profile (docs/shaking.md,
// "Monitoring: A, B, lock-in, soil pore pressure"; docs/physics.md 13.1-13.3). Pure: no DEM, no fluid,
// no I/O; tests/unit/test_lockin.cpp checks it on analytic signals.
//
// Time is cut into windows [start + k L, start + (k + 1) L) (L: one input period, or the hold
// cycles). In each window every channel's samples y(t) are fitted by least squares to
//     y ~ m + s tau + a cos(theta) + b sin(theta),
//     theta = 2 pi f (t - t_k),   tau = (t - t_k) / L - 1/2,   t_k the window's start,
// and the window reports the mean m (the signal's mean over the window: tau and, over whole
// periods, the sinusoid average to zero) and the amplitude sqrt(a^2 + b^2) at the reference
// frequency f. With equally spaced samples and a whole number of them per period this is the
// classic lock-in (a = (2/n) sum y cos theta, m = (1/n) sum y); fitting the four terms together
// keeps m and the amplitude exact when a period does not hold a whole number of samples (the fluid
// step, 1.7e-5 s, gives 19.6 a period at 3 kHz: a plain sample mean would leak up to 1/20 of the
// amplitude into the mean) and keeps a linear drift of the signal out of the amplitude.
//
// Every channel shares the sample times, so the 4 x 4 normal matrix is summed once and inverted
// once per window; each channel adds 4 products per sample and costs 16 per window to solve.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include "core/line_fit.hpp"

namespace mhslide::lockin {

inline constexpr int kTerms = 4;  // 1, tau, cos theta, sin theta
// A window's fit needs at least this many samples: 4 unknowns, and twice that so that one
// window's fit is not an interpolation of its samples.
inline constexpr std::size_t kMinSamples = 8;
inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
inline constexpr double kTwoPi = 6.283185307179586476925;

// The sums of one window. `channel_sums` holds sum(y phi_j) for j = 0..3, channel after channel.
// `flag` (optional, one per channel) is the AND of the per-sample flags given to add_sample, e.g.
// "the cell was soil at every sample of the window".
struct Accumulator {
  double frequency = 0;      // Hz: the reference
  double start = 0;          // s: windows start at start + k length
  double length = 0;         // s
  int64_t window = 0;        // index k of the window being summed
  bool complete = false;     // the sums began at (or before) the window's start
  uint64_t samples = 0;      // in the window being summed
  std::array<double, 10> basis{};  // sum(phi_i phi_j), i <= j, row by row
  std::vector<double> channel_sums;
  std::vector<uint8_t> flag;
  std::size_t channels() const { return channel_sums.size() / kTerms; }
  int64_t window_of(double t) const { return static_cast<int64_t>(std::floor((t - start) / length)); }
  double window_start(int64_t k) const { return start + static_cast<double>(k) * length; }
};

// One channel's fit over a window.
struct Fit {
  double mean = kNaN;       // m
  double amplitude = kNaN;  // sqrt(a^2 + b^2)
  double phase = kNaN;      // atan2(-b, a): y ~ amplitude cos(theta + phase)
  double drift = kNaN;      // s: the fitted change over the window
};

// The inverse of a window's normal matrix, or invalid: the window was not complete (it began before
// the sums did), held fewer than kMinSamples samples, or its samples do not determine the four
// terms (a Cholesky pivot below 1e-10 of the diagonal's scale).
struct Solution {
  bool valid = false;
  std::array<double, 16> inverse{};
};

// Starts summing at time t_first (the run's start): the first window counts as complete only if
// t_first lies at its start (within 1e-9 of the window's length).
inline void start(Accumulator& a, double frequency, double window_start, double window_length, std::size_t channels,
                  bool with_flags, double t_first) {
  a.frequency = frequency;
  a.start = window_start;
  a.length = window_length;
  a.window = a.window_of(t_first);
  a.complete = t_first - a.window_start(a.window) <= 1e-9 * window_length;
  a.samples = 0;
  a.basis.fill(0.0);
  a.channel_sums.assign(channels * kTerms, 0.0);
  a.flag.assign(with_flags ? channels : 0, 1);
}

// The basis at time t in window k.
inline std::array<double, kTerms> basis_at(const Accumulator& a, int64_t k, double t) {
  const double u = (t - a.window_start(k));
  const double theta = kTwoPi * a.frequency * u;
  return {1.0, u / a.length - 0.5, std::cos(theta), std::sin(theta)};
}

// True if a sample at t would fall beyond the window being summed (close it first).
inline bool ends_before(const Accumulator& a, double t) { return a.window_of(t) > a.window; }

// Moves on to the window holding t, discarding the sums; the new window is complete (the sums
// have run since before its start).
inline void next_window(Accumulator& a, double t) {
  a.window = a.window_of(t);
  a.complete = true;
  a.samples = 0;
  a.basis.fill(0.0);
  std::fill(a.channel_sums.begin(), a.channel_sums.end(), 0.0);
  std::fill(a.flag.begin(), a.flag.end(), uint8_t{1});
}

// Adds the sample y[0..channels) at time t (which must lie in the window being summed: call
// ends_before / next_window first). flags (optional) are ANDed into a.flag.
inline void add_sample(Accumulator& a, double t, const double* y, const uint8_t* flags = nullptr) {
  const auto phi = basis_at(a, a.window, t);
  int n = 0;
  for (int i = 0; i < kTerms; ++i)
    for (int j = i; j < kTerms; ++j) a.basis[n++] += phi[i] * phi[j];
  const std::size_t nc = a.channels();
  double* s = a.channel_sums.data();
  for (std::size_t c = 0; c < nc; ++c, s += kTerms) {
    const double v = y[c];
    s[0] += v;
    s[1] += v * phi[1];
    s[2] += v * phi[2];
    s[3] += v * phi[3];
  }
  if (flags && !a.flag.empty())
    for (std::size_t c = 0; c < nc; ++c) a.flag[c] &= flags[c];
  ++a.samples;
}

// Inverts the window's normal matrix (Cholesky, then the four unit right-hand sides).
inline Solution solve(const Accumulator& a) {
  Solution s;
  if (!a.complete || a.samples < kMinSamples) return s;
  double M[kTerms][kTerms];
  int n = 0;
  for (int i = 0; i < kTerms; ++i)
    for (int j = i; j < kTerms; ++j) M[i][j] = M[j][i] = a.basis[n++];
  double scale = 0;
  for (int i = 0; i < kTerms; ++i) scale = std::max(scale, M[i][i]);
  double L[kTerms][kTerms] = {};
  for (int j = 0; j < kTerms; ++j) {
    double d = M[j][j];
    for (int k = 0; k < j; ++k) d -= L[j][k] * L[j][k];
    if (!(d > 1e-10 * scale)) return s;
    L[j][j] = std::sqrt(d);
    for (int i = j + 1; i < kTerms; ++i) {
      double v = M[i][j];
      for (int k = 0; k < j; ++k) v -= L[i][k] * L[j][k];
      L[i][j] = v / L[j][j];
    }
  }
  for (int c = 0; c < kTerms; ++c) {  // column c of the inverse: L L^T x = e_c
    double z[kTerms], x[kTerms];
    for (int i = 0; i < kTerms; ++i) {
      double v = i == c ? 1.0 : 0.0;
      for (int k = 0; k < i; ++k) v -= L[i][k] * z[k];
      z[i] = v / L[i][i];
    }
    for (int i = kTerms - 1; i >= 0; --i) {
      double v = z[i];
      for (int k = i + 1; k < kTerms; ++k) v -= L[k][i] * x[k];
      x[i] = v / L[i][i];
    }
    for (int i = 0; i < kTerms; ++i) s.inverse[i * kTerms + c] = x[i];
  }
  s.valid = true;
  return s;
}

// Channel c's fit (NaN fields if the solution is invalid).
inline Fit fit(const Accumulator& a, const Solution& s, std::size_t c) {
  Fit f;
  if (!s.valid) return f;
  const double* r = a.channel_sums.data() + c * kTerms;
  double coef[kTerms];
  for (int i = 0; i < kTerms; ++i) {
    double v = 0;
    for (int j = 0; j < kTerms; ++j) v += s.inverse[i * kTerms + j] * r[j];
    coef[i] = v;
  }
  f.mean = coef[0];
  f.drift = coef[1];
  f.amplitude = std::hypot(coef[2], coef[3]);
  f.phase = std::atan2(-coef[3], coef[2]);
  return f;
}

// How far a channel's oscillation lags the reference's, in radians wrapped to (-pi, pi]: the
// reference's phase minus the channel's (y ~ A cos(theta + phase)).
inline double phase_lag(double reference_phase, double channel_phase) {
  double d = reference_phase - channel_phase;
  d = std::remainder(d, kTwoPi);  // (-pi, pi]
  return d <= -0.5 * kTwoPi ? d + kTwoPi : d;
}

// The shear-wave speed a vertical line's lock-in phases imply, from the travel time of the wave up
// from the base: heights z_k above the base (increasing), their lags phi_k behind the input (rad,
// wrapped) and amplitude ratios a_k. From the lowest point up, while a_k >= min_ratio, the lags are
// unwrapped (each step taken within +-pi of the last) and fitted by least squares phi = phi_0 + w z / V:
// V = w / slope, w = 2 pi frequency. A travelling wave gives its speed; a standing wave (lags that
// stay put between nodes) gives a large or negative value, reported as it comes. NaN with fewer than
// three points or a zero slope.
inline double travel_time_shear_speed(const std::vector<double>& z, const std::vector<double>& lag,
                                      const std::vector<double>& ratio, double frequency, double min_ratio,
                                      std::size_t* used = nullptr) {
  std::vector<double> zs, ps;
  for (std::size_t k = 0; k < z.size() && k < lag.size() && k < ratio.size(); ++k) {
    if (!(ratio[k] >= min_ratio) || !std::isfinite(lag[k]) || !std::isfinite(z[k])) break;
    double phi = lag[k];
    if (!ps.empty()) phi = ps.back() + std::remainder(phi - ps.back(), kTwoPi);
    zs.push_back(z[k]);
    ps.push_back(phi);
  }
  if (used) *used = zs.size();
  if (zs.size() < 3) return kNaN;
  const double slope = least_squares_slope(zs, ps);  // rad per m
  if (!std::isfinite(slope) || slope == 0) return kNaN;
  return kTwoPi * frequency / slope;
}

// The q-th percentile (0..100) of the finite values, linear between the order statistics (numpy's
// default, so that a Python check of the same values agrees); NaN if there are none. Reorders v.
inline double percentile(std::vector<double>& v, double q) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
  if (v.empty()) return kNaN;
  const double pos = (static_cast<double>(v.size()) - 1.0) * q / 100.0;
  const auto k = static_cast<std::size_t>(std::floor(pos));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  const double lo = v[k];
  if (k + 1 >= v.size()) return lo;
  const double hi = *std::min_element(v.begin() + static_cast<std::ptrdiff_t>(k) + 1, v.end());
  return lo + (pos - static_cast<double>(k)) * (hi - lo);
}

}  // namespace mhslide::lockin
