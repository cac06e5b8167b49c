// Export of a known calibration to ArduPilot, PX4 and C-header text: exact lines,
// unit conversion and the refusals.
#include "analysis/calibration_export.hpp"

#include <cmath>
#include <string>

#include <gtest/gtest.h>

namespace swinglab::analysis {
namespace {

// b in µT; A symmetric with distinct entries so any transposition shows.
EllipsoidCalibration known_calibration() {
  EllipsoidCalibration cal;
  cal.model = EllipsoidModel::Full;
  cal.hard_iron = Eigen::Vector3d(12.5, -3.25, 40.0);
  cal.soft_iron << 1.02, 0.011, -0.022, 0.011, 0.97, 0.033, -0.022, 0.033, 1.01;
  cal.field_magnitude = 48.0;
  return cal;
}

TEST(CalibrationExport, ArduPilotOffsetsAreNegatedMilligauss) {
  const auto text = export_ardupilot(known_calibration(), "uT");
  ASSERT_TRUE(text.has_value()) << text.error().message;
  // 12.5 µT = 0.125 G = 125 mG, applied as raw + OFS, so OFS = −125.
  const std::string expected_lines =
      "COMPASS_OFS_X,-125.000\n"
      "COMPASS_OFS_Y,32.500\n"
      "COMPASS_OFS_Z,-400.000\n"
      "COMPASS_DIA_X,1.020000\n"
      "COMPASS_DIA_Y,0.970000\n"
      "COMPASS_DIA_Z,1.010000\n"
      "COMPASS_ODI_X,0.011000\n"
      "COMPASS_ODI_Y,-0.022000\n"
      "COMPASS_ODI_Z,0.033000\n";
  ASSERT_GE(text->size(), expected_lines.size());
  EXPECT_EQ(text->substr(text->size() - expected_lines.size()), expected_lines);
  EXPECT_NE(text->find("field 480.0 mGauss"), std::string::npos) << *text;
}

TEST(CalibrationExport, Px4OffsetsArePositiveGauss) {
  const auto text = export_px4(known_calibration(), "µT");
  ASSERT_TRUE(text.has_value()) << text.error().message;
  const std::string expected_lines =
      "param set CAL_MAG0_XOFF 0.125000\n"
      "param set CAL_MAG0_YOFF -0.032500\n"
      "param set CAL_MAG0_ZOFF 0.400000\n"
      "param set CAL_MAG0_XSCALE 1.020000\n"
      "param set CAL_MAG0_YSCALE 0.970000\n"
      "param set CAL_MAG0_ZSCALE 1.010000\n"
      "param set CAL_MAG0_XODIAG 0.011000\n"
      "param set CAL_MAG0_YODIAG -0.022000\n"
      "param set CAL_MAG0_ZODIAG 0.033000\n";
  ASSERT_GE(text->size(), expected_lines.size());
  EXPECT_EQ(text->substr(text->size() - expected_lines.size()), expected_lines);
  EXPECT_NE(text->find("field 0.4800 Gauss"), std::string::npos) << *text;
}

TEST(CalibrationExport, UnitConversionFactors) {
  EXPECT_DOUBLE_EQ(gauss_per_unit(*parse_field_unit("G")), 1.0);
  EXPECT_DOUBLE_EQ(gauss_per_unit(*parse_field_unit("mGauss")), 1e-3);
  EXPECT_DOUBLE_EQ(gauss_per_unit(*parse_field_unit("uT")), 1e-2);
  EXPECT_DOUBLE_EQ(gauss_per_unit(*parse_field_unit("nT")), 1e-5);
  // The same field in nT gives the same parameters as in µT.
  EllipsoidCalibration in_nanotesla = known_calibration();
  in_nanotesla.hard_iron *= 1000.0;
  in_nanotesla.field_magnitude *= 1000.0;
  EXPECT_EQ(*export_px4(in_nanotesla, "nT"), *export_px4(known_calibration(), "uT"));
  EXPECT_EQ(*export_ardupilot(in_nanotesla, "nanotesla"), *export_ardupilot(known_calibration(), "microtesla"));
}

TEST(CalibrationExport, CHeaderHoldsLogUnitArrays) {
  const auto text = export_c_header(known_calibration(), "uT");
  ASSERT_TRUE(text.has_value()) << text.error().message;
  EXPECT_NE(text->find("static const float SWINGLAB_MAG_HARD_IRON[3] = {12.5f, -3.25f, 40.0f};"), std::string::npos)
      << *text;
  EXPECT_NE(text->find("    {1.02f, 0.011f, -0.022f},\n    {0.011f, 0.97f, 0.033f},\n    {-0.022f, 0.033f, 1.01f}\n};"),
            std::string::npos)
      << *text;
  EXPECT_NE(text->find("static const float SWINGLAB_MAG_FIELD_STRENGTH = 48.0f;"), std::string::npos);
  EXPECT_NE(text->find("unit uT"), std::string::npos);
  EXPECT_NE(text->find("#ifndef SWINGLAB_MAG_CALIBRATION_H"), std::string::npos);
}

TEST(CalibrationExport, CountsRefusedForAutopilotsButNotForCHeader) {
  const auto ardupilot = export_ardupilot(known_calibration(), "counts");
  ASSERT_FALSE(ardupilot.has_value());
  EXPECT_EQ(ardupilot.error().kind, ExportErrorKind::NoPhysicalUnit);
  EXPECT_NE(ardupilot.error().message.find("counts per Gauss"), std::string::npos);
  const auto px4 = export_px4(known_calibration(), "LSB");
  ASSERT_FALSE(px4.has_value());
  EXPECT_EQ(px4.error().kind, ExportErrorKind::NoPhysicalUnit);
  EXPECT_TRUE(export_c_header(known_calibration(), "counts").has_value());
}

TEST(CalibrationExport, UnknownUnitRefused) {
  for (const char* unit : {"", "tesla?", "kG"}) {
    const auto text = export_c_header(known_calibration(), unit);
    ASSERT_FALSE(text.has_value()) << unit;
    EXPECT_EQ(text.error().kind, ExportErrorKind::UnknownUnit);
  }
}

TEST(CalibrationExport, NonFiniteRefused) {
  EllipsoidCalibration cal = known_calibration();
  cal.soft_iron(2, 1) = std::nan("");
  const auto text = export_px4(cal, "G");
  ASSERT_FALSE(text.has_value());
  EXPECT_EQ(text.error().kind, ExportErrorKind::NonFinite);
}

}  // namespace
}  // namespace swinglab::analysis
