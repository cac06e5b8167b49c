// Google Benchmark of fit_ellipse at 720 to 1e7 points: the direct fit alone (a
// few passes, memory independent of N), the robust geometric refinement after it
// (one fused pass per iteration, its scale from histograms the passes fill), and
// both on data with 5% outliers.
#include <cmath>
#include <cstddef>
#include <numbers>
#include <random>

#include <benchmark/benchmark.h>

#include "bench/bench_main.hpp"

#include "analysis/ellipse_fit.hpp"
#include "analysis/ellipse_refine.hpp"

namespace {

// A Table 1 "soft iron (2)" ellipse with 0.5% noise, generated once per size;
// outlier_fraction of the samples are moved by 0.3 of the radius in a random direction.
Eigen::Matrix2Xd make_points(Eigen::Index n, double outlier_fraction = 0.0) {
  std::mt19937 rng(42);
  std::normal_distribution<double> noise(0.0, 0.005 * 6384.6);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  Eigen::Matrix2Xd points(2, n);
  const double c = std::cos(0.3), s = std::sin(0.3);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double t = 2.0 * std::numbers::pi * static_cast<double>(i) / static_cast<double>(n);
    const double u = 6550.9 * std::cos(t), v = 6218.3 * std::sin(t);
    points(0, i) = -104.0 + c * u - s * v + noise(rng);
    points(1, i) = 558.5 + s * u + c * v + noise(rng);
    if (outlier_fraction > 0.0 && uniform(rng) < outlier_fraction) {
      const double angle = 2.0 * std::numbers::pi * uniform(rng);
      points(0, i) += 0.3 * 6384.6 * std::cos(angle);
      points(1, i) += 0.3 * 6384.6 * std::sin(angle);
    }
  }
  return points;
}

// threads 0: one per hardware thread, the default.
void run_fit(benchmark::State& state, const Eigen::Matrix2Xd& points, bool refine, std::size_t threads = 0) {
  for (auto _ : state) {
    std::expected<swinglab::analysis::EllipseFit, swinglab::analysis::FitError> fit =
        swinglab::analysis::fit_ellipse(points, {.refine = refine, .threads = threads});
    if (!fit) state.SkipWithError(fit.error().message.c_str());
    benchmark::DoNotOptimize(fit);
  }
  state.SetItemsProcessed(state.iterations() * state.range(0));
}

// The direct fit alone (Halir-Flusser, covariance from the plain residuals).
void BM_FitEllipse(benchmark::State& state) { run_fit(state, make_points(state.range(0)), false); }
BENCHMARK(BM_FitEllipse)->Arg(720)->Arg(100'000)->Arg(1'000'000)->Arg(10'000'000)->Unit(benchmark::kMillisecond);

// The same on the calling thread alone: what the threads of BM_FitEllipse gain.
void BM_FitEllipseOneThread(benchmark::State& state) { run_fit(state, make_points(state.range(0)), false, 1); }
BENCHMARK(BM_FitEllipseOneThread)->Arg(720)->Arg(100'000)->Arg(1'000'000)->Arg(10'000'000)->Unit(benchmark::kMillisecond);

// The default fit: direct fit, then the robust geometric refinement.
void BM_FitEllipseRobust(benchmark::State& state) { run_fit(state, make_points(state.range(0)), true); }
BENCHMARK(BM_FitEllipseRobust)->Arg(720)->Arg(100'000)->Arg(1'000'000)->Arg(10'000'000)->Unit(benchmark::kMillisecond);

// The direct fit alone on the data with 5% gross outliers: what the refinement
// on them costs is measured against this.
void BM_FitEllipseOutliers(benchmark::State& state) { run_fit(state, make_points(state.range(0), 0.05), false); }
BENCHMARK(BM_FitEllipseOutliers)->Arg(720)->Arg(1'000'000)->Unit(benchmark::kMillisecond);

// The default fit with 5% gross outliers, where the refinement has most to do.
void BM_FitEllipseRobustOutliers(benchmark::State& state) {
  run_fit(state, make_points(state.range(0), 0.05), true);
}
BENCHMARK(BM_FitEllipseRobustOutliers)->Arg(720)->Arg(1'000'000)->Unit(benchmark::kMillisecond);

// The direct fit's residual pass alone (Sampson residual and its 5x5
// information, fused), to show its share of BM_FitEllipse; the rest is the
// scan, the moments and the coverage pass.
void BM_EvaluateEllipse(benchmark::State& state) {
  const Eigen::Matrix2Xd points = make_points(state.range(0));
  const Eigen::Vector2d mean = points.rowwise().mean();
  const double spread = std::sqrt((points.colwise() - mean).squaredNorm() / static_cast<double>(points.cols()));
  const swinglab::analysis::EllipseGeometry geometry{(-104.0 - mean.x()) / spread, (558.5 - mean.y()) / spread,
                                                     6550.9 / spread, 6218.3 / spread, 0.3};
  for (auto _ : state) benchmark::DoNotOptimize(swinglab::analysis::evaluate_ellipse(points, mean, spread, geometry));
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_EvaluateEllipse)->Arg(1'000'000)->Arg(10'000'000)->Unit(benchmark::kMillisecond);

// The coverage pass alone (sector and 0.1-deg bin by comparisons), to show its share of the fit.
void BM_AngularCoverage(benchmark::State& state) {
  const Eigen::Matrix2Xd points = make_points(state.range(0));
  const Eigen::Vector2d center(-104.0, 558.5);
  for (auto _ : state) benchmark::DoNotOptimize(swinglab::analysis::angular_coverage(points, center));
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_AngularCoverage)->Arg(1'000'000)->Arg(10'000'000)->Unit(benchmark::kMillisecond);

}  // namespace

SWINGLAB_BENCHMARK_MAIN()
