// Regression tests for issue 9: a single finite but huge outlier (1e308, which
// every parser accepts as a number) overflowed the fit's centring and scaling
// and was refused as "collinear". The refusal must name the overflow and the point.
#include "analysis/ellipse_fit.hpp"

#include <cmath>
#include <numbers>
#include <string>

#include <gtest/gtest.h>

namespace swinglab::analysis {
namespace {

// n points on the circle of radius r around (cx, cy), then `extra` columns left for outliers.
Eigen::Matrix2Xd circle_with_room(int n, int extra, double cx = 20.0, double cy = -5.0, double r = 30.0) {
  Eigen::Matrix2Xd points(2, n + extra);
  for (int i = 0; i < n; ++i) {
    const double t = 2.0 * std::numbers::pi * i / n;
    points(0, i) = cx + r * std::cos(t);
    points(1, i) = cy + r * std::sin(t);
  }
  return points;
}

TEST(EllipseFitOverflow, SingleHugeOutlierIsRefusedAsOutOfRangeNotCollinear) {
  Eigen::Matrix2Xd points = circle_with_room(100, 1);
  points.col(100) = Eigen::Vector2d(1e308, 0.0);
  const std::expected<EllipseFit, FitError> fit = fit_ellipse(points);
  ASSERT_FALSE(fit);
  EXPECT_EQ(fit.error().kind, FitErrorKind::NonFinite);
  EXPECT_EQ(fit.error().message,
            "the points' moments overflow the double range (mean (9.90099e+305, -4.9505), RMS spread "
            "inf): point 100 at (1e+308, 0) is out of range for the fit");
}

TEST(EllipseFitOverflow, OutliersThatOverflowTheMeanAreRefused) {
  Eigen::Matrix2Xd points = circle_with_room(50, 2);
  points.col(50) = Eigen::Vector2d(0.0, 1.5e308);
  points.col(51) = Eigen::Vector2d(0.0, 1.7e308);
  const std::expected<EllipseFit, FitError> fit = fit_ellipse(points);
  ASSERT_FALSE(fit);
  EXPECT_EQ(fit.error().kind, FitErrorKind::NonFinite);
  EXPECT_NE(fit.error().message.find("point 51 at (0, 1.7e+308)"), std::string::npos) << fit.error().message;
}

TEST(EllipseFitOverflow, OppositeExtremesAreRefused) {
  Eigen::Matrix2Xd points = circle_with_room(50, 2);
  points.col(50) = Eigen::Vector2d(-1.7e308, 0.0);
  points.col(51) = Eigen::Vector2d(1.7e308, 1.0);
  const std::expected<EllipseFit, FitError> fit = fit_ellipse(points);
  ASSERT_FALSE(fit);
  EXPECT_EQ(fit.error().kind, FitErrorKind::NonFinite);
}

TEST(EllipseFitOverflow, RepresentableOutlierIsNamedInTheCollinearRefusal) {
  // 1e8 against a radius of 30: the scatter is numerically a line from the
  // circle to the outlier, and the refusal says which point makes it so.
  Eigen::Matrix2Xd points = circle_with_room(100, 1);
  points.col(100) = Eigen::Vector2d(1e8, 0.0);
  const std::expected<EllipseFit, FitError> fit = fit_ellipse(points);
  ASSERT_FALSE(fit);
  EXPECT_EQ(fit.error().kind, FitErrorKind::Collinear);
  EXPECT_NE(fit.error().message.find("; point 100 at (1e+08, 0) alone holds 99.01% of the squared spread: "
                                     "one outlier makes any scatter look like a line"),
            std::string::npos)
      << fit.error().message;
}

TEST(EllipseFitOverflow, TrulyCollinearPointsAreNotBlamedOnOnePoint) {
  Eigen::Matrix2Xd points(2, 20);
  for (int i = 0; i < 20; ++i) points.col(i) = Eigen::Vector2d(i, 2.0 * i + 1.0);
  const std::expected<EllipseFit, FitError> fit = fit_ellipse(points);
  ASSERT_FALSE(fit);
  EXPECT_EQ(fit.error().kind, FitErrorKind::Collinear);
  EXPECT_EQ(fit.error().message.find("alone holds"), std::string::npos) << fit.error().message;
}

TEST(EllipseFitOverflow, LargeButRepresentableCircleStillFits) {
  // Radius 1e150 around 1e152: squares reach 1e304, still inside the double range.
  const Eigen::Matrix2Xd points = circle_with_room(100, 0, 1e152, -1e152, 1e150);
  const std::expected<EllipseFit, FitError> fit = fit_ellipse(points);
  ASSERT_TRUE(fit) << fit.error().message;
  EXPECT_NEAR(fit->ellipse.rx / 1e150, 1.0, 1e-9);
  EXPECT_NEAR(fit->ellipse.center.x() / 1e152, 1.0, 1e-12);
}

}  // namespace
}  // namespace swinglab::analysis
