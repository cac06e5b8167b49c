// ArduPilot, PX4 and C-header text for a calibration, with unit conversion.
#include "analysis/calibration_export.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>

namespace swinglab::analysis {
namespace {

constexpr double kMilligaussPerGauss = 1000.0;

std::string format(const char* pattern, double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, pattern, value);
  return buffer;
}

// A C float literal: %.9g keeps every digit of a float; a bare integer needs a
// decimal point before the 'f' suffix.
std::string c_float(double value) {
  std::string text = format("%.9g", value);
  if (text.find_first_of(".e") == std::string::npos) text += ".0";
  return text + "f";
}

std::string_view unit_symbol(FieldUnit unit) {
  switch (unit) {
    case FieldUnit::Gauss:
      return "G";
    case FieldUnit::Milligauss:
      return "mG";
    case FieldUnit::Microtesla:
      return "uT";
    case FieldUnit::Nanotesla:
      return "nT";
    case FieldUnit::Counts:
      return "counts";
  }
  return "?";
}

std::expected<FieldUnit, ExportError> checked_unit(const EllipsoidCalibration& calibration, std::string_view unit) {
  if (!calibration.hard_iron.allFinite() || !calibration.soft_iron.allFinite() ||
      !std::isfinite(calibration.field_magnitude)) {
    return std::unexpected(ExportError{ExportErrorKind::NonFinite, "the calibration holds a NaN or infinite value"});
  }
  return parse_field_unit(unit);
}

// Physical units only: the autopilots expect Gauss-based values.
std::expected<double, ExportError> gauss_factor(FieldUnit unit, std::string_view target) {
  if (unit == FieldUnit::Counts) {
    return std::unexpected(ExportError{
        ExportErrorKind::NoPhysicalUnit,
        "the log is in raw counts: " + std::string(target) +
            " needs offsets in Gauss, and the sensor's gain (counts per Gauss) is not known; convert the log first"});
  }
  return gauss_per_unit(unit);
}

}  // namespace

std::expected<FieldUnit, ExportError> parse_field_unit(std::string_view text) {
  std::string lower;
  for (char c : text) lower += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (lower == "g" || lower == "ga" || lower == "gauss") return FieldUnit::Gauss;
  if (lower == "mg" || lower == "mga" || lower == "mgauss" || lower == "milligauss") return FieldUnit::Milligauss;
  // "µT" in UTF-8 is 0xC2 0xB5 followed by "t" after lowering.
  if (lower == "ut" || lower == "\xC2\xB5t" || lower == "microtesla") return FieldUnit::Microtesla;
  if (lower == "nt" || lower == "nanotesla") return FieldUnit::Nanotesla;
  if (lower == "counts" || lower == "raw" || lower == "lsb") return FieldUnit::Counts;
  return std::unexpected(
      ExportError{ExportErrorKind::UnknownUnit, "unknown field unit \"" + std::string(text) +
                                                    "\": expected G, mG, uT, nT or counts"});
}

double gauss_per_unit(FieldUnit unit) {
  switch (unit) {
    case FieldUnit::Gauss:
      return 1.0;
    case FieldUnit::Milligauss:
      return 1e-3;
    case FieldUnit::Microtesla:
      return 1e-2;  // 1 T = 1e4 G
    case FieldUnit::Nanotesla:
      return 1e-5;
    case FieldUnit::Counts:
      return 0.0;
  }
  return 0.0;
}

std::expected<std::string, ExportError> export_ardupilot(const EllipsoidCalibration& calibration,
                                                         std::string_view unit) {
  const auto parsed = checked_unit(calibration, unit);
  if (!parsed) return std::unexpected(parsed.error());
  const auto factor = gauss_factor(*parsed, "ArduPilot");
  if (!factor) return std::unexpected(factor.error());
  const double to_mgauss = *factor * kMilligaussPerGauss;
  const Eigen::Matrix3d& a = calibration.soft_iron;
  std::string out = "# ArduPilot compass calibration (swinglab, model " + std::string(model_name(calibration.model)) +
                    ", field " + format("%.1f", calibration.field_magnitude * to_mgauss) + " mGauss)\n";
  out += "# corrected = [[DIA_X ODI_X ODI_Y] [ODI_X DIA_Y ODI_Z] [ODI_Y ODI_Z DIA_Z]] * (raw + OFS); OFS in mGauss\n";
  static constexpr std::array<const char*, 3> kAxis = {"X", "Y", "Z"};
  for (int i = 0; i < 3; ++i) {
    out += std::string("COMPASS_OFS_") + kAxis[static_cast<std::size_t>(i)] + "," +
           format("%.3f", -calibration.hard_iron(i) * to_mgauss) + "\n";
  }
  for (int i = 0; i < 3; ++i) {
    out += std::string("COMPASS_DIA_") + kAxis[static_cast<std::size_t>(i)] + "," + format("%.6f", a(i, i)) + "\n";
  }
  out += "COMPASS_ODI_X," + format("%.6f", a(0, 1)) + "\n";
  out += "COMPASS_ODI_Y," + format("%.6f", a(0, 2)) + "\n";
  out += "COMPASS_ODI_Z," + format("%.6f", a(1, 2)) + "\n";
  return out;
}

std::expected<std::string, ExportError> export_px4(const EllipsoidCalibration& calibration, std::string_view unit) {
  const auto parsed = checked_unit(calibration, unit);
  if (!parsed) return std::unexpected(parsed.error());
  const auto factor = gauss_factor(*parsed, "PX4");
  if (!factor) return std::unexpected(factor.error());
  const Eigen::Matrix3d& a = calibration.soft_iron;
  std::string out = "# PX4 magnetometer calibration (swinglab, model " + std::string(model_name(calibration.model)) +
                    ", field " + format("%.4f", calibration.field_magnitude * *factor) + " Gauss)\n";
  out += "# corrected = [[XSCALE XODIAG YODIAG] [XODIAG YSCALE ZODIAG] [YODIAG ZODIAG ZSCALE]] * (raw - OFF); OFF in Gauss\n";
  static constexpr std::array<const char*, 3> kAxis = {"X", "Y", "Z"};
  for (int i = 0; i < 3; ++i) {
    out += std::string("param set CAL_MAG0_") + kAxis[static_cast<std::size_t>(i)] + "OFF " +
           format("%.6f", calibration.hard_iron(i) * *factor) + "\n";
  }
  for (int i = 0; i < 3; ++i) {
    out += std::string("param set CAL_MAG0_") + kAxis[static_cast<std::size_t>(i)] + "SCALE " +
           format("%.6f", a(i, i)) + "\n";
  }
  out += "param set CAL_MAG0_XODIAG " + format("%.6f", a(0, 1)) + "\n";
  out += "param set CAL_MAG0_YODIAG " + format("%.6f", a(0, 2)) + "\n";
  out += "param set CAL_MAG0_ZODIAG " + format("%.6f", a(1, 2)) + "\n";
  return out;
}

std::expected<std::string, ExportError> export_c_header(const EllipsoidCalibration& calibration,
                                                        std::string_view unit) {
  const auto parsed = checked_unit(calibration, unit);
  if (!parsed) return std::unexpected(parsed.error());
  const Eigen::Vector3d& b = calibration.hard_iron;
  const Eigen::Matrix3d& a = calibration.soft_iron;
  const std::string symbol(unit_symbol(*parsed));
  std::string out = "/* Magnetometer calibration exported by swinglab (model " +
                    std::string(model_name(calibration.model)) + "), unit " + symbol + ".\n";
  out += " * corrected = SWINGLAB_MAG_SOFT_IRON * (raw - SWINGLAB_MAG_HARD_IRON);\n";
  out += " * |corrected| = SWINGLAB_MAG_FIELD_STRENGTH in a clean field. */\n";
  out += "#ifndef SWINGLAB_MAG_CALIBRATION_H\n#define SWINGLAB_MAG_CALIBRATION_H\n\n";
  out += "static const float SWINGLAB_MAG_HARD_IRON[3] = {" + c_float(b(0)) + ", " + c_float(b(1)) + ", " +
         c_float(b(2)) + "};\n";
  out += "static const float SWINGLAB_MAG_SOFT_IRON[3][3] = {\n";
  for (int i = 0; i < 3; ++i) {
    out += "    {" + c_float(a(i, 0)) + ", " + c_float(a(i, 1)) + ", " + c_float(a(i, 2)) + "}" + (i < 2 ? "," : "") +
           "\n";
  }
  out += "};\n";
  out += "static const float SWINGLAB_MAG_FIELD_STRENGTH = " + c_float(calibration.field_magnitude) + ";\n\n";
  out += "#endif /* SWINGLAB_MAG_CALIBRATION_H */\n";
  return out;
}

}  // namespace swinglab::analysis
