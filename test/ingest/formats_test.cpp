// Real-world logs: column mappings, the aliases of common loggers, clocks,
// calendar timestamps, the closed set of field units, PX4 ULog and ArduPilot
// DataFlash (binary and text). Binary fixtures are written here from the
// published formats, so every expected value is the one the bytes encode.
#include "ingest/parse.hpp"

#include <gtest/gtest.h>

#include <numbers>

#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace swinglab::ingest {
namespace {

using Kind = ParseError::Kind;
using Values = std::vector<double>;

std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  EXPECT_TRUE(in.good()) << "cannot open " << path;
  std::ostringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

std::string fixture(const std::string& name) {
  return read_bytes(std::string(SWINGLAB_SOURCE_DIR) + "/test/ingest/fixtures/" + name);
}

ParsedLog parse_ok(std::string_view bytes, const ParseOptions& options = {}) {
  auto parsed = parse_log(bytes, options);
  EXPECT_TRUE(parsed.has_value()) << (parsed ? "" : parsed.error().message);
  return parsed ? std::move(*parsed) : ParsedLog{};
}

ParseError parse_error(std::string_view bytes, const ParseOptions& options = {}) {
  auto parsed = parse_log(bytes, options);
  EXPECT_FALSE(parsed.has_value()) << "parsed " << (parsed ? parsed->samples.size() : 0U) << " samples";
  return parsed ? ParseError{} : parsed.error();
}

ParseOptions mapped(std::string_view text) {
  ParseOptions options;
  auto mapping = parse_column_mapping(text);
  EXPECT_TRUE(mapping.has_value()) << (mapping ? "" : mapping.error().message);
  if (mapping) options.column_mapping = *mapping;
  return options;
}

const ParseWarning* warning(const ParsedLog& log, std::string_view code) {
  for (const ParseWarning& w : log.warnings) {
    if (w.code == code) return &w;
  }
  return nullptr;
}

const NamedColumn* extra(const ParsedLog& log, std::string_view name) {
  for (const NamedColumn& column : log.extra_columns) {
    if (column.name == name) return &column;
  }
  return nullptr;
}

// The eight points of the fixtures' circle: centre (0.05, -0.02), radius 0.3.
double circle_x(int i) { return 0.05 + 0.3 * std::cos(2 * M_PI * i / 8); }
double circle_y(int i) { return -0.02 + 0.3 * std::sin(2 * M_PI * i / 8); }

// ---- column mapping syntax -------------------------------------------------

TEST(ColumnMapping, ReadsNamesPositionsShortFormsAndJson) {
  auto mapping = parse_column_mapping("mx:mag_x, my=mag_y; t:time,ref:heading");
  ASSERT_TRUE(mapping.has_value()) << mapping.error().message;
  EXPECT_EQ(*mapping, (ColumnMapping{{"mx", "mag_x"}, {"my", "mag_y"}, {"t", "time"}, {"heading_ref", "heading"}}));
  auto positions = parse_column_mapping("mx:1,my:2,");
  ASSERT_TRUE(positions.has_value());
  EXPECT_EQ(*positions, (ColumnMapping{{"mx", "1"}, {"my", "2"}}));
  auto quoted = parse_column_mapping(R"x(mx:"Magnetic field x (µT)",my:"a,b")x");
  ASSERT_TRUE(quoted.has_value());
  EXPECT_EQ(quoted->at("my"), "a,b");
  auto json = parse_column_mapping(R"({"mx": "magnetometer_ga[0]", "my": 3, "reference": "yaw"})");
  ASSERT_TRUE(json.has_value()) << json.error().message;
  EXPECT_EQ(*json, (ColumnMapping{{"mx", "magnetometer_ga[0]"}, {"my", "3"}, {"heading_ref", "yaw"}}));
  // The text form reads back to the same mapping.
  EXPECT_EQ(parse_column_mapping(format_column_mapping(*quoted)).value(), *quoted);
}

TEST(ColumnMapping, RefusalsSayWhereAndHow) {
  const ParseError unknown = parse_column_mapping("mx:a,speed:b").error();
  EXPECT_EQ(unknown.kind, Kind::BadMapping);
  EXPECT_EQ(unknown.column, 6U);
  EXPECT_NE(unknown.message.find("unknown channel \"speed\""), std::string::npos) << unknown.message;
  EXPECT_NE(unknown.message.find("columns=mx:NAME,my:NAME"), std::string::npos);
  EXPECT_EQ(parse_column_mapping("mx mag_x").error().kind, Kind::BadMapping);
  EXPECT_NE(parse_column_mapping("mx:0").error().message.find("positions count from 1"), std::string::npos);
  EXPECT_NE(parse_column_mapping("mx:a,mx:b").error().message.find("mapped twice"), std::string::npos);
  EXPECT_EQ(parse_column_mapping("mx:").error().column, 4U);
  EXPECT_EQ(parse_column_mapping(R"({"mx": -1})").error().kind, Kind::BadMapping);
}

// ---- aliases of common loggers ----------------------------------------------

TEST(LoggerAliases, Px4SensorCombinedCsvIsReadInMicroseconds) {
  const ParsedLog log = parse_ok(fixture("px4_sensor_combined.csv"));
  ASSERT_EQ(log.samples.size(), 8U);
  EXPECT_NEAR(log.samples[Channel::t][0], 112.5, 1e-9);
  EXPECT_NEAR(log.samples[Channel::t][1] - log.samples[Channel::t][0], 0.004, 1e-9);
  EXPECT_EQ(log.time_unit, TimeUnit::Microseconds);
  ASSERT_NE(warning(log, "time_unit_guessed"), nullptr);
  EXPECT_NE(warning(log, "time_unit_guessed")->message.find("us"), std::string::npos);
  EXPECT_NEAR(log.samples[Channel::mx][2], circle_x(2), 1e-5);
  EXPECT_NEAR(log.samples[Channel::my][2], circle_y(2), 1e-5);
  EXPECT_EQ(log.samples[Channel::mz][0], 0.43);
  EXPECT_EQ(log.samples[Channel::az][0], -9.81);
  // Every numeric column the file has is kept.
  // gyro_rad[2] is the body rate about z in rad/s: gz in deg/s.
  ASSERT_EQ(log.samples[Channel::gz].size(), 8U);
  EXPECT_NEAR(log.samples[Channel::gz][0], 0.5 * 180.0 / std::numbers::pi, 1e-12);
  EXPECT_NE(extra(log, "magnetometer_timestamp_relative"), nullptr);
}

TEST(LoggerAliases, Px4SensorMagXyz) {
  const ParsedLog log = parse_ok(fixture("px4_sensor_mag.csv"));
  EXPECT_EQ(log.time_unit, TimeUnit::Microseconds);
  EXPECT_NEAR(log.samples[Channel::t][1] - log.samples[Channel::t][0], 0.01, 1e-12);
  EXPECT_NEAR(log.samples[Channel::mx][1], circle_x(1), 1e-5);
  EXPECT_NE(extra(log, "device_id"), nullptr);
  EXPECT_NE(extra(log, "temperature"), nullptr);
}

TEST(LoggerAliases, ArduPilotMavlogdumpCsvTakesTimeUsOverTheEpochTimestamp) {
  const ParsedLog log = parse_ok(fixture("ardupilot_mag.csv"));
  EXPECT_EQ(log.samples[Channel::t][0], 60.0);
  EXPECT_NEAR(log.samples[Channel::t][7], 60.7, 1e-9);
  EXPECT_EQ(log.samples[Channel::mx][0], 350);
  EXPECT_EQ(log.samples[Channel::my][2], 280);
  EXPECT_EQ(log.samples[Channel::mz][0], 430);
  ASSERT_NE(extra(log, "timestamp"), nullptr);
  EXPECT_EQ(extra(log, "OfsX")->values[0], 12);
}

TEST(LoggerAliases, PhyphoxMagnetometerExport) {
  const ParsedLog log = parse_ok(fixture("phyphox.csv"));
  EXPECT_EQ(log.unit, "uT");
  EXPECT_NEAR(log.samples[Channel::t][3], 0.03, 1e-12);
  EXPECT_NEAR(log.samples[Channel::mx][1], circle_x(1) * 100, 1e-4);
  EXPECT_EQ(log.samples[Channel::mz][0], -38.0);
  EXPECT_NE(extra(log, "Absolute field (\xC2\xB5T)"), nullptr);
  EXPECT_EQ(warning(log, "implausible_field"), nullptr);
}

TEST(LoggerAliases, SensorLoggerSecondsElapsedBeatsNanosecondTimeAndXyzOrderIsKept) {
  const ParsedLog log = parse_ok(fixture("sensor_logger_android.csv"));
  EXPECT_NEAR(log.samples[Channel::t][4], 0.08, 1e-12);
  EXPECT_NEAR(log.samples[Channel::mx][4], circle_x(4) * 100, 1e-3);
  EXPECT_NEAR(log.samples[Channel::my][4], circle_y(4) * 100, 1e-3);
  EXPECT_EQ(log.samples[Channel::mz][4], -38.5);
  ASSERT_NE(extra(log, "time"), nullptr);  // the ns clock, kept as a column
}

TEST(LoggerAliases, SensorLoggerNanosecondClockAloneIsRecognised) {
  const std::string text = "time,x,y,z\n"
                           "1714564800000000000,1,0,5\n1714564800020000000,0,1,5\n1714564800040000000,-1,0,5\n"
                           "1714564800060000000,0,-1,5\n1714564800080000000,1,0,5\n";
  const ParsedLog log = parse_ok(text);
  EXPECT_EQ(log.time_unit, TimeUnit::Nanoseconds);
  EXPECT_NEAR(log.samples[Channel::t][1] - log.samples[Channel::t][0], 0.02, 1e-6);
}

TEST(LoggerAliases, AndroSensorSemicolonsGreekMuAndMilliseconds) {
  const ParsedLog log = parse_ok(fixture("androsensor.csv"));
  EXPECT_EQ(log.unit, "uT");
  EXPECT_EQ(log.time_unit, TimeUnit::Milliseconds);
  EXPECT_NEAR(log.samples[Channel::t][2], 0.1, 1e-12);
  EXPECT_NEAR(log.samples[Channel::mx][2], 5.0, 1e-9);
  // The date column is not numeric: not kept, no refusal.
  EXPECT_EQ(log.extra_columns.size(), 0U);
}

TEST(LoggerAliases, PhysicsToolboxBxByBz) {
  const ParsedLog log = parse_ok(fixture("physics_toolbox.csv"));
  EXPECT_EQ(log.samples.size(), 8U);
  EXPECT_NEAR(log.samples[Channel::mx][0], 35.0, 1e-9);
  EXPECT_NE(extra(log, "Btotal"), nullptr);
}

// ---- mapping in files ---------------------------------------------------------

TEST(MappingInFiles, HeaderlessCsvIsReadByPosition) {
  const ParsedLog log = parse_ok(fixture("headerless.csv"), mapped("t:1,mx:2,my:3,ref:4"));
  ASSERT_EQ(log.samples.size(), 8U);  // the first line is data
  EXPECT_EQ(log.samples[Channel::t][0], 0.0);
  EXPECT_EQ(log.samples[Channel::mx][0], 350.0);
  EXPECT_EQ(log.samples[Channel::heading_ref][7], 315.0);
  EXPECT_EQ(log.source_columns, (std::vector<std::string>{"1", "2", "3", "4"}));
  EXPECT_NE(warning(log, "no_header"), nullptr);
}

TEST(MappingInFiles, HeaderlessCsvWithoutMappingSaysToMapPositions) {
  const ParseError error = parse_error(fixture("headerless.csv"));
  EXPECT_EQ(error.kind, Kind::MissingColumns);
  EXPECT_EQ(error.line, 1U);
  EXPECT_NE(error.message.find("no header"), std::string::npos) << error.message;
  EXPECT_NE(error.message.find("columns=mx:1,my:2"), std::string::npos) << error.message;
}

TEST(MappingInFiles, MissingColumnsNameTheColumnsFoundAndTheFix) {
  const ParseError error = parse_error(fixture("unmapped_names.csv"));
  EXPECT_EQ(error.kind, Kind::MissingColumns);
  EXPECT_NE(error.message.find("found \"time_s\", \"compass_raw_x\", \"compass_raw_y\", \"label\""),
            std::string::npos)
      << error.message;
  EXPECT_NE(error.message.find("map \"compass_raw_x\" as mx and \"compass_raw_y\" as my with "
                               "columns=mx:compass_raw_x,my:compass_raw_y"),
            std::string::npos)
      << error.message;
  const ParsedLog log = parse_ok(fixture("unmapped_names.csv"), mapped("mx:compass_raw_x,my:compass_raw_y"));
  EXPECT_EQ(log.samples[Channel::mx][0], 350.0);
  EXPECT_EQ(log.samples[Channel::t][3], 3.0);
}

TEST(MappingInFiles, AnyNumericColumnCanBecomeTheReference) {
  const ParsedLog plain = parse_ok(fixture("physics_toolbox.csv"));
  EXPECT_FALSE(plain.samples.has(Channel::heading_ref));
  const ParsedLog log = parse_ok(fixture("physics_toolbox.csv"), mapped("ref:Btotal"));
  EXPECT_EQ(log.samples[Channel::heading_ref], extra(plain, "Btotal")->values);
}

TEST(MappingInFiles, PositionBeyondTheColumnsIsRefusedWithTheRange) {
  const ParseError error = parse_error(fixture("headerless.csv"), mapped("mx:2,my:9"));
  EXPECT_EQ(error.kind, Kind::MissingColumns);
  EXPECT_NE(error.message.find("mapped column \"9\""), std::string::npos) << error.message;
}

// ---- compass swing tables ------------------------------------------------------

TEST(SwingTable, ReferenceAndCompassHeadingsWithoutFieldColumns) {
  const ParsedLog log = parse_ok(fixture("swing_table.csv"));
  ASSERT_EQ(log.samples.size(), 8U);
  EXPECT_EQ(log.samples[Channel::heading_ref][2], 90.0);
  // mx, my are the unit vector of the compass heading: atan2(-my, mx) gives it back.
  const double compass = std::atan2(-log.samples[Channel::my][2], log.samples[Channel::mx][2]) * 180.0 / M_PI;
  EXPECT_NEAR(compass, 86.0756, 1e-9);
  EXPECT_TRUE(log.unit.empty());
  EXPECT_NE(warning(log, "swing_table"), nullptr);
  // The compass column named by a mapping, and a table without a reference.
  const ParsedLog mapped_log = parse_ok("bearing,reading\n0,1\n90,88\n180,181\n270,272\n45,44\n",
                                        mapped("ref:bearing,compass:reading"));
  EXPECT_NEAR(mapped_log.samples[Channel::mx][1], std::cos(88.0 * M_PI / 180.0), 1e-12);
  const ParseError error = parse_error("t,compass\n0,1\n1,88\n2,181\n3,272\n4,44\n");
  EXPECT_EQ(error.kind, Kind::MissingColumns);
  EXPECT_NE(error.message.find("also needs the reference heading"), std::string::npos) << error.message;
}

// ---- clocks -----------------------------------------------------------------

TEST(Clocks, SuffixesAndTheExplicitParameter) {
  const std::string rows = "0,1,0\n40,0,1\n80,-1,0\n120,0,-1\n160,1,0\n";
  EXPECT_NEAR(parse_ok("time_ns,mx,my\n" + rows).samples[Channel::t][1], 40e-9, 1e-20);
  EXPECT_NEAR(parse_ok("t [ms],mx,my\n" + rows).samples[Channel::t][1], 0.04, 1e-15);
  EXPECT_NEAR(parse_ok("t (\xCE\xBCs),mx,my\n" + rows).samples[Channel::t][1], 40e-6, 1e-18);
  // "time" with a step of 40 is guessed to be ms; the parameter says seconds.
  ParseOptions seconds;
  seconds.time_unit = TimeUnit::Seconds;
  const ParsedLog explicit_clock = parse_ok("time,mx,my\n" + rows, seconds);
  EXPECT_EQ(explicit_clock.samples[Channel::t][1], 40.0);
  EXPECT_EQ(warning(explicit_clock, "time_unit_guessed"), nullptr);
  const ParsedLog guessed = parse_ok("time,mx,my\n" + rows);
  EXPECT_EQ(guessed.time_unit, TimeUnit::Milliseconds);
  EXPECT_NE(warning(guessed, "time_unit_guessed"), nullptr);
  // The canonical name "t" is seconds whatever its spacing.
  EXPECT_EQ(parse_ok("t,mx,my\n" + rows).samples[Channel::t][1], 40.0);
  // A slow logger in seconds stays seconds.
  EXPECT_EQ(parse_ok("time,mx,my\n0,1,0\n1,0,1\n2,-1,0\n3,0,-1\n4,1,0\n").time_unit, TimeUnit::Seconds);
  const ParseError bad = parse_error("t [fortnights],mx,my\n" + rows);
  EXPECT_EQ(bad.kind, Kind::BadUnit);
  EXPECT_EQ(bad.column, 1U);
}

TEST(Clocks, GuessFromSpacing) {
  EXPECT_EQ(time_unit_from_string("\xC2\xB5s"), TimeUnit::Microseconds);
  EXPECT_EQ(time_unit_from_string("nanoseconds"), TimeUnit::Nanoseconds);
  EXPECT_FALSE(time_unit_from_string("h").has_value());
  // ms at 1 Hz over ten minutes; µs at 1 kHz over a minute.
  std::string ms = "time,mx,my\n";
  std::string us = "time,mx,my\n";
  for (int i = 0; i < 600; ++i) ms += std::to_string(1000 * i) + ",1,2\n";
  for (int i = 0; i < 60000; i += 10) us += std::to_string(5000000 + 1000 * i) + ",1,2\n";
  EXPECT_EQ(parse_ok(ms).time_unit, TimeUnit::Milliseconds);
  EXPECT_EQ(parse_ok(us).time_unit, TimeUnit::Microseconds);
}

TEST(Clocks, Iso8601TimestampsAcrossMidnight) {
  const ParsedLog log = parse_ok(fixture("iso_time.csv"));
  EXPECT_EQ(log.samples[Channel::t], (Values{0, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 1.75}));
  EXPECT_EQ(log.metadata.at("start_time"), "2024-05-01T23:59:59.500Z");
  EXPECT_EQ(log.samples[Channel::heading_ref][2], 90.0);
  EXPECT_NE(warning(log, "time_from_timestamps"), nullptr);
}

TEST(Clocks, SpaceSeparatedTimestampsWithDecimalCommaAndZones) {
  const ParsedLog log = parse_ok(fixture("datetime_space.csv"));
  EXPECT_EQ(log.samples[Channel::t][1], 1.25);
  EXPECT_EQ(log.samples[Channel::t][7], 7.75);
  const std::string zones = "time,mx,my\n2024-05-01T12:00:00+02:00,1,0\n2024-05-01T10:00:01Z,0,1\n"
                            "2024-05-01T11:00:02+0100,-1,0\n2024-05-01 10:00:03,0,-1\n2024-05-01T05:00:04-05:00,1,0\n";
  EXPECT_EQ(parse_ok(zones).samples[Channel::t], (Values{0, 1, 2, 3, 4}));
}

TEST(Clocks, AMalformedTimestampAfterGoodOnesIsRefusedAtItsCell) {
  const ParseError error = parse_error(
      "time,mx,my\n2024-05-01 12:00:00,1,0\n2024-05-01 12:00:01,0,1\n2024-13-01 12:00:02,-1,0\n");
  EXPECT_EQ(error.kind, Kind::NotANumber);
  EXPECT_EQ(error.line, 4U);
  EXPECT_EQ(error.column, 1U);
  EXPECT_NE(error.message.find("not a timestamp"), std::string::npos) << error.message;
  const ParseError backwards =
      parse_error("time,mx,my\n2024-05-01 12:00:05,1,0\n2024-05-01 12:00:04,0,1\n");
  EXPECT_EQ(backwards.kind, Kind::TimeBackwards);
}

// ---- units ------------------------------------------------------------------

TEST(FieldUnits, ClosedSetWithCanonicalSpellings) {
  EXPECT_EQ(normalize_unit("\xC2\xB5T").value(), "uT");
  EXPECT_EQ(normalize_unit("\xCE\xBCT").value(), "uT");
  EXPECT_EQ(normalize_unit("microtesla").value(), "uT");
  EXPECT_EQ(normalize_unit("gauss").value(), "G");
  EXPECT_EQ(normalize_unit("Ga").value(), "G");
  EXPECT_EQ(normalize_unit("mGauss").value(), "mG");
  EXPECT_EQ(normalize_unit("nT").value(), "nT");
  EXPECT_EQ(normalize_unit("T").value(), "T");
  EXPECT_EQ(normalize_unit("mT").value(), "mT");
  EXPECT_EQ(normalize_unit("LSB").value(), "counts");
  EXPECT_EQ(normalize_unit("counts * 0.15 uT").value(), "counts*0.15uT");
  const std::string refused = normalize_unit("furlongs").error();
  EXPECT_NE(refused.find("\"furlongs\" is not one of T, mT, uT"), std::string::npos) << refused;
  EXPECT_FALSE(normalize_unit("counts*-1uT").has_value());
  EXPECT_FALSE(normalize_unit("counts*2counts").has_value());
  EXPECT_EQ(microtesla_per("mG"), 0.1);
  EXPECT_EQ(microtesla_per("G"), 100.0);
  EXPECT_EQ(microtesla_per("counts*0.15uT"), 0.15);
  EXPECT_FALSE(microtesla_per("counts").has_value());
}

TEST(FieldUnits, UnknownUnitInTheFileIsRefusedUnlessTheUploadGivesOne) {
  const ParseError error = parse_error(fixture("unknown_unit.csv"));
  EXPECT_EQ(error.kind, Kind::BadUnit);
  EXPECT_EQ(error.line, 1U);
  EXPECT_EQ(error.column, 2U);
  EXPECT_NE(error.message.find("not one of T, mT, uT"), std::string::npos) << error.message;
  ParseOptions options;
  options.unit = "G";
  const ParsedLog log = parse_ok(fixture("unknown_unit.csv"), options);
  EXPECT_EQ(log.unit, "G");
  ParseOptions bad;
  bad.unit = "furlongs";
  EXPECT_EQ(parse_error(fixture("basic.csv"), bad).kind, Kind::BadUnit);
  EXPECT_EQ(parse_error("# unit: parsec\nt,mx,my\n0,1,0\n1,0,1\n2,-1,0\n3,0,-1\n4,1,0\n").kind, Kind::BadUnit);
}

TEST(FieldUnits, CountsWithAScaleAreConvertedOnUpload) {
  ParseOptions options;
  options.unit = "counts*0.5mG";
  const ParsedLog log = parse_ok(fixture("headerless.csv"), [&] {
    ParseOptions o = mapped("mx:2,my:3");
    o.unit = options.unit;
    return o;
  }());
  EXPECT_EQ(log.unit, "mG");
  EXPECT_EQ(log.samples[Channel::mx][0], 175.0);
  EXPECT_NE(warning(log, "counts_scaled"), nullptr);
}

TEST(FieldUnits, RawCountsLabelledGaussGetAPlausibilityWarning) {
  const std::string text = "t,mx [Gauss],my [Gauss],mz [Gauss]\n0,1082,0,300\n1,0,1082,300\n2,-1082,0,300\n"
                           "3,0,-1082,300\n4,1082,0,300\n";
  const ParsedLog log = parse_ok(text);
  EXPECT_EQ(log.unit, "G");
  ASSERT_NE(warning(log, "implausible_field"), nullptr);
  EXPECT_NE(warning(log, "implausible_field")->message.find("20-70 uT"), std::string::npos);
  // The same values in nT are Earth's field.
  EXPECT_EQ(warning(parse_ok("t,mx [nT],my [nT],mz [nT]\n0,20000,0,40000\n1,0,20000,40000\n2,-20000,0,40000\n"
                             "3,0,-20000,40000\n4,20000,0,40000\n"),
                    "implausible_field"),
            nullptr);
}

// ---- PX4 ULog -----------------------------------------------------------------

// Little-endian writers for the fixtures.
template <typename T>
void put(std::string& out, T value) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));
  out.append(bytes, sizeof(T));
}

void ulog_message(std::string& out, char type, const std::string& body) {
  put<std::uint16_t>(out, static_cast<std::uint16_t>(body.size()));
  out += type;
  out += body;
}

std::string ulog_header() {
  std::string out("ULog\x01\x12\x35", 7);
  out += '\x01';
  put<std::uint64_t>(out, 1000000);
  return out;
}

std::string ulog_flag_bits() {
  std::string body(40, '\0');
  return body;
}

std::string ulog_info(const std::string& key, const std::string& value) {
  std::string body;
  body += static_cast<char>(key.size());
  body += key;
  body += value;
  return body;
}

std::string ulog_subscribe(std::uint8_t multi_id, std::uint16_t msg_id, const std::string& topic) {
  std::string body;
  body += static_cast<char>(multi_id);
  put<std::uint16_t>(body, msg_id);
  body += topic;
  return body;
}

std::string mag_data(std::uint16_t msg_id, std::uint64_t timestamp_us, float x, float y, float z) {
  std::string body;
  put<std::uint16_t>(body, msg_id);
  put<std::uint64_t>(body, timestamp_us);
  put<std::uint32_t>(body, 0x61000 + msg_id);
  put<float>(body, x);
  put<float>(body, y);
  put<float>(body, z);
  // trailing _padding0 left out, as PX4 writes it
  return body;
}

std::string attitude_data(std::uint16_t msg_id, std::uint64_t timestamp_us, double yaw_deg) {
  std::string body;
  put<std::uint16_t>(body, msg_id);
  put<std::uint64_t>(body, timestamp_us);
  const double half = yaw_deg * M_PI / 360.0;
  for (float q : {static_cast<float>(std::cos(half)), 0.0F, 0.0F, static_cast<float>(std::sin(half))}) {
    put<float>(body, q);
  }
  return body;
}

struct ULogFixture {
  std::string bytes;
  std::vector<std::size_t> data_offsets;  // where each mag data message starts
};

// Two sensor_mag instances (0: the circle in Gauss, 1: ten times it), an
// attitude whose yaw runs 0, 45, ... degrees, log text, sync and a dropout.
ULogFixture ulog_fixture(int samples = 8) {
  ULogFixture out;
  std::string& b = out.bytes;
  b = ulog_header();
  ulog_message(b, 'B', ulog_flag_bits());
  ulog_message(b, 'F', "sensor_mag:uint64_t timestamp;uint32_t device_id;float x;float y;float z;uint8_t[4] _padding0;");
  ulog_message(b, 'F', "vehicle_attitude:uint64_t timestamp;float[4] q;");
  ulog_message(b, 'I', ulog_info("char[6] ver_hw", "FMUV5X"));
  ulog_message(b, 'P', ulog_info("float CAL_MAG0_XOFF", std::string("\0\0\0\0", 4)));
  ulog_message(b, 'A', ulog_subscribe(0, 0, "sensor_mag"));
  ulog_message(b, 'A', ulog_subscribe(1, 1, "sensor_mag"));
  ulog_message(b, 'A', ulog_subscribe(0, 2, "vehicle_attitude"));
  for (int i = 0; i < samples; ++i) {
    const std::uint64_t t = 2000000 + 10000ULL * i;
    ulog_message(b, 'D', attitude_data(2, t, 45.0 * i));
    out.data_offsets.push_back(b.size());
    ulog_message(b, 'D', mag_data(0, t, static_cast<float>(circle_x(i)), static_cast<float>(circle_y(i)), 0.4F));
    ulog_message(b, 'D', mag_data(1, t + 5, static_cast<float>(circle_x(i) * 10), static_cast<float>(circle_y(i) * 10), 4.0F));
    if (i == 3) {
      std::string text;
      text += '6';
      put<std::uint64_t>(text, t);
      text += "calibration started";
      ulog_message(b, 'L', text);
      ulog_message(b, 'S', std::string("\x2F\x73\x13\x20\x25\x0C\xBB\x12", 8));
      std::string dropout;
      put<std::uint16_t>(dropout, 30);
      ulog_message(b, 'O', dropout);
    }
  }
  return out;
}

TEST(ULog, ReadsTheFirstInstanceWithAttitudeAndSaysWhichItTook) {
  const ULogFixture f = ulog_fixture();
  const ParsedLog log = parse_ok(f.bytes);
  EXPECT_EQ(log.format, LogFormat::ULog);
  EXPECT_EQ(log.unit, "G");
  ASSERT_EQ(log.samples.size(), 8U);
  EXPECT_EQ(log.instance, 0U);
  EXPECT_DOUBLE_EQ(log.samples[Channel::t][3], 2.03);
  EXPECT_EQ(log.samples[Channel::mx][3], static_cast<float>(circle_x(3)));
  EXPECT_EQ(log.samples[Channel::my][3], static_cast<float>(circle_y(3)));
  EXPECT_EQ(log.samples[Channel::mz][3], 0.4F);
  EXPECT_NEAR(log.samples[Channel::pitch][3], 0.0, 1e-9);
  ASSERT_NE(extra(log, "yaw"), nullptr);
  EXPECT_NEAR(extra(log, "yaw")->values[3], 135.0, 1e-4);
  EXPECT_FALSE(log.samples.has(Channel::heading_ref));
  ASSERT_NE(warning(log, "ulog_source"), nullptr);
  EXPECT_NE(warning(log, "ulog_source")->message.find("instances 0, 1"), std::string::npos)
      << warning(log, "ulog_source")->message;
  EXPECT_NE(warning(log, "ulog_dropouts"), nullptr);
  EXPECT_EQ(log.metadata.at("ver_hw"), "FMUV5X");
}

TEST(ULog, ChosenInstanceAndYawAsReference) {
  const ULogFixture f = ulog_fixture();
  ParseOptions options = mapped("ref:yaw");
  options.instance = 1;
  const ParsedLog log = parse_ok(f.bytes, options);
  EXPECT_EQ(log.instance, 1U);
  EXPECT_EQ(log.samples[Channel::mx][2], static_cast<float>(circle_x(2) * 10));
  EXPECT_DOUBLE_EQ(log.samples[Channel::t][0], 2.000005);
  ASSERT_TRUE(log.samples.has(Channel::heading_ref));
  EXPECT_NEAR(log.samples[Channel::heading_ref][2], 90.0225, 1e-3);  // yaw 5 us after the attitude sample
  options.instance = 4;
  const ParseError error = parse_error(f.bytes, options);
  EXPECT_EQ(error.kind, Kind::MissingColumns);
  EXPECT_NE(error.message.find("instance(s) 0, 1"), std::string::npos) << error.message;
}

TEST(ULog, TruncatedFileIsRefusedAtTheCutMessage) {
  const ULogFixture f = ulog_fixture();
  const std::size_t cut_message = f.data_offsets[5];
  const ParseError error = parse_error(std::string_view(f.bytes).substr(0, cut_message + 10));
  EXPECT_EQ(error.kind, Kind::BadULog);
  ASSERT_TRUE(error.byte_offset.has_value());
  EXPECT_EQ(*error.byte_offset, cut_message);
  EXPECT_NE(error.message.find("truncated"), std::string::npos) << error.message;
  EXPECT_EQ(parse_error(std::string_view(f.bytes).substr(0, 10)).kind, Kind::BadULog);
  EXPECT_EQ(*parse_error(std::string_view(f.bytes).substr(0, cut_message + 1)).byte_offset, cut_message);
}

TEST(ULog, CorruptMessagesAreRefusedWithTheirOffset) {
  ULogFixture f = ulog_fixture();
  // A data message for a msg_id nobody subscribed.
  std::string unknown = f.bytes;
  unknown[f.data_offsets[2] + 3] = 9;
  ParseError error = parse_error(unknown);
  EXPECT_EQ(error.kind, Kind::BadULog);
  EXPECT_EQ(*error.byte_offset, f.data_offsets[2]);
  // A data message shorter than its format.
  std::string header = ulog_header();
  ulog_message(header, 'F', "sensor_mag:uint64_t timestamp;float x;float y;");
  ulog_message(header, 'A', ulog_subscribe(0, 0, "sensor_mag"));
  const std::size_t at = header.size();
  ulog_message(header, 'D', std::string("\0\0\1\2\3", 5));
  error = parse_error(header);
  EXPECT_EQ(*error.byte_offset, at);
  EXPECT_NE(error.message.find("needs 16"), std::string::npos) << error.message;
  // A format defined twice (subscriptions keep its layout).
  std::string twice = ulog_header();
  ulog_message(twice, 'F', "sensor_mag:uint64_t timestamp;float x;float y;");
  const std::size_t second = twice.size();
  ulog_message(twice, 'F', "sensor_mag:uint64_t timestamp;float x;float y;float z;float w;");
  error = parse_error(twice);
  EXPECT_EQ(*error.byte_offset, second);
  EXPECT_NE(error.message.find("defined twice"), std::string::npos) << error.message;
  // A format that refers to itself.
  std::string loop = ulog_header();
  ulog_message(loop, 'F', "sensor_mag:sensor_mag inner;");
  ulog_message(loop, 'A', ulog_subscribe(0, 0, "sensor_mag"));
  EXPECT_EQ(parse_error(loop).kind, Kind::BadULog);
  // A sensor_mag without z is no magnetometer (a fuzzing finding: the missing
  // axis was read through a null column).
  std::string no_z = ulog_header();
  ulog_message(no_z, 'F', "sensor_mag:uint64_t timestamp;float x;float y;");
  ulog_message(no_z, 'A', ulog_subscribe(0, 0, "sensor_mag"));
  for (int i = 0; i < 6; ++i) {
    std::string body;
    put<std::uint16_t>(body, 0);
    put<std::uint64_t>(body, 1000U * static_cast<std::uint64_t>(i + 1));
    put<float>(body, 1.0F);
    put<float>(body, 2.0F);
    ulog_message(no_z, 'D', body);
  }
  EXPECT_EQ(parse_error(no_z).kind, Kind::MissingColumns);
  // A ULog with definitions only holds no magnetometer.
  std::string empty = ulog_header();
  ulog_message(empty, 'F', "vehicle_attitude:uint64_t timestamp;float[4] q;");
  EXPECT_EQ(parse_error(empty).kind, Kind::MissingColumns);
}

TEST(ULog, IsRecognisedByMagicNotRefusedAsBinary) {
  const ULogFixture f = ulog_fixture();
  ParseOptions csv;
  csv.format = LogFormat::Delimited;  // a forced text format still refuses the NUL bytes
  EXPECT_EQ(parse_error(f.bytes, csv).kind, Kind::UnknownFormat);
  EXPECT_EQ(from_string("ulg"), LogFormat::ULog);
  EXPECT_EQ(to_string(LogFormat::ULog), "ulog");
}

TEST(ULog, RealPx4SampleMatchesItsSourceDescription) {
  const std::string bytes = read_bytes(std::string(SWINGLAB_REAL_LOGS_DIR) + "/px4-pyulog-sample/sample.ulg");
  const ParsedLog log = parse_ok(bytes);
  EXPECT_EQ(log.format, LogFormat::ULog);
  EXPECT_EQ(log.unit, "G");
  EXPECT_EQ(log.metadata.at("ver_hw"), "AUAV_X21");
  ASSERT_NE(warning(log, "ulog_source"), nullptr);
  EXPECT_NE(warning(log, "ulog_source")->message.find("sensor_combined"), std::string::npos);
  // SOURCE.md: sensor_combined magnetometer_ga at timestamp + relative, 68.9 s
  // of logging; its mag.csv keeps the rows where the value changed (5997).
  const ParsedLog reference = parse_ok(read_bytes(std::string(SWINGLAB_REAL_LOGS_DIR) + "/px4-pyulog-sample/mag.csv"));
  std::vector<std::size_t> changed;
  for (std::size_t i = 0; i < log.samples.size(); ++i) {
    if (i == 0 || log.samples[Channel::mx][i] != log.samples[Channel::mx][i - 1] ||
        log.samples[Channel::my][i] != log.samples[Channel::my][i - 1] ||
        log.samples[Channel::mz][i] != log.samples[Channel::mz][i - 1]) {
      changed.push_back(i);
    }
  }
  ASSERT_EQ(changed.size(), 5997U);
  ASSERT_EQ(reference.samples.size(), 5997U);
  for (std::size_t k = 0; k < changed.size(); ++k) {
    const std::size_t i = changed[k];
    ASSERT_NEAR(log.samples[Channel::t][i], reference.samples[Channel::t][k], 1e-6) << k;
    ASSERT_NEAR(log.samples[Channel::mx][i], reference.samples[Channel::mx][k], 1e-5) << k;
    ASSERT_NEAR(log.samples[Channel::mz][i], reference.samples[Channel::mz][k], 1e-5) << k;
    ASSERT_NEAR(log.samples[Channel::pitch][i], reference.samples[Channel::pitch][k], 2e-3) << k;
    ASSERT_NEAR(log.samples[Channel::roll][i], reference.samples[Channel::roll][k], 2e-3) << k;
    ASSERT_NEAR(log.samples[Channel::ax][i], reference.samples[Channel::ax][k], 1e-4) << k;
  }
  // Yaw spans only about 28 degrees (-48 .. -20).
  const std::vector<double>& yaw = extra(log, "yaw")->values;
  double low = 360.0;
  double high = 0.0;
  for (double value : yaw) {
    low = std::min(low, value);
    high = std::max(high, value);
  }
  EXPECT_NEAR(low, 360.0 - 48.0, 1.5);
  EXPECT_NEAR(high, 360.0 - 20.0, 1.5);
}

// ---- ArduPilot DataFlash ------------------------------------------------------

void df_fmt(std::string& out, std::uint8_t type, std::uint8_t length, std::string_view name,
            std::string_view format, std::string_view columns) {
  out += "\xA3\x95\x80";
  out += static_cast<char>(type);
  out += static_cast<char>(length);
  std::string n(name);
  n.resize(4, '\0');
  std::string f(format);
  f.resize(16, '\0');
  std::string c(columns);
  c.resize(64, '\0');
  out += n + f + c;
}

struct DataFlashFixture {
  std::string bytes;
  std::vector<std::size_t> mag_offsets;
};

// MAG (QBhhhhhhhhhBI, 35 bytes) with two compasses, ATT (QccccCCCC, 27 bytes,
// angles in centidegrees) and IMU (QBffffff, 36 bytes).
DataFlashFixture dataflash_fixture() {
  DataFlashFixture out;
  std::string& b = out.bytes;
  df_fmt(b, 128, 89, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns");
  df_fmt(b, 130, 35, "MAG", "QBhhhhhhhhhBI", "TimeUS,I,MagX,MagY,MagZ,OfsX,OfsY,OfsZ,MOX,MOY,MOZ,Health,S");
  df_fmt(b, 131, 27, "ATT", "QccccCCCC", "TimeUS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw,ErrRP,ErrYaw");
  df_fmt(b, 132, 36, "IMU", "QBffffff", "TimeUS,I,GyrX,GyrY,GyrZ,AccX,AccY,AccZ");
  for (int i = 0; i < 8; ++i) {
    const std::uint64_t t = 60000000 + 100000ULL * i;
    b += "\xA3\x95\x83";
    put<std::uint64_t>(b, t);
    for (int v : {0, 150, 0, -200 + 10 * i}) put<std::int16_t>(b, static_cast<std::int16_t>(v));
    for (int v : {0, 4500 * i, 0, 0}) put<std::uint16_t>(b, static_cast<std::uint16_t>(v));
    b += "\xA3\x95\x84";
    put<std::uint64_t>(b, t);
    b += '\0';
    for (float v : {0.01F, 0.02F, 0.5F, 0.1F, -0.2F, -9.81F}) put<float>(b, v);
    for (int compass : {0, 1}) {
      if (compass == 0) out.mag_offsets.push_back(b.size());
      b += "\xA3\x95\x82";
      put<std::uint64_t>(b, t + static_cast<std::uint64_t>(compass));
      b += static_cast<char>(compass);
      const double scale = compass == 0 ? 1000.0 : 2000.0;
      put<std::int16_t>(b, static_cast<std::int16_t>(std::lround(circle_x(i) * scale)));
      put<std::int16_t>(b, static_cast<std::int16_t>(std::lround(circle_y(i) * scale)));
      put<std::int16_t>(b, 430);
      for (int v : {12, -7, 30, 0, 0, 0}) put<std::int16_t>(b, static_cast<std::int16_t>(v));
      b += '\1';
      put<std::uint32_t>(b, static_cast<std::uint32_t>(t / 1000));
    }
  }
  return out;
}

TEST(DataFlash, BinaryLogDecodesMagAttAndImuAsTheFormatSays) {
  const DataFlashFixture f = dataflash_fixture();
  const ParsedLog log = parse_ok(f.bytes);
  EXPECT_EQ(log.format, LogFormat::DataFlash);
  EXPECT_EQ(log.unit, "mG");
  ASSERT_EQ(log.samples.size(), 8U);
  EXPECT_EQ(log.instance, 0U);
  EXPECT_DOUBLE_EQ(log.samples[Channel::t][2], 60.2);
  EXPECT_EQ(log.samples[Channel::mx][2], std::lround(circle_x(2) * 1000));
  EXPECT_EQ(log.samples[Channel::my][2], std::lround(circle_y(2) * 1000));
  EXPECT_EQ(log.samples[Channel::mz][2], 430);
  // ATT Roll 150 cdeg = 1.5 deg; Pitch (-200 + 10 i) cdeg; Yaw 45 i deg.
  EXPECT_DOUBLE_EQ(log.samples[Channel::roll][2], 1.5);
  EXPECT_DOUBLE_EQ(log.samples[Channel::pitch][2], -1.8);
  EXPECT_DOUBLE_EQ(extra(log, "yaw")->values[2], 90.0);
  EXPECT_FLOAT_EQ(static_cast<float>(log.samples[Channel::az][5]), -9.81F);
  // IMU GyrZ is rad/s: gz in deg/s.
  EXPECT_FLOAT_EQ(static_cast<float>(log.samples[Channel::gz][5]), static_cast<float>(0.5 * 180.0 / std::numbers::pi));
  EXPECT_EQ(extra(log, "MAG.OfsY")->values[0], -7);
  EXPECT_NE(warning(log, "dataflash_source")->message.find("instances 0, 1"), std::string::npos);
  ParseOptions second;
  second.instance = 1;
  const ParsedLog other = parse_ok(f.bytes, second);
  EXPECT_EQ(other.samples[Channel::mx][2], std::lround(circle_x(2) * 2000));
  EXPECT_DOUBLE_EQ(other.samples[Channel::t][2], 60.200001);
}

TEST(DataFlash, TruncatedAndCorruptMessagesAreRefusedWithTheByteOffset) {
  const DataFlashFixture f = dataflash_fixture();
  const std::size_t last = f.mag_offsets[6];
  ParseError error = parse_error(std::string_view(f.bytes).substr(0, last + 20));
  EXPECT_EQ(error.kind, Kind::BadDataFlash);
  EXPECT_EQ(*error.byte_offset, last);
  EXPECT_NE(error.message.find("truncated"), std::string::npos) << error.message;
  std::string corrupt = f.bytes;
  corrupt[f.mag_offsets[3] + 1] = 'x';
  error = parse_error(corrupt);
  EXPECT_EQ(*error.byte_offset, f.mag_offsets[3]);
  EXPECT_NE(error.message.find("A3 78"), std::string::npos) << error.message;
  std::string undefined = f.bytes;
  undefined[f.mag_offsets[1] + 2] = '\x99';
  error = parse_error(undefined);
  EXPECT_EQ(*error.byte_offset, f.mag_offsets[1]);
  EXPECT_NE(error.message.find("no FMT"), std::string::npos) << error.message;
  // A FMT whose length disagrees with its format characters.
  std::string bad_fmt;
  df_fmt(bad_fmt, 128, 89, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns");
  const std::size_t at = bad_fmt.size();
  df_fmt(bad_fmt, 130, 40, "MAG", "QBhhhhhhhhhBI", "TimeUS,I,MagX,MagY,MagZ,OfsX,OfsY,OfsZ,MOX,MOY,MOZ,Health,S");
  error = parse_error(bad_fmt);
  EXPECT_EQ(*error.byte_offset, at);
  EXPECT_NE(error.message.find("makes 35"), std::string::npos) << error.message;
  // Two FMTs of one name with other columns (a fuzzing finding: the second's
  // fields were written past the first's columns).
  std::string renamed;
  df_fmt(renamed, 128, 89, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns");
  df_fmt(renamed, 130, 19, "ATT", "QQ", "TimeUS,Other");
  df_fmt(renamed, 131, 27, "ATT", "QccccCCCC", "TimeUS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw,ErrRP,ErrYaw");
  renamed += "\xA3\x95\x82";
  put<std::uint64_t>(renamed, 1);
  put<std::uint64_t>(renamed, 2);
  const std::size_t clash = renamed.size();
  renamed += "\xA3\x95\x83";
  renamed += std::string(24, '\0');
  error = parse_error(renamed);
  EXPECT_EQ(error.kind, Kind::BadDataFlash);
  EXPECT_EQ(*error.byte_offset, clash);
  EXPECT_NE(error.message.find("different columns"), std::string::npos) << error.message;
}

TEST(DataFlash, TextLogForm) {
  const ParsedLog log = parse_ok(fixture("ardupilot.log"));
  EXPECT_EQ(log.format, LogFormat::DataFlash);
  ASSERT_EQ(log.samples.size(), 6U);  // the I=1 row belongs to the second compass
  EXPECT_EQ(log.samples[Channel::mx], (Values{350, 262, 50, -162, -250, -162}));
  EXPECT_DOUBLE_EQ(log.samples[Channel::t][1], 60.1);
  EXPECT_NEAR(log.samples[Channel::roll][0], 1.75, 1e-9);  // between 1.5 (59.95 s) and 2.5 (60.15 s)
  EXPECT_NEAR(extra(log, "yaw")->values[0], 5.0, 1e-9);     // 10 -> 350 the short way
  const std::string text = fixture("ardupilot.log");
  std::string bad = text;
  bad.replace(bad.find("262, 192"), 8, "262, 1x2");
  const ParseError error = parse_error(bad);
  EXPECT_EQ(error.kind, Kind::BadDataFlash);
  EXPECT_EQ(error.line, 9U);
  EXPECT_EQ(error.column, 5U);
  std::string short_row = text;
  const std::string full_row = "MAG, 60300000, 0, -162, 192, 430, 12, -7, 30, 0, 0, 0, 1, 60300000";
  short_row.replace(short_row.find(full_row), full_row.size(), "MAG, 60300000, 0, -162");
  EXPECT_EQ(parse_error(short_row).line, 12U);
}

TEST(DataFlash, TextFmtLengthOutsideAByteIsRefused) {
  // A fuzzing finding: a 1e80 length was converted to an integer (undefined).
  const std::string fmt = "FMT, 128, 89, FMT, BBnNZ, Type,Length,Name,Format,Columns\n";
  for (const char* length : {"2.3e80", "-1", "256", "nan"}) {
    const ParseError error = parse_error(fmt + "FMT, 130, " + length + ", MAG, Qhhh, TimeUS,MagX,MagY,MagZ\n");
    EXPECT_EQ(error.kind, Kind::BadDataFlash) << length;
    EXPECT_EQ(error.line, 2U) << length;
    EXPECT_EQ(error.column, 3U) << length;
    EXPECT_NE(error.message.find("0 to 255"), std::string::npos) << error.message;
  }
}

}  // namespace
}  // namespace swinglab::ingest
