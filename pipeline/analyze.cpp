// Analysis of one log: its horizontal field, the analysis, the result document;
// for a stored log, saving it under (log, version, parameters).
#include "pipeline/analyze.hpp"

#include <algorithm>
#include <utility>

#include "analysis/ellipsoid_fit.hpp"
#include "analysis/tilt.hpp"
#include "pipeline/attitude.hpp"

namespace swinglab::pipeline {
namespace {

// The (mx; my; mz) columns as a 3xN matrix; the log has mz.
Eigen::Matrix3Xd field_3d(const SampleTable& samples) {
  const std::size_t n = samples.size();
  Eigen::Matrix3Xd field(3, static_cast<Eigen::Index>(n));
  for (std::size_t i = 0; i < n; ++i) {
    field.col(static_cast<Eigen::Index>(i)) << samples[Channel::mx][i], samples[Channel::my][i],
        samples[Channel::mz][i];
  }
  return field;
}

// Replaces the sensor's (mx; my) by the horizontal components when the log has
// mz and an attitude (the one policy, choose_attitude).
void project_tilted_field(const SampleTable& samples, PipelineInput& input) {
  if (!samples.has(Channel::mz)) return;
  AttitudeChoice choice = choose_attitude(samples);
  input.warnings = std::move(choice.warnings);
  if (!choice.attitude) return;
  const Eigen::Matrix3Xd field = field_3d(samples);
  std::expected<Eigen::Matrix2Xd, analysis::TiltError> horizontal =
      analysis::horizontal_components(field, choice.attitude->pitch_deg, choice.attitude->roll_deg);
  if (!horizontal) {
    input.warnings.push_back("tilt compensation not applied: " + horizontal.error().message);
    return;
  }
  input.points = std::move(*horizontal);
  input.horizontal_source = "tilt_compensated";
  input.attitude_source = choice.attitude->source;
}

}  // namespace

PipelineInput make_pipeline_input(const SampleTable& samples, const AnalysisParameters& parameters) {
  PipelineInput input;
  const std::vector<double>& mx = samples[Channel::mx];
  const std::vector<double>& my = samples[Channel::my];
  const std::size_t n = std::min(mx.size(), my.size());
  input.points.resize(2, static_cast<Eigen::Index>(n));
  for (std::size_t i = 0; i < n; ++i) {
    input.points(0, static_cast<Eigen::Index>(i)) = mx[i];
    input.points(1, static_cast<Eigen::Index>(i)) = my[i];
  }
  input.time_s = samples[Channel::t];
  if (parameters.reference_mode != analysis::ReferenceMode::UniformRotation) {
    input.reference_deg = samples[parameters.reference_column];
  }
  project_tilted_field(samples, input);
  return input;
}

analysis::EllipsoidTiltHeading ellipsoid_tilt_heading(const SampleTable& samples,
                                                     const analysis::AxisConvention& convention) {
  if (!samples.has(Channel::mz)) return {{}, "the log has no mz column"};
  const AttitudeChoice choice = choose_attitude(samples);
  if (!choice.attitude) return {{}, "the log has no usable attitude (pitch/roll or accelerometer)"};
  const Eigen::Matrix3Xd field = field_3d(samples);
  std::expected<analysis::EllipsoidFit, analysis::EllipsoidError> fit = analysis::fit_ellipsoid(field);
  if (!fit) return {{}, "ellipsoid fit refused: " + fit.error().message};
  std::expected<Eigen::Matrix2Xd, analysis::TiltError> level = analysis::horizontal_components(
      analysis::apply_calibration(fit->calibration(), field), choice.attitude->pitch_deg, choice.attitude->roll_deg);
  if (!level) return {{}, level.error().message};
  return {analysis::headings_deg(*level, convention), {}};
}

ResultContext result_context(const SampleTable& samples, const PipelineInput& input,
                             std::optional<std::int64_t> log_id, std::string unit,
                             const AnalysisParameters& parameters, const analysis::SwingAnalysis* result) {
  ResultContext context;
  context.log_id = log_id;
  context.unit = std::move(unit);
  context.parameters = parameters;
  context.horizontal_source = input.horizontal_source;
  context.attitude_source = input.attitude_source;
  context.input_warnings = input.warnings;
  if (!result) {
    context.model_comparison_unavailable = "the analysis refused the log";
    return context;
  }
  // A uniform-rotation reference is fitted to the compensated heading itself:
  // scoring the models against it would favour the ellipse by construction.
  if (result->reference.source != analysis::ReferenceSource::Column) {
    context.model_comparison_unavailable = "the log has no heading_ref column to score the models against";
    return context;
  }
  std::expected<analysis::ModelComparison, analysis::ComparisonError> models =
      analysis::compare_models(*result, ellipsoid_tilt_heading(samples, result->convention));
  if (models) {
    context.model_comparison = std::move(*models);
  } else {
    context.model_comparison_unavailable = models.error().message;
  }
  return context;
}

std::expected<analysis::SwingAnalysis, analysis::AnalysisError> run_pipeline(const PipelineInput& input,
                                                                             const AnalysisParameters& parameters) {
  analysis::SwingOptions options;
  options.time_s = input.time_s;
  options.reference_deg = input.reference_deg;
  options.reference_mode = parameters.reference_mode;
  options.rate_mode = parameters.rate_mode;
  options.convention = parameters.convention;
  options.baseline_zero_deg = parameters.baseline_zero_deg;
  return analysis::analyze_swing(input.points, options);
}

std::expected<LoadedLog, PipelineError> load_log(storage::Store& store, std::int64_t log_id) {
  storage::Result<storage::LogRecord> log = store.get_log(log_id);
  if (!log) return std::unexpected(from_storage(log.error()));
  storage::Result<SampleTable> samples = store.load_samples(log_id);
  if (!samples) return std::unexpected(from_storage(samples.error()));
  LoadedLog loaded;
  loaded.samples = std::move(*samples);
  loaded.unit = log->metadata.unit;
  loaded.log_id = log_id;
  return loaded;
}

std::expected<LoadedLog, PipelineError> load_log(std::string_view bytes, const ingest::ParseOptions& options) {
  std::expected<ingest::ParsedLog, ingest::ParseError> parsed = ingest::parse_log(bytes, options);
  if (!parsed) return std::unexpected(PipelineError{PipelineError::Kind::InvalidPayload, parsed.error().message});
  LoadedLog loaded;
  loaded.samples = std::move(parsed->samples);
  loaded.unit = std::move(parsed->unit);
  loaded.format = parsed->format;
  for (const ingest::ParseWarning& warning : parsed->warnings) loaded.parse_warnings.push_back(warning.message);
  return loaded;
}

LogAnalysis analyze_log(const LoadedLog& log, const AnalysisParameters& parameters, std::size_t series_points) {
  PipelineInput input = make_pipeline_input(log.samples, parameters);
  std::expected<analysis::SwingAnalysis, analysis::AnalysisError> result = run_pipeline(input, parameters);
  ResultContext context =
      result_context(log.samples, input, log.log_id, log.unit, parameters, result ? &*result : nullptr);
  std::string document = result ? analysis_result_text(*result, input.points, input.time_s, context, series_points)
                                : refused_result_text(result.error(), context);
  return LogAnalysis{std::move(input), std::move(result), std::move(context), std::move(document)};
}

std::expected<ComputedResult, PipelineError> compute_result(storage::Store& store, std::int64_t log_id,
                                                           const AnalysisParameters& parameters,
                                                           std::size_t series_points) {
  std::expected<LoadedLog, PipelineError> log = load_log(store, log_id);
  if (!log) return std::unexpected(log.error());
  LogAnalysis analysed = analyze_log(*log, parameters, series_points);
  ComputedResult computed;
  computed.analysis.analysis_version = std::string(analysis::kAnalysisVersion);
  computed.analysis.parameters_key = parameters_key(parameters);
  computed.analysis.result = std::move(analysed.document);
  if (!analysed.result) computed.refusal = analysed.result.error();
  return computed;
}

std::expected<RunOutcome, PipelineError> run_analysis(storage::Store& store, std::int64_t log_id,
                                                 const AnalysisParameters& parameters, std::size_t series_points) {
  std::expected<ComputedResult, PipelineError> computed = compute_result(store, log_id, parameters, series_points);
  if (!computed) return std::unexpected(computed.error());
  const storage::NewAnalysis& analysis = computed->analysis;
  storage::Result<storage::AnalysisRecord> saved =
      store.save_analysis(log_id, analysis.analysis_version, analysis.parameters_key, analysis.result);
  if (!saved) return std::unexpected(from_storage(saved.error()));
  return RunOutcome{std::move(*saved), computed->refusal};
}

}  // namespace swinglab::pipeline
