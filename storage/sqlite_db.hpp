// Internal RAII layer over the SQLite C API used by store.cpp and migrations.cpp:
// connection, prepared statement with bound parameters, and a transaction that
// rolls back in its destructor. Not part of the public storage API.
#pragma once

#include "storage/store.hpp"

#include <sqlite3.h>

#include <chrono>
#include <cstddef>
#include <functional>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>

namespace swinglab::storage::sql {

class Connection;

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

// A compiled statement. One that Connection::prepare took from the
// connection's cache goes back to it, reset and unbound, when destroyed.
class Statement {
 public:
  Statement(sqlite3* db, sqlite3_stmt* stmt) : db_(db), stmt_(stmt) {}
  Statement(Statement&& other) noexcept;
  Statement& operator=(Statement&&) = delete;
  Statement(const Statement&) = delete;
  ~Statement();

  // Parameters are 1-based. A failed bind is reported by the next step().
  void bind(int index, std::int64_t value);
  void bind(int index, std::string_view text);  // copied by SQLite
  void bind(int index, const std::optional<std::int64_t>& value);
  void bind(int index, const std::optional<std::string>& text);
  void bind_null(int index);
  // The blob must stay alive until the statement is reset or destroyed.
  void bind_blob(int index, const void* data, std::size_t size);

  // true when a row is ready, false when the statement is done.
  Result<bool> step();
  // Steps to completion, ignoring rows.
  Result<void> run();
  void reset();

  bool is_null(int column) const;
  std::int64_t int64_at(int column) const;
  std::string text_at(int column) const;
  std::optional<std::string> optional_text_at(int column) const;
  std::optional<std::int64_t> optional_int64_at(int column) const;
  std::string blob_at(int column) const;

 private:
  friend class Connection;
  Statement(Connection& owner, StatementMap::node_type cached);

  sqlite3* db_;
  sqlite3_stmt* stmt_;
  int bind_rc_ = SQLITE_OK;
  Connection* owner_ = nullptr;   // set when stmt_ came from the owner's cache
  StatementMap::node_type cached_;  // its text, to file it back under
};

class Connection {
 public:
  // Opens and configures a connection: extended result codes, busy timeout,
  // foreign_keys=ON, journal_mode=WAL (file databases), synchronous=NORMAL.
  // Corrupt for a file that is not a database; Io when it cannot be opened.
  static Result<std::unique_ptr<Connection>> open(const std::string& path,
                                                  std::chrono::milliseconds busy_timeout);

  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;
  ~Connection();

  sqlite3* handle() const { return db_; }
  // Compiles one statement, or takes the idle compiled one of the same text
  // (SQLite recompiles it itself after a schema change). Io (or Corrupt) on
  // failure: a bad statement in this module is a bug, but a damaged file can
  // also fail here.
  Result<Statement> prepare(std::string_view text);
  // Prepares and runs a statement without parameters (BEGIN, COMMIT);
  // failures say `text` first.
  Result<void> run(std::string_view text);
  // Runs a script of several statements (migrations, BEGIN/COMMIT).
  Result<void> exec(const std::string& script);
  std::int64_t last_insert_rowid() const;
  std::int64_t changes() const;

 private:
  friend class Statement;
  explicit Connection(sqlite3* db) : db_(db) {}
  // Files a released statement back under its text, or finalizes it when one
  // of that text is idle already or the cache is full.
  void give_back(StatementMap::node_type cached);

  sqlite3* db_;
  StatementMap idle_;
};

class Transaction {
 public:
  enum class Mode { Deferred, Immediate };
  // BEGIN DEFERRED for consistent reads, BEGIN IMMEDIATE for every write so
  // that the write lock is taken up front and the busy timeout applies.
  static Result<Transaction> begin(Connection& connection, Mode mode);

  Transaction(Transaction&& other) noexcept;
  Transaction& operator=(Transaction&&) = delete;
  Transaction(const Transaction&) = delete;
  // Rolls back unless committed; never throws.
  ~Transaction();

  Result<void> commit();

 private:
  explicit Transaction(Connection* connection) : connection_(connection) {}
  Connection* connection_;
};

}  // namespace swinglab::storage::sql
