# swinglab: analytics server for magnetic compass calibration (compass swings).
cmake_minimum_required(VERSION 3.25)
project(swinglab VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 23)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

# Several build folders of one tree (debug, release, sanitizers) share compiled objects.
find_program(SWINGLAB_CCACHE ccache)
if(SWINGLAB_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${SWINGLAB_CCACHE})
endif()

option(SWINGLAB_WERROR "Treat compiler warnings as errors" OFF)
option(SWINGLAB_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(SWINGLAB_BUILD_BENCH "Build the Google Benchmark programs in bench/" ON)
option(SWINGLAB_BUILD_TESTS "Build the GoogleTest suites in test/" ON)
# libFuzzer harnesses in fuzz/: clang++ with libc++ only (libstdc++ 12 lacks a
# std::expected that clang accepts), so the libstdc++-built GoogleTest and
# Google Benchmark packages cannot be linked into this configuration.
option(SWINGLAB_FUZZ "Build the libFuzzer harnesses in fuzz/ (clang++ and libc++)" OFF)

add_compile_options(-Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion)
if(SWINGLAB_WERROR)
  add_compile_options(-Werror)
endif()
if(SWINGLAB_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
if(SWINGLAB_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "SWINGLAB_FUZZ needs clang++ (libFuzzer); configure with -DCMAKE_CXX_COMPILER=clang++-16")
  endif()
  if(SWINGLAB_BUILD_TESTS OR SWINGLAB_BUILD_BENCH)
    message(FATAL_ERROR "SWINGLAB_FUZZ builds against libc++: set SWINGLAB_BUILD_TESTS=OFF and SWINGLAB_BUILD_BENCH=OFF")
  endif()
  # The Fuzz build type (scripts/fuzz.sh) compiles as OSS-Fuzz does: -O1 keeps
  # Eigen and Beast under ASan quick to build, line tables are enough for
  # reports, and assert() stays on to catch more.
  set(CMAKE_CXX_FLAGS_FUZZ "-O1 -gline-tables-only")
  # Every library is instrumented for coverage and the sanitizers; only the
  # harnesses link libFuzzer's main (fuzz/CMakeLists.txt). A sanitizer report
  # must stop the run, so nothing recovers.
  add_compile_options(-stdlib=libc++ -fsanitize=fuzzer-no-link,address,undefined
    -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-stdlib=libc++ -fsanitize=address,undefined)
endif()

find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(SQLite3 REQUIRED)
find_package(PostgreSQL REQUIRED)
find_package(Boost 1.74 REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(FastFloat REQUIRED)
find_package(CLI11 REQUIRED)
find_package(OpenSSL REQUIRED)
find_package(ZLIB REQUIRED)

add_subdirectory(core)
add_subdirectory(io)
add_subdirectory(analysis)
add_subdirectory(simulation)
add_subdirectory(ingest)
add_subdirectory(storage)
add_subdirectory(pipeline)
add_subdirectory(server)
add_subdirectory(cli)

if(PROJECT_IS_TOP_LEVEL)
  if(SWINGLAB_BUILD_TESTS)
    enable_testing()
    find_package(GTest REQUIRED)
    include(GoogleTest)
    add_subdirectory(test)
  endif()
  if(SWINGLAB_FUZZ)
    add_subdirectory(fuzz)
  endif()
  if(SWINGLAB_BUILD_BENCH)
    find_package(benchmark REQUIRED)
    add_subdirectory(bench)
  endif()
endif()
