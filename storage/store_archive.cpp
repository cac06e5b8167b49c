// Store: a whole archive copied from one database to another (SQLite or
// PostgreSQL, either way), log by log with its ids, bytes, samples and
// analyses kept as they are.
#include "storage/store.hpp"

#include "storage/codec.hpp"
#include "storage/store_impl.hpp"

#include <algorithm>
#include <filesystem>
#include <system_error>
#include <utility>

namespace swinglab::storage {
namespace {

using Kind = StorageError::Kind;
using sql::error;

// Refuses a record whose content does not match its own description, before
// anything is written: a copy must not turn a damaged source into a clean-looking log.
Result<void> check_archived(const ArchivedLog& archived) {
  const LogRecord& log = archived.log;
  const std::string prefix = "log " + std::to_string(log.id) + ": ";
  if (codec::sha256_hex(archived.bytes) != log.content_hash) {
    return std::unexpected(error(Kind::Corrupt, prefix + "the bytes do not hash to " + log.content_hash));
  }
  if (static_cast<std::int64_t>(archived.bytes.size()) != log.byte_size) {
    return std::unexpected(error(Kind::Corrupt, prefix + "holds " + std::to_string(archived.bytes.size()) +
                                                    " bytes, the record says " + std::to_string(log.byte_size)));
  }
  for (std::size_t i = 0; i < kChannelCount; ++i) {
    const auto channel = static_cast<Channel>(i);
    const bool listed = std::find(log.channels.begin(), log.channels.end(), channel) != log.channels.end();
    const auto size = static_cast<std::int64_t>(archived.samples[channel].size());
    if ((listed && size != log.sample_count) || (!listed && size != 0)) {
      return std::unexpected(error(Kind::Corrupt, prefix + "channel " + std::string(kChannelNames[i]) + " has " +
                                                      std::to_string(size) + " samples, the record says " +
                                                      (listed ? std::to_string(log.sample_count) : "none")));
    }
  }
  return {};
}

// PostgreSQL's identity sequences do not move when a row is given its id:
// each is set to the highest id, so that the next generated one is above it.
// SQLite's INTEGER PRIMARY KEY always continues after the highest id.
Result<void> advance_id_sequences(sql::Connection& db) {
  if (db.dialect() != sql::Dialect::Postgres) return {};
  SWINGLAB_TRY(sql::execute(db, "SELECT setval(pg_get_serial_sequence('logs', 'id'), (SELECT max(id) FROM logs))"));
  return sql::execute(db,
                      "SELECT setval(pg_get_serial_sequence('analyses', 'id'), (SELECT max(id) FROM analyses))");
}

// True when the target already holds this log (resume): same id, same hash.
// Conflict when the id holds another log.
Result<bool> already_copied(Store& source, Store& target, std::int64_t id) {
  auto present = target.get_log(id);
  if (!present) {
    if (present.error().kind == Kind::NotFound) return false;
    return std::unexpected(present.error());
  }
  auto original = source.get_log(id);
  if (!original) return std::unexpected(original.error());
  if (original->content_hash == present->content_hash) return true;
  return std::unexpected(error(Kind::Conflict, "log " + std::to_string(id) + " of the target has content hash " +
                                                   present->content_hash + ", the source's has " +
                                                   original->content_hash));
}

// Copies one log, or skips it when a resumed copy finds it in the target.
Result<void> copy_one(Store& source, Store& target, std::int64_t id, bool resume, ArchiveCopyProgress& progress) {
  if (resume) {
    auto present = already_copied(source, target, id);
    if (!present) return std::unexpected(present.error());
    if (*present) {
      ++progress.skipped;
      return {};
    }
  }
  auto archived = source.read_archived_log(id);
  if (!archived) return std::unexpected(archived.error());
  SWINGLAB_TRY(target.write_archived_log(*archived));
  ++progress.copied;
  progress.analyses += static_cast<std::int64_t>(archived->analyses.size());
  return {};
}

Result<void> require_empty(Store& target) {
  auto count = target.count_logs();
  if (!count) return std::unexpected(count.error());
  if (*count == 0) return {};
  return std::unexpected(error(Kind::Conflict, "the target archive already holds " + std::to_string(*count) +
                                                   (*count == 1 ? " log" : " logs") +
                                                   "; an archive is copied only into an empty one"));
}

}  // namespace

Result<ArchivedLog> Store::read_archived_log(std::int64_t id) {
  SWINGLAB_LEASE(db);
  SWINGLAB_BEGIN(transaction, db, Deferred);
  auto log = detail::log_by_id(db, id);
  if (!log) return std::unexpected(log.error());
  ArchivedLog archived;
  archived.log = std::move(*log);
  auto bytes = detail::original_bytes(db, id);
  if (!bytes) return std::unexpected(bytes.error());
  archived.bytes = std::move(*bytes);
  auto samples = detail::samples_of(db, id);
  if (!samples) return std::unexpected(samples.error());
  archived.samples = std::move(*samples);
  auto analyses = detail::analyses_of_log(db, id);
  if (!analyses) return std::unexpected(analyses.error());
  archived.analyses = std::move(*analyses);
  return archived;
}

Result<void> Store::write_archived_log(const ArchivedLog& archived) {
  SWINGLAB_TRY(check_archived(archived));
  const LogRecord& log = archived.log;
  SWINGLAB_LEASE(db);
  SWINGLAB_BEGIN(transaction, db, Immediate);
  auto taken = sql::query_optional(db, "SELECT id FROM logs WHERE id = ?1 OR content_hash = ?2", sql::int64_column,
                                   log.id, log.content_hash);
  if (!taken) return std::unexpected(taken.error());
  if (*taken) {
    return std::unexpected(error(Kind::Conflict, "log " + std::to_string(log.id) +
                                                     ": the target already holds log " + std::to_string(**taken) +
                                                     " with this id or content hash"));
  }
  auto id = detail::insert_log_row(db, log, detail::LogId::Keep);
  if (!id) return std::unexpected(id.error());
  SWINGLAB_TRY(detail::insert_content(db, log.id, archived.bytes, archived.samples, log.channels));
  SWINGLAB_TRY(detail::insert_tags(db, log.id, log.metadata.tags));
  for (AnalysisRecord analysis : archived.analyses) {
    analysis.log_id = log.id;
    SWINGLAB_TRY(detail::insert_analysis_copy(db, analysis));
  }
  SWINGLAB_TRY(advance_id_sequences(db));
  return transaction->commit();
}

bool same_database(const std::string& a, const std::string& b) {
  const bool a_url = is_postgres_url(a);
  if (a_url || is_postgres_url(b)) return a_url && a == b;
  if (a.empty() || b.empty() || a == ":memory:" || b == ":memory:") return false;
  std::error_code failed;
  if (std::filesystem::equivalent(a, b, failed)) return true;
  const auto canonical_a = std::filesystem::weakly_canonical(a, failed);
  if (failed) return a == b;
  const auto canonical_b = std::filesystem::weakly_canonical(b, failed);
  if (failed) return a == b;
  return canonical_a == canonical_b;
}

Result<ArchiveCopyProgress> copy_archive(Store& source, Store& target, const ArchiveCopyOptions& options) {
  if (!options.resume) SWINGLAB_TRY(require_empty(target));
  // Ids only (eight bytes a log): each log's content is read when its turn comes.
  auto ids = source.find_log_ids(LogFilter{});
  if (!ids) return std::unexpected(ids.error());
  ArchiveCopyProgress progress;
  progress.total = static_cast<std::int64_t>(ids->size());
  for (const std::int64_t id : *ids) {
    if (auto ok = copy_one(source, target, id, options.resume, progress); !ok) {
      StorageError failure = std::move(ok).error();
      failure.message = "copying log " + std::to_string(id) + " failed after " + std::to_string(progress.copied) +
                        " logs were copied: " + failure.message;
      return std::unexpected(std::move(failure));
    }
    ++progress.done;
    if (options.on_progress && options.progress_every > 0 && progress.done % options.progress_every == 0) {
      options.on_progress(progress);
    }
  }
  return progress;
}

}  // namespace swinglab::storage
