// The A-E fit from its 5x5 normal equations against a reference least squares
// of the full design (Householder QR, the former implementation).
#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include "analysis/deviation.hpp"

namespace swinglab::analysis {
namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;

// Coefficients and residual from the normal equations and from QR of the design
// agree to this (degrees): both are backward stable to about 1e-16 of the data,
// amplified by at most the condition number (2500 at the acceptance limit).
constexpr double kAgreementDeg = 1e-10;

struct ReferenceFit {
  Eigen::VectorXd x;
  double residual_rms = 0.0;
  double rcond = 0.0;
};

ReferenceFit qr_fit(const std::vector<double>& heading, const std::vector<double>& dev) {
  const Eigen::Index n = static_cast<Eigen::Index>(heading.size());
  Eigen::MatrixXd design(n, 5);
  Eigen::VectorXd rhs(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double psi = heading[static_cast<std::size_t>(i)] * kDegToRad;
    design.row(i) << 1.0, std::sin(psi), std::cos(psi), std::sin(2.0 * psi), std::cos(2.0 * psi);
    rhs(i) = dev[static_cast<std::size_t>(i)];
  }
  const Eigen::VectorXd norms = design.colwise().norm().transpose();
  const Eigen::MatrixXd normalised = design * norms.cwiseInverse().asDiagonal();
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr(normalised);
  const Eigen::MatrixXd r = qr.matrixQR().topRows(5).triangularView<Eigen::Upper>();
  const Eigen::VectorXd singular = Eigen::JacobiSVD<Eigen::MatrixXd>(r).singularValues();
  ReferenceFit out;
  out.rcond = singular(4) / singular(0);
  out.x = qr.solve(rhs).cwiseQuotient(norms);
  out.residual_rms = std::sqrt((design * out.x - rhs).squaredNorm() / static_cast<double>(n));
  return out;
}

void expect_same_fit(const std::vector<double>& heading, const std::vector<double>& dev) {
  const ReferenceFit reference = qr_fit(heading, dev);
  const auto fit = fit_smith(heading, dev);
  ASSERT_TRUE(fit.has_value()) << fit.error().message;
  EXPECT_NEAR(fit->a, reference.x(0), kAgreementDeg);
  EXPECT_NEAR(fit->b, reference.x(1), kAgreementDeg);
  EXPECT_NEAR(fit->c, reference.x(2), kAgreementDeg);
  EXPECT_NEAR(fit->d, reference.x(3), kAgreementDeg);
  EXPECT_NEAR(fit->e, reference.x(4), kAgreementDeg);
  EXPECT_NEAR(fit->residual_rms_deg, reference.residual_rms, kAgreementDeg);
  std::vector<double> left(heading.size());
  const auto corrected = fit_smith_corrected(heading, dev, left);
  ASSERT_TRUE(corrected.has_value());
  EXPECT_EQ(corrected->a, fit->a);
  EXPECT_EQ(corrected->residual_rms_deg, fit->residual_rms_deg);
  for (std::size_t i = 0; i < heading.size(); i += 97)
    EXPECT_NEAR(left[i], wrap_180(dev[i] - smith_deviation(*fit, heading[i])), kAgreementDeg);
  std::vector<double> short_buffer(heading.size() - 1);
  EXPECT_EQ(fit_smith_corrected(heading, dev, short_buffer).error().kind, DeviationErrorKind::LengthMismatch);
}

TEST(SmithReference, NoisyTurnMatchesQr) {
  const SmithCoefficients truth{-4.0, 12.5, -7.25, 2.0, 0.6, 0.0, 0};
  std::mt19937_64 rng(13);
  std::normal_distribution<double> noise(0.0, 0.4);
  std::vector<double> heading;
  std::vector<double> dev;
  for (int i = 0; i < 3600; ++i) {
    heading.push_back(std::fmod(17.0 + 0.1 * i + noise(rng), 360.0) + 0.0);
    dev.push_back(smith_deviation(truth, heading.back()) + noise(rng));
  }
  expect_same_fit(heading, dev);
}

TEST(SmithReference, ExactModelLeavesNoResidual) {
  const SmithCoefficients truth{0.5, -1.0, 2.0, -0.25, 0.125, 0.0, 0};
  std::vector<double> heading;
  std::vector<double> dev;
  for (int i = 0; i < 720; ++i) {
    heading.push_back(0.5 * i);
    dev.push_back(smith_deviation(truth, heading.back()));
  }
  expect_same_fit(heading, dev);
  EXPECT_LT(fit_smith(heading, dev)->residual_rms_deg, 1e-12);
}

TEST(SmithReference, ArcsNearTheLimitMatchQr) {
  // Accepted and refused exactly where the QR reference's reciprocal condition
  // says, and the accepted fits agree with it.
  std::mt19937_64 rng(5);
  std::normal_distribution<double> noise(0.0, 0.2);
  for (double arc = 140.0; arc <= 200.0; arc += 2.5) {
    std::vector<double> heading;
    std::vector<double> dev;
    for (int i = 0; i < 1000; ++i) {
      heading.push_back(30.0 + arc * i / 1000.0);
      dev.push_back(1.0 + 3.0 * std::sin(heading.back() * kDegToRad) + noise(rng));
    }
    const ReferenceFit reference = qr_fit(heading, dev);
    SCOPED_TRACE(arc);
    EXPECT_EQ(fit_smith(heading, dev).has_value(), reference.rcond >= 0.02);
    if (reference.rcond >= 0.02) expect_same_fit(heading, dev);
  }
}

}  // namespace
}  // namespace swinglab::analysis
