// The SQL migrations compiled into the binary (generated at build time from
// migrations/*.sql), in file-name order.
#pragma once

#include <string_view>
#include <vector>

namespace swinglab::storage {

struct EmbeddedMigration {
  std::string_view file_name;  // e.g. "0001_initial.sql"
  std::string_view sql;
};

const std::vector<EmbeddedMigration>& embedded_migrations();

}  // namespace swinglab::storage
