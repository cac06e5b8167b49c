// Tests of the ellipse fit: geometry, conditioning, noise and uncertainty,
// canonical form, every failure kind, and real HMC5883L recordings.
#include "analysis/ellipse_fit.hpp"

#include <cmath>
#include <fstream>
#include <limits>
#include <numbers>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace swinglab::analysis {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;

struct Truth {
  double cx, cy, rx, ry, phi;
};

// Points p = c + R(phi) (rx cos t, ry sin t) for t evenly spaced over [t0, t0 + arc),
// with Gaussian noise of the given standard deviation on each coordinate.
Eigen::Matrix2Xd ellipse_points(const Truth& e, int n, double noise = 0.0, unsigned seed = 1, double arc = 2.0 * kPi,
                                double t0 = 0.0) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  Eigen::Matrix2Xd points(2, n);
  const double c = std::cos(e.phi), s = std::sin(e.phi);
  for (int i = 0; i < n; ++i) {
    const double t = t0 + arc * i / n;
    const double u = e.rx * std::cos(t), v = e.ry * std::sin(t);
    points(0, i) = e.cx + c * u - s * v + noise * gauss(rng);
    points(1, i) = e.cy + s * u + c * v + noise * gauss(rng);
  }
  return points;
}

// Smallest difference between two axis directions (defined modulo pi).
double axis_difference(double a, double b) { return std::abs(std::remainder(a - b, kPi)); }

// Reads two columns of a real log's mag.csv (header t,mx,my,mz,...).
Eigen::Matrix2Xd read_columns(const std::string& path, int col_x, int col_y) {
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << path;
  std::string line;
  std::getline(in, line);  // header
  std::vector<double> xs, ys;
  while (std::getline(in, line)) {
    std::vector<double> fields;
    std::stringstream row(line);
    std::string cell;
    while (std::getline(row, cell, ',')) fields.push_back(std::stod(cell));
    xs.push_back(fields.at(static_cast<std::size_t>(col_x)));
    ys.push_back(fields.at(static_cast<std::size_t>(col_y)));
  }
  Eigen::Matrix2Xd points(2, static_cast<Eigen::Index>(xs.size()));
  for (std::size_t i = 0; i < xs.size(); ++i) {
    points(0, static_cast<Eigen::Index>(i)) = xs[i];
    points(1, static_cast<Eigen::Index>(i)) = ys[i];
  }
  return points;
}

const std::string kHmc = std::string(SWINGLAB_REAL_LOGS_DIR) + "/sunsided-hmc5883l/";

TEST(EllipseFit, RecoversRotatedEllipse) {
  const Truth truth{3.0, -2.0, 5.0, 2.0, 0.6};
  const std::expected<EllipseFit, FitError> fit = fit_ellipse(ellipse_points(truth, 50));
  ASSERT_TRUE(fit) << fit.error().message;
  EXPECT_NEAR(fit->ellipse.center.x(), 3.0, 1e-10);
  EXPECT_NEAR(fit->ellipse.center.y(), -2.0, 1e-10);
  EXPECT_NEAR(fit->ellipse.rx, 5.0, 1e-10);
  EXPECT_NEAR(fit->ellipse.ry, 2.0, 1e-10);
  EXPECT_NEAR(fit->ellipse.phi, 0.6, 1e-10);
  EXPECT_NEAR(fit->axis_ratio, 2.5, 1e-10);
  EXPECT_LT(fit->rms_residual, 1e-10);
  EXPECT_EQ(fit->point_count, 50u);
  EXPECT_TRUE(fit->phi_determined);

  // Fitzgibbon constraint and the conic vanishing on the input points.
  const std::array<double, 6>& q = fit->conic;
  EXPECT_NEAR(4.0 * q[0] * q[2] - q[1] * q[1], 1.0, 1e-12);
  const Eigen::Matrix2Xd points = ellipse_points(truth, 50);
  for (Eigen::Index i = 0; i < points.cols(); ++i) {
    const double x = points(0, i), y = points(1, i);
    EXPECT_NEAR(q[0] * x * x + q[1] * x * y + q[2] * y * y + q[3] * x + q[4] * y + q[5], 0.0, 1e-10);
  }
  // The conic's centre and orientation agree with the geometric parameters.
  const double det = 4.0 * q[0] * q[2] - q[1] * q[1];
  EXPECT_NEAR((q[1] * q[4] - 2.0 * q[2] * q[3]) / det, 3.0, 1e-10);
  EXPECT_NEAR((q[1] * q[3] - 2.0 * q[0] * q[4]) / det, -2.0, 1e-10);
}

TEST(EllipseFit, FitsFarFromOrigin) {
  const Truth truth{1e6, -1e6, 6497.2, 6127.7, 0.7};
  const std::expected<EllipseFit, FitError> fit = fit_ellipse(ellipse_points(truth, 720));
  ASSERT_TRUE(fit) << fit.error().message;
  EXPECT_NEAR(fit->ellipse.center.x() / 1e6, 1.0, 1e-6 * 6497.2 / 1e6);
  EXPECT_NEAR(fit->ellipse.center.y() / -1e6, 1.0, 1e-6 * 6497.2 / 1e6);
  EXPECT_NEAR(fit->ellipse.rx / truth.rx, 1.0, 1e-6);
  EXPECT_NEAR(fit->ellipse.ry / truth.ry, 1.0, 1e-6);
  EXPECT_NEAR(fit->ellipse.phi, truth.phi, 1e-6);
  EXPECT_NEAR(4.0 * fit->conic[0] * fit->conic[2] - fit->conic[1] * fit->conic[1], 1.0, 1e-9);
}

// The moments are taken around a frame guessed from every (N / 1024)-th sample,
// then moved to the mean by the binomial theorem: with every guessing sample on
// one eighth of the turn (a guess a radius off the centre), far from the origin
// where the centring matters, the direct fit is the one of the samples in turn
// order, to rounding.
TEST(EllipseFit, DoesNotDependOnWhichSamplesGuessTheFrame) {
  const Truth truth{1e6, -1e6, 6497.2, 6127.7, 0.7};
  constexpr int kCount = 8192, kStride = kCount / 1024;
  const Eigen::Matrix2Xd points = ellipse_points(truth, kCount, 0.005 * truth.rx, 7);
  Eigen::Matrix2Xd skewed(2, kCount);
  int first_eighth = 0, rest = kCount / kStride;
  for (int i = 0; i < kCount; ++i) skewed.col(i) = points.col(i % kStride == 0 ? first_eighth++ : rest++);
  const std::expected<EllipseFit, FitError> in_turn = fit_ellipse(points, {.refine = false});
  const std::expected<EllipseFit, FitError> guessed_off = fit_ellipse(skewed, {.refine = false});
  ASSERT_TRUE(in_turn) << in_turn.error().message;
  ASSERT_TRUE(guessed_off) << guessed_off.error().message;
  const double tolerance = 1e-9 * truth.rx;  // rounding of sums of 8192 fourth powers, not a digit of the fit
  EXPECT_NEAR(guessed_off->ellipse.center.x(), in_turn->ellipse.center.x(), tolerance);
  EXPECT_NEAR(guessed_off->ellipse.center.y(), in_turn->ellipse.center.y(), tolerance);
  EXPECT_NEAR(guessed_off->ellipse.rx, in_turn->ellipse.rx, tolerance);
  EXPECT_NEAR(guessed_off->ellipse.ry, in_turn->ellipse.ry, tolerance);
  EXPECT_NEAR(guessed_off->ellipse.phi, in_turn->ellipse.phi, 1e-9);
  EXPECT_NEAR(guessed_off->rms_residual, in_turn->rms_residual, tolerance);
  EXPECT_NEAR(in_turn->ellipse.rx / truth.rx, 1.0, 1e-3);
}

// The passes over many samples sum them in parts of a fixed size, added in
// part order whichever thread summed them: one thread, two or three give the
// same fit to the bit, direct or refined.
TEST(EllipseFit, DoesNotDependOnTheThreadCount) {
  const Truth truth{-104.0, 558.5, 6550.9, 6218.3, 0.3};
  Eigen::Matrix2Xd points = ellipse_points(truth, 600'000, 0.005 * truth.rx, 11);
  // Every 97th sample pulled 30% towards the centre: outliers in every part,
  // which the refined fit lists in sample order whichever thread found them.
  for (Eigen::Index i = 0; i < points.cols(); i += 97) {
    points.col(i) = Eigen::Vector2d(truth.cx, truth.cy) + 0.7 * (points.col(i) - Eigen::Vector2d(truth.cx, truth.cy));
  }
  for (const bool refine : {false, true}) {
    const std::expected<EllipseFit, FitError> one = fit_ellipse(points, {.refine = refine, .threads = 1});
    ASSERT_TRUE(one) << one.error().message;
    for (const std::size_t threads : {std::size_t{2}, std::size_t{3}}) {
      SCOPED_TRACE(testing::Message() << "refine " << refine << ", threads " << threads);
      const std::expected<EllipseFit, FitError> more = fit_ellipse(points, {.refine = refine, .threads = threads});
      ASSERT_TRUE(more) << more.error().message;
      EXPECT_EQ(more->ellipse.center.x(), one->ellipse.center.x());
      EXPECT_EQ(more->ellipse.center.y(), one->ellipse.center.y());
      EXPECT_EQ(more->ellipse.rx, one->ellipse.rx);
      EXPECT_EQ(more->ellipse.ry, one->ellipse.ry);
      EXPECT_EQ(more->ellipse.phi, one->ellipse.phi);
      EXPECT_EQ(more->sigma.cx, one->sigma.cx);
      EXPECT_EQ(more->sigma.cy, one->sigma.cy);
      EXPECT_EQ(more->sigma.rx, one->sigma.rx);
      EXPECT_EQ(more->sigma.ry, one->sigma.ry);
      EXPECT_EQ(more->sigma.phi, one->sigma.phi);
      EXPECT_EQ(more->rms_residual, one->rms_residual);
      EXPECT_EQ(more->predicted_heading_error_deg, one->predicted_heading_error_deg);
      EXPECT_EQ(more->outliers, one->outliers);
      EXPECT_EQ(more->coverage.samples_per_sector, one->coverage.samples_per_sector);
      EXPECT_EQ(more->coverage.occupied_sectors, one->coverage.occupied_sectors);
      EXPECT_EQ(more->coverage.largest_gap_deg, one->coverage.largest_gap_deg);
      EXPECT_EQ(more->coverage.full_turn, one->coverage.full_turn);
    }
    EXPECT_NEAR(one->ellipse.rx / truth.rx, 1.0, refine ? 1e-3 : 2e-2);
    if (refine) {
      // Each pulled sample, and perhaps a few of the noise's far tail.
      EXPECT_GE(one->outliers.size(), static_cast<std::size_t>((points.cols() + 96) / 97));
      EXPECT_LE(one->outliers.size(), static_cast<std::size_t>((points.cols() + 96) / 97 + 20));
    }
  }
}

TEST(EllipseFit, NoisyFitWithinTolerance) {
  // Table 1's soft iron (2) case: axis ratio 1.053, so phi is determined.
  const Truth truth{-104.0, 558.5, 6550.9, 6218.3, 0.3};
  const double radius = 0.5 * (truth.rx + truth.ry);
  const std::expected<EllipseFit, FitError> fit = fit_ellipse(ellipse_points(truth, 3600, 0.005 * radius, 7));
  ASSERT_TRUE(fit) << fit.error().message;
  EXPECT_NEAR(fit->ellipse.center.x(), truth.cx, 0.002 * radius);
  EXPECT_NEAR(fit->ellipse.center.y(), truth.cy, 0.002 * radius);
  EXPECT_NEAR(fit->ellipse.rx, truth.rx, 0.002 * radius);
  EXPECT_NEAR(fit->ellipse.ry, truth.ry, 0.002 * radius);
  EXPECT_NEAR(fit->ellipse.phi, truth.phi, 1.0 * kDeg);
  EXPECT_TRUE(fit->phi_determined);
  // Sampson distance of isotropic noise: about the per-coordinate sigma.
  EXPECT_NEAR(fit->rms_residual_pct, 0.5, 0.05);
  EXPECT_TRUE(fit->coverage.full_turn);
}

TEST(EllipseFit, RecoversTableOneCasesAndFlagsNearCircularPhi) {
  // The seed paper's six fitted ellipses (Table 1), simulated with 0.5% noise.
  const Truth cases[] = {{-287.8, -310.8, 6497.2, 6427.7, 0.7}, {480.8, 5734.0, 6491.1, 6436.9, -0.2},
                         {4665.3, -1940.8, 6494.4, 6434.3, 0.6}, {-261.7, -72.1, 7140.4, 7083.2, 0.9},
                         {-104.0, 558.5, 6550.9, 6218.3, 0.3},   {-627.8, 5847.4, 7196.0, 7246.8, 0.8}};
  unsigned seed = 100;
  for (const Truth& paper : cases) {
    // Canonical form: the combined case lists Rx < Ry, i.e. the major axis at phi + 90 deg.
    const Truth truth = paper.rx >= paper.ry ? paper : Truth{paper.cx, paper.cy, paper.ry, paper.rx, paper.phi + kPi / 2};
    const double radius = 0.5 * (truth.rx + truth.ry);
    const std::expected<EllipseFit, FitError> fit = fit_ellipse(ellipse_points(truth, 3600, 0.005 * radius, ++seed));
    ASSERT_TRUE(fit) << fit.error().message;
    EXPECT_NEAR(fit->ellipse.center.x(), truth.cx, 0.002 * radius) << "case cx " << paper.cx;
    EXPECT_NEAR(fit->ellipse.center.y(), truth.cy, 0.002 * radius) << "case cx " << paper.cx;
    EXPECT_NEAR(fit->ellipse.rx, truth.rx, 0.002 * radius) << "case cx " << paper.cx;
    EXPECT_NEAR(fit->ellipse.ry, truth.ry, 0.002 * radius) << "case cx " << paper.cx;
    if (truth.rx / truth.ry - 1.0 > 0.02) {
      EXPECT_TRUE(fit->phi_determined) << "case cx " << paper.cx;
      EXPECT_LT(axis_difference(fit->ellipse.phi, truth.phi), 1.0 * kDeg) << "case cx " << paper.cx;
    } else {
      EXPECT_FALSE(fit->phi_determined) << "case cx " << paper.cx;
    }
  }
}

TEST(EllipseFit, SigmaConsistentWithErrorsOverSeeds) {
  const Truth truth{-287.8, -310.8, 6800.0, 6300.0, -0.4};
  const double radius = 0.5 * (truth.rx + truth.ry);
  constexpr int kSeeds = 40;
  double sum_z2 = 0.0;
  int count = 0;
  for (unsigned seed = 1; seed <= kSeeds; ++seed) {
    const std::expected<EllipseFit, FitError> fit = fit_ellipse(ellipse_points(truth, 3600, 0.005 * radius, seed));
    ASSERT_TRUE(fit) << fit.error().message;
    const double errors[5] = {fit->ellipse.center.x() - truth.cx, fit->ellipse.center.y() - truth.cy,
                              fit->ellipse.rx - truth.rx, fit->ellipse.ry - truth.ry,
                              std::remainder(fit->ellipse.phi - truth.phi, kPi)};
    const double sigmas[5] = {fit->sigma.cx, fit->sigma.cy, fit->sigma.rx, fit->sigma.ry, fit->sigma.phi};
    for (int k = 0; k < 5; ++k) {
      ASSERT_GT(sigmas[k], 0.0);
      EXPECT_LT(std::abs(errors[k]), 4.0 * sigmas[k]) << "parameter " << k << " seed " << seed;
      sum_z2 += (errors[k] / sigmas[k]) * (errors[k] / sigmas[k]);
      ++count;
    }
  }
  // The normalised errors should have unit variance: neither over- nor under-stated.
  const double rms_z = std::sqrt(sum_z2 / count);
  EXPECT_GT(rms_z, 0.7);
  EXPECT_LT(rms_z, 1.4);
}

TEST(EllipseFit, PhiUndeterminedForCircle) {
  const Truth truth{10.0, 20.0, 100.0, 100.0, 0.0};
  const std::expected<EllipseFit, FitError> fit = fit_ellipse(ellipse_points(truth, 3600, 0.5, 3));
  ASSERT_TRUE(fit) << fit.error().message;
  EXPECT_FALSE(fit->phi_determined);
  EXPECT_GT(fit->sigma.phi, 2.0 * kDeg);
  EXPECT_NEAR(fit->ellipse.rx, 100.0, 0.2);
  EXPECT_NEAR(fit->ellipse.ry, 100.0, 0.2);
}

TEST(EllipseFit, PhiUndeterminedForExactCircle) {
  const Truth truth{0.0, 0.0, 1.0, 1.0, 0.0};
  const std::expected<EllipseFit, FitError> fit = fit_ellipse(ellipse_points(truth, 360));
  ASSERT_TRUE(fit) << fit.error().message;
  EXPECT_FALSE(fit->phi_determined);
  EXPECT_TRUE(std::isfinite(fit->sigma.phi));
  EXPECT_NEAR(fit->axis_ratio, 1.0, 1e-9);
}

TEST(EllipseFit, PhiUndeterminedForOnePercentEccentricity) {
  const Truth truth{0.0, 0.0, 101.0, 100.0, 0.5};
  const std::expected<EllipseFit, FitError> fit = fit_ellipse(ellipse_points(truth, 3600, 0.5, 4));
  ASSERT_TRUE(fit) << fit.error().message;
  EXPECT_FALSE(fit->phi_determined);
  EXPECT_NEAR(fit->axis_ratio, 1.01, 0.002);
}

TEST(EllipseFit, PhiDeterminedWithinOneDegreeForFivePercent) {
  const Truth truth{0.0, 0.0, 105.0, 100.0, -1.2};
  const std::expected<EllipseFit, FitError> fit = fit_ellipse(ellipse_points(truth, 3600, 0.5, 5));
  ASSERT_TRUE(fit) << fit.error().message;
  EXPECT_TRUE(fit->phi_determined);
  EXPECT_LT(axis_difference(fit->ellipse.phi, truth.phi), 1.0 * kDeg);
  EXPECT_LT(fit->sigma.phi, 1.0 * kDeg);
}

TEST(EllipseFit, CanonicalFormNearQuarterTurn) {
  // Major axis at +89.9 and -89.9 deg: each keeps its side of the range.
  for (const double degrees : {89.9, -89.9}) {
    const std::expected<EllipseFit, FitError> fit =
        fit_ellipse(ellipse_points(Truth{1.0, 2.0, 8.0, 3.0, degrees * kDeg}, 100));
    ASSERT_TRUE(fit) << fit.error().message;
    EXPECT_NEAR(fit->ellipse.phi, degrees * kDeg, 1e-9);
    EXPECT_NEAR(fit->ellipse.rx, 8.0, 1e-9);
  }
  // Given with the minor axis first (rx < ry at phi = 0): reported as the
  // major axis along +90 deg, inside (-pi/2, pi/2].
  const std::expected<EllipseFit, FitError> fit = fit_ellipse(ellipse_points(Truth{0.0, 0.0, 3.0, 5.0, 0.0}, 100));
  ASSERT_TRUE(fit) << fit.error().message;
  EXPECT_NEAR(fit->ellipse.rx, 5.0, 1e-9);
  EXPECT_NEAR(fit->ellipse.ry, 3.0, 1e-9);
  EXPECT_GT(fit->ellipse.phi, -kPi / 2.0);
  EXPECT_LE(fit->ellipse.phi, kPi / 2.0);
  EXPECT_LT(axis_difference(fit->ellipse.phi, kPi / 2.0), 1e-9);
  EXPECT_GE(fit->axis_ratio, 1.0);
}

TEST(EllipseFit, TooFewPointsRefused) {
  const std::expected<EllipseFit, FitError> fit = fit_ellipse(ellipse_points(Truth{0, 0, 2, 1, 0}, 4));
  ASSERT_FALSE(fit);
  EXPECT_EQ(fit.error().kind, FitErrorKind::TooFewPoints);
  EXPECT_NE(fit.error().message.find("4 given"), std::string::npos) << fit.error().message;
}

TEST(EllipseFit, FivePointsInterpolate) {
  const std::expected<EllipseFit, FitError> fit = fit_ellipse(ellipse_points(Truth{1, 1, 2, 1, 0.3}, 5));
  ASSERT_TRUE(fit) << fit.error().message;
  EXPECT_NEAR(fit->ellipse.rx, 2.0, 1e-9);
  EXPECT_FALSE(fit->phi_determined);  // no residual degrees of freedom
}

TEST(EllipseFit, NonFiniteRefusedWithIndex) {
  Eigen::Matrix2Xd points = ellipse_points(Truth{0, 0, 2, 1, 0}, 20);
  points(1, 13) = std::numeric_limits<double>::quiet_NaN();
  const std::expected<EllipseFit, FitError> fit = fit_ellipse(points);
  ASSERT_FALSE(fit);
  EXPECT_EQ(fit.error().kind, FitErrorKind::NonFinite);
  EXPECT_NE(fit.error().message.find("point 13"), std::string::npos) << fit.error().message;
}

TEST(EllipseFit, ConstantPointsRefusedAsDegenerateSpread) {
  Eigen::Matrix2Xd points(2, 100);
  points.row(0).setConstant(0.1794);
  points.row(1).setConstant(-0.1149);
  const std::expected<EllipseFit, FitError> fit = fit_ellipse(points);
  ASSERT_FALSE(fit);
  EXPECT_EQ(fit.error().kind, FitErrorKind::DegenerateSpread);
}

TEST(EllipseFit, NoiseBlobRefusedAsDegenerateSpread) {
  std::mt19937 rng(11);
  std::normal_distribution<double> gauss(0.0, 0.002);
  Eigen::Matrix2Xd points(2, 5000);
  for (Eigen::Index i = 0; i < points.cols(); ++i) {
    points(0, i) = 0.18 + gauss(rng);
    points(1, i) = -0.11 + gauss(rng);
  }
  const std::expected<EllipseFit, FitError> fit = fit_ellipse(points);
  ASSERT_FALSE(fit);
  EXPECT_EQ(fit.error().kind, FitErrorKind::DegenerateSpread) << fit.error().message;
}

TEST(EllipseFit, RealStaticLogRefused) {
  // HMC5883L lying still: 9486 samples, a quantised noise blob of ~0.002 Gauss.
  const Eigen::Matrix2Xd points = read_columns(kHmc + "set-2_unmoved-with-x-pointing-forward/mag.csv", 1, 2);
  ASSERT_EQ(points.cols(), 9486);
  const std::expected<EllipseFit, FitError> fit = fit_ellipse(points);
  ASSERT_FALSE(fit);
  EXPECT_EQ(fit.error().kind, FitErrorKind::DegenerateSpread);
  EXPECT_NE(fit.error().message.find("do not trace a curve"), std::string::npos) << fit.error().message;
}

TEST(EllipseFit, RealLevelSwingFitted) {
  // HMC5883L turned twice counter-clockwise about a vertical z: mx, my trace the
  // ellipse. Hand-held, so the tilt wobbles and the radius varies 0.15-0.29 Gauss:
  // the measured RMS residual is 9.9% of the mean radius.
  const Eigen::Matrix2Xd points = read_columns(kHmc + "set-2_rotate-ccw-around-z-pointing-up/mag.csv", 1, 2);
  ASSERT_EQ(points.cols(), 1860);
  const std::expected<EllipseFit, FitError> fit = fit_ellipse(points);
  ASSERT_TRUE(fit) << fit.error().message;
  EXPECT_TRUE(fit->coverage.full_turn);
  EXPECT_LT(fit->coverage.largest_gap_deg, 5.0);
  EXPECT_GT(fit->rms_residual_pct, 5.0);
  EXPECT_LT(fit->rms_residual_pct, 15.0);
  // Earth's horizontal field there is about 0.2 Gauss.
  EXPECT_GT(fit->ellipse.ry, 0.15);
  EXPECT_LT(fit->ellipse.rx, 0.3);
  EXPECT_LT(fit->axis_ratio, 1.3);
  // With 1860 samples the centre is known to about 1 mGauss.
  EXPECT_LT(fit->sigma.cx, 0.002);
  EXPECT_LT(fit->sigma.cy, 0.002);
}

TEST(EllipseFit, RealSwingInXzPlaneFitted) {
  // Set 1 was mounted so that the turn shows in mx, mz; mx, my do not trace an ellipse.
  const std::string path = kHmc + "set-1_rotate-360ccw-around-z-pointing-up/mag.csv";
  const std::expected<EllipseFit, FitError> xz = fit_ellipse(read_columns(path, 1, 3));
  ASSERT_TRUE(xz) << xz.error().message;
  EXPECT_TRUE(xz->coverage.full_turn);
  EXPECT_LT(xz->rms_residual_pct, 15.0);
  EXPECT_FALSE(fit_ellipse(read_columns(path, 1, 2)));
}

TEST(EllipseFit, CollinearPointsRefused) {
  Eigen::Matrix2Xd points(2, 50);
  for (Eigen::Index i = 0; i < points.cols(); ++i) {
    const double t = static_cast<double>(i);
    points(0, i) = 100.0 + 2.0 * t;
    points(1, i) = -50.0 - 3.0 * t;
  }
  const std::expected<EllipseFit, FitError> fit = fit_ellipse(points);
  ASSERT_FALSE(fit);
  EXPECT_EQ(fit.error().kind, FitErrorKind::Collinear) << fit.error().message;
}

TEST(EllipseFit, HyperbolaRefusedAsNotAnEllipse) {
  // Both branches of x^2/4 - y^2 = 1: the best conic is that hyperbola.
  Eigen::Matrix2Xd points(2, 200);
  for (Eigen::Index i = 0; i < points.cols(); ++i) {
    const double t = -1.5 + 3.0 * static_cast<double>(i % 100) / 99.0;
    const double branch = i < 100 ? 1.0 : -1.0;
    points(0, i) = branch * 2.0 * std::cosh(t);
    points(1, i) = std::sinh(t);
  }
  const std::expected<EllipseFit, FitError> fit = fit_ellipse(points);
  ASSERT_FALSE(fit);
  EXPECT_EQ(fit.error().kind, FitErrorKind::NotAnEllipse) << fit.error().message;
}

TEST(EllipseFit, ShortArcRefusedAsInsufficientCoverage) {
  // 28 deg of yaw, as in the PX4 flight log: no confident centre.
  const Truth truth{300.0, -200.0, 500.0, 480.0, 0.2};
  const std::expected<EllipseFit, FitError> fit = fit_ellipse(ellipse_points(truth, 600, 0.0, 1, 28.0 * kDeg, 1.0));
  ASSERT_FALSE(fit);
  EXPECT_EQ(fit.error().kind, FitErrorKind::InsufficientCoverage);
  EXPECT_NE(fit.error().message.find("cover only 28"), std::string::npos) << fit.error().message;
}

TEST(EllipseFit, NoisyShortArcRefusedAsInsufficientCoverage) {
  const Truth truth{300.0, -200.0, 500.0, 480.0, 0.2};
  const std::expected<EllipseFit, FitError> fit =
      fit_ellipse(ellipse_points(truth, 600, 0.005 * 490.0, 9, 28.0 * kDeg, 1.0));
  ASSERT_FALSE(fit);
  EXPECT_EQ(fit.error().kind, FitErrorKind::InsufficientCoverage) << fit.error().message;
}

TEST(EllipseFit, PartialArcFitsAndReportsGap) {
  const Truth truth{300.0, -200.0, 500.0, 480.0, 0.2};
  const std::expected<EllipseFit, FitError> fit =
      fit_ellipse(ellipse_points(truth, 2600, 0.001 * 490.0, 2, 260.0 * kDeg, 0.0));
  ASSERT_TRUE(fit) << fit.error().message;
  // The gap is measured around the centre, where angles differ slightly from the
  // parameter t of a non-circular ellipse.
  EXPECT_NEAR(fit->coverage.largest_gap_deg, 100.0, 2.0);
  EXPECT_FALSE(fit->coverage.full_turn);
  EXPECT_NEAR(fit->ellipse.center.x(), 300.0, 1.0);
  EXPECT_NEAR(fit->ellipse.rx, 500.0, 1.0);
}

}  // namespace
}  // namespace swinglab::analysis
