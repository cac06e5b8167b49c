// Sine and cosine of angles in degrees, a block at a time, without a call per
// sample: the per-sample loops of the deviation analysis (A-E regressors,
// circular mean) spent a quarter of analyze_swing in libm's sincos.
// Not part of the module's API.
#pragma once

#include <bit>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <numbers>

namespace swinglab::analysis::internal {

// Samples per block of the callers' two-pass loops: the sines and cosines of
// a block stay in the first-level cache between the passes.
inline constexpr std::size_t kSinCosBlock = 256;

// sin and cos of deg degrees, |deg| < 2^50 (finite). The reduction is in
// degrees, where it is exact: deg = 90 q + r with |r| <= 45, so no multiple
// of pi is rounded; r is then turned into radians (one rounding) and the
// Taylor series of sin to x^17 and of cos to x^16 leave below 1e-17 on
// |x| <= pi/4 (the next terms: (pi/4)^19 / 19! = 8e-20, (pi/4)^18 / 18! = 2e-18).
// Exact at multiples of 90 deg. Branch-free, so that a loop over it vectorises.
inline void sincos_deg(double deg, double& s, double& c) {
  // 1.5 * 2^52: adding it rounds deg / 90 to an integer held in the low bits.
  constexpr double kRoundMagic = 6755399441055744.0;
  constexpr double kDegToRad = std::numbers::pi / 180.0;
  const double shifted = deg * (1.0 / 90.0) + kRoundMagic;
  const double q = shifted - kRoundMagic;
  const auto quadrant = std::bit_cast<std::uint64_t>(shifted);
  // 90 q is exact (|q| < 2^46) and so is the difference (Sterbenz).
  const double x = (deg - q * 90.0) * kDegToRad;
  const double x2 = x * x;
  // Taylor coefficients (-1)^k / (2k+1)! and (-1)^k / (2k)!.
  const double sin_x =
      x + x * x2 *
              (-1.0 / 6.0 +
               x2 * (1.0 / 120.0 +
                     x2 * (-1.0 / 5040.0 +
                           x2 * (1.0 / 362880.0 +
                                 x2 * (-1.0 / 39916800.0 +
                                       x2 * (1.0 / 6227020800.0 +
                                             x2 * (-1.0 / 1307674368000.0 + x2 * (1.0 / 355687428096000.0))))))));
  const double cos_x =
      1.0 + x2 * (-0.5 +
                  x2 * (1.0 / 24.0 +
                        x2 * (-1.0 / 720.0 +
                              x2 * (1.0 / 40320.0 +
                                    x2 * (-1.0 / 3628800.0 +
                                          x2 * (1.0 / 479001600.0 +
                                                x2 * (-1.0 / 87178291200.0 + x2 * (1.0 / 20922789888000.0))))))));
  // Quadrant q mod 4: (sin, cos) = (s, c), (c, -s), (-s, -c), (-c, s).
  const bool swap = (quadrant & 1U) != 0U;
  const double sine_sign = (quadrant & 2U) != 0U ? -1.0 : 1.0;
  const double cosine_sign = ((quadrant + 1U) & 2U) != 0U ? -1.0 : 1.0;
  s = (swap ? cos_x : sin_x) * sine_sign;
  c = (swap ? sin_x : cos_x) * cosine_sign;
}

}  // namespace swinglab::analysis::internal
