// The attitude policy (see the header).
#include "pipeline/attitude.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <expected>
#include <iterator>
#include <utility>

#include "analysis/attitude_filter.hpp"
#include "analysis/tilt.hpp"

namespace swinglab::pipeline {
namespace {

using Estimate = std::expected<analysis::AttitudeEstimate, analysis::TiltError>;

// What each source needs (the first `count` channels), and how a log that
// lacks it is told. Auto tries the sources in kAttitudeSources' order.
struct SourceNeeds {
  AttitudeSource source;
  std::array<Channel, 6> channels;
  std::size_t count;
  const char* lacking;

  bool met_by(const SampleTable& samples) const {
    return std::all_of(channels.begin(), channels.begin() + static_cast<std::ptrdiff_t>(count),
                       [&](Channel channel) { return samples.has(channel); });
  }
};

constexpr Channel kUnused = Channel::t;
constexpr SourceNeeds kNeeds[] = {
    {AttitudeSource::PitchRollColumns, {Channel::pitch, Channel::roll, kUnused, kUnused, kUnused, kUnused}, 2,
     "no pitch and roll columns"},
    {AttitudeSource::QuaternionColumns, {Channel::qw, Channel::qx, Channel::qy, Channel::qz, kUnused, kUnused}, 4,
     "no qw, qx, qy and qz columns"},
    {AttitudeSource::GyroAccelerometer, {Channel::gx, Channel::gy, Channel::gz, Channel::ax, Channel::ay, Channel::az},
     6, "no gx, gy, gz and ax, ay, az columns"},
    {AttitudeSource::Accelerometer, {Channel::ax, Channel::ay, Channel::az, kUnused, kUnused, kUnused}, 3,
     "no ax, ay and az columns"},
};

analysis::VectorColumns columns(const SampleTable& samples, Channel x, Channel y, Channel z) {
  return {samples[x], samples[y], samples[z]};
}

std::string bias_note(const Eigen::Vector3d& bias) {
  char text[160];
  std::snprintf(text, sizeof text, "gyro bias estimated from the log and removed: (%.3f, %.3f, %.3f) deg/s",
                bias(0), bias(1), bias(2));
  return text;
}

analysis::AttitudeEstimate angles(std::vector<double> pitch_deg, std::vector<double> roll_deg) {
  analysis::AttitudeEstimate out;
  out.pitch_deg = std::move(pitch_deg);
  out.roll_deg = std::move(roll_deg);
  return out;
}

// The estimate of one source; the log has its columns.
Estimate estimate(const SampleTable& samples, AttitudeSource source) {
  const analysis::VectorColumns accel = columns(samples, Channel::ax, Channel::ay, Channel::az);
  switch (source) {
    case AttitudeSource::QuaternionColumns:
      return analysis::attitude_from_quaternion(
          {samples[Channel::qw], samples[Channel::qx], samples[Channel::qy], samples[Channel::qz]});
    case AttitudeSource::GyroAccelerometer:
      return analysis::fuse_gyro_accelerometer(samples[Channel::t], columns(samples, Channel::gx, Channel::gy, Channel::gz),
                                               accel);
    case AttitudeSource::Accelerometer:
      // Without time the smoothing has no window: each sample's own reading.
      if (!samples.has(Channel::t)) {
        std::expected<analysis::AccelTilt, analysis::TiltError> tilt =
            analysis::tilt_from_accelerometer(accel.x, accel.y, accel.z);
        if (!tilt) return std::unexpected(tilt.error());
        analysis::AttitudeEstimate own = angles(std::move(tilt->pitch_deg), std::move(tilt->roll_deg));
        own.accelerating_samples = tilt->moving_samples;
        own.warning = std::move(tilt->warning);
        return own;
      }
      return analysis::smoothed_accelerometer_tilt(samples[Channel::t], accel);
    case AttitudeSource::PitchRollColumns:  // viewed, not estimated (try_source)
    case AttitudeSource::Auto:
    case AttitudeSource::None: break;
  }
  return std::unexpected(analysis::TiltError{analysis::TiltErrorKind::Empty, "no attitude source"});
}

// Runs one source into the choice; false (with a warning) when it failed.
bool try_source(const SampleTable& samples, AttitudeSource source, AttitudeChoice& choice) {
  if (source == AttitudeSource::PitchRollColumns) {
    choice.attitude.emplace(std::span<const double>(samples[Channel::pitch]),
                            std::span<const double>(samples[Channel::roll]), std::string(to_string(source)), 0);
    return true;
  }
  Estimate result = estimate(samples, source);
  if (!result) {
    choice.warnings.push_back("attitude \"" + std::string(to_string(source)) + "\" not used: " + result.error().message);
    return false;
  }
  if (!result->warning.empty()) choice.warnings.push_back(result->warning);
  if (source == AttitudeSource::GyroAccelerometer) choice.warnings.push_back(bias_note(result->gyro_bias_dps));
  choice.attitude.emplace(std::move(result->pitch_deg), std::move(result->roll_deg), std::string(to_string(source)),
                          result->accelerating_samples);
  return true;
}

}  // namespace

std::string_view to_string(AttitudeSource source) {
  switch (source) {
    case AttitudeSource::Auto: return "auto";
    case AttitudeSource::PitchRollColumns: return "pitch_roll_columns";
    case AttitudeSource::QuaternionColumns: return "quaternion_columns";
    case AttitudeSource::GyroAccelerometer: return "gyro_accelerometer";
    case AttitudeSource::Accelerometer: return "accelerometer";
    case AttitudeSource::None: return "none";
  }
  return "auto";
}

AttitudeChoice choose_attitude(const SampleTable& samples, AttitudeSource source) {
  AttitudeChoice choice;
  if (source == AttitudeSource::None) return choice;
  for (AttitudeSource candidate : kAttitudeSources) {
    const auto found = std::find_if(std::begin(kNeeds), std::end(kNeeds),
                                    [&](const SourceNeeds& needs) { return needs.source == candidate; });
    if (found == std::end(kNeeds)) continue;  // auto and none need nothing
    if (source != AttitudeSource::Auto && source != candidate) continue;
    const SourceNeeds& needs = *found;
    if (!needs.met_by(samples)) {
      if (source == needs.source) {
        choice.warnings.push_back("attitude \"" + std::string(to_string(source)) + "\" was asked for but the log has " +
                                  needs.lacking + ": analysed as level");
      }
      continue;
    }
    if (try_source(samples, needs.source, choice)) return choice;
  }
  return choice;
}

}  // namespace swinglab::pipeline
