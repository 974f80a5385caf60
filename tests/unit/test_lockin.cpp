// The lock-in / window-mean / percentile arithmetic of shake-couple's monitoring (lib/scene/lockin.hpp):
// analytic signals recovered to round-off, window bookkeeping, numpy's percentile.
#include <catch2/catch.hpp>
#include <cmath>
#include <random>
#include <vector>

#include "io/postprocess.hpp"
#include "scene/lockin.hpp"

using namespace mhslide;

namespace {
constexpr double kPi = 3.14159265358979323846;

// Feeds samples t_0 < t_1 < ... through the accumulator; each closed window's fit of every channel.
struct Closed {
  int64_t window;
  bool valid;
  std::vector<lockin::Fit> fits;
};
template <class Signal>
std::vector<Closed> run(lockin::Accumulator& a, const std::vector<double>& times, std::size_t channels, Signal signal) {
  std::vector<Closed> out;
  std::vector<double> y(channels);
  for (double t : times) {
    if (lockin::ends_before(a, t)) {
      const auto s = lockin::solve(a);
      Closed c{a.window, s.valid, {}};
      for (std::size_t k = 0; k < channels; ++k) c.fits.push_back(lockin::fit(a, s, k));
      out.push_back(c);
      lockin::next_window(a, t);
    }
    for (std::size_t k = 0; k < channels; ++k) y[k] = signal(k, t);
    lockin::add_sample(a, t, y.data());
  }
  return out;
}
}  // namespace

TEST_CASE("lock-in: mean, drift, amplitude and phase of an analytic signal, irregular samples, to round-off", "[unit]") {
  // The study's model input: 3 kHz; samples about every fluid step (1.7e-5 s, 19.6 a period) with
  // a +-30 % jitter, so no period holds a whole number of them and none are equally spaced.
  const double f = 3000.0, T = 1.0 / f, t0 = 2.5e-4;  // the input starts at t0
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> jitter(0.7, 1.3);
  std::vector<double> times;
  for (double t = 0.0; t < t0 + 12 * T; t += 1.7e-5 * jitter(rng)) times.push_back(t);
  const std::size_t channels = 3;
  const double mean[3] = {0.0, 1.5e4, -2.0e3}, amp[3] = {4905.0, 7.3e3, 0.0}, phase[3] = {0.0, 0.9, 0.0};
  const double drift[3] = {0.0, 0.0, 40.0};  // per window
  lockin::Accumulator a;
  lockin::start(a, f, t0, T, channels, false, times.front());
  const auto closed = run(a, times, channels, [&](std::size_t c, double t) {
    const double u = t - a.window_start(a.window_of(t));
    return mean[c] + drift[c] * (u / T - 0.5) + amp[c] * std::cos(2 * kPi * f * u + phase[c]);
  });
  // Windows -1 (from t = 0, which is not its start: incomplete) to 10.
  REQUIRE(closed.size() == 12);
  CHECK(closed.front().window == -1);
  CHECK_FALSE(closed.front().valid);
  for (std::size_t w = 1; w < closed.size(); ++w) {
    REQUIRE(closed[w].valid);
    for (std::size_t c = 0; c < channels; ++c) {
      const auto& fit = closed[w].fits[c];
      // Round-off: the normal equations square the basis' condition number (about 4 here), so
      // a few 1e-15 of the largest term.
      const double scale = std::abs(mean[c]) + amp[c] + std::abs(drift[c]) + 1.0;
      CHECK(std::abs(fit.mean - mean[c]) <= 1e-12 * scale);
      CHECK(std::abs(fit.amplitude - amp[c]) <= 1e-12 * scale);
      CHECK(std::abs(fit.drift - drift[c]) <= 1e-12 * scale);
      if (amp[c] > 0) CHECK(std::abs(std::remainder(fit.phase - phase[c], 2 * kPi)) <= 1e-12);
    }
  }
}

TEST_CASE("lock-in: equally spaced samples, a whole number a period, reduce to the classic lock-in", "[unit]") {
  const double f = 3000.0, T = 1.0 / f;
  const int n = 30;
  lockin::Accumulator a;
  lockin::start(a, f, 0.0, T, 1, false, 0.0);
  CHECK(a.complete);  // the run starts at a window's start
  std::mt19937_64 rng(11);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::vector<double> y;
  for (int k = 0; k < n; ++k) {
    const double t = k * T / n, v = 2.0 + 3.0 * std::sin(2 * kPi * f * t) + noise(rng);
    y.push_back(v);
    lockin::add_sample(a, t, &v);
  }
  double c = 0, s = 0, m = 0;
  for (int k = 0; k < n; ++k) {
    c += 2.0 / n * y[k] * std::cos(2 * kPi * k / n);
    s += 2.0 / n * y[k] * std::sin(2 * kPi * k / n);
    m += y[k] / n;
  }
  // The drift term is fitted too, so only the noise's linear part differs: compare with the drift removed.
  const auto sol = lockin::solve(a);
  REQUIRE(sol.valid);
  const auto fit = lockin::fit(a, sol, 0);
  double tau_sin = 0, tau_tau = 0, tau_cos = 0;  // the drift's projection onto the classic terms
  for (int k = 0; k < n; ++k) {
    const double tau = static_cast<double>(k) / n - 0.5;
    tau_sin += 2.0 / n * tau * std::sin(2 * kPi * k / n);
    tau_cos += 2.0 / n * tau * std::cos(2 * kPi * k / n);
    tau_tau += tau / n;
  }
  const double m_classic = m - fit.drift * tau_tau;
  const double c_classic = c - fit.drift * tau_cos, s_classic = s - fit.drift * tau_sin;
  CHECK(fit.mean == Approx(m_classic).epsilon(1e-12));
  CHECK(fit.amplitude == Approx(std::hypot(c_classic, s_classic)).epsilon(1e-12));
}

TEST_CASE("lock-in: too few samples, a late start and the flags", "[unit]") {
  const double f = 3000.0, T = 1.0 / f;
  lockin::Accumulator a;
  lockin::start(a, f, 0.0, T, 2, true, 0.3 * T);
  CHECK_FALSE(a.complete);  // began inside window 0
  CHECK(a.window == 0);
  // 7 samples in window 1: below kMinSamples, invalid; 20 in window 2: valid.
  const double y[2] = {1.0, 2.0};
  const uint8_t soil[2] = {1, 0}, mixed[2] = {0, 1};
  lockin::next_window(a, 1.01 * T);
  for (int k = 0; k < 7; ++k) lockin::add_sample(a, 1.01 * T + k * T / 8, y, soil);
  CHECK_FALSE(lockin::solve(a).valid);
  CHECK(a.flag[0] == 1);
  CHECK(a.flag[1] == 0);
  REQUIRE(lockin::ends_before(a, 2.01 * T));
  lockin::next_window(a, 2.01 * T);
  CHECK(a.flag[0] == 1);  // reset
  for (int k = 0; k < 20; ++k) lockin::add_sample(a, 2.01 * T + k * T / 21, y, k == 5 ? mixed : soil);
  CHECK(a.flag[0] == 0);  // not soil at one sample
  CHECK(a.flag[1] == 0);
  const auto s = lockin::solve(a);
  REQUIRE(s.valid);
  CHECK(lockin::fit(a, s, 1).mean == Approx(2.0).epsilon(1e-13));
  CHECK(lockin::fit(a, s, 1).amplitude == Approx(0.0).margin(1e-13));
  // Samples that all coincide determine nothing.
  lockin::next_window(a, 3.01 * T);
  for (int k = 0; k < 20; ++k) lockin::add_sample(a, 3.01 * T, y);
  CHECK_FALSE(lockin::solve(a).valid);
  CHECK(std::isnan(lockin::fit(a, lockin::solve(a), 0).mean));
}

TEST_CASE("percentile: numpy's linear interpolation, non-finite values left out", "[unit]") {
  std::vector<double> v = {5, 1, 4, 2, 3};
  CHECK(lockin::percentile(v, 50) == 3.0);
  v = {5, 1, 4, 2, 3};
  CHECK(lockin::percentile(v, 25) == 2.0);
  v = {5, 1, 4, 2, 3};
  CHECK(lockin::percentile(v, 1) == Approx(1.04).epsilon(1e-14));  // numpy.percentile([1..5], 1)
  v = {0.0, 10.0, std::nan(""), INFINITY};
  CHECK(lockin::percentile(v, 99) == Approx(9.9).epsilon(1e-14));
  v = {7.0};
  CHECK(lockin::percentile(v, 99) == 7.0);
  v = {std::nan("")};
  CHECK(std::isnan(lockin::percentile(v, 50)));
}

TEST_CASE("the lock-in profile's 1-D reference 2 e^(-xi k H)|cos kz|", "[unit]") {
  const double f = 3.0, vs = 285.0, H = 1600.0, k = 2 * kPi * f / vs;
  CHECK(post::one_d_amplification(0.0, H, f, vs, 0.0) == Approx(2.0).epsilon(1e-15));  // free surface, no damping
  CHECK(post::one_d_amplification(0.25 * vs / f, H, f, vs, 0.0) == Approx(0.0).margin(1e-12));  // a node, lambda/4 down
  CHECK(post::one_d_amplification(0.0, H, f, vs, 0.01) == Approx(2.0 * std::exp(-0.01 * k * H)).epsilon(1e-14));
}

TEST_CASE("lock-in profile: phase lags and the travel-time shear speed", "[unit]") {
  // Lags are the reference's phase minus the channel's, wrapped to (-pi, pi].
  CHECK(lockin::phase_lag(0.0, -0.5) == Approx(0.5).epsilon(1e-15));
  CHECK(lockin::phase_lag(3.0, -3.0) == Approx(6.0 - 2 * kPi).epsilon(1e-14));  // 6 rad wraps to -0.28
  CHECK(lockin::phase_lag(kPi, 0.0) == Approx(kPi).epsilon(1e-15));             // +pi stays
  CHECK(lockin::phase_lag(0.0, kPi) == Approx(kPi).epsilon(1e-15));             // -pi becomes +pi
  // A wave travelling up at 285 m/s, 3 Hz (lambda = 95 m), sampled every 10 m from the base: the lags
  // wrap five times over 150 m; unwrapped and fitted they give the speed back to round-off. The
  // rows from the first one below min_ratio up are left out (a wave scattered away higher up).
  const double f = 3.0, vs = 285.0;
  std::vector<double> z, lag, ratio;
  for (int k = 0; k <= 15; ++k) {
    z.push_back(10.0 * k);
    lag.push_back(lockin::phase_lag(2 * kPi * f * z.back() / vs + 0.3, 0.0));
    ratio.push_back(k < 12 ? 1.0 - 0.05 * k : 0.01);
  }
  std::size_t used = 0;
  CHECK(lockin::travel_time_shear_speed(z, lag, ratio, f, 0.1, &used) == Approx(vs).epsilon(1e-10));
  CHECK(used == 12);
  // Two points are not a fit; a standing wave (lags stuck at 0 and pi) gives no travel time.
  ratio[2] = 0.0;
  CHECK(std::isnan(lockin::travel_time_shear_speed(z, lag, ratio, f, 0.1, &used)));
  CHECK(used == 2);
  std::vector<double> standing(z.size(), 0.0);
  CHECK(std::isnan(lockin::travel_time_shear_speed(z, standing, std::vector<double>(z.size(), 1.0), f, 0.1)));
}
