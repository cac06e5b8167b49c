// Internal to the Store sources: the connection pool behind Store::Impl, and
// the row readers and writers that more than one table family uses.
#pragma once

#include "storage/query.hpp"
#include "storage/database.hpp"
#include "storage/store.hpp"

#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace swinglab::storage {

struct Store::Impl {
  std::string path;
  std::size_t max_connections = 1;
  std::mutex mutex;
  std::condition_variable returned;
  std::vector<std::unique_ptr<sql::Connection>> idle;
  std::size_t open_count = 0;
  std::chrono::milliseconds busy_timeout = kBusyTimeout;

  // A connection borrowed by one thread; goes back to the pool on destruction.
  class Lease {
   public:
    Lease(Impl* pool, std::unique_ptr<sql::Connection> connection)
        : pool_(pool), connection_(std::move(connection)) {}
    Lease(Lease&&) noexcept = default;
    Lease& operator=(Lease&&) = delete;
    ~Lease() {
      if (connection_) pool_->give_back(std::move(connection_));
    }
    sql::Connection& operator*() const { return *connection_; }
    sql::Connection* operator->() const { return connection_.get(); }

   private:
    Impl* pool_;
    std::unique_ptr<sql::Connection> connection_;
  };

  // Waits for an idle connection, or opens a new one while under the limit.
  Result<Lease> acquire();
  // An idle connection, or Busy at once: neither waits nor opens one.
  Result<Lease> acquire_idle();
  void give_back(std::unique_ptr<sql::Connection> connection);
};

// Borrows a pooled connection named `name` for the rest of the member.
#define SWINGLAB_LEASE(name)                                       \
  auto name##_lease = impl_->acquire();                            \
  if (!name##_lease) return std::unexpected(name##_lease.error()); \
  sql::Connection& name = **name##_lease

// Returns the failure of a Result<void> expression.
#define SWINGLAB_TRY(expression)                     \
  if (auto swinglab_ok = (expression); !swinglab_ok) \
  return std::unexpected(std::move(swinglab_ok).error())

// Opens a transaction named `name`; it rolls back unless committed.
#define SWINGLAB_BEGIN(name, connection, mode)                                \
  auto name = sql::Transaction::begin(connection, sql::Transaction::Mode::mode); \
  if (!name) return std::unexpected(name.error())

namespace detail {

// ---- logs (store_logs.cpp) ----
inline constexpr const char* kLogColumns =
    "id, content_hash, file_name, source_format, unit, device_id, platform, case_label, session_id, "
    "notes, uploaded_at, sample_count, channels, byte_size, column_mapping, time_unit, instance";
// A row of kLogColumns, without its tags.
LogRecord read_log_row(const sql::Statement& row);
// The logs with their tags read in.
Result<std::vector<LogRecord>> with_tags(sql::Connection& db, Result<std::vector<LogRecord>> logs);
// Invalid for a page outside 1..kMaxPageLimit or a negative offset.
Result<void> check_page(const Page& page);
// The log with its tags; NotFound.
Result<LogRecord> log_by_id(sql::Connection& db, std::int64_t id);
// NotFound unless a log has this id.
Result<void> require_log(sql::Connection& db, std::int64_t id);
// The row of logs for a record; returns its id. New: the database picks the
// id; Keep: the record's own id (a copied archive). Fails on a unique-key
// clash: a stored content hash, or with Keep a taken id.
enum class LogId { New, Keep };
Result<std::int64_t> insert_log_row(sql::Connection& db, const LogRecord& record, LogId id);
// The original bytes and one blob per present channel of samples.
Result<void> insert_content(sql::Connection& db, std::int64_t id, std::string_view bytes,
                            const SampleTable& samples, const std::vector<Channel>& channels);
Result<void> insert_tags(sql::Connection& db, std::int64_t log_id, const std::vector<std::string>& tags);
// Store::load_original and Store::load_samples on the caller's connection.
Result<std::string> original_bytes(sql::Connection& db, std::int64_t id);
Result<SampleTable> samples_of(sql::Connection& db, std::int64_t id);

// ---- analyses (store_analyses.cpp) ----
// Inserts or replaces a result inside the caller's transaction. NotFound for
// an unknown log.
Result<AnalysisRecord> upsert_analysis(sql::Connection& db, std::int64_t log_id, const NewAnalysis& analysis);
// Upserts the result of each step that has one, inside the caller's
// transaction. NotFound for a step of an unknown log.
Result<void> upsert_step_results(sql::Connection& db, std::span<const BatchStep> steps);
// Every stored result of the log, ascending id.
Result<std::vector<AnalysisRecord>> analyses_of_log(sql::Connection& db, std::int64_t log_id);
// Inserts a copied row as it is (id, created_at and revision included) inside
// the caller's transaction; fails on a unique-key clash.
Result<void> insert_analysis_copy(sql::Connection& db, const AnalysisRecord& analysis);

// ---- jobs (store_jobs.cpp) ----
// A new queued job inside the caller's transaction.
Result<JobRecord> insert_job(sql::Connection& db, JobKind kind, std::optional<std::int64_t> log_id,
                             const std::string& payload, int max_attempts);

}  // namespace detail
}  // namespace swinglab::storage
