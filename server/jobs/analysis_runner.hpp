// Runs the analysis of one stored log and saves its result, and re-analyses a
// filtered set of logs (batch reprocessing). Shared by the job workers and the
// offline `swinglab reprocess`.
#pragma once

#include <cstddef>
#include <cstdint>
#include <expected>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "analysis/swing_analysis.hpp"
#include "core/sample_table.hpp"
#include "server/analysis_json.hpp"
#include "storage/store.hpp"

namespace swinglab::server::jobs {

// Why a run produced no result at all. A refusal of the data by the analysis is
// not a RunError: it is a result (RunOutcome::refusal), stored like any other.
struct RunError {
  enum class Kind {
    NotFound,        // the log is gone (deleted meanwhile): permanent
    InvalidPayload,  // the job's parameters or filter are malformed: permanent
    Busy,            // the database stayed locked: worth retrying
    Storage,         // any other storage failure (corrupt, I/O): permanent
  };
  Kind kind;
  std::string message;

  bool retryable() const { return kind == Kind::Busy; }
};

// "not_found", "invalid_payload", "busy", "storage".
std::string_view to_string(RunError::Kind kind);

// The analysis input taken from a log's samples: (mx; my), t if present, and the
// reference column if the parameters name one the log has.
struct PipelineInput {
  Eigen::Matrix2Xd points;
  std::vector<double> time_s;
  std::vector<double> reference_deg;
  // "sensor_xy", or "tilt_compensated" when mz and an attitude (pitch/roll
  // columns, else a static accelerometer) projected the field onto the horizontal.
  std::string horizontal_source = "sensor_xy";
  std::string attitude_source;  // "pitch_roll_columns", "accelerometer" or empty
  std::vector<std::string> warnings;  // from the tilt estimate, for the result
};

// Copies the columns the analysis reads. A three-axis log with an attitude
// (pitch/roll columns, else ax/ay/az) is projected onto the horizontal first
// (seed paper eq. 2-3), so tilted swings are analysed in the level plane. Never
// fails: a missing reference is the analysis' decision (MissingReference in
// Column mode, uniform rotation in Auto); an unusable accelerometer leaves the
// sensor's x-y plane and says so in warnings.
PipelineInput make_pipeline_input(const SampleTable& samples, const AnalysisParameters& parameters);

// The result context of an input: where its horizontal field came from, and
// the per-log comparison of heading models when the log has a reference column.
ResultContext result_context(const SampleTable& samples, const PipelineInput& input,
                             std::optional<std::int64_t> log_id, std::string unit,
                             const AnalysisParameters& parameters);

// Runs the analysis on a prepared input: analyze_swing with the parameters.
std::expected<analysis::SwingAnalysis, analysis::AnalysisError> run_pipeline(
    const PipelineInput& input, const AnalysisParameters& parameters);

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
std::expected<ComputedResult, RunError> compute_result(storage::Store& store, std::int64_t log_id,
                                                      const AnalysisParameters& parameters,
                                                      std::size_t series_points = kStoredSeriesPoints);

// compute_result, then saves the result under (log, version, parameters_key):
// saving again replaces the row, so re-running is idempotent. A refusal is saved
// as a "refused" result and returned in RunOutcome::refusal. Fails with
// NotFound, Busy or Storage.
std::expected<RunOutcome, RunError> run_analysis(storage::Store& store, std::int64_t log_id,
                                                 const AnalysisParameters& parameters,
                                                 std::size_t series_points = kStoredSeriesPoints);

// A batch: re-analyse every log matching the filter.
// JSON (POST /reprocess body and job payload): {"filter": {"device", "platform",
// "case_label", "session", "tag", "q", "from", "to"}, "parameters": {...}}, every
// field optional; "q" is the text search, "from" inclusive, "to" exclusive.
struct ReprocessRequest {
  storage::LogFilter filter;
  AnalysisParameters parameters;
};

// Parses a reprocess request; "" means every log with default parameters. Fails
// with Malformed or InvalidField (unknown or mistyped field).
std::expected<ReprocessRequest, ParametersError> parse_reprocess_request(std::string_view json_text);

// The canonical JSON of a request (the form parse reads), for job payloads.
std::string reprocess_request_text(const ReprocessRequest& request);

struct BatchFailure {
  std::int64_t log_id = 0;
  std::string message;  // the refusal or error, prefixed with its kind
};

// Failures kept in a BatchResult: the count is exact, the list is a sample so a
// batch over a broken archive stays bounded in memory.
inline constexpr std::size_t kMaxReportedFailures = 100;

struct BatchResult {
  storage::JobProgress progress;      // done counts every processed log, failed included
  bool stopped = false;               // should_stop ended the batch early
  std::vector<BatchFailure> failures; // the first kMaxReportedFailures failures
};

struct BatchCallbacks {
  // Called after the list is known and then at most every progress_interval logs
  // and at the end; may be empty.
  std::function<void(const storage::JobProgress&)> on_progress;
  // Checked before each log; true ends the batch early (stopped = true).
  std::function<bool()> should_stop;
  std::size_t progress_interval = 1;
  // The running batch job this is, if any: its scope is written when it starts
  // and each log's result is saved together with the job's cursor
  // (Store::record_batch_step), so the job resumes after the last saved log.
  std::optional<std::int64_t> job_id;
};

// The progress a batch starts from, given the ascending ids that match its filter
// now. Fresh (resume_from has no cursor and no scope): every id, through the
// highest. Resumed: the ids after the cursor and up to the batch's highest id
// remain; logs of the batch that are no longer listed (deleted meanwhile) are
// added to skipped, so done + skipped + remaining = total.
storage::JobProgress batch_scope(std::span<const std::int64_t> ids, const storage::JobProgress& resume_from);

// The ids still to process: after progress.cursor, up to progress.through.
std::span<const std::int64_t> pending_logs(std::span<const std::int64_t> ids, const storage::JobProgress& progress);

// Re-analyses every log matching the request, in ascending id order, from
// resume_from (the progress a batch job last saved; {} for a fresh batch, see
// batch_scope). A log whose analysis is refused, or whose run fails permanently,
// counts as failed; a log deleted before its result is saved counts as skipped;
// a Busy database is retried (kBatchBusyRetries) before the log counts as
// failed. Fails when the list of logs cannot be read or, for a job, when the
// job's progress cannot be written (Busy, or Storage for a job that is no
// longer running here).
std::expected<BatchResult, RunError> run_batch(storage::Store& store, const ReprocessRequest& request,
                                               const storage::JobProgress& resume_from,
                                               const BatchCallbacks& callbacks);

// Attempts per log inside a batch when the database reports Busy: the busy timeout
// already waited seconds each time, so a few more tries cover a long writer.
inline constexpr int kBatchBusyRetries = 3;

}  // namespace swinglab::server::jobs
