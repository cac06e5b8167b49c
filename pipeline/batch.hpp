// Re-analyses a filtered set of stored logs (batch reprocessing), resumable
// from a job's cursor. Shared by the job workers and `swinglab reprocess`.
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

#include "pipeline/error.hpp"
#include "pipeline/parameters.hpp"
#include "storage/store.hpp"

namespace swinglab::pipeline {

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
  // Threads that analyse logs ahead of the commits (the results are still
  // saved in id order, by the calling thread, several logs per transaction).
  // 0: one per core.
  std::size_t analysis_threads = 1;
  // The running batch job this is, if any: its scope is written when it starts
  // and the results are saved together with the job's cursor
  // (Store::record_batch_steps), so the job resumes after the last saved log.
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

// The scopes of the parts a batch over these ascending ids is split into
// (Store::split_batch_job) so that several servers share it: runs of
// logs_per_part consecutive ids (the last may be shorter), each after the
// previous part's last log. Empty when there are no ids; logs_per_part 0 is
// taken as 1.
std::vector<storage::JobProgress> batch_parts_of(std::span<const std::int64_t> ids, std::size_t logs_per_part);

// Re-analyses every log matching the request, in ascending id order (analysed
// by callbacks.analysis_threads at once, saved in order), from
// resume_from (the progress a batch job last saved; {} for a fresh batch, see
// batch_scope). A log whose analysis is refused, or whose run fails permanently,
// counts as failed; a log deleted before its result is saved counts as skipped;
// a Busy database is retried (kBatchBusyRetries) before the log counts as
// failed. A log with a device_id is compared with its device's reference
// swing when it is committed, so it sees the new results of the batch's earlier
// logs, and its result carries a `calibration_changed` warning when the
// calibration changed (pipeline/device_history.hpp); once the batch has
// finished, the devices whose other logs were judged on results it replaced
// are refreshed, so the warnings follow the new results. Fails when the list
// of logs cannot be read, when the device history cannot be read or, for a
// job, when the job's progress cannot be written (Busy, or Storage for a job
// that is no longer running here).
std::expected<BatchResult, PipelineError> run_batch(storage::Store& store, const ReprocessRequest& request,
                                               const storage::JobProgress& resume_from,
                                               const BatchCallbacks& callbacks);

// Attempts per log inside a batch when the database reports Busy: the busy timeout
// already waited seconds each time, so a few more tries cover a long writer.
inline constexpr int kBatchBusyRetries = 3;

}  // namespace swinglab::pipeline
