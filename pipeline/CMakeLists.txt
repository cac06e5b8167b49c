# The use cases between the modules and the front ends: load a log, choose its
# horizontal field and attitude, analyse it into a result document, batch
# reprocessing and calibration export. Used by the server and the CLI alike;
# no HTTP, no terminal. nlohmann_json stays private: documents leave as text.
file(GLOB swinglab_pipeline_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(swinglab_pipeline ${swinglab_pipeline_sources})
add_library(swinglab::pipeline ALIAS swinglab_pipeline)
target_include_directories(swinglab_pipeline PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(swinglab_pipeline
  PUBLIC swinglab::analysis swinglab::storage swinglab::ingest
  PRIVATE nlohmann_json::nlohmann_json Threads::Threads)
# The project version, for result documents and the API description.
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/version.cpp PROPERTIES
  COMPILE_DEFINITIONS SWINGLAB_SOFTWARE_VERSION="${PROJECT_VERSION}")
