// The driver-neutral parts of the SQL interface; see database.hpp.
#include "storage/database.hpp"

#include "storage/postgres_db.hpp"
#include "storage/sqlite_db.hpp"

#include <utility>

namespace swinglab::storage::sql {

Result<void> Statement::run() {
  while (true) {
    auto row = step();
    if (!row) return std::unexpected(row.error());
    if (!*row) return {};
  }
}

std::optional<std::string> Statement::optional_text_at(int column) const {
  if (is_null(column)) return std::nullopt;
  return text_at(column);
}

std::optional<std::int64_t> Statement::optional_int64_at(int column) const {
  if (is_null(column)) return std::nullopt;
  return int64_at(column);
}

Result<std::unique_ptr<Connection>> Connection::open(const std::string& name,
                                                     std::chrono::milliseconds busy_timeout) {
  if (is_postgres_url(name)) {
    auto connection = PostgresConnection::open(name, busy_timeout);
    if (!connection) return std::unexpected(connection.error());
    return std::unique_ptr<Connection>(std::move(*connection));
  }
  auto connection = SqliteConnection::open(name, busy_timeout);
  if (!connection) return std::unexpected(connection.error());
  return std::unique_ptr<Connection>(std::move(*connection));
}

Result<Transaction> Transaction::begin(Connection& connection, Mode mode) {
  if (auto ok = connection.begin(mode); !ok) return std::unexpected(std::move(ok).error());
  return Transaction(&connection);
}

Transaction::Transaction(Transaction&& other) noexcept
    : connection_(std::exchange(other.connection_, nullptr)) {}

Transaction::~Transaction() {
  if (connection_ != nullptr) connection_->rollback();
}

Result<void> Transaction::commit() {
  if (auto ok = connection_->commit(); !ok) return std::unexpected(std::move(ok).error());
  connection_ = nullptr;
  return {};
}

}  // namespace swinglab::storage::sql
