// Tests of the analysis JSON documents: parameters and their canonical key,
// series decimation, result and refusal documents, against simulated truth.
#include "pipeline/result_document.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>
#include <numbers>

#include "pipeline/analyze.hpp"
#include "simulation/presets.hpp"
#include "simulation/simulator.hpp"

namespace swinglab::pipeline {
namespace {

using nlohmann::json;

// The fit must recover a preset's centre within 0.2% of the radius (issue 2's
// acceptance figure for 0.5% noise); the JSON must carry exactly those numbers.
constexpr double kCentreTolerance = 0.002;

simulation::SimulatedLog simulated(std::string_view preset, std::size_t samples, std::uint64_t seed) {
  std::expected<simulation::SwingSpec, simulation::SimulationError> spec = simulation::preset(preset);
  EXPECT_TRUE(spec.has_value());
  spec->sample_count = samples;
  std::expected<simulation::SimulatedLog, simulation::SimulationError> log = simulation::simulate(*spec, seed);
  EXPECT_TRUE(log.has_value());
  return std::move(*log);
}

TEST(AnalysisParameters, EmptyTextGivesDefaults) {
  ASSERT_TRUE(parse_analysis_parameters("").has_value());
  EXPECT_EQ(*parse_analysis_parameters(""), AnalysisParameters{});
  EXPECT_EQ(*parse_analysis_parameters(" {} "), AnalysisParameters{});
}

TEST(AnalysisParameters, RoundTripsEveryField) {
  AnalysisParameters parameters;
  parameters.reference_mode = analysis::ReferenceMode::UniformRotation;
  parameters.reference_column = Channel::roll;
  parameters.convention = *analysis::parse_axis_convention("y,-x");
  parameters.rate_mode = analysis::RateMode::WholeTurns;
  parameters.baseline_zero_deg = -12.375;
  std::expected<AnalysisParameters, ParametersError> parsed =
      parse_analysis_parameters(analysis_parameters_text(parameters));
  ASSERT_TRUE(parsed.has_value()) << parsed.error().message;
  EXPECT_EQ(*parsed, parameters);
}

TEST(AnalysisParameters, KeyIgnoresFieldOrderAndDefaults) {
  std::expected<AnalysisParameters, ParametersError> a =
      parse_analysis_parameters(R"({"axes":"x,y","reference_mode":"column"})");
  std::expected<AnalysisParameters, ParametersError> b =
      parse_analysis_parameters(R"({"reference_mode":"column","reference_column":"heading_ref","axes":"x,y"})");
  ASSERT_TRUE(a && b);
  EXPECT_EQ(parameters_key(*a), parameters_key(*b));
  EXPECT_NE(parameters_key(*a), parameters_key(AnalysisParameters{}));
  EXPECT_EQ(parameters_key(AnalysisParameters{}),
            R"({"attitude":"auto","axes":"x,y","baseline_zero_deg":null,"rate_mode":"auto","reference_column":"heading_ref",)"
            R"("reference_mode":"auto"})");
}

TEST(AnalysisParameters, RefusesMalformedAndUnknownFields) {
  EXPECT_EQ(parse_analysis_parameters("{").error().kind, ParametersError::Kind::Malformed);
  EXPECT_EQ(parse_analysis_parameters("[1]").error().kind, ParametersError::Kind::Malformed);
  std::expected<AnalysisParameters, ParametersError> typo = parse_analysis_parameters(R"({"refrence_mode":"auto"})");
  ASSERT_FALSE(typo);
  EXPECT_EQ(typo.error().kind, ParametersError::Kind::InvalidField);
  EXPECT_NE(typo.error().message.find("refrence_mode"), std::string::npos);
  EXPECT_FALSE(parse_analysis_parameters(R"({"reference_mode":"sideways"})"));
  EXPECT_FALSE(parse_analysis_parameters(R"({"reference_column":"nope"})"));
  EXPECT_FALSE(parse_analysis_parameters(R"({"axes":"x,x"})"));
  EXPECT_FALSE(parse_analysis_parameters(R"({"rate_mode":3})"));
  EXPECT_FALSE(parse_analysis_parameters(R"({"baseline_zero_deg":"10"})"));
}

TEST(DecimationIndices, KeepsEndsAndSpreadsEvenly) {
  const std::vector<std::size_t> all = decimation_indices(5, 10);
  EXPECT_EQ(all, (std::vector<std::size_t>{0, 1, 2, 3, 4}));
  const std::vector<std::size_t> picked = decimation_indices(3600, 720);
  ASSERT_EQ(picked.size(), 720U);
  EXPECT_EQ(picked.front(), 0U);
  EXPECT_EQ(picked.back(), 3599U);
  for (std::size_t k = 1; k < picked.size(); ++k) {
    EXPECT_GT(picked[k], picked[k - 1]);
    // 3599 / 719 = 5.006: every gap is 5 or 6 samples.
    EXPECT_LE(picked[k] - picked[k - 1], 6U);
  }
  EXPECT_TRUE(decimation_indices(10, 0).empty());
  EXPECT_EQ(decimation_indices(10, 1), (std::vector<std::size_t>{0}));
  EXPECT_EQ(decimation_indices(10, 2), (std::vector<std::size_t>{0, 9}));
}

// A log that names no unit: the document leaves unit out and says so.
TEST(AnalysisResultJson, UnknownUnitIsAbsentWithAWarning) {
  const simulation::SimulatedLog log = simulated("soft2", 720, 9);
  const PipelineInput input = make_pipeline_input(log.table, {});
  std::expected<analysis::SwingAnalysis, analysis::AnalysisError> result = run_pipeline(input, {});
  ASSERT_TRUE(result.has_value()) << result.error().message;
  const json doc = json::parse(analysis_result_text(*result, input.points, input.time_s, ResultContext{7, "", {}}, 90));
  EXPECT_FALSE(doc.contains("unit"));
  bool warned = false;
  for (const json& warning : doc.at("warnings")) warned = warned || warning.at("code") == "unit_unknown";
  EXPECT_TRUE(warned) << doc.at("warnings").dump();
  EXPECT_EQ(doc.at("analysis_version"), "2");
  EXPECT_FALSE(doc.at("software_version").get<std::string>().empty());
}

TEST(AnalysisResultJson, CarriesTheFittedEllipseAndDecimatedSeries) {
  const simulation::SimulatedLog log = simulated("soft2", 3600, 7);
  const PipelineInput input = make_pipeline_input(log.table, {});
  std::expected<analysis::SwingAnalysis, analysis::AnalysisError> result = run_pipeline(input, {});
  ASSERT_TRUE(result.has_value()) << result.error().message;
  const ResultContext context{42, "counts", {}};
  const json doc = json::parse(analysis_result_text(*result, input.points, input.time_s, context, 360));

  EXPECT_EQ(doc.at("status"), "ok");
  EXPECT_EQ(doc.at("analysis_version"), std::string(analysis::kAnalysisVersion));
  EXPECT_EQ(doc.at("log_id"), 42);
  EXPECT_EQ(doc.at("unit"), "counts");
  EXPECT_EQ(doc.at("parameters_key"), parameters_key({}));
  EXPECT_EQ(doc.at("sample_count"), 3600);

  const analysis::Ellipse& truth = log.truth.horizontal_ellipse;
  const json& ellipse = doc.at("ellipse");
  EXPECT_NEAR(ellipse.at("cx").get<double>(), truth.center.x(), kCentreTolerance * log.truth.radius);
  EXPECT_NEAR(ellipse.at("cy").get<double>(), truth.center.y(), kCentreTolerance * log.truth.radius);
  EXPECT_NEAR(ellipse.at("rx").get<double>(), truth.rx, kCentreTolerance * log.truth.radius);
  EXPECT_NEAR(ellipse.at("ry").get<double>(), truth.ry, kCentreTolerance * log.truth.radius);
  EXPECT_DOUBLE_EQ(ellipse.at("phi_rad").get<double>(), result->fit.ellipse.phi);
  EXPECT_FALSE(ellipse.contains("phi"));
  EXPECT_DOUBLE_EQ(ellipse.at("sigma").at("phi_rad").get<double>(), result->fit.sigma.phi);
  EXPECT_DOUBLE_EQ(ellipse.at("phi_deg").get<double>(), result->fit.ellipse.phi * 180.0 / std::numbers::pi);
  EXPECT_DOUBLE_EQ(ellipse.at("sigma").at("cx").get<double>(), result->fit.sigma.cx);
  EXPECT_EQ(doc.at("fit").at("point_count"), 3600);
  EXPECT_EQ(doc.at("fit").at("conic").size(), 6U);
  EXPECT_EQ(doc.at("coverage").at("samples_per_sector").size(), 36U);
  EXPECT_EQ(doc.at("coverage").at("full_turn"), result->fit.coverage.full_turn);
  EXPECT_EQ(doc.at("reference").at("source"), "column");
  EXPECT_EQ(doc.at("axes"), "x,y");

  const json& deviation = doc.at("deviation");
  EXPECT_DOUBLE_EQ(deviation.at("after").at("stats").at("relative_rms_deg").get<double>(), result->after.stats.relative_rms_deg);
  EXPECT_FALSE(deviation.contains("stats"));
  EXPECT_DOUBLE_EQ(deviation.at("before").at("stats").at("relative_rms_deg").get<double>(),
                   result->before.stats.relative_rms_deg);
  ASSERT_TRUE(result->after.smith.has_value());
  EXPECT_DOUBLE_EQ(deviation.at("after").at("coefficients").at("b").get<double>(), result->after.smith->b);
  ASSERT_EQ(deviation.at("after").at("card").size(), analysis::kDeviationCardRows);
  EXPECT_DOUBLE_EQ(deviation.at("after").at("card")[1].at("heading_deg").get<double>(), 15.0);

  const json& series = doc.at("series");
  ASSERT_EQ(series.at("index").size(), 360U);
  EXPECT_EQ(series.at("index").back(), 3599);
  // To the precision of the data (AnalysisSeriesPrecision below): a millionth
  // of the radius, 1 ns, 1e-4 deg.
  const double field_quantum = 1e-6 * log.truth.radius;
  EXPECT_NEAR(series.at("raw").at("x")[0].get<double>(), input.points(0, 0), field_quantum);
  EXPECT_NEAR(series.at("raw").at("y").back().get<double>(), input.points(1, 3599), field_quantum);
  EXPECT_NEAR(series.at("t").back().get<double>(), input.time_s.back(), 1e-9);
  EXPECT_NEAR(series.at("compensated_heading_deg").back().get<double>(), result->compensated_heading_deg.back(),
              0.5e-4);
  // Compensated points lie on the circle of the compensation's radius (noise aside).
  const double radius = doc.at("compensation").at("radius").get<double>();
  for (std::size_t k = 0; k < 360; k += 45) {
    const double x = series.at("compensated").at("x")[k].get<double>();
    const double y = series.at("compensated").at("y")[k].get<double>();
    EXPECT_NEAR(std::hypot(x, y), radius, 0.03 * radius);
  }
  for (const char* name : {"raw_heading_deg", "reference_heading_deg", "deviation_raw_deg",
                           "deviation_compensated_deg"}) {
    EXPECT_EQ(series.at(name).size(), 360U) << name;
  }
  const std::expected<ResultStatus, std::string> status =
      read_result_status(analysis_result_text(*result, input.points, input.time_s, context));
  ASSERT_TRUE(status.has_value());
  EXPECT_FALSE(status->refused);
}

// The decimals of a number as JSON writes it ("123.4567" -> 4).
int decimals_of(const json& value) {
  const std::string text = value.dump();
  const std::size_t point = text.find('.');
  EXPECT_EQ(text.find_first_of("eE"), std::string::npos) << text;
  return point == std::string::npos ? 0 : static_cast<int>(text.size() - point - 1);
}

TEST(AnalysisSeriesPrecision, ValuesCarryTheDigitsOfTheDataAndNoMore) {
  const simulation::SimulatedLog log = simulated("combined", 3600, 11);
  const PipelineInput input = make_pipeline_input(log.table, {});
  std::expected<analysis::SwingAnalysis, analysis::AnalysisError> result = run_pipeline(input, {});
  ASSERT_TRUE(result.has_value()) << result.error().message;
  // Values that round onto the open end of their range wrap into it.
  result->raw_heading_deg.front() = 359.99996;
  result->deviation_raw_deg.front() = -179.99996;
  const std::string text = analysis_result_text(*result, input.points, input.time_s, ResultContext{1, "uT", {}}, 360);
  const json series = json::parse(text).at("series");
  EXPECT_EQ(series.at("raw_heading_deg")[0], 0.0);
  EXPECT_EQ(series.at("deviation_raw_deg")[0], 180.0);

  const std::vector<std::size_t> picked = series.at("index").get<std::vector<std::size_t>>();
  for (std::size_t k = 1; k < picked.size(); ++k) {
    const std::size_t i = picked[k];
    const json& heading = series.at("compensated_heading_deg")[k];
    EXPECT_LE(decimals_of(heading), 4) << heading;
    EXPECT_NEAR(heading.get<double>(), result->compensated_heading_deg[i], 0.5e-4);
    const json& deviation = series.at("deviation_raw_deg")[k];
    EXPECT_LE(decimals_of(deviation), 4) << deviation;
    EXPECT_NEAR(deviation.get<double>(), result->deviation_raw_deg[i], 0.5e-4);
  }
  // The field series spread about the radius of the turn: their decimals are those of a millionth of it.
  const double radius = log.truth.radius;
  const int field_decimals = static_cast<int>(std::ceil(-std::log10(radius * 1e-6)));
  for (const char* plane : {"raw", "compensated"}) {
    for (const char* axis : {"x", "y"}) {
      const json& values = series.at(plane).at(axis);
      int most = 0;
      for (const json& v : values) most = std::max(most, decimals_of(v));
      EXPECT_EQ(most, field_decimals) << plane << "." << axis;
    }
  }
  for (std::size_t k = 0; k < picked.size(); k += 37) {
    EXPECT_NEAR(series.at("raw").at("x")[k].get<double>(), input.points(0, static_cast<Eigen::Index>(picked[k])),
                0.5 * std::pow(10.0, -field_decimals));
  }
  // The heading error the series shows is the analysis's, to the rounding.
  double squares = 0.0;
  for (std::size_t k = 0; k < picked.size(); ++k) {
    const double d = series.at("deviation_compensated_deg")[k].get<double>() - result->deviation_compensated_deg[picked[k]];
    squares += d * d;
  }
  EXPECT_LT(std::sqrt(squares / static_cast<double>(picked.size())), 0.5e-4);
}

TEST(AnalysisResultJson, RefusalCarriesKindAndMessage) {
  // Three points cannot determine five ellipse parameters.
  SampleTable table;
  table[Channel::mx] = {1.0, 0.0, -1.0};
  table[Channel::my] = {0.0, 1.0, 0.0};
  const PipelineInput input = make_pipeline_input(table, {});
  std::expected<analysis::SwingAnalysis, analysis::AnalysisError> result = run_pipeline(input, {});
  ASSERT_FALSE(result.has_value());
  EXPECT_EQ(result.error().kind, analysis::AnalysisErrorKind::TooFewPoints);

  const json error = json::parse(analysis_error_text(result.error()));
  EXPECT_EQ(error.at("kind"), "too_few_points");
  EXPECT_EQ(error.at("message"), result.error().message);

  const std::string stored = refused_result_text(result.error(), ResultContext{7, "uT", {}});
  const json doc = json::parse(stored);
  EXPECT_EQ(doc.at("status"), "refused");
  EXPECT_EQ(doc.at("log_id"), 7);
  std::expected<ResultStatus, std::string> status = read_result_status(stored);
  ASSERT_TRUE(status.has_value());
  EXPECT_TRUE(status->refused);
  EXPECT_EQ(status->error_kind, "too_few_points");
  EXPECT_EQ(status->error_message, result.error().message);
}

TEST(AnalysisResultJson, ReadStatusRejectsForeignDocuments) {
  EXPECT_FALSE(read_result_status("not json"));
  EXPECT_FALSE(read_result_status(R"({"ellipse":{}})"));
  EXPECT_FALSE(read_result_status(R"({"status":"maybe"})"));
  EXPECT_FALSE(read_result_status(R"({"status":"refused"})"));
}

}  // namespace
}  // namespace swinglab::pipeline
