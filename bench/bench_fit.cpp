// Google Benchmark of fit_ellipse at 720 to 1e7 points: the fit is a few passes
// over the samples with memory independent of N (no N x 6 design matrix).
#include <cmath>
#include <numbers>
#include <random>

#include <benchmark/benchmark.h>

#include "analysis/ellipse_fit.hpp"

namespace {

// A Table 1 "soft iron (2)" ellipse with 0.5% noise, generated once per size.
Eigen::Matrix2Xd make_points(Eigen::Index n) {
  std::mt19937 rng(42);
  std::normal_distribution<double> noise(0.0, 0.005 * 6384.6);
  Eigen::Matrix2Xd points(2, n);
  const double c = std::cos(0.3), s = std::sin(0.3);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double t = 2.0 * std::numbers::pi * static_cast<double>(i) / static_cast<double>(n);
    const double u = 6550.9 * std::cos(t), v = 6218.3 * std::sin(t);
    points(0, i) = -104.0 + c * u - s * v + noise(rng);
    points(1, i) = 558.5 + s * u + c * v + noise(rng);
  }
  return points;
}

void BM_FitEllipse(benchmark::State& state) {
  const Eigen::Matrix2Xd points = make_points(state.range(0));
  for (auto _ : state) {
    std::expected<swinglab::analysis::EllipseFit, swinglab::analysis::FitError> fit =
        swinglab::analysis::fit_ellipse(points);
    if (!fit) state.SkipWithError(fit.error().message.c_str());
    benchmark::DoNotOptimize(fit);
  }
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_FitEllipse)->Arg(720)->Arg(100'000)->Arg(1'000'000)->Arg(10'000'000)->Unit(benchmark::kMillisecond);

// The coverage pass alone (one atan2 per sample), to show its share of the fit.
void BM_AngularCoverage(benchmark::State& state) {
  const Eigen::Matrix2Xd points = make_points(state.range(0));
  const Eigen::Vector2d center(-104.0, 558.5);
  for (auto _ : state) benchmark::DoNotOptimize(swinglab::analysis::angular_coverage(points, center));
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_AngularCoverage)->Arg(1'000'000)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
