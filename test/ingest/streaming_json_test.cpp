// The JSON parser read through the chunk reader: every form and refusal the
// same in memory and streamed at any read size (positions included, across
// read edges and for tokens longer than a chunk), and a large document read a
// few chunks at a time. Binary values (nlohmann's binary event) come only from
// the binary formats, never from JSON text, so no test can reach them.
#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <vector>

#include "ingest/parse.hpp"
#include "test/ingest/chunked_source.hpp"

namespace swinglab::ingest {
namespace {

using Kind = ParseError::Kind;
using testing::ChunkedSource;
using testing::expect_stream_matches;
using testing::FailingSource;
using testing::GeneratedSource;

// Read steps and window chunks of the generated documents: the default chunk.
constexpr std::size_t kMiB = std::size_t{1} << 20U;
// A fault near the start is found within the first chunks, whatever follows.
constexpr std::size_t kFewChunks = 4 * kMiB;

ParsedLog parsed_alike(std::string_view bytes, const ParseOptions& options = {}) {
  expect_stream_matches(bytes, options);
  auto parsed = parse_log(bytes, options);
  EXPECT_TRUE(parsed.has_value()) << (parsed ? "" : parsed.error().message);
  return parsed ? std::move(*parsed) : ParsedLog{};
}

ParseError refused_alike(std::string_view bytes, const ParseOptions& options = {}) {
  expect_stream_matches(bytes, options);
  auto parsed = parse_log(bytes, options);
  EXPECT_FALSE(parsed.has_value()) << "parsed " << (parsed ? parsed->samples.size() : 0U) << " samples";
  return parsed ? ParseError{Kind::Empty, "parsed", 0, 0, {}, {}} : parsed.error();
}

// A generated body, then the closing brackets that GeneratedSource cannot write.
class ClosedSource final : public ByteSource {
 public:
  ClosedSource(GeneratedSource& body, std::string tail) : body_(body), tail_(std::move(tail)) {}
  std::expected<std::size_t, std::string> read(std::span<char> out) override {
    if (!body_done_) {
      std::expected<std::size_t, std::string> got = body_.read(out);
      if (!got || *got > 0) return got;
      body_done_ = true;
    }
    const std::size_t n = std::min(out.size(), tail_.size() - given_);
    std::copy_n(tail_.data() + given_, n, out.data());
    given_ += n;
    return n;
  }

 private:
  GeneratedSource& body_;
  std::string tail_;
  bool body_done_ = false;
  std::size_t given_ = 0;
};

// ---- the forms ------------------------------------------------------------

TEST(StreamingJson, RowsFormParsesAlikeWithItsValues) {
  const ParsedLog log = parsed_alike(
      "[\n  {\"t\": 0, \"mx\": 10.5, \"my\": -3, \"heading\": 0},\n"
      "  {\"t\": 0.5, \"mx\": 11, \"my\": -2.5, \"heading\": 90},\n"
      "  {\"t\": 1, \"mx\": 12, \"my\": -2, \"heading\": 180},\n"
      "  {\"t\": 1.5, \"mx\": 13, \"my\": -1.5, \"heading\": 270},\n"
      "  {\"t\": 2, \"mx\": 14, \"my\": -1, \"heading\": 360, \"comment\": \"last\"}\n]\n");
  EXPECT_EQ(log.format, LogFormat::Json);
  EXPECT_EQ(log.samples[Channel::mx], (std::vector<double>{10.5, 11, 12, 13, 14}));
  EXPECT_EQ(log.samples[Channel::t], (std::vector<double>{0, 0.5, 1, 1.5, 2}));
  EXPECT_EQ(log.samples[Channel::heading_ref][4], 360.0);
  EXPECT_EQ(log.source_columns, (std::vector<std::string>{"t", "mx", "my", "heading"}));
}

TEST(StreamingJson, ColumnsFormParsesAlikeWithItsValues) {
  const ParsedLog log = parsed_alike(
      "{\"samples\": {\n  \"time_ms\": [0, 100, 200, 300, 400],\n  \"mag_x\": [1, 2, 3, 4, 5],\n"
      "  \"mag_y\": [5, 4, 3, 2, 1],\n  \"note\": [\"a\", \"b\", \"c\", \"d\", \"e\"]}}");
  EXPECT_EQ(log.samples[Channel::t], (std::vector<double>{0, 0.1, 0.2, 0.3, 0.4}));
  EXPECT_EQ(log.samples[Channel::my], (std::vector<double>{5, 4, 3, 2, 1}));
  EXPECT_EQ(log.source_columns.size(), 4U);
}

TEST(StreamingJson, MetadataOfEveryTypeKeepsItsText) {
  // The nested value is longer than the 4096-byte window chunk.
  const std::string axes = "[" + std::string(6000, ' ') + "1, 2]";
  const std::string bytes =
      "{\"metadata\": {\"device\": \"HMR\\\"3000\\\\\", \"rate\": 5.0, \"ok\": true, \"none\": null,\n"
      "  \"nested\": {\"name\": \"x\", \"axes\": " +
      axes +
      "}},\n"
      " \"unit\": \"mG\", \"run\": 3, \"samples\": {\"mx\": [1, 0, -1, 0, 1], \"my\": [0, 1, 0, -1, 0]}}";
  const ParsedLog log = parsed_alike(bytes);
  EXPECT_EQ(log.metadata.at("device"), "HMR\"3000\\");
  EXPECT_EQ(log.metadata.at("rate"), "5.0");
  EXPECT_EQ(log.metadata.at("ok"), "true");
  EXPECT_EQ(log.metadata.at("none"), "null");
  EXPECT_EQ(log.metadata.at("nested"), "{\"name\": \"x\", \"axes\": " + axes + "}");
  EXPECT_EQ(log.metadata.count("unit"), 0U);  // beside "samples", not metadata

  const ParsedLog top = parsed_alike(
      "{\"mx\": [1, 0, -1, 0, 1], \"my\": [0, 1, 0, -1, 0], \"unit\": \"mG\", "
      "\"gain\": [" +
      std::string(5000, ' ') + "]\n, \"extra\": {\"a\": [1, {\"b\": 2}]}}");
  EXPECT_EQ(top.unit, "mG");
  EXPECT_EQ(top.metadata.at("extra"), "{\"a\": [1, {\"b\": 2}]}");
}

TEST(StreamingJson, QuotedNumbersAreReadAlike) {
  const ParsedLog rows = parsed_alike(
      R"([{"mx": "1.5", "my": " -2 "}, {"mx": "+3", "my": "4e1"}, {"mx": 5, "my": "6"},
          {"mx": "7", "my": 8}, {"mx": "9.25", "my": "-0"}])");
  EXPECT_EQ(rows.samples[Channel::mx], (std::vector<double>{1.5, 3, 5, 7, 9.25}));
  EXPECT_EQ(rows.samples[Channel::my], (std::vector<double>{-2, 40, 6, 8, -0.0}));
  const ParsedLog columns = parsed_alike(R"({"mx": ["1", "2", 3, "4", "5"], "my": [0, "1e0", 0, "-1", 0]})");
  EXPECT_EQ(columns.samples[Channel::my], (std::vector<double>{0, 1, 0, -1, 0}));
}

// ---- the refusals ---------------------------------------------------------

TEST(StreamingJson, SyntaxErrorsAreRefusedAlike) {
  const ParseError comma = refused_alike("[{\"mx\": 1, \"my\": 2},\n  , {\"mx\": 1}]");
  EXPECT_EQ(comma.kind, Kind::BadJson);
  EXPECT_EQ(comma.line, 2U);
  EXPECT_EQ(comma.column, 3U);
  EXPECT_EQ(comma.message.substr(0, 38), "line 2, column 3: invalid JSON: syntax");
  EXPECT_EQ(refused_alike("[{\"mx\": 1, \"my\": 2}] x").kind, Kind::BadJson);
  EXPECT_EQ(refused_alike("[{\"mx\": 1, \"my\": \"2").kind, Kind::BadJson);
  EXPECT_EQ(refused_alike("{\"mx\": [1, tru], \"my\": [1, 2]}").kind, Kind::BadJson);
  // After a number nlohmann has read one byte more; "002" is refused at its second '0'.
  const ParseError lookahead = refused_alike("{\"mx\": [2, 3],\n \"my\":\n[1.000000000000,002,1e400]}");
  EXPECT_EQ(lookahead.kind, Kind::BadJson);
  EXPECT_EQ(lookahead.line, 3U);
  EXPECT_EQ(lookahead.column, 18U);
  EXPECT_EQ(lookahead.byte_offset, 39U);
}

TEST(StreamingJson, BadValuesAreRefusedAlike) {
  const std::string rows = "[{\"mx\": 1, \"my\": 2},\n {\"mx\": true, \"my\": 2}]";
  const ParseError literal = refused_alike(rows);
  EXPECT_EQ(literal.kind, Kind::NotANumber);
  EXPECT_EQ(literal.byte_offset, rows.find("true"));
  EXPECT_EQ(literal.message, "line 2, column 9: samples[1], key \"mx\": true is not a number");
  EXPECT_EQ(refused_alike("[{\"mx\": null, \"my\": 2}]").kind, Kind::NotANumber);
  EXPECT_EQ(refused_alike("[{\"mx\": \"nan\", \"my\": 2}]").kind, Kind::NonFinite);
  // A container as a value, longer than the window chunk: quoted in part.
  std::string array = "[";
  for (int i = 0; i < 3000; ++i) array += "12, ";
  const ParseError nested = refused_alike("[{\"my\": 1,\n \"mx\": " + array + "3]}]");
  EXPECT_EQ(nested.kind, Kind::NotANumber);
  EXPECT_EQ(nested.message, "line 2, column 8: samples[0], key \"mx\": " + array.substr(0, 64) +
                                "\xE2\x80\xA6 is not a number");
  const ParseError column = refused_alike("{\"mx\": [1, 2, \"x\\\"y\"],\n \"my\": [1, 2, 3]}");
  EXPECT_EQ(column.kind, Kind::NotANumber);
  EXPECT_EQ(column.line, 1U);
  EXPECT_EQ(column.column, 15U);
  EXPECT_EQ(column.message, "line 1, column 15: samples[2], key \"mx\": \"x\\\"y\" is not a number");
  const ParseError object = refused_alike("[{\"mx\": 1, \"my\": 2}, [1, 2]]");
  EXPECT_EQ(object.kind, Kind::BadJson);
  EXPECT_EQ(object.message, "line 1, column 22: samples[1] is not an object");
}

TEST(StreamingJson, MissingKeyAndRaggedColumnsAreRefusedAlike) {
  const ParseError missing = refused_alike("[{\"mx\": 1, \"my\": 2},\n  {\"mx\": 3}]");
  EXPECT_EQ(missing.kind, Kind::RaggedRow);
  EXPECT_EQ(missing.line, 2U);
  EXPECT_EQ(missing.column, 3U);
  EXPECT_EQ(missing.column_name, "my");
  const ParseError ragged = refused_alike("{\"mx\": [1, 2, 3, 4, 5], \"my\": [1, 2, 3, 4]}");
  EXPECT_EQ(ragged.kind, Kind::RaggedRow);
  EXPECT_EQ(ragged.message, "column \"my\" has 4 values where \"mx\" has 5");
  EXPECT_EQ(refused_alike("{\"mx\": [], \"my\": []}").kind, Kind::Empty);
  EXPECT_EQ(refused_alike("[{\"mx\": 1, \"x\": 2, \"my\": 3}]").kind, Kind::DuplicateColumn);
  EXPECT_EQ(refused_alike("[{\"a\": 1, \"b\": 2}]").kind, Kind::MissingColumns);
}

TEST(StreamingJson, NestingDeeperThan64IsRefusedAlike) {
  const ParseError error = refused_alike("[{\"t\":0,\"mx\":" + std::string(50'000, '[') +
                                         std::string(50'000, ']') + ",\"my\":1}]");
  EXPECT_EQ(error.kind, Kind::BadJson);
  EXPECT_EQ(error.message, "line 1, column 76: JSON nested deeper than 64 levels");
  const ParseError lines = refused_alike("{\"metadata\": {\"a\":\n" + std::string(70, '[') +
                                         std::string(70, ']') + "}, \"samples\": []}");
  EXPECT_EQ(lines.line, 2U);
  EXPECT_EQ(lines.column, 63U);
}

TEST(StreamingJson, NumbersOutOfRangeAreRefusedAlike) {
  const ParseError rows = refused_alike("[{\"t\":0,\"mx\":1e400,\"my\":1}]");
  EXPECT_EQ(rows.kind, Kind::NonFinite);
  EXPECT_EQ(rows.message, "line 1, column 14: number 1e400 is outside the range of a double (key \"mx\")");
  const ParseError columns = refused_alike("{\"mx\": [1, 0, -1, 0, 1],\n \"my\": [0, 1, -1e999, -1, 0]}");
  EXPECT_EQ(columns.kind, Kind::NonFinite);
  EXPECT_EQ(columns.line, 2U);
  EXPECT_EQ(columns.column, 15U);
  EXPECT_EQ(columns.column_name, "my");
}

TEST(StreamingJson, ValuesRefusedAtTheEndKeepTheirPositions) {
  // Found only once the columns are bound: a conversion that overflows, time
  // going backwards (from a value after a drop that rounding does not hide).
  const std::string overflow =
      "{\"mx\": [1, 0, -1, 0, 1], \"my\": [0, 1, 0, -1, 0],\n"
      " \"heading_rad\": [0, 1e300, 2, 3e307, 4]}";
  const ParseError degrees = refused_alike(overflow);
  EXPECT_EQ(degrees.kind, Kind::NonFinite);
  EXPECT_EQ(degrees.line, 2U);
  EXPECT_EQ(degrees.column, 31U);
  EXPECT_EQ(degrees.byte_offset, overflow.find("3e307"));
  const std::string backwards =
      "{\"t\": [5, 4.999999999999999, 7, 1, -0],\n \"mx\": [1, 2, 3, 4, 5], "
      "\"my\": [1, 2, 3, 4, 5]}";
  const ParseError time = refused_alike(backwards);
  EXPECT_EQ(time.kind, Kind::TimeBackwards);
  EXPECT_EQ(time.byte_offset, backwards.find("4.99"));
  // 255.8139567136823 to the double below it is a drop that milliseconds hide.
  const std::string hidden =
      "{\"time_ms\": [255.8139567136823, 255.81395671368227, 300,\n 200, 400],\n"
      " \"mx\": [1, 2, 3, 4, 5], \"my\": [1, 2, 3, 4, 5]}";
  const ParseError after_hidden = refused_alike(hidden);
  EXPECT_EQ(after_hidden.kind, Kind::TimeBackwards);
  EXPECT_EQ(after_hidden.message.substr(0, 52), "line 2, column 2: samples[3], key \"time_ms\": time go");
  const ParseError minus_zero = refused_alike(
      "{\"t\": [0, 1, 2, 3,\n   -0],\n \"mx\": [1, 2, 3, 4, 5], "
      "\"my\": [1, 2, 3, 4, 5]}");
  EXPECT_EQ(minus_zero.kind, Kind::TimeBackwards);
  EXPECT_EQ(minus_zero.line, 2U);
  EXPECT_EQ(minus_zero.column, 4U);  // the '-', where the element starts
  const ParseError rows =
      refused_alike("[{\"t\": 1, \"mx\": 1, \"my\": 0},\n {\"t\": 0.5, \"mx\": 0, \"my\": 1}]");
  EXPECT_EQ(rows.kind, Kind::TimeBackwards);
  EXPECT_EQ(rows.line, 2U);
  EXPECT_EQ(rows.column, 8U);
  const ParseError radians = refused_alike(
      "[{\"mx\": 1, \"my\": 0, \"roll_rad\": 0}, {\"mx\": 0, \"my\": 1, \"roll_rad\": -1e308}]");
  EXPECT_EQ(radians.kind, Kind::NonFinite);
  EXPECT_EQ(radians.column, 68U);
}

TEST(StreamingJson, ShapeRefusalsAreRefusedAlike) {
  EXPECT_EQ(refused_alike("[]").kind, Kind::Empty);
  const ParseError blank = refused_alike("{\"samples\": [\n" + std::string(9000, ' ') + "]}");
  EXPECT_EQ(blank.kind, Kind::Empty);
  EXPECT_EQ(blank.message, "line 1, column 13: no samples in the JSON array");
  const ParseError scalar = refused_alike("{\"samples\":\n  12.5}");
  EXPECT_EQ(scalar.message,
            "line 2, column 3: expected an array of samples or an object of columns, found number");
  EXPECT_EQ(refused_alike("{\"metadata\": 3, \"samples\": []}").message,
            "line 1, column 14: \"metadata\" must be an object");
  EXPECT_EQ(refused_alike("{\"metadata\": [], \"samples\": []}").message,
            "line 1, column 14: \"metadata\" must be an object");
  EXPECT_EQ(refused_alike("{\"unit\": \"uT\"}").kind, Kind::BadJson);
  ParseOptions json;
  json.format = LogFormat::Json;
  EXPECT_EQ(refused_alike("  \"text\"", json).message,
            "line 1, column 3: expected an array of samples or an object of columns, found string");
  EXPECT_EQ(refused_alike("[{\"mx\": 1, \"my\": 2}]").kind, Kind::TooFewSamples);
}

TEST(StreamingJson, EscapedStringsAcrossReadEdgesKeepTheirPositions) {
  // Backslash runs of every parity before quotes, at every read edge: the
  // value's start is searched backwards through them.
  std::string rows = "[";
  for (int i = 0; i < 6; ++i) {
    rows += "{\"mx\": 1, \"my\": 2, \"note\": \"a\\\\\\\"b\\\\\", \"e\": \"\\u00e9\\n\\\\\"},\n";
  }
  const ParseError error = refused_alike(rows + "{\"mx\": \"\\\\\\\"q\\\\\", \"my\": 2}]");
  EXPECT_EQ(error.kind, Kind::NotANumber);
  EXPECT_EQ(error.line, 7U);
  EXPECT_EQ(error.column, 8U);
  EXPECT_EQ(error.message, "line 7, column 8: samples[6], key \"mx\": \"\\\\\\\"q\\\\\" is not a number");
  const ParsedLog log = parsed_alike(
      "{\"metadata\": {\"path\": \"C:\\\\logs\\\\\", \"q\": \"\\\"\"},\n"
      "\"samples\": {\"mx\": [1, \"2\", 3, 4, 5], \"my\": [1, 2, 3, 4, 5]}}");
  EXPECT_EQ(log.metadata.at("path"), "C:\\logs\\");
  EXPECT_EQ(log.metadata.at("q"), "\"");
}

TEST(StreamingJson, TokensLongerThanTheChunkAreReadWhole) {
  // Longer than the 4096-byte window chunk of every streamed parse.
  const std::string digits(6000, '1');
  const ParsedLog log =
      parsed_alike("[{\"mx\": 0." + digits + ", \"my\": 1, \"" + std::string(5000, 'k') +
                   "\": 2}, {\"mx\": 2, \"my\": 3, \"" + std::string(5000, 'k') + "\": 2},\n" +
                   std::string(9000, ' ') + "{\"mx\": 3, \"my\": 4, \"" + std::string(5000, 'k') + "\": \"" +
                   std::string(7000, 's') + "\"}," + "{\"mx\": 4, \"my\": 5, \"" + std::string(5000, 'k') +
                   "\": 0}," + "{\"mx\": 5, \"my\": 6, \"" + std::string(5000, 'k') + "\": 0}]");
  EXPECT_DOUBLE_EQ(log.samples[Channel::mx][0], 0.11111111111111111);
  EXPECT_EQ(log.samples[Channel::my][4], 6.0);
  const ParseError huge = refused_alike("[{\"my\": 1, \"mx\":\n 1" + std::string(6000, '0') + "}]");
  EXPECT_EQ(huge.kind, Kind::NonFinite);
  EXPECT_EQ(huge.line, 2U);
  EXPECT_EQ(huge.column, 2U);
  const ParseError text = refused_alike("[{\"my\": 1, \"mx\": \"" + std::string(8000, 'a') + "\"}]");
  EXPECT_EQ(text.kind, Kind::NotANumber);
  EXPECT_EQ(text.column, 18U);
  const ParseError unterminated = refused_alike("[{\"my\": 1, \"mx\": \"" + std::string(8000, 'a'));
  EXPECT_EQ(unterminated.kind, Kind::BadJson);
  EXPECT_LT(unterminated.message.size(), 300U);
}

TEST(StreamingJson, EncodingFaultsInsideTheDocumentAreRefusedAlike) {
  for (const std::string& bad : {std::string("\xFF"), std::string("\xC3("), std::string("\xE2\x82"),
                                 std::string("\xC0\xAF"), std::string(1, '\0')}) {
    SCOPED_TRACE(::testing::PrintToString(bad));
    const std::string in_string =
        "[{\"mx\": 1, \"my\": 2, \"note\": \"ab" + bad + "c\"}, {\"mx\": 1, \"my\": 2}]";
    const ParseError string_error = refused_alike(in_string);
    EXPECT_TRUE(string_error.kind == Kind::BadEncoding || string_error.kind == Kind::UnknownFormat);
    EXPECT_EQ(string_error.byte_offset, in_string.find(bad.substr(0, 1)));
    const std::string outside = "[{\"mx\": 1, \"my\": 2}, " + bad + "]";
    EXPECT_EQ(refused_alike(outside).byte_offset, outside.find(bad.substr(0, 1)));
  }
  expect_stream_matches(
      "[{\"mx\": 1, \"my\": 2, \"note\": \"\xC3\xA9\xE2\x82\xAC\xF0\x9F\x98\x80\"}] \xF0\x9F\x98");
}

TEST(StreamingJson, AFailingSourceMidDocumentIsReadFailed) {
  const std::string rows = "[{\"mx\": 1, \"my\": 2}, {\"mx\": 3, \"my\": 4}, {\"mx\": 5, \"my\": 6}]";
  FailingSource source(rows, 30);
  const auto parsed = parse_log(source, {}, 8);
  ASSERT_FALSE(parsed);
  EXPECT_EQ(parsed.error().kind, Kind::ReadFailed);
  EXPECT_EQ(parsed.error().message, "after 30 bytes: device unplugged");
}

// ---- reading a chunk at a time --------------------------------------------

ParseOptions large_files() {
  ParseOptions options;
  options.max_bytes = std::size_t{1} << 30U;
  return options;
}

TEST(StreamingJson, AFaultNearTheStartOfAHugeRowsDocumentIsFoundInTheFirstChunks) {
  GeneratedSource source(
      "{\"metadata\": {\"device\": \"gen\"}, \"samples\": [{\"mx\": 1, \"my\": 2},\n"
      " {\"mx\": \"bad\", \"my\": 2}",
      ",\n {\"mx\": 1.25, \"my\": -2.5, \"mz\": 40}", 5'500'000);
  ASSERT_GT(source.total(), 190'000'000U);
  const auto parsed = parse_log(source, large_files());
  ASSERT_FALSE(parsed);
  EXPECT_EQ(parsed.error().kind, Kind::NotANumber);
  EXPECT_EQ(parsed.error().message, "line 2, column 9: samples[1], key \"mx\": \"bad\" is not a number");
  EXPECT_LT(source.given(), kFewChunks);
}

TEST(StreamingJson, AFaultNearTheStartOfAHugeColumnsDocumentIsFoundInTheFirstChunks) {
  GeneratedSource overflow("{\"my\": [1, 2, 3],\n \"mx\": [1, 2, 1e400", ", 1.5", 40'000'000);
  ASSERT_GT(overflow.total(), 190'000'000U);
  const auto refused = parse_log(overflow, large_files());
  ASSERT_FALSE(refused);
  EXPECT_EQ(refused.error().kind, Kind::NonFinite);
  EXPECT_EQ(refused.error().line, 2U);
  EXPECT_EQ(refused.error().column, 15U);
  EXPECT_LT(overflow.given(), kFewChunks);

  GeneratedSource syntax("{\"mx\": [1, 2,, 3", ", 1.5", 40'000'000);
  const auto bad = parse_log(syntax, large_files());
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().kind, Kind::BadJson);
  EXPECT_EQ(bad.error().byte_offset, 13U);
  EXPECT_LT(syntax.given(), kFewChunks);

  GeneratedSource encoding("{\"mx\": [1, 2, \"\xFF\"", ", 1.5", 40'000'000);
  const auto bad_byte = parse_log(encoding, large_files());
  ASSERT_FALSE(bad_byte);
  EXPECT_EQ(bad_byte.error().kind, Kind::BadEncoding);
  EXPECT_EQ(bad_byte.error().byte_offset, 15U);
  EXPECT_LT(encoding.given(), kFewChunks);
}

TEST(StreamingJson, AHugeDocumentPastTheLimitIsTooLargeOnceRead) {
  GeneratedSource source("[{\"mx\": 1, \"my\": 2}", ", {\"mx\": 1, \"my\": 2}", 10'000'000);
  ParseOptions options;
  options.max_bytes = 8 * kMiB;
  const auto parsed = parse_log(source, options);
  ASSERT_FALSE(parsed);
  EXPECT_EQ(parsed.error().kind, Kind::TooLarge);
  EXPECT_LE(source.given(), options.max_bytes + kMiB);
}

TEST(StreamingJson, AThirtyMegabyteRowsDocumentIsReadWhole) {
  constexpr std::size_t kRows = 800'000;
  GeneratedSource body(
      "{\"metadata\": {\"device\": \"gen\", \"rate\": 50},\n \"samples\": [{\"t\": 0, \"mx\": 0.5, \"my\": "
      "7}",
      ",\n  {\"t\": 1, \"mx\": 1.5, \"my\": -2.25}", kRows);
  ASSERT_GT(body.total(), 28'000'000U);
  ClosedSource source(body, ",\n  {\"t\": 2, \"mx\": -4, \"my\": 3}]}\n");
  const auto parsed = parse_log(source, large_files());
  ASSERT_TRUE(parsed) << parsed.error().message;
  EXPECT_EQ(parsed->samples.size(), kRows + 2);
  EXPECT_EQ(parsed->samples[Channel::mx].front(), 0.5);
  EXPECT_EQ(parsed->samples[Channel::mx][kRows / 2], 1.5);
  EXPECT_EQ(parsed->samples[Channel::my][kRows], -2.25);
  EXPECT_EQ(parsed->samples[Channel::mx].back(), -4.0);
  EXPECT_EQ(parsed->samples[Channel::t].back(), 2.0);
  EXPECT_EQ(parsed->metadata.at("rate"), "50");
  EXPECT_EQ(body.given(), body.total());
}

TEST(StreamingJson, AnEncodingFaultMetByARefillLeavesNoPointerIntoTheOldWindow) {
  // Found by fuzz_json and fuzz_parse: the refill that met the bad bytes
  // moved the window, and the number token before it was then searched for
  // in the old one. Read sizes 25 and 33 are the harnesses' own for these.
  const std::string columns = std::string("{\"mx\": [1, 2, 3, 4,-5], \"my\": [1, 2, 3 3, 4,-\x01""5], \"my\": [1, , 4]") + std::string(80, '\xFF') + "}\n";
  const std::string rows = "[\n  {\"t\": 0, \"mx\": 10.5, \"my\": -3, \"heading\": 0},\n  {\"t\": \xB0"".5, \"mx\": 11, \"my\": -2.5, \"heading\": 90},\n  {(\"t\": 1, \"mx\": 12, \"my\": \"heading\": 270},\n  { t\": 2, \"mx\": 14, \"my\": -1, \"heading\xB6""\": 360, \"comment\": \"last\"}\n]\n";
  // Two faults each: which one a read meets first depends on the chunk, so
  // each read must be refused for one of them, at its offset.
  struct Case {
    const std::string& bytes;
    std::size_t syntax_offset;    // nlohmann's error
    std::size_t encoding_offset;  // the first bad byte
  };
  for (const Case& c : {Case{columns, 39, 64}, Case{rows, 58, 58}}) {
    for (const std::size_t step : {1, 8, 25, 33, 35, 64, 4096}) {
      ChunkedSource source(c.bytes, step);
      const auto refused = parse_log(source, {}, step);
      ASSERT_FALSE(refused) << step;
      const ParseError& error = refused.error();
      if (error.kind == Kind::BadJson) {
        EXPECT_EQ(error.byte_offset, c.syntax_offset) << step << ": " << error.message;
      } else {
        EXPECT_EQ(error.kind, Kind::BadEncoding) << step << ": " << error.message;
        EXPECT_EQ(error.byte_offset, c.encoding_offset) << step << ": " << error.message;
      }
    }
  }
}

}  // namespace
}  // namespace swinglab::ingest
