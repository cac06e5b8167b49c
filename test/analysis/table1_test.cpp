// The seed paper's Table 1 cases, simulated: fit recovery, compensated heading,
// and the lab-fixed dipole that only the A-E model can correct.
#include <cmath>
#include <numbers>
#include <string>

#include <Eigen/Core>
#include <gtest/gtest.h>

#include "analysis/swing_analysis.hpp"
#include "simulation/presets.hpp"
#include "simulation/simulator.hpp"

namespace swinglab::analysis {
namespace {

using simulation::kTable1;

// Issue 2's acceptance figures.
constexpr double kGeometryTolerance = 0.002;    // centre and semi-axes within 0.2% of the radius
constexpr double kPhiToleranceRad = std::numbers::pi / 180.0;  // 1 deg
constexpr double kPhiDeterminedRatio = 0.02;    // |ratio - 1| above which phi must be recovered
constexpr std::uint64_t kSeed = 20260101;

struct SimulatedRun {
  simulation::SimulatedLog log;
  SwingAnalysis analysis;
};

SimulatedRun run_preset(std::string_view name, std::uint64_t seed = kSeed) {
  const simulation::SwingSpec spec = simulation::preset(name).value();
  simulation::SimulatedLog log = simulation::simulate(spec, seed).value();
  const std::size_t n = log.table.size();
  Eigen::Matrix2Xd points(2, static_cast<Eigen::Index>(n));
  for (std::size_t i = 0; i < n; ++i) {
    points(0, static_cast<Eigen::Index>(i)) = log.table[Channel::mx][i];
    points(1, static_cast<Eigen::Index>(i)) = log.table[Channel::my][i];
  }
  SwingOptions options;
  options.time_s = log.table[Channel::t];
  options.reference_deg = log.table[Channel::heading_ref];
  auto analysis = analyze_swing(points, options);
  EXPECT_TRUE(analysis.has_value()) << name << ": " << (analysis ? "" : analysis.error().message);
  return SimulatedRun{std::move(log), analysis ? std::move(*analysis) : SwingAnalysis{}};
}

// RMS of the compensated heading error against the simulated true heading.
double heading_rms_error(const SimulatedRun& run) {
  double sq = 0.0;
  const auto& truth = run.log.truth.heading_deg;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    const double d = wrap_180(truth[i] - run.analysis.compensated_heading_deg[i]);
    sq += d * d;
  }
  return std::sqrt(sq / static_cast<double>(truth.size()));
}

TEST(Table1, RecoversEachCaseGeometry) {
  for (const simulation::Table1Row& row : kTable1) {
    const SimulatedRun run = run_preset(row.name);
    const Ellipse truth = simulation::canonical(row);
    const Ellipse& fit = run.analysis.fit.ellipse;
    const double radius = 0.5 * (truth.rx + truth.ry);
    const double tol = kGeometryTolerance * radius;
    EXPECT_NEAR(fit.center.x(), truth.center.x(), tol) << row.name;
    EXPECT_NEAR(fit.center.y(), truth.center.y(), tol) << row.name;
    EXPECT_NEAR(fit.rx, truth.rx, tol) << row.name;
    EXPECT_NEAR(fit.ry, truth.ry, tol) << row.name;
    const double ratio = truth.rx / truth.ry;
    if (std::abs(ratio - 1.0) > kPhiDeterminedRatio) {
      EXPECT_TRUE(run.analysis.fit.phi_determined) << row.name;
      EXPECT_NEAR(std::remainder(fit.phi - truth.phi, std::numbers::pi), 0.0, kPhiToleranceRad) << row.name;
    } else {
      EXPECT_FALSE(run.analysis.fit.phi_determined) << row.name << " ratio " << ratio;
    }
  }
}

TEST(Table1, BodyFixedIronCompensatesBelowHalfDegreeRms) {
  // Every Table 1 case is body-fixed hard + soft iron in the simulation.
  for (const simulation::Table1Row& row : kTable1) {
    const SimulatedRun run = run_preset(row.name);
    EXPECT_LT(heading_rms_error(run), 0.5) << row.name;
  }
}

TEST(Table1, OriginalCaseStaysWithinOneDegree) {
  const SimulatedRun run = run_preset("original");
  ASSERT_EQ(run.analysis.reference.source, ReferenceSource::Column);
  // The paper's +-1 deg for the original field, against the turntable column. The
  // systematic error (A-E card) must stay inside it; single samples carry
  // 0.29 deg of white heading noise (0.5% of the radius), so allow 1% outside.
  ASSERT_TRUE(run.analysis.after.card.has_value());
  for (const DeviationCardRow& row : *run.analysis.after.card)
    EXPECT_LT(std::abs(row.deviation_deg), 1.0) << row.compass_heading_deg;
  std::size_t inside = 0;
  for (double d : run.analysis.deviation_compensated_deg) inside += std::abs(d) <= 1.0 ? 1 : 0;
  EXPECT_GE(static_cast<double>(inside), 0.99 * static_cast<double>(run.analysis.deviation_compensated_deg.size()));
}

TEST(Table1, HardIronLeavesRawHeadingFarOffButCompensatedClose) {
  // hard1 moves the centre by 89% of the radius: the raw heading is useless.
  const SimulatedRun run = run_preset("hard1");
  EXPECT_GT(run.analysis.before.stats.absolute_max_deg, 45.0);
  EXPECT_LT(run.analysis.after.stats.absolute_rms_deg, 0.5);
}

TEST(Table1, DipoleLeavesResidualAboveTenDegreesAfterEllipseCompensation) {
  const SimulatedRun run = run_preset("dipole");
  EXPECT_GT(run.analysis.after.stats.relative_max_deg, 10.0);
  bool warned = false;
  for (const Warning& w : run.analysis.warnings) warned |= w.code == WarningCode::LargeResidualAfterCompensation;
  EXPECT_TRUE(warned);
}

TEST(Table1, RemovesNinetyPercentOfDipoleResidual) {
  const SimulatedRun run = run_preset("dipole");
  const DeviationReport& after = run.analysis.after;
  ASSERT_TRUE(after.smith.has_value());
  ASSERT_TRUE(after.after_smith.has_value());
  // The residual is mostly sinusoidal: A-E leaves less than 10% of its RMS
  // (what remains includes the 0.29 deg heading noise).
  EXPECT_LT(after.after_smith->relative_rms_deg, 0.1 * after.stats.relative_rms_deg);
  EXPECT_LT(after.smith->residual_rms_deg, 0.1 * after.stats.relative_rms_deg);
}

}  // namespace
}  // namespace swinglab::analysis
