# Google Benchmark programs: one per bench_*.cpp. Run by hand, never in CI.
add_library(swinglab_bench_deps INTERFACE)
target_link_libraries(swinglab_bench_deps INTERFACE swinglab::pipeline swinglab::simulation nlohmann_json::nlohmann_json)
file(GLOB bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(source IN LISTS bench_sources)
  get_filename_component(name "${source}" NAME_WE)
  add_executable(${name} ${source})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE swinglab_bench_deps benchmark::benchmark)
  # The real recordings lie beside the checkout (bench_binary_parse reads the PX4 sample).
  target_compile_definitions(${name} PRIVATE SWINGLAB_REAL_LOGS_DIR="${PROJECT_SOURCE_DIR}/../shared/real-logs")
endforeach()
