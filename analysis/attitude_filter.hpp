// Attitude (pitch and roll) from the other sources a log may carry: a logged
// quaternion, the gyro fused with the accelerometer (a Mahony filter run forward
// and backward over the whole log), or the accelerometer alone, smoothed in time
// with the accelerating samples left out. Frames are those of analysis/tilt.hpp.
#pragma once

#include <cstddef>
#include <expected>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "analysis/tilt.hpp"

namespace swinglab::analysis {

// Per-sample pitch θ and roll γ in degrees, with what the estimate noticed.
struct AttitudeEstimate {
  std::vector<double> pitch_deg;
  std::vector<double> roll_deg;
  // Samples whose |a| departs from 1 g by more than kStaticAccelToleranceG (the
  // sensor was accelerating), and by more than kAccelRejectToleranceG: the
  // latter's accelerometer reading was given no weight (the gyro or the
  // neighbouring samples carried the attitude through them).
  std::size_t accelerating_samples = 0;
  std::size_t rejected_samples = 0;
  // Gyro fusion only: the gyro bias the filter removed (deg/s, body axes).
  Eigen::Vector3d gyro_bias_dps = Eigen::Vector3d::Zero();
  std::string warning;  // empty when nothing is worth saying
};

// The four quaternion columns, scalar first.
struct QuaternionColumns {
  std::span<const double> w, x, y, z;
};

// Pitch and roll of the quaternion q (Hamilton, scalar first) that rotates body
// vectors into NED, R_ned<-body = Rz(ψ)·Ry(θ)·Rx(γ): θ = asin(2(wy − xz)),
// γ = atan2(2(wx + yz), 1 − 2(x² + y²)). Each q is normalised first. Fails with
// Empty, LengthMismatch, NonFinite or NotUnitQuaternion (|q| far from 1: the
// columns are not an attitude quaternion).
std::expected<AttitudeEstimate, TiltError> attitude_from_quaternion(const QuaternionColumns& q);

// The three columns of one body vector (gyro rate or specific force).
struct VectorColumns {
  std::span<const double> x, y, z;
};

// Gyro rate (deg/s, body axes) fused with the accelerometer (specific force, g
// or m/s², unit detected as in tilt_from_accelerometer) by a Mahony filter.
// The gyro bias starts from the mean rate over the log's leading static
// samples and is refined by the filter's integral term; accelerometer samples
// off 1 g by more than kAccelRejectToleranceG get no weight. The whole log is available, so the filter runs
// forward, backward from the forward pass's end state, and the two passes are
// averaged: neither start-up transient nor filter lag survives. Fails with
// Empty, LengthMismatch, NonFinite, UnknownAccelUnit, or NoTime (time missing,
// not finite, running backwards, or spanning nothing).
std::expected<AttitudeEstimate, TiltError> fuse_gyro_accelerometer(std::span<const double> time_s,
                                                                   const VectorColumns& gyro_dps,
                                                                   const VectorColumns& accel);

// Accelerometer alone: each sample's tilt is that of the static samples'
// specific force averaged over a Gaussian time window (kAccelSmoothingSigmaS),
// which removes the zero-mean accelerations of a hand; samples off 1 g by more
// than kAccelRejectToleranceG are left out of every average. A sample with no
// accelerating sample (| |a| − 1 g | > kStaticAccelToleranceG) within the
// window, or no kept one, keeps its own reading: a static sensor's reading is
// its tilt, and averaging would only blur a fast tilt. Fails as tilt_from_accelerometer does, or with NoTime.
std::expected<AttitudeEstimate, TiltError> smoothed_accelerometer_tilt(std::span<const double> time_s,
                                                                       const VectorColumns& accel);

// Accelerometer samples whose |a| departs from 1 g by more than this are left
// out of the fusion and the smoothing. Both average the hand's accelerations
// away, so only what they cannot average need go: bumps and shakes. Leaving out
// every sample past kStaticAccelToleranceG would not do: |a| reveals the
// vertical acceleration, which in real motion goes with the horizontal one, so
// the samples kept would not average to zero (on a simulated 0.1 g hand motion
// that selection tilts the estimate by degrees).
inline constexpr double kAccelRejectToleranceG = 0.3;

// Time window of the accelerometer-alone smoothing (Gaussian sigma). A hand
// moving the sensor by a few centimetres accelerates it at 1 Hz and above
// (0.1 g at 1 Hz is 2.5 cm of travel), which a 0.4 s sigma attenuates to under
// 5 %; the tilt of a hand-held level turn wanders at 0.3 Hz and below, kept to
// within 25 %.
inline constexpr double kAccelSmoothingSigmaS = 0.4;

}  // namespace swinglab::analysis
