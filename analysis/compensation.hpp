// Ellipse -> circle compensation of the horizontal field (seed paper eq. 5-7) and
// compass heading under an explicit sensor axis convention.
#pragma once

#include <expected>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "analysis/ellipse.hpp"

namespace swinglab::analysis {

// Which sensor axis (0 = x, 1 = y) points forward and which right, each with a
// sign: body_forward = forward_sign * p[forward_axis], body_right likewise. The
// default is the swinglab frame (x forward, y right, z down). Heading is then
// atan2(-right, forward): degrees clockwise from magnetic north, in [0, 360).
struct AxisConvention {
  int forward_axis = 0;
  double forward_sign = 1.0;
  int right_axis = 1;
  double right_sign = 1.0;

  friend bool operator==(const AxisConvention&, const AxisConvention&) = default;
};

enum class CompensationErrorKind {
  DegenerateEllipse,      // a semi-axis is not positive and finite
  InvalidAxisConvention,  // axes not {0, 1} in some order, or signs not +-1, or bad text
};

struct CompensationError {
  CompensationErrorKind kind;
  std::string message;
};

// Returns the convention if it is a signed permutation of (x, y), else
// InvalidAxisConvention.
std::expected<AxisConvention, CompensationError> validate(const AxisConvention& convention);

// Parses "FORWARD,RIGHT" with each a signed axis, e.g. "x,y" (default), "y,-x",
// "-x,-y"; returns InvalidAxisConvention naming the text otherwise.
std::expected<AxisConvention, CompensationError> parse_axis_convention(std::string_view text);

// The text form parse_axis_convention reads, e.g. "x,y" or "-y,x".
std::string to_string(const AxisConvention& convention);

// The affine map p' = matrix * (p - center) with
// matrix = R(phi) diag(1, rx/ry) R(-phi) (paper eq. 5-7: translate, rotate onto the
// principal axes, stretch the minor axis to the major radius, rotate back), so the
// ellipse becomes a circle of radius rx around the origin.
struct Compensation {
  Eigen::Vector2d center = Eigen::Vector2d::Zero();
  Eigen::Matrix2d matrix = Eigen::Matrix2d::Identity();
  double radius = 0.0;  // the circle's radius after the map: the ellipse's rx
};

// Returns the compensation of the ellipse, or DegenerateEllipse when rx or ry is
// not positive and finite.
std::expected<Compensation, CompensationError> make_compensation(const Ellipse& ellipse);

// Applies the map to every column of points (2xN).
Eigen::Matrix2Xd compensate(const Compensation& compensation, Eigen::Ref<const Eigen::Matrix2Xd> points);

// Heading in degrees [0, 360) of one horizontal field vector in sensor axes.
// The zero vector has no direction; it returns 0 (callers reject it earlier).
double heading_deg(const Eigen::Vector2d& field, const AxisConvention& convention = {});

// Headings of every column (raw heading when given raw points).
std::vector<double> headings_deg(Eigen::Ref<const Eigen::Matrix2Xd> points, const AxisConvention& convention = {});

// Headings of every column after the map: headings_deg(compensate(compensation,
// points)) in one pass, without the 2xN copy.
std::vector<double> compensated_headings_deg(const Compensation& compensation,
                                             Eigen::Ref<const Eigen::Matrix2Xd> points,
                                             const AxisConvention& convention = {});

}  // namespace swinglab::analysis
