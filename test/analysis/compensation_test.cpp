// Ellipse -> circle map and heading under axis conventions.
#include "analysis/compensation.hpp"

#include <cmath>
#include <numbers>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

namespace swinglab::analysis {
namespace {

constexpr double kExact = 1e-9;

TEST(Compensation, MapsRotatedEllipseOntoCircle) {
  const Ellipse e{Eigen::Vector2d(300.0, -120.0), 500.0, 350.0, 0.6};
  const Compensation comp = make_compensation(e).value();
  const Eigen::Matrix2d rot = Eigen::Rotation2Dd(e.phi).toRotationMatrix();
  Eigen::Matrix2Xd points(2, 36);
  for (int k = 0; k < 36; ++k) {
    const double t = 2.0 * std::numbers::pi * k / 36.0;
    points.col(k) = e.center + rot * Eigen::Vector2d(e.rx * std::cos(t), e.ry * std::sin(t));
  }
  const Eigen::Matrix2Xd circle = compensate(comp, points);
  for (int k = 0; k < 36; ++k) EXPECT_NEAR(circle.col(k).norm(), 500.0, kExact) << k;
  EXPECT_DOUBLE_EQ(comp.radius, 500.0);
}

TEST(Compensation, HeadingIsClockwiseFromNorth) {
  // x forward, y right: field along +x = north ahead (0 deg); field along -y means
  // north is to the left, so the vehicle points east (90 deg).
  EXPECT_NEAR(heading_deg({1.0, 0.0}), 0.0, kExact);
  EXPECT_NEAR(heading_deg({0.0, -1.0}), 90.0, kExact);
  EXPECT_NEAR(heading_deg({-1.0, 0.0}), 180.0, kExact);
  EXPECT_NEAR(heading_deg({0.0, 1.0}), 270.0, kExact);
  EXPECT_NEAR(heading_deg({1.0, 1e-300}), 0.0, 1e-6);  // never returns 360
  EXPECT_LT(heading_deg({1.0, 1e-18}), 360.0);
}

TEST(Compensation, AxisConventionRemapsSensorAxes) {
  // A sensor mounted with its y axis forward and x axis to the left reads
  // (mx, my) = (-right, forward).
  const AxisConvention c = parse_axis_convention("y,-x").value();
  for (double h = 0.0; h < 360.0; h += 30.0) {
    const double r = h * std::numbers::pi / 180.0;
    const double forward = std::cos(r);
    const double right = -std::sin(r);
    EXPECT_NEAR(std::remainder(heading_deg({-right, forward}, c) - h, 360.0), 0.0, kExact) << h;
  }
  EXPECT_EQ(to_string(c), "y,-x");
  EXPECT_EQ(parse_axis_convention("x,y").value(), AxisConvention{});
}

TEST(Compensation, RejectsBadConventionAndDegenerateEllipse) {
  EXPECT_EQ(parse_axis_convention("x,x").error().kind, CompensationErrorKind::InvalidAxisConvention);
  EXPECT_EQ(parse_axis_convention("z,y").error().kind, CompensationErrorKind::InvalidAxisConvention);
  EXPECT_EQ(parse_axis_convention("xy").error().kind, CompensationErrorKind::InvalidAxisConvention);
  EXPECT_EQ(validate(AxisConvention{0, 2.0, 1, 1.0}).error().kind, CompensationErrorKind::InvalidAxisConvention);
  EXPECT_EQ(make_compensation(Ellipse{{0.0, 0.0}, 1.0, 0.0, 0.0}).error().kind, CompensationErrorKind::DegenerateEllipse);
  EXPECT_EQ(make_compensation(Ellipse{{std::nan(""), 0.0}, 1.0, 1.0, 0.0}).error().kind, CompensationErrorKind::DegenerateEllipse);
}

}  // namespace
}  // namespace swinglab::analysis
