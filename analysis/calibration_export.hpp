// Text export of a three-axis calibration for fleet tooling: ArduPilot and PX4
// parameter lines and a C header. Pure formatting; JSON is the server's job.
#pragma once

#include <expected>
#include <string>
#include <string_view>

#include "analysis/ellipsoid_fit.hpp"

namespace swinglab::analysis {

enum class FieldUnit { Gauss, Milligauss, Microtesla, Nanotesla, Counts };

enum class ExportErrorKind {
  UnknownUnit,     // the unit text is not one swinglab knows
  NoPhysicalUnit,  // counts: the autopilot needs Gauss and the sensor's gain is unknown
  NonFinite,       // a NaN or infinite calibration value
};

struct ExportError {
  ExportErrorKind kind;
  std::string message;
};

// Parses a log's unit (case-insensitive): "G"/"Ga"/"gauss", "mG"/"mGauss"/
// "milligauss", "uT"/"µT"/"microtesla", "nT"/"nanotesla", "counts"/"raw"/"LSB".
// Returns UnknownUnit otherwise (also for an empty text).
std::expected<FieldUnit, ExportError> parse_field_unit(std::string_view text);

// Gauss per unit: 1 G = 1000 mG = 100 µT = 1e5 nT. Counts have no factor (0).
double gauss_per_unit(FieldUnit unit);

// ArduPilot parameters, one "NAME,VALUE" line each (Mission Planner .param
// format, '#' comment lines). AP_Compass_Backend::correct_field applies
//   corrected = [[DIA_X, ODI_X, ODI_Y], [ODI_X, DIA_Y, ODI_Z], [ODI_Y, ODI_Z, DIA_Z]] · (raw + OFS)
// with OFS in milligauss (AP_Compass_Params: "@Units: mGauss"), so OFS = −b in
// mGauss and the matrix is swinglab's A, which is normalised to det 1 like
// ArduPilot's calibrator keeps its diagonals near 1. Returns UnknownUnit,
// NoPhysicalUnit (counts) or NonFinite.
std::expected<std::string, ExportError> export_ardupilot(const EllipsoidCalibration& calibration,
                                                         std::string_view unit);

// PX4 parameters as "param set NAME VALUE" lines (NSH / MAVLink console).
// PX4's calibration::Magnetometer::Correct applies
//   corrected = scale · (raw − offset), scale = [[XSCALE, XODIAG, YODIAG],
//   [XODIAG, YSCALE, ZODIAG], [YODIAG, ZODIAG, ZSCALE]] (set_offdiagonal),
// with CAL_MAG0_{X,Y,Z}OFF in Gauss, so OFF = b in Gauss and scale = A.
// Returns UnknownUnit, NoPhysicalUnit (counts) or NonFinite.
std::expected<std::string, ExportError> export_px4(const EllipsoidCalibration& calibration, std::string_view unit);

// A C header with static const float arrays SWINGLAB_MAG_HARD_IRON[3],
// SWINGLAB_MAG_SOFT_IRON[3][3] and SWINGLAB_MAG_FIELD_STRENGTH, in the log's own
// unit (counts allowed): corrected = SOFT_IRON · (raw − HARD_IRON). Returns
// UnknownUnit or NonFinite.
std::expected<std::string, ExportError> export_c_header(const EllipsoidCalibration& calibration,
                                                        std::string_view unit);

}  // namespace swinglab::analysis
