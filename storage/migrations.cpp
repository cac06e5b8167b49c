// Migration runner; see migrations.hpp.
#include "storage/migrations.hpp"

#include "storage/database.hpp"

#include <algorithm>
#include <charconv>
#include <chrono>

namespace swinglab::storage {
namespace {

using Kind = StorageError::Kind;

constexpr std::size_t kVersionDigits = 4;
constexpr std::string_view kSuffix = ".sql";

// Created by the runner itself: it must exist before migration 0001 can be
// recorded, and its shape never changes.
std::string create_schema_version(sql::Dialect dialect) {
  const bool sqlite = dialect == sql::Dialect::Sqlite;
  return std::string("CREATE TABLE IF NOT EXISTS schema_version (") +
         (sqlite ? "version INTEGER PRIMARY KEY, name TEXT NOT NULL, applied_at TEXT NOT NULL) STRICT"
                 : "version BIGINT PRIMARY KEY, name TEXT NOT NULL, applied_at TEXT NOT NULL)");
}

bool is_snake(std::string_view text) {
  if (text.empty() || text.front() == '_' || text.back() == '_') return false;
  return std::all_of(text.begin(), text.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_';
  });
}

StorageError invalid(std::string message) { return StorageError{Kind::Invalid, std::move(message)}; }

Result<int> current_version(sql::Connection& connection) {
  auto statement = connection.prepare("SELECT coalesce(max(version), 0) FROM schema_version");
  if (!statement) return std::unexpected(statement.error());
  auto row = statement->step();
  if (!row) return std::unexpected(row.error());
  return static_cast<int>(statement->int64_at(0));
}

}  // namespace

Result<std::vector<Migration>> validate_migrations(std::span<const EmbeddedMigration> files) {
  std::vector<Migration> migrations;
  for (const EmbeddedMigration& file : files) {
    const std::string_view name = file.file_name;
    const bool shaped = name.size() > kVersionDigits + 1 + kSuffix.size() &&
                        name.ends_with(kSuffix) && name[kVersionDigits] == '_';
    int version = 0;
    if (shaped) {
      const char* end = name.data() + kVersionDigits;
      const auto parsed = std::from_chars(name.data(), end, version);
      const bool digits = std::all_of(name.data(), end, [](char c) { return c >= '0' && c <= '9'; });
      const std::string_view snake =
          name.substr(kVersionDigits + 1, name.size() - kVersionDigits - 1 - kSuffix.size());
      if (digits && parsed.ptr == end && is_snake(snake)) {
        migrations.push_back(Migration{version, std::string(snake), file.sql});
        continue;
      }
    }
    return std::unexpected(invalid("migration file \"" + std::string(name) +
                                   "\" is not named NNNN_snake_name.sql"));
  }
  std::stable_sort(migrations.begin(), migrations.end(),
                   [](const Migration& a, const Migration& b) { return a.version < b.version; });
  for (std::size_t i = 0; i < migrations.size(); ++i) {
    const int expected = static_cast<int>(i) + 1;
    const Migration& migration = migrations[i];
    if (i > 0 && migration.version == migrations[i - 1].version) {
      return std::unexpected(invalid("duplicate migration version " + std::to_string(migration.version) +
                                     " (\"" + migrations[i - 1].name + "\" and \"" + migration.name +
                                     "\")"));
    }
    if (migration.version != expected) {
      return std::unexpected(invalid("migration gap: expected version " + std::to_string(expected) +
                                     ", found " + std::to_string(migration.version) + " (\"" +
                                     migration.name + "\")"));
    }
  }
  return migrations;
}

Result<int> migrate(sql::Connection& connection, std::span<const Migration> migrations) {
  const int newest = migrations.empty() ? 0 : migrations.back().version;
  {
    auto transaction = sql::Transaction::begin(connection, sql::Transaction::Mode::Immediate);
    if (!transaction) return std::unexpected(transaction.error());
    if (auto ok = connection.exec(create_schema_version(connection.dialect())); !ok) return std::unexpected(ok.error());
    auto version = current_version(connection);
    if (!version) return std::unexpected(version.error());
    if (*version > newest) {
      return std::unexpected(StorageError{
          Kind::SchemaTooNew, "database schema version " + std::to_string(*version) +
                                  " is newer than this swinglab, which knows versions up to " +
                                  std::to_string(newest) +
                                  "; use a newer swinglab or another database file"});
    }
    // Applied migrations must be the ones this binary carries.
    auto applied = connection.prepare("SELECT version, name FROM schema_version ORDER BY version");
    if (!applied) return std::unexpected(applied.error());
    while (true) {
      auto row = applied->step();
      if (!row) return std::unexpected(row.error());
      if (!*row) break;
      const auto index = static_cast<std::size_t>(applied->int64_at(0)) - 1;
      const std::string name = applied->text_at(1);
      if (index >= migrations.size() || migrations[index].name != name) {
        return std::unexpected(StorageError{
            Kind::Corrupt, "schema_version records migration " + std::to_string(index + 1) +
                               " as \"" + name + "\", which this swinglab does not have"});
      }
    }
    if (auto ok = transaction->commit(); !ok) return std::unexpected(ok.error());
  }

  for (const Migration& migration : migrations) {
    auto transaction = sql::Transaction::begin(connection, sql::Transaction::Mode::Immediate);
    if (!transaction) return std::unexpected(transaction.error());
    // Re-read inside the write lock: another process may have just applied it.
    auto version = current_version(connection);
    if (!version) return std::unexpected(version.error());
    if (*version >= migration.version) continue;
    if (auto ok = connection.exec(std::string(migration.sql)); !ok) {
      StorageError error = ok.error();
      error.message = "migration " + std::to_string(migration.version) + "_" + migration.name +
                      " failed: " + error.message;
      return std::unexpected(std::move(error));
    }
    auto record = connection.prepare(
        "INSERT INTO schema_version (version, name, applied_at) VALUES (?1, ?2, ?3)");
    if (!record) return std::unexpected(record.error());
    record->bind(1, static_cast<std::int64_t>(migration.version));
    record->bind(2, std::string_view(migration.name));
    record->bind(3, std::string_view(format_timestamp(std::chrono::system_clock::now())));
    if (auto ok = record->run(); !ok) return std::unexpected(ok.error());
    if (auto ok = transaction->commit(); !ok) return std::unexpected(ok.error());
  }
  return current_version(connection);
}

}  // namespace swinglab::storage
