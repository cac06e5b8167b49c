// The migration runner on each backend: servers starting at once on one
// database apply each migration once, a database migrated by a newer swinglab
// is refused, and a failed migration leaves the schema where it was.
#include "storage/store.hpp"

#include "test/storage/backends.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <string>
#include <thread>
#include <vector>

namespace swinglab::storage {
namespace {

using testing_backends::Backend;
using testing_backends::OnEachBackend;

class MigrationsOnEachBackend : public OnEachBackend {
 protected:
  const std::vector<EmbeddedMigration>& embedded() const {
    return GetParam() == Backend::Sqlite ? embedded_sqlite_migrations() : embedded_postgres_migrations();
  }
  int newest() const { return static_cast<int>(embedded().size()); }

  // The embedded set and one more migration of this SQL (valid on both engines).
  std::vector<EmbeddedMigration> plus_one(const char* snake, const char* sql) {
    char name[64];
    std::snprintf(name, sizeof name, "%04d_%s.sql", newest() + 1, snake);
    names_.emplace_back(name);
    std::vector<EmbeddedMigration> out(embedded().begin(), embedded().end());
    out.push_back(EmbeddedMigration{names_.back(), sql});
    return out;
  }

 private:
  std::vector<std::string> names_;
};
SWINGLAB_ON_EACH_BACKEND(MigrationsOnEachBackend);

TEST_P(MigrationsOnEachBackend, ServersStartingAtOnceMigrateOnce) {
  constexpr int kServers = 4;
  std::vector<Result<int>> versions(kServers, std::unexpected(StorageError{StorageError::Kind::Io, "not run"}));
  std::vector<std::thread> servers;
  for (int i = 0; i < kServers; ++i) {
    servers.emplace_back([&, i] {
      auto store = Store::open(archive().name());
      versions[static_cast<std::size_t>(i)] =
          store ? store->schema_version() : Result<int>(std::unexpected(store.error()));
    });
  }
  for (std::thread& server : servers) server.join();
  for (const Result<int>& version : versions) {
    ASSERT_TRUE(version.has_value()) << version.error().message;
    EXPECT_EQ(*version, newest());
  }
}

TEST_P(MigrationsOnEachBackend, ADatabaseOfANewerSwinglabIsRefused) {
  const std::vector<EmbeddedMigration> newer = plus_one("from_the_future", "CREATE TABLE future (x BIGINT);");
  Store future = open_store(OpenOptions{.migrations = newer});
  EXPECT_EQ(future.schema_version().value(), newest() + 1);
  auto store = Store::open(archive().name());
  ASSERT_FALSE(store.has_value());
  EXPECT_EQ(store.error().kind, StorageError::Kind::SchemaTooNew);
  EXPECT_EQ(store.error().message, "database schema version " + std::to_string(newest() + 1) +
                                       " is newer than this swinglab, which knows versions up to " +
                                       std::to_string(newest()) + "; use a newer swinglab or another database file");
}

TEST_P(MigrationsOnEachBackend, AFailedMigrationLeavesTheSchemaWhereItWas) {
  // The table is created, then the second statement fails: both roll back.
  const std::vector<EmbeddedMigration> broken =
      plus_one("half_done", "CREATE TABLE half (x BIGINT); INSERT INTO no_such_table VALUES (1);");
  auto store = Store::open(archive().name(), OpenOptions{.migrations = broken});
  ASSERT_FALSE(store.has_value());
  EXPECT_NE(store.error().message.find("half_done failed"), std::string::npos) << store.error().message;
  Store current = open_store();
  EXPECT_EQ(current.schema_version().value(), newest());
  // The same migration fixed applies cleanly: "half" did not survive.
  const std::vector<EmbeddedMigration> fixed = plus_one("half_done", "CREATE TABLE half (x BIGINT);");
  Store migrated = open_store(OpenOptions{.migrations = fixed});
  EXPECT_EQ(migrated.schema_version().value(), newest() + 1);
}

}  // namespace
}  // namespace swinglab::storage
