// The angle kernels of the per-sample loops (degree sine and cosine, the
// direction of a vector) against long-double libm.
#include "analysis/angle_deg.hpp"
#include "analysis/sincos_deg.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>

namespace swinglab::analysis::internal {
namespace {

// Largest error accepted: one unit in the last place of a value near 1, the
// rounding of r * pi / 180 and of the series' last additions.
constexpr double kMaxError = 2.3e-16;

long double exact_sin(double deg) {
  // Reduced in degrees in long double first, as the kernel does, so that the
  // reference does not carry libm's own reduction of a large argument.
  const long double r = std::fmod(static_cast<long double>(deg), 360.0L);
  return std::sin(r * std::numbers::pi_v<long double> / 180.0L);
}

long double exact_cos(double deg) {
  const long double r = std::fmod(static_cast<long double>(deg), 360.0L);
  return std::cos(r * std::numbers::pi_v<long double> / 180.0L);
}

TEST(SinCosDeg, MatchesLongDoubleAcrossTurnsAndQuadrantEdges) {
  std::mt19937_64 random(17);
  std::uniform_real_distribution<double> turn(-720.0, 720.0);
  double worst = 0.0;
  for (int i = 0; i < 200000; ++i) {
    const double deg = turn(random);
    double s = 0.0;
    double c = 0.0;
    sincos_deg(deg, s, c);
    worst = std::max({worst, std::abs(static_cast<double>(s - exact_sin(deg))),
                      std::abs(static_cast<double>(c - exact_cos(deg)))});
  }
  EXPECT_LT(worst, kMaxError);
  // Around each multiple of 45 deg, where the quadrant and the series switch.
  for (int k = -16; k <= 16; ++k) {
    for (const double delta : {-1e-9, -1e-13, 0.0, 1e-13, 1e-9}) {
      const double deg = 45.0 * k + delta;
      double s = 0.0;
      double c = 0.0;
      sincos_deg(deg, s, c);
      EXPECT_NEAR(s, static_cast<double>(exact_sin(deg)), kMaxError) << deg;
      EXPECT_NEAR(c, static_cast<double>(exact_cos(deg)), kMaxError) << deg;
    }
  }
}

TEST(SinCosDeg, IsExactAtMultiplesOfNinetyDegrees) {
  const double expected_sin[] = {0.0, 1.0, 0.0, -1.0};
  const double expected_cos[] = {1.0, 0.0, -1.0, 0.0};
  for (int k = -12; k <= 12; ++k) {
    double s = 0.5;
    double c = 0.5;
    sincos_deg(90.0 * k, s, c);
    const int q = ((k % 4) + 4) % 4;
    EXPECT_EQ(s, expected_sin[q]) << k;
    EXPECT_EQ(c, expected_cos[q]) << k;
  }
  double s = 0.0;
  double c = 0.0;
  sincos_deg(360.0 * 8589934592.0 + 30.0, s, c);  // 2^33 turns, then 30 deg
  EXPECT_NEAR(s, 0.5, kMaxError);
  EXPECT_NEAR(c, std::sqrt(3.0) / 2.0, kMaxError);
}

// Largest error of angle_deg accepted: a unit in the last place of an angle in
// [256, 360) deg (2^-44 = 5.7e-14). atan2 * 180 / pi (+ 360) errs by up to
// 4.0e-14 on these points, and so does the kernel.
constexpr double kMaxAngleError = 5.7e-14;

long double exact_angle(double x, double y) {
  long double a = std::atan2(static_cast<long double>(y), static_cast<long double>(x)) * 180.0L /
                  std::numbers::pi_v<long double>;
  if (a < 0.0L) a += 360.0L;
  return a;
}

// The largest error of angle(x, y) against exact_angle over `count` random
// directions, at radii from 1e-6 to 1e6, taken the short way round the turn
// (just below 360 against just above 0).
template <typename Angle>
double worst_error_round_the_turn(Angle angle, std::uint64_t seed, int count) {
  std::mt19937_64 random(seed);
  std::uniform_real_distribution<double> turn(0.0, 2.0 * std::numbers::pi);
  std::uniform_real_distribution<double> decade(-6.0, 6.0);
  double worst = 0.0;
  for (int i = 0; i < count; ++i) {
    const double t = turn(random);
    const double r = std::pow(10.0, decade(random));
    const double x = r * std::cos(t), y = r * std::sin(t);
    const double error = std::abs(static_cast<double>(angle(x, y) - exact_angle(x, y)));
    worst = std::max(worst, std::min(error, 360.0 - error));
  }
  return worst;
}

TEST(AngleDeg, MatchesLongDoubleAtan2AllRoundTheTurn) {
  EXPECT_LT(worst_error_round_the_turn([](double x, double y) { return angle_deg(x, y); }, 23, 200000),
            kMaxAngleError);
  // Around the axes and the diagonals, where the quadrant and the reduction switch.
  for (int k = 0; k < 8; ++k) {
    for (const double delta : {-1e-12, -1e-15, 0.0, 1e-15, 1e-12}) {
      const double t = k * std::numbers::pi / 4.0 + delta;
      const double x = std::cos(t), y = std::sin(t);
      double error = std::abs(static_cast<double>(angle_deg(x, y) - exact_angle(x, y)));
      EXPECT_LT(std::min(error, 360.0 - error), kMaxAngleError) << k << " " << delta;
    }
  }
}

TEST(AngleDeg, GivesTheAxesExactlyAndStaysInsideATurn) {
  EXPECT_EQ(angle_deg(1.0, 0.0), 0.0);
  EXPECT_EQ(angle_deg(0.0, 1.0), 90.0);
  EXPECT_EQ(angle_deg(-1.0, 0.0), 180.0);
  EXPECT_EQ(angle_deg(0.0, -1.0), 270.0);
  EXPECT_EQ(angle_deg(1.0, -0.0), 0.0);
  EXPECT_EQ(angle_deg(-1.0, -0.0), 180.0);
  EXPECT_EQ(angle_deg(0.0, 0.0), 0.0);
  EXPECT_EQ(angle_deg(1.0, 1.0), 45.0);
  // Just below the +x axis: below 360, never 360 itself.
  const double a = angle_deg(1.0, -1e-300);
  EXPECT_GE(a, 0.0);
  EXPECT_LT(a, 360.0);
}

// The coverage's angle: within its named bound of atan2 all round the turn, and
// most of the bound used (the bound is the polynomial's, not a loose guess). On
// the octants' edges, where the reduction switches, and densely inside the
// interval of atan_coverage, where its error oscillates.
TEST(CoverageAngleDeg, MatchesLongDoubleAtan2WithinItsBound) {
  const double worst =
      worst_error_round_the_turn([](double x, double y) { return coverage_angle_deg(x, y); }, 29, 400000);
  EXPECT_LT(worst, kCoverageAngleErrorDeg);
  EXPECT_GT(worst, 0.5 * kCoverageAngleErrorDeg);
  for (int k = 0; k < 16; ++k) {
    for (const double delta : {-1e-12, -1e-15, 0.0, 1e-15, 1e-12}) {
      const double t = k * std::numbers::pi / 8.0 + delta;
      const double x = std::cos(t), y = std::sin(t);
      const double error = std::abs(static_cast<double>(coverage_angle_deg(x, y) - exact_angle(x, y)));
      EXPECT_LT(std::min(error, 360.0 - error), kCoverageAngleErrorDeg) << k << " " << delta;
    }
  }
  EXPECT_EQ(coverage_angle_deg(1.0, 0.0), 0.0);
  EXPECT_EQ(coverage_angle_deg(0.0, -1.0), 270.0);
  EXPECT_EQ(coverage_angle_deg(1.0, 1.0), 45.0);
  EXPECT_EQ(coverage_angle_deg(1.0, -1e-300), 0.0);  // 360 - 6e-299 rounds to 360: the turn's start
}

}  // namespace
}  // namespace swinglab::analysis::internal
