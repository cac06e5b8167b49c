// Tests of the outliers in the result document: fit.outliers and fit.outlier_count
// against the simulator's outlier samples, and the per-sample series flag.
#include "pipeline/result_document.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstddef>
#include <vector>

#include "pipeline/analyze.hpp"
#include "simulation/presets.hpp"
#include "simulation/simulator.hpp"

namespace swinglab::pipeline {
namespace {

using nlohmann::json;

simulation::SimulatedLog with_outliers(double fraction, std::uint64_t seed) {
  simulation::SwingSpec spec = simulation::preset("soft2").value();
  spec.sample_count = 720;
  spec.noise.outlier_fraction = fraction;
  spec.noise.outlier_size = 0.3;  // of the radius: 60 noise sigmas
  return simulation::simulate(spec, seed).value();
}

json result_document(const simulation::SimulatedLog& log, std::size_t max_points) {
  const PipelineInput input = make_pipeline_input(log.table, {});
  std::expected<analysis::SwingAnalysis, analysis::AnalysisError> result = run_pipeline(input, {});
  EXPECT_TRUE(result.has_value()) << (result ? "" : result.error().message);
  if (!result) return json{};
  return json::parse(analysis_result_text(*result, input.points, input.time_s, ResultContext{1, "counts", {}},
                                          max_points));
}

TEST(OutliersJson, FitListsTheSimulatedOutliers) {
  const simulation::SimulatedLog log = with_outliers(0.05, 5);
  const json doc = result_document(log, 720);
  const json& fit = doc.at("fit");
  const std::vector<std::size_t> flagged = fit.at("outliers").get<std::vector<std::size_t>>();
  EXPECT_EQ(fit.at("outlier_count").get<std::size_t>(), flagged.size());
  EXPECT_TRUE(std::is_sorted(flagged.begin(), flagged.end()));
  std::size_t simulated = 0, found = 0;
  for (std::size_t i = 0; i < log.truth.outlier.size(); ++i) {
    if (!log.truth.outlier[i]) continue;
    ++simulated;
    if (std::binary_search(flagged.begin(), flagged.end(), i)) ++found;
  }
  ASSERT_GT(simulated, 20u);
  EXPECT_GE(static_cast<double>(found), 0.9 * static_cast<double>(simulated));
  EXPECT_LE(flagged.size() - found, 2u);  // clean samples flagged
  EXPECT_GT(fit.at("predicted_heading_error_deg").get<double>(), 0.0);
}

TEST(OutliersJson, SeriesFlagsFollowTheDecimatedIndices) {
  const simulation::SimulatedLog log = with_outliers(0.05, 6);
  const json doc = result_document(log, 200);
  const std::vector<std::size_t> flagged = doc.at("fit").at("outliers").get<std::vector<std::size_t>>();
  const json& series = doc.at("series");
  const std::vector<std::size_t> index = series.at("index").get<std::vector<std::size_t>>();
  const std::vector<bool> flags = series.at("outlier").get<std::vector<bool>>();
  ASSERT_EQ(flags.size(), index.size());
  std::size_t shown = 0;
  for (std::size_t k = 0; k < index.size(); ++k) {
    EXPECT_EQ(flags[k], std::binary_search(flagged.begin(), flagged.end(), index[k])) << "series point " << k;
    shown += flags[k] ? 1 : 0;
  }
  EXPECT_GT(shown, 0u);
}

TEST(OutliersJson, CleanLogHasNone) {
  const json doc = result_document(with_outliers(0.0, 7), 720);
  EXPECT_EQ(doc.at("fit").at("outlier_count"), 0);
  EXPECT_TRUE(doc.at("fit").at("outliers").empty());
  for (const json& flag : doc.at("series").at("outlier")) EXPECT_FALSE(flag.get<bool>());
}

}  // namespace
}  // namespace swinglab::pipeline
