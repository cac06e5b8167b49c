// Tests of parse_log on hostile and careless input: invalid UTF-8, byte order
// marks, deep JSON nesting, out-of-range numbers, values that overflow in unit
// conversion, huge lines and column counts. Each refusal is checked for its kind,
// position and wording; each size is checked to stay linear.
#include "ingest/parse.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <expected>
#include <string>
#include <vector>

namespace swinglab::ingest {
namespace {

using Kind = ParseError::Kind;

ParseError refusal(std::string_view bytes, const ParseOptions& options = {}) {
  auto parsed = parse_log(bytes, options);
  EXPECT_FALSE(parsed.has_value())
      << "parsed " << (parsed ? parsed->samples.size() : 0U) << " samples";
  return parsed ? ParseError{Kind::Empty, "parsed", 0, 0, {}, {}} : parsed.error();
}

ParsedLog parsed_ok(std::string_view bytes, const ParseOptions& options = {}) {
  auto parsed = parse_log(bytes, options);
  EXPECT_TRUE(parsed.has_value()) << (parsed ? "" : parsed.error().message);
  return parsed ? std::move(*parsed) : ParsedLog{};
}

// Five samples after the given header line, for refusals in the header.
std::string csv_with_header(const std::string& header) {
  return header + "\n0,1,0\n1,0,1\n2,-1,0\n3,0,-1\n4,1,0\n";
}

// ---- invalid UTF-8 --------------------------------------------------------

TEST(InvalidUtf8, HeaderNameIsRefusedWithPosition) {
  const ParseError error = refusal(csv_with_header("t,m\xFFx,my"));
  EXPECT_EQ(error.kind, Kind::BadEncoding);
  EXPECT_EQ(error.line, 1U);
  EXPECT_EQ(error.column, 4U);
  EXPECT_EQ(error.byte_offset, 3U);
  EXPECT_EQ(error.message,
            "line 1, column 4: invalid UTF-8 (byte 0xFF at offset 3); save the log as UTF-8");
}

// The check skips whole blocks of ASCII at once: a bad byte at every offset
// across several blocks, and valid multi-byte text straddling a block edge.
TEST(InvalidUtf8, EveryOffsetPastLongAsciiRunsIsFound) {
  const std::string rows = "0,1,0\n1,0,1\n2,-1,0\n3,0,-1\n4,1,0\n";
  for (std::size_t extra = 0; extra < 70; ++extra) {
    const std::string bytes = "t,mx,my,note\n0,1,0," + std::string(extra, 'a') + "\xFE\n" + rows;
    const ParseError error = refusal(bytes);
    EXPECT_EQ(error.kind, Kind::BadEncoding) << extra;
    EXPECT_EQ(error.byte_offset, bytes.find('\xFE')) << extra;
    EXPECT_EQ(error.line, 2U) << extra;
  }
  for (std::size_t extra = 0; extra < 40; ++extra) {
    const std::string note = std::string(extra, 'a') + "\xC3\xA9\xE2\x82\xAC";  // "é€" after `extra` letters
    std::string bytes = "t,mx,my,note\n";
    for (std::size_t row = 0; row < 5; ++row) bytes += std::to_string(row) + ",1,0," + note + "\n";
    EXPECT_EQ(parsed_ok(bytes).samples.size(), 5U) << extra;
  }
}

TEST(InvalidUtf8, TextCellIsRefused) {
  const std::string bytes =
      "t,mx,my,note\n0,1,0,ok\n1,0,1,ok\n2,-1,0,caf\xE9\n3,0,-1,ok\n4,1,0,ok\n";
  const ParseError error = refusal(bytes);
  EXPECT_EQ(error.kind, Kind::BadEncoding);
  EXPECT_EQ(error.line, 4U);
  EXPECT_EQ(error.column, 11U);
  EXPECT_EQ(error.byte_offset, bytes.find('\xE9'));
}

TEST(InvalidUtf8, WhitespaceHeaderIsRefused) {
  const ParseError error = refusal("t mx my \xC3\n0 1 0\n1 0 1\n2 -1 0\n3 0 -1\n4 1 0\n");
  EXPECT_EQ(error.kind, Kind::BadEncoding);
  EXPECT_EQ(error.line, 1U);
  EXPECT_EQ(error.column, 9U);
}

TEST(InvalidUtf8, JsonStringAndMetadataAreRefused) {
  const std::string rows = R"([{"mx": 1, "my": 0, "note": "f)"
                           "\xFF"
                           R"(o"}, {"mx": 0, "my": 1}])";
  const ParseError in_rows = refusal(rows);
  EXPECT_EQ(in_rows.kind, Kind::BadEncoding);
  EXPECT_EQ(in_rows.line, 1U);
  EXPECT_EQ(in_rows.column, 31U);

  const std::string meta =
      "{\"metadata\": {\"device\": \"HMR\xC0\xAF\"},\n"
      " \"samples\": {\"mx\": [1, 0, -1, 0, 1], \"my\": [0, 1, 0, -1, 0]}}";
  const ParseError in_metadata = refusal(meta);
  EXPECT_EQ(in_metadata.kind, Kind::BadEncoding);  // C0 AF is an overlong '/'
  EXPECT_EQ(in_metadata.line, 1U);
  EXPECT_EQ(in_metadata.column, 29U);
  EXPECT_EQ(in_metadata.byte_offset, meta.find('\xC0'));
}

TEST(InvalidUtf8, NmeaSentenceIsRefused) {
  const std::string bytes = "$HCHDG,101.1,,,7.1,W*3C\n$HCXDR,A,-1.2,D,PIT\xED\xA0\x80H*00\n";
  const ParseError error = refusal(bytes);
  EXPECT_EQ(error.kind, Kind::BadEncoding);  // ED A0 80 would be a surrogate
  EXPECT_EQ(error.line, 2U);
  EXPECT_EQ(error.column, 20U);
}

TEST(InvalidUtf8, EveryIllFormedSequenceIsRefused) {
  // Lone continuation, overlong, surrogate, above U+10FFFF, truncated at the end.
  for (const std::string bad : {"\x80", "\xC1\xBF", "\xE0\x80\xAF", "\xED\xBF\xBF",
                                "\xF4\x90\x80\x80", "\xF5\x80\x80\x80", "\xE2\x82"}) {
    const ParseError error = refusal(csv_with_header("t,mx,my") + "#" + bad);
    EXPECT_EQ(error.kind, Kind::BadEncoding) << error.message;
    EXPECT_EQ(error.line, 7U);
    EXPECT_EQ(error.column, 2U);
  }
}

TEST(InvalidUtf8, ValidMultibyteTextIsAcceptedAndColumnsCountCharacters) {
  const ParsedLog log =
      parsed_ok("t [\xC2\xB5s],mx [\xC2\xB5T],my\n0,1,0\n1,0,1\n2,-1,0\n3,0,-1\n4,1,0\n");
  EXPECT_EQ(log.unit, "uT");  // the canonical spelling of µT
  EXPECT_DOUBLE_EQ(log.samples[Channel::t][4], 4e-6);
  // "€" is one character of three bytes: the bad byte after it is column 3.
  const ParseError error = refusal(csv_with_header("t,mx,my") + "#\xE2\x82\xAC\xFF");
  EXPECT_EQ(error.column, 3U);
  EXPECT_EQ(error.byte_offset, csv_with_header("t,mx,my").size() + 4);
}

TEST(InvalidUtf8, OffsetCountsTheStrippedBom) {
  const std::string bytes = "\xEF\xBB\xBFt,mx,my\xFF\n0,1,0\n";
  const ParseError error = refusal(bytes);
  EXPECT_EQ(error.kind, Kind::BadEncoding);
  EXPECT_EQ(error.column, 8U);  // the BOM is not a character of the line
  EXPECT_EQ(error.byte_offset, 10U);
}

// ---- byte order marks ------------------------------------------------------

TEST(ByteOrderMark, ExactlyOneIsStripped) {
  const ParsedLog log = parsed_ok("\xEF\xBB\xBF" + csv_with_header("t,mx,my"));
  EXPECT_EQ(log.source_columns, (std::vector<std::string>{"t", "mx", "my"}));
  EXPECT_EQ(log.samples[Channel::t].size(), 5U);
}

TEST(ByteOrderMark, DoubledIsRefusedAtLineOneColumnOne) {
  const ParseError error = refusal("\xEF\xBB\xBF\xEF\xBB\xBF" + csv_with_header("t,mx,my"));
  EXPECT_EQ(error.kind, Kind::BadEncoding);
  EXPECT_EQ(error.line, 1U);
  EXPECT_EQ(error.column, 1U);
  EXPECT_EQ(error.byte_offset, 3U);
  EXPECT_EQ(error.message,
            "line 1, column 1: a second UTF-8 byte order mark (EF BB BF) follows the first; save "
            "the log with at most one");
}

TEST(ByteOrderMark, PartialIsRefusedAtLineOneColumnOne) {
  for (const std::string prefix : {"\xEF\xBB", "\xEF\xBB\xBF\xEF\xBB"}) {
    const ParseError error = refusal(prefix + csv_with_header("t,mx,my"));
    EXPECT_EQ(error.kind, Kind::BadEncoding);
    EXPECT_EQ(error.line, 1U);
    EXPECT_EQ(error.column, 1U);
    EXPECT_EQ(error.message,
              "line 1, column 1: incomplete UTF-8 byte order mark (EF BB without BF); the file is "
              "truncated or was re-encoded");
  }
  // A JSON log with a doubled mark is refused the same way, before detection.
  EXPECT_EQ(refusal("\xEF\xBB\xBF\xEF\xBB\xBF[]").kind, Kind::BadEncoding);
}

// ---- JSON nesting, ranges and size ---------------------------------------

// The reproduction of issue 9: a sample value nested `levels` deep.
std::string nested_value(std::size_t levels) {
  return R"([{"t":0,"mx":)" + std::string(levels, '[') + std::string(levels, ']') + R"(,"my":1}])";
}

TEST(JsonNesting, DeepNestingIsRefusedWhereTheLimitIsPassed) {
  for (const std::size_t levels : {50'000U, 200'000U}) {
    const ParseError error = refusal(nested_value(levels));
    EXPECT_EQ(error.kind, Kind::BadJson);
    // Root array and sample object are levels 1 and 2: the 63rd '[' of "mx" is level 65.
    EXPECT_EQ(error.line, 1U);
    EXPECT_EQ(error.column, 13U + 63U);
    EXPECT_EQ(error.message, "line 1, column 76: JSON nested deeper than 64 levels");
  }
}

TEST(JsonNesting, LimitCountsLevelsOnEveryLine) {
  const std::string bytes = "{\"metadata\": {\"a\":\n" + std::string(70, '[') +
                            std::string(70, ']') + "}, \"samples\": []}";
  const ParseError error = refusal(bytes);
  EXPECT_EQ(error.kind, Kind::BadJson);
  EXPECT_EQ(error.line, 2U);
  EXPECT_EQ(error.column, 63U);  // levels 1 and 2 are the two objects
}

TEST(JsonNesting, ShallowerBadValueIsQuotedOnlyInPart) {
  const ParseError error = refusal(nested_value(60));
  EXPECT_EQ(error.kind, Kind::NotANumber);
  EXPECT_EQ(error.message,
            "line 1, column 14: samples[0], key \"mx\": " + std::string(60, '[') + "]]]]\xE2\x80\xA6 is not a number");
  EXPECT_EQ(error.line, 1U);
  EXPECT_EQ(error.column, 14U);
  EXPECT_EQ(error.column_name, "mx");
}

TEST(JsonNesting, LongBadStringIsQuotedOnlyInPart) {
  const std::string long_text(100'000, 'a');
  const ParseError error = refusal(R"([{"mx": ")" + long_text + R"(", "my": 1}])");
  EXPECT_EQ(error.kind, Kind::NotANumber);
  EXPECT_EQ(error.message,
            "line 1, column 9: samples[0], key \"mx\": \"" + std::string(64, 'a') + "\xE2\x80\xA6\" is not a number");
  EXPECT_EQ(error.column, 9U);
  // Unterminated: nlohmann's "last read" token is cut the same way.
  const ParseError syntax = refusal(R"([{"mx": ")" + long_text);
  EXPECT_EQ(syntax.kind, Kind::BadJson);
  EXPECT_LT(syntax.message.size(), 300U) << syntax.message.substr(0, 300);
}

TEST(JsonNesting, NestedMetadataIsKeptAsItsText) {
  const ParsedLog log = parsed_ok(
      R"({"metadata": {"device": {"name": "HMR3000", "axes": [1, 2]}, "rate": 5.0, "ok": true},
          "samples": {"mx": [1, 0, -1, 0, 1], "my": [0, 1, 0, -1, 0]}})");
  EXPECT_EQ(log.metadata.at("device"), R"({"name": "HMR3000", "axes": [1, 2]})");
  EXPECT_EQ(log.metadata.at("rate"), "5.0");
  EXPECT_EQ(log.metadata.at("ok"), "true");
  EXPECT_EQ(log.samples[Channel::mx], (std::vector<double>{1, 0, -1, 0, 1}));
}

TEST(JsonRange, NumberOutsideDoubleRangeIsNonFiniteWithPosition) {
  const ParseError in_rows = refusal(R"([{"t":0,"mx":1e400,"my":1}])");
  EXPECT_EQ(in_rows.kind, Kind::NonFinite);
  EXPECT_EQ(in_rows.line, 1U);
  EXPECT_EQ(in_rows.column, 14U);
  EXPECT_EQ(in_rows.column_name, "mx");
  EXPECT_EQ(in_rows.message,
            "line 1, column 14: number 1e400 is outside the range of a double (key \"mx\")");

  const ParseError in_columns =
      refusal("{\"mx\": [1, 0, -1, 0, 1],\n \"my\": [0, 1, -1e999, -1, 0]}");
  EXPECT_EQ(in_columns.kind, Kind::NonFinite);
  EXPECT_EQ(in_columns.line, 2U);
  EXPECT_EQ(in_columns.column, 15U);
  EXPECT_EQ(in_columns.column_name, "my");
}

TEST(JsonRange, PositionsOfValueErrors) {
  const std::string rows = R"([{"mx": 1, "my": 2}, {"mx": true, "my": 2}])";
  const ParseError bad = refusal(rows);
  EXPECT_EQ(bad.kind, Kind::NotANumber);
  EXPECT_EQ(bad.column, rows.find("true") + 1);
  EXPECT_EQ(bad.byte_offset, rows.find("true"));
  const ParseError backwards =
      refusal(R"({"t": [0, 1, 0.5, 2, 3], "mx": [1, 2, 3, 4, 5], "my": [1, 2, 3, 4, 5]})");
  EXPECT_EQ(backwards.kind, Kind::TimeBackwards);
  EXPECT_EQ(backwards.line, 1U);
  EXPECT_EQ(backwards.column, 14U);
}

TEST(JsonRange, NoExceptionEscapesForOddDocuments) {
  // Each once threw or could throw from the DOM parser or its get<> calls.
  for (const std::string bytes :
       {"[1e400]", R"({"samples": 1e999})", R"([{"mx": 18446744073709551616, "my": -1e-400}])",
        R"(["\uD800"])", R"([{"mx": 1, "my": 2})", R"({"metadata": []})", R"({"metadata": 3})",
        R"([{"mx": {"a": 1e400}}])", R"({"samples": [{"mx": [1], "my": 2}]})", "[[],[],[]]",
        R"({"mx": [1, [2]], "my": [1, 2]})", R"({"": [], "mx": "x"})", "[{}]", "[]", "{}"}) {
    SCOPED_TRACE(bytes);
    std::expected<ParsedLog, ParseError> parsed;
    EXPECT_NO_THROW(parsed = parse_log(bytes));
    EXPECT_FALSE(parsed.has_value());
  }
}

TEST(JsonShape, SamplesMemberWinsOverDataAndTopLevelColumns) {
  const ParsedLog log = parsed_ok(R"({"data": ["not", "rows"], "mx": [9], "unit": "nT",
      "samples": [{"mx": 1, "my": 0}, {"mx": 0, "my": 1}, {"mx": -1, "my": 0},
                  {"mx": 0, "my": -1}, {"mx": 1, "my": 0}]})");
  EXPECT_EQ(log.samples[Channel::mx], (std::vector<double>{1, 0, -1, 0, 1}));
  EXPECT_EQ(log.metadata.count("unit"), 0U);  // a top-level member beside "samples" is not metadata
}

TEST(JsonMemory, ArrayOfEmptyArraysIsRefusedAtTheFirstElement) {
  std::string bytes = "[";
  for (int i = 0; i < 1'000'000; ++i) bytes += "[],";
  bytes += "[]]";
  const ParseError error = refusal(bytes);
  EXPECT_EQ(error.kind, Kind::BadJson);
  EXPECT_EQ(error.message, "line 1, column 2: samples[0] is not an object of channel values");
  EXPECT_EQ(error.column, 2U);
}

// ---- values that leave the double range in unit conversion ---------------

TEST(UnitConversion, RadianValueThatOverflowsInDegreesIsRefused) {
  const ParseError error =
      refusal("t,mx,my,pitch_rad\n0,1,0,0\n1,0,1,0.1\n2,-1,0,1e308\n3,0,-1,0\n4,1,0,0\n");
  EXPECT_EQ(error.kind, Kind::NonFinite);
  EXPECT_EQ(error.line, 4U);
  EXPECT_EQ(error.column, 4U);
  EXPECT_EQ(error.column_name, "pitch_rad");
  EXPECT_EQ(error.message,
            "line 4, column \"pitch_rad\": \"1e308\" is outside the range of a double after unit "
            "conversion (x 57.29577951308232)");
}

TEST(UnitConversion, TinyTimesInMillisecondsStayFinite) {
  const ParsedLog log = parsed_ok("time_ms,mx,my\n1e-320,1,0\n1e-300,0,1\n2,-1,0\n3,0,-1\n4,1,0\n");
  EXPECT_EQ(log.samples[Channel::t][0], 1e-320 * 1e-3);
  EXPECT_DOUBLE_EQ(log.samples[Channel::t][4], 4e-3);
}

TEST(UnitConversion, SampleRateThatMakesTimeInfiniteIsRefused) {
  const ParseError preamble = refusal("Fs,1e-320\nmx,my\n1,0\n0,1\n-1,0\n0,-1\n1,0\n");
  EXPECT_EQ(preamble.kind, Kind::NonFinite);
  EXPECT_EQ(preamble.line, 1U);
  EXPECT_EQ(preamble.column_name, "fs");
  EXPECT_EQ(preamble.message,
            "line 1, metadata \"fs\": sample rate 1e-320 Hz makes the time of sample 4 infinite");
  const ParseError comment =
      refusal("# note\n# sample_rate: 1e-310\nmx,my\n1,0\n0,1\n-1,0\n0,-1\n1,0\n");
  EXPECT_EQ(comment.kind, Kind::NonFinite);
  EXPECT_EQ(comment.line, 2U);
  EXPECT_EQ(comment.column_name, "sample_rate");
  // A small but usable rate still gives times.
  const ParsedLog slow = parsed_ok("Fs,1e-300\nmx,my\n1,0\n0,1\n-1,0\n0,-1\n1,0\n");
  EXPECT_DOUBLE_EQ(slow.samples[Channel::t][4], 4e300);
}

TEST(UnitConversion, JsonRowsAndColumnsAreRefusedWithPosition) {
  const std::string rows =
      R"([{"mx": 1, "my": 0, "roll_rad": 0}, {"mx": 0, "my": 1, "roll_rad": -1e308}])";
  const ParseError in_rows = refusal(rows);
  EXPECT_EQ(in_rows.kind, Kind::NonFinite);
  EXPECT_EQ(in_rows.column_name, "roll_rad");
  EXPECT_EQ(in_rows.column, rows.find("-1e308") + 1);
  EXPECT_EQ(in_rows.message,
            "line 1, column 68: samples[1], key \"roll_rad\": -1e308 is outside the range of a double after unit "
            "conversion (x 57.29577951308232)");

  const std::string columns =
      "{\"mx\": [1, 0, -1, 0, 1], \"my\": [0, 1, 0, -1, 0],\n"
      " \"heading_rad\": [0, 1, 2, 3e307, 4]}";
  const ParseError in_columns = refusal(columns);
  EXPECT_EQ(in_columns.kind, Kind::NonFinite);
  EXPECT_EQ(in_columns.line, 2U);
  EXPECT_EQ(in_columns.column, 27U);
  EXPECT_EQ(in_columns.column_name, "heading_rad");
}

// ---- delimited and NMEA audit --------------------------------------------

constexpr std::size_t kTenMegabytes = 10U * 1024U * 1024U;
// Messages quote at most 64 characters of input: anything near this is a leak.
constexpr std::size_t kMaxMessageBytes = 2000;

// "$body*hh" with the checksum computed (XOR of the body's bytes).
std::string sentence(const std::string& body) {
  unsigned sum = 0;
  for (const char c : body) sum ^= static_cast<unsigned char>(c);
  constexpr std::string_view kDigits = "0123456789ABCDEF";
  return "$" + body + "*" + kDigits[(sum >> 4U) & 0xFU] + kDigits[sum & 0xFU];
}

std::string xdr(double mx, double my) {
  return sentence("HCXDR,A,1.0,D,PITCH,A,2.0,D,ROLL,X," + std::to_string(mx) + ",G,MAGX,X," +
                  std::to_string(my) + ",G,MAGY");
}

TEST(HostileDelimited, TenMegabyteHeaderLineGivesShortMessage) {
  const ParseError error = refusal(std::string(kTenMegabytes, 'q') + "\n1,2\n");
  EXPECT_EQ(error.kind, Kind::MissingColumns);
  EXPECT_EQ(error.line, 1U);
  EXPECT_LT(error.message.size(), kMaxMessageBytes);
  EXPECT_NE(error.message.find("\"" + std::string(64, 'q') + "\xE2\x80\xA6\""), std::string::npos);
}

TEST(HostileDelimited, TenMegabyteFieldIsRefusedWithShortMessage) {
  const ParseError text = refusal("t,mx,my\n0,1,0\n1," + std::string(kTenMegabytes, 'z') + ",1\n");
  EXPECT_EQ(text.kind, Kind::NotANumber);
  EXPECT_EQ(text.line, 3U);
  EXPECT_EQ(text.column, 2U);
  EXPECT_LT(text.message.size(), kMaxMessageBytes);
  // Ten million digits are a number beyond the double range.
  const ParseError digits =
      refusal("t,mx,my\n0,1,0\n1," + std::string(kTenMegabytes, '9') + ",1\n");
  EXPECT_EQ(digits.kind, Kind::NonFinite);
  EXPECT_EQ(digits.column_name, "mx");
  EXPECT_LT(digits.message.size(), kMaxMessageBytes);
}

// A row of `columns` fields: mx, my and unnamed extras (empty cells).
std::string wide_csv(int columns, std::string_view first = "mx,my") {
  std::string header(first);
  std::string row = "1,0";
  for (int i = 2; i < columns; ++i) {
    header += ",c" + std::to_string(i);
    row += ",";
  }
  std::string bytes = header + "\n";
  for (int i = 0; i < 5; ++i) bytes += row + "\n";
  return bytes;
}

TEST(HostileDelimited, MillionColumnsAreRefusedBeforeAnyNameIsBuilt) {
  const ParseError wide = refusal(wide_csv(1'000'000));
  EXPECT_EQ(wide.kind, Kind::TooWide);
  EXPECT_EQ(wide.line, 1U);
  EXPECT_EQ(wide.column, 16385U);
  EXPECT_NE(wide.message.find("1000000 fields"), std::string::npos) << wide.message;
  EXPECT_LT(wide.message.size(), kMaxMessageBytes);
}

TEST(HostileDelimited, WideExportsParseWithShortMessages) {
  // 16384 fields is the widest line read; its extras are capped at 256.
  const ParsedLog log = parsed_ok(wide_csv(16384));
  EXPECT_EQ(log.samples.size(), 5U);
  ASSERT_GE(log.warnings.size(), 2U);
  const ParseWarning& unused = log.warnings[log.warnings.size() - 2];
  EXPECT_EQ(unused.code, "unused_columns");
  EXPECT_LT(unused.message.size(), kMaxMessageBytes);
  EXPECT_NE(unused.message.find("more"), std::string::npos) << unused.message;
  EXPECT_EQ(log.warnings.back().code, "extra_columns_capped");
  EXPECT_LT(log.warnings.back().message.size(), kMaxMessageBytes);
  EXPECT_LE(log.extra_columns.size(), 256U);

  const ParseError missing = refusal(wide_csv(16384, "t,my"));
  EXPECT_EQ(missing.kind, Kind::MissingColumns);
  EXPECT_LT(missing.message.size(), kMaxMessageBytes);
}

TEST(HostileDelimited, BlankLineFloodReservesNothing) {
  const ParsedLog log = parsed_ok(csv_with_header("t,mx,my") + std::string(5'000'000, '\n'));
  EXPECT_EQ(log.samples.size(), 5U);
  EXPECT_LT(log.samples[Channel::mx].capacity(), 100U);
}

TEST(HostileDelimited, MixedDelimitersAreRefusedWithPosition) {
  const ParseError row = refusal("t,mx,my\n0,1,0\n1;0;1\n2,-1,0\n3,0,-1\n4,1,0\n");
  EXPECT_EQ(row.kind, Kind::RaggedRow);
  EXPECT_EQ(row.line, 3U);
  EXPECT_EQ(row.message, "line 3: 1 fields where the header has 3");
  const ParseError header = refusal("t,mx;my\n0,1;0\n");
  EXPECT_EQ(header.kind, Kind::MissingColumns);
  EXPECT_EQ(header.line, 1U);
  // Semicolons with decimal commas are one consistent format, not a mix.
  const ParsedLog decimal = parsed_ok("t;mx;my\n0;1,5;0\n1;0;1\n2;-1;0\n3;0;-1\n4;1;0,25\n");
  EXPECT_EQ(decimal.samples[Channel::mx][0], 1.5);
  EXPECT_EQ(decimal.samples[Channel::my][4], 0.25);
}

TEST(HostileDelimited, TimeGoingBackwardsInWhitespaceFile) {
  const ParseError error = refusal("t mx my\n0 1 0\n1 0 1\n0.5 -1 0\n2 0 -1\n3 1 0\n");
  EXPECT_EQ(error.kind, Kind::TimeBackwards);
  EXPECT_EQ(error.line, 4U);
  EXPECT_EQ(error.column, 1U);
  EXPECT_EQ(error.message,
            "line 4, column \"t\": time goes backwards from \"1\" (line 3) to \"0.5\"");
}

TEST(HostileDelimited, HugeExponentsAndNanInfLiterals) {
  for (const std::string value : {"1e400", "-1e400", "1e99999999999999999999", "nan", "NaN", "-nan",
                                  "inf", "-inf", "Infinity", "+inf"}) {
    SCOPED_TRACE(value);
    const ParseError error = refusal("t,mx,my\n0,1,0\n1,0," + value + "\n2,-1,0\n3,0,-1\n4,1,0\n");
    EXPECT_EQ(error.kind, Kind::NonFinite);
    EXPECT_EQ(error.line, 3U);
    EXPECT_EQ(error.column, 3U);
    EXPECT_EQ(error.message, "line 3, column \"my\": \"" + value + "\" is not a finite number");
  }
  // Underflow is a number: it reads as zero or a subnormal.
  const ParsedLog tiny = parsed_ok("t,mx,my\n0,1e-400,0\n1,0,1\n2,-1,0\n3,0,-1\n4,1,0\n");
  EXPECT_EQ(tiny.samples[Channel::mx][0], 0.0);
  // JSON has no NaN literal: a syntax error at its position.
  const ParseError json_nan = refusal(R"([{"mx": NaN, "my": 1}])");
  EXPECT_EQ(json_nan.kind, Kind::BadJson);
  EXPECT_EQ(json_nan.column, 9U);
}

TEST(HostileNmea, TenMegabyteSentenceIsRefusedWithShortWarning) {
  const std::string bytes = "$HCXDR*" + std::string(kTenMegabytes, 'A') + "\n";
  const ParseError error = refusal(bytes);
  EXPECT_EQ(error.kind, Kind::BadNmea);
  EXPECT_EQ(error.line, 1U);
  EXPECT_LT(error.message.size(), kMaxMessageBytes);
  const ParseError timestamp = refusal(std::string(kTenMegabytes, '7') + "x $HCHDG*00\n");
  EXPECT_LT(timestamp.message.size(), kMaxMessageBytes);
}

TEST(HostileNmea, NanAndHugeValuesRefuseTheirSentence) {
  std::string bytes;
  for (int i = 0; i < 5; ++i) bytes += xdr(100.0 + i, -50.0) + "\n";
  bytes += sentence("HCXDR,A,1.0,D,PITCH,A,2.0,D,ROLL,X,nan,G,MAGX,X,1,G,MAGY") + "\n";
  bytes += sentence("HCXDR,A,1.0,D,PITCH,A,2.0,D,ROLL,X,1e400,G,MAGX,X,1,G,MAGY") + "\n";
  const ParsedLog log = parsed_ok(bytes);
  EXPECT_EQ(log.samples.size(), 5U);
  EXPECT_EQ(log.bad_sentences, 2U);
  EXPECT_EQ(log.warnings.front().line, 6U);
  EXPECT_EQ(log.warnings.front().message, "line 6: malformed $HCXDR sentence (bad number)");
}

TEST(HostileNmea, TimeGoingBackwardsHasLineAndColumn) {
  std::string bytes;
  for (const double t : {0.0, 0.1, 0.2, 0.15, 0.3})
    bytes += std::to_string(t) + " " + xdr(1, 2) + "\n";
  const ParseError error = refusal(bytes);
  EXPECT_EQ(error.kind, Kind::TimeBackwards);
  EXPECT_EQ(error.line, 4U);
  EXPECT_EQ(error.column, 1U);
}

TEST(HostileInput, NulByteHasPosition) {
  const ParseError error = refusal(std::string_view("t,mx,my\n0,1\0,0\n", 15));
  EXPECT_EQ(error.kind, Kind::UnknownFormat);
  EXPECT_EQ(error.line, 2U);
  EXPECT_EQ(error.column, 4U);
  EXPECT_EQ(error.byte_offset, 11U);
  EXPECT_EQ(error.message,
            "line 2, column 4: binary content (NUL byte at offset 11); expected CSV, JSON or "
            "NMEA text, a PX4 ULog (starts \"ULog\") or an ArduPilot DataFlash log (starts A3 95)");
}

}  // namespace
}  // namespace swinglab::ingest

// ---- positions of structural refusals and BOM leftovers -------------------

namespace swinglab::ingest {
namespace {

TEST(HostilePositions, BomInsideTheFirstQuotedHeaderNameIsIgnored) {
  const ParsedLog log = parsed_ok("\"\xEF\xBB\xBFt\",mx,my\n0,1,0\n1,0,1\n2,-1,0\n3,0,-1\n4,1,0\n");
  EXPECT_EQ(log.samples[Channel::t].size(), 5U);
}

TEST(HostilePositions, MissingKeyInAJsonSampleNamesItsLine) {
  const ParseError error = refusal(
      "[\n{\"t\":0,\"mx\":1,\"my\":0},\n{\"t\":1,\"mx\":0,\"my\":1},\n{\"t\":2,\"mx\":-1},\n"
      "{\"t\":3,\"mx\":0,\"my\":-1},\n{\"t\":4,\"mx\":1,\"my\":0}\n]\n");
  EXPECT_EQ(error.kind, Kind::RaggedRow);
  EXPECT_EQ(error.line, 4U);
  EXPECT_EQ(error.column, 1U);
  EXPECT_EQ(error.column_name, "my");
}

TEST(HostilePositions, JsonDocumentThatIsAScalarNamesWhereItStarts) {
  ParseOptions options;
  options.format = LogFormat::Json;
  const ParseError error = refusal("  42\n", options);
  EXPECT_EQ(error.kind, Kind::BadJson);
  EXPECT_EQ(error.line, 1U);
  EXPECT_EQ(error.column, 3U);
}

TEST(HostilePositions, SamplesMemberOfTheWrongTypeNamesWhereItStarts) {
  const ParseError error = refusal("{\n  \"samples\": true\n}\n");
  EXPECT_EQ(error.kind, Kind::BadJson);
  EXPECT_EQ(error.line, 2U);
  EXPECT_EQ(error.column, 14U);
}

}  // namespace
}  // namespace swinglab::ingest
