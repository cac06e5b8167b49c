// The model comparison beside a result runs on the result's horizontal field,
// samples and reference: its recommendation is never worse than 1.2 times the
// best figure the result reports.
#include <gtest/gtest.h>

#include <algorithm>

#include "analysis/model_comparison.hpp"
#include "pipeline/analyze.hpp"
#include "simulation/presets.hpp"
#include "simulation/simulator.hpp"
#include "test/pipeline/simulated_logs.hpp"

namespace swinglab::pipeline {
namespace {

// The bound the issue sets between the recommendation and the result's best figure.
constexpr double kRecommendationBound = 1.2;

LoadedLog loaded(const simulation::SwingSpec& spec, std::uint64_t seed) {
  auto log = simulation::simulate(spec, seed);
  EXPECT_TRUE(log.has_value());
  LoadedLog out;
  out.samples = log->table;
  return out;
}

// A hand-tilted swing: three turns while pitch and roll wobble widely, with
// soft and hard iron, so only the 3-D chain removes the iron before levelling.
simulation::SwingSpec tilted_spec() {
  simulation::SwingSpec spec = testing::wide_tumble();
  spec.soft_iron << 1.08, 0.05, -0.03, 0.05, 0.94, 0.04, -0.03, 0.04, 1.02;
  return spec;
}

// Every relative-RMS figure the result document reports.
double best_reported(const LogAnalysis& analysed) {
  const analysis::SwingAnalysis& r = *analysed.result;
  double best = std::min(r.before.stats.relative_rms_deg, r.after.stats.relative_rms_deg);
  if (r.after.after_smith) best = std::min(best, r.after.after_smith->relative_rms_deg);
  if (r.before.after_smith) best = std::min(best, r.before.after_smith->relative_rms_deg);
  for (const analysis::ModelScore& score : analysed.context.model_comparison->scores) {
    if (score.available) best = std::min(best, score.rms_deg);
  }
  return best;
}

void expect_recommendation_within_bound(const LogAnalysis& analysed) {
  ASSERT_TRUE(analysed.result.has_value()) << analysed.result.error().message;
  ASSERT_TRUE(analysed.context.model_comparison.has_value()) << analysed.context.model_comparison_unavailable;
  const analysis::ModelComparison& models = *analysed.context.model_comparison;
  EXPECT_LE(models.expected_rms_deg, kRecommendationBound * best_reported(analysed)) << models.recommendation;
  // The ellipse row is the main result itself.
  EXPECT_DOUBLE_EQ(models.scores[static_cast<std::size_t>(analysis::HeadingModel::EllipseMap)].rms_deg,
                   analysed.result->after.stats.relative_rms_deg);
}

TEST(ModelComparisonChain, TiltedSwingIsScoredOnTheLevelledField) {
  const LogAnalysis analysed = analyze_log(loaded(tilted_spec(), 33), {});
  expect_recommendation_within_bound(analysed);
  // The sphere is covered, so the 3-D chain levelled a calibrated field: the
  // main result already is ellipsoid + tilt and every row scores under 1 deg.
  EXPECT_EQ(analysed.input.horizontal_source, "ellipsoid_tilt_compensated");
  EXPECT_EQ(analysed.input.chain, "3d");
  const analysis::ModelComparison& models = *analysed.context.model_comparison;
  EXPECT_LT(models.expected_rms_deg, 1.0) << models.recommendation;
  EXPECT_LT(models.scores[static_cast<std::size_t>(analysis::HeadingModel::EllipsoidTilt)].rms_deg, 1.0);
}

TEST(ModelComparisonChain, LevelPresetsKeepTheBound) {
  for (const char* name : {"original", "hard1", "soft2", "dipole"}) {
    SCOPED_TRACE(name);
    auto spec = simulation::preset(name);
    ASSERT_TRUE(spec.has_value());
    expect_recommendation_within_bound(analyze_log(loaded(*spec, 36), {}));
  }
}

}  // namespace
}  // namespace swinglab::pipeline
