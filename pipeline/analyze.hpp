// The analysis of one log: its horizontal field (through the one attitude
// policy, pipeline/attitude.hpp), the analysis, and the result document; for a
// stored log also saving it. Shared by the job workers, the HTTP handlers and
// the CLI.
#pragma once

#include <cstddef>
#include <cstdint>
#include <expected>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "analysis/model_comparison.hpp"
#include "analysis/swing_analysis.hpp"
#include "analysis/vertical_hard_iron.hpp"
#include "core/sample_table.hpp"
#include "ingest/parse.hpp"
#include "pipeline/error.hpp"
#include "pipeline/parameters.hpp"
#include "pipeline/result_document.hpp"
#include "storage/store.hpp"

namespace swinglab::pipeline {

// The analysis input taken from a log's samples: (mx; my), t if present, and the
// reference column if the parameters name one the log has.
struct PipelineInput {
  Eigen::Matrix2Xd points;
  // Views of the t and reference columns of the samples given to
  // make_pipeline_input (or of vehicle_samples): valid while those live.
  std::span<const double> time_s;
  std::span<const double> reference_deg;
  // "sensor_xy", or "tilt_compensated" when mz and an attitude (pitch/roll
  // columns, else a static accelerometer) projected the field onto the horizontal.
  // "ellipsoid_tilt_compensated" when the sphere coverage allowed a 3-D
  // calibration (hard iron and full soft iron) before the levelling.
  std::string horizontal_source = "sensor_xy";
  // The chain that made the horizontal field: "2d" (the sensor's plane or a
  // projection of the raw field) or "3d" (ellipsoid calibration, then levelling).
  std::string chain = "2d";
  // Set when the log cannot give a horizontal field and why (e.g. a 3-D tumble
  // without attitude): run_pipeline returns it instead of fitting.
  std::optional<analysis::AnalysisError> refusal;
  std::size_t moving_samples = 0;  // accelerometer tilt: samples taken in motion
  // Accelerometer tilt on a 3-D calibrated field: RMS variation of the angle
  // between gravity and the field (analysis::dip_consistency), which a right tilt keeps fixed.
  std::optional<double> dip_spread_deg;
  // A level turn levelled with its attitude: the offset in mz estimated with
  // the ellipse and removed before it (analysis/vertical_hard_iron.hpp); none
  // when it was not significant or the 3-D chain ran (the ellipsoid has it).
  std::optional<analysis::VerticalOffset> vertical_hard_iron;
  std::string attitude_source;  // to_string of the AttitudeSource that ran (pipeline/attitude.hpp), or empty
  std::vector<std::string> warnings;  // from the axes and the tilt estimate, for the result
  // The samples turned into the vehicle's axes when the parameters name the
  // sensor's three axes (sensor_axes); null when the log is read as logged.
  std::shared_ptr<const SampleTable> vehicle_samples;
};

// The horizontal field the analysis reads (and views of the time and reference
// columns: `samples` must outlive the input), in the vehicle's axes when the
// parameters give the sensor's three (a log without mz is then refused through
// refusal). A three-axis log with an attitude (choose_attitude) is projected
// onto the horizontal first (seed paper eq. 2-3), so tilted swings are analysed
// in the level plane. Never fails: a missing reference is the analysis'
// decision (MissingReference in Column mode, uniform rotation in Auto); an
// unusable attitude leaves the sensor's x-y plane and says so in warnings.
PipelineInput make_pipeline_input(const SampleTable& samples, const AnalysisParameters& parameters);

// A log as the pipeline reads it, from the archive or from a file.
struct LoadedLog {
  SampleTable samples;
  std::string unit;
  std::optional<std::int64_t> log_id;        // set for a stored log
  std::optional<ingest::LogFormat> format;   // set for a parsed file
  std::vector<std::string> parse_warnings;   // from the parser, for the user
};

// A stored log's samples and unit. Fails with NotFound, Busy or Storage.
std::expected<LoadedLog, PipelineError> load_log(storage::Store& store, std::int64_t log_id);

// A log file's samples, parsed with the options. Fails with InvalidPayload,
// whose message names where the file is malformed and how to fix it.
std::expected<LoadedLog, PipelineError> load_log(std::string_view bytes, const ingest::ParseOptions& options);
// The same, read from the source as the parser moves on (ingest::parse_log).
std::expected<LoadedLog, PipelineError> load_log(ingest::ByteSource& source, const ingest::ParseOptions& options);

// The result context of an input: where its horizontal field came from, and
// (with the analysis' result) the comparison of heading models scored on the
// result's own samples and reference; absent, with the reason, for a refusal.
ResultContext result_context(const SampleTable& samples, const PipelineInput& input,
                             std::optional<std::int64_t> log_id, std::string unit,
                             const AnalysisParameters& parameters, const analysis::SwingAnalysis* result);

// The ellipsoid + tilt chain's heading per sample (3-D calibration of the raw
// field, then levelling with the attitude of choose_attitude), or why it is
// not available: what the model comparison scores as "ellipsoid+tilt".
analysis::EllipsoidTiltHeading ellipsoid_tilt_heading(const SampleTable& samples,
                                                     const analysis::AxisConvention& convention,
                                                     AttitudeSource source = AttitudeSource::Auto);

// Runs the analysis on a prepared input: analyze_swing with the parameters.
std::expected<analysis::SwingAnalysis, analysis::AnalysisError> run_pipeline(
    const PipelineInput& input, const AnalysisParameters& parameters);

// One log analysed: the input it ran on, the analysis or its refusal, the
// context, and the result document ("ok" or "refused") as text.
struct LogAnalysis {
  PipelineInput input;
  std::expected<analysis::SwingAnalysis, analysis::AnalysisError> result;
  ResultContext context;
  std::string document;
};

// The whole analysis of a loaded log under the parameters.
LogAnalysis analyze_log(const LoadedLog& log, const AnalysisParameters& parameters,
                        std::size_t series_points = kStoredSeriesPoints);

struct RunOutcome {
  storage::AnalysisRecord record;                   // the saved row (status ok or refused)
  std::optional<analysis::AnalysisError> refusal;   // set when the data was refused
};

// A log's result document, computed but not yet saved.
struct ComputedResult {
  storage::NewAnalysis analysis;                   // under kAnalysisVersion and the parameters' key
  std::optional<analysis::AnalysisError> refusal;  // set when the data was refused
};

// Loads the log's samples and analyses them with the current kAnalysisVersion;
// a refusal is a "refused" result document. Fails with NotFound, Busy or Storage.
std::expected<ComputedResult, PipelineError> compute_result(storage::Store& store, std::int64_t log_id,
                                                      const AnalysisParameters& parameters,
                                                      std::size_t series_points = kStoredSeriesPoints);

// compute_result, then saves the result under (log, version, parameters_key):
// saving again replaces the row, so re-running is idempotent. A refusal is saved
// as a "refused" result and returned in RunOutcome::refusal. For a log with a
// device_id the result is first compared with the device's reference swing
// among its earlier logs (a `calibration_changed` warning when it changed,
// pipeline/device_history.hpp), and after the save the warnings of the
// device's later logs are brought in line with it. Fails with NotFound, Busy
// or Storage.
std::expected<RunOutcome, PipelineError> run_analysis(storage::Store& store, std::int64_t log_id,
                                                 const AnalysisParameters& parameters,
                                                 std::size_t series_points = kStoredSeriesPoints);

}  // namespace swinglab::pipeline
