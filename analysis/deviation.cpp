// Deviation statistics, Archibald Smith A-E least squares and the deviation card.
#include "analysis/deviation.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <Eigen/Dense>

namespace swinglab::analysis {
namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;
constexpr double kRadToDeg = 180.0 / std::numbers::pi;
constexpr std::size_t kSmithTerms = 5;

// Smallest accepted ratio of the smallest to the largest singular value of the
// column-normalised A-E design. A full, even turn gives about 1 (orthogonal
// columns); at 0.02 the least squares amplify heading noise about 50-fold, which is
// where a short arc (under ~150 deg) stops telling the five terms apart.
constexpr double kMinSmithReciprocalCondition = 0.02;

bool all_finite(std::span<const double> values) {
  return std::all_of(values.begin(), values.end(), [](double v) { return std::isfinite(v); });
}

DeviationError error(DeviationErrorKind kind, std::string message) { return {kind, std::move(message)}; }

}  // namespace

double wrap_180(double deg) {
  double wrapped = std::remainder(deg, 360.0);  // in [-180, 180]
  if (wrapped <= -180.0) wrapped += 360.0;
  return wrapped + 0.0;  // + 0.0 turns -0 into 0
}

std::vector<double> deviations_deg(std::span<const double> reference_deg, std::span<const double> compass_deg) {
  const std::size_t n = std::min(reference_deg.size(), compass_deg.size());
  std::vector<double> out(n);
  for (std::size_t i = 0; i < n; ++i) out[i] = wrap_180(reference_deg[i] - compass_deg[i]);
  return out;
}

std::expected<DeviationStats, DeviationError> deviation_stats(std::span<const double> deviation_deg) {
  if (deviation_deg.empty()) return std::unexpected(error(DeviationErrorKind::Empty, "no deviation samples"));
  if (!all_finite(deviation_deg))
    return std::unexpected(error(DeviationErrorKind::NonFinite, "deviation holds a NaN or infinite value"));
  // Circular mean: a deviation that straddles +-180 must not average to 0.
  double s = 0.0;
  double c = 0.0;
  for (double d : deviation_deg) {
    s += std::sin(d * kDegToRad);
    c += std::cos(d * kDegToRad);
  }
  DeviationStats stats;
  stats.count = deviation_deg.size();
  stats.zero_offset_deg = (s == 0.0 && c == 0.0) ? 0.0 : wrap_180(std::atan2(s, c) * kRadToDeg);
  double relative_sq = 0.0;
  double absolute_sq = 0.0;
  for (double d : deviation_deg) {
    const double relative = wrap_180(d - stats.zero_offset_deg);
    stats.relative_max_deg = std::max(stats.relative_max_deg, std::abs(relative));
    stats.absolute_max_deg = std::max(stats.absolute_max_deg, std::abs(d));
    relative_sq += relative * relative;
    absolute_sq += d * d;
  }
  const double n = static_cast<double>(stats.count);
  stats.relative_rms_deg = std::sqrt(relative_sq / n);
  stats.absolute_rms_deg = std::sqrt(absolute_sq / n);
  return stats;
}

std::expected<SmithCoefficients, DeviationError> fit_smith(std::span<const double> compass_heading_deg,
                                                           std::span<const double> deviation_deg) {
  if (compass_heading_deg.empty()) return std::unexpected(error(DeviationErrorKind::Empty, "no deviation samples"));
  if (compass_heading_deg.size() != deviation_deg.size())
    return std::unexpected(error(DeviationErrorKind::LengthMismatch,
                                 "headings (" + std::to_string(compass_heading_deg.size()) + ") and deviations (" +
                                     std::to_string(deviation_deg.size()) + ") differ in length"));
  if (!all_finite(compass_heading_deg) || !all_finite(deviation_deg))
    return std::unexpected(error(DeviationErrorKind::NonFinite, "heading or deviation holds a NaN or infinite value"));
  const std::size_t n = compass_heading_deg.size();
  if (n < kSmithTerms)
    return std::unexpected(error(DeviationErrorKind::Undetermined,
                                 "A-E needs at least 5 samples, got " + std::to_string(n)));

  const Eigen::Index rows = static_cast<Eigen::Index>(n);
  Eigen::MatrixXd design(rows, static_cast<Eigen::Index>(kSmithTerms));
  Eigen::VectorXd rhs(rows);
  for (Eigen::Index i = 0; i < rows; ++i) {
    const double psi = compass_heading_deg[static_cast<std::size_t>(i)] * kDegToRad;
    design.row(i) << 1.0, std::sin(psi), std::cos(psi), std::sin(2.0 * psi), std::cos(2.0 * psi);
    rhs(i) = deviation_deg[static_cast<std::size_t>(i)];
  }
  // Judge conditioning on unit-norm columns so the test does not depend on N.
  const Eigen::VectorXd norms = design.colwise().norm().transpose();
  if ((norms.array() == 0.0).any())
    return std::unexpected(error(DeviationErrorKind::Undetermined, "a heading term vanishes on every sample"));
  const Eigen::MatrixXd normalised = design * norms.cwiseInverse().asDiagonal();
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr(normalised);
  const Eigen::MatrixXd r = qr.matrixQR().topRows(static_cast<Eigen::Index>(kSmithTerms)).triangularView<Eigen::Upper>();
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(r);
  const Eigen::VectorXd singular = svd.singularValues();
  const double rcond = singular(singular.size() - 1) / singular(0);
  if (!(rcond >= kMinSmithReciprocalCondition))
    return std::unexpected(error(DeviationErrorKind::Undetermined,
                                 "headings cover too little of the turn to determine A-E (reciprocal condition " +
                                     std::to_string(rcond) + " < " + std::to_string(kMinSmithReciprocalCondition) +
                                     ")"));
  const Eigen::VectorXd scaled = qr.solve(rhs);
  const Eigen::VectorXd x = scaled.cwiseQuotient(norms);
  const Eigen::VectorXd residual = design * x - rhs;

  SmithCoefficients out;
  out.a = x(0);
  out.b = x(1);
  out.c = x(2);
  out.d = x(3);
  out.e = x(4);
  out.count = n;
  out.residual_rms_deg = std::sqrt(residual.squaredNorm() / static_cast<double>(n));
  return out;
}

double smith_deviation(const SmithCoefficients& k, double compass_heading_deg) {
  const double psi = compass_heading_deg * kDegToRad;
  return k.a + k.b * std::sin(psi) + k.c * std::cos(psi) + k.d * std::sin(2.0 * psi) + k.e * std::cos(2.0 * psi);
}

DeviationCard deviation_card(const SmithCoefficients& coefficients) {
  DeviationCard card{};
  for (std::size_t i = 0; i < kDeviationCardRows; ++i) {
    const double heading = 15.0 * static_cast<double>(i);
    card[i] = {heading, smith_deviation(coefficients, heading)};
  }
  return card;
}

}  // namespace swinglab::analysis
