// Three-axis calibration of a stored log, exported for fleet tooling: swinglab
// JSON, ArduPilot and PX4 parameter lines, or a C header. Shared by
// GET /api/v1/logs/{id}/calibration and `swinglab calibration`.
#pragma once

#include <cstdint>
#include <expected>
#include <string>
#include <string_view>

#include "storage/store.hpp"

namespace swinglab::server {

struct CalibrationDocument {
  std::string content_type;  // e.g. "application/json", "text/plain; charset=utf-8"
  std::string file_name;     // suggested download name, e.g. "log-7-ardupilot.param"
  std::string body;
};

struct CalibrationError {
  enum class Kind {
    UnknownFormat,  // not json, ardupilot, px4 or c-header
    NotFound,       // no such log
    NotThreeAxis,   // the log has no mz channel
    Refused,        // the ellipsoid fit refused the data (planar, thin coverage...)
    Unit,           // the log's unit cannot be converted for this format
    Busy,           // the database stayed locked
    Storage,        // any other storage failure
  };
  Kind kind;
  std::string message;
};

// "json", "ardupilot", "px4", "c-header".
inline constexpr std::string_view kCalibrationFormats = "json, ardupilot, px4, c-header";

// Loads the log's (mx, my, mz), fits the ellipsoid model ladder and renders the
// chosen calibration in the format. Fails with the kinds above; the message says
// what is missing (e.g. which orientations a planar swing did not visit).
std::expected<CalibrationDocument, CalibrationError> export_calibration(storage::Store& store, std::int64_t log_id,
                                                                        std::string_view format);

}  // namespace swinglab::server
