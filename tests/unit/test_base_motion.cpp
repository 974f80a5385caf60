// Base shaking (docs/physics.md section 4): the study's ramped sine and an acceleration record, both
// drift-free, with consistent displacement, velocity and acceleration.
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "core/error.hpp"
#include "walls/base_motion.hpp"

using namespace mhslide;

namespace {
constexpr double kPi = 3.14159265358979323846;
}

TEST_CASE("the study's input: 3 kHz model, 0.5 N g peak, 15 ms, 13.8 um, no drift", "[unit]") {
  BaseShakingParams p;  // defaults: 3 Hz, 0.5 g, 15/20/10 cycles
  p.enabled = true;
  const double N = 1000, g = 9.81;
  BaseMotion m = make_base_motion(p, N, g);
  REQUIRE(m.end_time() == Approx(0.015).epsilon(1e-12));
  double peak_acc = 0, peak_disp = 0;
  const double w = 2 * kPi * 3000;
  for (int k = 0; k <= 150000; ++k) {
    const double t = 1e-7 * k;
    peak_acc = std::max(peak_acc, std::fabs(m.nominal_acceleration(t)));
    peak_disp = std::max(peak_disp, std::fabs(m.displacement(t)));
  }
  CHECK(peak_acc == Approx(0.5 * g * N).epsilon(1e-6));
  CHECK(peak_disp == Approx(0.5 * g * N / (w * w)).epsilon(1e-4));  // 13.8 um (docs/physics.md 4)
  CHECK(peak_disp == Approx(13.8e-6).epsilon(0.01));
  // At rest at the start and from the end on: drift-free.
  CHECK(m.displacement(0.0) == 0.0);
  CHECK(std::fabs(m.displacement(0.015 - 1e-12)) < 1e-15);
  CHECK(m.displacement(0.02) == 0.0);
  CHECK(m.velocity(0.02) == 0.0);
  // Velocity and acceleration are the derivatives of the displacement (central differences, h = 1e-8 s:
  // truncation error ~ h^2 w^2 / 6 = 6e-8 relative).
  for (double t : {0.001, 0.004, 0.007, 0.0125}) {
    const double h = 1e-8;
    const double v_fd = (m.displacement(t + h) - m.displacement(t - h)) / (2 * h);
    CHECK(m.velocity(t) == Approx(v_fd).margin(1e-6 * 0.26));
    const double a_fd = (m.velocity(t + h) - m.velocity(t - h)) / (2 * h);
    CHECK(m.acceleration(t) == Approx(a_fd).margin(1e-5 * 4905));
  }
  // The true wall acceleration departs from the nominal A(t) sin(wt) by 2 A'/w cos: 2.1 % of the peak in the
  // 15-cycle ramp up, 3.2 % in the 10-cycle ramp down (2 / (2 pi n)).
  double worst = 0;
  for (int k = 1; k < 15000; ++k) worst = std::max(worst, std::fabs(m.acceleration(1e-6 * k) - m.nominal_acceleration(1e-6 * k)));
  CHECK(worst / (0.5 * g * N) == Approx(2.0 / (2 * kPi * 10)).epsilon(0.01));
}

TEST_CASE("an acceleration record is integrated and baseline-corrected to end at rest where it began", "[unit]") {
  namespace fs = std::filesystem;
  const auto path = fs::temp_directory_path() / ("mhslide-record-" + std::to_string(::getpid()) + ".csv");
  {
    std::ofstream out(path);
    out << "# time_s, acc_g\ntime,acc\n";
    // 2 Hz burst of 0.3 g with a 0.01 g offset, which would drift 0.5 * 0.0981 * 4^2 = 0.78 m uncorrected.
    for (int k = 0; k <= 4000; ++k) {
      const double t = 0.001 * k;
      out << t << ", " << 0.3 * std::sin(2 * kPi * 2 * t) + 0.01 << "\n";
    }
  }
  BaseShakingParams p;
  p.enabled = true;
  p.record = path.string();
  const double N = 100, g = 9.81;
  BaseMotion m = make_base_motion(p, N, g);
  const double T = 4.0 / N;
  CHECK(m.end_time() == Approx(T));
  CHECK(std::fabs(m.displacement(T * (1 - 1e-9))) < 1e-9);
  CHECK(std::fabs(m.velocity(T * (1 - 1e-9))) < 1e-6);
  CHECK(m.displacement(2 * T) == 0.0);
  // Mid-record the corrected acceleration stays close to the record (the correction is 2 c2 + 6 c3 t).
  const double a_mid = m.acceleration(0.5 * T + 0.125 / N), nominal = m.nominal_acceleration(0.5 * T + 0.125 / N);
  CHECK(nominal == Approx((0.3 + 0.01) * g * N).epsilon(1e-3));
  CHECK(std::fabs(a_mid - nominal) < 0.05 * 0.3 * g * N);
  // Uncorrected, the offset drifts 0.78 m and the sine from rest 0.94 m (A/w T) by the end (prototype);
  // corrected, the largest excursion stays near the sine's own 18.6 mm amplitude plus the
  // correction's smooth residual (measured 0.11 m).
  double peak = 0;
  for (int k = 0; k < 4000; ++k) peak = std::max(peak, std::fabs(m.displacement(k * T / 4000)));
  CHECK(peak * N > 0.3 * g / std::pow(4 * kPi, 2));
  CHECK(peak * N < 0.15);
  fs::remove(path);
}

TEST_CASE("a malformed or missing record is refused with InputError", "[unit]") {
  namespace fs = std::filesystem;
  BaseShakingParams p;
  p.enabled = true;
  p.record = "/nonexistent/record.csv";
  CHECK_THROWS_AS(make_base_motion(p, 1000, 9.81), InputError);
  const auto path = fs::temp_directory_path() / ("mhslide-bad-record-" + std::to_string(::getpid()) + ".csv");
  { std::ofstream(path) << "0, 0\n0.1, 0.2\n0.05, 0.1\n"; }  // time goes backwards
  p.record = path.string();
  CHECK_THROWS_AS(make_base_motion(p, 1000, 9.81), InputError);
  { std::ofstream(path) << "0, 0\n0.1, abc\n"; }
  CHECK_THROWS_AS(make_base_motion(p, 1000, 9.81), InputError);
  fs::remove(path);
}
