#pragma once
// Magnus lift on a spinning sphere (study Eq 8-9; Tsuji, Morikawa & Mizuno 1985): with
// w_r = v - u the particle velocity relative to the fluid and Gamma = |omega| d / (2 |w_r|),
// F_M = C_M (pi/8) rho d^2 |w_r|^2, C_M = 0.26 Gamma^0.45 (d is the diameter; docs/physics.md 6),
// directed along sign(omega) (-w_r,y, w_r,x)/|w_r| (backspin lifts). Optional low-Re branch
// C_M = 2 Gamma (Rubinow & Keller 1961) when Re < 1. Zero below 1e-8 m/s relative speed.
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>

#include "core/vec2.hpp"

namespace mhslide {

namespace detail {
// Tables of pow_045: 2^(k/20) for k = 0..19, and m0^0.45, 1/m0 at the centres m0 of 256 equal
// slices of [1, 2).
struct Pow045Tables {
  std::array<double, 20> two_k20;
  std::array<double, 256> m0_pow, m0_inv;
  std::array<double, 6> c;  // binomial coefficients of (1 + t)^0.45, c[0] = 1 unused
  Pow045Tables() {
    for (int k = 0; k < 20; ++k) two_k20[k] = std::exp2(k / 20.0);
    for (int i = 0; i < 256; ++i) {
      const double m0 = 1.0 + (i + 0.5) / 256.0;
      m0_pow[i] = std::pow(m0, 0.45);
      m0_inv[i] = 1.0 / m0;
    }
    c[0] = 1.0;
    for (int k = 1; k < 6; ++k) c[k] = c[k - 1] * (0.45 - (k - 1)) / k;
  }
};
inline const Pow045Tables kPow045;
}  // namespace detail

// x^0.45 for the Magnus coefficient, to a few ulp of std::pow and several times faster: with
// x = 2^e m (m in [1, 2)), x^0.45 = 2^q 2^(k/20) m0^0.45 (1 + t)^0.45, where 9 e = 20 q + k,
// m0 the centre of m's 1/256 slice and t = (m - m0)/m0 (|t| < 2^-9: five terms of the binomial
// series leave 2e-18). Zero, subnormal, infinite and NaN arguments go to std::pow.
inline double pow_045(double x) {
  const uint64_t bits = std::bit_cast<uint64_t>(x);
  const int ef = static_cast<int>((bits >> 52) & 0x7ff);
  if (ef == 0 || ef == 0x7ff || (bits >> 63)) return std::pow(x, 0.45);
  const detail::Pow045Tables& T = detail::kPow045;
  const int e9 = 9 * (ef - 1023);
  const int k = ((e9 % 20) + 20) % 20;
  const int q = (e9 - k) / 20;
  const double m = std::bit_cast<double>((bits & 0x000fffffffffffffULL) | 0x3ff0000000000000ULL);
  const int idx = static_cast<int>((bits >> 44) & 0xff);
  const double m0 = 1.0 + (idx + 0.5) / 256.0;
  const double t = (m - m0) * T.m0_inv[idx];
  const double series = 1.0 + t * (T.c[1] + t * (T.c[2] + t * (T.c[3] + t * (T.c[4] + t * T.c[5]))));
  const double two_q = std::bit_cast<double>(static_cast<uint64_t>(q + 1023) << 52);
  return T.two_k20[k] * T.m0_pow[idx] * series * two_q;
}

struct MagnusParams {
  bool low_re_branch = false;
  double min_relative_speed = 1e-8;  // m/s
};

// The same with |w_r| given (s = norm(w_r), computed once by a caller that also needs it for the
// drag) and |F_M| returned in magnitude. Written without a division by s: F_M / |w_r| =
// C_M (pi/8) rho d^2 |w_r| multiplies the direction (-w_r,y, w_r,x).
inline Vec2 magnus_force(const MagnusParams& p, double fluid_density, double viscosity, double d, Vec2 w_r, double omega,
                         double s, double& magnitude) {
  magnitude = 0.0;
  if (s < p.min_relative_speed || omega == 0.0) return {0.0, 0.0};
  const double gamma = std::fabs(omega) * d / (2.0 * s);
  const bool low_re = p.low_re_branch && fluid_density * s * d / viscosity < 1.0;
  const double cm = low_re ? 2.0 * gamma : 0.26 * pow_045(gamma);
  const double f_over_s = cm * (M_PI / 8.0) * fluid_density * d * d * s;
  magnitude = f_over_s * s;
  const double sg = omega > 0 ? f_over_s : -f_over_s;
  return {sg * (-w_r.y), sg * w_r.x};
}

inline Vec2 magnus_force(const MagnusParams& p, double fluid_density, double viscosity, double d, Vec2 w_r,
                         double omega) {
  double magnitude;
  return magnus_force(p, fluid_density, viscosity, d, w_r, omega, norm(w_r), magnitude);
}

}  // namespace mhslide
