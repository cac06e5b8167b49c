// Parsing throughput of parse_log on ~100 MB logs generated in memory: the
// canonical CSV (shortest round-trip digits), a logger-style CSV with fixed
// decimals, and a smaller JSON columns file for comparison; each parsed from
// memory and streamed from a source that hands out the bytes as a pipe would.
#include "ingest/parse.hpp"
#include "ingest/source.hpp"

#include <benchmark/benchmark.h>

#include "bench/bench_main.hpp"

#include <algorithm>
#include <cstring>

#include <fcntl.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <numbers>
#include <random>
#include <string>

namespace {

using swinglab::Channel;
using swinglab::SampleTable;

constexpr std::size_t kTargetBytes = 100U * 1000U * 1000U;
constexpr double kSampleRateHz = 50.0;

// A slow noisy swing: heading ramps, field on an offset ellipse, small tilt.
SampleTable make_swing(std::size_t rows) {
  SampleTable table;
  std::mt19937_64 random(7);
  std::normal_distribution<double> noise(0.0, 3.0);
  for (Channel c : {Channel::t, Channel::mx, Channel::my, Channel::mz, Channel::heading_ref,
                    Channel::pitch, Channel::roll}) {
    table[c].reserve(rows);
  }
  for (std::size_t i = 0; i < rows; ++i) {
    const double t = static_cast<double>(i) / kSampleRateHz;
    const double heading = std::fmod(t * 6.0, 360.0);
    const double angle = heading * std::numbers::pi / 180.0;
    table[Channel::t].push_back(t);
    table[Channel::mx].push_back(-287.8 + 6497.2 * std::cos(angle) + noise(random));
    table[Channel::my].push_back(-310.8 - 6427.7 * std::sin(angle) + noise(random));
    table[Channel::mz].push_back(4100.0 + noise(random));
    table[Channel::heading_ref].push_back(heading);
    table[Channel::pitch].push_back(0.5 * noise(random));
    table[Channel::roll].push_back(0.5 * noise(random));
  }
  return table;
}

std::size_t rows_for(std::size_t bytes_per_row) { return kTargetBytes / bytes_per_row; }

const std::string& canonical_csv() {
  static const std::string csv = [] {
    const std::string probe = swinglab::ingest::write_csv(make_swing(1000), "mG");
    return swinglab::ingest::write_csv(make_swing(rows_for(probe.size() / 1000)), "mG");
  }();
  return csv;
}

// What a data logger typically writes: printf with a few decimals.
const std::string& fixed_decimal_csv() {
  static const std::string csv = [] {
    const SampleTable table = make_swing(rows_for(60));
    std::string out = "time_s,mag_x,mag_y,mag_z,heading,pitch,roll\n";
    out.reserve(kTargetBytes + kTargetBytes / 10);
    char line[160];
    for (std::size_t i = 0; i < table.size(); ++i) {
      const int n = std::snprintf(line, sizeof line, "%.2f,%.1f,%.1f,%.1f,%.2f,%.2f,%.2f\n",
                                  table[Channel::t][i], table[Channel::mx][i],
                                  table[Channel::my][i], table[Channel::mz][i],
                                  table[Channel::heading_ref][i], table[Channel::pitch][i],
                                  table[Channel::roll][i]);
      out.append(line, static_cast<std::size_t>(n));
    }
    return out;
  }();
  return csv;
}

const std::string& columns_json() {
  static const std::string json = [] {
    const SampleTable table = make_swing(rows_for(60) / 10);
    std::string out = "{\"metadata\":{\"unit\":\"mG\"},\"samples\":{";
    bool first_column = true;
    for (Channel c : {Channel::t, Channel::mx, Channel::my}) {
      out += first_column ? "\"" : ",\"";
      first_column = false;
      out += swinglab::channel_name(c);
      out += "\":[";
      char number[32];
      for (std::size_t i = 0; i < table.size(); ++i) {
        const int n = std::snprintf(number, sizeof number, i == 0 ? "%.2f" : ",%.2f", table[c][i]);
        out.append(number, static_cast<std::size_t>(n));
      }
      out += ']';
    }
    out += "}}";
    return out;
  }();
  return json;
}

enum class Read { InMemory, Streamed };

// threads: ParseOptions::threads (0: one per hardware thread for a log in memory).
void run(benchmark::State& state, const std::string& bytes, Read read = Read::InMemory, std::size_t threads = 0) {
  swinglab::ingest::ParseOptions options;
  options.max_bytes = bytes.size();  // the generated files exceed the 64 MiB default
  options.threads = threads;
  std::size_t samples = 0;
  for (auto _ : state) {
    swinglab::ingest::MemorySource source(bytes);
    auto parsed = read == Read::InMemory ? swinglab::ingest::parse_log(bytes, options)
                                         : swinglab::ingest::parse_log(source, options);
    if (!parsed) {
      state.SkipWithError(parsed.error().message.c_str());
      return;
    }
    samples = parsed->samples.size();
    benchmark::DoNotOptimize(parsed->samples.channels.data());
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * bytes.size()));
  state.counters["MB"] = static_cast<double>(bytes.size()) / 1e6;
  state.counters["samples"] = static_cast<double>(samples);
}

void BM_ParseCanonicalCsv(benchmark::State& state) { run(state, canonical_csv()); }
void BM_ParseFixedDecimalCsv(benchmark::State& state) { run(state, fixed_decimal_csv()); }
void BM_ParseColumnsJson(benchmark::State& state) { run(state, columns_json()); }
void BM_ParseCanonicalCsvStreamed(benchmark::State& state) { run(state, canonical_csv(), Read::Streamed); }
void BM_ParseFixedDecimalCsvStreamed(benchmark::State& state) { run(state, fixed_decimal_csv(), Read::Streamed); }
void BM_ParseColumnsJsonStreamed(benchmark::State& state) { run(state, columns_json(), Read::Streamed); }
// The in-memory CSV with the thread count fixed (the argument): one thread, the
// row loop alone, and two, the runs of lines read at once.
void BM_ParseCanonicalCsvThreads(benchmark::State& state) {
  run(state, canonical_csv(), Read::InMemory, static_cast<std::size_t>(state.range(0)));
}
void BM_ParseFixedDecimalCsvThreads(benchmark::State& state) {
  run(state, fixed_decimal_csv(), Read::InMemory, static_cast<std::size_t>(state.range(0)));
}

// Wall time, not the CPU time of the benchmark's thread: a parse that runs on
// several threads is as fast as its wall time says.
BENCHMARK(BM_ParseCanonicalCsv)->Unit(benchmark::kMillisecond)->Iterations(3)->UseRealTime();
BENCHMARK(BM_ParseFixedDecimalCsv)->Unit(benchmark::kMillisecond)->Iterations(3)->UseRealTime();
BENCHMARK(BM_ParseColumnsJson)->Unit(benchmark::kMillisecond)->Iterations(3)->UseRealTime();
BENCHMARK(BM_ParseCanonicalCsvStreamed)->Unit(benchmark::kMillisecond)->Iterations(3)->UseRealTime();
BENCHMARK(BM_ParseFixedDecimalCsvStreamed)->Unit(benchmark::kMillisecond)->Iterations(3)->UseRealTime();
BENCHMARK(BM_ParseColumnsJsonStreamed)->Unit(benchmark::kMillisecond)->Iterations(3)->UseRealTime();
BENCHMARK(BM_ParseCanonicalCsvThreads)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->Iterations(3)->UseRealTime();
BENCHMARK(BM_ParseFixedDecimalCsvThreads)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->Iterations(3)->UseRealTime();

// A file named by SWINGLAB_BENCH_CSV (bench/peers/parse_peers.py writes one and
// parses it with numpy and pandas too): read into memory once, then parsed from
// memory and streamed from the file, as `swinglab analyze FILE` reads it.
void BM_ParseFile(benchmark::State& state, const std::string& path, std::size_t threads) {
  static const std::string bytes = [&] {
    std::string out;
    if (std::FILE* f = std::fopen(path.c_str(), "rb")) {
      char block[1 << 16];
      for (std::size_t n; (n = std::fread(block, 1, sizeof block, f)) > 0;) out.append(block, n);
      std::fclose(f);
    }
    return out;
  }();
  if (bytes.empty()) {
    state.SkipWithError(("cannot read " + path).c_str());
    return;
  }
  run(state, bytes, Read::InMemory, threads);
}

void BM_ParseFileStreamed(benchmark::State& state, const std::string& path) {
  swinglab::ingest::ParseOptions options;
  options.max_bytes = std::numeric_limits<std::size_t>::max();
  std::size_t bytes = 0;
  for (auto _ : state) {
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) {
      state.SkipWithError(("cannot open " + path).c_str());
      return;
    }
    swinglab::ingest::DescriptorSource source(fd);
    bytes = source.remaining().value_or(0);
    auto parsed = swinglab::ingest::parse_log(source, options);
    ::close(fd);
    if (!parsed) {
      state.SkipWithError(parsed.error().message.c_str());
      return;
    }
    benchmark::DoNotOptimize(parsed->samples.channels.data());
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * bytes));
}

const bool kFileRegistered = [] {
  const char* path = std::getenv("SWINGLAB_BENCH_CSV");
  if (path == nullptr) return false;
  benchmark::RegisterBenchmark("BM_ParseFile", BM_ParseFile, std::string(path), std::size_t{0})
      ->Unit(benchmark::kMillisecond)->Iterations(3)->UseRealTime();
  benchmark::RegisterBenchmark("BM_ParseFileOneThread", BM_ParseFile, std::string(path), std::size_t{1})
      ->Unit(benchmark::kMillisecond)->Iterations(3)->UseRealTime();
  benchmark::RegisterBenchmark("BM_ParseFileStreamed", BM_ParseFileStreamed, std::string(path))
      ->Unit(benchmark::kMillisecond)->Iterations(3)->UseRealTime();
  return true;
}();

}  // namespace

SWINGLAB_BENCHMARK_MAIN()
