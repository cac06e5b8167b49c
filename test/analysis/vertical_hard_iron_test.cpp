// The vertical hard iron of a tilting level turn, against the simulator's truth.
#include <gtest/gtest.h>

#include <cmath>

#include "analysis/ellipse_fit.hpp"
#include "analysis/tilt.hpp"
#include "analysis/vertical_hard_iron.hpp"
#include "simulation/simulator.hpp"

namespace swinglab::analysis {
namespace {

// A vehicle turning once while it rocks by +-8 deg in pitch and roll, with an
// mz offset of 0.6 of the horizontal field (body iron below the sensor).
simulation::SwingSpec rocking_turn(double hz) {
  simulation::SwingSpec spec;
  spec.sample_count = 3600;
  spec.earth.horizontal = 200.0;
  spec.earth.inclination_deg = 65.0;
  spec.attitude.pitch_wobble_deg = 8.0;
  spec.attitude.pitch_wobble_hz = 0.07;
  spec.attitude.roll_wobble_deg = 8.0;
  spec.attitude.roll_wobble_hz = 0.11;
  spec.hard_iron = Eigen::Vector3d(40.0, -25.0, hz);
  spec.noise.sigma = 0.002;
  spec.noise.relative = true;
  return spec;
}

struct Levelled {
  Eigen::Matrix2Xd points;
  std::vector<double> pitch;
  std::vector<double> roll;
};

Levelled levelled(const simulation::SimulatedLog& log) {
  const SampleTable& t = log.table;
  Eigen::Matrix3Xd field(3, static_cast<Eigen::Index>(t.size()));
  for (std::size_t i = 0; i < t.size(); ++i) {
    field.col(static_cast<Eigen::Index>(i)) << t[Channel::mx][i], t[Channel::my][i], t[Channel::mz][i];
  }
  std::expected<Eigen::Matrix2Xd, TiltError> h = horizontal_components(field, t[Channel::pitch], t[Channel::roll]);
  EXPECT_TRUE(h.has_value());
  return {h ? *h : Eigen::Matrix2Xd(), t[Channel::pitch], t[Channel::roll]};
}

double rms_residual(const Eigen::Matrix2Xd& points) {
  const std::expected<EllipseFit, FitError> fit = fit_ellipse(points, {.refine = false});
  EXPECT_TRUE(fit.has_value());
  return fit ? fit->rms_residual : 0.0;
}

TEST(VerticalHardIron, RecoveredFromATiltingLevelTurn) {
  for (std::uint64_t seed : {91u, 92u, 93u}) {
    auto log = simulation::simulate(rocking_turn(120.0), seed);
    ASSERT_TRUE(log.has_value());
    const Levelled l = levelled(*log);
    const std::expected<VerticalHardIron, FitError> v = estimate_vertical_hard_iron(l.points, l.pitch, l.roll);
    ASSERT_TRUE(v.has_value()) << v.error().message;
    EXPECT_TRUE(v->applied);
    // Within 4 sigma of the truth, and sigma honest (a few units at this noise).
    EXPECT_NEAR(v->offset.hz, 120.0, 4.0 * v->offset.sigma) << "seed " << seed;
    EXPECT_GT(v->offset.sigma, 0.0);
    EXPECT_LT(v->offset.sigma, 5.0);
    // The ellipse of the corrected points fits as well as that of a log without the offset.
    auto clean = simulation::simulate(rocking_turn(0.0), seed);
    ASSERT_TRUE(clean.has_value());
    const double floor = rms_residual(levelled(*clean).points);
    EXPECT_LT(rms_residual(v->points), 1.2 * floor);
    EXPECT_GT(rms_residual(l.points), 3.0 * floor) << "the offset should bend the uncorrected ellipse";
  }
}

TEST(VerticalHardIron, NoOffsetIsNotApplied) {
  int applied = 0;
  for (std::uint64_t seed = 101; seed < 111; ++seed) {
    auto log = simulation::simulate(rocking_turn(0.0), seed);
    ASSERT_TRUE(log.has_value());
    const Levelled l = levelled(*log);
    const std::expected<VerticalHardIron, FitError> v = estimate_vertical_hard_iron(l.points, l.pitch, l.roll);
    ASSERT_TRUE(v.has_value());
    EXPECT_LT(std::abs(v->offset.hz), 4.0 * v->offset.sigma) << "seed " << seed;
    applied += v->applied ? 1 : 0;
  }
  EXPECT_LE(applied, 1) << "a 3-sigma test applies a null offset in about 0.3 % of logs";
}

TEST(VerticalHardIron, ConstantTiltLeavesItUndetermined) {
  simulation::SwingSpec spec = rocking_turn(120.0);
  spec.attitude = {};
  spec.attitude.pitch_deg = 5.0;
  spec.attitude.roll_deg = -3.0;
  auto log = simulation::simulate(spec, 94);
  ASSERT_TRUE(log.has_value());
  const Levelled l = levelled(*log);
  const std::expected<VerticalHardIron, FitError> v = estimate_vertical_hard_iron(l.points, l.pitch, l.roll);
  ASSERT_TRUE(v.has_value());
  EXPECT_FALSE(v->applied);
  EXPECT_EQ(v->points, l.points);
}

}  // namespace
}  // namespace swinglab::analysis
