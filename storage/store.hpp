// The archive of rotation logs, their analyses and the job table, in a SQLite
// file (the default, embedded) or a PostgreSQL database (a fleet's servers
// sharing one archive). Store is the only way to reach the database: domain
// functions, no SQL outside storage/. One Store may be shared by many threads;
// several processes may share one file or one PostgreSQL database.
#pragma once

#include "core/sample_table.hpp"
#include "storage/embedded_migrations.hpp"

#include <chrono>
#include <cstdint>
#include <expected>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace swinglab::storage {

struct StorageError {
  enum class Kind {
    NotFound,      // no row with that id
    Conflict,      // illegal state transition, unique key clash
    Busy,          // the database stayed locked past the busy timeout
    Corrupt,       // not a database, or malformed
    SchemaTooNew,  // the file was migrated by a newer swinglab
    Invalid,       // the caller's input is refused (message says why)
    Io,            // cannot open/read/write the file, or any other SQLite failure
  };
  Kind kind;
  std::string message;
};

// True for a libpq connection URL ("postgresql://…" or "postgres://…"); any
// other database name is a SQLite file (or ":memory:").
bool is_postgres_url(std::string_view name);

// "not_found", "conflict", "busy", "corrupt", "schema_too_new", "invalid", "io".
std::string_view to_string(StorageError::Kind kind);

template <typename T>
using Result = std::expected<T, StorageError>;

// How long a connection waits for another writer (thread or process) before a
// statement fails with Busy. Imports of large logs hold the write lock for tens
// of milliseconds; 5 s absorbs a burst of concurrent uploads.
inline constexpr std::chrono::milliseconds kBusyTimeout{5000};
// Connections kept per file-backed Store: enough for the HTTP threads plus the
// job workers of one server without holding many file descriptors.
inline constexpr std::size_t kDefaultPoolSize = 8;
// A job is retried after a crash at most this many times in total.
inline constexpr int kDefaultMaxAttempts = 3;

// Timestamps are ISO-8601 UTC text with milliseconds, "2026-12-13T17:57:30.123Z",
// so that text order is time order.
std::string format_timestamp(std::chrono::system_clock::time_point time);

// ---- logs ------------------------------------------------------------------

// Descriptive fields of a log. Empty string = not given.
struct LogMetadata {
  std::string file_name;      // original file name as uploaded
  std::string source_format;  // "csv", "json", "nmea" (ingest::to_string)
  std::string unit;           // field unit ("counts", "mGauss", "uT", ...)
  std::string device_id;
  std::string platform;       // vehicle / turntable
  std::string case_label;     // original, hard_iron, soft_iron, combined or free text
  std::string session_id;     // groups the runs of one swing campaign
  std::vector<std::string> tags;  // stored sorted and without duplicates
  std::string notes;
  // How the file was read (migration 0003), for a re-read of the stored bytes:
  // ingest::format_column_mapping text, "s"/"ms"/"us"/"ns" when the clock was
  // given, the ULog/DataFlash magnetometer instance when one was chosen.
  std::string column_mapping;
  std::string time_unit;
  std::optional<std::int64_t> instance;

  friend bool operator==(const LogMetadata&, const LogMetadata&) = default;
};

// The largest file the archive keeps: SQLite's default SQLITE_MAX_LENGTH, the
// most one blob may hold. A larger file is refused as Invalid before any write.
inline constexpr std::size_t kMaxStoredBytes = 1'000'000'000;

// The original bytes of a new log: owned, or borrowed from memory that outlives
// the insert (a mapped file, a spooled upload), so that a large file reaches the
// database without a copy.
class LogBytes {
 public:
  LogBytes() = default;
  LogBytes(std::string owned) : owned_(std::move(owned)) {}  // implicit, as a string
  LogBytes(const char* owned) : owned_(owned) {}             // implicit, as a string
  static LogBytes borrowed(std::string_view bytes) {
    LogBytes out;
    out.borrowed_ = bytes;
    return out;
  }

  std::string_view view() const { return borrowed_ ? *borrowed_ : std::string_view(owned_); }
  const char* data() const { return view().data(); }
  std::size_t size() const { return view().size(); }
  bool empty() const { return view().empty(); }

 private:
  std::string owned_;
  std::optional<std::string_view> borrowed_;
};

struct NewLog {
  LogBytes bytes;       // the file exactly as uploaded; hashed and kept verbatim
  SampleTable samples;  // parsed once by ingest; mx and my must be present
  LogMetadata metadata;
  // When absent the upload time is now; set it to archive old recordings.
  std::optional<std::string> uploaded_at{};
  // Queue an 'analyze' job for the new log in the same transaction (not for a
  // duplicate), with this opaque payload.
  bool enqueue_analysis = false;
  std::string analysis_payload;
};

struct LogRecord {
  std::int64_t id = 0;
  std::string content_hash;  // SHA-256 of the bytes, lower-case hex
  LogMetadata metadata;
  std::string uploaded_at;
  std::int64_t sample_count = 0;
  std::vector<Channel> channels;  // present channels, in Channel order
  std::int64_t byte_size = 0;

  friend bool operator==(const LogRecord&, const LogRecord&) = default;
};

enum class JobKind { Analyze, Reprocess };
enum class JobState { Queued, Running, Succeeded, Failed };

inline constexpr JobKind kJobKinds[] = {JobKind::Analyze, JobKind::Reprocess};
inline constexpr JobState kJobStates[] = {JobState::Queued, JobState::Running, JobState::Succeeded, JobState::Failed};

// "analyze"/"reprocess" and "queued"/"running"/"succeeded"/"failed", as stored.
std::string_view to_string(JobKind kind);
std::string_view to_string(JobState state);
std::optional<JobKind> job_kind_from_string(std::string_view text);
std::optional<JobState> job_state_from_string(std::string_view text);

// A batch job's progress. done counts every log it processed (failed
// included); skipped counts logs of the batch that were deleted before it
// reached them, which are neither done nor failed, so done + skipped = total
// once it has finished.
struct JobProgress {
  std::int64_t done = 0;
  std::int64_t total = 0;
  std::int64_t failed = 0;
  std::int64_t skipped = 0;
  // The last log id processed (batches run in ascending id); std::nullopt
  // before the first. A resumed batch continues after it.
  std::optional<std::int64_t> cursor = {};
  // The highest log id the batch covers, fixed when it starts (std::nullopt
  // when it matched no log): logs uploaded later are not part of it.
  std::optional<std::int64_t> through = {};
  friend bool operator==(const JobProgress&, const JobProgress&) = default;
};

struct JobRecord {
  std::int64_t id = 0;
  JobKind kind = JobKind::Analyze;
  JobState state = JobState::Queued;
  std::optional<std::int64_t> log_id;
  std::string payload;  // opaque to storage (JSON written by the server)
  int attempts = 0;
  int max_attempts = kDefaultMaxAttempts;
  std::optional<std::string> error;
  JobProgress progress;
  std::string created_at;
  std::optional<std::string> started_at;
  std::optional<std::string> finished_at;
  std::optional<std::string> lease_expires_at;
  // A part of a split batch (split_batch_job): the batch job it belongs to.
  std::optional<std::int64_t> parent_id;

  friend bool operator==(const JobRecord&, const JobRecord&) = default;
};

struct InsertOutcome {
  LogRecord log;          // the new log, or the existing one for a duplicate
  bool duplicate = false; // same bytes were stored before; nothing was written
  // For a duplicate: each metadata field given in the upload that differs from
  // the stored log, e.g. device_id: stored "hmr-1", upload "hmr-2".
  std::vector<std::string> metadata_differences;
  std::optional<JobRecord> job;  // the queued 'analyze' job, if requested
};

// Every set field must match (AND). Strings match exactly, except text.
struct LogFilter {
  std::optional<std::string> device{};
  std::optional<std::string> platform{};
  std::optional<std::string> case_label{};
  std::optional<std::string> session{};
  std::optional<std::string> tag{};
  std::optional<std::string> uploaded_from{};  // inclusive, ISO-8601 text compare
  std::optional<std::string> uploaded_to{};    // exclusive, ISO-8601 text compare
  // Substring of file name or notes, case-insensitive for ASCII; % and _ are
  // literal characters here, not wildcards.
  std::optional<std::string> text{};
  // The log's analysis outcome as the list shows it (kOutcomeStatuses): the
  // latest stored result of `analysis_version` ("ok" or "refused"), else the
  // latest job's state, else "none". Used only with analysis_version set.
  std::optional<std::string> outcome{};
  std::optional<std::string> analysis_version{};
};

// Every value LogFilter::outcome can take: a result's status, a job's state, or none.
inline constexpr std::string_view kOutcomeStatuses[] = {"ok", "refused", "queued", "running",
                                                       "succeeded", "failed", "none"};

enum class SortField { UploadedAt, Id, FileName, DeviceId, CaseLabel, SampleCount };
// "uploaded_at", "id", "file_name", "device_id", "case_label", "sample_count".
std::optional<SortField> sort_field_from_string(std::string_view text);

struct Sort {
  SortField field = SortField::UploadedAt;
  bool descending = true;  // ties are broken by id in the same direction
};

// Largest page a caller may ask for: keeps one response bounded in memory.
inline constexpr std::int64_t kMaxPageLimit = 1000;

struct Page {
  std::int64_t limit = 50;  // 1..kMaxPageLimit
  std::int64_t offset = 0;  // >= 0
};

struct LogPage {
  std::vector<LogRecord> rows;
  std::int64_t total = 0;  // matching logs, ignoring the page
};

// One device of the fleet: the logs that name it as device_id.
struct DeviceRecord {
  std::string device_id;
  std::int64_t log_count = 0;
  std::string first_uploaded_at;
  std::string last_uploaded_at;
};

// Fields to change; absent = keep. The content (bytes, samples) never changes.
struct LogPatch {
  std::optional<std::string> file_name{};
  std::optional<std::string> unit{};
  std::optional<std::string> device_id{};
  std::optional<std::string> platform{};
  std::optional<std::string> case_label{};
  std::optional<std::string> session_id{};
  std::optional<std::vector<std::string>> tags{};  // replaces all tags
  std::optional<std::string> notes{};
};

struct AnalysisRecord {
  std::int64_t id = 0;
  std::int64_t log_id = 0;
  std::string analysis_version;
  std::string parameters_key;
  std::string result;  // opaque JSON text written by the server
  std::string created_at;
  // 1 when first saved, + 1 each time a save replaces it.
  std::int64_t revision = 1;
  friend bool operator==(const AnalysisRecord&, const AnalysisRecord&) = default;
};

enum class JobOutcome { Succeeded, Failed };

// A result to save under (log, version, parameters).
struct NewAnalysis {
  std::string analysis_version;
  std::string parameters_key;
  std::string result;
};

// One log of a batch job: analysed (its result saved), failed (a refusal saved
// as its result, or an error that left nothing to save) or skipped (deleted
// before the batch reached it).
enum class BatchStepKind { Analysed, Failed, Skipped };

struct BatchStep {
  std::int64_t log_id = 0;
  BatchStepKind kind = BatchStepKind::Analysed;
  std::optional<NewAnalysis> result = {};  // never for Skipped
};

// The progress after the steps of a batch (ascending log ids), counted as
// Store::record_batch_steps counts them: each log done (and failed) or
// skipped, the cursor on the last. For batches whose progress is kept in memory.
JobProgress advanced(JobProgress progress, std::span<const BatchStep> steps);

struct JobPage {
  std::vector<JobRecord> rows;  // newest first
  std::int64_t total = 0;
};

struct JobCounts {
  std::int64_t queued = 0;
  std::int64_t running = 0;
  std::int64_t succeeded = 0;
  std::int64_t failed = 0;
  friend bool operator==(const JobCounts&, const JobCounts&) = default;
};

struct StaleJobRecovery {
  std::int64_t requeued = 0;  // back to 'queued' (attempts left)
  std::int64_t failed = 0;    // out of attempts: 'failed' with the reason
};

struct OpenOptions {
  // The schema to migrate to; tests pass their own lists. Absent: the
  // embedded set of the database's engine.
  std::optional<std::span<const EmbeddedMigration>> migrations = std::nullopt;
  std::size_t pool_size = kDefaultPoolSize;  // ":memory:" always uses 1
  std::chrono::milliseconds busy_timeout = kBusyTimeout;
  // false: a SQLite file that does not exist is refused (NotFound) instead of
  // created empty, for a database that is only read from (a copy's source).
  bool create_missing = true;
};

// One log with everything the archive keeps of it, as a copy of the archive
// moves it from one database to another (Store::read_archived_log).
struct ArchivedLog {
  LogRecord log;       // id, content hash, metadata, tags, uploaded_at, as stored
  std::string bytes;   // the original file, byte for byte
  SampleTable samples; // bit-exact
  std::vector<AnalysisRecord> analyses;  // every stored result, ascending id
};

// Every member may also fail with Busy (another writer held the lock past the
// busy timeout), Corrupt (damaged file) or Io (any other SQLite failure); the
// comments below list only the other kinds. Each call borrows one pooled
// connection for its duration, so a Store is shared freely between threads.
class Store {
 public:
  // Opens (creating if needed) the SQLite database at path (":memory:" for a
  // private in-memory database), or connects to the PostgreSQL database of a
  // "postgresql://…" URL, and applies the missing migrations, each in its own
  // transaction (on PostgreSQL under the writer lock, so that servers starting
  // at once apply each migration once). Fails with Invalid for a bad migration list (gap, duplicate,
  // bad name), SchemaTooNew when the file holds a newer schema than the
  // newest migration, Corrupt for a file that is not a database, Io otherwise.
  static Result<Store> open(const std::string& path, const OpenOptions& options = {});

  Store(Store&&) noexcept;
  Store& operator=(Store&&) noexcept;
  ~Store();

  // Highest applied migration version.
  Result<int> schema_version();

  // Stores a parsed log: bytes, columnar samples, metadata, tags, and optionally
  // an 'analyze' job, all in one transaction. Same bytes as a stored log →
  // that log with duplicate = true and nothing written. Invalid (nothing
  // written): empty bytes, no samples, mx or my missing, channels of different
  // lengths, empty tag, malformed uploaded_at. Values are stored bit-exact.
  Result<InsertOutcome> insert_log(const NewLog& log);
  // NotFound for an unknown id.
  Result<LogRecord> get_log(std::int64_t id);
  // Matching logs, sorted and paged, with the total. Invalid for a bad page.
  Result<LogPage> find_logs(const LogFilter& filter, const Sort& sort = {}, const Page& page = {});
  // Ids of every matching log, ascending (for batch reprocessing).
  Result<std::vector<std::int64_t>> find_log_ids(const LogFilter& filter);
  // The logs of one session, oldest first.
  Result<std::vector<LogRecord>> logs_in_session(const std::string& session_id);
  // The logs of one device, oldest first (its swing history).
  Result<std::vector<LogRecord>> logs_of_device(const std::string& device_id);
  // Every device named by a log (device_id not empty), by name.
  Result<std::vector<DeviceRecord>> list_devices();
  // The updated log; NotFound for an unknown id.
  Result<LogRecord> update_log_metadata(std::int64_t id, const LogPatch& patch);
  // Deletes the log with its bytes, samples, tags, analyses and jobs. NotFound.
  Result<void> delete_log(std::int64_t id);
  // The original bytes, byte for byte. NotFound.
  Result<std::string> load_original(std::int64_t id);
  // The samples, bit-identical to those inserted. NotFound; Corrupt if a blob
  // does not hold sample_count doubles.
  Result<SampleTable> load_samples(std::int64_t id);
  // Number of stored logs.
  Result<std::int64_t> count_logs();

  // The whole record of one log, read in one snapshot. NotFound; Corrupt as
  // load_samples.
  Result<ArchivedLog> read_archived_log(std::int64_t id);
  // Stores a log read from another archive as it was, in one transaction: its
  // id, content hash, metadata, tags, uploaded_at, bytes, samples and analyses
  // (their ids, created_at and revisions too); jobs are not part of it. The id
  // sequences then continue past the copied ids, so that a later insert_log
  // gets a new id. Conflict when the id or the content hash is already stored;
  // Corrupt when the bytes do not hash to the content hash or the samples do
  // not match the record's channels and sample count (nothing written).
  Result<void> write_archived_log(const ArchivedLog& log);

  // Saves a result; saving again under the same (log, version, parameters)
  // replaces it (idempotent re-runs) and adds 1 to its revision. NotFound for
  // an unknown log.
  Result<AnalysisRecord> save_analysis(std::int64_t log_id, const std::string& analysis_version,
                                       const std::string& parameters_key,
                                       const std::string& result);
  // std::nullopt when the log exists but has no such result; NotFound when the
  // log does not exist.
  Result<std::optional<AnalysisRecord>> find_analysis(std::int64_t log_id,
                                                      const std::string& analysis_version,
                                                      const std::string& parameters_key);
  // Replaces the result text of the stored row analysis_id, provided it is
  // still at `revision` (nobody saved it since it was read): the revision goes
  // up by 1, created_at stays, so the row keeps its place among the log's
  // results (a rewrite of a document, e.g. its warnings, not a new analysis).
  // Conflict when the row has moved on to another revision; NotFound when it
  // is gone (log deleted).
  Result<AnalysisRecord> replace_analysis_result(std::int64_t analysis_id, std::int64_t revision,
                                                 const std::string& result);
  // The most recently saved result of that version, any parameters.
  Result<std::optional<AnalysisRecord>> latest_analysis(std::int64_t log_id,
                                                        const std::string& analysis_version);
  // The row latest_analysis would return, without its result text (empty):
  // what a reader needs to tell whether a copy it holds is still current.
  // With Acquire::IdleOnly it takes only a connection that is idle in the
  // pool, else Busy at once: for a caller that must not wait (an I/O thread).
  enum class Acquire { Wait, IdleOnly };
  Result<std::optional<AnalysisRecord>> latest_analysis_stamp(std::int64_t log_id,
                                                              const std::string& analysis_version,
                                                              Acquire acquire = Acquire::Wait);
  // The most recently saved result of any version, any parameters (a result
  // archived under an older analysis version, served as stale).
  Result<std::optional<AnalysisRecord>> latest_analysis_any_version(std::int64_t log_id);

  // A new 'queued' job. NotFound if log_id names no log; Invalid if
  // max_attempts < 1.
  Result<JobRecord> create_job(JobKind kind, std::optional<std::int64_t> log_id,
                               const std::string& payload,
                               int max_attempts = kDefaultMaxAttempts);
  // Atomically takes the oldest queued job: running, attempts + 1, started_at
  // now, lease until now + lease. std::nullopt when nothing is queued. A queued
  // job of an unknown kind met on the way (a file altered past the CHECK
  // constraints) is failed in the same transaction, its error naming the kind,
  // and the claim goes on to the next.
  Result<std::optional<JobRecord>> claim_next_job(std::chrono::seconds lease);
  // running → succeeded/failed (error kept for failed). Conflict from any
  // other state; NotFound for an unknown id.
  Result<JobRecord> finish_job(std::int64_t id, JobOutcome outcome, const std::string& error = {});
  // running → queued (graceful shutdown); the interrupted attempt is not
  // counted. Conflict from any other state; NotFound.
  Result<JobRecord> requeue_job(std::int64_t id);
  // Progress of a running batch job. Conflict if not running; NotFound.
  Result<void> update_job_progress(std::int64_t id, std::int64_t done, std::int64_t total,
                                   std::int64_t failed);
  // Replaces every progress field of a running batch job (its start or resume).
  // Conflict if not running; Invalid for a negative count; NotFound.
  Result<void> update_job_progress(std::int64_t id, const JobProgress& progress);
  // Records one log of a running batch job in one transaction: saves
  // step.result (as save_analysis does), moves the job's cursor to step.log_id
  // and counts the log as done, failed or skipped. A batch killed at any moment
  // therefore resumes right after the last log whose result it saved, and no
  // log is counted or saved twice. Returns the job's progress. Conflict if the
  // job is not running or its cursor is already at or past step.log_id;
  // NotFound for an unknown job, or for a deleted log when step.result is set
  // (record it as Skipped then); Invalid for a Skipped step with a result.
  Result<JobProgress> record_batch_step(std::int64_t job_id, const BatchStep& step);
  // Records several logs of a running batch job (ascending log ids) in one
  // transaction, as record_batch_step does each: their results are saved, the
  // cursor moves once, to the last step's log, and each log is counted. All or
  // nothing: NotFound when any step with a result names a deleted log (record
  // the steps one by one then), and the Conflict and Invalid of
  // record_batch_step for any step; an empty span changes nothing.
  Result<JobProgress> record_batch_steps(std::int64_t job_id, std::span<const BatchStep> steps);
  // Saves the results of several steps in one transaction, as save_analysis
  // does each (a batch outside the job queue). All or nothing: NotFound when
  // any step names a deleted log.
  Result<void> save_batch_results(std::span<const BatchStep> steps);
  // Splits a running batch job into parts that any worker of any server may
  // claim, in one transaction: one queued reprocess job per element of parts,
  // with the parent's payload and that progress (its scope: the logs after its
  // cursor up to its through, total of them), and parent_id = id. The parent
  // keeps running, its progress the parts' scope summed (cursor none, through
  // the last part's), and from then on every step a part records, and every
  // change of a part's counts, is added to the parent's counts in the same
  // transaction. Returns the parts in log order. Conflict if the job is not
  // running or was split before; Invalid for no parts, parts out of log order,
  // or a part without a through; NotFound.
  Result<std::vector<JobRecord>> split_batch_job(std::int64_t id, std::span<const JobProgress> parts);
  // The parts of a split batch job, in log order; empty for any other job.
  Result<std::vector<JobRecord>> batch_parts(std::int64_t id);
  // Pushes a running job's lease to now + lease (long batch jobs). Conflict/NotFound.
  Result<void> extend_job_lease(std::int64_t id, std::chrono::seconds lease);
  // At startup: running jobs whose lease ended before now go back to queued
  // if attempts < max_attempts, else fail with a reason.
  Result<StaleJobRecovery> recover_stale_jobs(std::chrono::system_clock::time_point now);
  // NotFound for an unknown id.
  Result<JobRecord> get_job(std::int64_t id);
  // The newest job of the log (any kind/state), std::nullopt if none.
  Result<std::optional<JobRecord>> latest_job_for_log(std::int64_t log_id);
  // Jobs, newest first, optionally of one state, with the total. Invalid for
  // a bad page.
  Result<JobPage> list_jobs(std::optional<JobState> state, const Page& page = {});
  // Number of jobs in each state (for /metrics).
  Result<JobCounts> count_jobs_by_state();

  struct Impl;

 private:
  explicit Store(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// ---- copying an archive (store_archive.cpp) ---------------------------------

// True when the two names open the same database: the same SQLite file (by
// its canonical path), or the same PostgreSQL URL. ":memory:" is never shared.
bool same_database(const std::string& a, const std::string& b);

struct ArchiveCopyProgress {
  std::int64_t done = 0;      // logs handled so far, skipped ones included
  std::int64_t total = 0;     // logs in the source
  std::int64_t copied = 0;    // logs written to the target
  std::int64_t analyses = 0;  // analyses written with them
  std::int64_t skipped = 0;   // logs a resumed copy found already in the target
};

struct ArchiveCopyOptions {
  // Goes on with an interrupted copy: a log whose id the target already holds
  // with the same content hash is skipped. Without it the target must be empty.
  bool resume = false;
  // Called after every `progress_every` logs (0: never) with the counts so far.
  std::int64_t progress_every = 100;
  std::function<void(const ArchiveCopyProgress&)> on_progress = {};
};

// Copies every log of source into target, one log at a time in ascending id,
// each in its own transaction (Store::write_archived_log), so that memory
// holds one log at a time and a failure leaves the logs before it committed.
// Returns the final counts. Conflict (nothing written) when the target
// already holds logs and resume is not set; with resume, Conflict when a log
// id of the target holds another content hash. A failed log stops the copy
// with its error, the message naming the log and how many were copied.
Result<ArchiveCopyProgress> copy_archive(Store& source, Store& target, const ArchiveCopyOptions& options = {});

}  // namespace swinglab::storage
