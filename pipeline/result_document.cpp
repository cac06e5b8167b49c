// JSON documents of analysis results and errors (see the header for
// the field list). Field names here are the API: change them only with the docs.
#include "pipeline/result_document.hpp"
#include "pipeline/version.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <utility>

#include <nlohmann/json.hpp>

namespace swinglab::pipeline {
namespace {

using nlohmann::json;

constexpr double kDegPerRad = 180.0 / std::numbers::pi;

json vec2(const Eigen::Vector2d& v) { return json::array({v.x(), v.y()}); }

json stats_json(const analysis::DeviationStats& stats) {
  return json{{"zero_offset_deg", stats.zero_offset_deg},   {"relative_max_deg", stats.relative_max_deg},
              {"relative_rms_deg", stats.relative_rms_deg}, {"absolute_max_deg", stats.absolute_max_deg},
              {"absolute_rms_deg", stats.absolute_rms_deg}, {"count", stats.count}};
}

json smith_json(const analysis::SmithCoefficients& smith) {
  return json{{"a", smith.a}, {"b", smith.b}, {"c", smith.c}, {"d", smith.d}, {"e", smith.e},
              {"residual_rms_deg", smith.residual_rms_deg}, {"count", smith.count}};
}

json card_json(const analysis::DeviationCard& card) {
  json rows = json::array();
  for (const analysis::DeviationCardRow& row : card) {
    rows.push_back(json{{"heading_deg", row.compass_heading_deg}, {"deviation_deg", row.deviation_deg}});
  }
  return rows;
}

json report_json(const analysis::DeviationReport& report) {
  json out = json::object();
  out["stats"] = stats_json(report.stats);
  out["coefficients"] = report.smith ? smith_json(*report.smith) : json(nullptr);
  out["card"] = report.card ? card_json(*report.card) : json(nullptr);
  out["after_smith"] = report.after_smith ? stats_json(*report.after_smith) : json(nullptr);
  return out;
}

json ellipse_json(const analysis::EllipseFit& fit) {
  const analysis::Ellipse& e = fit.ellipse;
  const analysis::EllipseUncertainty& s = fit.sigma;
  return json{{"cx", e.center.x()},
              {"cy", e.center.y()},
              {"rx", e.rx},
              {"ry", e.ry},
              {"phi", e.phi},
              {"phi_deg", e.phi * kDegPerRad},
              {"sigma",
               {{"cx", s.cx}, {"cy", s.cy}, {"rx", s.rx}, {"ry", s.ry}, {"phi", s.phi}, {"phi_deg", s.phi * kDegPerRad}}}};
}

json fit_json(const analysis::EllipseFit& fit) {
  return json{{"rms_residual", fit.rms_residual},
              {"rms_residual_pct", fit.rms_residual_pct},
              {"axis_ratio", fit.axis_ratio},
              {"phi_determined", fit.phi_determined},
              {"point_count", fit.point_count},
              {"conic", fit.conic},
              {"predicted_heading_error_deg", fit.predicted_heading_error_deg},
              {"outlier_count", fit.outliers.size()},
              {"outliers", fit.outliers}};
}

json coverage_json(const analysis::Coverage& coverage) {
  return json{{"sector_count", analysis::Coverage::kSectorCount},
              {"sector_width_deg", 360.0 / analysis::Coverage::kSectorCount},
              {"samples_per_sector", coverage.samples_per_sector},
              {"occupied_sectors", coverage.occupied_sectors},
              {"largest_gap_deg", coverage.largest_gap_deg},
              {"full_turn", coverage.full_turn}};
}

json compensation_json(const analysis::Compensation& compensation) {
  const Eigen::Matrix2d& m = compensation.matrix;
  return json{{"center", vec2(compensation.center)},
              {"matrix", json::array({json::array({m(0, 0), m(0, 1)}), json::array({m(1, 0), m(1, 1)})})},
              {"radius", compensation.radius}};
}

json reference_json(const analysis::ReferenceInfo& reference) {
  json out{{"source", analysis::to_string(reference.source)},
           {"baseline_zero_applied", reference.baseline_zero_applied},
           {"zero_deg", reference.zero_deg}};
  if (reference.uniform) {
    const analysis::UniformRotationEstimate& u = *reference.uniform;
    out["uniform"] = json{{"start_deg", u.start_deg},     {"rate_deg_per_s", u.rate_deg_per_s},
                          {"turns", u.turns},             {"clockwise", u.clockwise},
                          {"whole_turns", u.whole_turns}, {"residual_rms_deg", u.residual_rms_deg}};
  } else {
    out["uniform"] = nullptr;
  }
  return out;
}

// The series picked at indices; an empty series (absent channel) stays empty.
json pick(std::span<const double> values, const std::vector<std::size_t>& indices) {
  json out = json::array();
  if (values.empty()) return out;
  for (std::size_t i : indices) out.push_back(values[i]);
  return out;
}

json row_pick(Eigen::Ref<const Eigen::Matrix2Xd> points, Eigen::Index row, const std::vector<std::size_t>& indices) {
  json out = json::array();
  for (std::size_t i : indices) out.push_back(points(row, static_cast<Eigen::Index>(i)));
  return out;
}

// Per picked sample, whether the fit gave it zero weight (fit.outliers is ascending).
json outlier_flags(const std::vector<std::size_t>& outliers, const std::vector<std::size_t>& indices) {
  json out = json::array();
  for (std::size_t i : indices) out.push_back(std::binary_search(outliers.begin(), outliers.end(), i));
  return out;
}

void require_length(std::size_t actual, std::size_t expected, const char* what) {
  if (actual != 0 && actual != expected) {
    throw std::invalid_argument(std::string("analysis_result_text: ") + what + " has " + std::to_string(actual) +
                                " values for " + std::to_string(expected) + " samples");
  }
}

json header_json(std::string_view status, const ResultContext& context) {
  json out = json::object();
  out["status"] = status;
  out["analysis_version"] = analysis::kAnalysisVersion;
  out["software_version"] = software_version();
  out["parameters"] = json::parse(analysis_parameters_text(context.parameters));
  out["parameters_key"] = parameters_key(context.parameters);
  out["log_id"] = context.log_id ? json(*context.log_id) : json(nullptr);
  out["unit"] = context.unit;
  out["horizontal"] = json{{"source", context.horizontal_source},
                           {"attitude", context.attitude_source.empty() ? json(nullptr) : json(context.attitude_source)},
                           {"chain", context.chain},
                           {"warnings", context.input_warnings}};
  return out;
}

json model_comparison_json(const ResultContext& context) {
  if (!context.model_comparison) {
    return json{{"available", false}, {"reason", context.model_comparison_unavailable}};
  }
  const analysis::ModelComparison& comparison = *context.model_comparison;
  json scores = json::array();
  for (const analysis::ModelScore& score : comparison.scores) {
    scores.push_back(json{{"model", analysis::heading_model_name(score.model)},
                          {"available", score.available},
                          {"reason", score.reason},
                          {"zero_offset_deg", score.zero_offset_deg},
                          {"rms_deg", score.rms_deg},
                          {"max_abs_deg", score.max_abs_deg}});
  }
  return json{{"available", true},
              {"recommended", analysis::heading_model_name(comparison.recommended)},
              {"recommendation", comparison.recommendation},
              {"expected_rms_deg", comparison.expected_rms_deg},
              {"scores", std::move(scores)}};
}

json error_json(const analysis::AnalysisError& error) {
  return json{{"kind", analysis::to_string(error.kind)}, {"message", error.message}};
}

}  // namespace

std::vector<std::size_t> decimation_indices(std::size_t count, std::size_t max_points) {
  std::vector<std::size_t> out;
  if (count == 0 || max_points == 0) return out;
  if (count <= max_points) {
    out.resize(count);
    for (std::size_t i = 0; i < count; ++i) out[i] = i;
    return out;
  }
  if (max_points == 1) return {0};
  out.reserve(max_points);
  // Integer arithmetic: index k maps to round(k (count-1) / (max_points-1)), exact
  // at both ends and strictly increasing because count > max_points.
  const std::size_t span = count - 1;
  const std::size_t steps = max_points - 1;
  for (std::size_t k = 0; k < max_points; ++k) out.push_back((k * span + steps / 2) / steps);
  return out;
}

std::string analysis_result_text(const analysis::SwingAnalysis& result, Eigen::Ref<const Eigen::Matrix2Xd> points,
                                 std::span<const double> time_s, const ResultContext& context,
                                 std::size_t max_series_points) {
  const std::size_t n = static_cast<std::size_t>(points.cols());
  require_length(result.raw_heading_deg.size(), n, "raw_heading_deg");
  require_length(result.compensated_heading_deg.size(), n, "compensated_heading_deg");
  require_length(result.reference_heading_deg.size(), n, "reference_heading_deg");
  require_length(result.deviation_raw_deg.size(), n, "deviation_raw_deg");
  require_length(result.deviation_compensated_deg.size(), n, "deviation_compensated_deg");
  require_length(time_s.size(), n, "time_s");

  json out = header_json("ok", context);
  out["sample_count"] = n;
  out["ellipse"] = ellipse_json(result.fit);
  out["fit"] = fit_json(result.fit);
  out["coverage"] = coverage_json(result.fit.coverage);
  out["compensation"] = compensation_json(result.compensation);
  out["axes"] = axes_text(context.parameters);
  out["reference"] = reference_json(result.reference);
  json deviation = report_json(result.after);
  deviation["before"] = report_json(result.before);
  out["deviation"] = std::move(deviation);
  json warnings = json::array();
  for (const analysis::Warning& warning : result.warnings) {
    warnings.push_back(json{{"code", analysis::to_string(warning.code)}, {"message", warning.message}});
  }
  out["warnings"] = std::move(warnings);
  out["model_comparison"] = model_comparison_json(context);

  const std::vector<std::size_t> indices = decimation_indices(n, max_series_points);
  const Eigen::Matrix2Xd compensated = analysis::compensate(result.compensation, points);
  json series = json::object();
  series["max_points"] = max_series_points;
  series["sample_count"] = n;
  series["index"] = indices;
  series["t"] = time_s.empty() ? json(nullptr) : pick(time_s, indices);
  series["raw"] = json{{"x", row_pick(points, 0, indices)}, {"y", row_pick(points, 1, indices)}};
  series["compensated"] = json{{"x", row_pick(compensated, 0, indices)}, {"y", row_pick(compensated, 1, indices)}};
  series["raw_heading_deg"] = pick(result.raw_heading_deg, indices);
  series["compensated_heading_deg"] = pick(result.compensated_heading_deg, indices);
  series["reference_heading_deg"] = pick(result.reference_heading_deg, indices);
  series["deviation_raw_deg"] = pick(result.deviation_raw_deg, indices);
  series["deviation_compensated_deg"] = pick(result.deviation_compensated_deg, indices);
  series["outlier"] = outlier_flags(result.fit.outliers, indices);
  out["series"] = std::move(series);
  return out.dump();
}

std::string analysis_error_text(const analysis::AnalysisError& error) { return error_json(error).dump(); }

std::string refused_result_text(const analysis::AnalysisError& error, const ResultContext& context) {
  json out = header_json("refused", context);
  out["error"] = error_json(error);
  return out.dump();
}

std::expected<ResultStatus, std::string> read_result_status(std::string_view result_text) {
  const json doc = json::parse(result_text, nullptr, false);
  if (doc.is_discarded() || !doc.is_object()) return std::unexpected(std::string("stored result is not a JSON object"));
  const auto status = doc.find("status");
  if (status == doc.end() || !status->is_string()) {
    return std::unexpected(std::string("stored result has no \"status\""));
  }
  ResultStatus out;
  if (*status == "ok") return out;
  if (*status != "refused") return std::unexpected("stored result has unknown status " + status->dump());
  const auto error = doc.find("error");
  if (error == doc.end() || !error->is_object() || !error->contains("kind") || !error->contains("message") ||
      !error->at("kind").is_string() || !error->at("message").is_string()) {
    return std::unexpected(std::string("refused result has no {kind, message} error"));
  }
  out.refused = true;
  out.error_kind = error->at("kind").get<std::string>();
  out.error_message = error->at("message").get<std::string>();
  return out;
}

}  // namespace swinglab::pipeline
