// A refused fit is put down to what the log shows: a sensor that tilted
// without turning, a short arc, or accelerometer tilt taken in motion, on
// simulated logs with known truth and on the real recordings.
#include <gtest/gtest.h>

#include <fstream>
#include <iterator>
#include <string>

#include "ingest/parse.hpp"
#include "pipeline/analyze.hpp"
#include "simulation/simulator.hpp"
#include "test/pipeline/simulated_logs.hpp"

namespace swinglab::pipeline {
namespace {

using testing::loaded;

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

LogAnalysis analyze_real(const std::string& relative, const AnalysisParameters& parameters = {}) {
  const std::string bytes = read_file(std::string(SWINGLAB_REAL_LOGS_DIR) + relative);
  std::expected<ingest::ParsedLog, ingest::ParseError> parsed = ingest::parse_log(bytes, {});
  EXPECT_TRUE(parsed.has_value()) << relative;
  return analyze_log(loaded(parsed ? parsed->samples : SampleTable{}), parameters);
}

// A vehicle rocking by +-20 deg while its heading stays put: the 3-D field
// moves with the tilt, the levelled field only by its noise.
simulation::SwingSpec rocking_without_turning() {
  simulation::SwingSpec spec;
  spec.sample_count = 3000;
  spec.sample_rate_hz = 50.0;
  spec.earth.horizontal = 200.0;
  spec.earth.inclination_deg = 65.0;
  spec.rotation.turns = 0.0;
  spec.attitude.pitch_wobble_deg = 20.0;
  spec.attitude.pitch_wobble_hz = 0.3;
  spec.attitude.roll_wobble_deg = 20.0;
  spec.attitude.roll_wobble_hz = 0.17;
  spec.hard_iron = Eigen::Vector3d(40.0, -25.0, 0.0);
  spec.noise.sigma = 0.01;
  spec.noise.relative = true;
  return spec;
}

TEST(RefusalDiagnosis, TiltingWithoutTurningIsInsufficientCoverage) {
  auto log = simulation::simulate(rocking_without_turning(), 81);
  ASSERT_TRUE(log.has_value());
  const LogAnalysis analysed = analyze_log(loaded(log->table), {});
  ASSERT_FALSE(analysed.result.has_value());
  EXPECT_EQ(analysed.result.error().kind, analysis::AnalysisErrorKind::InsufficientCoverage)
      << analysed.result.error().message;
  EXPECT_NE(analysed.result.error().message.find("tilted but its levelled field stayed within its noise"),
            std::string::npos)
      << analysed.result.error().message;
}

TEST(RefusalDiagnosis, TheReferenceSpanIsQuoted) {
  simulation::SwingSpec spec = rocking_without_turning();
  spec.rotation.turns = 0.01;  // 3.6 deg of heading
  auto log = simulation::simulate(spec, 82);
  ASSERT_TRUE(log.has_value());
  const LogAnalysis analysed = analyze_log(loaded(log->table), {});
  ASSERT_FALSE(analysed.result.has_value());
  EXPECT_EQ(analysed.result.error().kind, analysis::AnalysisErrorKind::InsufficientCoverage)
      << analysed.result.error().message;
  EXPECT_NE(analysed.result.error().message.find("the reference heading spans only 4 deg"), std::string::npos)
      << analysed.result.error().message;
}

TEST(RefusalDiagnosis, AStaticSensorStaysStatic) {
  simulation::SwingSpec spec = rocking_without_turning();
  spec.attitude = {};
  auto log = simulation::simulate(spec, 83);
  ASSERT_TRUE(log.has_value());
  const LogAnalysis analysed = analyze_log(loaded(log->table), {});
  ASSERT_FALSE(analysed.result.has_value());
  EXPECT_EQ(analysed.result.error().kind, analysis::AnalysisErrorKind::StaticSensor)
      << analysed.result.error().message;
}

TEST(RefusalDiagnosis, RealPx4LogTiltsThroughOnly28DegOfHeading) {
  // A PX4 flight whose yaw spans 28 deg while it rolls +-22 deg (its SOURCE.md).
  AnalysisParameters parameters;
  const LogAnalysis analysed = analyze_real("/px4-pyulog-sample/mag.csv", parameters);
  ASSERT_FALSE(analysed.result.has_value());
  EXPECT_EQ(analysed.result.error().kind, analysis::AnalysisErrorKind::InsufficientCoverage)
      << analysed.result.error().message;
}

TEST(RefusalDiagnosis, RealHandHeldLogWithAccelerometerTiltIsCorruptedByAcceleration) {
  // x-io Fusion example: swung by hand with tilts to 70 deg; the accelerometer
  // stays near 1 g, but the centripetal force tilts its gravity against the
  // field by 2-9 deg RMS in the moving segments (its SOURCE.md).
  const LogAnalysis analysed = analyze_real("/xio-fusion/mag.csv");
  ASSERT_FALSE(analysed.result.has_value());
  EXPECT_EQ(analysed.result.error().kind, analysis::AnalysisErrorKind::TiltCorruptedByAcceleration)
      << analysed.result.error().message;
  EXPECT_NE(analysed.result.error().message.find("although |a| stays near 1 g"), std::string::npos)
      << analysed.result.error().message;
}

}  // namespace
}  // namespace swinglab::pipeline
