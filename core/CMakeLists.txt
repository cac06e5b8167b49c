# Plain data types shared by ingest, storage and server (header-only).
add_library(swinglab_core INTERFACE)
add_library(swinglab::core ALIAS swinglab_core)
target_include_directories(swinglab_core INTERFACE ${PROJECT_SOURCE_DIR})
