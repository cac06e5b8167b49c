// Internal: the PostgreSQL driver of the SQL interface (database.hpp), a thin
// RAII layer over libpq. Statements are written with SQLite's ?N parameters
// and translated to $N once, when first prepared on a connection; every one
// is a server-side prepared statement, executed with binary results.
// Not part of the public storage API.
#pragma once

#include "storage/database.hpp"

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <unordered_map>

struct pg_conn;

namespace swinglab::storage::sql {

// The statement text with ?N → $N and each bare ? → the next number, as
// SQLite numbers them; quoted text and identifiers are left alone.
std::string to_postgres_parameters(std::string_view text);

// The key of the transaction-level advisory lock every write transaction takes
// (TransactionMode::Immediate): writers of one database, from any number of
// servers, go one at a time, as they do on one SQLite file, so that every
// check-then-write of the Store holds on both. Reads take no lock.
inline constexpr std::int64_t kWriterLockKey = 0x5357'494e'474c'4142;  // "SWINGLAB"

class PostgresConnection final : public Connection {
 public:
  // Connects to a libpq URL. The busy timeout becomes lock_timeout, so that a
  // statement waiting for a lock fails with Busy, as SQLite's does. Io when
  // the server cannot be reached or refuses the login.
  static Result<std::unique_ptr<PostgresConnection>> open(const std::string& url,
                                                          std::chrono::milliseconds busy_timeout);
  ~PostgresConnection() override;

  Dialect dialect() const override { return Dialect::Postgres; }
  // Connected, and outside any transaction.
  bool usable() const override;
  Result<Statement> prepare(std::string_view text) override;
  Result<void> exec(const std::string& script) override;
  std::int64_t changes() const override { return changes_; }
  // Immediate: BEGIN and the writer lock; Deferred: BEGIN REPEATABLE READ,
  // one snapshot for every read of the transaction.
  Result<void> begin(TransactionMode mode) override;
  Result<void> commit() override;
  void rollback() override;

  pg_conn* handle() const { return conn_; }

  // A server-side prepared statement, and how many live cursors use it: only
  // an unused one may be deallocated to bound the cache.
  struct Prepared {
    std::string name;  // "s1", "s2", …
    int users = 0;
  };
  void set_changes(std::int64_t changes) { changes_ = changes; }

 private:
  explicit PostgresConnection(pg_conn* conn) : conn_(conn) {}

  pg_conn* conn_;
  // Makes room for one more statement: deallocates one no cursor uses.
  Result<void> evict_one();

  // By the text they were made from (node addresses are stable, so cursors
  // keep a pointer to theirs).
  std::unordered_map<std::string, Prepared> prepared_;
  std::int64_t changes_ = 0;
  std::int64_t prepared_count_ = 0;
};

}  // namespace swinglab::storage::sql
