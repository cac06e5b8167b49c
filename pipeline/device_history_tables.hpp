// Field tables of a swing's comparison with its reference swing: the
// history's `change` object and the `calibration_changed` warning (on a stored
// result and in the history), so one table writes each and gives its schema.
// Only for .cpp files of libraries that link nlohmann_json
// (pipeline/json_fields.hpp).
#pragma once

#include "pipeline/device_history.hpp"
#include "pipeline/json_fields.hpp"

namespace swinglab::pipeline {

// "CalibrationChange": reference_log_id, changed, classification, unit and the
// figures that decided it.
const json_fields::Object<SwingComparison>& calibration_change_table();

// "CalibrationWarning": code calibration_changed, message, and every field of
// calibration_change_table().
const json_fields::Object<SwingComparison>& calibration_warning_table();

}  // namespace swinglab::pipeline
