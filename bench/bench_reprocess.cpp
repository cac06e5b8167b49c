// Batch reprocessing throughput (logs/s): re-analyse an archive of simulated logs
// stored in a real SQLite file, as `swinglab reprocess` and the batch job do.
// SWINGLAB_BENCH_LOGS (default 10000) and SWINGLAB_BENCH_SAMPLES (default 3600) size it.
#include <benchmark/benchmark.h>

#include "bench/bench_main.hpp"

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <random>
#include <stdexcept>
#include <string>

#include "pipeline/batch.hpp"
#include "simulation/presets.hpp"
#include "simulation/simulator.hpp"
#include "storage/store.hpp"

namespace {

using namespace swinglab;

std::size_t env_size(const char* name, std::size_t fallback) {
  const char* text = std::getenv(name);
  if (text == nullptr || *text == '\0') return fallback;
  return static_cast<std::size_t>(std::stoull(text));
}

// The archive is built once per size and kept in the temp directory: building
// 10,000 logs takes longer than reprocessing them.
std::string archive_path(std::size_t logs, std::size_t samples) {
  return (std::filesystem::temp_directory_path() /
          ("swinglab-bench-reprocess-" + std::to_string(logs) + "x" + std::to_string(samples) + ".db"))
      .string();
}

storage::Store open_archive(std::size_t logs, std::size_t samples) {
  const std::string path = archive_path(logs, samples);
  storage::Result<storage::Store> opened = storage::Store::open(path);
  if (!opened) throw std::runtime_error("cannot open " + path + ": " + opened.error().message);
  storage::Store store = std::move(*opened);
  storage::Result<std::int64_t> count = store.count_logs();
  if (!count) throw std::runtime_error(count.error().message);
  if (static_cast<std::size_t>(*count) >= logs) return store;

  std::cerr << "building the archive " << path << " (" << logs << " logs of " << samples << " samples)\n";
  const auto& names = simulation::kTable1;
  for (std::size_t i = static_cast<std::size_t>(*count); i < logs; ++i) {
    std::expected<simulation::SwingSpec, simulation::SimulationError> spec =
        simulation::preset(names[i % names.size()].name);
    if (!spec) throw std::runtime_error(spec.error().message);
    spec->sample_count = samples;
    spec->accelerometer = false;  // only what the analysis reads: t, mx, my, mz, heading_ref
    std::expected<simulation::SimulatedLog, simulation::SimulationError> log = simulation::simulate(*spec, i);
    if (!log) throw std::runtime_error(log.error().message);
    storage::NewLog entry;
    entry.bytes = "bench log " + std::to_string(i);
    entry.samples = std::move(log->table);
    entry.metadata.file_name = "bench-" + std::to_string(i) + ".csv";
    entry.metadata.unit = "counts";
    entry.metadata.case_label = std::string(names[i % names.size()].name);
    storage::Result<storage::InsertOutcome> inserted = store.insert_log(entry);
    if (!inserted) throw std::runtime_error("insert_log: " + inserted.error().message);
  }
  return store;
}

void BM_ReprocessArchive(benchmark::State& state) {
  const std::size_t logs = env_size("SWINGLAB_BENCH_LOGS", 10000);
  const std::size_t samples = env_size("SWINGLAB_BENCH_SAMPLES", 3600);
  storage::Store store = open_archive(logs, samples);
  std::int64_t processed = 0;
  std::int64_t failed = 0;
  // 0: one analysis thread per core, as `swinglab reprocess` and batch jobs run.
  const std::size_t threads = env_size("SWINGLAB_BENCH_THREADS", 0);
  for (auto _ : state) {
    pipeline::BatchCallbacks callbacks;
    callbacks.analysis_threads = threads;
    std::expected<pipeline::BatchResult, pipeline::PipelineError> batch =
        pipeline::run_batch(store, {}, {}, callbacks);
    if (!batch) {
      state.SkipWithError(batch.error().message.c_str());
      return;
    }
    processed += batch->progress.done;
    failed += batch->progress.failed;
  }
  state.counters["logs"] = static_cast<double>(logs);
  state.counters["failed"] = static_cast<double>(failed);
  state.counters["logs_per_s"] = benchmark::Counter(static_cast<double>(processed), benchmark::Counter::kIsRate);
}

// One pass over 10,000 logs takes tens of seconds: a single iteration is the measurement.
BENCHMARK(BM_ReprocessArchive)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();

}  // namespace

SWINGLAB_BENCHMARK_MAIN()
