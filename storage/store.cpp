// Store: opening and migrating the database, and the small connection pool
// that lets HTTP threads and job workers share it. The domain functions live
// in store_logs.cpp, store_log_search.cpp, store_analyses.cpp and store_jobs.cpp.
#include "storage/store.hpp"

#include "storage/migrations.hpp"
#include "storage/store_impl.hpp"

#include <algorithm>
#include <filesystem>
#include <system_error>
#include <utility>

namespace swinglab::storage {

using Kind = StorageError::Kind;

bool is_postgres_url(std::string_view name) {
  return name.starts_with("postgresql://") || name.starts_with("postgres://");
}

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

// ---- connection pool ----------------------------------------------------------

Result<Store::Impl::Lease> Store::Impl::acquire() {
  std::unique_lock lock(mutex);
  returned.wait(lock, [&] { return !idle.empty() || open_count < max_connections; });
  if (!idle.empty()) {
    std::unique_ptr<sql::Connection> connection = std::move(idle.back());
    idle.pop_back();
    return Lease(this, std::move(connection));
  }
  ++open_count;
  lock.unlock();
  auto connection = sql::Connection::open(path, busy_timeout);
  if (!connection) {
    lock.lock();
    --open_count;
    returned.notify_one();
    return std::unexpected(connection.error());
  }
  return Lease(this, std::move(*connection));
}

Result<Store::Impl::Lease> Store::Impl::acquire_idle() {
  std::lock_guard lock(mutex);
  if (idle.empty()) return std::unexpected(StorageError{StorageError::Kind::Busy, "no idle database connection"});
  std::unique_ptr<sql::Connection> connection = std::move(idle.back());
  idle.pop_back();
  return Lease(this, std::move(connection));
}

void Store::Impl::give_back(std::unique_ptr<sql::Connection> connection) {
  {
    std::lock_guard lock(mutex);
    if (connection->usable()) {
      idle.push_back(std::move(connection));
    } else {
      --open_count;  // a dropped connection is replaced by the next acquire
    }
  }
  returned.notify_one();
}

namespace {

bool is_memory_path(const std::string& path) { return path.empty() || path == ":memory:"; }

}  // namespace

Store::Store(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Store::Store(Store&&) noexcept = default;
Store& Store::operator=(Store&&) noexcept = default;
Store::~Store() = default;

Result<Store> Store::open(const std::string& path, const OpenOptions& options) {
  const bool postgres = is_postgres_url(path);
  std::error_code ignored;
  if (!options.create_missing && !postgres && !is_memory_path(path) && !std::filesystem::exists(path, ignored)) {
    return std::unexpected(sql::error(Kind::NotFound, "no database file \"" + path + "\""));
  }
  auto migrations = validate_migrations(options.migrations.value_or(
      postgres ? embedded_postgres_migrations() : embedded_sqlite_migrations()));
  if (!migrations) return std::unexpected(migrations.error());
  auto impl = std::make_unique<Impl>();
  impl->path = path.empty() ? ":memory:" : path;
  // Each connection to ":memory:" would be a separate database.
  impl->max_connections = is_memory_path(path) ? 1 : std::max<std::size_t>(1, options.pool_size);
  impl->busy_timeout = options.busy_timeout;
  auto connection = sql::Connection::open(impl->path, impl->busy_timeout);
  if (!connection) return std::unexpected(connection.error());
  auto version = migrate(**connection, *migrations);
  if (!version) return std::unexpected(version.error());
  impl->open_count = 1;
  impl->idle.push_back(std::move(*connection));
  return Store(std::move(impl));
}

Result<int> Store::schema_version() {
  SWINGLAB_LEASE(db);
  auto version = sql::query_one(db, "SELECT coalesce(max(version), 0) FROM schema_version", sql::int64_column,
                                sql::error(Kind::Io, "SELECT max(version) returned no row"));
  if (!version) return std::unexpected(version.error());
  return static_cast<int>(*version);
}

}  // namespace swinglab::storage
