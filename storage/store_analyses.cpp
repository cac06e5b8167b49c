// Store: analysis results, one row per (log, analysis version, parameters),
// with a revision that rises each time the row is replaced.
#include "storage/store.hpp"

#include "storage/codec.hpp"
#include "storage/store_impl.hpp"

#include <span>
#include <utility>

namespace swinglab::storage {
namespace {

using Kind = StorageError::Kind;

constexpr const char* kAnalysisColumns =
    "id, log_id, analysis_version, parameters_key, result, created_at, revision";
// The same row with an empty result: the result is never read from the file.
constexpr const char* kAnalysisStampColumns =
    "id, log_id, analysis_version, parameters_key, '', created_at, revision";

AnalysisRecord read_analysis_row(const sql::Statement& row) {
  return AnalysisRecord{row.int64_at(0), row.int64_at(1), row.text_at(2), row.text_at(3),
                        row.text_at(4),  row.text_at(5),  row.int64_at(6)};
}

std::string select_analyses(const char* columns, const char* rest) {
  return std::string("SELECT ") + columns + " FROM analyses WHERE " + rest;
}

// Conflict naming the revision the row has moved on to, or NotFound when it is gone.
StorageError stale_revision(sql::Connection& db, std::int64_t analysis_id, std::int64_t revision) {
  auto current = sql::query_one(db, "SELECT revision FROM analyses WHERE id = ?1", sql::int64_column,
                                sql::not_found("analysis", analysis_id), analysis_id);
  if (!current) return current.error();
  return sql::error(Kind::Conflict, "analysis " + std::to_string(analysis_id) + " is at revision " +
                                        std::to_string(*current) + ", not " + std::to_string(revision));
}

// One statement, so one snapshot without BEGIN and COMMIT (the read of every
// cached GET): the anchor row always comes back, with the analysis' columns
// NULL when there is none and the log's existence in the last column.
Result<std::optional<AnalysisRecord>> latest_of_version(sql::Connection& db, std::int64_t log_id,
                                                        const std::string& analysis_version, const char* columns) {
  const std::string text =
      "SELECT found.*, EXISTS (SELECT 1 FROM logs WHERE id = ?1) FROM (SELECT 0) AS anchor LEFT JOIN (" +
      select_analyses(columns, "log_id = ?1 AND analysis_version = ?2 ORDER BY created_at DESC, id DESC LIMIT 1") +
      ") AS found ON TRUE";
  constexpr int kLogExists = 7;  // after the seven columns of an analysis row
  const auto read = [log_id](const sql::Statement& row) -> Result<std::optional<AnalysisRecord>> {
    if (row.int64_at(kLogExists) == 0) return std::unexpected(sql::not_found("log", log_id));
    if (row.is_null(0)) return std::nullopt;
    return read_analysis_row(row);
  };
  return sql::query_one(db, text, read, sql::error(Kind::Io, "reading the latest analysis returned no row"), log_id,
                        analysis_version);
}

}  // namespace

Result<AnalysisRecord> detail::upsert_analysis(sql::Connection& db, std::int64_t log_id,
                                               const NewAnalysis& analysis) {
  SWINGLAB_TRY(require_log(db, log_id));
  return sql::query_one(
      db,
      std::string("INSERT INTO analyses (log_id, analysis_version, parameters_key, result, created_at) "
                  "VALUES (?1, ?2, ?3, ?4, ?5) "
                  "ON CONFLICT (log_id, analysis_version, parameters_key) "
                  "DO UPDATE SET result = excluded.result, created_at = excluded.created_at, "
                  "revision = analyses.revision + 1 RETURNING ") +
          kAnalysisColumns,
      read_analysis_row, sql::error(Kind::Io, "saving an analysis returned no row"), log_id,
      analysis.analysis_version, analysis.parameters_key, analysis.result, codec::now_text());
}

Result<void> detail::upsert_step_results(sql::Connection& db, std::span<const BatchStep> steps) {
  for (const BatchStep& step : steps) {
    if (!step.result) continue;
    auto saved = upsert_analysis(db, step.log_id, *step.result);
    if (!saved) return std::unexpected(saved.error());
  }
  return {};
}

Result<std::vector<AnalysisRecord>> detail::analyses_of_log(sql::Connection& db, std::int64_t log_id) {
  return sql::query_all(db, select_analyses(kAnalysisColumns, "log_id = ?1 ORDER BY id"), read_analysis_row, log_id);
}

Result<void> detail::insert_analysis_copy(sql::Connection& db, const AnalysisRecord& analysis) {
  return sql::execute(db,
                      std::string("INSERT INTO analyses (") + kAnalysisColumns +
                          ") VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)",
                      analysis.id, analysis.log_id, analysis.analysis_version, analysis.parameters_key,
                      analysis.result, analysis.created_at, analysis.revision);
}

Result<void> Store::save_batch_results(std::span<const BatchStep> steps) {
  SWINGLAB_LEASE(db);
  SWINGLAB_BEGIN(transaction, db, Immediate);
  SWINGLAB_TRY(detail::upsert_step_results(db, steps));
  return transaction->commit();
}

Result<AnalysisRecord> Store::save_analysis(std::int64_t log_id, const std::string& analysis_version,
                                            const std::string& parameters_key, const std::string& result) {
  SWINGLAB_LEASE(db);
  SWINGLAB_BEGIN(transaction, db, Immediate);
  return sql::commit(*transaction,
                     detail::upsert_analysis(db, log_id, NewAnalysis{analysis_version, parameters_key, result}));
}

Result<AnalysisRecord> Store::replace_analysis_result(std::int64_t analysis_id, std::int64_t revision,
                                                      const std::string& result) {
  SWINGLAB_LEASE(db);
  SWINGLAB_BEGIN(transaction, db, Immediate);
  auto saved = sql::query_optional(db,
                                   std::string("UPDATE analyses SET result = ?3, revision = revision + 1 "
                                               "WHERE id = ?1 AND revision = ?2 RETURNING ") +
                                       kAnalysisColumns,
                                   read_analysis_row, analysis_id, revision, result);
  if (!saved) return std::unexpected(saved.error());
  if (!*saved) return std::unexpected(stale_revision(db, analysis_id, revision));
  return sql::commit(*transaction, Result<AnalysisRecord>(std::move(**saved)));
}

Result<std::optional<AnalysisRecord>> Store::find_analysis(std::int64_t log_id,
                                                           const std::string& analysis_version,
                                                           const std::string& parameters_key) {
  SWINGLAB_LEASE(db);
  SWINGLAB_BEGIN(transaction, db, Deferred);
  SWINGLAB_TRY(detail::require_log(db, log_id));
  return sql::query_optional(
      db, select_analyses(kAnalysisColumns, "log_id = ?1 AND analysis_version = ?2 AND parameters_key = ?3"),
      read_analysis_row, log_id, analysis_version, parameters_key);
}

Result<std::optional<AnalysisRecord>> Store::latest_analysis(std::int64_t log_id,
                                                             const std::string& analysis_version) {
  SWINGLAB_LEASE(db);
  return latest_of_version(db, log_id, analysis_version, kAnalysisColumns);
}

Result<std::optional<AnalysisRecord>> Store::latest_analysis_stamp(std::int64_t log_id,
                                                                   const std::string& analysis_version,
                                                                   Acquire acquire) {
  auto lease = acquire == Acquire::IdleOnly ? impl_->acquire_idle() : impl_->acquire();
  if (!lease) return std::unexpected(lease.error());
  return latest_of_version(**lease, log_id, analysis_version, kAnalysisStampColumns);
}

Result<std::optional<AnalysisRecord>> Store::latest_analysis_any_version(std::int64_t log_id) {
  SWINGLAB_LEASE(db);
  SWINGLAB_BEGIN(transaction, db, Deferred);
  SWINGLAB_TRY(detail::require_log(db, log_id));
  return sql::query_optional(
      db, select_analyses(kAnalysisColumns, "log_id = ?1 ORDER BY created_at DESC, id DESC LIMIT 1"),
      read_analysis_row, log_id);
}

}  // namespace swinglab::storage
