# The archive, on SQLite or PostgreSQL: the only module that speaks SQL.
# Migrations from migrations/sqlite and migrations/postgres are embedded in the
# library at build time.
file(GLOB swinglab_migration_files CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/migrations/*/*.sql)
set(swinglab_embedded_migrations ${CMAKE_CURRENT_BINARY_DIR}/embedded_migrations.cpp)
add_custom_command(
  OUTPUT ${swinglab_embedded_migrations}
  COMMAND ${CMAKE_COMMAND}
    -DMIGRATIONS_DIR=${PROJECT_SOURCE_DIR}/migrations
    -DOUTPUT=${swinglab_embedded_migrations}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_migrations.cmake
  DEPENDS ${swinglab_migration_files} ${CMAKE_CURRENT_SOURCE_DIR}/embed_migrations.cmake
  COMMENT "Embedding SQL migrations")

file(GLOB swinglab_storage_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(swinglab_storage ${swinglab_storage_sources} ${swinglab_embedded_migrations})
add_library(swinglab::storage ALIAS swinglab_storage)
target_include_directories(swinglab_storage PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(swinglab_storage PUBLIC swinglab::core PRIVATE SQLite::SQLite3 PostgreSQL::PostgreSQL OpenSSL::Crypto)
