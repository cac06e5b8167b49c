# Command-line front end; the `swinglab` executable itself is only main.cpp.
file(GLOB swinglab_cli_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM swinglab_cli_sources ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
add_library(swinglab_cli ${swinglab_cli_sources})
add_library(swinglab::cli ALIAS swinglab_cli)
target_include_directories(swinglab_cli PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(swinglab_cli
  PUBLIC swinglab::server swinglab::simulation
  PRIVATE CLI11::CLI11 nlohmann_json::nlohmann_json)

add_executable(swinglab main.cpp)
target_link_libraries(swinglab PRIVATE swinglab::cli)
