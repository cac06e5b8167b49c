# Read-only memory maps of files: how the CLI reads a log it is given and how
# the server reads an upload it spooled to disk, without copying the bytes.
add_library(swinglab_io mapped_file.cpp)
add_library(swinglab::io ALIAS swinglab_io)
target_include_directories(swinglab_io PUBLIC ${PROJECT_SOURCE_DIR})
