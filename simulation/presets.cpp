// Table 1 presets and the lab-fixed dipole preset.
#include "simulation/presets.hpp"

#include <algorithm>
#include <string>

#include <Eigen/Geometry>

namespace swinglab::simulation {
namespace {

constexpr std::array<std::string_view, 7> kPresetNames = {"original", "hard1", "hard2", "soft1",
                                                          "soft2", "combined", "dipole"};

// The dipole preset's geometry: the sensor sits 0.10 length units forward of the
// turntable axis, the dipole 0.50 north of it, so the sensor passes 0.40 from it.
// The moment (east) gives a dipole field of 0.3 H at closest approach: the
// compensated heading then still swings by about 16 deg (the paper's > 10 deg),
// and the field varies smoothly enough (distance ratio 0.6/0.4) for A-E to fit it.
constexpr double kDipoleSensorRadius = 0.10;
constexpr double kDipoleDistance = 0.50;
constexpr double kDipoleClosest = kDipoleDistance - kDipoleSensorRadius;
constexpr double kDipoleMoment = 0.3 * kDipoleClosest * kDipoleClosest * kDipoleClosest;  // H = 1

SwingSpec table1_spec(const Table1Row& row) {
  SwingSpec spec;
  spec.sample_count = kPresetSampleCount;
  spec.sample_rate_hz = 10.0;
  spec.earth.horizontal = 1.0;
  const Eigen::Matrix2d rotation = Eigen::Rotation2Dd(row.phi).toRotationMatrix();
  const Eigen::Matrix2d s2 =
      rotation * Eigen::Vector2d(row.rx, row.ry).asDiagonal() * rotation.transpose() / spec.earth.horizontal;
  spec.soft_iron.setZero();
  spec.soft_iron.topLeftCorner<2, 2>() = s2;
  // The vertical axis gets the mean horizontal gain, so mz is on the same raw scale.
  spec.soft_iron(2, 2) = 0.5 * (row.rx + row.ry) / spec.earth.horizontal;
  spec.hard_iron = Eigen::Vector3d(row.cx, row.cy, 0.0);
  spec.noise.sigma = kPresetNoiseFraction;
  spec.noise.relative = true;
  spec.reference.enabled = true;
  return spec;
}

}  // namespace

std::span<const std::string_view> preset_names() { return kPresetNames; }

std::expected<SwingSpec, SimulationError> preset(std::string_view name) {
  const auto row = std::find_if(kTable1.begin(), kTable1.end(), [&](const Table1Row& r) { return r.name == name; });
  if (row != kTable1.end()) return table1_spec(*row);
  if (name == "dipole") {
    SwingSpec spec = table1_spec(kTable1[0]);
    spec.dipole.enabled = true;
    spec.dipole.sensor_offset_body = Eigen::Vector3d(kDipoleSensorRadius, 0.0, 0.0);
    spec.dipole.position_ned = Eigen::Vector3d(kDipoleDistance, 0.0, 0.0);
    spec.dipole.moment_ned = Eigen::Vector3d(0.0, kDipoleMoment, 0.0);
    return spec;
  }
  return std::unexpected(SimulationError{SimulationErrorKind::InvalidSpec,
                                         "unknown preset '" + std::string(name) +
                                             "' (original, hard1, hard2, soft1, soft2, combined, dipole)"});
}

analysis::Ellipse canonical(const Table1Row& row) {
  return canonical_ellipse(Eigen::Vector2d(row.cx, row.cy), row.rx, row.ry, row.phi);
}

}  // namespace swinglab::simulation
