// Google Benchmark of the whole analyze_swing pipeline (fit, compensation,
// headings, reference, deviation before/after with A-E) on a 3,600-sample log.
#include <benchmark/benchmark.h>

#include "bench/bench_main.hpp"

#include "analysis/swing_analysis.hpp"
#include "simulation/presets.hpp"
#include "simulation/simulator.hpp"

namespace {

struct Log {
  swinglab::SampleTable table;
  Eigen::Matrix2Xd points;
};

// The Table 1 "combined" case as the simulator makes it (0.5% noise, turntable column).
Log make_log() {
  Log log;
  log.table = swinglab::simulation::simulate(swinglab::simulation::preset("combined").value(), 7u).value().table;
  const std::size_t n = log.table.size();
  log.points.resize(2, static_cast<Eigen::Index>(n));
  for (std::size_t i = 0; i < n; ++i) {
    log.points(0, static_cast<Eigen::Index>(i)) = log.table[swinglab::Channel::mx][i];
    log.points(1, static_cast<Eigen::Index>(i)) = log.table[swinglab::Channel::my][i];
  }
  return log;
}

void BM_AnalyzeColumnReference(benchmark::State& state) {
  const Log log = make_log();
  swinglab::analysis::SwingOptions options;
  options.time_s = log.table[swinglab::Channel::t];
  options.reference_deg = log.table[swinglab::Channel::heading_ref];
  for (auto _ : state) {
    auto result = swinglab::analysis::analyze_swing(log.points, options);
    benchmark::DoNotOptimize(result);
  }
  state.SetItemsProcessed(state.iterations() * log.points.cols());
}
BENCHMARK(BM_AnalyzeColumnReference)->Unit(benchmark::kMillisecond);

void BM_AnalyzeUniformReference(benchmark::State& state) {
  const Log log = make_log();
  swinglab::analysis::SwingOptions options;
  options.time_s = log.table[swinglab::Channel::t];
  for (auto _ : state) {
    auto result = swinglab::analysis::analyze_swing(log.points, options);
    benchmark::DoNotOptimize(result);
  }
  state.SetItemsProcessed(state.iterations() * log.points.cols());
}
BENCHMARK(BM_AnalyzeUniformReference)->Unit(benchmark::kMillisecond);

void BM_SimulatePreset(benchmark::State& state) {
  const swinglab::simulation::SwingSpec spec = swinglab::simulation::preset("combined").value();
  for (auto _ : state) {
    auto log = swinglab::simulation::simulate(spec, 7u);
    benchmark::DoNotOptimize(log);
  }
}
BENCHMARK(BM_SimulatePreset)->Unit(benchmark::kMillisecond);

}  // namespace

SWINGLAB_BENCHMARK_MAIN()
