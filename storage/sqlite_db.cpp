// RAII wrappers over the SQLite C API; see sqlite_db.hpp.
#include "storage/sqlite_db.hpp"

#include <chrono>
#include <thread>
#include <utility>

namespace swinglab::storage::sql {
namespace {

using Kind = StorageError::Kind;

// Switching a new file to WAL needs a moment of exclusive access, and SQLite
// answers BUSY at once instead of using the busy handler; retry for as long
// as a statement would wait.
constexpr std::chrono::milliseconds kJournalModeRetryPause{10};

Kind kind_of(int rc) {
  switch (rc & 0xff) {
    case SQLITE_BUSY:
    case SQLITE_LOCKED:
      return Kind::Busy;
    case SQLITE_CORRUPT:
    case SQLITE_NOTADB:
      return Kind::Corrupt;
    case SQLITE_CONSTRAINT:
      return Kind::Conflict;
    default:
      return Kind::Io;
  }
}

Result<void> run_pragma(Connection& connection, const std::string& text,
                        std::optional<std::string>* value = nullptr) {
  auto statement = connection.prepare(text);
  if (!statement) return std::unexpected(statement.error());
  auto row = statement->step();
  if (!row) return std::unexpected(row.error());
  if (value != nullptr && *row) *value = statement->text_at(0);
  return {};
}

}  // namespace

StorageError error_from(sqlite3* db, int rc, std::string_view context) {
  std::string message(context);
  message += ": ";
  message += db != nullptr ? sqlite3_errmsg(db) : sqlite3_errstr(rc);
  return StorageError{kind_of(rc), std::move(message)};
}

// ---- Statement --------------------------------------------------------------

Statement::Statement(Statement&& other) noexcept
    : db_(other.db_),
      stmt_(std::exchange(other.stmt_, nullptr)),
      bind_rc_(other.bind_rc_),
      owner_(std::exchange(other.owner_, nullptr)),
      cached_(std::move(other.cached_)) {}

Statement::Statement(Connection& owner, StatementMap::node_type cached)
    : db_(owner.handle()), stmt_(cached.mapped()), owner_(&owner), cached_(std::move(cached)) {}

Statement::~Statement() {
  if (stmt_ == nullptr) return;
  if (owner_ == nullptr) {
    sqlite3_finalize(stmt_);
    return;
  }
  // Ends the statement's read (an unfinished SELECT holds one) and drops
  // references to bound blobs before it waits for its next use.
  sqlite3_reset(stmt_);
  sqlite3_clear_bindings(stmt_);
  owner_->give_back(std::move(cached_));
}

void Statement::bind(int index, std::int64_t value) {
  const int rc = sqlite3_bind_int64(stmt_, index, value);
  if (bind_rc_ == SQLITE_OK) bind_rc_ = rc;
}

void Statement::bind(int index, std::string_view text) {
  const int rc = sqlite3_bind_text64(stmt_, index, text.data(), text.size(), SQLITE_TRANSIENT,
                                     SQLITE_UTF8);
  if (bind_rc_ == SQLITE_OK) bind_rc_ = rc;
}

void Statement::bind(int index, const std::optional<std::int64_t>& value) {
  if (value) {
    bind(index, *value);
  } else {
    bind_null(index);
  }
}

void Statement::bind(int index, const std::optional<std::string>& text) {
  if (text) {
    bind(index, std::string_view(*text));
  } else {
    bind_null(index);
  }
}

void Statement::bind_null(int index) {
  const int rc = sqlite3_bind_null(stmt_, index);
  if (bind_rc_ == SQLITE_OK) bind_rc_ = rc;
}

void Statement::bind_blob(int index, const void* data, std::size_t size) {
  // A zero-length blob with a null pointer would bind NULL, not an empty blob.
  static constexpr char kEmpty = 0;
  const int rc = sqlite3_bind_blob64(stmt_, index, size == 0 ? &kEmpty : data, size, SQLITE_STATIC);
  if (bind_rc_ == SQLITE_OK) bind_rc_ = rc;
}

Result<bool> Statement::step() {
  if (bind_rc_ != SQLITE_OK) return std::unexpected(error_from(db_, bind_rc_, "binding a parameter"));
  const int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  return std::unexpected(error_from(db_, rc, "running a statement"));
}

Result<void> Statement::run() {
  while (true) {
    auto row = step();
    if (!row) return std::unexpected(row.error());
    if (!*row) return {};
  }
}

void Statement::reset() {
  sqlite3_reset(stmt_);
  sqlite3_clear_bindings(stmt_);
  bind_rc_ = SQLITE_OK;
}

bool Statement::is_null(int column) const {
  return sqlite3_column_type(stmt_, column) == SQLITE_NULL;
}

std::int64_t Statement::int64_at(int column) const { return sqlite3_column_int64(stmt_, column); }

std::string Statement::text_at(int column) const {
  const auto* text = reinterpret_cast<const char*>(sqlite3_column_text(stmt_, column));
  if (text == nullptr) return {};
  return std::string(text, static_cast<std::size_t>(sqlite3_column_bytes(stmt_, column)));
}

std::optional<std::string> Statement::optional_text_at(int column) const {
  if (is_null(column)) return std::nullopt;
  return text_at(column);
}

std::optional<std::int64_t> Statement::optional_int64_at(int column) const {
  if (is_null(column)) return std::nullopt;
  return int64_at(column);
}

std::string Statement::blob_at(int column) const {
  const void* data = sqlite3_column_blob(stmt_, column);
  const auto size = static_cast<std::size_t>(sqlite3_column_bytes(stmt_, column));
  if (data == nullptr || size == 0) return {};
  return std::string(static_cast<const char*>(data), size);
}

// ---- Connection -------------------------------------------------------------

Result<std::unique_ptr<Connection>> Connection::open(const std::string& path,
                                                     std::chrono::milliseconds busy_timeout) {
  sqlite3* db = nullptr;
  // NOMUTEX: the pool hands each connection to one thread at a time.
  const int flags = SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX;
  const int rc = sqlite3_open_v2(path.c_str(), &db, flags, nullptr);
  if (rc != SQLITE_OK) {
    StorageError error = error_from(db, rc, "opening database \"" + path + "\"");
    if (error.kind == Kind::Conflict) error.kind = Kind::Io;
    sqlite3_close_v2(db);
    return std::unexpected(std::move(error));
  }
  std::unique_ptr<Connection> connection(new Connection(db));
  sqlite3_extended_result_codes(db, 1);
  sqlite3_busy_timeout(db, static_cast<int>(busy_timeout.count()));

  if (auto ok = run_pragma(*connection, "PRAGMA foreign_keys = ON"); !ok) {
    return std::unexpected(ok.error());
  }
  std::optional<std::string> mode;
  const auto deadline = std::chrono::steady_clock::now() + busy_timeout;
  while (true) {
    auto ok = run_pragma(*connection, "PRAGMA journal_mode = WAL", &mode);
    if (ok) break;
    if (ok.error().kind != Kind::Busy || std::chrono::steady_clock::now() >= deadline) {
      return std::unexpected(ok.error());
    }
    std::this_thread::sleep_for(kJournalModeRetryPause);
  }
  // In-memory databases report "memory"; a file that cannot do WAL (e.g. some
  // network file systems) would lose the concurrency guarantees, so refuse it.
  if (mode != "wal" && mode != "memory") {
    return std::unexpected(StorageError{
        Kind::Io, "database \"" + path + "\" cannot use WAL journaling (got " + mode.value_or("") + ")"});
  }
  // WAL with synchronous=NORMAL stays consistent after a crash; only the last
  // commits before a power loss may be lost, which a re-upload repairs.
  if (auto ok = run_pragma(*connection, "PRAGMA synchronous = NORMAL"); !ok) {
    return std::unexpected(ok.error());
  }
  return connection;
}

Connection::~Connection() {
  for (const auto& [text, stmt] : idle_) sqlite3_finalize(stmt);
  sqlite3_close_v2(db_);
}

Result<Statement> Connection::prepare(std::string_view text) {
  if (auto found = idle_.find(text); found != idle_.end()) return Statement(*this, idle_.extract(found));
  sqlite3_stmt* stmt = nullptr;
  const int rc = sqlite3_prepare_v3(db_, text.data(), static_cast<int>(text.size()), SQLITE_PREPARE_PERSISTENT,
                                    &stmt, nullptr);
  if (rc != SQLITE_OK) return std::unexpected(error_from(db_, rc, "preparing a statement"));
  StatementMap fresh;
  return Statement(*this, fresh.extract(fresh.emplace(std::string(text), stmt).first));
}

void Connection::give_back(StatementMap::node_type cached) {
  // The store's fixed statements number a few dozen; searches build their text
  // from the filters given, so the cache is bounded rather than keyed by all.
  static constexpr std::size_t kMaxIdleStatements = 128;
  if (idle_.size() < kMaxIdleStatements) {
    StatementMap::insert_return_type filed = idle_.insert(std::move(cached));
    if (filed.inserted) return;
    cached = std::move(filed.node);
  }
  sqlite3_finalize(cached.mapped());
}

Result<void> Connection::run(std::string_view text) {
  auto statement = prepare(text);
  auto ran = statement ? statement->run() : std::unexpected(statement.error());
  if (ran) return {};
  StorageError error = ran.error();
  error.message = std::string(text) + ": " + sqlite3_errmsg(db_);
  return std::unexpected(std::move(error));
}

Result<void> Connection::exec(const std::string& script) {
  char* message = nullptr;
  const int rc = sqlite3_exec(db_, script.c_str(), nullptr, nullptr, &message);
  if (rc == SQLITE_OK) return {};
  std::string text = message != nullptr ? message : sqlite3_errstr(rc);
  sqlite3_free(message);
  return std::unexpected(StorageError{kind_of(rc), std::move(text)});
}

std::int64_t Connection::last_insert_rowid() const { return sqlite3_last_insert_rowid(db_); }

std::int64_t Connection::changes() const { return sqlite3_changes64(db_); }

// ---- Transaction ------------------------------------------------------------

Result<Transaction> Transaction::begin(Connection& connection, Mode mode) {
  const char* text = mode == Mode::Immediate ? "BEGIN IMMEDIATE" : "BEGIN DEFERRED";
  if (auto ok = connection.run(text); !ok) return std::unexpected(std::move(ok.error()));
  return Transaction(&connection);
}

Transaction::Transaction(Transaction&& other) noexcept
    : connection_(std::exchange(other.connection_, nullptr)) {}

Transaction::~Transaction() {
  if (connection_ == nullptr) return;
  // Errors are ignored: a failed ROLLBACK leaves SQLite to roll back itself.
  (void)connection_->run("ROLLBACK");
}

Result<void> Transaction::commit() {
  if (auto ok = connection_->run("COMMIT"); !ok) return std::unexpected(std::move(ok.error()));
  connection_ = nullptr;
  return {};
}

}  // namespace swinglab::storage::sql
