# One GoogleTest binary per module, each from the *_test.cpp files of its folder.
function(swinglab_add_module_test module)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/*_test.cpp)
  add_executable(${module}_test ${sources})
  target_link_libraries(${module}_test PRIVATE ${ARGN} GTest::gtest_main GTest::gmock)
  target_include_directories(${module}_test PRIVATE ${PROJECT_SOURCE_DIR})
  # Tests read the real sensor recordings from the shared folder beside the checkout.
  target_compile_definitions(${module}_test PRIVATE
    SWINGLAB_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    SWINGLAB_REAL_LOGS_DIR="${PROJECT_SOURCE_DIR}/../shared/real-logs"
    SWINGLAB_BINARY_DIR="${PROJECT_BINARY_DIR}")
  if(module STREQUAL "server" OR module STREQUAL "cli")
    # Integration tests start the real executable.
    add_dependencies(${module}_test swinglab)
    target_compile_definitions(${module}_test PRIVATE SWINGLAB_EXECUTABLE="$<TARGET_FILE:swinglab>")
  endif()
  gtest_discover_tests(${module}_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endfunction()

swinglab_add_module_test(analysis swinglab::analysis swinglab::simulation)
swinglab_add_module_test(simulation swinglab::simulation)
swinglab_add_module_test(io swinglab::io)
swinglab_add_module_test(ingest swinglab::ingest)
swinglab_add_module_test(storage swinglab::storage swinglab::ingest PostgreSQL::PostgreSQL)
swinglab_add_module_test(pipeline swinglab::pipeline swinglab::simulation nlohmann_json::nlohmann_json)
swinglab_add_module_test(server swinglab::server swinglab::simulation nlohmann_json::nlohmann_json ZLIB::ZLIB
                         PostgreSQL::PostgreSQL)
swinglab_add_module_test(cli swinglab::cli swinglab::simulation nlohmann_json::nlohmann_json)
