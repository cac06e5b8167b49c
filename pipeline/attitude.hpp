// The one attitude policy: where a log's pitch and roll come from. The analysis
// (tilt projection of the field) and the model comparison (ellipsoid + tilt)
// both read the attitude chosen here, so they cannot disagree.
#pragma once

#include <cstddef>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "core/sample_table.hpp"

namespace swinglab::pipeline {

// Per-sample pitch θ and roll γ in degrees (analysis/tilt.hpp frames): views
// of the log's own pitch and roll columns (pitch_roll_columns: a long log's
// attitude is not copied), valid while its SampleTable lives, or of the angles
// an estimate owns. Moving keeps the views valid; copying would not, so an
// Attitude is move-only.
struct Attitude {
  Attitude(std::span<const double> pitch, std::span<const double> roll, std::string from, std::size_t moving)
      : pitch_deg(pitch), roll_deg(roll), source(std::move(from)), moving_samples(moving) {}
  Attitude(std::vector<double> pitch, std::vector<double> roll, std::string from, std::size_t moving)
      : source(std::move(from)), moving_samples(moving), owned_pitch_(std::move(pitch)), owned_roll_(std::move(roll)) {
    pitch_deg = owned_pitch_;
    roll_deg = owned_roll_;
  }
  Attitude(Attitude&&) noexcept = default;
  Attitude& operator=(Attitude&&) noexcept = default;
  Attitude(const Attitude&) = delete;
  Attitude& operator=(const Attitude&) = delete;

  std::span<const double> pitch_deg;
  std::span<const double> roll_deg;
  std::string source;  // to_string of the AttitudeSource that ran
  // Gyro fusion and accelerometer: samples whose |a| departs from 1 g
  // (analysis/tilt.hpp), whose accelerometer reading was left out.
  std::size_t moving_samples = 0;

 private:
  std::vector<double> owned_pitch_;
  std::vector<double> owned_roll_;
};

// Where the attitude may come from (the "attitude" analysis parameter): auto
// as below, only one source, or none (the log is read as level, its tilt
// columns ignored).
enum class AttitudeSource { Auto, PitchRollColumns, QuaternionColumns, GyroAccelerometer, Accelerometer, None };

// Every source; auto tries those between Auto and None in this order.
inline constexpr AttitudeSource kAttitudeSources[] = {
    AttitudeSource::Auto,          AttitudeSource::PitchRollColumns, AttitudeSource::QuaternionColumns,
    AttitudeSource::GyroAccelerometer, AttitudeSource::Accelerometer, AttitudeSource::None};

// "auto", "pitch_roll_columns", "quaternion_columns", "gyro_accelerometer",
// "accelerometer", "none".
std::string_view to_string(AttitudeSource source);

struct AttitudeChoice {
  std::optional<Attitude> attitude;   // none: the log has no usable attitude
  std::vector<std::string> warnings;  // what the estimate noticed or why it was not used
};

// Auto tries, in order: the pitch/roll columns and then a quaternion (both from
// the logger's own attitude filter, which copes with motion); the gyro fused
// with the accelerometer (analysis/attitude_filter.hpp), which rides through
// a hand's accelerations; the accelerometer alone, smoothed in time over its
// static samples. The accelerometer is read as specific force (a level sensor
// reads (0, 0, -1 g)); samples in motion are reported in warnings. A source
// that fails (a quaternion that is not one, a log without time) gives way to
// the next with a warning. No attitude when no source is complete. A source
// other than auto restricts the choice to it (a warning says when the log
// lacks it); none gives no attitude.
AttitudeChoice choose_attitude(const SampleTable& samples, AttitudeSource source = AttitudeSource::Auto);

}  // namespace swinglab::pipeline
