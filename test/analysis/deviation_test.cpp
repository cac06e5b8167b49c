// Deviation statistics, A-E least squares and the deviation card.
#include "analysis/deviation.hpp"

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include <gtest/gtest.h>

namespace swinglab::analysis {
namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;

TEST(Deviation, WrapsToHalfOpenRange) {
  EXPECT_DOUBLE_EQ(wrap_180(180.0), 180.0);
  EXPECT_DOUBLE_EQ(wrap_180(-180.0), 180.0);
  EXPECT_DOUBLE_EQ(wrap_180(190.0), -170.0);
  EXPECT_DOUBLE_EQ(wrap_180(-370.0), -10.0);
  EXPECT_DOUBLE_EQ(deviations_deg(std::vector{5.0}, std::vector{355.0})[0], 10.0);
}

TEST(Deviation, ZeroOffsetIsCircularAcrossPlusMinus180) {
  // Deviations of 179 and -179 deg average to 180, not 0.
  const DeviationStats s = deviation_stats(std::vector{179.0, -179.0, 179.0, -179.0}).value();
  EXPECT_NEAR(std::abs(s.zero_offset_deg), 180.0, 1e-9);
  EXPECT_NEAR(s.relative_max_deg, 1.0, 1e-9);
  EXPECT_NEAR(s.absolute_max_deg, 179.0, 1e-9);
}

TEST(Deviation, StatsOfOffsetSine) {
  std::vector<double> d;
  for (int i = 0; i < 360; ++i) d.push_back(2.0 + 3.0 * std::sin(i * kDegToRad));
  const DeviationStats s = deviation_stats(d).value();
  EXPECT_NEAR(s.zero_offset_deg, 2.0, 0.01);  // circular mean of a small sine about 2 deg
  EXPECT_NEAR(s.relative_max_deg, 3.0, 0.01);
  EXPECT_NEAR(s.relative_rms_deg, 3.0 / std::sqrt(2.0), 0.01);
  EXPECT_NEAR(s.absolute_max_deg, 5.0, 1e-9);
  EXPECT_NEAR(s.absolute_rms_deg, std::sqrt(4.0 + 4.5), 1e-6);
}

TEST(Deviation, SmithFitRecoversKnownCoefficients) {
  const SmithCoefficients truth{1.5, -2.0, 3.25, 0.75, -1.1, 0.0, 0};
  std::mt19937_64 rng(9);
  std::normal_distribution<double> noise(0.0, 0.1);
  std::uniform_real_distribution<double> uniform(0.0, 360.0);
  std::vector<double> heading;
  std::vector<double> dev;
  for (int i = 0; i < 2000; ++i) {
    const double h = uniform(rng);
    heading.push_back(h);
    dev.push_back(smith_deviation(truth, h) + noise(rng));
  }
  const SmithCoefficients fit = fit_smith(heading, dev).value();
  // sigma of each coefficient ~ 0.1 * sqrt(2 / 2000) = 0.003; allow 5 sigma.
  EXPECT_NEAR(fit.a, truth.a, 0.015);
  EXPECT_NEAR(fit.b, truth.b, 0.015);
  EXPECT_NEAR(fit.c, truth.c, 0.015);
  EXPECT_NEAR(fit.d, truth.d, 0.015);
  EXPECT_NEAR(fit.e, truth.e, 0.015);
  EXPECT_NEAR(fit.residual_rms_deg, 0.1, 0.01);
  EXPECT_EQ(fit.count, 2000u);
  const DeviationCard card = deviation_card(fit);
  EXPECT_DOUBLE_EQ(card[6].compass_heading_deg, 90.0);
  EXPECT_NEAR(card[6].deviation_deg, truth.a + truth.b - truth.e, 0.05);  // sin 90 = 1, cos 180 = -1
  EXPECT_DOUBLE_EQ(card[23].compass_heading_deg, 345.0);
}

TEST(Deviation, SmithRefusesShortArc) {
  std::vector<double> heading;
  std::vector<double> dev;
  for (int i = 0; i < 100; ++i) {
    heading.push_back(10.0 + 0.3 * i);  // a 30-deg arc
    dev.push_back(1.0);
  }
  EXPECT_EQ(fit_smith(heading, dev).error().kind, DeviationErrorKind::Undetermined);
  EXPECT_EQ(fit_smith(std::vector{1.0, 2.0}, std::vector{1.0, 2.0}).error().kind, DeviationErrorKind::Undetermined);
}

TEST(Deviation, SmithNeedsAboutHalfATurn) {
  // The conditioning limit sits between a 150-deg and a 165-deg arc.
  auto arc_fit = [](double arc) {
    std::vector<double> h;
    std::vector<double> d;
    for (int i = 0; i < 1000; ++i) {
      h.push_back(arc * i / 1000.0);
      d.push_back(0.5);
    }
    return fit_smith(h, d);
  };
  EXPECT_FALSE(arc_fit(150.0).has_value());
  const auto half = arc_fit(180.0);
  ASSERT_TRUE(half.has_value());
  EXPECT_NEAR(half->a, 0.5, 1e-9);
}

TEST(Deviation, RejectsBadInput) {
  EXPECT_EQ(deviation_stats(std::vector<double>{}).error().kind, DeviationErrorKind::Empty);
  EXPECT_EQ(deviation_stats(std::vector<double>{NAN}).error().kind, DeviationErrorKind::NonFinite);
  EXPECT_EQ(fit_smith(std::vector{1.0}, std::vector{1.0, 2.0}).error().kind, DeviationErrorKind::LengthMismatch);
  EXPECT_EQ(fit_smith(std::vector<double>{}, std::vector<double>{}).error().kind, DeviationErrorKind::Empty);
}

}  // namespace
}  // namespace swinglab::analysis
