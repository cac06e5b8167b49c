// The whole pipeline on simulated logs: reference sources, baseline zero,
// warnings and error kinds.
#include "analysis/swing_analysis.hpp"

#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "simulation/presets.hpp"
#include "simulation/simulator.hpp"

namespace swinglab::analysis {
namespace {

Eigen::Matrix2Xd points_of(const SampleTable& table) {
  Eigen::Matrix2Xd points(2, static_cast<Eigen::Index>(table.size()));
  for (std::size_t i = 0; i < table.size(); ++i) {
    points(0, static_cast<Eigen::Index>(i)) = table[Channel::mx][i];
    points(1, static_cast<Eigen::Index>(i)) = table[Channel::my][i];
  }
  return points;
}

bool has_warning(const SwingAnalysis& a, WarningCode code) {
  for (const Warning& w : a.warnings)
    if (w.code == code) return true;
  return false;
}

TEST(SwingAnalysis, UniformRotationRecoversTurntableHeading) {
  simulation::SwingSpec spec = simulation::preset("soft2").value();
  spec.rotation.start_heading_deg = 200.0;
  spec.rotation.clockwise = false;
  const simulation::SimulatedLog log = simulation::simulate(spec, 4u).value();
  SwingOptions options;
  options.time_s = log.table[Channel::t];
  options.reference_mode = ReferenceMode::UniformRotation;
  const SwingAnalysis a = analyze_swing(points_of(log.table), options).value();
  ASSERT_EQ(a.reference.source, ReferenceSource::UniformRotation);
  ASSERT_TRUE(a.reference.uniform.has_value());
  EXPECT_FALSE(a.reference.uniform->clockwise);
  EXPECT_TRUE(a.reference.uniform->whole_turns);
  EXPECT_NEAR(a.reference.zero_deg, 200.0, 0.05);
  double worst = 0.0;
  for (std::size_t i = 0; i < log.truth.heading_deg.size(); ++i)
    worst = std::max(worst, std::abs(wrap_180(a.reference_heading_deg[i] - log.truth.heading_deg[i])));
  EXPECT_LT(worst, 0.05);
  EXPECT_TRUE(has_warning(a, WarningCode::ReferenceFromCompensatedHeading));
  EXPECT_FALSE(has_warning(a, WarningCode::TimeMissing));
}

TEST(SwingAnalysis, NonUniformHandTurnGivesCalibrationButNoAssumedDeviation) {
  // A hand turn whose rate swings by +-60 % twice over the log: a uniform line
  // misses its heading by tens of degrees, so A-E from it would be the hand's.
  simulation::SwingSpec spec = simulation::preset("hard1").value();
  spec.rotation.rate_modulation = 0.6;
  spec.rotation.rate_modulation_cycles = 2.0;
  const simulation::SimulatedLog log = simulation::simulate(spec, 6u).value();
  SwingOptions options;
  options.time_s = log.table[Channel::t];
  options.reference_mode = ReferenceMode::UniformRotation;
  const SwingAnalysis a = analyze_swing(points_of(log.table), options).value();
  ASSERT_TRUE(a.reference.uniform.has_value());
  EXPECT_GT(a.reference.uniform->residual_rms_deg, 5.0);
  EXPECT_TRUE(has_warning(a, WarningCode::NonUniformRotation));
  EXPECT_FALSE(has_warning(a, WarningCode::SmithUndetermined));
  EXPECT_FALSE(a.after.smith.has_value());
  EXPECT_FALSE(a.after.card.has_value());
  EXPECT_FALSE(a.before.smith.has_value());
  // The calibration does not depend on the reference: Table 1 hard iron (1).
  EXPECT_NEAR(a.fit.ellipse.center.x(), 480.8, 0.002 * 6491.1);
  EXPECT_NEAR(a.fit.ellipse.center.y(), 5732.3, 0.002 * 6491.1);

  // The same turn at a uniform rate keeps its A-E.
  spec.rotation.rate_modulation = 0.0;
  const simulation::SimulatedLog steady = simulation::simulate(spec, 6u).value();
  options.time_s = steady.table[Channel::t];
  const SwingAnalysis b = analyze_swing(points_of(steady.table), options).value();
  EXPECT_FALSE(has_warning(b, WarningCode::NonUniformRotation));
  EXPECT_TRUE(b.after.smith.has_value());
}

TEST(SwingAnalysis, BaselineZeroCorrectsMisalignedTurntableColumn) {
  // Both runs read a turntable whose index is 7 deg off; the baseline's zero
  // takes it out of the second run.
  simulation::SwingSpec base_spec = simulation::preset("original").value();
  base_spec.reference.offset_deg = 7.0;
  simulation::SwingSpec run_spec = simulation::preset("hard2").value();
  run_spec.reference.offset_deg = 7.0;
  const simulation::SimulatedLog base_log = simulation::simulate(base_spec, 1u).value();
  const simulation::SimulatedLog run_log = simulation::simulate(run_spec, 2u).value();
  SwingOptions base_options;
  base_options.reference_deg = base_log.table[Channel::heading_ref];
  const SwingAnalysis base = analyze_swing(points_of(base_log.table), base_options).value();
  EXPECT_NEAR(base.after.stats.zero_offset_deg, 7.0, 0.05);
  const double zero = baseline_zero_deg(base);
  EXPECT_NEAR(zero, -7.0, 0.05);
  SwingOptions run_options;
  run_options.reference_deg = run_log.table[Channel::heading_ref];
  run_options.baseline_zero_deg = zero;
  const SwingAnalysis run = analyze_swing(points_of(run_log.table), run_options).value();
  EXPECT_TRUE(run.reference.baseline_zero_applied);
  EXPECT_NEAR(run.after.stats.zero_offset_deg, 0.0, 0.05);
}

TEST(SwingAnalysis, ReportsPhiUndeterminedForNearCircle) {
  // hard1's axis ratio is 1.008: phi carries no information.
  const simulation::SimulatedLog log = simulation::simulate(simulation::preset("hard1").value(), 3u).value();
  SwingOptions options;
  options.reference_deg = log.table[Channel::heading_ref];
  const SwingAnalysis a = analyze_swing(points_of(log.table), options).value();
  EXPECT_TRUE(has_warning(a, WarningCode::PhiUndetermined));
  EXPECT_FALSE(has_warning(a, WarningCode::PartialCoverage));
  EXPECT_FALSE(has_warning(a, WarningCode::LargeResidualAfterCompensation));
}

TEST(SwingAnalysis, WarnsOnMissingTimeForUniformReference) {
  const simulation::SimulatedLog log = simulation::simulate(simulation::preset("original").value(), 3u).value();
  const SwingAnalysis a = analyze_swing(points_of(log.table)).value();
  EXPECT_EQ(a.reference.source, ReferenceSource::UniformRotation);
  EXPECT_TRUE(has_warning(a, WarningCode::TimeMissing));
  EXPECT_LT(a.after.stats.relative_rms_deg, 0.5);
}

TEST(SwingAnalysis, WarnsOnPartialCoverageOfThreeQuarterTurn) {
  simulation::SwingSpec spec = simulation::preset("soft2").value();
  spec.rotation.turns = 0.75;
  const simulation::SimulatedLog log = simulation::simulate(spec, 8u).value();
  SwingOptions options;
  options.reference_deg = log.table[Channel::heading_ref];
  const SwingAnalysis a = analyze_swing(points_of(log.table), options).value();
  EXPECT_TRUE(has_warning(a, WarningCode::PartialCoverage));
  EXPECT_LT(a.after.stats.relative_rms_deg, 1.0);
}

TEST(SwingAnalysis, AxisConventionAnalysesRotatedMount) {
  // The same log read by a sensor mounted with y forward and x to the left:
  // (mx', my') = (-my, mx). With the matching convention the headings agree.
  const simulation::SimulatedLog log = simulation::simulate(simulation::preset("soft1").value(), 9u).value();
  const Eigen::Matrix2Xd points = points_of(log.table);
  Eigen::Matrix2Xd mounted(2, points.cols());
  mounted.row(0) = -points.row(1);
  mounted.row(1) = points.row(0);
  SwingOptions options;
  options.reference_deg = log.table[Channel::heading_ref];
  const SwingAnalysis plain = analyze_swing(points, options).value();
  options.convention = parse_axis_convention("y,-x").value();
  const SwingAnalysis turned = analyze_swing(mounted, options).value();
  EXPECT_NEAR(turned.after.stats.zero_offset_deg, plain.after.stats.zero_offset_deg, 1e-6);
  EXPECT_NEAR(wrap_180(turned.compensated_heading_deg[1234] - plain.compensated_heading_deg[1234]), 0.0, 1e-6);
}

TEST(SwingAnalysis, ErrorKinds) {
  const simulation::SimulatedLog log = simulation::simulate(simulation::preset("original").value(), 3u).value();
  const Eigen::Matrix2Xd points = points_of(log.table);
  SwingOptions options;
  const std::vector<double> short_time(10, 0.0);
  options.time_s = short_time;
  EXPECT_EQ(analyze_swing(points, options).error().kind, AnalysisErrorKind::LengthMismatch);
  options = {};
  options.reference_mode = ReferenceMode::Column;
  EXPECT_EQ(analyze_swing(points, options).error().kind, AnalysisErrorKind::MissingReference);
  options = {};
  options.convention = AxisConvention{0, 1.0, 0, 1.0};
  EXPECT_EQ(analyze_swing(points, options).error().kind, AnalysisErrorKind::InvalidOption);
  options = {};
  const std::vector<double> still(points.cols(), 1.0);
  options.time_s = still;
  EXPECT_EQ(analyze_swing(points, options).error().kind, AnalysisErrorKind::BadReference);
  EXPECT_EQ(analyze_swing(points.leftCols(3)).error().kind, AnalysisErrorKind::TooFewPoints);
  Eigen::Matrix2Xd bad = points;
  bad(0, 5) = std::nan("");
  EXPECT_EQ(analyze_swing(bad).error().kind, AnalysisErrorKind::NonFinite);
}

}  // namespace
}  // namespace swinglab::analysis
