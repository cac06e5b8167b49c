// Tilt compensation against the simulator's tilted sensor: accelerometer tilt,
// horizontal projection, and the 3-D calibration + tilt heading at 0.5 % noise.
#include "analysis/tilt.hpp"

#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "analysis/compensation.hpp"
#include "analysis/ellipsoid_fit.hpp"
#include "core/sample_table.hpp"
#include "simulation/simulator.hpp"

namespace swinglab::analysis {
namespace {

Eigen::Matrix3Xd field_of(const SampleTable& table) {
  Eigen::Matrix3Xd m(3, static_cast<Eigen::Index>(table.size()));
  for (std::size_t i = 0; i < table.size(); ++i) {
    m.col(static_cast<Eigen::Index>(i)) << table[Channel::mx][i], table[Channel::my][i], table[Channel::mz][i];
  }
  return m;
}

double wrapped_error(double a_deg, double b_deg) {
  return std::remainder(a_deg - b_deg, 360.0);
}

simulation::SwingSpec tilted_spec() {
  simulation::SwingSpec spec;
  spec.sample_count = 6000;
  spec.sample_rate_hz = 50.0;
  spec.earth.horizontal = 500.0;
  spec.earth.inclination_deg = 65.0;
  spec.rotation.turns = 3.0;
  spec.attitude.pitch_wobble_deg = 60.0;
  spec.attitude.pitch_wobble_hz = 0.37;
  spec.attitude.roll_wobble_deg = 120.0;
  spec.attitude.roll_wobble_hz = 0.23;
  return spec;
}

TEST(Tilt, ProjectionGivesTrueHeadingOfTiltedSensor) {
  const auto log = simulation::simulate(tilted_spec(), 21);
  ASSERT_TRUE(log.has_value());
  const auto horizontal =
      horizontal_components(field_of(log->table), log->truth.pitch_deg, log->truth.roll_deg);
  ASSERT_TRUE(horizontal.has_value()) << horizontal.error().message;
  const std::vector<double> heading = headings_deg(*horizontal);
  double worst = 0.0;
  for (std::size_t i = 0; i < heading.size(); ++i) {
    worst = std::max(worst, std::abs(wrapped_error(heading[i], log->truth.heading_deg[i])));
  }
  EXPECT_LT(worst, 1e-9);
}

TEST(Tilt, AccelerometerGivesSimulatorAttitude) {
  simulation::SwingSpec spec = tilted_spec();
  spec.attitude.roll_wobble_deg = 80.0;  // asin/atan2 are unique for |pitch| < 90°, |roll| < 180°
  const auto log = simulation::simulate(spec, 22);
  ASSERT_TRUE(log.has_value());
  const auto tilt = tilt_from_accelerometer(log->table[Channel::ax], log->table[Channel::ay], log->table[Channel::az]);
  ASSERT_TRUE(tilt.has_value()) << tilt.error().message;
  EXPECT_EQ(tilt->unit, AccelUnit::StandardGravity);
  EXPECT_EQ(tilt->moving_samples, 0U);
  EXPECT_TRUE(tilt->warning.empty());
  for (std::size_t i = 0; i < tilt->pitch_deg.size(); ++i) {
    ASSERT_NEAR(tilt->pitch_deg[i], log->truth.pitch_deg[i], 1e-9);
    ASSERT_NEAR(wrapped_error(tilt->roll_deg[i], log->truth.roll_deg[i]), 0.0, 1e-9);
  }
}

TEST(Tilt, DetectsMetresPerSecondSquaredAndGravitySense) {
  // Level, nose up 30°: specific force (sin 30°, 0, −cos 30°) g.
  const std::vector<double> ax = {0.5 * kStandardGravity};
  const std::vector<double> ay = {0.0};
  const std::vector<double> az = {-std::sqrt(0.75) * kStandardGravity};
  const auto tilt = tilt_from_accelerometer(ax, ay, az);
  ASSERT_TRUE(tilt.has_value());
  EXPECT_EQ(tilt->unit, AccelUnit::MetresPerSecondSquared);
  EXPECT_NEAR(tilt->pitch_deg[0], 30.0, 1e-12);
  EXPECT_NEAR(tilt->roll_deg[0], 0.0, 1e-12);
  // The same attitude logged as the gravity vector.
  const std::vector<double> gx = {-0.5};
  const std::vector<double> gy = {0.0};
  const std::vector<double> gz = {std::sqrt(0.75)};
  const auto from_gravity = tilt_from_accelerometer(gx, gy, gz, AccelSense::Gravity);
  ASSERT_TRUE(from_gravity.has_value());
  EXPECT_EQ(from_gravity->unit, AccelUnit::StandardGravity);
  EXPECT_NEAR(from_gravity->pitch_deg[0], 30.0, 1e-12);
  EXPECT_NEAR(from_gravity->roll_deg[0], 0.0, 1e-12);
}

TEST(Tilt, WarnsWhenAccelerating) {
  std::vector<double> ax(10, 0.0);
  std::vector<double> ay(10, 0.0);
  std::vector<double> az(10, -1.0);
  az[3] = -1.3;  // 0.3 g of vertical acceleration
  az[7] = -0.85;
  const auto tilt = tilt_from_accelerometer(ax, ay, az);
  ASSERT_TRUE(tilt.has_value());
  EXPECT_EQ(tilt->moving_samples, 2U);
  EXPECT_NEAR(tilt->max_deviation_g, 0.3, 1e-12);
  EXPECT_NE(tilt->warning.find("2 of 10"), std::string::npos) << tilt->warning;
}

TEST(Tilt, RefusesUnknownUnitAndBadInput) {
  const std::vector<double> big = {100.0};
  const std::vector<double> zero = {0.0};
  EXPECT_EQ(tilt_from_accelerometer(big, zero, zero).error().kind, TiltErrorKind::UnknownAccelUnit);
  EXPECT_EQ(tilt_from_accelerometer({}, {}, {}).error().kind, TiltErrorKind::Empty);
  const std::vector<double> two = {0.0, 0.0};
  EXPECT_EQ(tilt_from_accelerometer(two, zero, zero).error().kind, TiltErrorKind::LengthMismatch);
  const std::vector<double> nan = {std::nan("")};
  EXPECT_EQ(tilt_from_accelerometer(nan, zero, zero).error().kind, TiltErrorKind::NonFinite);
  const Eigen::Matrix3Xd field = Eigen::Matrix3Xd::Ones(3, 2);
  EXPECT_EQ(horizontal_components(field, zero, zero).error().kind, TiltErrorKind::LengthMismatch);
  EXPECT_EQ(horizontal_components(Eigen::Matrix3Xd(3, 0), {}, {}).error().kind, TiltErrorKind::Empty);
  const std::vector<double> nan2 = {std::nan(""), 0.0};
  EXPECT_EQ(horizontal_components(field, nan2, two).error().kind, TiltErrorKind::NonFinite);
}

TEST(Tilt, CalibratedTiltCompensatedHeadingWithinOneDegreeAtHalfPercentNoise) {
  simulation::SwingSpec spec = tilted_spec();
  spec.attitude.roll_wobble_deg = 80.0;
  spec.soft_iron << 1.08, 0.05, -0.03, 0.05, 0.94, 0.04, -0.03, 0.04, 1.02;  // symmetric: A undoes it exactly
  spec.hard_iron = Eigen::Vector3d(250.0, -120.0, 60.0);
  spec.noise.sigma = 0.005;
  spec.noise.relative = true;
  const auto log = simulation::simulate(spec, 23);
  ASSERT_TRUE(log.has_value());
  const Eigen::Matrix3Xd field = field_of(log->table);
  const auto fit = fit_ellipsoid(field);
  ASSERT_TRUE(fit.has_value()) << fit.error().message;
  const auto tilt = tilt_from_accelerometer(log->table[Channel::ax], log->table[Channel::ay], log->table[Channel::az]);
  ASSERT_TRUE(tilt.has_value());
  const auto horizontal = horizontal_components(apply_calibration(fit->calibration(), field), tilt->pitch_deg,
                                                tilt->roll_deg);
  ASSERT_TRUE(horizontal.has_value());
  const std::vector<double> heading = headings_deg(*horizontal);
  double sum_sq = 0.0;
  double worst = 0.0;
  for (std::size_t i = 0; i < heading.size(); ++i) {
    const double error = wrapped_error(heading[i], log->truth.heading_deg[i]);
    sum_sq += error * error;
    worst = std::max(worst, std::abs(error));
  }
  const double rms = std::sqrt(sum_sq / static_cast<double>(heading.size()));
  EXPECT_LT(rms, 1.0);
  // A sample's own noise (0.5 % of H per axis ≈ 0.3°) can reach a few sigma.
  EXPECT_LT(worst, 3.0);
}

}  // namespace
}  // namespace swinglab::analysis
