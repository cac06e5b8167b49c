// Import time for 1,000 rotation logs of 3,600 samples into a fresh SQLite
// file: Store::insert_log with bytes, columnar samples and a queued analysis job.
#include "ingest/parse.hpp"
#include "storage/store.hpp"

#include <benchmark/benchmark.h>

#include "bench/bench_main.hpp"

#include <cmath>
#include <filesystem>
#include <string>
#include <unistd.h>
#include <vector>

namespace {

namespace fs = std::filesystem;
using swinglab::Channel;
using swinglab::SampleTable;

constexpr int kLogs = 1000;
constexpr std::size_t kSamples = 3600;  // one turn at 10 Hz over 6 minutes

// A hard-iron swing (Table 1, "hard iron (1)") with a per-log phase so that
// every file, and so every content hash, differs.
SampleTable make_samples(int seed) {
  SampleTable samples;
  for (std::size_t i = 0; i < kSamples; ++i) {
    const double heading = 360.0 * static_cast<double>(i) / static_cast<double>(kSamples);
    const double angle = heading * M_PI / 180.0 + 1e-3 * seed;
    samples[Channel::t].push_back(0.1 * static_cast<double>(i));
    samples[Channel::mx].push_back(480.8 + 6491.1 * std::cos(angle));
    samples[Channel::my].push_back(5734.0 - 6436.9 * std::sin(angle));
    samples[Channel::mz].push_back(-41000.0 + 3.0 * std::sin(3.0 * angle));
    samples[Channel::heading_ref].push_back(heading);
  }
  return samples;
}

std::vector<swinglab::storage::NewLog> make_logs() {
  std::vector<swinglab::storage::NewLog> logs;
  logs.reserve(kLogs);
  for (int i = 0; i < kLogs; ++i) {
    swinglab::storage::NewLog log;
    log.samples = make_samples(i);
    log.bytes = swinglab::ingest::write_csv(log.samples, "counts");
    log.metadata.file_name = "swing-" + std::to_string(i) + ".csv";
    log.metadata.source_format = "csv";
    log.metadata.unit = "counts";
    log.metadata.device_id = "hmr3000-" + std::to_string(i % 4);
    log.metadata.case_label = "hard_iron";
    log.metadata.session_id = "bench-" + std::to_string(i / 100);
    log.metadata.tags = {"bench", "turntable"};
    log.enqueue_analysis = true;
    log.analysis_payload = R"({"parameters":"default"})";
    logs.push_back(std::move(log));
  }
  return logs;
}

void BM_Import1000Logs(benchmark::State& state) {
  static const std::vector<swinglab::storage::NewLog> logs = make_logs();
  const fs::path dir = fs::temp_directory_path() / ("swinglab-bench-import-" + std::to_string(::getpid()));
  std::int64_t bytes = 0;
  for (const auto& log : logs) bytes += static_cast<std::int64_t>(log.bytes.size());
  for (auto _ : state) {
    state.PauseTiming();
    fs::remove_all(dir);
    fs::create_directories(dir);
    state.ResumeTiming();
    // Opening (and migrating) the fresh file is part of an import run.
    auto store = swinglab::storage::Store::open((dir / "bench.db").string());
    if (!store) {
      state.SkipWithError(store.error().message.c_str());
      break;
    }
    for (const auto& log : logs) {
      auto outcome = store->insert_log(log);
      if (!outcome || outcome->duplicate) {
        state.SkipWithError(outcome ? "unexpected duplicate" : outcome.error().message.c_str());
        break;
      }
    }
  }
  state.counters["logs_per_s"] =
      benchmark::Counter(static_cast<double>(kLogs), benchmark::Counter::kIsIterationInvariantRate);
  state.SetBytesProcessed(state.iterations() * bytes);
  fs::remove_all(dir);
}
BENCHMARK(BM_Import1000Logs)->Unit(benchmark::kMillisecond)->Iterations(1)->Repetitions(3)->UseRealTime();

}  // namespace

SWINGLAB_BENCHMARK_MAIN()
