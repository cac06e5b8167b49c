// Typed analysis parameters and their JSON form: the one place that fixes the
// parameter names. What a stored result depends on besides the samples and the
// analysis version.
#pragma once

#include <expected>
#include <optional>
#include <string>
#include <string_view>

#include "analysis/compensation.hpp"
#include "analysis/reference.hpp"
#include "analysis/sensor_axes.hpp"
#include "analysis/swing_analysis.hpp"
#include "core/sample_table.hpp"
#include "pipeline/attitude.hpp"

namespace swinglab::pipeline {

// JSON: {"reference_mode": "auto"|"column"|"uniform_rotation",
//        "reference_column": "heading_ref", "axes": "x,y" | "x,-z,y",
//        "rate_mode": "auto"|"free"|"whole_turns", "baseline_zero_deg": number|null,
//        "attitude": "auto"|"pitch_roll_columns"|"quaternion_columns"|"gyro_accelerometer"|
//                    "accelerometer"|"none"}
// The members are ordered so that the struct has no tail padding: libc++ 16's
// std::expected keeps its has-value flag in the tail padding of its value, and
// a copy of a trivially copyable value overwrote it (found by fuzz_http).
struct AnalysisParameters {
  analysis::ReferenceMode reference_mode = analysis::ReferenceMode::Auto;
  AttitudeSource attitude = AttitudeSource::Auto;  // pipeline/attitude.hpp
  analysis::RateMode rate_mode = analysis::RateMode::Auto;
  Channel reference_column = Channel::heading_ref;
  analysis::AxisConvention convention;  // "FORWARD,RIGHT": how the heading reads (mx; my)
  // "FORWARD,RIGHT,DOWN": the sensor's mounting; the field (and accelerometer) is
  // turned into the vehicle's axes before anything else, and convention is x,y.
  std::optional<analysis::SensorAxes> sensor_axes;
  std::optional<double> baseline_zero_deg;  // the paper's baseline-run zero

  friend bool operator==(const AnalysisParameters&, const AnalysisParameters&) = default;
};

struct ParametersError {
  enum class Kind {
    Malformed,     // not JSON, or not a JSON object
    InvalidField,  // unknown field, wrong type or a value outside its set
  };
  Kind kind;
  std::string message;  // names the field and the offending value
};

// Parses parameters JSON (an object; absent fields keep their defaults, so "" and
// "{}" give the defaults). Fails with Malformed or InvalidField; unknown fields are
// refused so a typo does not silently run the default analysis.
std::expected<AnalysisParameters, ParametersError> parse_analysis_parameters(std::string_view json_text);

// A reference mode by its name ("auto", "column", "uniform_rotation"); InvalidField otherwise.
std::expected<analysis::ReferenceMode, ParametersError> parse_reference_mode(std::string_view text);

// An attitude source by its name (pipeline/attitude.hpp); InvalidField otherwise.
std::expected<AttitudeSource, ParametersError> parse_attitude_source(std::string_view text);

// Sets the axes from their text: two signed axes (FORWARD,RIGHT of x and y) set
// convention, three (FORWARD,RIGHT,DOWN of x, y and z) set sensor_axes. InvalidField
// with the reason otherwise. The one reader of "axes" (JSON, CLI --axes).
std::expected<void, ParametersError> set_axes(AnalysisParameters& parameters, std::string_view text);

// The text form set_axes reads, e.g. "x,y" or "x,-z,y".
std::string axes_text(const AnalysisParameters& parameters);

// The parameters as a JSON object with every field (the form parse reads).
std::string analysis_parameters_text(const AnalysisParameters& parameters);

// The canonical key under which a result is stored: compact JSON with sorted keys
// and every field present, so equal parameters always give the same key.
std::string parameters_key(const AnalysisParameters& parameters);

}  // namespace swinglab::pipeline
