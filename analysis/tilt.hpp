// Tilt compensation of a three-axis field: pitch and roll from log columns or
// from a static accelerometer, and the projection onto the horizontal plane
// (seed paper eqs. 2-3) that feeds the 2-D swing analysis.
#pragma once

#include <cstddef>
#include <expected>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace swinglab::analysis {

// Frames (shared with the simulator): sensor x forward, y right, z down;
// attitude as ZYX Euler angles, pitch θ nose up positive, roll γ right side
// down positive, so R_body<-ned = Rx(γ)ᵀ·Ry(θ)ᵀ·Rz(ψ)ᵀ and a level sensor has θ = γ = 0.

enum class TiltErrorKind {
  Empty,              // no samples
  LengthMismatch,     // the columns differ in length
  NonFinite,          // a NaN or infinite value
  UnknownAccelUnit,   // the typical |a| is neither about 1 (g) nor about 9.8 (m/s²)
  NoTime,             // a time-based estimate without a usable time column
  NotUnitQuaternion,  // quaternion columns whose norm is far from 1
};

struct TiltError {
  TiltErrorKind kind;
  std::string message;
};

// What the accelerometer measures. SpecificForce is the usual MEMS output (and
// the simulator's): a level sensor reads (0, 0, −1 g) because the support pushes
// up. Gravity is the opposite sign (some loggers store the gravity vector).
enum class AccelSense { SpecificForce, Gravity };

enum class AccelUnit { StandardGravity, MetresPerSecondSquared };

// A sample whose |a| departs from 1 g by more than this is not static: 0.1 g of
// horizontal acceleration mistaken for gravity tilts the estimate by up to
// atan(0.1) ≈ 5.7°, more than a compass swing tolerates.
inline constexpr double kStaticAccelToleranceG = 0.1;

inline constexpr double kStandardGravity = 9.80665;  // m/s² per g (CGPM 1901)

// The accelerometer's unit and the reading of 1 g in it.
struct AccelScale {
  AccelUnit unit = AccelUnit::StandardGravity;
  double per_g = 1.0;
};

// Checks the three columns and detects their unit from the median |a|
// (0.5–2 → g, 4.9–19.6 → m/s²). Fails with Empty, LengthMismatch, NonFinite or
// UnknownAccelUnit.
std::expected<AccelScale, TiltError> accelerometer_scale(std::span<const double> ax, std::span<const double> ay,
                                                         std::span<const double> az);

struct AccelTilt {
  std::vector<double> pitch_deg;
  std::vector<double> roll_deg;
  AccelUnit unit = AccelUnit::StandardGravity;  // detected from the median |a|
  std::size_t moving_samples = 0;               // | |a| − 1 g | > kStaticAccelToleranceG
  double max_deviation_g = 0.0;                 // largest | |a| − 1 g |
  std::string warning;                          // empty when every sample is static
};

// Static tilt from gravity: pitch = asin(f_x/|f|), roll = atan2(−f_y, −f_z)
// for the specific force f. The unit is detected by the median magnitude
// (0.5–2 → g, 4.9–19.6 → m/s²); samples in motion are kept but counted and
// reported in `warning`. Fails with Empty, LengthMismatch, NonFinite or
// UnknownAccelUnit.
std::expected<AccelTilt, TiltError> tilt_from_accelerometer(std::span<const double> ax, std::span<const double> ay,
                                                            std::span<const double> az,
                                                            AccelSense sense = AccelSense::SpecificForce);

// Projects each field column onto the local horizontal with the sample's pitch
// θ and roll γ (degrees): Xh = X cosθ + Y sinγ sinθ + Z cosγ sinθ,
// Yh = Y cosγ − Z sinγ (paper eqs. 2-3 for x forward, y right, z down), so that
// heading = atan2(−Yh, Xh). The field should already be free of hard and soft
// iron (a 3-D calibration), otherwise the offset is projected with it.
// Fails with Empty, LengthMismatch or NonFinite.
std::expected<Eigen::Matrix2Xd, TiltError> horizontal_components(Eigen::Ref<const Eigen::Matrix3Xd> field,
                                                                 std::span<const double> pitch_deg,
                                                                 std::span<const double> roll_deg);

}  // namespace swinglab::analysis
