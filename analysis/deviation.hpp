// Deviation of a compass against a reference heading: statistics, the Archibald
// Smith A-E model fitted by least squares, and the deviation card derived from it.
#pragma once

#include <array>
#include <cstddef>
#include <expected>
#include <span>
#include <string>
#include <vector>

namespace swinglab::analysis {

namespace detail {
double wrap_180_far(double deg);  // std::remainder for any value, NaN and infinities
}  // namespace detail

// delta wrapped to (-180, 180] degrees. Inside (-540, 540] by one subtraction of
// 360, exact there (Sterbenz: the operands are within a factor 2) and so equal to
// the std::remainder wrap used beyond; inline, as it runs on every sample.
inline double wrap_180(double deg) {
  if (!(deg > -540.0 && deg <= 540.0)) return detail::wrap_180_far(deg);
  if (deg > 180.0) deg -= 360.0;
  if (deg <= -180.0) deg += 360.0;
  return deg + 0.0;  // + 0.0 turns -0 into 0
}

// Per-sample deviation delta = reference - compass, wrapped to (-180, 180].
// Both spans must have the same length; extra samples of the longer one are ignored.
std::vector<double> deviations_deg(std::span<const double> reference_deg, std::span<const double> compass_deg);

// The seed paper's two figures and the absolute ones, all in degrees.
struct DeviationStats {
  double zero_offset_deg = 0.0;   // circular mean of delta (safe across +-180)
  double relative_max_deg = 0.0;  // max |delta - zero_offset| (variation around the mean)
  double relative_rms_deg = 0.0;  // RMS of delta - zero_offset
  double absolute_max_deg = 0.0;  // max |delta|
  double absolute_rms_deg = 0.0;  // RMS of delta
  std::size_t count = 0;
};

// delta(psi) = A + B sin psi + C cos psi + D sin 2psi + E cos 2psi, in degrees,
// psi the compass heading.
struct SmithCoefficients {
  double a = 0.0;
  double b = 0.0;
  double c = 0.0;
  double d = 0.0;
  double e = 0.0;
  double residual_rms_deg = 0.0;  // RMS of delta - model over the fitted samples
  std::size_t count = 0;
};

struct DeviationCardRow {
  double compass_heading_deg = 0.0;
  double deviation_deg = 0.0;  // add to the compass reading to get the reference heading
};

inline constexpr std::size_t kDeviationCardRows = 24;  // every 15 deg of compass heading
using DeviationCard = std::array<DeviationCardRow, kDeviationCardRows>;

enum class DeviationErrorKind {
  Empty,             // no samples
  LengthMismatch,    // headings and deviations differ in length
  NonFinite,         // a NaN or infinite value
  Undetermined,      // the headings cover too little to determine the five terms
};

struct DeviationError {
  DeviationErrorKind kind;
  std::string message;
};

// Returns the statistics of a deviation series, or Empty / NonFinite.
std::expected<DeviationStats, DeviationError> deviation_stats(std::span<const double> deviation_deg);

// Least-squares A-E fit of deviation against compass heading (the 5x5 normal
// equations, accumulated in one pass and solved on unit-norm columns). Returns the
// coefficients and residual, or Empty, LengthMismatch, NonFinite, or Undetermined
// when fewer than 5 samples or the headings' spread leaves the design
// ill-conditioned (e.g. a short arc, where sin and cos terms cannot be told apart).
std::expected<SmithCoefficients, DeviationError> fit_smith(std::span<const double> compass_heading_deg,
                                                           std::span<const double> deviation_deg);

// fit_smith, also writing the deviation left after the model at every sample,
// wrap_180(delta - model) (the A-E corrected deviation), into left_deg from the
// pass that gives the residual. left_deg must be as long as the deviations
// (LengthMismatch otherwise); it is the caller's so that one buffer serves several fits.
std::expected<SmithCoefficients, DeviationError> fit_smith_corrected(std::span<const double> compass_heading_deg,
                                                                     std::span<const double> deviation_deg,
                                                                     std::span<double> left_deg);

// The model's deviation at a compass heading (degrees).
double smith_deviation(const SmithCoefficients& coefficients, double compass_heading_deg);

// The model at 0, 15, ..., 345 deg of compass heading.
DeviationCard deviation_card(const SmithCoefficients& coefficients);

}  // namespace swinglab::analysis
