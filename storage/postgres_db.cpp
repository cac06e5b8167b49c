// The PostgreSQL driver; see postgres_db.hpp.
#include "storage/postgres_db.hpp"

#include <libpq-fe.h>

#include <algorithm>
#include <bit>
#include <charconv>
#include <cstring>
#include <utility>
#include <vector>

namespace swinglab::storage::sql {
namespace {

using Kind = StorageError::Kind;

// Type OIDs of the pg_type catalogue that results carry (fixed since 7.x).
constexpr Oid kBoolOid = 16;
constexpr Oid kInt8Oid = 20;
constexpr Oid kInt2Oid = 21;
constexpr Oid kInt4Oid = 23;
constexpr Oid kNumericOid = 1700;
// A parameter sent in binary: only blobs, as raw bytea bytes.
constexpr int kTextFormat = 0;
constexpr int kBinaryFormat = 1;
// Prepared statements kept per connection before the cache starts over:
// searches build their text from the filters given, so it is bounded rather
// than keyed by every combination (the fixed statements number a few dozen).
constexpr std::size_t kMaxPrepared = 256;

// SQLSTATE classes and codes (PostgreSQL manual, appendix A).
Kind kind_of_state(std::string_view state) {
  if (state.starts_with("23")) return Kind::Conflict;  // integrity constraint violation
  if (state == "40001" || state == "40P01" || state == "55P03" || state == "57014") return Kind::Busy;
  if (state == "XX001" || state == "XX002") return Kind::Corrupt;  // data or index corrupted
  return Kind::Io;
}

std::string trimmed(const char* message) {
  std::string text = message != nullptr ? message : "";
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
  return text;
}

StorageError result_error(PGconn* conn, const PGresult* result, std::string_view context) {
  const char* state = result != nullptr ? PQresultErrorField(result, PG_DIAG_SQLSTATE) : nullptr;
  const char* message = result != nullptr ? PQresultErrorMessage(result) : PQerrorMessage(conn);
  const Kind kind = state != nullptr ? kind_of_state(state) : Kind::Io;
  return StorageError{kind, std::string(context) + ": " + trimmed(message)};
}

struct ResultDeleter {
  void operator()(PGresult* result) const { PQclear(result); }
};
using ResultPtr = std::unique_ptr<PGresult, ResultDeleter>;

bool succeeded(const PGresult* result) {
  const ExecStatusType status = PQresultStatus(result);
  return status == PGRES_COMMAND_OK || status == PGRES_TUPLES_OK;
}

template <typename T>
T big_endian(const char* bytes) {
  T value;
  std::memcpy(&value, bytes, sizeof value);
  if constexpr (std::endian::native == std::endian::little) value = std::byteswap(value);
  return value;
}

// An integer-valued numeric in its binary form (sum() of a bigint column):
// ndigits, weight, sign, dscale, then base-10000 digits.
std::int64_t numeric_integer(const char* bytes) {
  constexpr std::uint16_t kNegative = 0x4000;
  const auto digits = big_endian<std::int16_t>(bytes);
  const auto weight = big_endian<std::int16_t>(bytes + 2);
  const auto sign = big_endian<std::uint16_t>(bytes + 4);
  std::int64_t value = 0;
  for (int i = 0; i <= weight; ++i) {
    const std::int64_t digit = i < digits ? big_endian<std::int16_t>(bytes + 8 + 2 * i) : 0;
    value = value * 10000 + digit;
  }
  return sign == kNegative ? -value : value;
}

class PostgresCursor final : public Cursor {
 public:
  PostgresCursor(PostgresConnection& owner, PostgresConnection::Prepared& prepared)
      : owner_(&owner), prepared_(&prepared) {
    ++prepared_->users;
  }
  PostgresCursor(const PostgresCursor&) = delete;
  PostgresCursor& operator=(const PostgresCursor&) = delete;
  ~PostgresCursor() override { --prepared_->users; }

  void bind_int64(int index, std::int64_t value) override { set(index, std::to_string(value), kTextFormat); }
  void bind_text(int index, std::string_view text) override { set(index, std::string(text), kTextFormat); }
  void bind_null(int index) override {
    Param& param = slot(index);
    param = Param{};
    param.null = true;
  }
  void bind_blob(int index, const void* data, std::size_t size) override {
    Param& param = slot(index);
    param = Param{};
    param.borrowed = static_cast<const char*>(data);
    param.size = size;
    param.format = kBinaryFormat;
  }

  Result<bool> step() override {
    if (!result_) {
      if (auto ok = execute(); !ok) return std::unexpected(ok.error());
    }
    ++row_;
    return row_ < PQntuples(result_.get());
  }

  void reset() override {
    result_.reset();
    row_ = -1;
    params_.clear();
  }

  bool is_null(int column) const override { return PQgetisnull(result_.get(), row_, column) != 0; }

  std::int64_t int64_at(int column) const override {
    if (is_null(column)) return 0;
    const char* bytes = PQgetvalue(result_.get(), row_, column);
    switch (PQftype(result_.get(), column)) {
      case kInt8Oid: return big_endian<std::int64_t>(bytes);
      case kInt4Oid: return big_endian<std::int32_t>(bytes);
      case kInt2Oid: return big_endian<std::int16_t>(bytes);
      case kBoolOid: return bytes[0] != 0 ? 1 : 0;
      case kNumericOid: return numeric_integer(bytes);
      default: {
        // Text that holds a number, as SQLite would convert it.
        std::int64_t value = 0;
        const int size = PQgetlength(result_.get(), row_, column);
        std::from_chars(bytes, bytes + size, value);
        return value;
      }
    }
  }

  std::string text_at(int column) const override { return blob_at(column); }

  std::string blob_at(int column) const override {
    if (is_null(column)) return {};
    const auto size = static_cast<std::size_t>(PQgetlength(result_.get(), row_, column));
    return std::string(PQgetvalue(result_.get(), row_, column), size);
  }

 private:
  struct Param {
    std::string owned;
    const char* borrowed = nullptr;
    std::size_t size = 0;
    int format = kTextFormat;
    bool null = false;
  };

  Param& slot(int index) {
    const auto at = static_cast<std::size_t>(index);
    if (params_.size() < at) params_.resize(at);
    return params_[at - 1];
  }

  void set(int index, std::string value, int format) {
    Param& param = slot(index);
    param = Param{};
    param.owned = std::move(value);
    param.format = format;
  }

  Result<void> execute() {
    std::vector<const char*> values(params_.size());
    std::vector<int> lengths(params_.size());
    std::vector<int> formats(params_.size());
    for (std::size_t i = 0; i < params_.size(); ++i) {
      const Param& param = params_[i];
      values[i] = param.null ? nullptr : param.borrowed != nullptr ? param.borrowed : param.owned.c_str();
      lengths[i] = static_cast<int>(param.borrowed != nullptr ? param.size : param.owned.size());
      formats[i] = param.format;
    }
    PGconn* conn = owner_->handle();
    result_.reset(PQexecPrepared(conn, prepared_->name.c_str(), static_cast<int>(params_.size()), values.data(),
                                 lengths.data(), formats.data(), kBinaryFormat));
    if (!result_ || !succeeded(result_.get())) {
      StorageError error = result_error(conn, result_.get(), "running a statement");
      result_.reset();
      return std::unexpected(std::move(error));
    }
    const char* changed = PQcmdTuples(result_.get());
    std::int64_t count = 0;
    std::from_chars(changed, changed + std::strlen(changed), count);
    owner_->set_changes(count);
    row_ = -1;
    return {};
  }

  PostgresConnection* owner_;
  PostgresConnection::Prepared* prepared_;
  std::vector<Param> params_;
  ResultPtr result_;
  int row_ = -1;
};

// Runs one statement without parameters; failures say `text` first.
Result<void> run_simple(PGconn* conn, const std::string& text) {
  ResultPtr result(PQexec(conn, text.c_str()));
  if (result && succeeded(result.get())) return {};
  return std::unexpected(result_error(conn, result.get(), text));
}

void ignore_notice(void*, const char*) {}

}  // namespace

std::string to_postgres_parameters(std::string_view text) {
  std::string out;
  out.reserve(text.size() + 8);
  int highest = 0;
  char quote = 0;  // ' or " while inside quoted text or an identifier
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (quote != 0) {
      out += c;
      if (c == quote) quote = 0;  // a doubled quote reopens at once
      continue;
    }
    if (c == '\'' || c == '"') {
      quote = c;
      out += c;
      continue;
    }
    if (c != '?') {
      out += c;
      continue;
    }
    std::size_t end = i + 1;
    while (end < text.size() && text[end] >= '0' && text[end] <= '9') ++end;
    int number = highest + 1;
    if (end > i + 1) std::from_chars(text.data() + i + 1, text.data() + end, number);
    highest = std::max(highest, number);
    out += '$';
    out += std::to_string(number);
    i = end - 1;
  }
  return out;
}

Result<std::unique_ptr<PostgresConnection>> PostgresConnection::open(const std::string& url,
                                                                    std::chrono::milliseconds busy_timeout) {
  PGconn* conn = PQconnectdb(url.c_str());
  if (conn == nullptr || PQstatus(conn) != CONNECTION_OK) {
    StorageError error{Kind::Io, "connecting to PostgreSQL: " + trimmed(conn != nullptr ? PQerrorMessage(conn)
                                                                                        : "out of memory")};
    PQfinish(conn);
    return std::unexpected(std::move(error));
  }
  std::unique_ptr<PostgresConnection> connection(new PostgresConnection(conn));
  // CREATE … IF NOT EXISTS and friends report NOTICEs; nothing reads them.
  PQsetNoticeProcessor(conn, ignore_notice, nullptr);
  const std::string setup = "SET lock_timeout = " + std::to_string(busy_timeout.count()) +
                            "; SET client_min_messages = warning; SET standard_conforming_strings = on";
  if (auto ok = run_simple(conn, setup); !ok) return std::unexpected(ok.error());
  return connection;
}

PostgresConnection::~PostgresConnection() { PQfinish(conn_); }

bool PostgresConnection::usable() const {
  return PQstatus(conn_) == CONNECTION_OK && PQtransactionStatus(conn_) == PQTRANS_IDLE;
}

Result<Statement> PostgresConnection::prepare(std::string_view text) {
  auto found = prepared_.find(std::string(text));
  if (found == prepared_.end()) {
    if (prepared_.size() >= kMaxPrepared) {
      if (auto ok = evict_one(); !ok) return std::unexpected(ok.error());
    }
    std::string name = "s" + std::to_string(++prepared_count_);
    const std::string translated = to_postgres_parameters(text);
    ResultPtr result(PQprepare(conn_, name.c_str(), translated.c_str(), 0, nullptr));
    if (!result || !succeeded(result.get())) {
      return std::unexpected(result_error(conn_, result.get(), "preparing a statement"));
    }
    found = prepared_.emplace(std::string(text), Prepared{std::move(name)}).first;
  }
  return Statement(std::make_unique<PostgresCursor>(*this, found->second));
}

Result<void> PostgresConnection::evict_one() {
  const auto unused = std::find_if(prepared_.begin(), prepared_.end(),
                                   [](const auto& entry) { return entry.second.users == 0; });
  // Every cached statement in use at once cannot happen with the Store's few
  // live statements per call; the cache then grows past its bound instead.
  if (unused == prepared_.end()) return {};
  if (auto ok = run_simple(conn_, "DEALLOCATE " + unused->second.name); !ok) return ok;
  prepared_.erase(unused);
  return {};
}

Result<void> PostgresConnection::exec(const std::string& script) { return run_simple(conn_, script); }

Result<void> PostgresConnection::begin(TransactionMode mode) {
  if (mode == TransactionMode::Deferred) return run_simple(conn_, "BEGIN ISOLATION LEVEL REPEATABLE READ");
  if (auto ok = run_simple(conn_, "BEGIN"); !ok) return ok;
  return run_simple(conn_, "SELECT pg_advisory_xact_lock(" + std::to_string(kWriterLockKey) + ")");
}

Result<void> PostgresConnection::commit() {
  ResultPtr result(PQexec(conn_, "COMMIT"));
  if (!result || !succeeded(result.get())) return std::unexpected(result_error(conn_, result.get(), "COMMIT"));
  // COMMIT of a transaction that an error aborted answers ROLLBACK.
  if (std::string_view(PQcmdStatus(result.get())) != "COMMIT") {
    return std::unexpected(StorageError{Kind::Io, "COMMIT: the transaction was rolled back after an error"});
  }
  return {};
}

void PostgresConnection::rollback() { (void)run_simple(conn_, "ROLLBACK"); }

}  // namespace swinglab::storage::sql
