// Analysis of stored logs: load the samples, run the pipeline, store the result
// (or the refusal) under (log, version, parameters); and the batch over a filter.
#include "server/jobs/analysis_runner.hpp"

#include <algorithm>
#include <span>
#include <utility>

#include <nlohmann/json.hpp>

#include "analysis/tilt.hpp"

namespace swinglab::server::jobs {
namespace {

using nlohmann::json;

RunError from_storage(const storage::StorageError& error) {
  switch (error.kind) {
    case storage::StorageError::Kind::NotFound:
      return RunError{RunError::Kind::NotFound, error.message};
    case storage::StorageError::Kind::Busy:
      return RunError{RunError::Kind::Busy, error.message};
    default:
      return RunError{RunError::Kind::Storage, std::string(storage::to_string(error.kind)) + ": " + error.message};
  }
}

// The filter fields of a reprocess request, in the names of GET /logs' query.
struct FilterField {
  const char* name;
  std::optional<std::string> storage::LogFilter::*member;
};

constexpr FilterField kFilterFields[] = {
    {"device", &storage::LogFilter::device},         {"platform", &storage::LogFilter::platform},
    {"case_label", &storage::LogFilter::case_label}, {"session", &storage::LogFilter::session},
    {"tag", &storage::LogFilter::tag},               {"q", &storage::LogFilter::text},
    {"from", &storage::LogFilter::uploaded_from},    {"to", &storage::LogFilter::uploaded_to},
};

ParametersError invalid(std::string message) {
  return ParametersError{ParametersError::Kind::InvalidField, std::move(message)};
}

std::expected<storage::LogFilter, ParametersError> parse_filter(const json& object) {
  storage::LogFilter filter;
  if (object.is_null()) return filter;
  if (!object.is_object()) return std::unexpected(invalid("\"filter\" must be an object"));
  for (const auto& [key, value] : object.items()) {
    const auto* field = std::find_if(std::begin(kFilterFields), std::end(kFilterFields),
                                     [&key](const FilterField& f) { return key == f.name; });
    if (field == std::end(kFilterFields)) {
      return std::unexpected(invalid("unknown filter field \"" + key +
                                     "\"; known: device, platform, case_label, session, tag, q, from, to"));
    }
    if (value.is_null()) continue;
    if (!value.is_string()) return std::unexpected(invalid("filter field \"" + key + "\" must be a string"));
    std::string text = value.get<std::string>();
    // An empty form field means "any", as in GET /logs.
    if (!text.empty()) filter.*(field->member) = std::move(text);
  }
  return filter;
}

std::string failure_message(const analysis::AnalysisError& error) {
  return std::string("refused: ") + std::string(analysis::to_string(error.kind)) + ": " + error.message;
}

std::string failure_message(const RunError& error) {
  return std::string(to_string(error.kind)) + ": " + error.message;
}

// Replaces the sensor's (mx; my) by the horizontal components when the log has
// mz and an attitude. The pitch/roll columns win over the accelerometer: they
// come from the logger's own attitude filter, which copes with motion.
void project_tilted_field(const SampleTable& samples, PipelineInput& input) {
  if (!samples.has(Channel::mz)) return;
  std::vector<double> pitch_deg;
  std::vector<double> roll_deg;
  if (samples.has(Channel::pitch) && samples.has(Channel::roll)) {
    pitch_deg = samples[Channel::pitch];
    roll_deg = samples[Channel::roll];
    input.attitude_source = "pitch_roll_columns";
  } else if (samples.has(Channel::ax) && samples.has(Channel::ay) && samples.has(Channel::az)) {
    std::expected<analysis::AccelTilt, analysis::TiltError> tilt =
        analysis::tilt_from_accelerometer(samples[Channel::ax], samples[Channel::ay], samples[Channel::az]);
    if (!tilt) {
      input.warnings.push_back("accelerometer not used for tilt: " + tilt.error().message);
      return;
    }
    if (!tilt->warning.empty()) input.warnings.push_back(tilt->warning);
    pitch_deg = std::move(tilt->pitch_deg);
    roll_deg = std::move(tilt->roll_deg);
    input.attitude_source = "accelerometer";
  } else {
    return;
  }
  const std::size_t n = samples.size();
  Eigen::Matrix3Xd field(3, static_cast<Eigen::Index>(n));
  for (std::size_t i = 0; i < n; ++i) {
    field.col(static_cast<Eigen::Index>(i)) << samples[Channel::mx][i], samples[Channel::my][i],
        samples[Channel::mz][i];
  }
  std::expected<Eigen::Matrix2Xd, analysis::TiltError> horizontal =
      analysis::horizontal_components(field, pitch_deg, roll_deg);
  if (!horizontal) {
    input.warnings.push_back("tilt compensation not applied: " + horizontal.error().message);
    input.attitude_source.clear();
    return;
  }
  input.points = std::move(*horizontal);
  input.horizontal_source = "tilt_compensated";
}

}  // namespace

std::string_view to_string(RunError::Kind kind) {
  switch (kind) {
    case RunError::Kind::NotFound:
      return "not_found";
    case RunError::Kind::InvalidPayload:
      return "invalid_payload";
    case RunError::Kind::Busy:
      return "busy";
    case RunError::Kind::Storage:
      return "storage";
  }
  return "storage";
}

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

ResultContext result_context(const SampleTable& samples, const PipelineInput& input,
                             std::optional<std::int64_t> log_id, std::string unit,
                             const AnalysisParameters& parameters) {
  ResultContext context;
  context.log_id = log_id;
  context.unit = std::move(unit);
  context.parameters = parameters;
  context.horizontal_source = input.horizontal_source;
  context.attitude_source = input.attitude_source;
  context.input_warnings = input.warnings;
  if (samples.has(Channel::heading_ref)) {
    std::expected<analysis::ModelComparison, analysis::ComparisonError> models = analysis::compare_models(samples);
    if (models) {
      context.model_comparison = std::move(*models);
    } else {
      context.model_comparison_unavailable = models.error().message;
    }
  } else {
    context.model_comparison_unavailable = "the log has no heading_ref column to score the models against";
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

std::expected<ComputedResult, RunError> compute_result(storage::Store& store, std::int64_t log_id,
                                                      const AnalysisParameters& parameters,
                                                      std::size_t series_points) {
  storage::Result<storage::LogRecord> log = store.get_log(log_id);
  if (!log) return std::unexpected(from_storage(log.error()));
  storage::Result<SampleTable> samples = store.load_samples(log_id);
  if (!samples) return std::unexpected(from_storage(samples.error()));

  const PipelineInput input = make_pipeline_input(*samples, parameters);
  const ResultContext context = result_context(*samples, input, log_id, log->metadata.unit, parameters);
  std::expected<analysis::SwingAnalysis, analysis::AnalysisError> result = run_pipeline(input, parameters);

  ComputedResult computed;
  computed.analysis.analysis_version = std::string(analysis::kAnalysisVersion);
  computed.analysis.parameters_key = parameters_key(parameters);
  if (result) {
    computed.analysis.result = analysis_result_text(*result, input.points, input.time_s, context, series_points);
  } else {
    computed.analysis.result = refused_result_text(result.error(), context);
    computed.refusal = result.error();
  }
  return computed;
}

std::expected<RunOutcome, RunError> run_analysis(storage::Store& store, std::int64_t log_id,
                                                 const AnalysisParameters& parameters, std::size_t series_points) {
  std::expected<ComputedResult, RunError> computed = compute_result(store, log_id, parameters, series_points);
  if (!computed) return std::unexpected(computed.error());
  const storage::NewAnalysis& analysis = computed->analysis;
  storage::Result<storage::AnalysisRecord> saved =
      store.save_analysis(log_id, analysis.analysis_version, analysis.parameters_key, analysis.result);
  if (!saved) return std::unexpected(from_storage(saved.error()));
  return RunOutcome{std::move(*saved), computed->refusal};
}

std::expected<ReprocessRequest, ParametersError> parse_reprocess_request(std::string_view json_text) {
  ReprocessRequest request;
  if (json_text.find_first_not_of(" \t\r\n") == std::string_view::npos) return request;
  const json doc = json::parse(json_text, nullptr, false);
  if (doc.is_discarded()) {
    return std::unexpected(ParametersError{ParametersError::Kind::Malformed, "reprocess request is not valid JSON"});
  }
  if (!doc.is_object()) {
    return std::unexpected(
        ParametersError{ParametersError::Kind::Malformed, "reprocess request must be a JSON object"});
  }
  for (const auto& [key, value] : doc.items()) {
    if (key == "filter") {
      std::expected<storage::LogFilter, ParametersError> filter = parse_filter(value);
      if (!filter) return std::unexpected(filter.error());
      request.filter = std::move(*filter);
    } else if (key == "parameters") {
      if (value.is_null()) continue;
      if (!value.is_object()) return std::unexpected(invalid("\"parameters\" must be an object"));
      std::expected<AnalysisParameters, ParametersError> parameters = parse_analysis_parameters(value.dump());
      if (!parameters) return std::unexpected(parameters.error());
      request.parameters = *parameters;
    } else {
      return std::unexpected(invalid("unknown reprocess field \"" + key + "\"; known: filter, parameters"));
    }
  }
  return request;
}

std::string reprocess_request_text(const ReprocessRequest& request) {
  json filter = json::object();
  for (const FilterField& field : kFilterFields) {
    const std::optional<std::string>& value = request.filter.*(field.member);
    if (value) filter[field.name] = *value;
  }
  json out = json::object();
  out["filter"] = std::move(filter);
  out["parameters"] = json::parse(analysis_parameters_text(request.parameters));
  return out.dump();
}

storage::JobProgress batch_scope(std::span<const std::int64_t> ids, const storage::JobProgress& resume_from) {
  if (!resume_from.cursor && !resume_from.through) {
    // A fresh batch (or one recorded before cursors existed): every matching log.
    storage::JobProgress fresh;
    fresh.total = static_cast<std::int64_t>(ids.size());
    if (!ids.empty()) fresh.through = ids.back();
    return fresh;
  }
  storage::JobProgress scope = resume_from;
  const std::int64_t remaining = static_cast<std::int64_t>(pending_logs(ids, resume_from).size());
  // Logs of the batch deleted while it was interrupted are no longer listed.
  const std::int64_t accounted = scope.done + scope.skipped + remaining;
  if (accounted < scope.total) scope.skipped += scope.total - accounted;
  scope.total = scope.done + scope.skipped + remaining;
  return scope;
}

std::span<const std::int64_t> pending_logs(std::span<const std::int64_t> ids, const storage::JobProgress& progress) {
  if (!progress.through) return {};
  const auto first = progress.cursor ? std::upper_bound(ids.begin(), ids.end(), *progress.cursor) : ids.begin();
  const auto last = std::upper_bound(first, ids.end(), *progress.through);
  return {first, last};
}

namespace {

// Runs one log of a batch: the result to save, or why there is none.
storage::BatchStep batch_step(storage::Store& store, std::int64_t log_id, const AnalysisParameters& parameters,
                              std::string& failure) {
  std::expected<ComputedResult, RunError> computed = compute_result(store, log_id, parameters);
  for (int attempt = 1; !computed && computed.error().retryable() && attempt < kBatchBusyRetries; ++attempt) {
    computed = compute_result(store, log_id, parameters);
  }
  storage::BatchStep step{log_id};
  if (!computed) {
    // A log deleted since the list was read has nothing left to analyse.
    const bool deleted = computed.error().kind == RunError::Kind::NotFound;
    step.kind = deleted ? storage::BatchStepKind::Skipped : storage::BatchStepKind::Failed;
    if (!deleted) failure = failure_message(computed.error());
    return step;
  }
  step.kind = computed->refusal ? storage::BatchStepKind::Failed : storage::BatchStepKind::Analysed;
  if (computed->refusal) failure = failure_message(*computed->refusal);
  step.result = std::move(computed->analysis);
  return step;
}

// Saves a step with the job's cursor (job_id set) or on its own (a batch
// outside the job queue, whose progress lives only in memory). A log deleted
// between its analysis and the save becomes Skipped.
std::expected<storage::JobProgress, RunError> commit_step(storage::Store& store, std::optional<std::int64_t> job_id,
                                                          storage::BatchStep step, storage::JobProgress progress) {
  const auto save = [&]() -> storage::Result<storage::JobProgress> {
    if (job_id) return store.record_batch_step(*job_id, step);
    if (step.result) {
      const storage::NewAnalysis& analysis = *step.result;
      storage::Result<storage::AnalysisRecord> saved =
          store.save_analysis(step.log_id, analysis.analysis_version, analysis.parameters_key, analysis.result);
      if (!saved) return std::unexpected(saved.error());
    }
    progress.cursor = step.log_id;
    if (step.kind == storage::BatchStepKind::Skipped) {
      ++progress.skipped;
    } else {
      ++progress.done;
      if (step.kind == storage::BatchStepKind::Failed) ++progress.failed;
    }
    return progress;
  };
  storage::Result<storage::JobProgress> saved = save();
  for (int attempt = 1; !saved && saved.error().kind == storage::StorageError::Kind::Busy &&
                        attempt < kBatchBusyRetries;
       ++attempt) {
    saved = save();
  }
  if (!saved && saved.error().kind == storage::StorageError::Kind::NotFound && step.result) {
    step = storage::BatchStep{step.log_id, storage::BatchStepKind::Skipped};
    saved = save();
  }
  if (!saved) return std::unexpected(from_storage(saved.error()));
  return *saved;
}

}  // namespace

std::expected<BatchResult, RunError> run_batch(storage::Store& store, const ReprocessRequest& request,
                                               const storage::JobProgress& resume_from,
                                               const BatchCallbacks& callbacks) {
  storage::Result<std::vector<std::int64_t>> ids = store.find_log_ids(request.filter);
  if (!ids) return std::unexpected(from_storage(ids.error()));

  BatchResult batch;
  batch.progress = batch_scope(*ids, resume_from);
  if (callbacks.job_id) {
    storage::Result<void> scoped = store.update_job_progress(*callbacks.job_id, batch.progress);
    if (!scoped) return std::unexpected(from_storage(scoped.error()));
  }
  const auto report = [&] {
    if (callbacks.on_progress) callbacks.on_progress(batch.progress);
  };
  report();

  const std::size_t interval = std::max<std::size_t>(1, callbacks.progress_interval);
  std::size_t since_report = 0;
  for (std::int64_t log_id : pending_logs(*ids, batch.progress)) {
    if (callbacks.should_stop && callbacks.should_stop()) {
      batch.stopped = true;
      break;
    }
    std::string failure;
    storage::BatchStep step = batch_step(store, log_id, request.parameters, failure);
    std::expected<storage::JobProgress, RunError> committed =
        commit_step(store, callbacks.job_id, std::move(step), batch.progress);
    if (!committed) return std::unexpected(committed.error());
    if (committed->failed > batch.progress.failed && batch.failures.size() < kMaxReportedFailures) {
      batch.failures.push_back({log_id, std::move(failure)});
    }
    batch.progress = *committed;
    if (++since_report >= interval) {
      since_report = 0;
      report();
    }
  }
  report();
  return batch;
}

}  // namespace swinglab::server::jobs
