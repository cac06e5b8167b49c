// Tests of parse_log and write_csv on hand-written fixtures (every format and
// every error kind, with exact messages) and on the real sensor recordings.
#include "ingest/parse.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <limits>
#include <numbers>
#include <random>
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

std::string real_log(const std::string& relative) {
  return read_bytes(std::string(SWINGLAB_REAL_LOGS_DIR) + "/" + relative);
}

ParsedLog parse_ok(std::string_view bytes, const ParseOptions& options = {}) {
  auto parsed = parse_log(bytes, options);
  EXPECT_TRUE(parsed.has_value()) << (parsed ? "" : parsed.error().message);
  return parsed ? std::move(*parsed) : ParsedLog{};
}

ParseError parse_error(std::string_view bytes, const ParseOptions& options = {}) {
  auto parsed = parse_log(bytes, options);
  EXPECT_FALSE(parsed.has_value()) << "parsed " << (parsed ? parsed->samples.size() : 0U)
                                   << " samples";
  return parsed ? ParseError{} : parsed.error();
}

ParseOptions forced(LogFormat format) {
  ParseOptions options;
  options.format = format;
  return options;
}

bool has_warning(const ParsedLog& log, std::string_view code, std::string_view text = {}) {
  for (const ParseWarning& warning : log.warnings) {
    if (warning.code == code && warning.message.find(text) != std::string::npos) return true;
  }
  return false;
}

// ---- delimited text ------------------------------------------------------

TEST(DelimitedParse, ReadsCommentedCsvWithReferenceAndRepeatedTime) {
  const ParsedLog log = parse_ok(fixture("basic.csv"));
  EXPECT_EQ(log.format, LogFormat::Delimited);
  EXPECT_EQ(log.samples.size(), 6U);
  EXPECT_EQ(log.samples[Channel::t], (Values{0, 0.5, 1, 1, 1.5, 2}));
  EXPECT_EQ(log.samples[Channel::mx], (Values{100.5, 90, -50.125, -60, 20, 99}));
  EXPECT_EQ(log.samples[Channel::my], (Values{-20.25, 10, 30, -10, -40.5, -19}));
  EXPECT_EQ(log.samples[Channel::mz], (Values{400, 401, 399.5, 400, 398, 400}));
  EXPECT_EQ(log.samples[Channel::heading_ref], (Values{0, 45, 90, 135, 180, 225}));
  EXPECT_FALSE(log.samples.has(Channel::pitch));
  EXPECT_EQ(log.unit, "mG");  // from the "# unit: mG" comment
  EXPECT_EQ(log.skipped_lines, 3U);
  EXPECT_EQ(log.source_columns,
            (std::vector<std::string>{"t", "mx", "my", "mz", "heading_ref"}));
}

TEST(DelimitedParse, ReadsSemicolonsWithDecimalCommas) {
  const ParsedLog log = parse_ok(fixture("semicolon_decimal_comma.csv"));
  EXPECT_EQ(log.samples[Channel::t], (Values{0.0, 0.1, 0.2, 0.3, 0.4}));
  EXPECT_EQ(log.samples[Channel::mx], (Values{1.5, 2.5, 3.5, 4.5, 5.5}));
  EXPECT_EQ(log.samples[Channel::my], (Values{-2.25, -3.25, -4.25, -5.25, -6.25}));
}

TEST(DelimitedParse, ReadsTabsWithUnitHintsAndMilliseconds) {
  const ParsedLog log = parse_ok(fixture("tabs.tsv"));
  EXPECT_EQ(log.samples[Channel::t], (Values{0, 0.25, 0.5, 0.75, 1.0}));
  EXPECT_EQ(log.samples[Channel::mz], (Values{3, 6, 9, 12, 15}));
  EXPECT_EQ(log.unit, "uT");
}

TEST(DelimitedParse, ReadsWhitespaceColumnsWithUnitTokens) {
  const ParsedLog log = parse_ok(fixture("whitespace.txt"));
  EXPECT_EQ(log.source_columns,
            (std::vector<std::string>{"seconds", "magx (mG)", "magy (mG)", "roll", "pitch"}));
  EXPECT_EQ(log.unit, "mG");
  EXPECT_EQ(log.samples[Channel::t], (Values{0.0, 0.1, 0.2, 0.3, 0.4}));
  EXPECT_EQ(log.samples[Channel::my], (Values{20, 21, 22, 23, 24}));
  EXPECT_EQ(log.samples[Channel::roll], (Values{0.5, 0.6, 0.7, 0.8, 0.9}));
  EXPECT_EQ(log.samples[Channel::pitch], (Values{-0.5, -0.4, -0.3, -0.2, -0.1}));
  EXPECT_EQ(log.skipped_lines, 2U);  // the comment and the blank line
}

TEST(DelimitedParse, ReadsCrlfWithBomAndQuotedHeader) {
  const std::string bytes = fixture("crlf_bom.csv");
  ASSERT_TRUE(bytes.starts_with("\xEF\xBB\xBF"));
  ASSERT_NE(bytes.find("\r\n"), std::string::npos);
  const ParsedLog log = parse_ok(bytes);
  EXPECT_EQ(log.source_columns, (std::vector<std::string>{"Time (s)", "Mag X", "Mag Y"}));
  EXPECT_EQ(log.samples[Channel::t], (Values{0, 1, 2, 3, 4}));
  EXPECT_EQ(log.samples[Channel::mx], (Values{1, 2, 3, 4, 5}));
  EXPECT_EQ(log.samples[Channel::my], (Values{-1, -2, -3, -4, -5}));
}

TEST(DelimitedParse, MapsAliasesCaseInsensitively) {
  const ParsedLog log = parse_ok(fixture("aliases.csv"));
  EXPECT_EQ(log.samples[Channel::t], (Values{1.0, 1.5, 2.0, 2.5, 3.0}));  // Timestamp_ms
  EXPECT_EQ(log.samples[Channel::mz], (Values{3, 3, 3, 3, 3}));          // Mag-Z
  EXPECT_EQ(log.samples[Channel::heading_ref], (Values{0, 90, 180, 270, 360}));
  EXPECT_EQ(log.samples[Channel::pitch], (Values{0.1, 0.1, 0.1, 0.1, 0.1}));
  EXPECT_EQ(log.samples[Channel::roll], (Values{0.2, 0.2, 0.2, 0.2, 0.2}));
  EXPECT_EQ(log.samples[Channel::az], (Values{1, 1, 1, 1, 1}));
  EXPECT_TRUE(log.samples.has(Channel::ax));
  EXPECT_TRUE(log.samples.has(Channel::ay));
  EXPECT_TRUE(has_warning(log, "unused_columns", "\"temperature\""));
}

// Gyro columns are body rates in deg/s under any of the usual names.
TEST(DelimitedParse, MapsGyroAliasesInDegreesPerSecond) {
  for (const char* name : {"gyro_deg.csv", "gyro_xio.csv"}) {
    SCOPED_TRACE(name);
    const ParsedLog log = parse_ok(fixture(name));
    EXPECT_EQ(log.samples[Channel::gx], (Values(5, 0.5)));
    EXPECT_EQ(log.samples[Channel::gy], (Values(5, -1.5)));
    EXPECT_EQ(log.samples[Channel::gz], (Values(5, 10.0)));
  }
}

// A name or unit saying rad/s is converted to deg/s.
TEST(DelimitedParse, ConvertsGyroInRadiansPerSecond) {
  const ParsedLog log = parse_ok(fixture("gyro_rad.csv"));
  constexpr double kDegreesPerRadian = 180.0 / std::numbers::pi;
  for (std::size_t i = 0; i < log.samples.size(); ++i) {
    EXPECT_NEAR(log.samples[Channel::gx][i], 0.5 * kDegreesPerRadian, 1e-12);
    EXPECT_NEAR(log.samples[Channel::gy][i], -1.5 * kDegreesPerRadian, 1e-12);
    EXPECT_NEAR(log.samples[Channel::gz][i], 180.0, 1e-9);
  }
  EXPECT_FALSE(has_warning(log, "unknown_unit", ""));
}

// q0..q3 are scalar first; quat_w and quaternion_x name their component.
TEST(DelimitedParse, MapsQuaternionAliasesScalarFirst) {
  for (const char* name : {"quaternion.csv", "quaternion_named.csv"}) {
    SCOPED_TRACE(name);
    const ParsedLog log = parse_ok(fixture(name));
    EXPECT_EQ(log.samples[Channel::qw], (Values{1, 0.5, 1, 0.5, 1}));
    EXPECT_EQ(log.samples[Channel::qx], (Values{0, 0.5, 0, 0.5, 0}));
    EXPECT_EQ(log.samples[Channel::qy], (Values{0, 0.5, 0, 0.5, 0}));
    EXPECT_EQ(log.samples[Channel::qz], (Values{0, 0.5, 0, 0.5, 0}));
  }
}

TEST(DelimitedParse, ExplicitMappingOverridesAliases) {
  ParseOptions options;
  options.column_mapping = {{"mx", "A"}, {"my", "b"}, {"heading_ref", "yaw"}};
  const ParsedLog log = parse_ok(fixture("mapping.csv"), options);
  EXPECT_EQ(log.samples[Channel::mx], (Values{1, 4, 7, 10, 13}));
  EXPECT_EQ(log.samples[Channel::my], (Values{2, 5, 8, 11, 14}));
  // "heading" is an alias of heading_ref, but the mapping chose "yaw".
  EXPECT_EQ(log.samples[Channel::heading_ref], (Values{11, 21, 31, 41, 51}));
  EXPECT_FALSE(log.samples.has(Channel::t));
  EXPECT_TRUE(has_warning(log, "unused_columns", "\"c\", \"heading\""));
}

TEST(DelimitedParse, PreambleSampleRateGivesTime) {
  const ParsedLog log = parse_ok(fixture("preamble.csv"));
  EXPECT_EQ(log.metadata.at("fs"), "10.00");
  EXPECT_EQ(log.metadata.at("initialization_time"), "60");
  EXPECT_EQ(log.samples[Channel::t], (Values{0.0, 0.1, 0.2, 0.3, 0.4}));
  EXPECT_EQ(log.samples[Channel::mx], (Values{6242, 6267, 6250, 6240, 6230}));
  EXPECT_TRUE(has_warning(log, "time_from_sample_rate"));
}

// ---- errors, each from a fixture built for it -----------------------------

TEST(ParseErrors, NotANumberNamesLineAndColumn) {
  const ParseError error = parse_error(fixture("not_a_number.csv"));
  EXPECT_EQ(error.kind, Kind::NotANumber);
  EXPECT_EQ(error.message, "line 4, column \"my\": \"1.2.3\" is not a number");
  EXPECT_EQ(error.line, 4U);
  EXPECT_EQ(error.column, 3U);
  EXPECT_EQ(error.column_name, "my");
}

TEST(ParseErrors, NonFiniteValueRefused) {
  const ParseError error = parse_error(fixture("non_finite.csv"));
  EXPECT_EQ(error.kind, Kind::NonFinite);
  EXPECT_EQ(error.message, "line 3, column \"mx\": \"nan\" is not a finite number");
  EXPECT_EQ(error.line, 3U);
  EXPECT_EQ(error.column, 2U);
}

TEST(ParseErrors, RaggedRowRefused) {
  const ParseError error = parse_error(fixture("ragged.csv"));
  EXPECT_EQ(error.kind, Kind::RaggedRow);
  EXPECT_EQ(error.message, "line 4: 2 fields where the header has 3");
  EXPECT_EQ(error.line, 4U);
}

TEST(ParseErrors, TimeBackwardsGivesBothValues) {
  const ParseError error = parse_error(fixture("time_backwards.csv"));
  EXPECT_EQ(error.kind, Kind::TimeBackwards);
  EXPECT_EQ(error.message,
            "line 5, column \"t\": time goes backwards from \"2.5\" (line 4) to \"2.25\"");
  EXPECT_EQ(error.line, 5U);
  EXPECT_EQ(error.column, 1U);
}

TEST(ParseErrors, TooFewSamples) {
  const ParseError error = parse_error(fixture("too_few.csv"));
  EXPECT_EQ(error.kind, Kind::TooFewSamples);
  EXPECT_EQ(error.message, "3 samples; at least 5 are needed");
  ParseOptions lenient;
  lenient.min_samples = 3;
  EXPECT_EQ(parse_ok(fixture("too_few.csv"), lenient).samples.size(), 3U);
}

TEST(ParseErrors, MissingColumnsListsWhatWasFound) {
  const ParseError error = parse_error(fixture("missing_columns.csv"));
  EXPECT_EQ(error.kind, Kind::MissingColumns);
  EXPECT_EQ(error.message,
            "line 1: missing required column(s) \"my\"; found \"time\", \"mx\", \"heading\"; name the "
            "magnetometer columns with a mapping such as columns=mx:NAME,my:NAME (or by position, "
            "columns=mx:1,my:2)");
  EXPECT_EQ(error.line, 1U);
}

TEST(ParseErrors, MissingMappedColumn) {
  ParseOptions options;
  options.column_mapping = {{"mx", "a"}, {"my", "nope"}};
  const ParseError error = parse_error(fixture("mapping.csv"), options);
  EXPECT_EQ(error.kind, Kind::MissingColumns);
  EXPECT_EQ(error.message,
            "line 1: mapped column \"nope\" for channel \"my\" not found; found \"a\", \"b\", "
            "\"c\", \"heading\", \"yaw\" (or a position from 1 to 5)");
}

TEST(ParseErrors, DuplicateAliasRefused) {
  const ParseError error = parse_error(fixture("duplicate_column.csv"));
  EXPECT_EQ(error.kind, Kind::DuplicateColumn);
  EXPECT_EQ(error.message,
            "line 1: columns \"x\" and \"mag_x\" both mean \"mx\"; choose one with a column "
            "mapping, e.g. columns=mx:mag_x");
  EXPECT_EQ(error.column, 3U);
}

TEST(ParseErrors, UnknownChannelInMapping) {
  ParseOptions options;
  options.column_mapping = {{"magx", "a"}};
  const ParseError error = parse_error(fixture("mapping.csv"), options);
  EXPECT_EQ(error.kind, Kind::BadMapping);
  EXPECT_EQ(error.message,
            "column mapping names unknown channel \"magx\"; channels are t, mx, my, mz, "
            "heading_ref, pitch, roll, ax, ay, az, gx, gy, gz, qw, qx, qy, qz");
}

TEST(ParseErrors, EmptyFiles) {
  EXPECT_EQ(parse_error("").message, "file is empty");
  EXPECT_EQ(parse_error(" \r\n\n").kind, Kind::Empty);
  const ParseError comments = parse_error(fixture("comments_only.csv"));
  EXPECT_EQ(comments.kind, Kind::Empty);
  EXPECT_EQ(comments.message, "no header line: the file holds only blank or comment lines");
  const ParseError header_only = parse_error(fixture("header_only.csv"));
  EXPECT_EQ(header_only.kind, Kind::Empty);
  EXPECT_EQ(header_only.message, "header on line 1 but no data rows");
}

TEST(ParseErrors, TooLargeBeforeParsing) {
  const std::string bytes = fixture("basic.csv");
  ParseOptions options;
  options.max_bytes = 100;
  const ParseError error = parse_error(bytes, options);
  EXPECT_EQ(error.kind, Kind::TooLarge);
  EXPECT_EQ(error.message,
            "file is " + std::to_string(bytes.size()) + " bytes, more than the limit of 100");
}

TEST(ParseErrors, BinaryContentIsUnknownFormat) {
  const ParseError error = parse_error(std::string_view("t,mx\0,my", 8));
  EXPECT_EQ(error.kind, Kind::UnknownFormat);
  EXPECT_EQ(error.message,
            "line 1, column 5: binary content (NUL byte at offset 4); expected CSV, JSON or NMEA "
            "text, a PX4 ULog (starts \"ULog\") or an ArduPilot DataFlash log (starts A3 95)");
  EXPECT_EQ(parse_error("\xFF\xFEt\0").kind, Kind::UnknownFormat);
}

TEST(ParseErrors, JsonSyntaxErrorHasLineAndColumn) {
  const ParseError error = parse_error(fixture("bad_syntax.json"));
  EXPECT_EQ(error.kind, Kind::BadJson);
  EXPECT_EQ(error.line, 3U);
  EXPECT_EQ(error.column, 18U);  // the 'x' in "3.x"
  EXPECT_TRUE(error.message.starts_with("line 3, column 18: invalid JSON: syntax error"))
      << error.message;
}

TEST(ParseErrors, JsonWrongShape) {
  const ParseError error = parse_error("42", forced(LogFormat::Json));
  EXPECT_EQ(error.kind, Kind::BadJson);
  EXPECT_EQ(error.message, "line 1, column 1: expected an array of samples or an object of columns, found number");
}

TEST(ParseErrors, JsonBadValueNamesSampleAndKey) {
  const ParseError error = parse_error(fixture("bad_value.json"));
  EXPECT_EQ(error.kind, Kind::NotANumber);
  EXPECT_EQ(error.message, "line 1, column 49: samples[2], key \"mx\": true is not a number");
  EXPECT_EQ(error.column_name, "mx");
  const ParseError nan = parse_error(R"({"mx": [1, 2, "NaN"], "my": [1, 2, 3]})");
  EXPECT_EQ(nan.kind, Kind::NonFinite);
  EXPECT_EQ(nan.message, "line 1, column 15: samples[2], key \"mx\": \"NaN\" is not a finite number");
}

TEST(ParseErrors, JsonRaggedColumns) {
  const ParseError error = parse_error(fixture("ragged_columns.json"));
  EXPECT_EQ(error.kind, Kind::RaggedRow);
  EXPECT_EQ(error.message, "column \"my\" has 4 values where \"mx\" has 5");
}

TEST(ParseErrors, JsonTimeBackwards) {
  const ParseError error =
      parse_error(R"({"t": [0, 1, 0.5, 2, 3], "mx": [1, 2, 3, 4, 5], "my": [1, 2, 3, 4, 5]})");
  EXPECT_EQ(error.kind, Kind::TimeBackwards);
  EXPECT_EQ(error.message, "line 1, column 14: samples[2], key \"t\": time goes backwards from 1 (samples[1]) to 0.5");
}

TEST(ParseErrors, NmeaAllSentencesBad) {
  const ParseError error = parse_error(fixture("nmea_all_bad.nmea"));
  EXPECT_EQ(error.kind, Kind::BadNmea);
  EXPECT_EQ(error.message,
            "no valid NMEA sentence: all 3 refused (first on line 1: checksum mismatch: "
            "computed 47, stated FF)");
  EXPECT_EQ(error.line, 1U);
}

TEST(ParseErrors, NmeaWithoutMagnetometer) {
  const ParseError error = parse_error(fixture("nmea_no_mag.nmea"));
  EXPECT_EQ(error.kind, Kind::BadNmea);
  EXPECT_EQ(error.message,
            "no magnetometer sentence ($HCXDR with MAGX and MAGY, or $PTNTCCD) among 2 valid "
            "sentences");
}

TEST(ParseErrors, NmeaTimeBackwards) {
  const ParseError error = parse_error(fixture("nmea_time_backwards.nmea"));
  EXPECT_EQ(error.kind, Kind::TimeBackwards);
  EXPECT_EQ(error.message,
            "line 3, column \"t\": time goes backwards from \"2.0\" (line 2) to \"1.5\"");
}

TEST(ParseErrors, ForcedFormatMismatch) {
  const ParseError error = parse_error(fixture("basic.csv"), forced(LogFormat::Json));
  EXPECT_EQ(error.kind, Kind::BadJson);
  EXPECT_EQ(error.line, 1U);
  EXPECT_EQ(error.column, 1U);
}

// ---- JSON -----------------------------------------------------------------

TEST(JsonParse, ReadsArrayOfSampleObjects) {
  const ParsedLog log = parse_ok(fixture("rows.json"));
  EXPECT_EQ(log.format, LogFormat::Json);
  EXPECT_EQ(log.source_columns, (std::vector<std::string>{"t", "mx", "my", "heading"}));
  EXPECT_EQ(log.samples[Channel::t], (Values{0, 0.5, 1, 1.5, 2}));
  EXPECT_EQ(log.samples[Channel::mx], (Values{10.5, 11, 12, 13, 14}));
  EXPECT_EQ(log.samples[Channel::my], (Values{-3, -2.5, -2, -1.5, -1}));  // "-2" quoted
  EXPECT_EQ(log.samples[Channel::heading_ref], (Values{0, 90, 180, 270, 360}));
}

TEST(JsonParse, ReadsWrappedColumnsWithMetadata) {
  const ParsedLog log = parse_ok(fixture("columns.json"));
  EXPECT_EQ(log.unit, "uT");
  EXPECT_EQ(log.metadata.at("device"), "HMR3000");
  EXPECT_EQ(log.metadata.at("case"), "hard_iron");
  EXPECT_EQ(log.metadata.at("rate_hz"), "10");
  EXPECT_EQ(log.samples[Channel::t], (Values{0, 0.1, 0.2, 0.3, 0.4}));
  EXPECT_EQ(log.samples[Channel::mx], (Values{1, 2, 3, 4, 5}));
  EXPECT_EQ(log.samples[Channel::my], (Values{5, 4, 3, 2, 1}));
  EXPECT_TRUE(has_warning(log, "unused_columns", "\"note\""));
}

// ---- NMEA -----------------------------------------------------------------

TEST(NmeaParse, FormsSamplesFromXdrWithLatestAttitude) {
  const ParsedLog log = parse_ok(fixture("hmr3000.nmea"));
  EXPECT_EQ(log.format, LogFormat::Nmea);
  EXPECT_EQ(log.unit, "mG");
  // Line 2's sample precedes any attitude and is dropped; line 7 has a bad
  // checksum and line 9 none; line 11 has no pitch/roll and takes line 10's HPR.
  EXPECT_EQ(log.samples[Channel::t], (Values{0.10, 0.20, 0.30, 0.45, 0.50}));
  EXPECT_EQ(log.samples[Channel::mx], (Values{101.5, 102, 103, 104, 105}));
  EXPECT_EQ(log.samples[Channel::my], (Values{-48, -46.5, -45, -44, -43}));
  EXPECT_EQ(log.samples[Channel::mz], (Values{401, 402, 403, 404, 405}));
  EXPECT_EQ(log.samples[Channel::pitch], (Values{-0.9, -1.0, -1.1, -1.2, -1.3}));
  EXPECT_EQ(log.samples[Channel::roll], (Values{0.7, 0.6, 0.5, 0.4, 0.3}));
  EXPECT_FALSE(log.samples.has(Channel::heading_ref));
  EXPECT_EQ(log.bad_sentences, 2U);
  EXPECT_EQ(log.skipped_lines, 2U);  // the comment and the unused $HCHDG
  EXPECT_TRUE(has_warning(log, "nmea_checksum", "line 7: checksum mismatch: computed 27, stated 00"));
  EXPECT_TRUE(has_warning(log, "nmea_malformed", "line 9: no checksum"));
  EXPECT_TRUE(has_warning(log, "nmea_no_attitude", "1 magnetometer sentence(s)"));
  EXPECT_TRUE(has_warning(log, "nmea_unused", "$HCHDG"));
}

TEST(NmeaParse, FallsBackToConditionedCompassData) {
  const ParsedLog log = parse_ok(fixture("hmr3000_ccd.nmea"));
  EXPECT_EQ(log.unit, "counts");
  EXPECT_EQ(log.samples[Channel::mx], (Values{109, 110, 111, 112, 113}));
  EXPECT_EQ(log.samples[Channel::my], (Values{1841, 1840, 1839, 1838, 1837}));
  EXPECT_FALSE(log.samples.has(Channel::t));
  // Manual: pitch = atan(TiltX / 32768).
  EXPECT_NEAR(log.samples[Channel::pitch][0], std::atan(522.0 / 32768.0) * 180 / std::numbers::pi,
              1e-12);
  EXPECT_NEAR(log.samples[Channel::pitch][4], 45.0, 1e-12);
  EXPECT_NEAR(log.samples[Channel::roll][0], std::atan(-472.0 / 32768.0) * 180 / std::numbers::pi,
              1e-12);
  EXPECT_TRUE(has_warning(log, "nmea_unused", "$PTNTRCD"));
}

// ---- canonical CSV round trip ----------------------------------------------

TEST(WriteCsv, RoundTripIsBitIdentical) {
  SampleTable table;
  std::mt19937_64 random(20240601);
  std::uniform_real_distribution<double> field(-7000.0, 7000.0);
  const Values awkward = {1.0 / 3.0, -0.0, 5e-324, 1e-300, 6.02214076e23, std::numbers::pi,
                          std::numeric_limits<double>::max(), -std::numeric_limits<double>::min()};
  double t = 0.0;
  for (std::size_t i = 0; i < 500; ++i) {
    t += 0.013 * static_cast<double>(i % 3);  // repeated timestamps included
    table[Channel::t].push_back(t);
    table[Channel::mx].push_back(i < awkward.size() ? awkward[i] : field(random));
    table[Channel::my].push_back(field(random));
    table[Channel::heading_ref].push_back(std::fmod(static_cast<double>(i) * 0.72, 360.0));
    table[Channel::roll].push_back(field(random) * 1e-3);
  }
  const std::string csv = write_csv(table, "uT");
  EXPECT_TRUE(csv.starts_with("t,mx [uT],my [uT],heading_ref,roll\n"));
  const ParsedLog log = parse_ok(csv);
  EXPECT_EQ(log.unit, "uT");
  ASSERT_EQ(log.samples, table);
  for (std::size_t c = 0; c < kChannelCount; ++c) {
    for (std::size_t i = 0; i < table.channels[c].size(); ++i) {
      ASSERT_EQ(std::bit_cast<std::uint64_t>(log.samples.channels[c][i]),
                std::bit_cast<std::uint64_t>(table.channels[c][i]))
          << "channel " << c << " row " << i;
    }
  }
  EXPECT_EQ(write_csv(log.samples, log.unit), csv);
}

TEST(WriteCsv, OmitsUnitWhenUnknown) {
  SampleTable table;
  table[Channel::mx] = {1, 2, 3, 4, 5};
  table[Channel::my] = {-1, -2, -3, -4, -5.5};
  EXPECT_EQ(write_csv(table), "mx,my\n1,-1\n2,-2\n3,-3\n4,-4\n5,-5.5\n");
  EXPECT_EQ(parse_ok(write_csv(table)).samples, table);
}

TEST(LogFormatNames, RoundTrip) {
  for (LogFormat format : {LogFormat::Auto, LogFormat::Delimited, LogFormat::Json, LogFormat::Nmea}) {
    EXPECT_EQ(from_string(to_string(format)), format);
  }
  EXPECT_EQ(to_string(LogFormat::Delimited), "csv");
  EXPECT_EQ(from_string("TSV"), LogFormat::Delimited);
  EXPECT_EQ(from_string("xml"), std::nullopt);
}

// Every prefix of every fixture (cut mid-line, mid-quote, mid-sentence) must
// give either samples or an error with a message; run under ASan/UBSan in CI.
TEST(ParseRobustness, EveryTruncationGivesValueOrMessage) {
  for (const char* name : {"basic.csv", "crlf_bom.csv", "whitespace.txt", "aliases.csv",
                           "preamble.csv", "rows.json", "columns.json", "hmr3000.nmea",
                           "hmr3000_ccd.nmea", "semicolon_decimal_comma.csv"}) {
    const std::string bytes = fixture(name);
    for (std::size_t size = 0; size <= bytes.size(); ++size) {
      auto parsed = parse_log(std::string_view(bytes).substr(0, size));
      if (parsed) {
        EXPECT_GE(parsed->samples.size(), kDefaultMinSamples) << name << " cut at " << size;
        for (const std::vector<double>& column : parsed->samples.channels) {
          EXPECT_TRUE(column.empty() || column.size() == parsed->samples.size());
        }
      } else {
        EXPECT_FALSE(parsed.error().message.empty()) << name << " cut at " << size;
      }
    }
    EXPECT_TRUE(parse_log(bytes).has_value()) << name;
  }
}

// ---- real recordings ---------------------------------------------------------

struct RealLog {
  const char* path;
  std::size_t rows;
  bool has_attitude;
};

TEST(RealLogs, ConvertedFilesParseWithDocumentedRowCounts) {
  const RealLog logs[] = {
      {"px4-pyulog-sample/mag.csv", 5997, true},
      {"xio-fusion/mag.csv", 13514, false},
      {"qmc5883l-tomisuarez2/noisy_raw_data_mag.csv", 22743, false},
      {"qmc5883l-tomisuarez2/filtered_raw_data_mag.csv", 22745, false},
      {"sunsided-hmc5883l/set-2_rotate-ccw-around-z-pointing-up/mag.csv", 1860, false},
      {"sunsided-hmc5883l/set-1_rotate-360ccw-around-z-pointing-up/mag.csv", 1766, false},
      {"sunsided-hmc5883l/set-2_full-sphere/mag.csv", 8190, false},
      {"sunsided-hmc5883l/set-1_tilt-sphere/mag.csv", 4322, false},
      {"sunsided-hmc5883l/set-2_unmoved-with-x-pointing-forward/mag.csv", 9486, false},
      {"sunsided-hmc5883l/set-2_roll-and-tilt-at-45-90/mag.csv", 2836, false},
  };
  for (const RealLog& real : logs) {
    SCOPED_TRACE(real.path);
    const ParsedLog log = parse_ok(real_log(real.path));
    EXPECT_EQ(log.samples.size(), real.rows);
    for (Channel c : {Channel::t, Channel::mx, Channel::my, Channel::mz}) {
      EXPECT_EQ(log.samples[c].size(), real.rows) << channel_name(c);
    }
    EXPECT_EQ(log.samples.has(Channel::pitch), real.has_attitude);
    // Gyro-integrated or EKF yaw is not an independent reference: not mapped by default.
    EXPECT_FALSE(log.samples.has(Channel::heading_ref));
  }
}

TEST(RealLogs, ReferenceColumnCanBeMapped) {
  ParseOptions options;
  options.column_mapping = {{"heading_ref", "gyro_z_integrated_deg"}};
  const ParsedLog log =
      parse_ok(real_log("sunsided-hmc5883l/set-2_rotate-ccw-around-z-pointing-up/mag.csv"), options);
  ASSERT_EQ(log.samples[Channel::heading_ref].size(), 1860U);
  EXPECT_EQ(log.samples[Channel::heading_ref][0], -0.036);
}

TEST(RealLogs, QmcOriginalMatchesConversion) {
  // Original: "Fs,50.00" preamble, no time column; t = index / 50 as in the conversion.
  for (const char* name : {"noisy_raw_data", "filtered_raw_data"}) {
    SCOPED_TRACE(name);
    const std::string folder = "qmc5883l-tomisuarez2/";
    const ParsedLog original = parse_ok(real_log(folder + name + ".csv"));
    const ParsedLog converted = parse_ok(real_log(folder + name + "_mag.csv"));
    EXPECT_EQ(original.metadata.at("fs"), "50.00");
    EXPECT_EQ(original.samples, converted.samples);
  }
}

TEST(RealLogs, XioOriginalMatchesConversion) {
  const ParsedLog original = parse_ok(real_log("xio-fusion/sensor_data.csv"));
  const ParsedLog converted = parse_ok(real_log("xio-fusion/mag.csv"));
  EXPECT_EQ(original.unit, "uT");
  EXPECT_FALSE(has_warning(original, "unused_columns", "\"Gyroscope X (deg/s)\""));
  EXPECT_EQ(original.samples[Channel::gx][0], 0.01644619);  // the first row, in deg/s as logged
  ASSERT_EQ(original.samples.size(), 13514U);
  ASSERT_EQ(converted.samples.size(), 13514U);
  // The conversion rounded t to 1e-6 s, the field to 1e-5 uT and acceleration to
  // 1e-6 g: half a unit in the last printed place, plus slack for exact ties.
  constexpr double kTieSlack = 1.02;
  const std::pair<Channel, double> tolerances[] = {
      {Channel::t, 5e-7 * kTieSlack},  {Channel::mx, 5e-6 * kTieSlack},
      {Channel::my, 5e-6 * kTieSlack}, {Channel::mz, 5e-6 * kTieSlack},
      {Channel::ax, 5e-7 * kTieSlack}, {Channel::ay, 5e-7 * kTieSlack},
      {Channel::az, 5e-7 * kTieSlack}};
  for (const auto& [channel, tolerance] : tolerances) {
    for (std::size_t i = 0; i < original.samples.size(); ++i) {
      ASSERT_NEAR(original.samples[channel][i], converted.samples[channel][i], tolerance)
          << channel_name(channel) << " row " << i;
    }
  }
}

TEST(RealLogs, BinaryOriginalsAreRefusedAsUnknownFormat) {
  // MATLAB v7.3 (HDF5) is binary; its conversion is the mag.csv file. (The
  // PX4 ULog beside it is read: formats_test.cpp.)
  for (const char* path : {"sunsided-hmc5883l/set-2_full-sphere/hmc5883l_compass.mat"}) {
    SCOPED_TRACE(path);
    const ParseError error = parse_error(real_log(path));
    EXPECT_EQ(error.kind, Kind::UnknownFormat);
    EXPECT_NE(error.message.find(": binary content (NUL byte at offset "), std::string::npos)
        << error.message;
    EXPECT_EQ(error.line, 1U);
  }
}

}  // namespace
}  // namespace swinglab::ingest
