// Every attitude source on a simulated hand-held level turn, scored by the
// compensated heading against the simulator's true heading; and the order in
// which the policy picks them.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "analysis/sensor_axes.hpp"
#include "pipeline/analyze.hpp"
#include "pipeline/attitude.hpp"
#include "pipeline/parameters.hpp"
#include "simulation/simulator.hpp"
#include "test/pipeline/simulated_logs.hpp"

namespace swinglab::pipeline {
namespace {

using testing::rms_heading_error;

// A level turn by hand: the hand rocks the sensor by a few degrees at a fifth
// of a hertz and moves it by centimetres at 1-3 Hz (0.1 g per sinusoid, 0.12 g
// RMS per axis); a MEMS gyro with bias and noise; an AHRS's pitch/roll columns
// with its own 0.3 deg error; a quaternion. Hard and mild soft iron, 0.2 %
// field noise, a reference column.
simulation::SwingSpec hand_held_turn() {
  simulation::SwingSpec spec;
  spec.sample_count = 3000;
  spec.sample_rate_hz = 50.0;
  spec.earth.horizontal = 200.0;
  spec.earth.inclination_deg = 60.0;
  spec.rotation.rate_modulation = 0.3;
  spec.attitude.pitch_wobble_deg = 5.0;
  spec.attitude.pitch_wobble_hz = 0.13;
  spec.attitude.roll_wobble_deg = 4.0;
  spec.attitude.roll_wobble_hz = 0.21;
  spec.hard_iron = Eigen::Vector3d(30.0, -20.0, 10.0);
  spec.soft_iron << 1.03, 0.02, 0.0, 0.02, 0.98, 0.0, 0.0, 0.0, 1.0;
  spec.noise.sigma = 0.002;
  spec.noise.relative = true;
  spec.hand.acceleration_g = 0.1;
  spec.hand.accel_noise_g = 0.005;
  spec.hand.attitude_noise_deg = 0.3;
  spec.hand.gyro = true;
  spec.hand.gyro_bias_dps = Eigen::Vector3d(0.6, -0.4, 0.9);
  spec.hand.gyro_noise_dps = 0.15;
  spec.hand.quaternion = true;
  return spec;
}

void clear(SampleTable& table, std::initializer_list<Channel> channels) {
  for (Channel channel : channels) table[channel].clear();
}

// The log with only the columns of one source (besides the field, time and reference).
SampleTable only(const SampleTable& full, AttitudeSource source) {
  SampleTable table = full;
  if (source != AttitudeSource::PitchRollColumns) clear(table, {Channel::pitch, Channel::roll});
  if (source != AttitudeSource::QuaternionColumns) clear(table, {Channel::qw, Channel::qx, Channel::qy, Channel::qz});
  if (source != AttitudeSource::GyroAccelerometer) clear(table, {Channel::gx, Channel::gy, Channel::gz});
  if (source != AttitudeSource::GyroAccelerometer && source != AttitudeSource::Accelerometer) {
    clear(table, {Channel::ax, Channel::ay, Channel::az});
  }
  return table;
}

struct Acceptance {
  AttitudeSource source;
  double limit_deg;  // the acceptance figure for the source
};

// Issue 10's figures: AHRS columns 1.0 deg, gyro + accelerometer 1.5 deg,
// accelerometer alone 2.5 deg; a quaternion is an AHRS's output like the columns.
constexpr Acceptance kAcceptance[] = {{AttitudeSource::PitchRollColumns, 1.0},
                                      {AttitudeSource::QuaternionColumns, 1.0},
                                      {AttitudeSource::GyroAccelerometer, 1.5},
                                      {AttitudeSource::Accelerometer, 2.5}};

TEST(AttitudeSources, HandHeldLevelTurnMeetsEachSourcesHeadingLimit) {
  for (const Acceptance& acceptance : kAcceptance) {
    for (std::uint64_t seed : {101u, 102u, 103u}) {
      const std::string name = std::string(to_string(acceptance.source)) + "_seed_" + std::to_string(seed);
      SCOPED_TRACE(name);
      const auto log = simulation::simulate(hand_held_turn(), seed);
      ASSERT_TRUE(log.has_value());
      LoadedLog loaded;
      loaded.samples = only(log->table, acceptance.source);
      const LogAnalysis analysed = analyze_log(loaded, {});
      ASSERT_TRUE(analysed.result.has_value()) << analysed.result.error().message;
      EXPECT_EQ(analysed.input.attitude_source, to_string(acceptance.source));
      const double rms = rms_heading_error(analysed.result->compensated_heading_deg, log->truth.heading_deg);
      RecordProperty(name + "_heading_rms_deg", std::to_string(rms));
      EXPECT_LE(rms, acceptance.limit_deg);
    }
  }
}

// Without the smoothing and fusion, the hand's accelerations tilt the field by
// degrees: the same turn levelled sample by sample is worse than every limit,
// or too scattered to fit at all.
TEST(AttitudeSources, PerSampleAccelerometerTiltWouldFailTheLimits) {
  const auto log = simulation::simulate(hand_held_turn(), 101u);
  ASSERT_TRUE(log.has_value());
  LoadedLog loaded;
  loaded.samples = only(log->table, AttitudeSource::Accelerometer);
  loaded.samples[Channel::t].clear();  // no time: no smoothing window, each sample's own tilt
  const LogAnalysis analysed = analyze_log(loaded, {});
  EXPECT_EQ(analysed.input.attitude_source, "accelerometer");
  if (analysed.result) {
    EXPECT_GT(rms_heading_error(analysed.result->compensated_heading_deg, log->truth.heading_deg), 2.5);
  } else {
    EXPECT_EQ(analysed.result.error().kind, analysis::AnalysisErrorKind::TiltCorruptedByAcceleration)
        << analysed.result.error().message;
  }
}

TEST(AttitudeSources, AutoPicksColumnsThenQuaternionThenGyroThenAccelerometer) {
  const auto log = simulation::simulate(hand_held_turn(), 104u);
  ASSERT_TRUE(log.has_value());
  SampleTable table = log->table;
  EXPECT_EQ(choose_attitude(table).attitude->source, "pitch_roll_columns");
  clear(table, {Channel::pitch, Channel::roll});
  EXPECT_EQ(choose_attitude(table).attitude->source, "quaternion_columns");
  clear(table, {Channel::qw, Channel::qx, Channel::qy, Channel::qz});
  const AttitudeChoice fused = choose_attitude(table);
  EXPECT_EQ(fused.attitude->source, "gyro_accelerometer");
  EXPECT_GT(fused.attitude->moving_samples, 0U);
  const bool bias_reported = std::any_of(fused.warnings.begin(), fused.warnings.end(), [](const std::string& w) {
    return w.find("gyro bias estimated") != std::string::npos;
  });
  EXPECT_TRUE(bias_reported);
  clear(table, {Channel::gx, Channel::gy, Channel::gz});
  EXPECT_EQ(choose_attitude(table).attitude->source, "accelerometer");
  clear(table, {Channel::ax, Channel::ay, Channel::az});
  EXPECT_FALSE(choose_attitude(table).attitude.has_value());
}

TEST(AttitudeSources, TheParameterOverridesTheOrder) {
  const auto log = simulation::simulate(hand_held_turn(), 105u);
  ASSERT_TRUE(log.has_value());
  for (AttitudeSource source : {AttitudeSource::QuaternionColumns, AttitudeSource::GyroAccelerometer,
                                AttitudeSource::Accelerometer}) {
    const AttitudeChoice choice = choose_attitude(log->table, source);
    ASSERT_TRUE(choice.attitude.has_value());
    EXPECT_EQ(choice.attitude->source, to_string(source));
    LoadedLog loaded;
    loaded.samples = log->table;
    AnalysisParameters parameters;
    parameters.attitude = source;
    const LogAnalysis analysed = analyze_log(loaded, parameters);
    EXPECT_NE(analysed.document.find("\"attitude\":\"" + std::string(to_string(source)) + "\""), std::string::npos);
  }
}

// A source that cannot run gives way to the next, saying why: gyro fusion
// needs time, so a log without it is levelled by the accelerometer.
TEST(AttitudeSources, GyroWithoutTimeGivesWayToTheAccelerometer) {
  const auto log = simulation::simulate(hand_held_turn(), 106u);
  ASSERT_TRUE(log.has_value());
  SampleTable table = only(log->table, AttitudeSource::GyroAccelerometer);
  table[Channel::t].clear();
  const AttitudeChoice choice = choose_attitude(table);
  ASSERT_TRUE(choice.attitude.has_value());
  EXPECT_EQ(choice.attitude->source, "accelerometer");
  ASSERT_FALSE(choice.warnings.empty());
  EXPECT_NE(choice.warnings.front().find("attitude \"gyro_accelerometer\" not used: "), std::string::npos)
      << choice.warnings.front();
}

TEST(AttitudeSources, AnInvalidQuaternionGivesWayToTheGyro) {
  const auto log = simulation::simulate(hand_held_turn(), 107u);
  ASSERT_TRUE(log.has_value());
  SampleTable table = log->table;
  clear(table, {Channel::pitch, Channel::roll});
  for (double& w : table[Channel::qw]) w *= 1000.0;  // a scaled integer format, not a unit quaternion
  const AttitudeChoice choice = choose_attitude(table);
  ASSERT_TRUE(choice.attitude.has_value());
  EXPECT_EQ(choice.attitude->source, "gyro_accelerometer");
  EXPECT_NE(choice.warnings.front().find("not a unit attitude quaternion"), std::string::npos) << choice.warnings.front();
}


// A sensor mounted on its side (axes x,-z,y: its y axis points down) logs its
// gyro and quaternion in its own axes; with the axes given, both are turned
// into the vehicle's and level the turn as well as when mounted upright.
TEST(AttitudeSources, AxesTurnTheGyroAndTheQuaternion) {
  const auto log = simulation::simulate(hand_held_turn(), 108u);
  ASSERT_TRUE(log.has_value());
  AnalysisParameters parameters;
  ASSERT_TRUE(set_axes(parameters, "x,-z,y").has_value());
  // s = M^T v for the vectors; R_ned<-sensor = R_ned<-vehicle M for the attitude.
  const Eigen::Matrix3d vehicle_from_sensor = analysis::vehicle_from_sensor(*parameters.sensor_axes);
  const Eigen::Quaterniond turn(vehicle_from_sensor);
  SampleTable mounted = log->table;
  for (const auto& columns : {std::array{Channel::mx, Channel::my, Channel::mz}, std::array{Channel::ax, Channel::ay, Channel::az},
                              std::array{Channel::gx, Channel::gy, Channel::gz}}) {
    for (std::size_t i = 0; i < mounted.size(); ++i) {
      const Eigen::Vector3d v(mounted[columns[0]][i], mounted[columns[1]][i], mounted[columns[2]][i]);
      const Eigen::Vector3d sensor = vehicle_from_sensor.transpose() * v;
      for (std::size_t k = 0; k < 3; ++k) mounted[columns[k]][i] = sensor(static_cast<Eigen::Index>(k));
    }
  }
  for (std::size_t i = 0; i < mounted.size(); ++i) {
    const Eigen::Quaterniond q = Eigen::Quaterniond(mounted[Channel::qw][i], mounted[Channel::qx][i],
                                                    mounted[Channel::qy][i], mounted[Channel::qz][i]) * turn;
    mounted[Channel::qw][i] = q.w();
    mounted[Channel::qx][i] = q.x();
    mounted[Channel::qy][i] = q.y();
    mounted[Channel::qz][i] = q.z();
  }
  for (AttitudeSource source : {AttitudeSource::QuaternionColumns, AttitudeSource::GyroAccelerometer}) {
    SCOPED_TRACE(std::string(to_string(source)));
    LoadedLog loaded;
    loaded.samples = only(mounted, source);
    const LogAnalysis analysed = analyze_log(loaded, parameters);
    ASSERT_TRUE(analysed.result.has_value()) << analysed.result.error().message;
    EXPECT_EQ(analysed.input.attitude_source, to_string(source));
    EXPECT_LE(rms_heading_error(analysed.result->compensated_heading_deg, log->truth.heading_deg), 1.5);
  }
}

}  // namespace
}  // namespace swinglab::pipeline
