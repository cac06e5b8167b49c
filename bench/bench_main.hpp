// main() of the Google Benchmark programs, with the executable's allocator
// settings (core/allocator.hpp) so that the figures are those of swinglab.
#pragma once

#include <benchmark/benchmark.h>

#include "core/allocator.hpp"

#define SWINGLAB_BENCHMARK_MAIN()                                 \
  int main(int argc, char** argv) {                               \
    swinglab::tune_allocator();                                   \
    ::benchmark::Initialize(&argc, argv);                         \
    if (::benchmark::ReportUnrecognizedArguments(argc, argv)) return 1; \
    ::benchmark::RunSpecifiedBenchmarks();                        \
    ::benchmark::Shutdown();                                      \
    return 0;                                                     \
  }
