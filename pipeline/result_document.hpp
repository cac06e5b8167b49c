// JSON form of analysis results and analysis errors: the one place that fixes
// their field names. Exposed as text because nlohmann_json is private to the
// pipeline library; the CLI and the HTTP handlers both call these.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <expected>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "analysis/compensation.hpp"
#include "analysis/model_comparison.hpp"
#include "analysis/reference.hpp"
#include "analysis/swing_analysis.hpp"
#include "analysis/vertical_hard_iron.hpp"
#include "core/sample_table.hpp"
#include "pipeline/parameters.hpp"

namespace swinglab::pipeline {

// Per-sample series in a stored result are decimated to this many points: every
// half degree of one turn, enough for any chart and ~40 kB per result instead of
// the full log (a 10,000-log archive stays well under a gigabyte).
inline constexpr std::size_t kStoredSeriesPoints = 720;

// Where a result came from, written beside the analysis.
struct ResultContext {
  std::optional<std::int64_t> log_id = {};
  std::string unit = {};  // the log's field unit; field values are in it
  AnalysisParameters parameters = {};
  // Where the horizontal (mx; my) came from: "sensor_xy" (a level log) or
  // "tilt_compensated" (projected with pitch/roll, paper eq. 2-3), and what the
  // projection noticed (e.g. samples in motion corrupting accelerometer tilt).
  std::string horizontal_source = "sensor_xy";
  std::string attitude_source = {};  // to_string of the AttitudeSource that ran, or empty
  std::string chain = "2d";          // "2d", or "3d" (ellipsoid calibration, then levelling)
  // The offset in mz a levelled level turn was corrected for (PipelineInput).
  std::optional<analysis::VerticalOffset> vertical_hard_iron = {};
  std::vector<std::string> input_warnings = {};
  // Heading error of each model (none, ellipse, ellipsoid+tilt, ellipse+A-E)
  // against the log's reference column, with the recommended one; absent when
  // the log has no reference column (the reason is then in the document).
  std::optional<analysis::ModelComparison> model_comparison = {};
  std::string model_comparison_unavailable = {};
};

// The indices of at most max_points samples out of count, evenly spread and always
// including the first and last sample (all of them when count <= max_points;
// max_points 0 gives none, 1 gives the first).
std::vector<std::size_t> decimation_indices(std::size_t count, std::size_t max_points);

// The result document, status "ok":
//  {"status":"ok", "analysis_version", "software_version", "parameters", "parameters_key", "log_id",
//   "unit" (absent, with a unit_unknown warning, when the log names none), "sample_count",
//   "horizontal": {source, attitude|null, chain, vertical_hard_iron|null, vertical_hard_iron_sigma|null, warnings[]},
//   "ellipse": {cx, cy, rx, ry, phi_rad, phi_deg, sigma {cx, cy, rx, ry, phi_rad, phi_deg}},
//   "fit": {rms_residual, rms_residual_pct, axis_ratio, phi_determined, point_count, conic[6],
//           predicted_heading_error_deg, outlier_count, outliers[] (every sample index, ascending)},
//   "coverage": {sector_count, sector_width_deg, samples_per_sector[], occupied_sectors,
//                largest_gap_deg, full_turn},
//   "compensation": {center [x, y], matrix [[..],[..]], radius},
//   "axes": "x,y",
//   "reference": {source, baseline_zero_applied, zero_deg, uniform {...}|null},
//   "deviation": {before {stats, coefficients|null, card[]|null, after_smith|null},   (raw heading)
//                 after {stats, coefficients|null, card[]|null, after_smith|null}},   (compensated heading)
//   "warnings": [{code, message}],
//   "model_comparison": {available, reason|recommended, recommendation,
//                        expected_rms_deg, scores [{model, available, reason,
//                        zero_offset_deg, rms_deg, max_abs_deg}]},
//   "series": {max_points, sample_count, index[], t[]|null,
//              raw {x[], y[]}, compensated {x[], y[]}, raw_heading_deg[],
//              compensated_heading_deg[], reference_heading_deg[],
//              deviation_raw_deg[], deviation_compensated_deg[],
//              outlier[] (bool: the fit gave that sample zero weight)}}
// Every angle names its unit (_deg, _rad); field
// values (centre, radii, residuals, points) in the input unit. points are the
// (mx; my) the analysis ran on, time_s its time column (may be empty). Throws
// std::invalid_argument (a bug) when points or time_s do not match the analysis.
std::string analysis_result_text(const analysis::SwingAnalysis& result,
                                 Eigen::Ref<const Eigen::Matrix2Xd> points,
                                 std::span<const double> time_s, const ResultContext& context,
                                 std::size_t max_series_points = kStoredSeriesPoints);

// The JSON Schemas of the documents above, as the text of one object keyed by
// schema name (AnalysisResult and every schema it refers to, AnalysisParameters
// among them, and AnalysisParametersRequest), for the
// components/schemas of the OpenAPI document. Written from the same field
// tables as the documents.
std::string result_schemas_text();

// What a result document is served and printed with beside its analysis: the
// version that produced it, when, and whether the running version is newer.
struct ResultStamp {
  std::string analysis_version;  // of the result
  std::string analysed_at;       // when it was computed and saved, as storage::format_timestamp writes it
  bool stale = false;            // analysis_version is not the running one
};

// The stamp of a result computed now by the running analysis version.
ResultStamp fresh_stamp(std::chrono::system_clock::time_point analysed_at);

// A result document as GET .../analysis serves it and `swinglab analyze
// --json` prints it: the document with the stamp's fields (analysis_version,
// analysed_at, stale, current_analysis_version), and its per-sample series
// only when `series`. A message when the document is not a JSON object.
std::expected<std::string, std::string> stamped_result_text(std::string_view document, const ResultStamp& stamp,
                                                            bool series);

// The JSON Schema of the stamp's fields ("ResultStamp", written from the same
// table), for the served document's schema.
std::string result_stamp_schema_text();

// {"kind": "too_few_points", "message": "..."}.
std::string analysis_error_text(const analysis::AnalysisError& error);

// The stored form of a refused analysis (bad data, not retried):
// {"status":"refused", "analysis_version", "software_version", "parameters", "parameters_key",
//  "log_id", "unit" (absent when unknown), "horizontal", "error": {kind, message}}.
// The field tables of both (result_document.cpp) also give result_schemas_text().
std::string refused_result_text(const analysis::AnalysisError& error, const ResultContext& context);

// What a handler needs to choose the status code of a stored result.
struct ResultStatus {
  bool refused = false;
  std::string error_kind;     // for refused results
  std::string error_message;  // for refused results
};

// Reads the status of a stored result document; a message when the text is not
// one of the documents above (a corrupt row).
std::expected<ResultStatus, std::string> read_result_status(std::string_view result_text);

}  // namespace swinglab::pipeline
