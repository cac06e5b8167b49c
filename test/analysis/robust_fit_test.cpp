// Tests of the robust geometric refinement against the simulator's truth: gross
// outliers, half turns, short arcs, high noise, and the calibration of the
// reported 1-sigma by Monte Carlo on full and partial turns.
#include "analysis/ellipse_fit.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <numbers>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "analysis/compensation.hpp"
#include "analysis/ellipse_refine.hpp"
#include "simulation/presets.hpp"
#include "simulation/simulator.hpp"

namespace swinglab::analysis {
namespace {

constexpr std::size_t kSamples = 720;
constexpr double kNoise = 0.005;  // 0.5% of the radius per axis

struct Case {
  simulation::SimulatedLog log;
  Eigen::Matrix2Xd points;
};

// A Table 1 "soft iron (2)" swing (Rx/Ry 1.05) of the given turns, noise and outliers.
simulation::SwingSpec spec_of(double turns, double noise, double outlier_fraction = 0.0) {
  simulation::SwingSpec spec = simulation::preset("soft2").value();
  spec.sample_count = kSamples;
  spec.rotation.turns = turns;
  spec.rotation.start_heading_deg = 30.0;
  spec.noise.sigma = noise;
  spec.noise.outlier_fraction = outlier_fraction;
  spec.noise.outlier_size = 0.3;  // a gross error: 60 noise sigmas at 0.5%
  return spec;
}

// Strong body-fixed soft iron: semi-axes 1.25 and 0.8 of H (ratio 1.56) at 0.4 rad.
simulation::SwingSpec strong_soft_iron(double turns) {
  simulation::SwingSpec spec = spec_of(turns, kNoise);
  const Eigen::Matrix2d rotation = Eigen::Rotation2Dd(0.4).toRotationMatrix();
  spec.soft_iron.setIdentity();
  spec.soft_iron.topLeftCorner<2, 2>() =
      5000.0 * rotation * Eigen::Vector2d(1.25, 0.8).asDiagonal() * rotation.transpose();
  spec.soft_iron(2, 2) = 5000.0;
  spec.hard_iron = Eigen::Vector3d(1200.0, -800.0, 0.0);
  return spec;
}

Case simulate_case(const simulation::SwingSpec& spec, std::uint64_t seed) {
  simulation::SimulatedLog log = simulation::simulate(spec, seed).value();
  Eigen::Matrix2Xd points(2, static_cast<Eigen::Index>(log.table.size()));
  for (std::size_t i = 0; i < log.table.size(); ++i) {
    points(0, static_cast<Eigen::Index>(i)) = log.table[Channel::mx][i];
    points(1, static_cast<Eigen::Index>(i)) = log.table[Channel::my][i];
  }
  return Case{std::move(log), std::move(points)};
}

// RMS about its mean of the heading error of every sample compensated with the
// ellipse, against the true heading. Samples the simulator replaced by outliers
// are left out: no ellipse can compensate them, and the comparison is of the ellipse.
double heading_rms_deg(const Case& c, const Ellipse& ellipse) {
  const Compensation compensation = make_compensation(ellipse).value();
  const std::vector<double> headings = headings_deg(compensate(compensation, c.points));
  std::vector<double> errors;
  for (std::size_t i = 0; i < headings.size(); ++i) {
    if (c.log.truth.outlier[i]) continue;
    errors.push_back(std::remainder(headings[i] - c.log.truth.heading_deg[i], 360.0));
  }
  double mean = 0.0;
  for (const double e : errors) mean += e;
  mean /= static_cast<double>(errors.size());
  double sq = 0.0;
  for (const double e : errors) sq += (e - mean) * (e - mean);
  return std::sqrt(sq / static_cast<double>(errors.size()));
}

struct Figures {
  double truth = 0.0;   // heading RMS with the true ellipse, mean over seeds
  double fitted = 0.0;  // with the fitted ellipse
  double direct = 0.0;  // with the direct fit alone (the fit before refinement)
};

// Mean heading RMS over seeds 1..seeds, printed under the name (and the first ten
// seeds' fits); every fit must succeed.
Figures heading_figures(const char* name, const simulation::SwingSpec& spec, int seeds) {
  Figures figures;
  for (int seed = 1; seed <= seeds; ++seed) {
    const Case c = simulate_case(spec, static_cast<std::uint64_t>(seed));
    const std::expected<EllipseFit, FitError> fit = fit_ellipse(c.points);
    EXPECT_TRUE(fit) << "seed " << seed << ": " << (fit ? "" : fit.error().message);
    if (!fit) continue;
    if (seed <= 10) {
      std::printf("[ figures  ] %s seed %d: predicted heading error %.3f deg, %zu outliers\n", name, seed,
                  fit->predicted_heading_error_deg, fit->outliers.size());
    }
    figures.truth += heading_rms_deg(c, c.log.truth.horizontal_ellipse) / seeds;
    figures.fitted += heading_rms_deg(c, fit->ellipse) / seeds;
    const std::expected<EllipseFit, FitError> direct = fit_ellipse(c.points, {.refine = false});
    figures.direct += direct ? heading_rms_deg(c, direct->ellipse) / seeds : std::nan("");
  }
  std::printf("[ figures  ] %s: heading RMS with the true ellipse %.4f deg, fitted %.4f deg (%.3fx), direct fit "
              "alone %.4f deg (%.3fx)\n",
              name, figures.truth, figures.fitted, figures.fitted / figures.truth, figures.direct,
              figures.direct / figures.truth);
  return figures;
}

TEST(RobustFit, GrossOutliersFlaggedAndIgnored) {
  const simulation::SwingSpec spec = spec_of(1.0, kNoise, 0.05);
  constexpr int kSeeds = 10;
  std::size_t true_outliers = 0, flagged_true = 0, flagged_false = 0;
  for (int seed = 1; seed <= kSeeds; ++seed) {
    const Case c = simulate_case(spec, static_cast<std::uint64_t>(seed));
    const std::expected<EllipseFit, FitError> fit = fit_ellipse(c.points);
    ASSERT_TRUE(fit) << fit.error().message;
    EXPECT_TRUE(std::is_sorted(fit->outliers.begin(), fit->outliers.end()));
    for (const bool outlier : c.log.truth.outlier) true_outliers += outlier ? 1 : 0;
    for (const std::size_t i : fit->outliers) (c.log.truth.outlier[i] ? flagged_true : flagged_false) += 1;
  }
  // An offset of 0.3 R in a random 3-D direction moves a sample at least 6 noise
  // sigmas off the ellipse unless it points almost vertically (0.5% of them)
  // or slides nearly along the curve.
  EXPECT_GE(static_cast<double>(flagged_true), 0.9 * static_cast<double>(true_outliers));
  EXPECT_LE(flagged_false, static_cast<std::size_t>(kSeeds));  // Tukey at 4.685 sigma: ~0.002 per seed
  const Figures figures = heading_figures("5% gross outliers", spec, kSeeds);
  EXPECT_LT(figures.fitted, figures.direct);
  EXPECT_LE(figures.fitted, 1.25 * figures.truth) << "truth " << figures.truth << " fitted " << figures.fitted;
}

// On a half turn the five parameters are strongly correlated (the centre along
// the arc's axis trades against the semi-axes), so the fitted ellipse's own
// estimation error adds to the noise in quadrature. Its least possible size is
// the Cramer-Rao bound: propagating sigma^2 (J'J)^-1 of the orthogonal
// distances (J in the five parameters, at the true ellipse) to the compensated
// heading of every sample, about its mean, gives 0.077 deg at 0.5% noise and
// 720 samples, so heading RMS 1.035x the true ellipse's (1.037x with Rx/Ry
// 1.56), at any noise level (both scale with it) -- the direct fit adds its bias
// (1.08x, as scikit-image's EllipseModel on the same samples). That excess is
// dominated by one ill-determined direction, so it varies widely from log to
// log (per seed: median 1.013x, 90th percentile 1.09x, largest of 200 1.32x) and
// a mean over 10 seeds spreads from 1.007x to 1.076x (seeds 1-10: 1.076x, where
// an orthogonal-distance maximum-likelihood fit gets 1.071x). So the figure is
// the mean over 200 seeds (standard error 0.004x): 1.035x (and 1.035x with Rx/Ry
// 1.56), where the orthogonal-distance fit gets 1.034x -- the refinement is at
// the bound, and no fit of the samples alone can be closer to the truth (only a
// prior, such as a known field magnitude).
constexpr int kHalfTurnSeeds = 200;
constexpr double kHalfTurnRatio = 1.05;

TEST(RobustFit, HalfTurnAnalysedCloseToTruth) {
  const Figures figures = heading_figures("half turn", spec_of(0.5, kNoise), kHalfTurnSeeds);
  EXPECT_LE(figures.fitted, kHalfTurnRatio * figures.truth)
      << "truth " << figures.truth << " fitted " << figures.fitted;
  EXPECT_LT(figures.fitted, figures.direct);
}

TEST(RobustFit, HalfTurnWithStrongSoftIronAnalysed) {
  const simulation::SwingSpec spec = strong_soft_iron(0.5);
  const Case c = simulate_case(spec, 3);
  EXPECT_NEAR(c.log.truth.horizontal_ellipse.rx / c.log.truth.horizontal_ellipse.ry, 1.5625, 1e-9);
  const Figures figures = heading_figures("half turn, Rx/Ry 1.56", spec, kHalfTurnSeeds);
  EXPECT_LE(figures.fitted, kHalfTurnRatio * figures.truth)
      << "truth " << figures.truth << " fitted " << figures.fitted;
  EXPECT_LT(figures.fitted, figures.direct);
}

TEST(RobustFit, QuarterTurnRefusedWithPredictionOrCloseToTruth) {
  const simulation::SwingSpec spec = spec_of(0.25, kNoise);
  for (int seed = 1; seed <= 5; ++seed) {
    const Case c = simulate_case(spec, static_cast<std::uint64_t>(seed));
    const std::expected<EllipseFit, FitError> fit = fit_ellipse(c.points);
    if (!fit) {
      std::printf("[ figures  ] 90 deg arc seed %d: %s\n", seed, fit.error().message.c_str());
      EXPECT_EQ(fit.error().kind, FitErrorKind::InsufficientCoverage) << fit.error().message;
      EXPECT_NE(fit.error().message.find("predicts a heading error of up to"), std::string::npos)
          << fit.error().message;
      continue;
    }
    const double truth = heading_rms_deg(c, c.log.truth.horizontal_ellipse);
    std::printf("[ figures  ] 90 deg arc seed %d: analysed, truth %.4f deg, fitted %.4f deg\n", seed, truth,
                heading_rms_deg(c, fit->ellipse));
    EXPECT_LE(heading_rms_deg(c, fit->ellipse), 1.5 * truth) << "seed " << seed;
  }
}

TEST(RobustFit, ShortNoisyArcRefusedQuotingPredictedError) {
  const Case c = simulate_case(spec_of(0.125, kNoise), 11);  // 45 deg
  const std::expected<EllipseFit, FitError> fit = fit_ellipse(c.points);
  ASSERT_FALSE(fit);
  EXPECT_EQ(fit.error().kind, FitErrorKind::InsufficientCoverage) << fit.error().message;
}

TEST(RobustFit, HighNoiseFullTurnNoWorseThanTheDirectFit) {
  // 2% noise: the direct fit was 1.0095x the true ellipse's heading RMS.
  const Figures figures = heading_figures("2% noise", spec_of(1.0, 0.02), 10);
  EXPECT_LE(figures.fitted, 1.0095 * figures.truth) << "truth " << figures.truth << " fitted " << figures.fitted;
  EXPECT_LE(figures.fitted, 1.001 * figures.direct);  // no worse than the direct fit beyond 0.1%
}

TEST(RobustFit, CleanFullTurnFlagsNoOutliers) {
  for (int seed = 1; seed <= 5; ++seed) {
    const Case c = simulate_case(spec_of(1.0, kNoise), static_cast<std::uint64_t>(seed));
    const std::expected<EllipseFit, FitError> fit = fit_ellipse(c.points);
    ASSERT_TRUE(fit) << fit.error().message;
    EXPECT_LE(fit->outliers.size(), 1u) << "seed " << seed;
    EXPECT_LT(fit->predicted_heading_error_deg, 0.2);
    EXPECT_GT(fit->predicted_heading_error_deg, 0.0);
  }
}

// Share of trials in which |fitted - true| <= the reported 1 sigma, per parameter.
std::vector<double> sigma_coverage(const simulation::SwingSpec& spec, int trials, bool with_phi) {
  std::vector<double> covered(with_phi ? 5 : 4, 0.0);
  for (int trial = 0; trial < trials; ++trial) {
    const Case c = simulate_case(spec, 1000 + static_cast<std::uint64_t>(trial));
    const std::expected<EllipseFit, FitError> fit = fit_ellipse(c.points);
    EXPECT_TRUE(fit) << (fit ? "" : fit.error().message);
    if (!fit) continue;
    const Ellipse& truth = c.log.truth.horizontal_ellipse;
    const double errors[5] = {fit->ellipse.center.x() - truth.center.x(), fit->ellipse.center.y() - truth.center.y(),
                              fit->ellipse.rx - truth.rx, fit->ellipse.ry - truth.ry,
                              std::remainder(fit->ellipse.phi - truth.phi, std::numbers::pi)};
    const double sigmas[5] = {fit->sigma.cx, fit->sigma.cy, fit->sigma.rx, fit->sigma.ry, fit->sigma.phi};
    for (std::size_t k = 0; k < covered.size(); ++k) {
      if (std::abs(errors[k]) <= sigmas[k]) covered[k] += 1.0 / trials;
    }
  }
  return covered;
}

TEST(RobustFit, OneSigmaCoversTheTruthAboutTwoThirdsOfTheTime) {
  // 68.3% expected; with 200 trials the binomial standard error is 3.3%, so
  // 55-80% is a 4-sigma band that still catches a sigma off by 30%.
  constexpr int kTrials = 200;
  struct Turn {
    const char* name;
    simulation::SwingSpec spec;
    bool with_phi;
  };
  const Turn turns[] = {
      {"full turn", strong_soft_iron(1.0), true},
      {"half turn", strong_soft_iron(0.5), true},
      {"three-quarter turn, Table 1 soft iron (2)", spec_of(0.75, kNoise), true},
  };
  for (const Turn& turn : turns) {
    const std::vector<double> covered = sigma_coverage(turn.spec, kTrials, turn.with_phi);
    for (std::size_t k = 0; k < covered.size(); ++k) {
      std::printf("[ figures  ] %s: parameter %zu inside 1 sigma in %.1f%% of %d trials\n", turn.name, k,
                  100.0 * covered[k], kTrials);
      EXPECT_GE(covered[k], 0.55) << turn.name << " parameter " << k;
      EXPECT_LE(covered[k], 0.80) << turn.name << " parameter " << k;
    }
  }
}


// The histogram median (every scale of the refinement comes from one) against
// the exact one, nth_element's.
double exact_median(std::vector<double> values) {
  const auto middle = static_cast<std::ptrdiff_t>(values.size() / 2);
  std::nth_element(values.begin(), values.begin() + middle, values.end());
  return values[static_cast<std::size_t>(middle)];
}

TEST(RobustFit, HistogramMedianWithinATenthPercentOfTheExactOne) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  struct Sample {
    const char* name;
    std::vector<double> values;
  };
  std::vector<Sample> samples;
  std::vector<double> gaussian(1'000'000), contaminated(1'000'000), tiny(1'000'000), small(721);
  for (double& v : gaussian) v = std::abs(0.005 * gauss(rng));
  for (double& v : contaminated) v = uniform(rng) < 0.3 ? 0.3 + 0.1 * uniform(rng) : std::abs(0.005 * gauss(rng));
  for (double& v : tiny) v = std::abs(1e-16 * gauss(rng));
  for (double& v : small) v = std::abs(gauss(rng));
  samples.push_back({"|N(0, 0.005)|", gaussian});
  samples.push_back({"30% gross outliers", contaminated});
  samples.push_back({"rounding-size residuals", tiny});
  samples.push_back({"721 values", small});
  for (const Sample& sample : samples) {
    const double exact = exact_median(sample.values);
    // Centred on the exact figure, and then 3.5x off it (still inside the window).
    for (const double reference : {exact, 3.5 * exact, exact / 3.5}) {
      MedianHistogram histogram(reference);
      for (const double v : sample.values) histogram.add(v);
      const std::optional<double> median = histogram.median();
      ASSERT_TRUE(median) << sample.name;
      EXPECT_NEAR(*median, exact, 0x1p-10 * exact) << sample.name << ", reference " << reference;
    }
    // A window that misses the median says so; the coarse histogram then finds
    // its binade, and a fine window around that finds the median.
    MedianHistogram missed(100.0 * exact);
    MedianHistogram coarse = MedianHistogram::coarse();
    for (const double v : sample.values) {
      missed.add(v);
      coarse.add(v);
    }
    EXPECT_FALSE(missed.median()) << sample.name;
    ASSERT_TRUE(coarse.median()) << sample.name;
    EXPECT_EQ(std::ilogb(*coarse.median()), std::ilogb(exact)) << sample.name;
    MedianHistogram fine(*coarse.median());
    for (const double v : sample.values) fine.add(v);
    ASSERT_TRUE(fine.median()) << sample.name;
    EXPECT_NEAR(*fine.median(), exact, 0x1p-10 * exact) << sample.name;
  }
}

// The exact MAD scale of the direct fit's Sampson residuals, computed here
// from the geometry in normalised coordinates.
double exact_scale(const Eigen::Matrix2Xd& points, const Eigen::Vector2d& mean, double spread,
                   const EllipseGeometry& g) {
  std::vector<double> abs_r;
  for (Eigen::Index i = 0; i < points.cols(); ++i) {
    const Eigen::Vector2d p = (points.col(i) - mean) / spread - Eigen::Vector2d(g.cx, g.cy);
    const double u = std::cos(g.phi) * p.x() + std::sin(g.phi) * p.y();
    const double v = -std::sin(g.phi) * p.x() + std::cos(g.phi) * p.y();
    const double G = u * u / (g.rx * g.rx) + v * v / (g.ry * g.ry) - 1.0;
    const double grad = 2.0 * std::hypot(u / (g.rx * g.rx), v / (g.ry * g.ry));
    abs_r.push_back(std::abs(G / grad));
  }
  return 1.482602218505602 * exact_median(std::move(abs_r));
}

// 2 x 10^5 samples with 5% gross outliers: the refinement's scales come from
// its passes' histograms. The scale matches the exact MAD at the same
// geometry within 0.1%, the outliers are flagged and the fit keeps to the truth.
TEST(RobustFit, LargeLogWithOutliersUsesTheHistogramScale) {
  simulation::SwingSpec spec = spec_of(1.0, kNoise, 0.05);
  spec.sample_count = 200'000;
  const Case c = simulate_case(spec, 5);
  const Eigen::Vector2d mean = c.points.rowwise().mean();
  const double spread = std::sqrt((c.points.colwise() - mean).squaredNorm() / static_cast<double>(c.points.cols()));
  const Ellipse& truth = c.log.truth.horizontal_ellipse;
  const EllipseGeometry start{(truth.center.x() - mean.x()) / spread, (truth.center.y() - mean.y()) / spread,
                              truth.rx / spread, truth.ry / spread, truth.phi};
  const RefinedEllipse direct = evaluate_ellipse(c.points, mean, spread, start, true);
  EXPECT_NEAR(direct.scale, exact_scale(c.points, mean, spread, start), 1e-3 * direct.scale);
  const RefinedEllipse refined = refine_ellipse(c.points, mean, spread, start, direct.scale);
  // The last round's scale settled within 1% of the next one, which is within
  // 0.1% of the exact MAD.
  EXPECT_NEAR(refined.scale, exact_scale(c.points, mean, spread, refined.geometry), 0.011 * refined.scale);
  // The MAD of a sample with 5% gross outliers is that of the inliers' 52.6%
  // quantile: 1.06 times the noise sigma.
  std::printf("[ figures  ] 2e5 samples, 5%% outliers: robust scale %.4f of the noise sigma, %d passes\n",
              refined.scale * spread / (kNoise * c.log.truth.radius), refined.passes);
  EXPECT_NEAR(refined.scale * spread, 1.06 * kNoise * c.log.truth.radius, 0.02 * kNoise * c.log.truth.radius);

  const std::expected<EllipseFit, FitError> fit = fit_ellipse(c.points);
  ASSERT_TRUE(fit) << fit.error().message;
  std::size_t true_outliers = 0, flagged_true = 0;
  for (const bool outlier : c.log.truth.outlier) true_outliers += outlier ? 1 : 0;
  for (const std::size_t i : fit->outliers) flagged_true += c.log.truth.outlier[i] ? 1 : 0;
  EXPECT_GE(static_cast<double>(flagged_true), 0.9 * static_cast<double>(true_outliers));
  EXPECT_LE(fit->outliers.size() - flagged_true, 10u);
  EXPECT_LT(std::abs(fit->ellipse.rx - truth.rx), 4.0 * fit->sigma.rx);
  EXPECT_LT(std::abs(fit->ellipse.ry - truth.ry), 4.0 * fit->sigma.ry);
  EXPECT_LT((fit->ellipse.center - truth.center).norm(), 4.0 * std::hypot(fit->sigma.cx, fit->sigma.cy));
}


// Noise-free samples leave residuals of rounding size, far below the scale's
// floor: the window around the floor misses their median, the coarse histogram
// places it below the floor, and the scale stays there, every sample an inlier.
TEST(RobustFit, LargeNoiseFreeLogKeepsTheScaleFloor) {
  simulation::SwingSpec spec = spec_of(1.0, 0.0);
  spec.sample_count = 100'000;
  const Case c = simulate_case(spec, 1);
  const std::expected<EllipseFit, FitError> fit = fit_ellipse(c.points);
  ASSERT_TRUE(fit) << fit.error().message;
  const Ellipse& truth = c.log.truth.horizontal_ellipse;
  EXPECT_TRUE(fit->outliers.empty());
  EXPECT_NEAR(fit->ellipse.rx, truth.rx, 1e-9 * truth.rx);
  EXPECT_NEAR(fit->ellipse.ry, truth.ry, 1e-9 * truth.ry);
  EXPECT_NEAR((fit->ellipse.center - truth.center).norm(), 0.0, 1e-9 * truth.rx);
}

}  // namespace
}  // namespace swinglab::analysis
