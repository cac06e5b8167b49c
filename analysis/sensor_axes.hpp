// The mounting of a three-axis sensor: which signed sensor axis points forward,
// right and down in the vehicle (analysis/tilt.hpp frames), so that a field
// logged with the sensor on its side is read in the vehicle's own axes.
#pragma once

#include <array>
#include <expected>
#include <string>
#include <string_view>

#include <Eigen/Core>

#include "analysis/compensation.hpp"

namespace swinglab::analysis {

struct SensorAxes {
  std::array<int, 3> axis{0, 1, 2};           // sensor axis (0 x, 1 y, 2 z) along forward, right, down
  std::array<double, 3> sign{1.0, 1.0, 1.0};  // +1 or -1 each

  friend bool operator==(const SensorAxes&, const SensorAxes&) = default;
};

// Parses "FORWARD,RIGHT,DOWN" with each a signed sensor axis, e.g. "x,y,z" (the
// sensor is mounted in the vehicle's axes) or "x,-z,y" (forward x, right -z,
// down y: a sensor whose y axis points down). Fails with InvalidAxisConvention
// naming the text unless the three are a signed permutation of x, y and z.
std::expected<SensorAxes, CompensationError> parse_sensor_axes(std::string_view text);

// The text form parse_sensor_axes reads, e.g. "x,-z,y".
std::string to_string(const SensorAxes& axes);

// A signed permutation of determinant -1 mirrors the field: headings then
// turn the wrong way round. Physical sensor axes are right-handed, so such a
// mapping is almost always a sign typed wrong.
bool right_handed(const SensorAxes& axes);

// The vehicle-axes vector of a sensor-axes vector: v(k) = sign[k] * s(axis[k]).
Eigen::Matrix3d vehicle_from_sensor(const SensorAxes& axes);

}  // namespace swinglab::analysis
