// A tilting level turn: the offset in mz is estimated with the ellipse and
// removed before levelling, so the compensated heading keeps its accuracy.
#include <gtest/gtest.h>

#include <cmath>

#include <nlohmann/json.hpp>

#include "pipeline/analyze.hpp"
#include "simulation/simulator.hpp"
#include "test/pipeline/simulated_logs.hpp"

namespace swinglab::pipeline {
namespace {

using testing::rms_heading_error;

// A vehicle turning once while it rocks by +-8 deg, with body iron below the
// sensor: an mz offset of 0.6 of the horizontal field, and soft iron.
simulation::SwingSpec rocking_turn(double hz) {
  simulation::SwingSpec spec;
  spec.sample_count = 3600;
  spec.earth.horizontal = 200.0;
  spec.earth.inclination_deg = 65.0;
  spec.attitude.pitch_wobble_deg = 8.0;
  spec.attitude.pitch_wobble_hz = 0.07;
  spec.attitude.roll_wobble_deg = 8.0;
  spec.attitude.roll_wobble_hz = 0.11;
  spec.soft_iron << 1.05, 0.03, 0.0, 0.03, 0.96, 0.0, 0.0, 0.0, 1.0;
  spec.hard_iron = Eigen::Vector3d(40.0, -25.0, hz);
  spec.noise.sigma = 0.002;
  spec.noise.relative = true;
  return spec;
}

// A level turn with pitch/roll columns: 1 deg RMS, the figure the issue sets
// for a turn levelled with an attitude filter's pitch and roll.
constexpr double kLevelTurnRmsLimitDeg = 1.0;

// With the offset removed, the heading is as good as that of the same log
// without one, to within this (a few hundredths of a degree of estimation
// noise); left in, the offset bends the levelled ellipse 26 times its noise
// (analysis/vertical_hard_iron_test.cpp).
constexpr double kOffsetCostDeg = 0.05;

LogAnalysis analyse(const SampleTable& table) { return analyze_log(testing::loaded(table), {}); }

TEST(VerticalHardIronChain, TheOffsetIsRemovedAndReported) {
  for (std::uint64_t seed : {61u, 62u, 63u}) {
    auto log = simulation::simulate(rocking_turn(120.0), seed);
    auto clean = simulation::simulate(rocking_turn(0.0), seed);
    ASSERT_TRUE(log.has_value() && clean.has_value());
    const LogAnalysis analysed = analyse(log->table);
    const LogAnalysis without = analyse(clean->table);
    ASSERT_TRUE(analysed.result.has_value()) << analysed.result.error().message;
    ASSERT_TRUE(without.result.has_value()) << without.result.error().message;
    EXPECT_EQ(analysed.input.horizontal_source, "tilt_compensated");
    ASSERT_TRUE(analysed.input.vertical_hard_iron.has_value());
    const nlohmann::json document = nlohmann::json::parse(analysed.document);
    const double hz = document["horizontal"]["vertical_hard_iron"].get<double>();
    const double sigma = document["horizontal"]["vertical_hard_iron_sigma"].get<double>();
    EXPECT_NEAR(hz, 120.0, 4.0 * sigma + 0.01 * 120.0) << "seed " << seed;
    const double rms = rms_heading_error(analysed.result->compensated_heading_deg, log->truth.heading_deg);
    EXPECT_LE(rms, kLevelTurnRmsLimitDeg) << "seed " << seed;
    const double floor = rms_heading_error(without.result->compensated_heading_deg, clean->truth.heading_deg);
    EXPECT_LE(rms, floor + kOffsetCostDeg) << "seed " << seed;
  }
}

TEST(VerticalHardIronChain, ALevelLogReportsNone) {
  simulation::SwingSpec spec = rocking_turn(120.0);
  spec.attitude = {};
  auto log = simulation::simulate(spec, 64);
  ASSERT_TRUE(log.has_value());
  const LogAnalysis analysed = analyse(log->table);
  ASSERT_TRUE(analysed.result.has_value()) << analysed.result.error().message;
  EXPECT_FALSE(analysed.input.vertical_hard_iron.has_value());
  const nlohmann::json document = nlohmann::json::parse(analysed.document);
  EXPECT_TRUE(document["horizontal"]["vertical_hard_iron"].is_null());
}

}  // namespace
}  // namespace swinglab::pipeline
