// The attitude policy (see the header).
#include "pipeline/attitude.hpp"

#include <expected>
#include <utility>

#include "analysis/tilt.hpp"

namespace swinglab::pipeline {

AttitudeChoice choose_attitude(const SampleTable& samples) {
  AttitudeChoice choice;
  if (samples.has(Channel::pitch) && samples.has(Channel::roll)) {
    choice.attitude = Attitude{samples[Channel::pitch], samples[Channel::roll], "pitch_roll_columns"};
    return choice;
  }
  if (!samples.has(Channel::ax) || !samples.has(Channel::ay) || !samples.has(Channel::az)) return choice;
  std::expected<analysis::AccelTilt, analysis::TiltError> tilt =
      analysis::tilt_from_accelerometer(samples[Channel::ax], samples[Channel::ay], samples[Channel::az]);
  if (!tilt) {
    choice.warnings.push_back("accelerometer not used for tilt: " + tilt.error().message);
    return choice;
  }
  if (!tilt->warning.empty()) choice.warnings.push_back(tilt->warning);
  choice.attitude =
      Attitude{std::move(tilt->pitch_deg), std::move(tilt->roll_deg), "accelerometer", tilt->moving_samples};
  return choice;
}

}  // namespace swinglab::pipeline
