// Internal: the SQLite driver of the SQL interface (database.hpp) over the
// SQLite C API: a connection with a cache of compiled statements, and the
// cursor of one statement. Not part of the public storage API.
#pragma once

#include "storage/database.hpp"

#include <sqlite3.h>

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <unordered_map>

namespace swinglab::storage::sql {

// Hashes a statement's text, so that the cache is searched by a string_view.
struct TextHash {
  using is_transparent = void;
  std::size_t operator()(std::string_view text) const noexcept { return std::hash<std::string_view>{}(text); }
};
// Idle compiled statements of one connection, by their SQL text.
using StatementMap = std::unordered_map<std::string, sqlite3_stmt*, TextHash, std::equal_to<>>;

// Maps a SQLite result code (and the connection's message) to a StorageError:
// BUSY/LOCKED → Busy, CORRUPT/NOTADB → Corrupt, CONSTRAINT → Conflict,
// anything else → Io. context says what was being done.
StorageError error_from(sqlite3* db, int rc, std::string_view context);

class SqliteConnection final : public Connection {
 public:
  // Opens and configures a connection: extended result codes, busy timeout,
  // foreign_keys=ON, journal_mode=WAL (file databases), synchronous=NORMAL.
  // Corrupt for a file that is not a database; Io when it cannot be opened.
  static Result<std::unique_ptr<SqliteConnection>> open(const std::string& path,
                                                        std::chrono::milliseconds busy_timeout);
  ~SqliteConnection() override;

  sqlite3* handle() const { return db_; }
  Dialect dialect() const override { return Dialect::Sqlite; }
  // Compiles one statement, or takes the idle compiled one of the same text
  // (SQLite recompiles it itself after a schema change). Io (or Corrupt) on
  // failure: a bad statement in this module is a bug, but a damaged file can
  // also fail here.
  Result<Statement> prepare(std::string_view text) override;
  Result<void> exec(const std::string& script) override;
  std::int64_t changes() const override;
  // BEGIN DEFERRED for consistent reads, BEGIN IMMEDIATE for every write so
  // that the write lock is taken up front and the busy timeout applies.
  Result<void> begin(TransactionMode mode) override;
  Result<void> commit() override;
  void rollback() override;

  // Files a released statement back under its text, or finalizes it when one
  // of that text is idle already or the cache is full.
  void give_back(StatementMap::node_type cached);

 private:
  explicit SqliteConnection(sqlite3* db) : db_(db) {}
  // Prepares and runs a statement without parameters; failures say `text` first.
  Result<void> run(std::string_view text);

  sqlite3* db_;
  StatementMap idle_;
};

}  // namespace swinglab::storage::sql
