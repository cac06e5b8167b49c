// Analysis of one log: its horizontal field, the analysis, the result document;
// for a stored log, saving it under (log, version, parameters).
#include "pipeline/analyze.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

#include "analysis/ellipsoid_fit.hpp"
#include "analysis/tilt.hpp"
#include "pipeline/attitude.hpp"
#include "pipeline/device_history.hpp"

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

// Share of accelerometer samples in motion above which a refused fit is put
// down to the acceleration: a hand-held swing with most samples off 1 g levels
// the field with tilts wrong by up to atan(0.1 g / 1 g) = 5.7 deg and more.
constexpr double kMovingShareLimit = 0.3;

// A field whose RMS spread about its mean is below this share of its size did
// not turn: one turn spreads the horizontal field by about its radius (a share
// near 1), sensor noise by well under 1 %.
constexpr double kStaticSpreadShare = 0.05;

// Replaces the sensor's (mx; my) by the horizontal components when the log has
// mz and an attitude (the one policy, choose_attitude). When the field covers
// the sphere well enough for the ellipsoid fit, the hard and full soft iron are
// removed in 3-D first, so tumbling logs are levelled on a calibrated field.
void project_tilted_field(const SampleTable& samples, AttitudeSource source, PipelineInput& input) {
  if (!samples.has(Channel::mz)) return;
  AttitudeChoice choice = choose_attitude(samples, source);
  input.warnings = std::move(choice.warnings);
  Eigen::Matrix3Xd field = field_3d(samples);
  std::expected<analysis::EllipsoidFit, analysis::EllipsoidError> sphere = analysis::fit_ellipsoid(field);
  if (!choice.attitude) {
    if (sphere) {
      input.refusal = analysis::AnalysisError{
          analysis::AnalysisErrorKind::ThreeDimensional,
          "three-dimensional: the field covers the sphere (" + std::to_string(sphere->coverage.occupied_cells) +
              " directions) but the log has no attitude to level it; use the ellipsoid chain "
              "(swinglab calibration) or log pitch/roll or an accelerometer"};
    }
    return;
  }
  input.moving_samples = choice.attitude->moving_samples;
  if (sphere) field = analysis::apply_calibration(sphere->calibration(), field);
  std::expected<Eigen::Matrix2Xd, analysis::TiltError> horizontal =
      analysis::horizontal_components(field, choice.attitude->pitch_deg, choice.attitude->roll_deg);
  if (!horizontal) {
    input.warnings.push_back("tilt compensation not applied: " + horizontal.error().message);
    return;
  }
  input.points = std::move(*horizontal);
  input.horizontal_source = sphere ? "ellipsoid_tilt_compensated" : "tilt_compensated";
  input.chain = sphere ? "3d" : "2d";
  input.attitude_source = choice.attitude->source;
}

// RMS spread of the points about their mean, as a share of the mean's size
// (or of the spread itself when the mean is smaller).
double spread_share(Eigen::Ref<const Eigen::MatrixXd> points) {
  if (points.cols() == 0) return 0.0;
  const Eigen::VectorXd mean = points.rowwise().mean();
  const double spread = std::sqrt((points.colwise() - mean).squaredNorm() / static_cast<double>(points.cols()));
  const double size = std::max(mean.norm(), spread);
  return size > 0.0 ? spread / size : 0.0;
}

// The real cause of a refused fit, when the log shows one: a static sensor, or
// accelerometer tilt taken in motion. Otherwise the fit's own reason stands.
analysis::AnalysisError diagnose(const SampleTable& samples, const PipelineInput& input,
                                 analysis::AnalysisError error) {
  if (error.kind != analysis::AnalysisErrorKind::DegenerateSpread &&
      error.kind != analysis::AnalysisErrorKind::NotAnEllipse) {
    return error;
  }
  const double share = samples.has(Channel::mz) ? spread_share(field_3d(samples)) : spread_share(input.points);
  if (share < kStaticSpreadShare) {
    return {analysis::AnalysisErrorKind::StaticSensor,
            "static sensor: the field changes by " + std::to_string(100.0 * share) +
                " % of its size over the log; turn the sensor through a full circle (" + error.message + ")"};
  }
  const std::size_t n = samples.size();
  if (input.attitude_source == "accelerometer" && n > 0 &&
      static_cast<double>(input.moving_samples) > kMovingShareLimit * static_cast<double>(n)) {
    return {analysis::AnalysisErrorKind::TiltCorruptedByAcceleration,
            "tilt corrupted by acceleration: " + std::to_string(input.moving_samples) + " of " + std::to_string(n) +
                " samples were taken in motion (|a| off 1 g), so the accelerometer tilt scatters the levelled field; "
                "log pitch/roll from an attitude filter or swing more slowly (" + error.message + ")"};
  }
  return error;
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
  project_tilted_field(samples, parameters.attitude, input);
  return input;
}

analysis::EllipsoidTiltHeading ellipsoid_tilt_heading(const SampleTable& samples,
                                                     const analysis::AxisConvention& convention,
                                                     AttitudeSource source) {
  if (!samples.has(Channel::mz)) return {{}, "the log has no mz column"};
  const AttitudeChoice choice = choose_attitude(samples, source);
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
  context.chain = input.chain;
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
      analysis::compare_models(*result, ellipsoid_tilt_heading(samples, result->convention, parameters.attitude));
  if (models) {
    context.model_comparison = std::move(*models);
  } else {
    context.model_comparison_unavailable = models.error().message;
  }
  return context;
}

std::expected<analysis::SwingAnalysis, analysis::AnalysisError> run_pipeline(const PipelineInput& input,
                                                                             const AnalysisParameters& parameters) {
  if (input.refusal) return std::unexpected(*input.refusal);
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
  if (!result) result = std::unexpected(diagnose(log.samples, input, std::move(result.error())));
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
  storage::Result<storage::LogRecord> log = store.get_log(log_id);
  if (!log) return std::unexpected(from_storage(log.error()));
  // Against the device's reference swing among its earlier logs (pipeline/device_history.hpp).
  std::optional<ChangeDetector> detector;
  if (!log->metadata.device_id.empty()) {
    std::expected<ChangeDetector, PipelineError> opened = ChangeDetector::open(store, log->metadata.device_id);
    if (!opened) return std::unexpected(opened.error());
    detector.emplace(std::move(*opened));
    if (std::expected<void, PipelineError> warned = detector->annotate(log_id, computed->analysis.result); !warned) {
      return std::unexpected(warned.error());
    }
  }
  const storage::NewAnalysis& analysis = computed->analysis;
  storage::Result<storage::AnalysisRecord> saved =
      store.save_analysis(log_id, analysis.analysis_version, analysis.parameters_key, analysis.result);
  if (!saved) return std::unexpected(from_storage(saved.error()));
  RunOutcome outcome{std::move(*saved), computed->refusal};
  if (!detector) return outcome;
  // The device's later swings follow this result; this one is judged again in
  // case an earlier swing of the device was saved while it was computed.
  if (std::expected<void, PipelineError> noted = detector->saved(log_id, outcome.record); !noted) {
    return std::unexpected(noted.error());
  }
  std::expected<std::vector<storage::AnalysisRecord>, PipelineError> refreshed = detector->refresh(log_id);
  if (!refreshed) return std::unexpected(refreshed.error());
  for (storage::AnalysisRecord& record : *refreshed) {
    if (record.id == outcome.record.id) outcome.record = std::move(record);
  }
  return outcome;
}

}  // namespace swinglab::pipeline
