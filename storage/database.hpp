// Internal to storage/: the one SQL interface the Store is written against, and
// its two drivers, SQLite (sqlite_db.hpp) and PostgreSQL through libpq
// (postgres_db.hpp). A statement is written once, with ?N parameters, in the
// SQL both engines accept; where they differ the Store asks the dialect.
// Not part of the public storage API.
#pragma once

#include "storage/store.hpp"

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

namespace swinglab::storage::sql {

enum class Dialect { Sqlite, Postgres };

// What a driver does for one compiled statement. Parameters are 1-based.
class Cursor {
 public:
  virtual ~Cursor() = default;
  virtual void bind_int64(int index, std::int64_t value) = 0;
  virtual void bind_text(int index, std::string_view text) = 0;  // copied
  virtual void bind_null(int index) = 0;
  // The bytes must stay alive until the statement is reset or destroyed.
  virtual void bind_blob(int index, const void* data, std::size_t size) = 0;
  // true when a row is ready, false when the statement is done. A failed
  // bind is reported here.
  virtual Result<bool> step() = 0;
  virtual void reset() = 0;
  virtual bool is_null(int column) const = 0;
  virtual std::int64_t int64_at(int column) const = 0;
  virtual std::string text_at(int column) const = 0;
  virtual std::string blob_at(int column) const = 0;
};

// A compiled statement with its parameters bound and its rows read in turn.
class Statement {
 public:
  explicit Statement(std::unique_ptr<Cursor> cursor) : cursor_(std::move(cursor)) {}

  void bind(int index, std::int64_t value) { cursor_->bind_int64(index, value); }
  void bind(int index, std::string_view text) { cursor_->bind_text(index, text); }
  void bind(int index, const std::optional<std::int64_t>& value) {
    value ? bind(index, *value) : bind_null(index);
  }
  void bind(int index, const std::optional<std::string>& text) {
    text ? bind(index, std::string_view(*text)) : bind_null(index);
  }
  void bind_null(int index) { cursor_->bind_null(index); }
  void bind_blob(int index, const void* data, std::size_t size) { cursor_->bind_blob(index, data, size); }

  Result<bool> step() { return cursor_->step(); }
  // Steps to completion, ignoring rows.
  Result<void> run();
  void reset() { cursor_->reset(); }

  bool is_null(int column) const { return cursor_->is_null(column); }
  std::int64_t int64_at(int column) const { return cursor_->int64_at(column); }
  std::string text_at(int column) const { return cursor_->text_at(column); }
  std::string blob_at(int column) const { return cursor_->blob_at(column); }
  std::optional<std::string> optional_text_at(int column) const;
  std::optional<std::int64_t> optional_int64_at(int column) const;

 private:
  std::unique_ptr<Cursor> cursor_;
};

enum class TransactionMode {
  Deferred,   // consistent reads: one snapshot for the whole transaction
  Immediate,  // every write: the archive's write lock is taken up front
};

class Connection {
 public:
  // A SQLite file (or ":memory:") or a PostgreSQL URL, by is_postgres_url.
  // busy_timeout bounds how long a statement waits for a lock.
  static Result<std::unique_ptr<Connection>> open(const std::string& name,
                                                  std::chrono::milliseconds busy_timeout);

  Connection() = default;
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;
  virtual ~Connection() = default;

  virtual Dialect dialect() const = 0;
  // false once the connection cannot serve another caller (a PostgreSQL
  // server restarted or the network dropped it): the pool opens a new one.
  virtual bool usable() const { return true; }
  // Compiles one statement, or takes the idle compiled one of the same text.
  virtual Result<Statement> prepare(std::string_view text) = 0;
  // Runs a script of several statements without parameters (migrations).
  virtual Result<void> exec(const std::string& script) = 0;
  // Rows changed by the last INSERT, UPDATE or DELETE.
  virtual std::int64_t changes() const = 0;
  // BEGIN in the given mode; COMMIT; ROLLBACK (never fails loudly).
  virtual Result<void> begin(TransactionMode mode) = 0;
  virtual Result<void> commit() = 0;
  virtual void rollback() = 0;
};

class Transaction {
 public:
  using Mode = TransactionMode;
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
