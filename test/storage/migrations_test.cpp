// Migration runner: numbering checks, empty → latest on a real file, reopen
// as a no-op, only-missing application, refusal of newer and foreign files.
#include "storage/migrations.hpp"
#include "storage/store.hpp"

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace swinglab::storage {
namespace {

namespace fs = std::filesystem;

class TempDir {
 public:
  TempDir() {
    std::string pattern = (fs::temp_directory_path() / "swinglab-migrations-XXXXXX").string();
    if (mkdtemp(pattern.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
    path_ = pattern;
  }
  ~TempDir() { fs::remove_all(path_); }
  std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  fs::path path_;
};

struct VersionRow {
  int version;
  std::string name;
  std::string applied_at;
  friend bool operator==(const VersionRow&, const VersionRow&) = default;
};

// Reads schema_version behind the Store's back, to see exactly what it wrote.
std::vector<VersionRow> read_versions(const std::string& path) {
  sqlite3* db = nullptr;
  std::vector<VersionRow> rows;
  if (sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) {
    sqlite3_close(db);
    return rows;
  }
  sqlite3_stmt* stmt = nullptr;
  sqlite3_prepare_v2(db, "SELECT version, name, applied_at FROM schema_version ORDER BY version", -1,
                     &stmt, nullptr);
  while (stmt != nullptr && sqlite3_step(stmt) == SQLITE_ROW) {
    rows.push_back({sqlite3_column_int(stmt, 0),
                    reinterpret_cast<const char*>(sqlite3_column_text(stmt, 1)),
                    reinterpret_cast<const char*>(sqlite3_column_text(stmt, 2))});
  }
  sqlite3_finalize(stmt);
  sqlite3_close(db);
  return rows;
}

bool table_exists(const std::string& path, const std::string& table) {
  sqlite3* db = nullptr;
  sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr);
  sqlite3_stmt* stmt = nullptr;
  sqlite3_prepare_v2(db, "SELECT 1 FROM sqlite_schema WHERE type = 'table' AND name = ?1", -1, &stmt,
                     nullptr);
  sqlite3_bind_text(stmt, 1, table.c_str(), -1, SQLITE_TRANSIENT);
  const bool found = sqlite3_step(stmt) == SQLITE_ROW;
  sqlite3_finalize(stmt);
  sqlite3_close(db);
  return found;
}

std::vector<EmbeddedMigration> embedded_plus(std::vector<EmbeddedMigration> extra) {
  std::vector<EmbeddedMigration> all(embedded_sqlite_migrations().begin(), embedded_sqlite_migrations().end());
  all.insert(all.end(), extra.begin(), extra.end());
  return all;
}

TEST(Migrations, EmbeddedListIsValidAndStartsWithInitial) {
  auto migrations = validate_migrations(embedded_sqlite_migrations());
  ASSERT_TRUE(migrations.has_value()) << migrations.error().message;
  ASSERT_FALSE(migrations->empty());
  EXPECT_EQ(migrations->front().version, 1);
  EXPECT_EQ(migrations->front().name, "initial");
}

TEST(Migrations, RejectsGap) {
  const std::vector<EmbeddedMigration> files = {{"0001_a.sql", "SELECT 1;"}, {"0003_c.sql", "SELECT 1;"}};
  auto result = validate_migrations(files);
  ASSERT_FALSE(result.has_value());
  EXPECT_EQ(result.error().kind, StorageError::Kind::Invalid);
  EXPECT_EQ(result.error().message, "migration gap: expected version 2, found 3 (\"c\")");
}

TEST(Migrations, RejectsDuplicateVersion) {
  const std::vector<EmbeddedMigration> files = {{"0001_a.sql", "SELECT 1;"}, {"0001_b.sql", "SELECT 1;"}};
  auto result = validate_migrations(files);
  ASSERT_FALSE(result.has_value());
  EXPECT_EQ(result.error().message, "duplicate migration version 1 (\"a\" and \"b\")");
}

TEST(Migrations, RejectsBadNames) {
  for (const char* name : {"1_initial.sql", "0001-initial.sql", "0001_Initial.sql", "0001_.sql",
                           "0001_initial.txt", "00a1_initial.sql"}) {
    const std::vector<EmbeddedMigration> files = {{name, "SELECT 1;"}};
    auto result = validate_migrations(files);
    ASSERT_FALSE(result.has_value()) << name;
    EXPECT_EQ(result.error().message,
              "migration file \"" + std::string(name) + "\" is not named NNNN_snake_name.sql");
  }
}

TEST(Migrations, OpenRefusesBadListWithoutTouchingTheFile) {
  TempDir dir;
  const std::string path = dir.file("bad.db");
  const std::vector<EmbeddedMigration> files = {{"0002_b.sql", "SELECT 1;"}};
  auto store = Store::open(path, OpenOptions{.migrations = files});
  ASSERT_FALSE(store.has_value());
  EXPECT_EQ(store.error().kind, StorageError::Kind::Invalid);
  EXPECT_FALSE(fs::exists(path));
}

TEST(Migrations, MigratesEmptyFileToLatest) {
  TempDir dir;
  const std::string path = dir.file("swinglab.db");
  auto store = Store::open(path);
  ASSERT_TRUE(store.has_value()) << store.error().message;
  const auto latest = static_cast<int>(embedded_sqlite_migrations().size());
  EXPECT_EQ(store->schema_version().value(), latest);
  const auto rows = read_versions(path);
  ASSERT_EQ(rows.size(), embedded_sqlite_migrations().size());
  EXPECT_EQ(rows[0].version, 1);
  EXPECT_EQ(rows[0].name, "initial");
  for (const char* table : {"logs", "log_tags", "log_files", "log_samples", "analyses", "jobs"}) {
    EXPECT_TRUE(table_exists(path, table)) << table;
  }
}

TEST(Migrations, MemoryDatabaseMigratesToLatest) {
  auto store = Store::open(":memory:");
  ASSERT_TRUE(store.has_value()) << store.error().message;
  EXPECT_EQ(store->schema_version().value(), static_cast<int>(embedded_sqlite_migrations().size()));
  EXPECT_EQ(store->count_logs().value(), 0);
}

TEST(Migrations, ReopenIsNoOp) {
  TempDir dir;
  const std::string path = dir.file("swinglab.db");
  ASSERT_TRUE(Store::open(path).has_value());
  const auto before = read_versions(path);
  ASSERT_FALSE(before.empty());
  auto again = Store::open(path);
  ASSERT_TRUE(again.has_value()) << again.error().message;
  EXPECT_EQ(read_versions(path), before);
}

TEST(Migrations, AppliesOnlyWhatIsMissing) {
  TempDir dir;
  const std::string path = dir.file("swinglab.db");
  ASSERT_TRUE(Store::open(path).has_value());
  const auto before = read_versions(path);
  const auto next = static_cast<int>(embedded_sqlite_migrations().size()) + 1;
  char name[32];
  std::snprintf(name, sizeof name, "%04d_extra_table.sql", next);
  const std::string file_name = name;
  const auto longer = embedded_plus({{file_name, "CREATE TABLE extra (x INTEGER) STRICT;"}});
  auto store = Store::open(path, OpenOptions{.migrations = longer});
  ASSERT_TRUE(store.has_value()) << store.error().message;
  const auto after = read_versions(path);
  ASSERT_EQ(after.size(), before.size() + 1);
  EXPECT_TRUE(std::equal(before.begin(), before.end(), after.begin()));
  EXPECT_EQ(after.back().version, next);
  EXPECT_EQ(after.back().name, "extra_table");
  EXPECT_TRUE(table_exists(path, "extra"));
}

TEST(Migrations, RefusesDatabaseNewerThanBinary) {
  TempDir dir;
  const std::string path = dir.file("swinglab.db");
  const auto next = static_cast<int>(embedded_sqlite_migrations().size()) + 1;
  char name[32];
  std::snprintf(name, sizeof name, "%04d_from_the_future.sql", next);
  const std::string file_name = name;
  const auto newer = embedded_plus({{file_name, "CREATE TABLE future (x INTEGER) STRICT;"}});
  ASSERT_TRUE(Store::open(path, OpenOptions{.migrations = newer}).has_value());

  auto store = Store::open(path);
  ASSERT_FALSE(store.has_value());
  EXPECT_EQ(store.error().kind, StorageError::Kind::SchemaTooNew);
  EXPECT_EQ(store.error().message,
            "database schema version " + std::to_string(next) +
                " is newer than this swinglab, which knows versions up to " +
                std::to_string(next - 1) + "; use a newer swinglab or another database file");
}

TEST(Migrations, FailedMigrationLeavesNothingBehind) {
  TempDir dir;
  const std::string path = dir.file("swinglab.db");
  ASSERT_TRUE(Store::open(path).has_value());
  const auto next = static_cast<int>(embedded_sqlite_migrations().size()) + 1;
  char name[32];
  std::snprintf(name, sizeof name, "%04d_broken.sql", next);
  const std::string file_name = name;
  const auto broken =
      embedded_plus({{file_name, "CREATE TABLE half (x INTEGER) STRICT; CREATE TABLE oops (;"}});
  auto store = Store::open(path, OpenOptions{.migrations = broken});
  ASSERT_FALSE(store.has_value());
  EXPECT_NE(store.error().message.find("broken failed"), std::string::npos) << store.error().message;
  EXPECT_FALSE(table_exists(path, "half"));
  EXPECT_EQ(read_versions(path).size(), embedded_sqlite_migrations().size());
}

TEST(Migrations, RefusesMigrationRenamedAfterApplying) {
  TempDir dir;
  const std::string path = dir.file("swinglab.db");
  const std::vector<EmbeddedMigration> original = {{"0001_first.sql", "CREATE TABLE a (x INTEGER) STRICT;"}};
  ASSERT_TRUE(Store::open(path, OpenOptions{.migrations = original}).has_value());
  const std::vector<EmbeddedMigration> renamed = {{"0001_other.sql", "CREATE TABLE a (x INTEGER) STRICT;"}};
  auto store = Store::open(path, OpenOptions{.migrations = renamed});
  ASSERT_FALSE(store.has_value());
  EXPECT_EQ(store.error().kind, StorageError::Kind::Corrupt);
}

TEST(Migrations, RefusesFileThatIsNotADatabase) {
  TempDir dir;
  const std::string path = dir.file("notes.txt");
  std::ofstream(path) << "t,mx,my\n0,1,2\nthis is a CSV file, not a SQLite database, and long enough\n";
  auto store = Store::open(path);
  ASSERT_FALSE(store.has_value());
  EXPECT_EQ(store.error().kind, StorageError::Kind::Corrupt) << store.error().message;
}

TEST(Migrations, UnopenablePathIsIo) {
  auto store = Store::open("/nonexistent-directory-for-swinglab/sub/swinglab.db");
  ASSERT_FALSE(store.has_value());
  EXPECT_EQ(store.error().kind, StorageError::Kind::Io) << store.error().message;
}

}  // namespace
}  // namespace swinglab::storage
