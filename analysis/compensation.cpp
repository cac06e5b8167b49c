// Ellipse -> circle map and heading computation.
#include "analysis/compensation.hpp"
#include "analysis/angle_deg.hpp"
#include "analysis/simd.hpp"

#include <cmath>
#include <numbers>
#include <utility>

#include <Eigen/Geometry>

namespace swinglab::analysis {
namespace {

CompensationError bad_convention(std::string message) {
  return {CompensationErrorKind::InvalidAxisConvention, std::move(message)};
}

// Parses one signed axis such as "x", "+y", "-x"; returns {axis, sign} or nothing.
std::expected<std::pair<int, double>, CompensationError> parse_axis(std::string_view text) {
  double sign = 1.0;
  if (!text.empty() && (text.front() == '+' || text.front() == '-')) {
    sign = text.front() == '-' ? -1.0 : 1.0;
    text.remove_prefix(1);
  }
  if (text == "x" || text == "X") return std::pair{0, sign};
  if (text == "y" || text == "Y") return std::pair{1, sign};
  return std::unexpected(bad_convention("axis must be x or y with an optional sign, got '" + std::string(text) + "'"));
}

}  // namespace

std::expected<AxisConvention, CompensationError> validate(const AxisConvention& c) {
  const bool axes_ok = (c.forward_axis == 0 && c.right_axis == 1) || (c.forward_axis == 1 && c.right_axis == 0);
  if (!axes_ok) return std::unexpected(bad_convention("forward and right must be the two different axes x and y"));
  const bool signs_ok = std::abs(c.forward_sign) == 1.0 && std::abs(c.right_sign) == 1.0;
  if (!signs_ok) return std::unexpected(bad_convention("axis signs must be +1 or -1"));
  return c;
}

std::expected<AxisConvention, CompensationError> parse_axis_convention(std::string_view text) {
  const std::size_t comma = text.find(',');
  if (comma == std::string_view::npos)
    return std::unexpected(bad_convention("axis convention must be FORWARD,RIGHT such as 'x,y', got '" +
                                          std::string(text) + "'"));
  auto forward = parse_axis(text.substr(0, comma));
  if (!forward) return std::unexpected(forward.error());
  auto right = parse_axis(text.substr(comma + 1));
  if (!right) return std::unexpected(right.error());
  return validate(AxisConvention{forward->first, forward->second, right->first, right->second});
}

std::string to_string(const AxisConvention& c) {
  auto axis = [](int index, double sign) { return std::string(sign < 0.0 ? "-" : "") + (index == 0 ? "x" : "y"); };
  return axis(c.forward_axis, c.forward_sign) + "," + axis(c.right_axis, c.right_sign);
}

std::expected<Compensation, CompensationError> make_compensation(const Ellipse& ellipse) {
  const bool finite = std::isfinite(ellipse.rx) && std::isfinite(ellipse.ry) && std::isfinite(ellipse.phi) &&
                      ellipse.center.allFinite();
  if (!finite || !(ellipse.rx > 0.0) || !(ellipse.ry > 0.0)) {
    return std::unexpected(CompensationError{CompensationErrorKind::DegenerateEllipse,
                                             "ellipse semi-axes must be positive and finite"});
  }
  // Paper eq. 5-7: p' = R(phi) diag(1, Rx/Ry) R(-phi) (p - c).
  const Eigen::Matrix2d rotation = Eigen::Rotation2Dd(ellipse.phi).toRotationMatrix();
  Compensation result;
  result.center = ellipse.center;
  result.matrix = rotation * Eigen::Vector2d(1.0, ellipse.rx / ellipse.ry).asDiagonal() * rotation.transpose();
  result.radius = ellipse.rx;
  return result;
}

Eigen::Matrix2Xd compensate(const Compensation& compensation, Eigen::Ref<const Eigen::Matrix2Xd> points) {
  return compensation.matrix * (points.colwise() - compensation.center);
}

double heading_deg(const Eigen::Vector2d& field, const AxisConvention& c) {
  // Clockwise from forward: the angle of (forward, -right).
  return internal::angle_deg(c.forward_sign * field(c.forward_axis), -c.right_sign * field(c.right_axis));
}

namespace {

// The headings of the points after the affine map x -> m (x - center), for
// each of the 2 x N coordinates at xy (column-major), into out.
SWINGLAB_VECTOR_CLONES void mapped_headings(const double* xy, std::size_t count, const Eigen::Matrix2d& m,
                                            const Eigen::Vector2d& center, const AxisConvention& c, double* out) {
  // The row of m that gives each axis, signed by the convention.
  const double f0 = c.forward_sign * m(c.forward_axis, 0), f1 = c.forward_sign * m(c.forward_axis, 1);
  const double r0 = -c.right_sign * m(c.right_axis, 0), r1 = -c.right_sign * m(c.right_axis, 1);
  const double cx = center.x(), cy = center.y();
#pragma omp simd
  for (std::size_t i = 0; i < count; ++i) {
    const double x = xy[2 * i] - cx, y = xy[2 * i + 1] - cy;
    out[i] = internal::angle_deg(f0 * x + f1 * y, r0 * x + r1 * y);
  }
}

}  // namespace

std::vector<double> headings_deg(Eigen::Ref<const Eigen::Matrix2Xd> points, const AxisConvention& c) {
  return compensated_headings_deg(Compensation{}, points, c);
}

std::vector<double> compensated_headings_deg(const Compensation& compensation,
                                             Eigen::Ref<const Eigen::Matrix2Xd> points, const AxisConvention& c) {
  std::vector<double> out(static_cast<std::size_t>(points.cols()));
  // A column stride other than 2 (a block of a larger matrix) is copied first.
  const Eigen::Matrix2Xd packed = points.outerStride() == 2 ? Eigen::Matrix2Xd() : Eigen::Matrix2Xd(points);
  const double* xy = points.outerStride() == 2 ? points.data() : packed.data();
  mapped_headings(xy, out.size(), compensation.matrix, compensation.center, c, out.data());
  return out;
}

}  // namespace swinglab::analysis
