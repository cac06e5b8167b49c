// The mounting of a three-axis sensor: which signed sensor axis points forward,
// right and down in the vehicle (analysis/tilt.hpp frames), so that a field
// logged with the sensor on its side is read in the vehicle's own axes.
#pragma once

#include <array>
#include <expected>
#include <optional>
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

// Whether an accelerometer shares the magnetometer's axes, from the dip: the
// angle between gravity and the Earth's field is 90 deg minus the inclination
// in every attitude, so on a calibrated field it stays constant up to noise and
// the sensor's accelerations. Its spread (standard deviation over the samples)
// as logged, and for the right-handed signed permutation of the accelerometer's
// axes that keeps it most nearly constant (the sign of gravity does not matter).
struct DipConsistency {
  double logged_spread_deg = 0.0;
  SensorAxes best;  // accelerometer axes, read in the magnetometer's: a = M(best) * logged
  double best_spread_deg = 0.0;
};

// field: the calibrated field (3xN, centred on the sphere); accel: 3xN. Samples
// where either vector is zero are skipped; nothing when fewer than 3 remain.
std::optional<DipConsistency> dip_consistency(Eigen::Ref<const Eigen::Matrix3Xd> field,
                                              Eigen::Ref<const Eigen::Matrix3Xd> accel);

// The logged spread alone (DipConsistency::logged_spread_deg), without trying
// the other axes: one pass instead of 24.
std::optional<double> dip_spread_deg(Eigen::Ref<const Eigen::Matrix3Xd> field, Eigen::Ref<const Eigen::Matrix3Xd> accel);

}  // namespace swinglab::analysis
