// Tests of angular coverage around a given centre: sectors, the largest gap
// including the wrap at 360 degrees, and the refusal of short arcs by the fit.
#include "analysis/ellipse_fit.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "analysis/angle_deg.hpp"

namespace swinglab::analysis {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

// Unit-radius points around the centre at the given angles in degrees.
Eigen::Matrix2Xd at_angles(const std::vector<double>& degrees, const Eigen::Vector2d& center) {
  Eigen::Matrix2Xd points(2, static_cast<Eigen::Index>(degrees.size()));
  for (std::size_t i = 0; i < degrees.size(); ++i) {
    points.col(static_cast<Eigen::Index>(i)) =
        center + Eigen::Vector2d(std::cos(degrees[i] * kDeg), std::sin(degrees[i] * kDeg));
  }
  return points;
}

TEST(Coverage, FullTurnOccupiesEverySector) {
  std::vector<double> degrees;
  for (int k = 0; k < 720; ++k) degrees.push_back(0.25 + 0.5 * k);
  const Coverage coverage = angular_coverage(at_angles(degrees, {5.0, -7.0}), {5.0, -7.0});
  EXPECT_EQ(coverage.occupied_sectors, 36);
  EXPECT_TRUE(coverage.full_turn);
  for (const std::size_t count : coverage.samples_per_sector) EXPECT_EQ(count, 20u);
  EXPECT_NEAR(coverage.largest_gap_deg, 0.5, 1e-9);
}

TEST(Coverage, SectorsCountFromPositiveXCounterClockwise) {
  const Coverage coverage = angular_coverage(at_angles({5.0, 95.0, 185.0, 275.0, 355.0}, {0.0, 0.0}), {0.0, 0.0});
  EXPECT_EQ(coverage.samples_per_sector[0], 1u);
  EXPECT_EQ(coverage.samples_per_sector[9], 1u);
  EXPECT_EQ(coverage.samples_per_sector[18], 1u);
  EXPECT_EQ(coverage.samples_per_sector[27], 1u);
  EXPECT_EQ(coverage.samples_per_sector[35], 1u);
  EXPECT_EQ(coverage.occupied_sectors, 5);
  EXPECT_FALSE(coverage.full_turn);
}

TEST(Coverage, AngleJustBelowZeroLandsInLastSector) {
  // -5.7e-8 deg maps to just below 360 (sector 35); -5.7e-299 deg rounds up to
  // 360 itself and must wrap to sector 0 rather than index past the end.
  Eigen::Matrix2Xd points(2, 2);
  points << 1.0, 1.0, -1e-9, -1e-300;
  const Coverage coverage = angular_coverage(points, {0.0, 0.0});
  EXPECT_EQ(coverage.samples_per_sector[35], 1u);
  EXPECT_EQ(coverage.samples_per_sector[0], 1u);
  EXPECT_EQ(coverage.occupied_sectors, 2);
  EXPECT_NEAR(coverage.largest_gap_deg, 360.0, 1e-6);
}

TEST(Coverage, LargestGapIncludesTheWrap) {
  // Gaps: 350 -> 10 across zero is 20, 10 -> 20 is 10, 20 -> 350 is 330.
  const Coverage coverage = angular_coverage(at_angles({350.0, 10.0, 20.0}, {0.0, 0.0}), {0.0, 0.0});
  EXPECT_NEAR(coverage.largest_gap_deg, 330.0, 1e-9);
  // The same points with the large gap across zero instead.
  const Coverage shifted = angular_coverage(at_angles({100.0, 120.0, 130.0, 300.0}, {0.0, 0.0}), {0.0, 0.0});
  EXPECT_NEAR(shifted.largest_gap_deg, 170.0, 1e-9);
  const Coverage wrapped = angular_coverage(at_angles({30.0, 120.0, 200.0, 290.0}, {0.0, 0.0}), {0.0, 0.0});
  EXPECT_NEAR(wrapped.largest_gap_deg, 100.0, 1e-9);  // 290 -> 30 across zero
}

TEST(Coverage, ArcOf260DegreesLeavesGapOf100) {
  std::vector<double> degrees;
  for (int k = 0; k <= 260; ++k) degrees.push_back(40.5 + k);  // 40.5 .. 300.5: sectors 4 .. 30
  const Coverage coverage = angular_coverage(at_angles(degrees, {1e3, 2e3}), {1e3, 2e3});
  EXPECT_NEAR(coverage.largest_gap_deg, 100.0, 1e-6);
  EXPECT_EQ(coverage.occupied_sectors, 27);
}

TEST(Coverage, MeasuredAroundTheGivenCentre) {
  // A full circle around (10, 0) seen from far outside covers a narrow wedge.
  std::vector<double> degrees;
  for (int k = 0; k < 360; ++k) degrees.push_back(k);
  const Coverage coverage = angular_coverage(at_angles(degrees, {10.0, 0.0}), {0.0, 0.0});
  // The circle of radius 1 at distance 10 subtends 2 asin(0.1) = 11.48 deg.
  EXPECT_NEAR(coverage.largest_gap_deg, 360.0 - 2.0 * std::asin(0.1) / kDeg, 0.05);
  EXPECT_FALSE(coverage.full_turn);
}

TEST(Coverage, SectorsAndGapAgreeWithAtan2OnScatteredPoints) {
  // The bins come from the octant and tan(a) = min/max, not from atan2: on
  // points in every octant, at every radius, they must count as atan2 does,
  // and the gap must be atan2's to within the angle's bound at either end.
  std::mt19937 rng(13);
  std::uniform_real_distribution<double> angle(0.0, 360.0);
  std::uniform_real_distribution<double> radius(1e-3, 1e3);
  const Eigen::Vector2d center(-3.0, 7.5);
  Eigen::Matrix2Xd points(2, 1500);
  std::array<std::size_t, Coverage::kSectorCount> expected{};
  std::vector<double> degrees;
  for (Eigen::Index i = 0; i < points.cols(); ++i) {
    // Angles kept 1e-6 deg away from the 10-deg sector boundaries, where rounding decides.
    double deg = angle(rng);
    if (std::abs(std::remainder(deg, 10.0)) < 1e-6) deg += 2e-6;
    const double r = radius(rng);
    points.col(i) = center + r * Eigen::Vector2d(std::cos(deg * kDeg), std::sin(deg * kDeg));
    double seen = std::atan2(points(1, i) - center.y(), points(0, i) - center.x()) / kDeg;
    if (seen < 0.0) seen += 360.0;
    ++expected[static_cast<std::size_t>(seen / 10.0)];
    degrees.push_back(seen);
  }
  // Leave out 123.4 .. 151.2 deg so that the largest gap is known.
  std::vector<Eigen::Index> kept;
  for (Eigen::Index i = 0; i < points.cols(); ++i) {
    if (degrees[static_cast<std::size_t>(i)] > 123.4 && degrees[static_cast<std::size_t>(i)] < 151.2) {
      --expected[static_cast<std::size_t>(degrees[static_cast<std::size_t>(i)] / 10.0)];
    } else {
      kept.push_back(i);
    }
  }
  Eigen::Matrix2Xd subset(2, static_cast<Eigen::Index>(kept.size()));
  for (std::size_t k = 0; k < kept.size(); ++k) subset.col(static_cast<Eigen::Index>(k)) = points.col(kept[k]);
  std::sort(degrees.begin(), degrees.end());
  const double below = *std::prev(std::upper_bound(degrees.begin(), degrees.end(), 123.4));
  const double above = *std::lower_bound(degrees.begin(), degrees.end(), 151.2);

  const Coverage coverage = angular_coverage(subset, center);
  for (std::size_t s = 0; s < expected.size(); ++s) EXPECT_EQ(coverage.samples_per_sector[s], expected[s]) << s;
  // Each end of the gap within the coverage angle's bound of atan2's.
  EXPECT_NEAR(coverage.largest_gap_deg, above - below, 2.0 * internal::kCoverageAngleErrorDeg);
}

TEST(Coverage, SingleAndNoSamples) {
  const Coverage one = angular_coverage(at_angles({45.0}, {0.0, 0.0}), {0.0, 0.0});
  EXPECT_DOUBLE_EQ(one.largest_gap_deg, 360.0);
  EXPECT_EQ(one.occupied_sectors, 1);
  const Coverage none = angular_coverage(Eigen::Matrix2Xd(2, 0), {0.0, 0.0});
  EXPECT_DOUBLE_EQ(none.largest_gap_deg, 360.0);
  EXPECT_EQ(none.occupied_sectors, 0);
}

TEST(Coverage, FitRefusesArcOf28Degrees) {
  std::vector<double> degrees;
  for (int k = 0; k < 281; ++k) degrees.push_back(-14.0 + 0.1 * k);
  const std::expected<EllipseFit, FitError> fit = fit_ellipse(1000.0 * at_angles(degrees, {0.3, -0.2}));
  ASSERT_FALSE(fit);
  EXPECT_EQ(fit.error().kind, FitErrorKind::InsufficientCoverage);
  EXPECT_NE(fit.error().message.find("cover only 28 deg"), std::string::npos) << fit.error().message;
}

TEST(Coverage, FitAcceptsArcOf260DegreesAndReportsGap) {
  std::vector<double> degrees;
  for (int k = 0; k < 2601; ++k) degrees.push_back(0.05 + 0.1 * k);  // 0.05 .. 260.05: sectors 0 .. 26
  const std::expected<EllipseFit, FitError> fit = fit_ellipse(1000.0 * at_angles(degrees, {0.3, -0.2}));
  ASSERT_TRUE(fit) << fit.error().message;
  EXPECT_NEAR(fit->coverage.largest_gap_deg, 100.0, 1e-6);
  EXPECT_FALSE(fit->coverage.full_turn);
  EXPECT_EQ(fit->coverage.occupied_sectors, 27);
  EXPECT_NEAR(fit->ellipse.center.x(), 300.0, 1e-6);
  EXPECT_NEAR(fit->ellipse.rx, 1000.0, 1e-6);
}

}  // namespace
}  // namespace swinglab::analysis
