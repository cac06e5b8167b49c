// Model comparison on simulated swings whose best model is known by construction:
// the scores are the main result's own figures.
#include "analysis/model_comparison.hpp"

#include <gtest/gtest.h>

#include "analysis/swing_analysis.hpp"
#include "simulation/presets.hpp"
#include "simulation/simulator.hpp"

namespace swinglab::analysis {
namespace {

const ModelScore& of(const ModelComparison& c, HeadingModel m) { return c.scores[static_cast<std::size_t>(m)]; }

// The level analysis of a preset against its heading_ref column.
SwingAnalysis analyse_preset(std::string_view name, std::uint64_t seed) {
  auto spec = simulation::preset(name);
  EXPECT_TRUE(spec.has_value());
  auto log = simulation::simulate(*spec, seed);
  EXPECT_TRUE(log.has_value());
  const SampleTable& table = log->table;
  Eigen::Matrix2Xd points(2, static_cast<Eigen::Index>(table.size()));
  for (std::size_t i = 0; i < table.size(); ++i) {
    points.col(static_cast<Eigen::Index>(i)) << table[Channel::mx][i], table[Channel::my][i];
  }
  SwingOptions options;
  options.time_s = table[Channel::t];
  options.reference_deg = table[Channel::heading_ref];
  options.reference_mode = ReferenceMode::Column;
  auto result = analyze_swing(points, options);
  EXPECT_TRUE(result.has_value());
  return *result;
}

const EllipsoidTiltHeading kNoEllipsoid{{}, "a level swing cannot determine a 3-D fit"};

TEST(ModelComparison, HardIronLevelSwingRecommendsEllipseMap) {
  const SwingAnalysis result = analyse_preset("hard1", 31);
  const auto comparison = compare_models(result, kNoEllipsoid);
  ASSERT_TRUE(comparison.has_value()) << comparison.error().message;
  EXPECT_EQ(comparison->recommended, HeadingModel::EllipseMap) << comparison->recommendation;
  // A hard-iron offset near the field's radius ruins the raw heading.
  EXPECT_GT(of(*comparison, HeadingModel::None).rms_deg, 10.0);
  EXPECT_LT(of(*comparison, HeadingModel::EllipseMap).rms_deg, 1.0);
  EXPECT_DOUBLE_EQ(comparison->expected_rms_deg, of(*comparison, HeadingModel::EllipseMap).rms_deg);
  // The scores are the result's own figures, not a second analysis.
  EXPECT_DOUBLE_EQ(of(*comparison, HeadingModel::EllipseMap).rms_deg, result.after.stats.relative_rms_deg);
  EXPECT_DOUBLE_EQ(of(*comparison, HeadingModel::None).rms_deg, result.before.stats.relative_rms_deg);
  EXPECT_FALSE(of(*comparison, HeadingModel::EllipsoidTilt).available);
  EXPECT_EQ(of(*comparison, HeadingModel::EllipsoidTilt).reason, kNoEllipsoid.reason);
}

TEST(ModelComparison, LabFixedDipoleRecommendsSmithCorrection) {
  const SwingAnalysis result = analyse_preset("dipole", 32);
  const auto comparison = compare_models(result, kNoEllipsoid);
  ASSERT_TRUE(comparison.has_value()) << comparison.error().message;
  // A disturbance that is not body-fixed: an A-E correction (of the raw or the
  // mapped heading) beats the ellipse map alone.
  EXPECT_TRUE(comparison->recommended == HeadingModel::EllipseMapSmith ||
              comparison->recommended == HeadingModel::RawSmith)
      << comparison->recommendation;
  EXPECT_LT(of(*comparison, HeadingModel::EllipseMapSmith).rms_deg,
            kRequiredRmsRatio * of(*comparison, HeadingModel::EllipseMap).rms_deg);
  ASSERT_TRUE(result.after.after_smith.has_value());
  EXPECT_DOUBLE_EQ(of(*comparison, HeadingModel::EllipseMapSmith).rms_deg, result.after.after_smith->relative_rms_deg);
}

TEST(ModelComparison, RefusesAResultWithoutReference) {
  SwingAnalysis result = analyse_preset("original", 34);
  result.reference_heading_deg.clear();
  const auto comparison = compare_models(result, kNoEllipsoid);
  ASSERT_FALSE(comparison.has_value());
  EXPECT_EQ(comparison.error().kind, ComparisonErrorKind::NoReference);
}

TEST(ModelComparison, EllipsoidHeadingOfTheWrongLengthIsUnavailable) {
  const SwingAnalysis result = analyse_preset("original", 35);
  const auto comparison = compare_models(result, EllipsoidTiltHeading{{1.0, 2.0}, {}});
  ASSERT_TRUE(comparison.has_value());
  EXPECT_FALSE(of(*comparison, HeadingModel::EllipsoidTilt).available);
}

}  // namespace
}  // namespace swinglab::analysis
