// The attitude policy (see the header).
#include "pipeline/attitude.hpp"

#include <expected>
#include <utility>

#include "analysis/tilt.hpp"

namespace swinglab::pipeline {

std::string_view to_string(AttitudeSource source) {
  switch (source) {
    case AttitudeSource::Auto: return "auto";
    case AttitudeSource::PitchRollColumns: return "pitch_roll_columns";
    case AttitudeSource::Accelerometer: return "accelerometer";
    case AttitudeSource::None: return "none";
  }
  return "auto";
}

AttitudeChoice choose_attitude(const SampleTable& samples, AttitudeSource source) {
  AttitudeChoice choice;
  if (source == AttitudeSource::None) return choice;
  const bool columns = samples.has(Channel::pitch) && samples.has(Channel::roll);
  const bool accelerometer = samples.has(Channel::ax) && samples.has(Channel::ay) && samples.has(Channel::az);
  if (source == AttitudeSource::PitchRollColumns && !columns) {
    choice.warnings.push_back("attitude \"pitch_roll_columns\" was asked for but the log has no pitch and roll "
                              "columns: analysed as level");
    return choice;
  }
  if (source == AttitudeSource::Accelerometer && !accelerometer) {
    choice.warnings.push_back("attitude \"accelerometer\" was asked for but the log has no ax, ay and az "
                              "columns: analysed as level");
    return choice;
  }
  if (columns && source != AttitudeSource::Accelerometer) {
    choice.attitude = Attitude{samples[Channel::pitch], samples[Channel::roll], "pitch_roll_columns"};
    return choice;
  }
  if (!accelerometer) return choice;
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
