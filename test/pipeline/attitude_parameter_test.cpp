// The "attitude" analysis parameter restricts where pitch and roll come from;
// the analysis and the model comparison read the same choice.
#include <gtest/gtest.h>

#include <string>

#include <Eigen/Core>

#include "pipeline/analyze.hpp"
#include "pipeline/attitude.hpp"
#include "pipeline/parameters.hpp"
#include "simulation/simulator.hpp"

namespace swinglab::pipeline {
namespace {

// A hand-held level turn rocked by +-12 deg in pitch and roll, logged with the
// logger's pitch/roll columns (and the simulator's accelerometer).
LoadedLog rocked_log() {
  simulation::SwingSpec spec;
  spec.sample_count = 1800;
  spec.sample_rate_hz = 20.0;
  spec.earth.horizontal = 200.0;
  spec.earth.inclination_deg = 60.0;
  spec.attitude.pitch_wobble_deg = 12.0;
  spec.attitude.pitch_wobble_hz = 0.31;
  spec.attitude.roll_wobble_deg = 12.0;
  spec.attitude.roll_wobble_hz = 0.17;
  spec.hard_iron = Eigen::Vector3d(30.0, -20.0, 10.0);
  spec.noise.sigma = 0.002;
  spec.noise.relative = true;
  std::expected<simulation::SimulatedLog, simulation::SimulationError> log = simulation::simulate(spec, 29);
  EXPECT_TRUE(log.has_value());
  LoadedLog out;
  out.samples = log->table;
  EXPECT_TRUE(out.samples.has(Channel::pitch) && out.samples.has(Channel::roll));
  return out;
}

AnalysisParameters with_attitude(AttitudeSource source) {
  AnalysisParameters parameters;
  parameters.attitude = source;
  return parameters;
}

TEST(AttitudeParameter, ParsesEverySourceAndRefusesOthersNamingThem) {
  for (AttitudeSource source : kAttitudeSources) {
    const std::string text = R"({"attitude":")" + std::string(to_string(source)) + R"("})";
    std::expected<AnalysisParameters, ParametersError> parsed = parse_analysis_parameters(text);
    ASSERT_TRUE(parsed.has_value()) << text;
    EXPECT_EQ(parsed->attitude, source);
    std::expected<AnalysisParameters, ParametersError> again = parse_analysis_parameters(analysis_parameters_text(*parsed));
    ASSERT_TRUE(again.has_value());
    EXPECT_EQ(*again, *parsed);
  }
  std::expected<AnalysisParameters, ParametersError> gyro = parse_analysis_parameters(R"({"attitude":"gyro"})");
  ASSERT_FALSE(gyro.has_value());
  EXPECT_EQ(gyro.error().kind, ParametersError::Kind::InvalidField);
  EXPECT_NE(gyro.error().message.find("\"pitch_roll_columns\""), std::string::npos) << gyro.error().message;
}

TEST(AttitudeParameter, NoneReadsTheLogAsLevelAndTheColumnsLevelIt) {
  const LoadedLog log = rocked_log();
  const LogAnalysis levelled = analyze_log(log, with_attitude(AttitudeSource::Auto));
  const LogAnalysis asked = analyze_log(log, with_attitude(AttitudeSource::PitchRollColumns));
  const LogAnalysis level = analyze_log(log, with_attitude(AttitudeSource::None));
  EXPECT_EQ(levelled.input.attitude_source, "pitch_roll_columns");
  EXPECT_EQ(asked.input.attitude_source, "pitch_roll_columns");
  // The same horizontal field, levelled by the same columns.
  ASSERT_EQ(asked.input.points.cols(), levelled.input.points.cols());
  EXPECT_EQ((asked.input.points - levelled.input.points).norm(), 0.0);
  EXPECT_TRUE(level.input.attitude_source.empty());
  EXPECT_NE(level.input.horizontal_source, levelled.input.horizontal_source);
  EXPECT_NE(level.document.find("\"attitude\":\"none\""), std::string::npos);
}

TEST(AttitudeParameter, AskingForAnAbsentSourceWarnsAndAnalysesAsLevel) {
  LoadedLog log = rocked_log();
  for (Channel channel : {Channel::ax, Channel::ay, Channel::az}) log.samples[channel].clear();
  const LogAnalysis accelerometer = analyze_log(log, with_attitude(AttitudeSource::Accelerometer));
  EXPECT_TRUE(accelerometer.input.attitude_source.empty());
  ASSERT_FALSE(accelerometer.input.warnings.empty());
  EXPECT_NE(accelerometer.input.warnings.front().find("no ax, ay and az"), std::string::npos)
      << accelerometer.input.warnings.front();
}

}  // namespace
}  // namespace swinglab::pipeline
