// The migration runner: checks the numbering of migrations/NNNN_name.sql and
// brings a database forward, one migration per transaction.
#pragma once

#include "storage/embedded_migrations.hpp"
#include "storage/store.hpp"

#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace swinglab::storage {

namespace sql {
class Connection;
}

struct Migration {
  int version = 0;   // NNNN
  std::string name;  // the snake_case part
  std::string_view sql;
};

// The migrations in version order. Invalid when a file name is not
// NNNN_snake_name.sql, a version repeats, the list does not start at 0001, or
// a version is skipped; the message names the offending file.
Result<std::vector<Migration>> validate_migrations(std::span<const EmbeddedMigration> files);

// Applies every migration newer than the database, each in its own BEGIN
// IMMEDIATE transaction with its schema_version row (so two processes opening
// one file at once apply each migration once). Returns the version reached.
// SchemaTooNew when the database holds a version beyond the list; Corrupt
// when an applied version carries another name than the file.
Result<int> migrate(sql::Connection& connection, std::span<const Migration> migrations);

}  // namespace swinglab::storage
