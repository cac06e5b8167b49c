// Store: storing, reading, patching and deleting logs (bytes, samples, tags).
#include "storage/store.hpp"

#include "storage/codec.hpp"
#include "storage/store_impl.hpp"

#include <algorithm>
#include <utility>

namespace swinglab::storage {
namespace {

using Kind = StorageError::Kind;
using sql::error;
using sql::not_found;

std::vector<std::string> normalize_tags(std::vector<std::string> tags) {
  std::sort(tags.begin(), tags.end());
  tags.erase(std::unique(tags.begin(), tags.end()), tags.end());
  return tags;
}

Result<void> check_tags(const std::vector<std::string>& tags) {
  for (const std::string& tag : tags) {
    if (tag.empty()) return std::unexpected(error(Kind::Invalid, "a tag must not be empty"));
  }
  return {};
}

Result<void> check_new_log(const NewLog& log) {
  if (log.bytes.empty()) return std::unexpected(error(Kind::Invalid, "the uploaded file is empty"));
  if (log.bytes.size() > kMaxStoredBytes) {
    return std::unexpected(error(Kind::Invalid, "the file is " + std::to_string(log.bytes.size()) +
                                                    " bytes; the archive keeps files of at most " +
                                                    std::to_string(kMaxStoredBytes) + " bytes"));
  }
  const SampleTable& samples = log.samples;
  if (!samples.has(Channel::mx) || !samples.has(Channel::my)) {
    return std::unexpected(error(Kind::Invalid, "a log needs the samples of both mx and my"));
  }
  const std::size_t count = samples.size();
  for (std::size_t i = 0; i < kChannelCount; ++i) {
    const std::size_t size = samples.channels[i].size();
    if (size != 0 && size != count) {
      return std::unexpected(error(Kind::Invalid, "channel " + std::string(kChannelNames[i]) + " has " +
                                                      std::to_string(size) + " samples, mx has " +
                                                      std::to_string(count)));
    }
  }
  if (auto ok = check_tags(log.metadata.tags); !ok) return ok;
  if (log.uploaded_at && !codec::is_timestamp(*log.uploaded_at)) {
    return std::unexpected(error(Kind::Invalid, "uploaded_at \"" + *log.uploaded_at +
                                                    "\" is not YYYY-MM-DDTHH:MM:SS[.mmm]Z"));
  }
  return {};
}

std::vector<std::string> metadata_differences(const LogMetadata& stored, const LogMetadata& upload) {
  std::vector<std::string> differences;
  auto compare = [&](std::string_view field, const std::string& old_value, const std::string& new_value) {
    if (new_value.empty() || new_value == old_value) return;
    differences.push_back(std::string(field) + ": stored \"" + old_value + "\", upload \"" + new_value + "\"");
  };
  compare("file_name", stored.file_name, upload.file_name);
  compare("source_format", stored.source_format, upload.source_format);
  compare("unit", stored.unit, upload.unit);
  compare("device_id", stored.device_id, upload.device_id);
  compare("platform", stored.platform, upload.platform);
  compare("case_label", stored.case_label, upload.case_label);
  compare("session_id", stored.session_id, upload.session_id);
  compare("notes", stored.notes, upload.notes);
  const std::vector<std::string> tags = normalize_tags(upload.tags);
  if (!tags.empty() && tags != stored.tags) {
    auto list = [](const std::vector<std::string>& values) {
      std::string text = "[";
      for (std::size_t i = 0; i < values.size(); ++i) text += (i ? ", " : "") + values[i];
      return text + "]";
    };
    differences.push_back("tags: stored " + list(stored.tags) + ", upload " + list(tags));
  }
  return differences;
}

// The stored log with that content hash, if any.
Result<std::optional<LogRecord>> log_with_hash(sql::Connection& db, const std::string& hash) {
  auto logs = detail::with_tags(db, sql::query_all(db, std::string("SELECT ") + detail::kLogColumns +
                                                           " FROM logs WHERE content_hash = ?1",
                                                   detail::read_log_row, hash));
  if (!logs) return std::unexpected(logs.error());
  if (logs->empty()) return std::nullopt;
  return std::move(logs->front());
}

// The record a new log will be stored as, before it has an id.
LogRecord new_record(const NewLog& log, std::string hash) {
  LogRecord record;
  record.content_hash = std::move(hash);
  record.metadata = log.metadata;
  record.metadata.tags = normalize_tags(log.metadata.tags);
  record.uploaded_at = log.uploaded_at.value_or(codec::now_text());
  record.sample_count = static_cast<std::int64_t>(log.samples.size());
  for (std::size_t i = 0; i < kChannelCount; ++i) {
    if (!log.samples.channels[i].empty()) record.channels.push_back(static_cast<Channel>(i));
  }
  record.byte_size = static_cast<std::int64_t>(log.bytes.size());
  return record;
}

}  // namespace

namespace detail {

LogRecord read_log_row(const sql::Statement& row) {
  LogRecord log;
  log.id = row.int64_at(0);
  log.content_hash = row.text_at(1);
  log.metadata.file_name = row.text_at(2);
  log.metadata.source_format = row.text_at(3);
  log.metadata.unit = row.text_at(4);
  log.metadata.device_id = row.text_at(5);
  log.metadata.platform = row.text_at(6);
  log.metadata.case_label = row.text_at(7);
  log.metadata.session_id = row.text_at(8);
  log.metadata.notes = row.text_at(9);
  log.uploaded_at = row.text_at(10);
  log.sample_count = row.int64_at(11);
  log.metadata.column_mapping = row.text_at(14);
  log.metadata.time_unit = row.text_at(15);
  if (!row.is_null(16)) log.metadata.instance = row.int64_at(16);
  log.channels = codec::split_channels(row.text_at(12));
  log.byte_size = row.int64_at(13);
  return log;
}

Result<std::vector<LogRecord>> with_tags(sql::Connection& db, Result<std::vector<LogRecord>> logs) {
  if (!logs) return logs;
  for (LogRecord& log : *logs) {
    auto tags = sql::query_all(db, "SELECT tag FROM log_tags WHERE log_id = ?1 ORDER BY tag", sql::text_column,
                               log.id);
    if (!tags) return std::unexpected(tags.error());
    log.metadata.tags = std::move(*tags);
  }
  return logs;
}

Result<void> check_page(const Page& page) {
  if (page.limit < 1 || page.limit > kMaxPageLimit) {
    return std::unexpected(error(Kind::Invalid, "page limit must be between 1 and " +
                                                    std::to_string(kMaxPageLimit) + ", got " +
                                                    std::to_string(page.limit)));
  }
  if (page.offset < 0) {
    return std::unexpected(error(Kind::Invalid, "page offset must not be negative, got " +
                                                    std::to_string(page.offset)));
  }
  return {};
}

Result<void> require_log(sql::Connection& db, std::int64_t id) {
  auto exists = sql::query_optional(db, "SELECT 1 FROM logs WHERE id = ?1", sql::int64_column, id);
  if (!exists) return std::unexpected(exists.error());
  if (!*exists) return std::unexpected(not_found("log", id));
  return {};
}

Result<LogRecord> log_by_id(sql::Connection& db, std::int64_t id) {
  auto logs = detail::with_tags(
      db, sql::query_all(db, std::string("SELECT ") + detail::kLogColumns + " FROM logs WHERE id = ?1",
                         detail::read_log_row, id));
  if (!logs) return std::unexpected(logs.error());
  if (logs->empty()) return std::unexpected(not_found("log", id));
  return std::move(logs->front());
}

Result<void> insert_tags(sql::Connection& db, std::int64_t log_id, const std::vector<std::string>& tags) {
  auto statement = db.prepare("INSERT INTO log_tags (log_id, tag) VALUES (?1, ?2)");
  if (!statement) return std::unexpected(statement.error());
  for (const std::string& tag : tags) {
    statement->reset();
    statement->bind(1, log_id);
    statement->bind(2, std::string_view(tag));
    if (auto ok = statement->run(); !ok) return ok;
  }
  return {};
}

Result<std::int64_t> insert_log_row(sql::Connection& db, const LogRecord& record, LogId id) {
  // ?17 is the id, given only when the record keeps its own.
  constexpr const char* kColumns =
      "content_hash, file_name, source_format, unit, device_id, platform, case_label, session_id, notes, "
      "uploaded_at, sample_count, channels, byte_size, column_mapping, time_unit, instance";
  constexpr const char* kValues = "?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16";
  const bool keep = id == LogId::Keep;
  const std::string text = std::string("INSERT INTO logs (") + (keep ? "id, " : "") + kColumns + ") VALUES (" +
                           (keep ? "?17, " : "") + kValues + ") RETURNING id";
  const LogMetadata& m = record.metadata;
  const std::string channels = codec::join_channels(record.channels);
  const StorageError missing = sql::error(Kind::Io, "INSERT INTO logs returned no row");
  auto insert = [&](const auto&... id_argument) {
    return sql::query_one(db, text, sql::int64_column, missing, record.content_hash, m.file_name, m.source_format,
                          m.unit, m.device_id, m.platform, m.case_label, m.session_id, m.notes, record.uploaded_at,
                          record.sample_count, channels, record.byte_size, m.column_mapping, m.time_unit,
                          m.instance, id_argument...);
  };
  return keep ? insert(record.id) : insert();
}

Result<void> insert_content(sql::Connection& db, std::int64_t id, std::string_view bytes,
                            const SampleTable& samples, const std::vector<Channel>& channels) {
  SWINGLAB_TRY(sql::execute(db, "INSERT INTO log_files (log_id, bytes) VALUES (?1, ?2)", id,
                            sql::Blob{bytes.data(), bytes.size()}));
  auto statement = db.prepare("INSERT INTO log_samples (log_id, channel, data) VALUES (?1, ?2, ?3)");
  if (!statement) return std::unexpected(statement.error());
  for (Channel channel : channels) {
    const std::string blob = codec::encode_doubles(samples[channel]);
    statement->reset();
    statement->bind(1, id);
    statement->bind(2, channel_name(channel));
    statement->bind_blob(3, blob.data(), blob.size());
    SWINGLAB_TRY(statement->run());
  }
  return {};
}

}  // namespace detail

Result<InsertOutcome> Store::insert_log(const NewLog& log) {
  SWINGLAB_TRY(check_new_log(log));
  std::string hash = codec::sha256_hex(log.bytes.view());
  SWINGLAB_LEASE(db);
  SWINGLAB_BEGIN(transaction, db, Immediate);
  auto existing = log_with_hash(db, hash);
  if (!existing) return std::unexpected(existing.error());
  InsertOutcome outcome;
  if (*existing) {
    outcome.metadata_differences = metadata_differences((*existing)->metadata, log.metadata);
    outcome.log = std::move(**existing);
    outcome.duplicate = true;
    return outcome;  // the read-only transaction rolls back
  }

  LogRecord record = new_record(log, std::move(hash));
  auto id = detail::insert_log_row(db, record, detail::LogId::New);
  if (!id) return std::unexpected(id.error());
  record.id = *id;
  SWINGLAB_TRY(detail::insert_content(db, record.id, log.bytes.view(), log.samples, record.channels));
  SWINGLAB_TRY(detail::insert_tags(db, record.id, record.metadata.tags));
  if (log.enqueue_analysis) {
    auto job = detail::insert_job(db, JobKind::Analyze, record.id, log.analysis_payload, kDefaultMaxAttempts);
    if (!job) return std::unexpected(job.error());
    outcome.job = std::move(*job);
  }
  SWINGLAB_TRY(transaction->commit());
  outcome.log = std::move(record);
  return outcome;
}

Result<LogRecord> Store::get_log(std::int64_t id) {
  SWINGLAB_LEASE(db);
  SWINGLAB_BEGIN(transaction, db, Deferred);
  return detail::log_by_id(db, id);
}

Result<LogRecord> Store::update_log_metadata(std::int64_t id, const LogPatch& patch) {
  if (patch.tags) SWINGLAB_TRY(check_tags(*patch.tags));
  SWINGLAB_LEASE(db);
  SWINGLAB_BEGIN(transaction, db, Immediate);
  SWINGLAB_TRY(detail::require_log(db, id));
  // The column names come from this fixed table, never from the caller.
  const std::pair<const char*, const std::optional<std::string>*> fields[] = {
      {"UPDATE logs SET file_name = ?1 WHERE id = ?2", &patch.file_name},
      {"UPDATE logs SET unit = ?1 WHERE id = ?2", &patch.unit},
      {"UPDATE logs SET device_id = ?1 WHERE id = ?2", &patch.device_id},
      {"UPDATE logs SET platform = ?1 WHERE id = ?2", &patch.platform},
      {"UPDATE logs SET case_label = ?1 WHERE id = ?2", &patch.case_label},
      {"UPDATE logs SET session_id = ?1 WHERE id = ?2", &patch.session_id},
      {"UPDATE logs SET notes = ?1 WHERE id = ?2", &patch.notes},
  };
  for (const auto& [text, value] : fields) {
    if (*value) SWINGLAB_TRY(sql::execute(db, text, **value, id));
  }
  if (patch.tags) {
    SWINGLAB_TRY(sql::execute(db, "DELETE FROM log_tags WHERE log_id = ?1", id));
    SWINGLAB_TRY(detail::insert_tags(db, id, normalize_tags(*patch.tags)));
  }
  return sql::commit(*transaction, detail::log_by_id(db, id));
}

Result<void> Store::delete_log(std::int64_t id) {
  SWINGLAB_LEASE(db);
  SWINGLAB_BEGIN(transaction, db, Immediate);
  SWINGLAB_TRY(sql::execute(db, "DELETE FROM logs WHERE id = ?1", id));
  if (db.changes() == 0) return std::unexpected(not_found("log", id));
  return transaction->commit();
}

Result<std::string> detail::original_bytes(sql::Connection& db, std::int64_t id) {
  return sql::query_one(
      db, "SELECT bytes FROM log_files WHERE log_id = ?1", [](const sql::Statement& row) { return row.blob_at(0); },
      not_found("log", id), id);
}

Result<SampleTable> detail::samples_of(sql::Connection& db, std::int64_t id) {
  auto count = sql::query_one(db, "SELECT sample_count FROM logs WHERE id = ?1", sql::int64_column,
                              not_found("log", id), id);
  if (!count) return std::unexpected(count.error());
  const auto expected_bytes = static_cast<std::size_t>(*count) * sizeof(double);
  // Each blob is decoded as it is read, so only one is held as bytes at a time.
  auto read_channel = [&](const sql::Statement& row) -> Result<std::pair<Channel, std::vector<double>>> {
    const std::string name = row.text_at(0);
    const std::optional<Channel> channel = channel_from_name(name);
    const std::string blob = row.blob_at(1);
    if (!channel || blob.size() != expected_bytes) {
      return std::unexpected(error(Kind::Corrupt, "log " + std::to_string(id) + ": channel \"" + name +
                                                      "\" holds " + std::to_string(blob.size()) +
                                                      " bytes, expected " + std::to_string(expected_bytes)));
    }
    return std::pair{*channel, codec::decode_doubles(blob)};
  };
  auto channels = sql::query_all(db, "SELECT channel, data FROM log_samples WHERE log_id = ?1", read_channel, id);
  if (!channels) return std::unexpected(channels.error());
  SampleTable samples;
  for (auto& [channel, values] : *channels) samples[channel] = std::move(values);
  if (!samples.has(Channel::mx) || !samples.has(Channel::my)) {
    return std::unexpected(error(Kind::Corrupt, "log " + std::to_string(id) + " has no mx/my samples"));
  }
  return samples;
}

Result<std::string> Store::load_original(std::int64_t id) {
  SWINGLAB_LEASE(db);
  return detail::original_bytes(db, id);
}

Result<SampleTable> Store::load_samples(std::int64_t id) {
  SWINGLAB_LEASE(db);
  SWINGLAB_BEGIN(transaction, db, Deferred);
  return detail::samples_of(db, id);
}

Result<std::int64_t> Store::count_logs() {
  SWINGLAB_LEASE(db);
  return sql::query_one(db, "SELECT count(*) FROM logs", sql::int64_column,
                        error(Kind::Io, "SELECT count(*) returned no row"));
}

}  // namespace swinglab::storage
