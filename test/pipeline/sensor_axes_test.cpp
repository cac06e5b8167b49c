// Three-axis "axes": a sensor mounted on its side is read in the vehicle's
// forward, right and down axes, and a turn about another sensor axis is
// refused with the axes to give.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iterator>
#include <string>

#include <Eigen/Core>

#include "analysis/sensor_axes.hpp"
#include "pipeline/analyze.hpp"
#include "pipeline/parameters.hpp"
#include "simulation/simulator.hpp"
#include "test/pipeline/simulated_logs.hpp"

namespace swinglab::pipeline {
namespace {

// Agreement of two analyses of the same field: only rounding differs.
constexpr double kSameResultTolerance = 1e-9;

// A level turn with hard and soft iron and 0.2 % noise, with its accelerometer.
SampleTable level_turn(double pitch_wobble_deg = 0.0) {
  simulation::SwingSpec spec;
  spec.sample_count = 720;
  spec.earth.horizontal = 200.0;
  spec.earth.inclination_deg = 60.0;
  spec.attitude.pitch_wobble_deg = pitch_wobble_deg;
  spec.attitude.pitch_wobble_hz = 0.31;
  spec.hard_iron = Eigen::Vector3d(30.0, -20.0, 10.0);
  spec.noise.sigma = 0.002;
  spec.noise.relative = true;
  std::expected<simulation::SimulatedLog, simulation::SimulationError> log = simulation::simulate(spec, 41);
  EXPECT_TRUE(log.has_value());
  return log->table;
}

// The log a sensor mounted with these axes would have written: its columns are
// the vehicle's vector seen in the sensor's axes, s = M^T v (M a signed permutation).
SampleTable as_mounted(SampleTable samples, const analysis::SensorAxes& axes, bool field = true) {
  const Eigen::Matrix3d sensor_from_vehicle = analysis::vehicle_from_sensor(axes).transpose();
  for (const auto& columns : {std::array{Channel::mx, Channel::my, Channel::mz},
                              std::array{Channel::ax, Channel::ay, Channel::az}}) {
    if (!samples.has(columns[0]) || (!field && columns[0] == Channel::mx)) continue;
    for (std::size_t i = 0; i < samples.size(); ++i) {
      const Eigen::Vector3d v(samples[columns[0]][i], samples[columns[1]][i], samples[columns[2]][i]);
      const Eigen::Vector3d s = sensor_from_vehicle * v;
      for (std::size_t k = 0; k < 3; ++k) samples[columns[k]][i] = s(static_cast<Eigen::Index>(k));
    }
  }
  return samples;
}

SampleTable without(SampleTable samples, std::initializer_list<Channel> channels) {
  for (Channel channel : channels) samples[channel].clear();
  return samples;
}

LoadedLog loaded(SampleTable samples) {
  LoadedLog log;
  log.samples = std::move(samples);
  return log;
}

AnalysisParameters with_axes(const std::string& text) {
  AnalysisParameters parameters;
  EXPECT_TRUE(set_axes(parameters, text).has_value()) << text;
  return parameters;
}

void expect_same_analysis(const LogAnalysis& upright, const LogAnalysis& mounted) {
  ASSERT_TRUE(upright.result.has_value()) << upright.result.error().message;
  ASSERT_TRUE(mounted.result.has_value()) << mounted.result.error().message;
  EXPECT_NEAR(mounted.result->fit.ellipse.center.x(), upright.result->fit.ellipse.center.x(), kSameResultTolerance);
  EXPECT_NEAR(mounted.result->fit.ellipse.center.y(), upright.result->fit.ellipse.center.y(), kSameResultTolerance);
  const std::vector<double>& a = upright.result->compensated_heading_deg;
  const std::vector<double>& b = mounted.result->compensated_heading_deg;
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) ASSERT_NEAR(a[i], b[i], kSameResultTolerance) << "sample " << i;
  EXPECT_EQ(mounted.input.horizontal_source == "vehicle_axes", upright.input.horizontal_source == "sensor_xy");
}

TEST(SensorAxes, ParametersReadTwoOrThreeAxesAndRoundTrip) {
  std::expected<AnalysisParameters, ParametersError> three = parse_analysis_parameters(R"({"axes":"x,-z,y"})");
  ASSERT_TRUE(three.has_value()) << three.error().message;
  ASSERT_TRUE(three->sensor_axes.has_value());
  EXPECT_EQ(analysis::to_string(*three->sensor_axes), "x,-z,y");
  EXPECT_EQ(three->convention, analysis::AxisConvention{});
  EXPECT_NE(parameters_key(*three).find("\"axes\":\"x,-z,y\""), std::string::npos) << parameters_key(*three);
  std::expected<AnalysisParameters, ParametersError> again = parse_analysis_parameters(analysis_parameters_text(*three));
  ASSERT_TRUE(again.has_value());
  EXPECT_EQ(*again, *three);

  std::expected<AnalysisParameters, ParametersError> two = parse_analysis_parameters(R"({"axes":"x,y"})");
  ASSERT_TRUE(two.has_value());
  EXPECT_FALSE(two->sensor_axes.has_value());
  EXPECT_EQ(parameters_key(*two), parameters_key(AnalysisParameters{}));  // stored results keep their key

  for (const char* bad : {R"({"axes":"x,x,z"})", R"({"axes":"x,y,w"})", R"({"axes":"x,-z,y,"})", R"({"axes":"x,z"})"}) {
    std::expected<AnalysisParameters, ParametersError> refused = parse_analysis_parameters(bad);
    ASSERT_FALSE(refused.has_value()) << bad;
    EXPECT_EQ(refused.error().kind, ParametersError::Kind::InvalidField) << bad;
    EXPECT_NE(refused.error().message.find("\"axes\""), std::string::npos) << refused.error().message;
  }
}

TEST(SensorAxes, SideMountedLevelTurnGivesTheUprightAnalysis) {
  const SampleTable upright = without(level_turn(), {Channel::pitch, Channel::roll, Channel::ax, Channel::ay,
                                                     Channel::az});
  const LogAnalysis reference = analyze_log(loaded(upright), {});
  for (const char* text : {"x,-z,y", "x,z,-y", "y,z,x", "-z,x,-y"}) {
    SCOPED_TRACE(text);
    const AnalysisParameters parameters = with_axes(text);
    const SampleTable mounted = as_mounted(upright, *parameters.sensor_axes);
    expect_same_analysis(reference, analyze_log(loaded(mounted), parameters));
  }
}

TEST(SensorAxes, SideMountedTurnWithoutAxesRefusedNamingThem) {
  const SampleTable upright = without(level_turn(), {Channel::pitch, Channel::roll, Channel::ax, Channel::ay,
                                                     Channel::az});
  const AnalysisParameters y_down = with_axes("x,-z,y");
  const LogAnalysis analysed = analyze_log(loaded(as_mounted(upright, *y_down.sensor_axes)), {});
  ASSERT_FALSE(analysed.result.has_value());
  EXPECT_EQ(analysed.result.error().kind, analysis::AnalysisErrorKind::TurnAxisNotZ) << analysed.result.error().message;
  const std::string& message = analysed.result.error().message;
  EXPECT_NE(message.find("about the sensor's y axis"), std::string::npos) << message;
  EXPECT_NE(message.find("mx-mz plane"), std::string::npos) << message;
  EXPECT_NE(message.find("axes=x,-z,y if its y axis points down"), std::string::npos) << message;
  EXPECT_NE(message.find("axes=x,z,-y if it points up"), std::string::npos) << message;

  const AnalysisParameters x_down = with_axes("y,z,x");
  const LogAnalysis about_x = analyze_log(loaded(as_mounted(upright, *x_down.sensor_axes)), {});
  ASSERT_FALSE(about_x.result.has_value());
  EXPECT_EQ(about_x.result.error().kind, analysis::AnalysisErrorKind::TurnAxisNotZ);
  EXPECT_NE(about_x.result.error().message.find("axes=y,z,x if its x axis points down"), std::string::npos)
      << about_x.result.error().message;
}

TEST(SensorAxes, AccelerometerTurnedWithTheField) {
  // Pitch rocked by 10 deg; the attitude comes from the accelerometer, which
  // is logged in the sensor's axes like the field.
  const SampleTable upright = without(level_turn(10.0), {Channel::pitch, Channel::roll});
  const LogAnalysis reference = analyze_log(loaded(upright), {});
  ASSERT_EQ(reference.input.attitude_source, "accelerometer");
  const AnalysisParameters parameters = with_axes("z,x,y");
  const LogAnalysis mounted = analyze_log(loaded(as_mounted(upright, *parameters.sensor_axes)), parameters);
  EXPECT_EQ(mounted.input.attitude_source, "accelerometer");
  expect_same_analysis(reference, mounted);
}

TEST(SensorAxes, LeftHandedAxesWarnedAndMissingMzRefused) {
  const SampleTable upright = without(level_turn(), {Channel::pitch, Channel::roll, Channel::ax, Channel::ay,
                                                     Channel::az});
  const LogAnalysis mirrored = analyze_log(loaded(upright), with_axes("x,y,-z"));
  ASSERT_TRUE(mirrored.result.has_value());
  ASSERT_FALSE(mirrored.input.warnings.empty());
  EXPECT_NE(mirrored.input.warnings.front().find("left-handed"), std::string::npos) << mirrored.input.warnings.front();

  const LogAnalysis flat = analyze_log(loaded(without(upright, {Channel::mz})), with_axes("x,-z,y"));
  ASSERT_FALSE(flat.result.has_value());
  EXPECT_EQ(flat.result.error().kind, analysis::AnalysisErrorKind::InvalidOption);
  EXPECT_NE(flat.result.error().message.find("no mz column"), std::string::npos) << flat.result.error().message;
}

std::string read_file(const std::string& path);

// A hand-held tumble through +-60 deg of pitch and +-80 deg of roll over three
// turns: the sphere is covered, so the 3-D chain runs with the accelerometer.
SampleTable tumble() {
  std::expected<simulation::SimulatedLog, simulation::SimulationError> log =
      simulation::simulate(testing::wide_tumble(), 43);
  EXPECT_TRUE(log.has_value());
  return without(log->table, {Channel::pitch, Channel::roll});
}

TEST(SensorAxes, AccelerometerInOtherAxesRefusedNamingThem) {
  const SampleTable logged = tumble();
  const LogAnalysis same_frame = analyze_log(loaded(logged), {});
  ASSERT_TRUE(same_frame.result.has_value()) << same_frame.result.error().message;
  EXPECT_EQ(same_frame.input.horizontal_source, "ellipsoid_tilt_compensated");

  // The accelerometer chip turned against the magnetometer: its columns are
  // the magnetometer-frame vector read in the axes y,-x,z.
  const analysis::SensorAxes turned = *with_axes("y,-x,z").sensor_axes;
  const LogAnalysis mixed = analyze_log(loaded(as_mounted(logged, turned, false)), {});
  ASSERT_FALSE(mixed.result.has_value());
  EXPECT_EQ(mixed.result.error().kind, analysis::AnalysisErrorKind::AccelerometerAxesMismatch)
      << mixed.result.error().message;
  EXPECT_NE(mixed.result.error().message.find("read as y,-x,z"), std::string::npos) << mixed.result.error().message;
}

TEST(SensorAxes, RealTumbleWithTheAccelerometerInOtherAxesRefused) {
  // HMC5883L set 1 tumble: the MPU6050 is mounted in other axes than the
  // magnetometer (the level turn of the same set shows it), so gravity keeps
  // no fixed angle to the field until read as x,-z,y.
  const std::string bytes =
      read_file(std::string(SWINGLAB_REAL_LOGS_DIR) + "/sunsided-hmc5883l/set-1_tilt-sphere/mag.csv");
  std::expected<ingest::ParsedLog, ingest::ParseError> parsed = ingest::parse_log(bytes, {});
  ASSERT_TRUE(parsed.has_value()) << parsed.error().message;
  const LogAnalysis analysed = analyze_log(loaded(parsed->samples), {});
  ASSERT_FALSE(analysed.result.has_value());
  EXPECT_EQ(analysed.result.error().kind, analysis::AnalysisErrorKind::AccelerometerAxesMismatch)
      << analysed.result.error().message;
  EXPECT_NE(analysed.result.error().message.find("read as x,-z,y"), std::string::npos)
      << analysed.result.error().message;
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  EXPECT_TRUE(in.good()) << path;
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// Sum of the heading steps, each wrapped into (-180, 180]: the signed turn.
double turned_deg(const std::vector<double>& heading_deg) {
  double total = 0.0;
  for (std::size_t i = 1; i < heading_deg.size(); ++i) total += std::remainder(heading_deg[i] - heading_deg[i - 1], 360.0);
  return total;
}

TEST(SensorAxes, RealSideMountedTurnRefusedThenAnalysedWithItsAxes) {
  // HMC5883L set 1: turned twice counter-clockwise about the vertical, with the
  // magnetometer mounted so that the turn shows in mx-mz (its SOURCE.md). The
  // accelerometer is another chip in other axes, so the attitude is not used.
  const std::string bytes = read_file(std::string(SWINGLAB_REAL_LOGS_DIR) +
                                      "/sunsided-hmc5883l/set-1_rotate-360ccw-around-z-pointing-up/mag.csv");
  std::expected<ingest::ParsedLog, ingest::ParseError> parsed = ingest::parse_log(bytes, {});
  ASSERT_TRUE(parsed.has_value()) << parsed.error().message;
  const std::optional<LoadedLog> log = loaded(parsed->samples);
  AnalysisParameters level;
  level.attitude = AttitudeSource::None;
  const LogAnalysis refused = analyze_log(*log, level);
  ASSERT_FALSE(refused.result.has_value());
  EXPECT_EQ(refused.result.error().kind, analysis::AnalysisErrorKind::TurnAxisNotZ) << refused.result.error().message;
  EXPECT_NE(refused.result.error().message.find("about the sensor's y axis"), std::string::npos)
      << refused.result.error().message;

  AnalysisParameters mounted = with_axes("x,-z,y");
  mounted.attitude = AttitudeSource::None;
  const LogAnalysis analysed = analyze_log(*log, mounted);
  ASSERT_TRUE(analysed.result.has_value()) << analysed.result.error().message;
  EXPECT_TRUE(analysed.result->fit.coverage.full_turn);
  // Two counter-clockwise turns: the heading falls by about 720 deg (the
  // integrated gyro, its own reference, says by how much).
  const auto gyro_column = std::find_if(parsed->extra_columns.begin(), parsed->extra_columns.end(),
                                        [](const ingest::NamedColumn& c) { return c.name == "gyro_z_integrated_deg"; });
  ASSERT_NE(gyro_column, parsed->extra_columns.end());
  const std::vector<double>& gyro = gyro_column->values;
  const double gyro_turn = gyro.back() - gyro.front();
  EXPECT_NEAR(turned_deg(analysed.result->compensated_heading_deg), -gyro_turn, 0.05 * std::abs(gyro_turn));
}

}  // namespace
}  // namespace swinglab::pipeline
