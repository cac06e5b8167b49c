// Refusals name the real cause, each a distinct kind; a tumbling log runs the
// 3-D chain (ellipsoid calibration, then levelling, then heading).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "pipeline/analyze.hpp"
#include "simulation/simulator.hpp"
#include "test/pipeline/simulated_logs.hpp"

namespace swinglab::pipeline {
namespace {

using testing::loaded;
using testing::rms_heading_error;

// Acceptance of the 3-D chain: a tumbling log with pitch/roll columns.
constexpr double kTumbleRmsLimitDeg = 1.5;

TEST(ThreeDimensionalChain, TumblingLogIsCalibratedIn3dThenLevelled) {
  auto log = simulation::simulate(testing::full_tumble(), 71);
  ASSERT_TRUE(log.has_value());
  const LogAnalysis analysed = analyze_log(loaded(log->table), {});
  ASSERT_TRUE(analysed.result.has_value()) << analysed.result.error().message;
  EXPECT_EQ(analysed.input.chain, "3d");
  EXPECT_NE(analysed.document.find("\"chain\":\"3d\""), std::string::npos);
  const double rms = rms_heading_error(analysed.result->compensated_heading_deg, log->truth.heading_deg);
  RecordProperty("tumble_rms_deg", std::to_string(rms));
  EXPECT_LE(rms, kTumbleRmsLimitDeg);
}

TEST(Refusal, TumbleWithoutAttitudeIsThreeDimensional) {
  simulation::SwingSpec spec = testing::full_tumble();
  spec.accelerometer = false;
  auto log = simulation::simulate(spec, 72);
  ASSERT_TRUE(log.has_value());
  const LogAnalysis analysed = analyze_log(loaded(log->table), {});
  ASSERT_FALSE(analysed.result.has_value());
  EXPECT_EQ(analysed.result.error().kind, analysis::AnalysisErrorKind::ThreeDimensional);
  EXPECT_NE(analysed.result.error().message.find("three-dimensional: "), std::string::npos);
}

TEST(Refusal, UnmovedSensorIsStatic) {
  simulation::SwingSpec spec;
  spec.rotation.turns = 0.0;
  spec.earth.horizontal = 200.0;
  spec.noise.sigma = 0.002;
  spec.noise.relative = true;
  auto log = simulation::simulate(spec, 73);
  ASSERT_TRUE(log.has_value());
  const LogAnalysis analysed = analyze_log(loaded(log->table), {});
  ASSERT_FALSE(analysed.result.has_value());
  EXPECT_EQ(analysed.result.error().kind, analysis::AnalysisErrorKind::StaticSensor)
      << analysed.result.error().message;
}

TEST(Refusal, HandHeldAccelerationCorruptsAccelerometerTilt) {
  simulation::SwingSpec spec;
  spec.sample_count = 3000;
  spec.sample_rate_hz = 50.0;
  spec.earth.horizontal = 200.0;
  spec.earth.inclination_deg = 65.0;
  spec.noise.sigma = 0.002;
  spec.noise.relative = true;
  auto log = simulation::simulate(spec, 74);
  ASSERT_TRUE(log.has_value());
  SampleTable table = log->table;
  table[Channel::pitch].clear();
  table[Channel::roll].clear();
  // A hand shaking the sensor: 0.6 g of random linear acceleration per axis.
  std::mt19937_64 rng(75);
  std::normal_distribution<double> shake(0.0, 0.6);
  for (Channel axis : {Channel::ax, Channel::ay, Channel::az}) {
    for (double& a : table[axis]) a += shake(rng);
  }
  const LogAnalysis analysed = analyze_log(loaded(table), {});
  ASSERT_FALSE(analysed.result.has_value()) << "a scattered field was analysed";
  EXPECT_EQ(analysed.result.error().kind, analysis::AnalysisErrorKind::TiltCorruptedByAcceleration)
      << analysed.result.error().message;
}

}  // namespace
}  // namespace swinglab::pipeline
