// The one-pass compensated headings against the map followed by the headings.
#include <cmath>
#include <numbers>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "analysis/compensation.hpp"
#include "analysis/deviation.hpp"

namespace swinglab::analysis {
namespace {

// Both forms do the same products and sums per sample; allow a few rounding
// differences of a heading near 200 deg (1 ulp there is 3e-14 deg).
constexpr double kSameHeadingDeg = 1e-12;

TEST(CompensatedHeadings, EqualTheMapThenTheHeadings) {
  const Ellipse e{Eigen::Vector2d(-627.8, 5847.4), 7196.0, 7246.8, 0.8};
  const Compensation comp = make_compensation(e).value();
  const Eigen::Matrix2d rot = Eigen::Rotation2Dd(e.phi).toRotationMatrix();
  Eigen::Matrix2Xd points(2, 3600);
  for (int k = 0; k < 3600; ++k) {
    const double t = 2.0 * std::numbers::pi * k / 3600.0 + 0.01 * std::sin(7.0 * k);
    points.col(k) = e.center + rot * Eigen::Vector2d(e.rx * std::cos(t), e.ry * std::sin(t));
  }
  for (const AxisConvention& convention : {AxisConvention{}, AxisConvention{1, -1.0, 0, 1.0}}) {
    const std::vector<double> two_pass = headings_deg(compensate(comp, points), convention);
    const std::vector<double> one_pass = compensated_headings_deg(comp, points, convention);
    ASSERT_EQ(one_pass.size(), two_pass.size());
    for (std::size_t i = 0; i < one_pass.size(); ++i)
      EXPECT_NEAR(wrap_180(one_pass[i] - two_pass[i]), 0.0, kSameHeadingDeg) << i;
  }
}

}  // namespace
}  // namespace swinglab::analysis
