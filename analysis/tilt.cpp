// Tilt from a static accelerometer and the horizontal projection of the field.
#include "analysis/tilt.hpp"
#include "analysis/internal.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

namespace swinglab::analysis {
namespace {

using internal::fixed;
using internal::all_finite;

constexpr double kDegPerRad = 180.0 / std::numbers::pi;

// Median |a| windows for the unit: a factor 2 either side of 1 g leaves room for
// a badly scaled sensor while keeping g and m/s² (a factor 9.8 apart) distinct.
constexpr double kUnitWindowFactor = 2.0;

}  // namespace

std::expected<AccelScale, TiltError> accelerometer_scale(std::span<const double> ax, std::span<const double> ay,
                                                         std::span<const double> az) {
  const std::size_t n = ax.size();
  if (n == 0) return std::unexpected(TiltError{TiltErrorKind::Empty, "no accelerometer samples"});
  if (ay.size() != n || az.size() != n) {
    return std::unexpected(TiltError{TiltErrorKind::LengthMismatch, "ax, ay and az differ in length"});
  }
  if (!all_finite(ax) || !all_finite(ay) || !all_finite(az)) {
    return std::unexpected(TiltError{TiltErrorKind::NonFinite, "an accelerometer sample is NaN or infinite"});
  }
  std::vector<double> magnitude(n);
  for (std::size_t i = 0; i < n; ++i) magnitude[i] = std::sqrt(ax[i] * ax[i] + ay[i] * ay[i] + az[i] * az[i]);
  std::nth_element(magnitude.begin(), magnitude.begin() + static_cast<std::ptrdiff_t>(n / 2), magnitude.end());
  const double median = magnitude[n / 2];
  if (median >= 1.0 / kUnitWindowFactor && median <= kUnitWindowFactor) return AccelScale{};
  if (median >= kStandardGravity / kUnitWindowFactor && median <= kStandardGravity * kUnitWindowFactor) {
    return AccelScale{AccelUnit::MetresPerSecondSquared, kStandardGravity};
  }
  return std::unexpected(TiltError{TiltErrorKind::UnknownAccelUnit,
                                   "median acceleration " + fixed(median, 3) +
                                       " is neither about 1 (g) nor about 9.8 (m/s²): unknown accelerometer unit"});
}

std::expected<AccelTilt, TiltError> tilt_from_accelerometer(std::span<const double> ax, std::span<const double> ay,
                                                            std::span<const double> az, AccelSense sense) {
  const std::expected<AccelScale, TiltError> scale = accelerometer_scale(ax, ay, az);
  if (!scale) return std::unexpected(scale.error());
  const std::size_t n = ax.size();
  AccelTilt out;
  out.unit = scale->unit;
  const double per_g = scale->per_g;
  const double sign = sense == AccelSense::SpecificForce ? 1.0 : -1.0;
  out.pitch_deg.resize(n);
  out.roll_deg.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double fx = sign * ax[i];
    const double fy = sign * ay[i];
    const double fz = sign * az[i];
    const double norm = std::sqrt(fx * fx + fy * fy + fz * fz);
    // A zero reading (free fall or a dropped sample) has no direction: level.
    out.pitch_deg[i] = norm > 0.0 ? std::asin(std::clamp(fx / norm, -1.0, 1.0)) * kDegPerRad : 0.0;
    out.roll_deg[i] = norm > 0.0 ? std::atan2(-fy, -fz) * kDegPerRad : 0.0;
    const double deviation = std::abs(norm / per_g - 1.0);
    out.max_deviation_g = std::max(out.max_deviation_g, deviation);
    if (deviation > kStaticAccelToleranceG) ++out.moving_samples;
  }
  if (out.moving_samples > 0) {
    out.warning = std::to_string(out.moving_samples) + " of " + std::to_string(n) +
                  " samples depart from 1 g by more than " + fixed(kStaticAccelToleranceG, 2) + " g (up to " +
                  fixed(out.max_deviation_g, 2) + " g): the sensor was accelerating, so their tilt is corrupted";
  }
  return out;
}

std::expected<Eigen::Matrix2Xd, TiltError> horizontal_components(Eigen::Ref<const Eigen::Matrix3Xd> field,
                                                                 std::span<const double> pitch_deg,
                                                                 std::span<const double> roll_deg) {
  const auto n = static_cast<std::size_t>(field.cols());
  if (n == 0) return std::unexpected(TiltError{TiltErrorKind::Empty, "no field samples"});
  if (pitch_deg.size() != n || roll_deg.size() != n) {
    return std::unexpected(
        TiltError{TiltErrorKind::LengthMismatch, "pitch and roll must have one value per field sample"});
  }
  if (!field.allFinite() || !all_finite(pitch_deg) || !all_finite(roll_deg)) {
    return std::unexpected(TiltError{TiltErrorKind::NonFinite, "a field, pitch or roll value is NaN or infinite"});
  }
  Eigen::Matrix2Xd out(2, field.cols());
  for (Eigen::Index i = 0; i < field.cols(); ++i) {
    const auto k = static_cast<std::size_t>(i);
    const double theta = pitch_deg[k] / kDegPerRad;
    const double gamma = roll_deg[k] / kDegPerRad;
    const double x = field(0, i);
    const double y = field(1, i);
    const double z = field(2, i);
    // Undo roll about x, then pitch about y (paper eqs. 2-3).
    out(0, i) = x * std::cos(theta) + y * std::sin(gamma) * std::sin(theta) + z * std::cos(gamma) * std::sin(theta);
    out(1, i) = y * std::cos(gamma) - z * std::sin(gamma);
  }
  return out;
}

}  // namespace swinglab::analysis
