// The SQLite driver; see sqlite_db.hpp.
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

Result<void> run_pragma(SqliteConnection& connection, const std::string& text,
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

// ---- cursor -----------------------------------------------------------------

namespace {

// One compiled statement. One taken from the connection's cache goes back to
// it, reset and unbound, when destroyed.
class SqliteCursor final : public Cursor {
 public:
  SqliteCursor(SqliteConnection& owner, StatementMap::node_type cached)
      : db_(owner.handle()), stmt_(cached.mapped()), owner_(&owner), cached_(std::move(cached)) {}
  SqliteCursor(const SqliteCursor&) = delete;
  SqliteCursor& operator=(const SqliteCursor&) = delete;
  ~SqliteCursor() override {
    // Ends the statement's read (an unfinished SELECT holds one) and drops
    // references to bound blobs before it waits for its next use.
    sqlite3_reset(stmt_);
    sqlite3_clear_bindings(stmt_);
    owner_->give_back(std::move(cached_));
  }

  void bind_int64(int index, std::int64_t value) override { keep(sqlite3_bind_int64(stmt_, index, value)); }
  void bind_text(int index, std::string_view text) override {
    keep(sqlite3_bind_text64(stmt_, index, text.data(), text.size(), SQLITE_TRANSIENT, SQLITE_UTF8));
  }
  void bind_null(int index) override { keep(sqlite3_bind_null(stmt_, index)); }
  void bind_blob(int index, const void* data, std::size_t size) override {
    // A zero-length blob with a null pointer would bind NULL, not an empty blob.
    static constexpr char kEmpty = 0;
    keep(sqlite3_bind_blob64(stmt_, index, size == 0 ? &kEmpty : data, size, SQLITE_STATIC));
  }

  Result<bool> step() override {
    if (bind_rc_ != SQLITE_OK) return std::unexpected(error_from(db_, bind_rc_, "binding a parameter"));
    const int rc = sqlite3_step(stmt_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    return std::unexpected(error_from(db_, rc, "running a statement"));
  }

  void reset() override {
    sqlite3_reset(stmt_);
    sqlite3_clear_bindings(stmt_);
    bind_rc_ = SQLITE_OK;
  }

  bool is_null(int column) const override { return sqlite3_column_type(stmt_, column) == SQLITE_NULL; }
  std::int64_t int64_at(int column) const override { return sqlite3_column_int64(stmt_, column); }
  std::string text_at(int column) const override {
    const auto* text = reinterpret_cast<const char*>(sqlite3_column_text(stmt_, column));
    if (text == nullptr) return {};
    return std::string(text, static_cast<std::size_t>(sqlite3_column_bytes(stmt_, column)));
  }
  std::string blob_at(int column) const override {
    const void* data = sqlite3_column_blob(stmt_, column);
    const auto size = static_cast<std::size_t>(sqlite3_column_bytes(stmt_, column));
    if (data == nullptr || size == 0) return {};
    return std::string(static_cast<const char*>(data), size);
  }

 private:
  // The first failed bind is reported by the next step().
  void keep(int rc) {
    if (bind_rc_ == SQLITE_OK) bind_rc_ = rc;
  }

  sqlite3* db_;
  sqlite3_stmt* stmt_;
  int bind_rc_ = SQLITE_OK;
  SqliteConnection* owner_;
  StatementMap::node_type cached_;  // its text, to file it back under
};

}  // namespace

// ---- Connection -------------------------------------------------------------

Result<std::unique_ptr<SqliteConnection>> SqliteConnection::open(const std::string& path,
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
  std::unique_ptr<SqliteConnection> connection(new SqliteConnection(db));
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

SqliteConnection::~SqliteConnection() {
  for (const auto& [text, stmt] : idle_) sqlite3_finalize(stmt);
  sqlite3_close_v2(db_);
}

Result<Statement> SqliteConnection::prepare(std::string_view text) {
  if (auto found = idle_.find(text); found != idle_.end()) {
    return Statement(std::make_unique<SqliteCursor>(*this, idle_.extract(found)));
  }
  sqlite3_stmt* stmt = nullptr;
  const int rc = sqlite3_prepare_v3(db_, text.data(), static_cast<int>(text.size()), SQLITE_PREPARE_PERSISTENT,
                                    &stmt, nullptr);
  if (rc != SQLITE_OK) return std::unexpected(error_from(db_, rc, "preparing a statement"));
  StatementMap fresh;
  return Statement(std::make_unique<SqliteCursor>(*this, fresh.extract(fresh.emplace(std::string(text), stmt).first)));
}

void SqliteConnection::give_back(StatementMap::node_type cached) {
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

Result<void> SqliteConnection::run(std::string_view text) {
  auto statement = prepare(text);
  auto ran = statement ? statement->run() : std::unexpected(statement.error());
  if (ran) return {};
  StorageError error = ran.error();
  error.message = std::string(text) + ": " + sqlite3_errmsg(db_);
  return std::unexpected(std::move(error));
}

Result<void> SqliteConnection::exec(const std::string& script) {
  char* message = nullptr;
  const int rc = sqlite3_exec(db_, script.c_str(), nullptr, nullptr, &message);
  if (rc == SQLITE_OK) return {};
  std::string text = message != nullptr ? message : sqlite3_errstr(rc);
  sqlite3_free(message);
  return std::unexpected(StorageError{kind_of(rc), std::move(text)});
}

std::int64_t SqliteConnection::changes() const { return sqlite3_changes64(db_); }

Result<void> SqliteConnection::begin(TransactionMode mode) {
  return run(mode == TransactionMode::Immediate ? "BEGIN IMMEDIATE" : "BEGIN DEFERRED");
}

Result<void> SqliteConnection::commit() { return run("COMMIT"); }

// Errors are ignored: a failed ROLLBACK leaves SQLite to roll back itself.
void SqliteConnection::rollback() { (void)run("ROLLBACK"); }

}  // namespace swinglab::storage::sql
