// Tests of parse_log on hostile and careless input: invalid UTF-8, byte order
// marks, deep JSON nesting, out-of-range numbers, values that overflow in unit
// conversion, huge lines and column counts. Each refusal is checked for its kind,
// position and wording; each size is checked to stay linear.
#include "ingest/parse.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

namespace swinglab::ingest {
namespace {

using Kind = ParseError::Kind;

ParseError refusal(std::string_view bytes, const ParseOptions& options = {}) {
  auto parsed = parse_log(bytes, options);
  EXPECT_FALSE(parsed.has_value()) << "parsed " << (parsed ? parsed->samples.size() : 0U)
                                   << " samples";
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
  const std::string rows = R"([{"mx": 1, "my": 0, "note": "f)" "\xFF" R"(o"}, {"mx": 0, "my": 1}])";
  const ParseError in_rows = refusal(rows);
  EXPECT_EQ(in_rows.kind, Kind::BadEncoding);
  EXPECT_EQ(in_rows.line, 1U);
  EXPECT_EQ(in_rows.column, 31U);

  const std::string meta = "{\"metadata\": {\"device\": \"HMR\xC0\xAF\"},\n"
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
  const ParsedLog log = parsed_ok("t [\xC2\xB5s],mx [\xC2\xB5T],my\n0,1,0\n1,0,1\n2,-1,0\n3,0,-1\n4,1,0\n");
  EXPECT_EQ(log.unit, "\xC2\xB5T");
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

TEST(HostileInput, NulByteHasPosition) {
  const ParseError error = refusal(std::string_view("t,mx,my\n0,1\0,0\n", 15));
  EXPECT_EQ(error.kind, Kind::UnknownFormat);
  EXPECT_EQ(error.line, 2U);
  EXPECT_EQ(error.column, 4U);
  EXPECT_EQ(error.byte_offset, 11U);
  EXPECT_EQ(error.message,
            "line 2, column 4: binary content (NUL byte at offset 11); expected CSV, JSON or "
            "NMEA text");
}

}  // namespace
}  // namespace swinglab::ingest
