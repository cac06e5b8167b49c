# Parsing of uploaded rotation logs (CSV/TSV, JSON, HMR3000 NMEA) into a SampleTable.
file(GLOB swinglab_ingest_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(swinglab_ingest ${swinglab_ingest_sources})
add_library(swinglab::ingest ALIAS swinglab_ingest)
target_include_directories(swinglab_ingest PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(swinglab_ingest
  PUBLIC swinglab::core
  PRIVATE FastFloat::fast_float nlohmann_json::nlohmann_json)
