// Deviation statistics, Archibald Smith A-E least squares and the deviation card.
#include "analysis/deviation.hpp"
#include "analysis/internal.hpp"
#include "analysis/simd.hpp"
#include "analysis/sincos_deg.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include <Eigen/Dense>

namespace swinglab::analysis {
namespace {

using internal::all_finite;

constexpr double kRadToDeg = 180.0 / std::numbers::pi;
constexpr int kSmithTerms = 5;

// Smallest accepted ratio of the smallest to the largest singular value of the
// column-normalised A-E design. A full, even turn gives about 1 (orthogonal
// columns); at 0.02 the least squares amplify heading noise about 50-fold, which is
// where a short arc (under ~150 deg) stops telling the five terms apart.
// Judged on the 5x5 normal equations as sqrt(lambda_min / lambda_max) of the
// scaled Gram matrix, the same ratio of singular values; forming D^T D squares the
// condition number, so at the limit (2500) the solve loses at most 3.4 of 16
// digits, far below any figure reported.
constexpr double kMinSmithReciprocalCondition = 0.02;

using SmithRow = Eigen::Matrix<double, kSmithTerms, 1>;
using SmithMatrix = Eigen::Matrix<double, kSmithTerms, kSmithTerms>;

DeviationError error(DeviationErrorKind kind, std::string message) { return {kind, std::move(message)}; }

using internal::kSinCosBlock;

// The sines and cosines of one block of angles (at most kSinCosBlock).
struct SinCosBlock {
  std::array<double, kSinCosBlock> s;
  std::array<double, kSinCosBlock> c;
};

SWINGLAB_VECTOR_CLONES void sincos_block(const double* deg, std::size_t count, SinCosBlock& out) {
  double* s = out.s.data();
  double* c = out.c.data();
#pragma omp simd
  for (std::size_t i = 0; i < count; ++i) internal::sincos_deg(deg[i], s[i], c[i]);
}

// Calls visit(first, count, block) for consecutive blocks of `deg`, with the
// sines and cosines of that block.
template <typename Visit>
void for_each_sincos(std::span<const double> deg, Visit visit) {
  SinCosBlock block;
  for (std::size_t first = 0; first < deg.size(); first += kSinCosBlock) {
    const std::size_t count = std::min(kSinCosBlock, deg.size() - first);
    sincos_block(deg.data() + first, count, block);
    visit(first, count, block);
  }
}

}  // namespace

double detail::wrap_180_far(double deg) {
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
  for_each_sincos(deviation_deg, [&](std::size_t, std::size_t count, const SinCosBlock& block) {
    const double* sines = block.s.data();
    const double* cosines = block.c.data();
#pragma omp simd reduction(+ : s, c)
    for (std::size_t i = 0; i < count; ++i) {
      s += sines[i];
      c += cosines[i];
    }
  });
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

namespace {

// Archibald Smith's regressors of one sample, (1, sin psi, cos psi, sin 2psi, cos 2psi),
// the double angles from one sincos: sin 2psi = 2 sin psi cos psi and
// cos 2psi = (cos psi - sin psi)(cos psi + sin psi), accurate where it crosses zero.
using SmithRegressors = std::array<double, kSmithTerms>;

SmithRegressors smith_row(double s, double c) { return {1.0, s, c, 2.0 * s * c, (c - s) * (c + s)}; }

SmithRegressors smith_row(double compass_heading_deg) {
  double s = 0.0;
  double c = 0.0;
  internal::sincos_deg(compass_heading_deg, s, c);
  return smith_row(s, c);
}

double model_at(const SmithRegressors& row, const SmithRow& x) {
  double sum = 0.0;
  for (int k = 0; k < kSmithTerms; ++k) sum += row[k] * x(k);
  return sum;
}

// The A-E normal equations D^T D x = D^T delta, summed in one pass over the
// samples as plain scalars (the 15 distinct entries of the symmetric D^T D).
struct NormalEquations {
  std::array<double, kSmithTerms * (kSmithTerms + 1) / 2> gram{};  // upper triangle, row by row
  std::array<double, kSmithTerms> rhs{};

  SmithMatrix gram_matrix() const {
    SmithMatrix out;
    for (int i = 0, k = 0; i < kSmithTerms; ++i)
      for (int j = i; j < kSmithTerms; ++j, ++k) out(i, j) = out(j, i) = gram[k];
    return out;
  }
};

// The sums of one block: the regressors (1, s, c, s2, c2) of sample n are
// those of smith_row, each product summed in its own accumulator so that
// the loop vectorises (the order of the additions is the vector lanes').
SWINGLAB_VECTOR_CLONES void add_block(const SinCosBlock& block, const double* deviation, std::size_t count,
                                      NormalEquations& eq) {
  double g1 = 0, g2 = 0, g3 = 0, g4 = 0, g5 = 0, g6 = 0, g7 = 0, g8 = 0, g9 = 0, g10 = 0, g11 = 0, g12 = 0,
         g13 = 0, g14 = 0;
  double r0 = 0, r1 = 0, r2 = 0, r3 = 0, r4 = 0;
  const double* sines = block.s.data();
  const double* cosines = block.c.data();
#pragma omp simd reduction(+ : g1, g2, g3, g4, g5, g6, g7, g8, g9, g10, g11, g12, g13, g14, r0, r1, r2, r3, r4)
  for (std::size_t n = 0; n < count; ++n) {
    const double s = sines[n], c = cosines[n], d = deviation[n];
    const double s2 = 2.0 * s * c, c2 = (c - s) * (c + s);
    g1 += s, g2 += c, g3 += s2, g4 += c2;
    g5 += s * s, g6 += s * c, g7 += s * s2, g8 += s * c2;
    g9 += c * c, g10 += c * s2, g11 += c * c2;
    g12 += s2 * s2, g13 += s2 * c2, g14 += c2 * c2;
    r0 += d, r1 += s * d, r2 += c * d, r3 += s2 * d, r4 += c2 * d;
  }
  // Upper triangle row by row: (1,1) (1,s) (1,c) (1,s2) (1,c2) (s,s) ... (c2,c2).
  const std::array<double, 15> gram{static_cast<double>(count), g1, g2, g3, g4, g5, g6, g7,
                                    g8, g9, g10, g11, g12, g13, g14};
  const std::array<double, kSmithTerms> rhs{r0, r1, r2, r3, r4};
  for (std::size_t k = 0; k < gram.size(); ++k) eq.gram[k] += gram[k];
  for (std::size_t k = 0; k < rhs.size(); ++k) eq.rhs[k] += rhs[k];
}

NormalEquations normal_equations(std::span<const double> heading_deg, std::span<const double> deviation_deg) {
  NormalEquations eq;
  for_each_sincos(heading_deg, [&](std::size_t first, std::size_t count, const SinCosBlock& block) {
    add_block(block, deviation_deg.data() + first, count, eq);
  });
  return eq;
}

// Solves the normal equations on unit-norm columns (so the conditioning test does
// not depend on N), or says why A-E is undetermined.
std::expected<SmithRow, DeviationError> solve_smith(const NormalEquations& eq) {
  const SmithMatrix gram = eq.gram_matrix();
  const SmithRow rhs = Eigen::Map<const SmithRow>(eq.rhs.data());
  const SmithRow norms = gram.diagonal().cwiseSqrt();
  if ((norms.array() == 0.0).any())
    return std::unexpected(error(DeviationErrorKind::Undetermined, "a heading term vanishes on every sample"));
  const SmithRow inverse_norms = norms.cwiseInverse();
  const SmithMatrix scaled = inverse_norms.asDiagonal() * gram * inverse_norms.asDiagonal();
  // The eigenvalues of the scaled Gram matrix are the squared singular values of
  // the column-normalised design.
  const Eigen::SelfAdjointEigenSolver<SmithMatrix> eigen(scaled, Eigen::EigenvaluesOnly);
  const SmithRow lambda = eigen.eigenvalues();  // ascending
  const double rcond = std::sqrt(std::max(lambda(0), 0.0) / lambda(kSmithTerms - 1));
  if (!(rcond >= kMinSmithReciprocalCondition))
    return std::unexpected(error(DeviationErrorKind::Undetermined,
                                 "headings cover too little of the turn to determine A-E (reciprocal condition " +
                                     std::to_string(rcond) + " < " + std::to_string(kMinSmithReciprocalCondition) +
                                     ")"));
  const SmithRow solution = scaled.ldlt().solve(inverse_norms.cwiseProduct(rhs));
  return solution.cwiseProduct(inverse_norms);
}

SmithCoefficients coefficients(const SmithRow& x, std::size_t count) {
  SmithCoefficients out;
  out.a = x(0);
  out.b = x(1);
  out.c = x(2);
  out.d = x(3);
  out.e = x(4);
  out.count = count;
  return out;
}

// Second pass: RMS of delta - model over the samples and, when `left` is not
// empty, wrap_180(delta - model) per sample.
double residual_rms(const SmithRow& x, std::span<const double> heading_deg, std::span<const double> deviation_deg,
                    std::span<double> left) {
  double sq = 0.0;
  for_each_sincos(heading_deg, [&](std::size_t first, std::size_t count, const SinCosBlock& block) {
    for (std::size_t n = 0; n < count; ++n) {
      const double r = deviation_deg[first + n] - model_at(smith_row(block.s[n], block.c[n]), x);
      sq += r * r;
      if (!left.empty()) left[first + n] = wrap_180(r);
    }
  });
  return std::sqrt(sq / static_cast<double>(heading_deg.size()));
}

std::expected<SmithRow, DeviationError> checked_fit(std::span<const double> heading_deg,
                                                    std::span<const double> deviation_deg) {
  if (heading_deg.empty()) return std::unexpected(error(DeviationErrorKind::Empty, "no deviation samples"));
  if (heading_deg.size() != deviation_deg.size())
    return std::unexpected(error(DeviationErrorKind::LengthMismatch,
                                 "headings (" + std::to_string(heading_deg.size()) + ") and deviations (" +
                                     std::to_string(deviation_deg.size()) + ") differ in length"));
  if (!all_finite(heading_deg) || !all_finite(deviation_deg))
    return std::unexpected(error(DeviationErrorKind::NonFinite, "heading or deviation holds a NaN or infinite value"));
  if (heading_deg.size() < static_cast<std::size_t>(kSmithTerms))
    return std::unexpected(error(DeviationErrorKind::Undetermined,
                                 "A-E needs at least 5 samples, got " + std::to_string(heading_deg.size())));
  return solve_smith(normal_equations(heading_deg, deviation_deg));
}

}  // namespace

std::expected<SmithCoefficients, DeviationError> fit_smith(std::span<const double> compass_heading_deg,
                                                           std::span<const double> deviation_deg) {
  const auto x = checked_fit(compass_heading_deg, deviation_deg);
  if (!x) return std::unexpected(x.error());
  SmithCoefficients out = coefficients(*x, compass_heading_deg.size());
  out.residual_rms_deg = residual_rms(*x, compass_heading_deg, deviation_deg, {});
  return out;
}

std::expected<SmithCoefficients, DeviationError> fit_smith_corrected(std::span<const double> compass_heading_deg,
                                                                     std::span<const double> deviation_deg,
                                                                     std::span<double> left_deg) {
  if (left_deg.size() != deviation_deg.size())
    return std::unexpected(error(DeviationErrorKind::LengthMismatch,
                                 "corrected deviations (" + std::to_string(left_deg.size()) + ") and deviations (" +
                                     std::to_string(deviation_deg.size()) + ") differ in length"));
  const auto x = checked_fit(compass_heading_deg, deviation_deg);
  if (!x) return std::unexpected(x.error());
  SmithCoefficients out = coefficients(*x, compass_heading_deg.size());
  out.residual_rms_deg = residual_rms(*x, compass_heading_deg, deviation_deg, left_deg);
  return out;
}

double smith_deviation(const SmithCoefficients& k, double compass_heading_deg) {
  return model_at(smith_row(compass_heading_deg), SmithRow(k.a, k.b, k.c, k.d, k.e));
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
