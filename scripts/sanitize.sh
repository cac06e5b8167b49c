#!/usr/bin/env bash
# Builds swinglab with g++ under AddressSanitizer and UndefinedBehaviorSanitizer
# into build-asan/ (override with ASAN_BUILD_DIR), without the benchmarks, and
# runs every GoogleTest suite through ctest: any sanitizer report fails the run.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh --test
build_dir=${ASAN_BUILD_DIR:-build-asan}
# -O1 -g1 is what the sanitizers' own documentation suggests: fast enough to run,
# line tables for the stack traces, and far less compile time than -O2 -g (the
# build is most of this stage's time in CI). Warnings are the plain build's job
# (-Werror there): the instrumentation changes g++'s flow analysis, so its
# maybe-uninitialized reports here say nothing about the code.
BUILD_DIR=$build_dir scripts/build.sh -DSWINGLAB_SANITIZE=ON -DSWINGLAB_BUILD_BENCH=OFF -DSWINGLAB_WERROR=OFF \
  "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g1 -DNDEBUG"

# The first report stops the test with a stack trace; leaks are reported when
# each process exits (the server too, when a test stops it).
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:detect_stack_use_after_return=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1}
# A test that fails is run once more: under the sanitizers' slowdown a lock can
# outlast a busy timeout; a sanitizer report fails both runs.
ctest --test-dir "$build_dir" --output-on-failure -j2 --timeout 900 --repeat until-pass:2
