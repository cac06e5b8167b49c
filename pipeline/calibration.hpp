// Three-axis calibration of a stored log, exported for fleet tooling: swinglab
// JSON, ArduPilot and PX4 parameter lines, or a C header. Shared by
// GET /api/v1/logs/{id}/calibration and `swinglab calibration`.
#pragma once

#include <cstdint>
#include <expected>
#include <string>
#include <string_view>

#include "pipeline/error.hpp"
#include "storage/store.hpp"

namespace swinglab::pipeline {

struct CalibrationDocument {
  std::string content_type;  // e.g. "application/json", "text/plain; charset=utf-8"
  std::string file_name;     // suggested download name, e.g. "log-7-ardupilot.param"
  std::string body;
};

enum class CalibrationFormat { Json, ArduPilot, Px4, CHeader };

inline constexpr CalibrationFormat kCalibrationFormats[] = {CalibrationFormat::Json, CalibrationFormat::ArduPilot,
                                                            CalibrationFormat::Px4, CalibrationFormat::CHeader};

// "json", "ardupilot", "px4", "c-header".
std::string_view to_string(CalibrationFormat format);

// The names parse_calibration_format reads, comma separated, for help texts:
// "json, ardupilot, px4, c-header".
std::string calibration_format_list();

// The format of a name in calibration_format_list(); UnknownFormat (listing them) otherwise.
std::expected<CalibrationFormat, PipelineError> parse_calibration_format(std::string_view name);

// Loads the log's (mx, my, mz), fits the ellipsoid model ladder and renders the
// chosen calibration in the format. Fails with NotFound, NotThreeAxis, Refused
// (the message says what is missing, e.g. which orientations a planar swing did
// not visit), Unit, Busy or Storage.
std::expected<CalibrationDocument, PipelineError> calibrate_log(storage::Store& store, std::int64_t log_id,
                                                                CalibrationFormat format);

// The JSON Schemas of the json format's document (CalibrationDocument and the
// schemas it refers to) as the text of one object keyed by name, written from
// the field tables that write the document.
std::string calibration_schemas_text();

}  // namespace swinglab::pipeline
