// Three-axis sensor mounting (see the header).
#include "analysis/sensor_axes.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <utility>

#include <Eigen/LU>

namespace swinglab::analysis {
namespace {

CompensationError bad_axes(std::string message) {
  return {CompensationErrorKind::InvalidAxisConvention, std::move(message)};
}

constexpr std::string_view kAxisNames = "xyz";

// One signed axis such as "x", "+y", "-z"; {axis, sign} or the reason.
std::expected<std::pair<int, double>, CompensationError> parse_signed_axis(std::string_view text) {
  double sign = 1.0;
  if (!text.empty() && (text.front() == '+' || text.front() == '-')) {
    sign = text.front() == '-' ? -1.0 : 1.0;
    text.remove_prefix(1);
  }
  if (text.size() == 1) {
    const char letter = static_cast<char>(text.front() | 0x20);  // ASCII lower case
    const std::size_t index = kAxisNames.find(letter);
    if (index != std::string_view::npos) return std::pair{static_cast<int>(index), sign};
  }
  return std::unexpected(bad_axes("axis must be x, y or z with an optional sign, got '" + std::string(text) + "'"));
}

}  // namespace

std::expected<SensorAxes, CompensationError> parse_sensor_axes(std::string_view text) {
  const std::string usage = "sensor axes must be FORWARD,RIGHT,DOWN, a signed permutation of x, y and z such as "
                            "'x,y,z' or 'x,-z,y', got '" + std::string(text) + "'";
  SensorAxes axes;
  std::array<bool, 3> used{};
  std::size_t start = 0;
  for (int k = 0; k < 3; ++k) {
    const std::size_t comma = k < 2 ? text.find(',', start) : text.size();
    if (comma == std::string_view::npos) return std::unexpected(bad_axes(usage));
    std::expected<std::pair<int, double>, CompensationError> axis =
        parse_signed_axis(text.substr(start, comma - start));
    if (!axis) return std::unexpected(bad_axes(usage + ": " + axis.error().message));
    if (used[static_cast<std::size_t>(axis->first)]) return std::unexpected(bad_axes(usage + ": an axis appears twice"));
    used[static_cast<std::size_t>(axis->first)] = true;
    axes.axis[static_cast<std::size_t>(k)] = axis->first;
    axes.sign[static_cast<std::size_t>(k)] = axis->second;
    start = comma + 1;
  }
  return axes;
}

std::string to_string(const SensorAxes& axes) {
  std::string out;
  for (std::size_t k = 0; k < 3; ++k) {
    if (k > 0) out += ',';
    if (axes.sign[k] < 0.0) out += '-';
    out += kAxisNames[static_cast<std::size_t>(axes.axis[k])];
  }
  return out;
}

Eigen::Matrix3d vehicle_from_sensor(const SensorAxes& axes) {
  Eigen::Matrix3d matrix = Eigen::Matrix3d::Zero();
  for (std::size_t k = 0; k < 3; ++k) matrix(static_cast<Eigen::Index>(k), axes.axis[k]) = axes.sign[k];
  return matrix;
}

bool right_handed(const SensorAxes& axes) { return vehicle_from_sensor(axes).determinant() > 0.0; }

namespace {

// Standard deviation in degrees of the angle between matrix * a and m over the
// samples where both are non-zero; nothing when fewer than 3.
std::optional<double> angle_spread_deg(Eigen::Ref<const Eigen::Matrix3Xd> field,
                                       Eigen::Ref<const Eigen::Matrix3Xd> accel, const Eigen::Matrix3d& matrix) {
  double sum = 0.0;
  double sum2 = 0.0;
  std::size_t n = 0;
  for (Eigen::Index i = 0; i < field.cols(); ++i) {
    const Eigen::Vector3d a = matrix * accel.col(i);
    const double norms = a.norm() * field.col(i).norm();
    if (!(norms > 0.0)) continue;
    const double angle = std::acos(std::clamp(a.dot(field.col(i)) / norms, -1.0, 1.0)) * 180.0 / std::numbers::pi;
    sum += angle;
    sum2 += angle * angle;
    ++n;
  }
  if (n < 3) return std::nullopt;
  const double mean = sum / static_cast<double>(n);
  return std::sqrt(std::max(0.0, sum2 / static_cast<double>(n) - mean * mean));
}

}  // namespace

std::optional<double> dip_spread_deg(Eigen::Ref<const Eigen::Matrix3Xd> field,
                                     Eigen::Ref<const Eigen::Matrix3Xd> accel) {
  return angle_spread_deg(field, accel, Eigen::Matrix3d::Identity());
}

std::optional<DipConsistency> dip_consistency(Eigen::Ref<const Eigen::Matrix3Xd> field,
                                              Eigen::Ref<const Eigen::Matrix3Xd> accel) {
  const std::optional<double> logged = dip_spread_deg(field, accel);
  if (!logged) return std::nullopt;
  DipConsistency out{*logged, SensorAxes{}, *logged};
  std::array<int, 3> order{0, 1, 2};
  do {
    for (int signs = 0; signs < 8; ++signs) {
      const SensorAxes axes{order, {signs & 1 ? -1.0 : 1.0, signs & 2 ? -1.0 : 1.0, signs & 4 ? -1.0 : 1.0}};
      if (!right_handed(axes)) continue;
      const std::optional<double> spread = angle_spread_deg(field, accel, vehicle_from_sensor(axes));
      if (spread && *spread < out.best_spread_deg) {
        out.best = axes;
        out.best_spread_deg = *spread;
      }
    }
  } while (std::next_permutation(order.begin(), order.end()));
  return out;
}

}  // namespace swinglab::analysis
