// The SQL migrations compiled into the binary (generated at build time from
// migrations/sqlite/*.sql and migrations/postgres/*.sql), in file-name order.
// The two sets are numbered together: version N is the same schema in both.
#pragma once

#include <string_view>
#include <vector>

namespace swinglab::storage {

struct EmbeddedMigration {
  std::string_view file_name;  // e.g. "0001_initial.sql"
  std::string_view sql;
};

const std::vector<EmbeddedMigration>& embedded_sqlite_migrations();
const std::vector<EmbeddedMigration>& embedded_postgres_migrations();

}  // namespace swinglab::storage
