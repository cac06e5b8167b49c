// Attitude sources against the simulator's true pitch and roll: quaternion
// columns, the forward-backward Mahony filter and the smoothed accelerometer.
#include "analysis/attitude_filter.hpp"

#include <cmath>
#include <limits>
#include <vector>

#include <gtest/gtest.h>

#include "simulation/simulator.hpp"

namespace swinglab::analysis {
namespace {

// A hand-held level turn: slow wobble of the hand, its accelerations at 1-3 Hz,
// and a MEMS gyro with bias and noise.
simulation::SwingSpec hand_held(double acceleration_g) {
  simulation::SwingSpec spec;
  spec.sample_count = 4000;
  spec.sample_rate_hz = 50.0;
  spec.attitude.pitch_wobble_deg = 5.0;
  spec.attitude.pitch_wobble_hz = 0.11;
  spec.attitude.roll_wobble_deg = 4.0;
  spec.attitude.roll_wobble_hz = 0.17;
  spec.rotation.rate_modulation = 0.3;
  spec.hand.acceleration_g = acceleration_g;
  spec.hand.accel_noise_g = 0.005;
  spec.hand.gyro = true;
  spec.hand.gyro_bias_dps = Eigen::Vector3d(0.6, -0.4, 0.9);
  spec.hand.gyro_noise_dps = 0.15;
  spec.hand.quaternion = true;
  return spec;
}

VectorColumns accel_of(const SampleTable& t) { return {t[Channel::ax], t[Channel::ay], t[Channel::az]}; }
VectorColumns gyro_of(const SampleTable& t) { return {t[Channel::gx], t[Channel::gy], t[Channel::gz]}; }

// Worst RMS of the pitch and roll errors against the truth, in degrees.
double tilt_rms_deg(const AttitudeEstimate& estimate, const simulation::SwingTruth& truth) {
  double pitch = 0.0;
  double roll = 0.0;
  const std::size_t n = truth.pitch_deg.size();
  for (std::size_t i = 0; i < n; ++i) {
    pitch += std::pow(estimate.pitch_deg[i] - truth.pitch_deg[i], 2);
    roll += std::pow(std::remainder(estimate.roll_deg[i] - truth.roll_deg[i], 360.0), 2);
  }
  return std::sqrt(std::max(pitch, roll) / static_cast<double>(n));
}

// Quaternion to angles is closed-form: rounding only.
constexpr double kClosedForm = 1e-9;

TEST(AttitudeFromQuaternion, RecoversTheTruePitchAndRoll) {
  simulation::SwingSpec spec = hand_held(0.0);
  spec.attitude.pitch_wobble_deg = 70.0;  // far from level, where the formulas differ most
  const simulation::SimulatedLog log = simulation::simulate(spec, 11u).value();
  const SampleTable& t = log.table;
  const auto estimate = attitude_from_quaternion({t[Channel::qw], t[Channel::qx], t[Channel::qy], t[Channel::qz]});
  ASSERT_TRUE(estimate.has_value()) << estimate.error().message;
  EXPECT_LT(tilt_rms_deg(*estimate, log.truth), kClosedForm);
}

TEST(AttitudeFromQuaternion, RefusesWhatIsNotAUnitQuaternion) {
  const std::vector<double> one = {1.0, 1.0};
  const std::vector<double> zero = {0.0, 0.0};
  const std::vector<double> big = {2.0, 2.0};
  const std::vector<double> nan = {0.0, std::numeric_limits<double>::quiet_NaN()};
  EXPECT_EQ(attitude_from_quaternion({big, zero, zero, zero}).error().kind, TiltErrorKind::NotUnitQuaternion);
  EXPECT_EQ(attitude_from_quaternion({{}, {}, {}, {}}).error().kind, TiltErrorKind::Empty);
  EXPECT_EQ(attitude_from_quaternion({one, zero, zero, std::span<const double>(zero).first(1)}).error().kind,
            TiltErrorKind::LengthMismatch);
  EXPECT_EQ(attitude_from_quaternion({one, zero, nan, zero}).error().kind, TiltErrorKind::NonFinite);
}

// Limits of the tilt error (RMS, worst axis) against the truth. The fused
// attitude of a hand-held turn: the residual of 0.1 g (per sinusoid) accelerations through a
// 5 s filter and the gyro noise, well under the 1 deg an AHRS gives.
constexpr double kFusedTiltRmsDeg = 0.5;
// The smoothed accelerometer: the window cuts the wobble's peaks a little and
// lets a little of the hand's accelerations through.
constexpr double kSmoothedTiltRmsDeg = 1.0;
// Per-sample accelerometer tilt through 0.1 g (per sinusoid) of hand acceleration: worse
// than either (the reason both exist).
constexpr double kRawTiltRmsAtLeastDeg = 2.0;

TEST(FuseGyroAccelerometer, FollowsTheTruthThroughHandAccelerations) {
  for (std::uint64_t seed : {21u, 22u, 23u}) {
    SCOPED_TRACE(seed);
    const simulation::SimulatedLog log = simulation::simulate(hand_held(0.1), seed).value();
    const SampleTable& t = log.table;
    const auto fused = fuse_gyro_accelerometer(t[Channel::t], gyro_of(t), accel_of(t));
    ASSERT_TRUE(fused.has_value()) << fused.error().message;
    const double rms = tilt_rms_deg(*fused, log.truth);
    RecordProperty("fused_tilt_rms_deg_" + std::to_string(seed), std::to_string(rms));
    EXPECT_LE(rms, kFusedTiltRmsDeg);
    // The horizontal axes' bias is what gravity observes in a level turn.
    EXPECT_NEAR(fused->gyro_bias_dps(0), 0.6, 0.1);
    EXPECT_NEAR(fused->gyro_bias_dps(1), -0.4, 0.1);
    EXPECT_GT(fused->accelerating_samples, 0U);
    EXPECT_NE(fused->warning.find("the gyro carried the attitude"), std::string::npos) << fused->warning;

    const auto raw = tilt_from_accelerometer(t[Channel::ax], t[Channel::ay], t[Channel::az]);
    ASSERT_TRUE(raw.has_value());
    AttitudeEstimate per_sample;
    per_sample.pitch_deg = raw->pitch_deg;
    per_sample.roll_deg = raw->roll_deg;
    EXPECT_GE(tilt_rms_deg(per_sample, log.truth), kRawTiltRmsAtLeastDeg);
  }
}

TEST(FuseGyroAccelerometer, RefusesALogWithoutUsableTime) {
  const simulation::SimulatedLog log = simulation::simulate(hand_held(0.1), 24u).value();
  const SampleTable& t = log.table;
  EXPECT_EQ(fuse_gyro_accelerometer({}, gyro_of(t), accel_of(t)).error().kind, TiltErrorKind::NoTime);
  std::vector<double> backwards = t[Channel::t];
  std::swap(backwards[10], backwards[11]);
  EXPECT_EQ(fuse_gyro_accelerometer(backwards, gyro_of(t), accel_of(t)).error().kind, TiltErrorKind::NoTime);
  const std::vector<double> frozen(t.size(), 3.0);
  EXPECT_EQ(fuse_gyro_accelerometer(frozen, gyro_of(t), accel_of(t)).error().kind, TiltErrorKind::NoTime);
  const std::vector<double> short_gyro(10, 0.0);
  EXPECT_EQ(fuse_gyro_accelerometer(t[Channel::t], {short_gyro, short_gyro, short_gyro}, accel_of(t)).error().kind,
            TiltErrorKind::LengthMismatch);
}

TEST(SmoothedAccelerometerTilt, AveragesOutTheHandsAccelerations) {
  for (std::uint64_t seed : {31u, 32u, 33u}) {
    SCOPED_TRACE(seed);
    const simulation::SimulatedLog log = simulation::simulate(hand_held(0.1), seed).value();
    const SampleTable& t = log.table;
    const auto smoothed = smoothed_accelerometer_tilt(t[Channel::t], accel_of(t));
    ASSERT_TRUE(smoothed.has_value()) << smoothed.error().message;
    const double rms = tilt_rms_deg(*smoothed, log.truth);
    RecordProperty("smoothed_tilt_rms_deg_" + std::to_string(seed), std::to_string(rms));
    EXPECT_LE(rms, kSmoothedTiltRmsDeg);
    EXPECT_GT(smoothed->accelerating_samples, 0U);
  }
}

// A static level sensor with a constant gyro bias: the bias is the mean of the
// static lead-in, and the attitude stays level.
TEST(FuseGyroAccelerometer, StaticLeadInGivesTheBias) {
  simulation::SwingSpec spec;
  spec.sample_count = 500;
  spec.sample_rate_hz = 100.0;
  spec.rotation.turns = 0.0;
  spec.hand.gyro = true;
  spec.hand.gyro_bias_dps = Eigen::Vector3d(1.0, -2.0, 0.5);
  const simulation::SimulatedLog log = simulation::simulate(spec, 25u).value();
  const SampleTable& t = log.table;
  const auto fused = fuse_gyro_accelerometer(t[Channel::t], gyro_of(t), accel_of(t));
  ASSERT_TRUE(fused.has_value());
  EXPECT_LT((fused->gyro_bias_dps - spec.hand.gyro_bias_dps).norm(), 1e-6);
  EXPECT_LT(tilt_rms_deg(*fused, log.truth), 1e-6);
  EXPECT_EQ(fused->accelerating_samples, 0U);
  EXPECT_TRUE(fused->warning.empty());
}

}  // namespace
}  // namespace swinglab::analysis
