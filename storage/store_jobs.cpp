// Store: the job queue. Jobs move queued → running → succeeded/failed only
// through these members; a running job holds a lease that a crashed worker
// lets expire, after which recover_stale_jobs requeues or fails it.
#include "storage/store.hpp"

#include "storage/codec.hpp"
#include "storage/store_impl.hpp"

#include <initializer_list>
#include <span>
#include <string>
#include <string_view>
#include <utility>

namespace swinglab::storage {
namespace {

using Kind = StorageError::Kind;
using sql::error;
using sql::not_found;

constexpr const char* kJobColumns =
    "id, kind, state, log_id, payload, attempts, max_attempts, error, progress_done, progress_total, "
    "progress_failed, created_at, started_at, finished_at, lease_expires_at, progress_skipped, "
    "progress_cursor, progress_through, parent_id";

std::string select_jobs(const char* rest) { return std::string("SELECT ") + kJobColumns + " FROM jobs " + rest; }
std::string returning_job(const char* statement) { return std::string(statement) + " RETURNING " + kJobColumns; }

// Corrupt: the schema's CHECK allows no other text, so the file was altered.
StorageError unknown_text(std::int64_t id, std::string_view column, const std::string& text) {
  return error(Kind::Corrupt, "job " + std::to_string(id) + " has an unknown " + std::string(column) + " \"" +
                                  text + "\"");
}

Result<JobState> state_of(std::int64_t id, const std::string& text) {
  if (auto state = job_state_from_string(text)) return *state;
  return std::unexpected(unknown_text(id, "state", text));
}

Result<JobRecord> read_job_row(const sql::Statement& row) {
  JobRecord job;
  job.id = row.int64_at(0);
  const std::optional<JobKind> kind = job_kind_from_string(row.text_at(1));
  if (!kind) return std::unexpected(unknown_text(job.id, "kind", row.text_at(1)));
  auto state = state_of(job.id, row.text_at(2));
  if (!state) return std::unexpected(state.error());
  job.kind = *kind;
  job.state = *state;
  job.log_id = row.optional_int64_at(3);
  job.payload = row.text_at(4);
  job.attempts = static_cast<int>(row.int64_at(5));
  job.max_attempts = static_cast<int>(row.int64_at(6));
  job.error = row.optional_text_at(7);
  job.progress = JobProgress{row.int64_at(8),  row.int64_at(9),           row.int64_at(10),
                             row.int64_at(15), row.optional_int64_at(16), row.optional_int64_at(17)};
  job.created_at = row.text_at(11);
  job.started_at = row.optional_text_at(12);
  job.finished_at = row.optional_text_at(13);
  job.lease_expires_at = row.optional_text_at(14);
  job.parent_id = row.optional_int64_at(18);
  return job;
}

// Conflict unless the job is running; NotFound for an unknown id.
Result<void> require_running(sql::Connection& db, std::int64_t id, std::string_view action) {
  auto text = sql::query_one(db, "SELECT state FROM jobs WHERE id = ?1", sql::text_column, not_found("job", id), id);
  if (!text) return std::unexpected(text.error());
  auto state = state_of(id, *text);
  if (!state) return std::unexpected(state.error());
  if (*state == JobState::Running) return {};
  return std::unexpected(error(Kind::Conflict, "cannot " + std::string(action) + " job " + std::to_string(id) +
                                                   ": it is " + std::string(to_string(*state)) + ", not running"));
}

Result<void> check_counts(std::initializer_list<std::int64_t> counts) {
  for (std::int64_t count : counts) {
    if (count < 0) return std::unexpected(error(Kind::Invalid, "job progress counts must not be negative"));
  }
  return {};
}

// Conflict when a batch's cursor is already at or past log_id.
Result<void> require_before_cursor(sql::Connection& db, std::int64_t job_id, std::int64_t log_id) {
  auto cursor = sql::query_one(
      db, "SELECT progress_cursor FROM jobs WHERE id = ?1",
      [](const sql::Statement& row) { return row.optional_int64_at(0); }, not_found("job", job_id), job_id);
  if (!cursor) return std::unexpected(cursor.error());
  if (!*cursor || log_id > **cursor) return {};
  return std::unexpected(error(Kind::Conflict, "job " + std::to_string(job_id) + " is already past log " +
                                                   std::to_string(log_id) + " (cursor at log " +
                                                   std::to_string(**cursor) + ")"));
}

JobProgress read_progress_row(const sql::Statement& row) {
  return JobProgress{row.int64_at(0),          row.int64_at(1),         row.int64_at(2),
                     row.int64_at(3),          row.optional_int64_at(4), row.optional_int64_at(5)};
}

// The columns read_progress_row reads, in its order.
constexpr std::string_view kProgressColumns =
    "progress_done, progress_total, progress_failed, progress_skipped, progress_cursor, progress_through";

// Invalid for a Skipped step with a result, or for steps out of ascending log order.
Result<void> check_steps(std::span<const BatchStep> steps) {
  for (std::size_t i = 0; i < steps.size(); ++i) {
    if (steps[i].kind == BatchStepKind::Skipped && steps[i].result) {
      return std::unexpected(error(Kind::Invalid, "a skipped log has no result to save"));
    }
    if (i > 0 && steps[i].log_id <= steps[i - 1].log_id) {
      return std::unexpected(error(Kind::Invalid, "batch steps must be in ascending log order"));
    }
  }
  return {};
}

// PostgreSQL, where servers share the queue: one statement takes the oldest
// queued job that no other claim holds (FOR UPDATE SKIP LOCKED), without the
// writer lock, so that claims of many workers never wait for each other. The
// schema's CHECK on kind is enforced by the server there, so no unknown kind
// can be met.
Result<std::optional<JobRecord>> claim_skipping_locked(sql::Connection& db, std::chrono::seconds lease) {
  return sql::query_optional(
      db,
      returning_job("UPDATE jobs SET state = 'running', attempts = attempts + 1, started_at = ?1, "
                    "lease_expires_at = ?2, error = NULL WHERE state = 'queued' AND id = (SELECT id FROM jobs "
                    "WHERE state = 'queued' ORDER BY created_at, id LIMIT 1 FOR UPDATE SKIP LOCKED)"),
      read_job_row, codec::now_text(), codec::lease_end(lease));
}

// Adds a part's change of counts to the batch job it belongs to, if any
// (split_batch_job), inside the caller's transaction.
Result<void> add_to_parent(sql::Connection& db, std::int64_t part_id, const JobProgress& change) {
  return sql::execute(db,
                      "UPDATE jobs SET progress_done = progress_done + ?2, progress_total = progress_total + ?3, "
                      "progress_failed = progress_failed + ?4, progress_skipped = progress_skipped + ?5 "
                      "WHERE id = (SELECT parent_id FROM jobs WHERE id = ?1)",
                      part_id, change.done, change.total, change.failed, change.skipped);
}

JobProgress difference(const JobProgress& after, const JobProgress& before) {
  return JobProgress{after.done - before.done, after.total - before.total, after.failed - before.failed,
                     after.skipped - before.skipped};
}

// Invalid unless there are parts, each with a through, in ascending log order.
Result<void> check_parts(std::span<const JobProgress> parts) {
  if (parts.empty()) return std::unexpected(error(Kind::Invalid, "a batch is split into one part or more"));
  for (std::size_t i = 0; i < parts.size(); ++i) {
    if (!parts[i].through) return std::unexpected(error(Kind::Invalid, "every part of a batch names its last log"));
    const bool after_previous = i == 0 || (parts[i].cursor && *parts[i].cursor >= *parts[i - 1].through);
    if (!after_previous || (parts[i].cursor && *parts[i].cursor >= *parts[i].through)) {
      return std::unexpected(error(Kind::Invalid, "the parts of a batch must cover ascending, disjoint log ranges"));
    }
  }
  return {};
}

Result<JobRecord> insert_part(sql::Connection& db, const JobRecord& parent, const JobProgress& part) {
  return sql::query_one(
      db,
      returning_job("INSERT INTO jobs (kind, state, payload, max_attempts, created_at, parent_id, progress_total, "
                    "progress_cursor, progress_through) VALUES (?1, 'queued', ?2, ?3, ?4, ?5, ?6, ?7, ?8)"),
      read_job_row, error(Kind::Io, "INSERT INTO jobs returned no row"), to_string(JobKind::Reprocess),
      parent.payload, std::int64_t{parent.max_attempts}, codec::now_text(), parent.id, part.total, part.cursor,
      part.through);
}

}  // namespace

JobProgress advanced(JobProgress progress, std::span<const BatchStep> steps) {
  for (const BatchStep& step : steps) {
    progress.cursor = step.log_id;
    if (step.kind == BatchStepKind::Skipped) {
      ++progress.skipped;
    } else {
      ++progress.done;
      if (step.kind == BatchStepKind::Failed) ++progress.failed;
    }
  }
  return progress;
}

std::string_view to_string(JobKind kind) { return kind == JobKind::Analyze ? "analyze" : "reprocess"; }

std::string_view to_string(JobState state) {
  switch (state) {
    case JobState::Queued: return "queued";
    case JobState::Running: return "running";
    case JobState::Succeeded: return "succeeded";
    case JobState::Failed: return "failed";
  }
  return "queued";
}

std::optional<JobKind> job_kind_from_string(std::string_view text) {
  for (JobKind kind : kJobKinds) {
    if (to_string(kind) == text) return kind;
  }
  return std::nullopt;
}

std::optional<JobState> job_state_from_string(std::string_view text) {
  for (JobState state : kJobStates) {
    if (to_string(state) == text) return state;
  }
  return std::nullopt;
}

Result<JobRecord> detail::insert_job(sql::Connection& db, JobKind kind, std::optional<std::int64_t> log_id,
                                     const std::string& payload, int max_attempts) {
  return sql::query_one(db,
                        returning_job("INSERT INTO jobs (kind, state, log_id, payload, max_attempts, created_at) "
                                      "VALUES (?1, 'queued', ?2, ?3, ?4, ?5)"),
                        read_job_row, error(Kind::Io, "INSERT INTO jobs returned no row"), to_string(kind), log_id,
                        payload, std::int64_t{max_attempts}, codec::now_text());
}

Result<JobRecord> Store::create_job(JobKind kind, std::optional<std::int64_t> log_id, const std::string& payload,
                                    int max_attempts) {
  if (max_attempts < 1) {
    return std::unexpected(error(Kind::Invalid, "max_attempts must be at least 1, got " +
                                                    std::to_string(max_attempts)));
  }
  SWINGLAB_LEASE(db);
  SWINGLAB_BEGIN(transaction, db, Immediate);
  if (log_id) SWINGLAB_TRY(detail::require_log(db, *log_id));
  return sql::commit(*transaction, detail::insert_job(db, kind, log_id, payload, max_attempts));
}

Result<std::optional<JobRecord>> Store::claim_next_job(std::chrono::seconds lease) {
  SWINGLAB_LEASE(db);
  if (db.dialect() == sql::Dialect::Postgres) return claim_skipping_locked(db, lease);
  SWINGLAB_BEGIN(transaction, db, Immediate);
  struct Queued {
    std::int64_t id;
    std::string kind;
  };
  for (;;) {
    Result<std::optional<Queued>> next = sql::query_optional(
        db, "SELECT id, kind FROM jobs WHERE state = 'queued' ORDER BY created_at, id LIMIT 1",
        [](const sql::Statement& row) { return Queued{row.int64_at(0), row.text_at(1)}; });
    if (!next) return std::unexpected(next.error());
    if (!*next) return sql::commit(*transaction, Result<std::optional<JobRecord>>(std::nullopt));
    const Queued& job = **next;
    if (job_kind_from_string(job.kind)) {
      return sql::commit(*transaction,
                         sql::query_optional(db,
                                             returning_job("UPDATE jobs SET state = 'running', attempts = attempts + 1, "
                                                           "started_at = ?1, lease_expires_at = ?2, error = NULL "
                                                           "WHERE id = ?3"),
                                             read_job_row, codec::now_text(), codec::lease_end(lease), job.id));
    }
    // A kind no code runs (a file altered past the CHECK constraints): failed
    // here, naming the kind, rather than refused, because a refusal rolls back
    // and every later claim would meet the same job first, stalling the queue.
    // The UPDATE leaves kind alone, so SQLite does not check its CHECK.
    SWINGLAB_TRY(sql::execute(db,
                              "UPDATE jobs SET state = 'failed', finished_at = ?2, lease_expires_at = NULL, "
                              "error = ?3 WHERE id = ?1",
                              job.id, codec::now_text(), unknown_text(job.id, "kind", job.kind).message));
  }
}

Result<JobRecord> Store::finish_job(std::int64_t id, JobOutcome outcome, const std::string& error_text) {
  SWINGLAB_LEASE(db);
  SWINGLAB_BEGIN(transaction, db, Immediate);
  SWINGLAB_TRY(require_running(db, id, "finish"));
  const bool failed = outcome == JobOutcome::Failed;
  return sql::commit(
      *transaction,
      sql::query_one(db,
                     returning_job("UPDATE jobs SET state = ?2, finished_at = ?3, lease_expires_at = NULL, "
                                   "error = ?4 WHERE id = ?1"),
                     read_job_row, not_found("job", id), id,
                     to_string(failed ? JobState::Failed : JobState::Succeeded), codec::now_text(),
                     failed ? std::optional<std::string>(error_text) : std::nullopt));
}

Result<JobRecord> Store::requeue_job(std::int64_t id) {
  SWINGLAB_LEASE(db);
  SWINGLAB_BEGIN(transaction, db, Immediate);
  SWINGLAB_TRY(require_running(db, id, "requeue"));
  return sql::commit(*transaction,
                     sql::query_one(db,
                                    returning_job("UPDATE jobs SET state = 'queued', "
                                                  "attempts = CASE WHEN attempts > 0 THEN attempts - 1 ELSE 0 END, "
                                                  "started_at = NULL, lease_expires_at = NULL WHERE id = ?1"),
                                    read_job_row, not_found("job", id), id));
}

Result<void> Store::update_job_progress(std::int64_t id, std::int64_t done, std::int64_t total,
                                        std::int64_t failed) {
  SWINGLAB_TRY(check_counts({done, total, failed}));
  SWINGLAB_LEASE(db);
  SWINGLAB_BEGIN(transaction, db, Immediate);
  SWINGLAB_TRY(require_running(db, id, "update the progress of"));
  return sql::commit(*transaction, sql::execute(db,
                                                "UPDATE jobs SET progress_done = ?2, progress_total = ?3, "
                                                "progress_failed = ?4 WHERE id = ?1",
                                                id, done, total, failed));
}

Result<void> Store::update_job_progress(std::int64_t id, const JobProgress& progress) {
  SWINGLAB_TRY(check_counts({progress.done, progress.total, progress.failed, progress.skipped}));
  SWINGLAB_LEASE(db);
  SWINGLAB_BEGIN(transaction, db, Immediate);
  SWINGLAB_TRY(require_running(db, id, "update the progress of"));
  const std::string select = "SELECT " + std::string(kProgressColumns) + " FROM jobs WHERE id = ?1";
  auto before = sql::query_one(db, select, read_progress_row, not_found("job", id), id);
  if (!before) return std::unexpected(before.error());
  SWINGLAB_TRY(add_to_parent(db, id, difference(progress, *before)));
  return sql::commit(*transaction,
                     sql::execute(db,
                                  "UPDATE jobs SET progress_done = ?2, progress_total = ?3, progress_failed = ?4, "
                                  "progress_skipped = ?5, progress_cursor = ?6, progress_through = ?7 WHERE id = ?1",
                                  id, progress.done, progress.total, progress.failed, progress.skipped,
                                  progress.cursor, progress.through));
}

Result<JobProgress> Store::record_batch_step(std::int64_t job_id, const BatchStep& step) {
  return record_batch_steps(job_id, std::span<const BatchStep>(&step, 1));
}

Result<JobProgress> Store::record_batch_steps(std::int64_t job_id, std::span<const BatchStep> steps) {
  SWINGLAB_TRY(check_steps(steps));
  SWINGLAB_LEASE(db);
  SWINGLAB_BEGIN(transaction, db, Immediate);
  SWINGLAB_TRY(require_running(db, job_id, "record a log of"));
  if (steps.empty()) {
    const std::string select = "SELECT " + std::string(kProgressColumns) + " FROM jobs WHERE id = ?1";
    return sql::commit(*transaction, sql::query_one(db, select, read_progress_row, not_found("job", job_id), job_id));
  }
  SWINGLAB_TRY(require_before_cursor(db, job_id, steps.front().log_id));
  SWINGLAB_TRY(detail::upsert_step_results(db, steps));
  const JobProgress counts = advanced({}, steps);
  SWINGLAB_TRY(add_to_parent(db, job_id, counts));
  const std::string update =
      "UPDATE jobs SET progress_cursor = ?2, progress_done = progress_done + ?3, "
      "progress_failed = progress_failed + ?4, progress_skipped = progress_skipped + ?5 WHERE id = ?1 RETURNING " +
      std::string(kProgressColumns);
  return sql::commit(*transaction,
                     sql::query_one(db, update, read_progress_row,
                                    error(Kind::Io, "recording a batch step returned no row"), job_id,
                                    steps.back().log_id, counts.done, counts.failed, counts.skipped));
}

Result<std::vector<JobRecord>> Store::split_batch_job(std::int64_t id, std::span<const JobProgress> parts) {
  SWINGLAB_TRY(check_parts(parts));
  SWINGLAB_LEASE(db);
  SWINGLAB_BEGIN(transaction, db, Immediate);
  SWINGLAB_TRY(require_running(db, id, "split"));
  auto split_before = sql::query_one(db, "SELECT count(*) FROM jobs WHERE parent_id = ?1", sql::int64_column,
                                     error(Kind::Io, "SELECT count(*) returned no row"), id);
  if (!split_before) return std::unexpected(split_before.error());
  if (*split_before > 0) {
    return std::unexpected(error(Kind::Conflict, "job " + std::to_string(id) + " was split into parts before"));
  }
  auto parent = sql::query_one(db, select_jobs("WHERE id = ?1"), read_job_row, not_found("job", id), id);
  if (!parent) return std::unexpected(parent.error());
  std::vector<JobRecord> out;
  std::int64_t total = 0;
  for (const JobProgress& part : parts) {
    auto inserted = insert_part(db, *parent, part);
    if (!inserted) return std::unexpected(inserted.error());
    out.push_back(std::move(*inserted));
    total += part.total;
  }
  SWINGLAB_TRY(sql::execute(db,
                            "UPDATE jobs SET progress_done = 0, progress_total = ?2, progress_failed = 0, "
                            "progress_skipped = 0, progress_cursor = NULL, progress_through = ?3 WHERE id = ?1",
                            id, total, parts.back().through));
  return sql::commit(*transaction, Result<std::vector<JobRecord>>(std::move(out)));
}

Result<std::vector<JobRecord>> Store::batch_parts(std::int64_t id) {
  SWINGLAB_LEASE(db);
  return sql::query_all(db, select_jobs("WHERE parent_id = ?1 ORDER BY id"), read_job_row, id);
}

Result<void> Store::extend_job_lease(std::int64_t id, std::chrono::seconds lease) {
  SWINGLAB_LEASE(db);
  SWINGLAB_BEGIN(transaction, db, Immediate);
  SWINGLAB_TRY(require_running(db, id, "extend the lease of"));
  return sql::commit(*transaction, sql::execute(db, "UPDATE jobs SET lease_expires_at = ?2 WHERE id = ?1", id,
                                                codec::lease_end(lease)));
}

Result<StaleJobRecovery> Store::recover_stale_jobs(std::chrono::system_clock::time_point now) {
  const std::string now_text = format_timestamp(now);
  SWINGLAB_LEASE(db);
  SWINGLAB_BEGIN(transaction, db, Immediate);
  StaleJobRecovery recovery;
  // Out of attempts first, so that the requeue below only sees jobs with
  // attempts left.
  SWINGLAB_TRY(sql::execute(db,
                            "UPDATE jobs SET state = 'failed', finished_at = ?1, "
                            "error = 'abandoned while running (lease expired ' || lease_expires_at || ') after ' || "
                            "attempts || ' of ' || max_attempts || ' attempts', lease_expires_at = NULL "
                            "WHERE state = 'running' AND lease_expires_at < ?1 AND attempts >= max_attempts",
                            now_text));
  recovery.failed = db.changes();
  SWINGLAB_TRY(sql::execute(db,
                            "UPDATE jobs SET state = 'queued', started_at = NULL, lease_expires_at = NULL "
                            "WHERE state = 'running' AND lease_expires_at < ?1",
                            now_text));
  recovery.requeued = db.changes();
  SWINGLAB_TRY(transaction->commit());
  return recovery;
}

Result<JobRecord> Store::get_job(std::int64_t id) {
  SWINGLAB_LEASE(db);
  return sql::query_one(db, select_jobs("WHERE id = ?1"), read_job_row, not_found("job", id), id);
}

Result<std::optional<JobRecord>> Store::latest_job_for_log(std::int64_t log_id) {
  SWINGLAB_LEASE(db);
  return sql::query_optional(db, select_jobs("WHERE log_id = ?1 ORDER BY created_at DESC, id DESC LIMIT 1"),
                             read_job_row, log_id);
}

Result<JobPage> Store::list_jobs(std::optional<JobState> state, const Page& page) {
  SWINGLAB_TRY(detail::check_page(page));
  SWINGLAB_LEASE(db);
  SWINGLAB_BEGIN(transaction, db, Deferred);
  // ?1 IS NULL selects every state (the CAST names the parameter's type,
  // which PostgreSQL cannot infer from IS NULL).
  const std::optional<std::string> state_text =
      state ? std::optional<std::string>(std::string(to_string(*state))) : std::nullopt;
  auto total = sql::query_one(db, "SELECT count(*) FROM jobs WHERE CAST(?1 AS TEXT) IS NULL OR state = ?1", sql::int64_column,
                              error(Kind::Io, "SELECT count(*) returned no row"), state_text);
  if (!total) return std::unexpected(total.error());
  auto rows = sql::query_all(
      db, select_jobs("WHERE CAST(?1 AS TEXT) IS NULL OR state = ?1 ORDER BY created_at DESC, id DESC LIMIT ?2 OFFSET ?3"),
      read_job_row, state_text, page.limit, page.offset);
  if (!rows) return std::unexpected(rows.error());
  return JobPage{std::move(*rows), *total};
}

Result<JobCounts> Store::count_jobs_by_state() {
  SWINGLAB_LEASE(db);
  struct StateCount {
    std::string state;
    std::int64_t count;
    std::int64_t first_id;  // names a job in an unknown state
  };
  auto rows = sql::query_all(db, "SELECT state, count(*), min(id) FROM jobs GROUP BY state",
                             [](const sql::Statement& row) {
                               return StateCount{row.text_at(0), row.int64_at(1), row.int64_at(2)};
                             });
  if (!rows) return std::unexpected(rows.error());
  JobCounts counts;
  for (const StateCount& row : *rows) {
    auto state = state_of(row.first_id, row.state);
    if (!state) return std::unexpected(state.error());
    switch (*state) {
      case JobState::Queued: counts.queued = row.count; break;
      case JobState::Running: counts.running = row.count; break;
      case JobState::Succeeded: counts.succeeded = row.count; break;
      case JobState::Failed: counts.failed = row.count; break;
    }
  }
  return counts;
}

}  // namespace swinglab::storage
