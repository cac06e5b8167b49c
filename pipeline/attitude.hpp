// The one attitude policy: where a log's pitch and roll come from. The analysis
// (tilt projection of the field) and the model comparison (ellipsoid + tilt)
// both read the attitude chosen here, so they cannot disagree.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/sample_table.hpp"

namespace swinglab::pipeline {

// Per-sample pitch θ and roll γ in degrees (analysis/tilt.hpp frames).
struct Attitude {
  std::vector<double> pitch_deg;
  std::vector<double> roll_deg;
  std::string source;  // "pitch_roll_columns" or "accelerometer"
  // Accelerometer only: samples whose |a| departs from 1 g (analysis/tilt.hpp),
  // where gravity was not the only force and the tilt is doubtful.
  std::size_t moving_samples = 0;
};

// Where the attitude may come from (the "attitude" analysis parameter): auto
// as below, only one of the two sets of columns, or none (the log is read as
// level, its tilt columns ignored).
enum class AttitudeSource { Auto, PitchRollColumns, Accelerometer, None };

inline constexpr AttitudeSource kAttitudeSources[] = {AttitudeSource::Auto, AttitudeSource::PitchRollColumns,
                                                      AttitudeSource::Accelerometer, AttitudeSource::None};

// "auto", "pitch_roll_columns", "accelerometer", "none".
std::string_view to_string(AttitudeSource source);

struct AttitudeChoice {
  std::optional<Attitude> attitude;   // none: the log has no usable attitude
  std::vector<std::string> warnings;  // what the estimate noticed or why it was not used
};

// The pitch/roll columns win over the accelerometer: they come from the
// logger's own attitude filter, which copes with motion. The accelerometer is
// read as specific force (a level sensor reads (0, 0, -1 g)); samples in motion
// are reported in warnings. No attitude when neither set of columns is complete.
// A source other than auto restricts the choice to it (a warning says when the
// log lacks it); none gives no attitude.
AttitudeChoice choose_attitude(const SampleTable& samples, AttitudeSource source = AttitudeSource::Auto);

}  // namespace swinglab::pipeline
