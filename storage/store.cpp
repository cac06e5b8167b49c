// Store: the domain functions over the SQLite schema of migrations/, with a
// small connection pool so that HTTP threads and job workers can share it.
#include "storage/store.hpp"

#include "storage/migrations.hpp"
#include "storage/sqlite_db.hpp"

#include <openssl/evp.h>

#include <algorithm>
#include <bit>
#include <condition_variable>
#include <cstring>
#include <ctime>
#include <mutex>
#include <stdexcept>
#include <utility>

namespace swinglab::storage {

using Kind = StorageError::Kind;
using sql::Connection;
using sql::Statement;
using sql::Transaction;

std::string_view to_string(StorageError::Kind kind) {
  switch (kind) {
    case Kind::NotFound: return "not_found";
    case Kind::Conflict: return "conflict";
    case Kind::Busy: return "busy";
    case Kind::Corrupt: return "corrupt";
    case Kind::SchemaTooNew: return "schema_too_new";
    case Kind::Invalid: return "invalid";
    case Kind::Io: return "io";
  }
  return "io";
}

std::string_view to_string(JobKind kind) {
  return kind == JobKind::Analyze ? "analyze" : "reprocess";
}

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
  if (text == "analyze") return JobKind::Analyze;
  if (text == "reprocess") return JobKind::Reprocess;
  return std::nullopt;
}

std::optional<JobState> job_state_from_string(std::string_view text) {
  for (JobState state : {JobState::Queued, JobState::Running, JobState::Succeeded, JobState::Failed}) {
    if (to_string(state) == text) return state;
  }
  return std::nullopt;
}

std::optional<SortField> sort_field_from_string(std::string_view text) {
  if (text == "uploaded_at") return SortField::UploadedAt;
  if (text == "id") return SortField::Id;
  if (text == "file_name") return SortField::FileName;
  if (text == "device_id") return SortField::DeviceId;
  if (text == "case_label") return SortField::CaseLabel;
  if (text == "sample_count") return SortField::SampleCount;
  return std::nullopt;
}

std::string format_timestamp(std::chrono::system_clock::time_point time) {
  const auto millis = std::chrono::floor<std::chrono::milliseconds>(time);
  const auto seconds = std::chrono::floor<std::chrono::seconds>(millis);
  const std::time_t t = std::chrono::system_clock::to_time_t(seconds);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buffer[64];  // generous: the compiler cannot bound tm fields
  const auto ms = (millis - seconds).count();
  std::snprintf(buffer, sizeof buffer, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900,
                tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec, static_cast<int>(ms));
  return buffer;
}

namespace {

StorageError error(Kind kind, std::string message) { return StorageError{kind, std::move(message)}; }

std::string now_text() { return format_timestamp(std::chrono::system_clock::now()); }

// "YYYY-MM-DDTHH:MM:SSZ" or with ".mmm" before the Z: the forms that sort as text.
bool is_timestamp(std::string_view text) {
  constexpr std::string_view kShape = "dddd-dd-ddTdd:dd:dd";
  if (text.size() != kShape.size() + 1 && text.size() != kShape.size() + 5) return false;
  for (std::size_t i = 0; i < kShape.size(); ++i) {
    const bool digit = text[i] >= '0' && text[i] <= '9';
    if (kShape[i] == 'd' ? !digit : text[i] != kShape[i]) return false;
  }
  if (text.size() == kShape.size() + 5) {
    if (text[kShape.size()] != '.') return false;
    for (std::size_t i = kShape.size() + 1; i < kShape.size() + 4; ++i) {
      if (text[i] < '0' || text[i] > '9') return false;
    }
  }
  return text.back() == 'Z';
}

// SHA-256 of the bytes, lower-case hex. OpenSSL failing here means the
// library itself is broken: that is an infrastructure error, so it throws.
std::string sha256_hex(std::string_view bytes) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int length = 0;
  if (EVP_Digest(bytes.data(), bytes.size(), digest, &length, EVP_sha256(), nullptr) != 1) {
    throw std::runtime_error("OpenSSL SHA-256 failed");
  }
  static constexpr char kHex[] = "0123456789abcdef";
  std::string hex;
  hex.reserve(2 * length);
  for (unsigned int i = 0; i < length; ++i) {
    hex.push_back(kHex[digest[i] >> 4]);
    hex.push_back(kHex[digest[i] & 0x0f]);
  }
  return hex;
}

// Sample blobs are little-endian IEEE-754 doubles whatever the host.
std::string encode_doubles(const std::vector<double>& values) {
  std::string out(values.size() * sizeof(double), '\0');
  if constexpr (std::endian::native == std::endian::little) {
    if (!values.empty()) std::memcpy(out.data(), values.data(), out.size());
  } else {
    for (std::size_t i = 0; i < values.size(); ++i) {
      const std::uint64_t bits = std::byteswap(std::bit_cast<std::uint64_t>(values[i]));
      std::memcpy(out.data() + i * sizeof bits, &bits, sizeof bits);
    }
  }
  return out;
}

std::vector<double> decode_doubles(std::string_view blob) {
  std::vector<double> values(blob.size() / sizeof(double));
  if constexpr (std::endian::native == std::endian::little) {
    if (!values.empty()) std::memcpy(values.data(), blob.data(), values.size() * sizeof(double));
  } else {
    for (std::size_t i = 0; i < values.size(); ++i) {
      std::uint64_t bits = 0;
      std::memcpy(&bits, blob.data() + i * sizeof bits, sizeof bits);
      values[i] = std::bit_cast<double>(std::byteswap(bits));
    }
  }
  return values;
}

std::string join_channels(const std::vector<Channel>& channels) {
  std::string text;
  for (Channel channel : channels) {
    if (!text.empty()) text += ',';
    text += channel_name(channel);
  }
  return text;
}

std::vector<Channel> split_channels(std::string_view text) {
  std::vector<Channel> channels;
  while (!text.empty()) {
    const std::size_t comma = text.find(',');
    const std::string_view name = text.substr(0, comma);
    if (auto channel = channel_from_name(name)) channels.push_back(*channel);
    if (comma == std::string_view::npos) break;
    text.remove_prefix(comma + 1);
  }
  return channels;
}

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

Result<void> check_new_log(const NewLog& log) {
  if (log.bytes.empty()) return std::unexpected(error(Kind::Invalid, "the uploaded file is empty"));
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
  if (log.uploaded_at && !is_timestamp(*log.uploaded_at)) {
    return std::unexpected(error(Kind::Invalid, "uploaded_at \"" + *log.uploaded_at +
                                                    "\" is not YYYY-MM-DDTHH:MM:SS[.mmm]Z"));
  }
  return {};
}

constexpr const char* kLogColumns =
    "id, content_hash, file_name, source_format, unit, device_id, platform, case_label, session_id, "
    "notes, uploaded_at, sample_count, channels, byte_size, column_mapping, time_unit, instance";

LogRecord read_log_row(const Statement& row) {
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
  log.channels = split_channels(row.text_at(12));
  log.byte_size = row.int64_at(13);
  return log;
}

Result<void> load_tags(Connection& connection, LogRecord& log) {
  auto statement = connection.prepare("SELECT tag FROM log_tags WHERE log_id = ?1 ORDER BY tag");
  if (!statement) return std::unexpected(statement.error());
  statement->bind(1, log.id);
  while (true) {
    auto row = statement->step();
    if (!row) return std::unexpected(row.error());
    if (!*row) return {};
    log.metadata.tags.push_back(statement->text_at(0));
  }
}

// Runs a query over logs and returns every row with its tags.
Result<std::vector<LogRecord>> collect_logs(Connection& connection, Statement& statement) {
  std::vector<LogRecord> logs;
  while (true) {
    auto row = statement.step();
    if (!row) return std::unexpected(row.error());
    if (!*row) break;
    logs.push_back(read_log_row(statement));
  }
  for (LogRecord& log : logs) {
    if (auto ok = load_tags(connection, log); !ok) return std::unexpected(ok.error());
  }
  return logs;
}

Result<std::optional<LogRecord>> select_log(Connection& connection, std::string_view where,
                                            std::string_view key) {
  auto statement = connection.prepare(std::string("SELECT ") + kLogColumns + " FROM logs WHERE " +
                                      std::string(where));
  if (!statement) return std::unexpected(statement.error());
  statement->bind(1, key);
  auto logs = collect_logs(connection, *statement);
  if (!logs) return std::unexpected(logs.error());
  if (logs->empty()) return std::nullopt;
  return std::move(logs->front());
}

Result<LogRecord> select_log_by_id(Connection& connection, std::int64_t id) {
  auto statement = connection.prepare(std::string("SELECT ") + kLogColumns + " FROM logs WHERE id = ?1");
  if (!statement) return std::unexpected(statement.error());
  statement->bind(1, id);
  auto logs = collect_logs(connection, *statement);
  if (!logs) return std::unexpected(logs.error());
  if (logs->empty()) return std::unexpected(error(Kind::NotFound, "no log with id " + std::to_string(id)));
  return std::move(logs->front());
}

Result<bool> log_exists(Connection& connection, std::int64_t id) {
  auto statement = connection.prepare("SELECT 1 FROM logs WHERE id = ?1");
  if (!statement) return std::unexpected(statement.error());
  statement->bind(1, id);
  return statement->step();
}

Result<void> require_log(Connection& connection, std::int64_t id) {
  auto exists = log_exists(connection, id);
  if (!exists) return std::unexpected(exists.error());
  if (!*exists) return std::unexpected(error(Kind::NotFound, "no log with id " + std::to_string(id)));
  return {};
}

Result<void> insert_tags(Connection& connection, std::int64_t log_id, const std::vector<std::string>& tags) {
  auto statement = connection.prepare("INSERT INTO log_tags (log_id, tag) VALUES (?1, ?2)");
  if (!statement) return std::unexpected(statement.error());
  for (const std::string& tag : tags) {
    statement->reset();
    statement->bind(1, log_id);
    statement->bind(2, std::string_view(tag));
    if (auto ok = statement->run(); !ok) return ok;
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

constexpr const char* kJobColumns =
    "id, kind, state, log_id, payload, attempts, max_attempts, error, progress_done, progress_total, "
    "progress_failed, created_at, started_at, finished_at, lease_expires_at, progress_skipped, "
    "progress_cursor, progress_through";

JobRecord read_job_row(const Statement& row) {
  JobRecord job;
  job.id = row.int64_at(0);
  job.kind = job_kind_from_string(row.text_at(1)).value_or(JobKind::Analyze);
  job.state = job_state_from_string(row.text_at(2)).value_or(JobState::Queued);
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
  return job;
}

// Runs a statement expected to RETURNING/SELECT at most one job.
Result<std::optional<JobRecord>> single_job(Statement& statement) {
  auto row = statement.step();
  if (!row) return std::unexpected(row.error());
  if (!*row) return std::nullopt;
  JobRecord job = read_job_row(statement);
  if (auto rest = statement.run(); !rest) return std::unexpected(rest.error());
  return job;
}

Result<JobRecord> insert_job(Connection& connection, JobKind kind, std::optional<std::int64_t> log_id,
                             const std::string& payload, int max_attempts) {
  auto statement = connection.prepare(
      std::string("INSERT INTO jobs (kind, state, log_id, payload, max_attempts, created_at) "
                  "VALUES (?1, 'queued', ?2, ?3, ?4, ?5) RETURNING ") +
      kJobColumns);
  if (!statement) return std::unexpected(statement.error());
  statement->bind(1, to_string(kind));
  statement->bind(2, log_id);
  statement->bind(3, std::string_view(payload));
  statement->bind(4, static_cast<std::int64_t>(max_attempts));
  statement->bind(5, std::string_view(now_text()));
  auto job = single_job(*statement);
  if (!job) return std::unexpected(job.error());
  if (!*job) return std::unexpected(error(Kind::Io, "INSERT INTO jobs returned no row"));
  return std::move(**job);
}

// The current state of a job, or NotFound.
Result<JobState> job_state(Connection& connection, std::int64_t id) {
  auto statement = connection.prepare("SELECT state FROM jobs WHERE id = ?1");
  if (!statement) return std::unexpected(statement.error());
  statement->bind(1, id);
  auto row = statement->step();
  if (!row) return std::unexpected(row.error());
  if (!*row) return std::unexpected(error(Kind::NotFound, "no job with id " + std::to_string(id)));
  return job_state_from_string(statement->text_at(0)).value_or(JobState::Queued);
}

Result<void> require_running(Connection& connection, std::int64_t id, std::string_view action) {
  auto state = job_state(connection, id);
  if (!state) return std::unexpected(state.error());
  if (*state != JobState::Running) {
    return std::unexpected(error(Kind::Conflict, "cannot " + std::string(action) + " job " +
                                                     std::to_string(id) + ": it is " +
                                                     std::string(to_string(*state)) +
                                                     ", not running"));
  }
  return {};
}

// A job's batch cursor (the last log id it processed), or NotFound.
Result<std::optional<std::int64_t>> job_cursor(Connection& connection, std::int64_t id) {
  auto statement = connection.prepare("SELECT progress_cursor FROM jobs WHERE id = ?1");
  if (!statement) return std::unexpected(statement.error());
  statement->bind(1, id);
  auto row = statement->step();
  if (!row) return std::unexpected(row.error());
  if (!*row) return std::unexpected(error(Kind::NotFound, "no job with id " + std::to_string(id)));
  return statement->optional_int64_at(0);
}

std::string lease_end(std::chrono::seconds lease) {
  return format_timestamp(std::chrono::system_clock::now() + lease);
}

AnalysisRecord read_analysis_row(const Statement& row) {
  return AnalysisRecord{row.int64_at(0), row.int64_at(1), row.text_at(2), row.text_at(3),
                        row.text_at(4),  row.text_at(5),  row.int64_at(6)};
}

constexpr const char* kAnalysisColumns =
    "id, log_id, analysis_version, parameters_key, result, created_at, revision";
// The same row with an empty result: the result is never read from the file.
constexpr const char* kAnalysisStampColumns =
    "id, log_id, analysis_version, parameters_key, '', created_at, revision";

Result<std::optional<AnalysisRecord>> single_analysis(Statement& statement) {
  auto row = statement.step();
  if (!row) return std::unexpected(row.error());
  if (!*row) return std::nullopt;
  return read_analysis_row(statement);
}

// Inserts or replaces a result inside the caller's transaction. NotFound for
// an unknown log.
Result<AnalysisRecord> upsert_analysis(Connection& connection, std::int64_t log_id, const NewAnalysis& analysis) {
  if (auto exists = require_log(connection, log_id); !exists) return std::unexpected(exists.error());
  auto statement = connection.prepare(
      std::string("INSERT INTO analyses (log_id, analysis_version, parameters_key, result, created_at) "
                  "VALUES (?1, ?2, ?3, ?4, ?5) "
                  "ON CONFLICT (log_id, analysis_version, parameters_key) "
                  "DO UPDATE SET result = excluded.result, created_at = excluded.created_at, "
                  "revision = analyses.revision + 1 RETURNING ") +
      kAnalysisColumns);
  if (!statement) return std::unexpected(statement.error());
  statement->bind(1, log_id);
  statement->bind(2, std::string_view(analysis.analysis_version));
  statement->bind(3, std::string_view(analysis.parameters_key));
  statement->bind(4, std::string_view(analysis.result));
  statement->bind(5, std::string_view(now_text()));
  auto saved = single_analysis(*statement);
  if (!saved) return std::unexpected(saved.error());
  if (!*saved) return std::unexpected(error(Kind::Io, "saving an analysis returned no row"));
  if (auto rest = statement->run(); !rest) return std::unexpected(rest.error());
  return std::move(**saved);
}

// WHERE clause and its text parameters for a LogFilter. Only fixed fragments
// enter the SQL; every value is bound.
struct FilterSql {
  std::string where;
  std::vector<std::string> values;
};

std::string like_pattern(std::string_view text) {
  std::string pattern = "%";
  for (char c : text) {
    if (c == '%' || c == '_' || c == '\\') pattern += '\\';
    pattern += c;
  }
  return pattern + "%";
}

FilterSql filter_sql(const LogFilter& filter) {
  FilterSql out;
  std::vector<std::string> clauses;
  auto add = [&](const std::optional<std::string>& value, const char* clause) {
    if (!value) return;
    clauses.emplace_back(clause);
    out.values.push_back(*value);
  };
  add(filter.device, "device_id = ?");
  add(filter.platform, "platform = ?");
  add(filter.case_label, "case_label = ?");
  add(filter.session, "session_id = ?");
  add(filter.tag, "EXISTS (SELECT 1 FROM log_tags WHERE log_tags.log_id = logs.id AND log_tags.tag = ?)");
  add(filter.uploaded_from, "uploaded_at >= ?");
  add(filter.uploaded_to, "uploaded_at < ?");
  if (filter.outcome && filter.analysis_version) {
    // The outcome rule of LogFilter::outcome, in the order it is stated there;
    // a result without a status member is an "ok" one (older documents).
    clauses.emplace_back(
        "coalesce((SELECT coalesce(json_extract(a.result, '$.status'), 'ok') FROM analyses a "
        "WHERE a.log_id = logs.id AND a.analysis_version = ? ORDER BY a.created_at DESC, a.id DESC LIMIT 1), "
        "(SELECT j.state FROM jobs j WHERE j.log_id = logs.id ORDER BY j.created_at DESC, j.id DESC LIMIT 1), "
        "'none') = ?");
    out.values.push_back(*filter.analysis_version);
    out.values.push_back(*filter.outcome);
  }
  if (filter.text) {
    clauses.emplace_back("(file_name LIKE ? ESCAPE '\\' OR notes LIKE ? ESCAPE '\\')");
    out.values.push_back(like_pattern(*filter.text));
    out.values.push_back(like_pattern(*filter.text));
  }
  for (std::size_t i = 0; i < clauses.size(); ++i) {
    out.where += (i == 0 ? " WHERE " : " AND ") + clauses[i];
  }
  return out;
}

void bind_filter(Statement& statement, const FilterSql& filter) {
  for (std::size_t i = 0; i < filter.values.size(); ++i) {
    statement.bind(static_cast<int>(i + 1), std::string_view(filter.values[i]));
  }
}

const char* sort_column(SortField field) {
  switch (field) {
    case SortField::UploadedAt: return "uploaded_at";
    case SortField::Id: return "id";
    case SortField::FileName: return "file_name";
    case SortField::DeviceId: return "device_id";
    case SortField::CaseLabel: return "case_label";
    case SortField::SampleCount: return "sample_count";
  }
  return "id";
}

bool is_memory_path(const std::string& path) { return path.empty() || path == ":memory:"; }

}  // namespace

// ---- connection pool ----------------------------------------------------------

struct Store::Impl {
  std::string path;
  std::size_t max_connections = 1;
  std::mutex mutex;
  std::condition_variable returned;
  std::vector<std::unique_ptr<Connection>> idle;
  std::size_t open_count = 0;
  std::chrono::milliseconds busy_timeout = kBusyTimeout;

  // A connection borrowed by one thread; goes back to the pool on destruction.
  class Lease {
   public:
    Lease(Impl* pool, std::unique_ptr<Connection> connection)
        : pool_(pool), connection_(std::move(connection)) {}
    Lease(Lease&&) noexcept = default;
    Lease& operator=(Lease&&) = delete;
    ~Lease() {
      if (connection_) pool_->give_back(std::move(connection_));
    }
    Connection& operator*() const { return *connection_; }
    Connection* operator->() const { return connection_.get(); }

   private:
    Impl* pool_;
    std::unique_ptr<Connection> connection_;
  };

  // Waits for an idle connection, or opens a new one while under the limit.
  Result<Lease> acquire() {
    std::unique_lock lock(mutex);
    returned.wait(lock, [&] { return !idle.empty() || open_count < max_connections; });
    if (!idle.empty()) {
      std::unique_ptr<Connection> connection = std::move(idle.back());
      idle.pop_back();
      return Lease(this, std::move(connection));
    }
    ++open_count;
    lock.unlock();
    auto connection = Connection::open(path, busy_timeout);
    if (!connection) {
      lock.lock();
      --open_count;
      returned.notify_one();
      return std::unexpected(connection.error());
    }
    return Lease(this, std::move(*connection));
  }

  void give_back(std::unique_ptr<Connection> connection) {
    {
      std::lock_guard lock(mutex);
      idle.push_back(std::move(connection));
    }
    returned.notify_one();
  }
};

#define SWINGLAB_LEASE(name)                                    \
  auto name##_lease = impl_->acquire();                         \
  if (!name##_lease) return std::unexpected(name##_lease.error()); \
  Connection& name = **name##_lease

#define SWINGLAB_TRY(expression)                        \
  if (auto swinglab_ok = (expression); !swinglab_ok) \
    return std::unexpected(std::move(swinglab_ok).error())

#define SWINGLAB_BEGIN(name, connection, mode)                  \
  auto name = Transaction::begin(connection, Transaction::Mode::mode); \
  if (!name) return std::unexpected(name.error())

Store::Store(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Store::Store(Store&&) noexcept = default;
Store& Store::operator=(Store&&) noexcept = default;
Store::~Store() = default;

Result<Store> Store::open(const std::string& path, const OpenOptions& options) {
  auto migrations = validate_migrations(options.migrations);
  if (!migrations) return std::unexpected(migrations.error());
  auto impl = std::make_unique<Impl>();
  impl->path = path.empty() ? ":memory:" : path;
  // Each connection to ":memory:" would be a separate database.
  impl->max_connections = is_memory_path(path) ? 1 : std::max<std::size_t>(1, options.pool_size);
  impl->busy_timeout = options.busy_timeout;
  auto connection = Connection::open(impl->path, impl->busy_timeout);
  if (!connection) return std::unexpected(connection.error());
  auto version = migrate(**connection, *migrations);
  if (!version) return std::unexpected(version.error());
  impl->open_count = 1;
  impl->idle.push_back(std::move(*connection));
  return Store(std::move(impl));
}

Result<int> Store::schema_version() {
  SWINGLAB_LEASE(db);
  auto statement = db.prepare("SELECT coalesce(max(version), 0) FROM schema_version");
  if (!statement) return std::unexpected(statement.error());
  auto row = statement->step();
  if (!row) return std::unexpected(row.error());
  return static_cast<int>(statement->int64_at(0));
}

// ---- logs -------------------------------------------------------------------

Result<InsertOutcome> Store::insert_log(const NewLog& log) {
  SWINGLAB_TRY(check_new_log(log));
  const std::string hash = sha256_hex(log.bytes);
  std::vector<Channel> channels;
  for (std::size_t i = 0; i < kChannelCount; ++i) {
    if (!log.samples.channels[i].empty()) channels.push_back(static_cast<Channel>(i));
  }

  SWINGLAB_LEASE(db);
  SWINGLAB_BEGIN(transaction, db, Immediate);
  auto existing = select_log(db, "content_hash = ?1", hash);
  if (!existing) return std::unexpected(existing.error());
  if (*existing) {
    InsertOutcome outcome;
    outcome.metadata_differences = metadata_differences((*existing)->metadata, log.metadata);
    outcome.log = std::move(**existing);
    outcome.duplicate = true;
    return outcome;  // the read-only transaction rolls back
  }

  LogRecord record;
  record.content_hash = hash;
  record.metadata = log.metadata;
  record.metadata.tags = normalize_tags(log.metadata.tags);
  record.uploaded_at = log.uploaded_at.value_or(now_text());
  record.sample_count = static_cast<std::int64_t>(log.samples.size());
  record.channels = channels;
  record.byte_size = static_cast<std::int64_t>(log.bytes.size());

  auto insert = db.prepare(
      "INSERT INTO logs (content_hash, file_name, source_format, unit, device_id, platform, "
      "case_label, session_id, notes, uploaded_at, sample_count, channels, byte_size, column_mapping, "
      "time_unit, instance) "
      "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16)");
  if (!insert) return std::unexpected(insert.error());
  const LogMetadata& m = record.metadata;
  insert->bind(1, std::string_view(record.content_hash));
  insert->bind(2, std::string_view(m.file_name));
  insert->bind(3, std::string_view(m.source_format));
  insert->bind(4, std::string_view(m.unit));
  insert->bind(5, std::string_view(m.device_id));
  insert->bind(6, std::string_view(m.platform));
  insert->bind(7, std::string_view(m.case_label));
  insert->bind(8, std::string_view(m.session_id));
  insert->bind(9, std::string_view(m.notes));
  insert->bind(10, std::string_view(record.uploaded_at));
  insert->bind(11, record.sample_count);
  insert->bind(12, std::string_view(join_channels(channels)));
  insert->bind(13, record.byte_size);
  insert->bind(14, std::string_view(m.column_mapping));
  insert->bind(15, std::string_view(m.time_unit));
  if (m.instance) {
    insert->bind(16, *m.instance);
  } else {
    insert->bind_null(16);
  }
  SWINGLAB_TRY(insert->run());
  record.id = db.last_insert_rowid();

  auto file = db.prepare("INSERT INTO log_files (log_id, bytes) VALUES (?1, ?2)");
  if (!file) return std::unexpected(file.error());
  file->bind(1, record.id);
  file->bind_blob(2, log.bytes.data(), log.bytes.size());
  SWINGLAB_TRY(file->run());

  auto samples = db.prepare("INSERT INTO log_samples (log_id, channel, data) VALUES (?1, ?2, ?3)");
  if (!samples) return std::unexpected(samples.error());
  for (Channel channel : channels) {
    const std::string blob = encode_doubles(log.samples[channel]);
    samples->reset();
    samples->bind(1, record.id);
    samples->bind(2, channel_name(channel));
    samples->bind_blob(3, blob.data(), blob.size());
    SWINGLAB_TRY(samples->run());
  }
  SWINGLAB_TRY(insert_tags(db, record.id, record.metadata.tags));

  InsertOutcome outcome;
  if (log.enqueue_analysis) {
    auto job = insert_job(db, JobKind::Analyze, record.id, log.analysis_payload, kDefaultMaxAttempts);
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
  return select_log_by_id(db, id);
}

Result<LogPage> Store::find_logs(const LogFilter& filter, const Sort& sort, const Page& page) {
  SWINGLAB_TRY(check_page(page));
  const FilterSql where = filter_sql(filter);
  const char* direction = sort.descending ? " DESC" : " ASC";
  SWINGLAB_LEASE(db);
  SWINGLAB_BEGIN(transaction, db, Deferred);

  auto count = db.prepare("SELECT count(*) FROM logs" + where.where);
  if (!count) return std::unexpected(count.error());
  bind_filter(*count, where);
  auto counted = count->step();
  if (!counted) return std::unexpected(counted.error());
  LogPage result;
  result.total = count->int64_at(0);

  const int limit_index = static_cast<int>(where.values.size()) + 1;
  auto select = db.prepare(std::string("SELECT ") + kLogColumns + " FROM logs" + where.where +
                           " ORDER BY " + sort_column(sort.field) + direction + ", id" + direction +
                           " LIMIT ?" + std::to_string(limit_index) + " OFFSET ?" +
                           std::to_string(limit_index + 1));
  if (!select) return std::unexpected(select.error());
  bind_filter(*select, where);
  select->bind(limit_index, page.limit);
  select->bind(limit_index + 1, page.offset);
  auto rows = collect_logs(db, *select);
  if (!rows) return std::unexpected(rows.error());
  result.rows = std::move(*rows);
  return result;
}

Result<std::vector<std::int64_t>> Store::find_log_ids(const LogFilter& filter) {
  const FilterSql where = filter_sql(filter);
  SWINGLAB_LEASE(db);
  auto select = db.prepare("SELECT id FROM logs" + where.where + " ORDER BY id");
  if (!select) return std::unexpected(select.error());
  bind_filter(*select, where);
  std::vector<std::int64_t> ids;
  while (true) {
    auto row = select->step();
    if (!row) return std::unexpected(row.error());
    if (!*row) return ids;
    ids.push_back(select->int64_at(0));
  }
}

Result<std::vector<LogRecord>> Store::logs_in_session(const std::string& session_id) {
  SWINGLAB_LEASE(db);
  SWINGLAB_BEGIN(transaction, db, Deferred);
  auto select = db.prepare(std::string("SELECT ") + kLogColumns +
                           " FROM logs WHERE session_id = ?1 ORDER BY uploaded_at, id");
  if (!select) return std::unexpected(select.error());
  select->bind(1, std::string_view(session_id));
  return collect_logs(db, *select);
}

Result<std::vector<LogRecord>> Store::logs_of_device(const std::string& device_id) {
  SWINGLAB_LEASE(db);
  SWINGLAB_BEGIN(transaction, db, Deferred);
  auto select = db.prepare(std::string("SELECT ") + kLogColumns +
                           " FROM logs WHERE device_id = ?1 ORDER BY uploaded_at, id");
  if (!select) return std::unexpected(select.error());
  select->bind(1, std::string_view(device_id));
  return collect_logs(db, *select);
}

Result<std::vector<DeviceRecord>> Store::list_devices() {
  SWINGLAB_LEASE(db);
  auto select = db.prepare(
      "SELECT device_id, count(*), min(uploaded_at), max(uploaded_at) FROM logs "
      "WHERE device_id <> '' GROUP BY device_id ORDER BY device_id");
  if (!select) return std::unexpected(select.error());
  std::vector<DeviceRecord> devices;
  while (true) {
    auto row = select->step();
    if (!row) return std::unexpected(row.error());
    if (!*row) return devices;
    devices.push_back({select->text_at(0), select->int64_at(1), select->text_at(2), select->text_at(3)});
  }
}

Result<LogRecord> Store::update_log_metadata(std::int64_t id, const LogPatch& patch) {
  if (patch.tags) SWINGLAB_TRY(check_tags(*patch.tags));
  SWINGLAB_LEASE(db);
  SWINGLAB_BEGIN(transaction, db, Immediate);
  SWINGLAB_TRY(require_log(db, id));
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
    if (!*value) continue;
    auto update = db.prepare(text);
    if (!update) return std::unexpected(update.error());
    update->bind(1, std::string_view(**value));
    update->bind(2, id);
    SWINGLAB_TRY(update->run());
  }
  if (patch.tags) {
    auto clear = db.prepare("DELETE FROM log_tags WHERE log_id = ?1");
    if (!clear) return std::unexpected(clear.error());
    clear->bind(1, id);
    SWINGLAB_TRY(clear->run());
    SWINGLAB_TRY(insert_tags(db, id, normalize_tags(*patch.tags)));
  }
  auto updated = select_log_by_id(db, id);
  if (!updated) return std::unexpected(updated.error());
  SWINGLAB_TRY(transaction->commit());
  return updated;
}

Result<void> Store::delete_log(std::int64_t id) {
  SWINGLAB_LEASE(db);
  SWINGLAB_BEGIN(transaction, db, Immediate);
  auto statement = db.prepare("DELETE FROM logs WHERE id = ?1");
  if (!statement) return std::unexpected(statement.error());
  statement->bind(1, id);
  SWINGLAB_TRY(statement->run());
  if (db.changes() == 0) return std::unexpected(error(Kind::NotFound, "no log with id " + std::to_string(id)));
  return transaction->commit();
}

Result<std::string> Store::load_original(std::int64_t id) {
  SWINGLAB_LEASE(db);
  auto statement = db.prepare("SELECT bytes FROM log_files WHERE log_id = ?1");
  if (!statement) return std::unexpected(statement.error());
  statement->bind(1, id);
  auto row = statement->step();
  if (!row) return std::unexpected(row.error());
  if (!*row) return std::unexpected(error(Kind::NotFound, "no log with id " + std::to_string(id)));
  return statement->blob_at(0);
}

Result<SampleTable> Store::load_samples(std::int64_t id) {
  SWINGLAB_LEASE(db);
  SWINGLAB_BEGIN(transaction, db, Deferred);
  auto count = db.prepare("SELECT sample_count FROM logs WHERE id = ?1");
  if (!count) return std::unexpected(count.error());
  count->bind(1, id);
  auto found = count->step();
  if (!found) return std::unexpected(found.error());
  if (!*found) return std::unexpected(error(Kind::NotFound, "no log with id " + std::to_string(id)));
  const auto expected_bytes = static_cast<std::size_t>(count->int64_at(0)) * sizeof(double);

  auto select = db.prepare("SELECT channel, data FROM log_samples WHERE log_id = ?1");
  if (!select) return std::unexpected(select.error());
  select->bind(1, id);
  SampleTable samples;
  while (true) {
    auto row = select->step();
    if (!row) return std::unexpected(row.error());
    if (!*row) break;
    const std::string name = select->text_at(0);
    const std::optional<Channel> channel = channel_from_name(name);
    const std::string blob = select->blob_at(1);
    if (!channel || blob.size() != expected_bytes) {
      return std::unexpected(error(Kind::Corrupt, "log " + std::to_string(id) + ": channel \"" + name +
                                                      "\" holds " + std::to_string(blob.size()) +
                                                      " bytes, expected " + std::to_string(expected_bytes)));
    }
    samples[*channel] = decode_doubles(blob);
  }
  if (!samples.has(Channel::mx) || !samples.has(Channel::my)) {
    return std::unexpected(error(Kind::Corrupt, "log " + std::to_string(id) + " has no mx/my samples"));
  }
  return samples;
}

Result<std::int64_t> Store::count_logs() {
  SWINGLAB_LEASE(db);
  auto statement = db.prepare("SELECT count(*) FROM logs");
  if (!statement) return std::unexpected(statement.error());
  auto row = statement->step();
  if (!row) return std::unexpected(row.error());
  return statement->int64_at(0);
}

// ---- analyses ---------------------------------------------------------------

Result<AnalysisRecord> Store::save_analysis(std::int64_t log_id, const std::string& analysis_version,
                                            const std::string& parameters_key, const std::string& result) {
  SWINGLAB_LEASE(db);
  SWINGLAB_BEGIN(transaction, db, Immediate);
  auto saved = upsert_analysis(db, log_id, NewAnalysis{analysis_version, parameters_key, result});
  if (!saved) return std::unexpected(saved.error());
  SWINGLAB_TRY(transaction->commit());
  return saved;
}

Result<AnalysisRecord> Store::replace_analysis_result(std::int64_t analysis_id, std::int64_t revision,
                                                      const std::string& result) {
  SWINGLAB_LEASE(db);
  SWINGLAB_BEGIN(transaction, db, Immediate);
  auto statement = db.prepare(std::string("UPDATE analyses SET result = ?3, revision = revision + 1 "
                                          "WHERE id = ?1 AND revision = ?2 RETURNING ") +
                              kAnalysisColumns);
  if (!statement) return std::unexpected(statement.error());
  statement->bind(1, analysis_id);
  statement->bind(2, revision);
  statement->bind(3, std::string_view(result));
  auto saved = single_analysis(*statement);
  if (!saved) return std::unexpected(saved.error());
  if (*saved) {
    SWINGLAB_TRY(statement->run());
    SWINGLAB_TRY(transaction->commit());
    return std::move(**saved);
  }
  auto exists = db.prepare("SELECT revision FROM analyses WHERE id = ?1");
  if (!exists) return std::unexpected(exists.error());
  exists->bind(1, analysis_id);
  auto row = exists->step();
  if (!row) return std::unexpected(row.error());
  if (!*row) return std::unexpected(error(Kind::NotFound, "no analysis with id " + std::to_string(analysis_id)));
  return std::unexpected(error(Kind::Conflict, "analysis " + std::to_string(analysis_id) + " is at revision " +
                                                   std::to_string(exists->int64_at(0)) + ", not " +
                                                   std::to_string(revision)));
}

Result<std::optional<AnalysisRecord>> Store::find_analysis(std::int64_t log_id,
                                                           const std::string& analysis_version,
                                                           const std::string& parameters_key) {
  SWINGLAB_LEASE(db);
  SWINGLAB_BEGIN(transaction, db, Deferred);
  SWINGLAB_TRY(require_log(db, log_id));
  auto statement = db.prepare(std::string("SELECT ") + kAnalysisColumns +
                              " FROM analyses WHERE log_id = ?1 AND analysis_version = ?2 AND "
                              "parameters_key = ?3");
  if (!statement) return std::unexpected(statement.error());
  statement->bind(1, log_id);
  statement->bind(2, std::string_view(analysis_version));
  statement->bind(3, std::string_view(parameters_key));
  return single_analysis(*statement);
}

namespace {

Result<std::optional<AnalysisRecord>> latest_of_version(Connection& db, std::int64_t log_id,
                                                        const std::string& analysis_version, const char* columns) {
  SWINGLAB_BEGIN(transaction, db, Deferred);
  SWINGLAB_TRY(require_log(db, log_id));
  auto statement = db.prepare(std::string("SELECT ") + columns +
                              " FROM analyses WHERE log_id = ?1 AND analysis_version = ?2 "
                              "ORDER BY created_at DESC, id DESC LIMIT 1");
  if (!statement) return std::unexpected(statement.error());
  statement->bind(1, log_id);
  statement->bind(2, std::string_view(analysis_version));
  return single_analysis(*statement);
}

}  // namespace

Result<std::optional<AnalysisRecord>> Store::latest_analysis(std::int64_t log_id,
                                                             const std::string& analysis_version) {
  SWINGLAB_LEASE(db);
  return latest_of_version(db, log_id, analysis_version, kAnalysisColumns);
}

Result<std::optional<AnalysisRecord>> Store::latest_analysis_stamp(std::int64_t log_id,
                                                                   const std::string& analysis_version) {
  SWINGLAB_LEASE(db);
  return latest_of_version(db, log_id, analysis_version, kAnalysisStampColumns);
}

Result<std::optional<AnalysisRecord>> Store::latest_analysis_any_version(std::int64_t log_id) {
  SWINGLAB_LEASE(db);
  SWINGLAB_BEGIN(transaction, db, Deferred);
  SWINGLAB_TRY(require_log(db, log_id));
  auto statement = db.prepare(std::string("SELECT ") + kAnalysisColumns +
                              " FROM analyses WHERE log_id = ?1 ORDER BY created_at DESC, id DESC LIMIT 1");
  if (!statement) return std::unexpected(statement.error());
  statement->bind(1, log_id);
  return single_analysis(*statement);
}

// ---- jobs -------------------------------------------------------------------

Result<JobRecord> Store::create_job(JobKind kind, std::optional<std::int64_t> log_id,
                                    const std::string& payload, int max_attempts) {
  if (max_attempts < 1) {
    return std::unexpected(error(Kind::Invalid, "max_attempts must be at least 1, got " +
                                                    std::to_string(max_attempts)));
  }
  SWINGLAB_LEASE(db);
  SWINGLAB_BEGIN(transaction, db, Immediate);
  if (log_id) SWINGLAB_TRY(require_log(db, *log_id));
  auto job = insert_job(db, kind, log_id, payload, max_attempts);
  if (!job) return std::unexpected(job.error());
  SWINGLAB_TRY(transaction->commit());
  return job;
}

Result<std::optional<JobRecord>> Store::claim_next_job(std::chrono::seconds lease) {
  SWINGLAB_LEASE(db);
  SWINGLAB_BEGIN(transaction, db, Immediate);
  auto statement = db.prepare(
      std::string("UPDATE jobs SET state = 'running', attempts = attempts + 1, started_at = ?1, "
                  "lease_expires_at = ?2, error = NULL "
                  "WHERE id = (SELECT id FROM jobs WHERE state = 'queued' "
                  "ORDER BY created_at, id LIMIT 1) RETURNING ") +
      kJobColumns);
  if (!statement) return std::unexpected(statement.error());
  statement->bind(1, std::string_view(now_text()));
  statement->bind(2, std::string_view(lease_end(lease)));
  auto job = single_job(*statement);
  if (!job) return std::unexpected(job.error());
  SWINGLAB_TRY(transaction->commit());
  return job;
}

Result<JobRecord> Store::finish_job(std::int64_t id, JobOutcome outcome, const std::string& error_text) {
  SWINGLAB_LEASE(db);
  SWINGLAB_BEGIN(transaction, db, Immediate);
  SWINGLAB_TRY(require_running(db, id, "finish"));
  auto statement = db.prepare(std::string("UPDATE jobs SET state = ?2, finished_at = ?3, "
                                          "lease_expires_at = NULL, error = ?4 WHERE id = ?1 RETURNING ") +
                              kJobColumns);
  if (!statement) return std::unexpected(statement.error());
  const bool failed = outcome == JobOutcome::Failed;
  statement->bind(1, id);
  statement->bind(2, to_string(failed ? JobState::Failed : JobState::Succeeded));
  statement->bind(3, std::string_view(now_text()));
  statement->bind(4, failed ? std::optional<std::string>(error_text) : std::nullopt);
  auto job = single_job(*statement);
  if (!job) return std::unexpected(job.error());
  SWINGLAB_TRY(transaction->commit());
  return std::move(**job);
}

Result<JobRecord> Store::requeue_job(std::int64_t id) {
  SWINGLAB_LEASE(db);
  SWINGLAB_BEGIN(transaction, db, Immediate);
  SWINGLAB_TRY(require_running(db, id, "requeue"));
  auto statement = db.prepare(std::string("UPDATE jobs SET state = 'queued', attempts = max(attempts - 1, 0), "
                                          "started_at = NULL, lease_expires_at = NULL "
                                          "WHERE id = ?1 RETURNING ") +
                              kJobColumns);
  if (!statement) return std::unexpected(statement.error());
  statement->bind(1, id);
  auto job = single_job(*statement);
  if (!job) return std::unexpected(job.error());
  SWINGLAB_TRY(transaction->commit());
  return std::move(**job);
}

Result<void> Store::update_job_progress(std::int64_t id, std::int64_t done, std::int64_t total,
                                        std::int64_t failed) {
  if (done < 0 || total < 0 || failed < 0) {
    return std::unexpected(error(Kind::Invalid, "job progress counts must not be negative"));
  }
  SWINGLAB_LEASE(db);
  SWINGLAB_BEGIN(transaction, db, Immediate);
  SWINGLAB_TRY(require_running(db, id, "update the progress of"));
  auto statement = db.prepare(
      "UPDATE jobs SET progress_done = ?2, progress_total = ?3, progress_failed = ?4 WHERE id = ?1");
  if (!statement) return std::unexpected(statement.error());
  statement->bind(1, id);
  statement->bind(2, done);
  statement->bind(3, total);
  statement->bind(4, failed);
  SWINGLAB_TRY(statement->run());
  return transaction->commit();
}

Result<void> Store::update_job_progress(std::int64_t id, const JobProgress& progress) {
  if (progress.done < 0 || progress.total < 0 || progress.failed < 0 || progress.skipped < 0) {
    return std::unexpected(error(Kind::Invalid, "job progress counts must not be negative"));
  }
  SWINGLAB_LEASE(db);
  SWINGLAB_BEGIN(transaction, db, Immediate);
  SWINGLAB_TRY(require_running(db, id, "update the progress of"));
  auto statement = db.prepare(
      "UPDATE jobs SET progress_done = ?2, progress_total = ?3, progress_failed = ?4, progress_skipped = ?5, "
      "progress_cursor = ?6, progress_through = ?7 WHERE id = ?1");
  if (!statement) return std::unexpected(statement.error());
  statement->bind(1, id);
  statement->bind(2, progress.done);
  statement->bind(3, progress.total);
  statement->bind(4, progress.failed);
  statement->bind(5, progress.skipped);
  statement->bind(6, progress.cursor);
  statement->bind(7, progress.through);
  SWINGLAB_TRY(statement->run());
  return transaction->commit();
}

Result<JobProgress> Store::record_batch_step(std::int64_t job_id, const BatchStep& step) {
  if (step.kind == BatchStepKind::Skipped && step.result) {
    return std::unexpected(error(Kind::Invalid, "a skipped log has no result to save"));
  }
  SWINGLAB_LEASE(db);
  SWINGLAB_BEGIN(transaction, db, Immediate);
  SWINGLAB_TRY(require_running(db, job_id, "record a log of"));
  auto cursor = job_cursor(db, job_id);
  if (!cursor) return std::unexpected(cursor.error());
  if (*cursor && step.log_id <= **cursor) {
    return std::unexpected(error(Kind::Conflict, "job " + std::to_string(job_id) + " is already past log " +
                                                     std::to_string(step.log_id) + " (cursor at log " +
                                                     std::to_string(**cursor) + ")"));
  }
  if (step.result) {
    auto saved = upsert_analysis(db, step.log_id, *step.result);
    if (!saved) return std::unexpected(saved.error());
  }
  auto statement = db.prepare(
      "UPDATE jobs SET progress_cursor = ?2, progress_done = progress_done + ?3, "
      "progress_failed = progress_failed + ?4, progress_skipped = progress_skipped + ?5 WHERE id = ?1 "
      "RETURNING progress_done, progress_total, progress_failed, progress_skipped, progress_cursor, "
      "progress_through");
  if (!statement) return std::unexpected(statement.error());
  const bool skipped = step.kind == BatchStepKind::Skipped;
  statement->bind(1, job_id);
  statement->bind(2, step.log_id);
  statement->bind(3, std::int64_t{skipped ? 0 : 1});
  statement->bind(4, std::int64_t{step.kind == BatchStepKind::Failed ? 1 : 0});
  statement->bind(5, std::int64_t{skipped ? 1 : 0});
  auto row = statement->step();
  if (!row) return std::unexpected(row.error());
  if (!*row) return std::unexpected(error(Kind::Io, "recording a batch step returned no row"));
  const JobProgress progress{statement->int64_at(0),          statement->int64_at(1),
                             statement->int64_at(2),          statement->int64_at(3),
                             statement->optional_int64_at(4), statement->optional_int64_at(5)};
  SWINGLAB_TRY(statement->run());
  SWINGLAB_TRY(transaction->commit());
  return progress;
}

Result<void> Store::extend_job_lease(std::int64_t id, std::chrono::seconds lease) {
  SWINGLAB_LEASE(db);
  SWINGLAB_BEGIN(transaction, db, Immediate);
  SWINGLAB_TRY(require_running(db, id, "extend the lease of"));
  auto statement = db.prepare("UPDATE jobs SET lease_expires_at = ?2 WHERE id = ?1");
  if (!statement) return std::unexpected(statement.error());
  statement->bind(1, id);
  statement->bind(2, std::string_view(lease_end(lease)));
  SWINGLAB_TRY(statement->run());
  return transaction->commit();
}

Result<StaleJobRecovery> Store::recover_stale_jobs(std::chrono::system_clock::time_point now) {
  const std::string now_string = format_timestamp(now);
  SWINGLAB_LEASE(db);
  SWINGLAB_BEGIN(transaction, db, Immediate);
  StaleJobRecovery recovery;
  // Out of attempts first, so that the requeue below only sees jobs with
  // attempts left.
  auto fail = db.prepare(
      "UPDATE jobs SET state = 'failed', finished_at = ?1, "
      "error = 'abandoned while running (lease expired ' || lease_expires_at || ') after ' || "
      "attempts || ' of ' || max_attempts || ' attempts', lease_expires_at = NULL "
      "WHERE state = 'running' AND lease_expires_at < ?1 AND attempts >= max_attempts");
  if (!fail) return std::unexpected(fail.error());
  fail->bind(1, std::string_view(now_string));
  SWINGLAB_TRY(fail->run());
  recovery.failed = db.changes();
  auto requeue = db.prepare(
      "UPDATE jobs SET state = 'queued', started_at = NULL, lease_expires_at = NULL "
      "WHERE state = 'running' AND lease_expires_at < ?1");
  if (!requeue) return std::unexpected(requeue.error());
  requeue->bind(1, std::string_view(now_string));
  SWINGLAB_TRY(requeue->run());
  recovery.requeued = db.changes();
  SWINGLAB_TRY(transaction->commit());
  return recovery;
}

Result<JobRecord> Store::get_job(std::int64_t id) {
  SWINGLAB_LEASE(db);
  auto statement = db.prepare(std::string("SELECT ") + kJobColumns + " FROM jobs WHERE id = ?1");
  if (!statement) return std::unexpected(statement.error());
  statement->bind(1, id);
  auto job = single_job(*statement);
  if (!job) return std::unexpected(job.error());
  if (!*job) return std::unexpected(error(Kind::NotFound, "no job with id " + std::to_string(id)));
  return std::move(**job);
}

Result<std::optional<JobRecord>> Store::latest_job_for_log(std::int64_t log_id) {
  SWINGLAB_LEASE(db);
  auto statement = db.prepare(std::string("SELECT ") + kJobColumns +
                              " FROM jobs WHERE log_id = ?1 ORDER BY created_at DESC, id DESC LIMIT 1");
  if (!statement) return std::unexpected(statement.error());
  statement->bind(1, log_id);
  return single_job(*statement);
}

Result<JobPage> Store::list_jobs(std::optional<JobState> state, const Page& page) {
  SWINGLAB_TRY(check_page(page));
  SWINGLAB_LEASE(db);
  SWINGLAB_BEGIN(transaction, db, Deferred);
  // ?1 IS NULL selects every state.
  const std::optional<std::string> state_text =
      state ? std::optional<std::string>(std::string(to_string(*state))) : std::nullopt;
  auto count = db.prepare("SELECT count(*) FROM jobs WHERE ?1 IS NULL OR state = ?1");
  if (!count) return std::unexpected(count.error());
  count->bind(1, state_text);
  auto counted = count->step();
  if (!counted) return std::unexpected(counted.error());
  JobPage result;
  result.total = count->int64_at(0);
  auto select = db.prepare(std::string("SELECT ") + kJobColumns +
                           " FROM jobs WHERE ?1 IS NULL OR state = ?1 "
                           "ORDER BY created_at DESC, id DESC LIMIT ?2 OFFSET ?3");
  if (!select) return std::unexpected(select.error());
  select->bind(1, state_text);
  select->bind(2, page.limit);
  select->bind(3, page.offset);
  while (true) {
    auto row = select->step();
    if (!row) return std::unexpected(row.error());
    if (!*row) return result;
    result.rows.push_back(read_job_row(*select));
  }
}

Result<JobCounts> Store::count_jobs_by_state() {
  SWINGLAB_LEASE(db);
  auto statement = db.prepare("SELECT state, count(*) FROM jobs GROUP BY state");
  if (!statement) return std::unexpected(statement.error());
  JobCounts counts;
  while (true) {
    auto row = statement->step();
    if (!row) return std::unexpected(row.error());
    if (!*row) return counts;
    const std::int64_t n = statement->int64_at(1);
    switch (job_state_from_string(statement->text_at(0)).value_or(JobState::Queued)) {
      case JobState::Queued: counts.queued = n; break;
      case JobState::Running: counts.running = n; break;
      case JobState::Succeeded: counts.succeeded = n; break;
      case JobState::Failed: counts.failed = n; break;
    }
  }
}

}  // namespace swinglab::storage
