# Command-line front end. The library holds every subcommand that runs a use
# case of pipeline/ and does not link the HTTP server; the `swinglab`
# executable is main.cpp plus serve_command.cpp, the flags of `serve`, which
# alone needs the server (and with it Boost.Beast).
file(GLOB swinglab_cli_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM swinglab_cli_sources ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp ${CMAKE_CURRENT_SOURCE_DIR}/serve_command.cpp)
add_library(swinglab_cli ${swinglab_cli_sources})
add_library(swinglab::cli ALIAS swinglab_cli)
target_include_directories(swinglab_cli PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(swinglab_cli
  PUBLIC swinglab::pipeline swinglab::simulation swinglab::io
  PRIVATE CLI11::CLI11)

add_executable(swinglab main.cpp serve_command.cpp)
target_link_libraries(swinglab PRIVATE swinglab::cli swinglab::server CLI11::CLI11)
