# Build-time script: writes every migrations/<dialect>/NNNN_name.sql into a C++
# source as raw string literals, so the executable carries its schema wherever
# it runs. The runner (migrations.cpp) checks numbering; this script only embeds.
set(body "// Generated from migrations/*/*.sql by embed_migrations.cmake: do not edit.\n")
string(APPEND body "#include \"storage/embedded_migrations.hpp\"\n\nnamespace swinglab::storage {\n")
foreach(dialect IN ITEMS sqlite postgres)
  file(GLOB migration_files "${MIGRATIONS_DIR}/${dialect}/*.sql")
  list(SORT migration_files)
  string(APPEND body "\nconst std::vector<EmbeddedMigration>& embedded_${dialect}_migrations() {\n")
  string(APPEND body "  static const std::vector<EmbeddedMigration> migrations = {\n")
  foreach(file IN LISTS migration_files)
    get_filename_component(name "${file}" NAME)
    file(READ "${file}" sql)
    # A delimiter that no migration contains keeps the raw literal intact.
    string(APPEND body "      {\"${name}\", R\"swinglab_sql(${sql})swinglab_sql\"},\n")
  endforeach()
  string(APPEND body "  };\n  return migrations;\n}\n")
endforeach()
string(APPEND body "\n}  // namespace swinglab::storage\n")
file(WRITE "${OUTPUT}.tmp" "${body}")
file(COPY_FILE "${OUTPUT}.tmp" "${OUTPUT}" ONLY_IF_DIFFERENT)
