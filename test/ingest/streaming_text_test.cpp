// The delimited and NMEA parsers read through the chunked reader: every case
// gives the same log or refusal in memory and streamed at any read size, a
// fault in the first lines of a huge source is refused after a few chunks,
// and a large log is read with a window of about two chunks.
#include "ingest/parse.hpp"
#include "test/ingest/chunked_source.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <span>
#include <string>
#include <vector>

namespace swinglab::ingest {
namespace {

using Kind = ParseError::Kind;
using Values = std::vector<double>;
using testing::ChunkedSource;
using testing::expect_stream_matches;
using testing::GeneratedSource;

// Read sizes that put every byte of a short log on a chunk edge, and ones
// around the 4096-byte window chunk of expect_stream_matches.
constexpr std::initializer_list<std::size_t> kEdgeSteps = {1, 2, 3, 7, 64, 4093, 4095, 4096, 4097};

// The in-memory parse, after checking that the streamed ones match it.
std::expected<ParsedLog, ParseError> parse_both(std::string_view bytes, const ParseOptions& options = {},
                                                std::initializer_list<std::size_t> steps = kEdgeSteps) {
  expect_stream_matches(bytes, options, steps);
  return parse_log(bytes, options);
}

// The message of the first warning with that code, empty if there is none.
std::string warning(const ParsedLog& log, std::string_view code) {
  for (const ParseWarning& each : log.warnings) {
    if (each.code == code) return each.message;
  }
  return {};
}

bool has_warning(const ParsedLog& log, std::string_view code) { return !warning(log, code).empty(); }

// "$body*HH" with the body's checksum.
std::string sentence(std::string_view body) {
  unsigned checksum = 0;
  for (const char c : body) checksum ^= static_cast<unsigned char>(c);
  char hex[3];
  std::snprintf(hex, sizeof hex, "%02X", checksum);
  return "$" + std::string(body) + "*" + hex;
}

std::string xdr(double mx, double my) {
  return sentence("HCXDR,G," + std::to_string(mx) + ",,MAGX,G," + std::to_string(my) + ",,MAGY");
}

// Forwards to another source and keeps the largest read asked of it: the
// reader asks for the free part of its window, so this bounds the window.
class WindowWatch final : public ByteSource {
 public:
  explicit WindowWatch(ByteSource& inner) : inner_(inner) {}
  std::expected<std::size_t, std::string> read(std::span<char> out) override {
    largest_ = std::max(largest_, out.size());
    return inner_.read(out);
  }
  std::size_t largest() const { return largest_; }

 private:
  ByteSource& inner_;
  std::size_t largest_ = 0;
};

// A refusal from the first lines must come before this much is read: a few
// chunks of the default size, against a source of hundreds of megabytes.
constexpr std::size_t kFewChunks = 4 * kDefaultChunkBytes;
// The window a line-by-line parse needs for short lines: the chunk, and the
// chunk again for the line cut by its end.
constexpr std::size_t kTwoChunks = 2 * kDefaultChunkBytes;
constexpr std::size_t kHugeBytes = 200U * 1000U * 1000U;
constexpr std::size_t kLargeBytes = 30U * 1000U * 1000U;

TEST(StreamingCsv, PreambleAndCommentMetadata) {
  const std::string csv =
      "# logger: QMC5883L\n# unit = mG\nFs,50.00\nInitialization time,60\nmx,my,mz\n"
      "6242,980,3872\n6267,945,3860\n6250,950,3870\n6240,960,3865\n6230,970,3861\n";
  const auto parsed = parse_both(csv);
  ASSERT_TRUE(parsed) << parsed.error().message;
  EXPECT_EQ(parsed->metadata.at("logger"), "QMC5883L");
  EXPECT_EQ(parsed->metadata.at("fs"), "50.00");
  EXPECT_EQ(parsed->unit, "mG");
  EXPECT_EQ(parsed->skipped_lines, 2U);
  EXPECT_EQ(parsed->samples[Channel::mx], (Values{6242, 6267, 6250, 6240, 6230}));
  EXPECT_EQ(parsed->samples[Channel::t], (Values{0.0, 1 / 50.0, 2 / 50.0, 3 / 50.0, 4 / 50.0}));
  ASSERT_GE(parsed->warnings.size(), 2U);
  EXPECT_EQ(parsed->warnings[0].code, "preamble_line");
  EXPECT_EQ(parsed->warnings[0].line, 3U);
  EXPECT_EQ(parsed->warnings[1].line, 4U);
  EXPECT_TRUE(has_warning(*parsed, "time_from_sample_rate"));
}

TEST(StreamingCsv, SeventeenLinesWithoutAHeaderAreRefusedAtTheFirst) {
  std::string csv = "a,b\n";
  for (int i = 0; i < 20; ++i) csv += "1,2\n";
  const auto parsed = parse_both(csv);
  ASSERT_FALSE(parsed);
  EXPECT_EQ(parsed.error().kind, Kind::MissingColumns);
  EXPECT_EQ(parsed.error().line, 1U);
}

TEST(StreamingCsv, HeaderlessWithAPositionalMapping) {
  ParseOptions options;
  options.column_mapping = {{"mx", "1"}, {"my", "2"}};
  const auto parsed = parse_both("1.5,2.5,7\n2,3,8\n3,4,9\n4,5,10\n5,6,11\n", options);
  ASSERT_TRUE(parsed) << parsed.error().message;
  EXPECT_EQ(parsed->source_columns, (std::vector<std::string>{"1", "2", "3"}));
  EXPECT_EQ(parsed->samples[Channel::mx], (Values{1.5, 2, 3, 4, 5}));
  EXPECT_EQ(parsed->samples[Channel::my], (Values{2.5, 3, 4, 5, 6}));
  ASSERT_EQ(parsed->extra_columns.size(), 1U);
  EXPECT_EQ(parsed->extra_columns[0].name, "3");
  EXPECT_EQ(parsed->extra_columns[0].values, (Values{7, 8, 9, 10, 11}));
  EXPECT_EQ(parsed->warnings.at(0).code, "no_header");
}

TEST(StreamingCsv, DecimalCommas) {
  const auto parsed = parse_both("t;mx;my\n0,00;1,5;-2,25\n0,10;2,5;-3,25\n0,20;3;-4\n0,30;4;-5\n0,40;5;-6\n");
  ASSERT_TRUE(parsed) << parsed.error().message;
  EXPECT_EQ(parsed->samples[Channel::t], (Values{0.0, 0.1, 0.2, 0.3, 0.4}));
  EXPECT_EQ(parsed->samples[Channel::mx], (Values{1.5, 2.5, 3, 4, 5}));
  EXPECT_EQ(parsed->samples[Channel::my], (Values{-2.25, -3.25, -4, -5, -6}));
}

TEST(StreamingCsv, CalendarTimestamps) {
  std::string csv = "time,mx,my\n";
  for (const char* stamp : {"00.00", "00.25", "00.50", "00.75", "01.00", "01.25"}) {
    csv += "2024-05-01 12:00:" + std::string(stamp) + ",1,2\n";
  }
  const auto parsed = parse_both(csv);
  ASSERT_TRUE(parsed) << parsed.error().message;
  EXPECT_EQ(parsed->samples[Channel::t], (Values{0.0, 0.25, 0.5, 0.75, 1.0, 1.25}));
  EXPECT_EQ(parsed->metadata.at("start_time"), "2024-05-01 12:00:00.00");
  EXPECT_TRUE(has_warning(*parsed, "time_from_timestamps"));

  const auto refused = parse_both(csv + "12:00:01.50,1,2\n");
  ASSERT_FALSE(refused);
  EXPECT_EQ(refused.error().kind, Kind::NotANumber);
  EXPECT_EQ(refused.error().line, 8U);
  EXPECT_EQ(refused.error().column, 1U);
  EXPECT_EQ(refused.error().message,
            "line 8, column \"time\": \"12:00:01.50\" is not a timestamp like the first one "
            "(YYYY-MM-DD HH:MM:SS[.fff][Z|+hh:mm])");
}

TEST(StreamingCsv, TimeGoingBackwardsQuotesThePreviousCellFromAnEarlierChunk) {
  // The previous row's cell lies chunks behind the current one: padding rows
  // carry a long extra column.
  const std::string pad(300, '7');
  std::string csv = "t,mx,my,note\n";
  for (int i = 0; i < 6; ++i) csv += std::to_string(i) + ".5,1,2," + pad + "\n";
  csv += "  5.75 ,1,2," + pad + "\n" + std::string(5000, ' ') + "\n5.25,1,2,3\n";
  const auto parsed = parse_both(csv);
  ASSERT_FALSE(parsed);
  EXPECT_EQ(parsed.error().kind, Kind::TimeBackwards);
  EXPECT_EQ(parsed.error().line, 10U);
  EXPECT_EQ(parsed.error().column, 1U);
  EXPECT_EQ(parsed.error().column_name, "t");
  EXPECT_EQ(parsed.error().message, "line 10, column \"t\": time goes backwards from \"5.75\" (line 8) to \"5.25\"");
}

TEST(StreamingCsv, RaggedRows) {
  const auto parsed = parse_both("mx,my,mz\n1,2,3\n4,5,6\n7,8\n9,10,11\n");
  ASSERT_FALSE(parsed);
  EXPECT_EQ(parsed.error().kind, Kind::RaggedRow);
  EXPECT_EQ(parsed.error().line, 4U);
  EXPECT_EQ(parsed.error().column, 3U);
  EXPECT_EQ(parsed.error().message, "line 4: 2 fields where the header has 3");
}

TEST(StreamingCsv, ANumberOnTheChunkEdge) {
  std::string csv = "mx,my\n1,2\n3,4\n5,6\n7,8\n9,10\n";
  // Comment filler so that the next line starts 4 bytes before the 4096-byte
  // chunk edge: its second cell straddles it.
  constexpr std::size_t kEdge = 4096;
  csv += "#" + std::string(kEdge - 4 - csv.size() - 2, 'x') + "\n";
  ASSERT_EQ(csv.size(), kEdge - 4);
  const auto bad = parse_both(csv + "1,1.2.3\n11,12\n");
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().kind, Kind::NotANumber);
  EXPECT_EQ(bad.error().line, 8U);
  EXPECT_EQ(bad.error().column, 2U);
  EXPECT_EQ(bad.error().column_name, "my");
  EXPECT_EQ(bad.error().message, "line 8, column \"my\": \"1.2.3\" is not a number");

  const auto good = parse_both(csv + "1,1234.5\n");
  ASSERT_TRUE(good) << good.error().message;
  EXPECT_EQ(good->samples[Channel::my], (Values{2, 4, 6, 8, 10, 1234.5}));
}

TEST(StreamingCsv, CrlfLineEnds) {
  const std::string csv = "t,mx,my\r\n0,1,2\r\n1,3,4\r\n\r\n2,5,6\r\n3,7,8\r\n4,9,10\r\n";
  const auto parsed = parse_both(csv);
  ASSERT_TRUE(parsed) << parsed.error().message;
  EXPECT_EQ(parsed->samples[Channel::t], (Values{0, 1, 2, 3, 4}));
  EXPECT_EQ(parsed->samples[Channel::my], (Values{2, 4, 6, 8, 10}));
  EXPECT_EQ(parsed->skipped_lines, 1U);

  const auto refused = parse_both(csv + "5,11,x\r\n");
  ASSERT_FALSE(refused);
  EXPECT_EQ(refused.error().message, "line 8, column \"my\": \"x\" is not a number");
}

TEST(StreamingCsv, LinesLongerThanTheChunk) {
  // 2000 columns of which the last two are mx and my: every line is longer
  // than the 4096-byte chunk, and so is the comment before the header.
  constexpr int kColumns = 2000;
  std::string csv = "# " + std::string(10000, 'c') + "\n";
  for (int i = 0; i < kColumns - 2; ++i) csv += "c" + std::to_string(i) + ",";
  csv += "mx,my\n";
  for (int row = 0; row < 6; ++row) {
    for (int i = 0; i < kColumns - 2; ++i) csv += std::to_string(row * 10000 + i) + ",";
    csv += std::to_string(row) + ".5," + std::to_string(-row) + "\n";
  }
  const auto parsed = parse_both(csv, {}, {7, 4093, 4096});
  ASSERT_TRUE(parsed) << parsed.error().message;
  EXPECT_EQ(parsed->samples[Channel::mx], (Values{0.5, 1.5, 2.5, 3.5, 4.5, 5.5}));
  EXPECT_EQ(parsed->samples[Channel::my], (Values{0, -1, -2, -3, -4, -5}));
  ASSERT_EQ(parsed->extra_columns.size(), 256U);
  EXPECT_EQ(parsed->extra_columns[255].name, "c255");
  EXPECT_EQ(parsed->extra_columns[255].values, (Values{255, 10255, 20255, 30255, 40255, 50255}));
  EXPECT_TRUE(has_warning(*parsed, "extra_columns_capped"));
}

TEST(StreamingNmea, BadChecksumsAreWarningsAndTheRestIsRead) {
  std::string nmea = sentence("PTNTHPR,85.9,N,-0.9,N,0.7,N") + "\n";
  for (int i = 0; i < 6; ++i) nmea += xdr(100 + i, -50 - i) + "\n";
  std::string bad = xdr(1, 1);
  bad.replace(bad.size() - 2, 2, "00");
  nmea += bad + "\n" + bad + "\r\n";
  const auto parsed = parse_both(nmea);
  ASSERT_TRUE(parsed) << parsed.error().message;
  EXPECT_EQ(parsed->bad_sentences, 2U);
  EXPECT_EQ(parsed->samples[Channel::mx], (Values{100, 101, 102, 103, 104, 105}));
  EXPECT_EQ(parsed->samples[Channel::pitch], (Values(6, -0.9)));
  ASSERT_GE(parsed->warnings.size(), 2U);
  EXPECT_EQ(parsed->warnings[0].code, "nmea_checksum");
  EXPECT_EQ(parsed->warnings[0].line, 8U);
  EXPECT_TRUE(parsed->warnings[0].message.starts_with("line 8: checksum mismatch: computed ")) << parsed->warnings[0].message;
  EXPECT_TRUE(parsed->warnings[0].message.ends_with(", stated 00")) << parsed->warnings[0].message;
  EXPECT_EQ(parsed->warnings[1].line, 9U);
}

TEST(StreamingNmea, TimestampsBeforeTheDollar) {
  std::string nmea = "12.00 " + sentence("PTNTHPR,85.9,N,-0.9,N,0.7,N") + "\n";
  nmea += "12.50 " + xdr(1, 2) + "\n12.60," + xdr(3, 4) + "\n 12.70 , " + xdr(5, 6) + "\n";
  nmea += "12.80 " + xdr(7, 8) + "\n12.90 " + xdr(9, 10) + "\n";
  const auto parsed = parse_both(nmea);
  ASSERT_TRUE(parsed) << parsed.error().message;
  EXPECT_EQ(parsed->samples[Channel::t], (Values{12.5, 12.6, 12.7, 12.8, 12.9}));
  EXPECT_EQ(parsed->samples[Channel::my], (Values{2, 4, 6, 8, 10}));

  const auto back = parse_both(nmea + "12.85 " + xdr(11, 12) + "\n");
  ASSERT_FALSE(back);
  EXPECT_EQ(back.error().kind, Kind::TimeBackwards);
  EXPECT_EQ(back.error().line, 7U);
  EXPECT_EQ(back.error().message, "line 7, column \"t\": time goes backwards from \"12.90\" (line 6) to \"12.85\"");

  // Some samples without a timestamp: time is not used, the step back is no fault.
  const auto partial = parse_both(nmea + "12.85 " + xdr(11, 12) + "\n" + xdr(13, 14) + "\n");
  ASSERT_TRUE(partial) << partial.error().message;
  EXPECT_TRUE(partial->samples[Channel::t].empty());
  EXPECT_TRUE(has_warning(*partial, "time_partial"));
}

TEST(StreamingNmea, NoAttitudeBeforeTheFirstSample) {
  // Three samples before any pitch and roll, the third of them a step back in
  // time: they are dropped, and the step with them.
  std::string nmea = "1.0 " + xdr(1, 1) + "\n2.0 " + xdr(2, 2) + "\n0.5 " + xdr(3, 3) + "\n";
  nmea += "1.5 " + sentence("PTNTHPR,85.9,N,-1.5,N,0.5,N") + "\n";
  for (int i = 0; i < 6; ++i) nmea += std::to_string(3 + i) + " " + xdr(10 + i, 20 + i) + "\n";
  const auto parsed = parse_both(nmea);
  ASSERT_TRUE(parsed) << parsed.error().message;
  EXPECT_EQ(parsed->samples[Channel::mx], (Values{10, 11, 12, 13, 14, 15}));
  EXPECT_EQ(parsed->samples[Channel::t], (Values{3, 4, 5, 6, 7, 8}));
  EXPECT_EQ(parsed->samples[Channel::roll], (Values(6, 0.5)));
  EXPECT_EQ(warning(*parsed, "nmea_no_attitude"), "3 magnetometer sentence(s) before the first pitch/roll were dropped");

  // Without any attitude every sample is kept, and the step back refuses the log.
  std::string unattended;
  for (double t : {1.0, 2.0, 0.5, 3.0, 4.0, 5.0}) unattended += std::to_string(t) + " " + xdr(t, t) + "\n";
  const auto refused = parse_both(unattended);
  ASSERT_FALSE(refused);
  EXPECT_EQ(refused.error().kind, Kind::TimeBackwards);
  EXPECT_EQ(refused.error().line, 3U);
}

TEST(StreamingCsv, ReadsIncrementallyAndRefusesAnEarlyFaultAfterAFewChunks) {
  GeneratedSource source("t,mx,my\n0.0,1,2\n0.1,1,oops\n", "0.2,1,2\n", kHugeBytes / 8);
  ParseOptions options;
  options.max_bytes = source.total();
  const auto parsed = parse_log(source, options);
  ASSERT_FALSE(parsed);
  EXPECT_EQ(parsed.error().kind, Kind::NotANumber);
  EXPECT_EQ(parsed.error().message, "line 3, column \"my\": \"oops\" is not a number");
  EXPECT_LT(source.given(), kFewChunks);

  GeneratedSource headless("a,b\n", "1,2\n", kHugeBytes / 4);
  options.max_bytes = headless.total();
  const auto missing = parse_log(headless, options);
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.error().kind, Kind::MissingColumns);
  EXPECT_LT(headless.given(), kFewChunks);
}

TEST(StreamingCsv, ReadsALargeLogWithAWindowOfTwoChunks) {
  const std::string head = "mx,my,mz,note\n";
  const std::string body = "1.5,-2.25,40,a\n12,13,14,15\n";
  const std::size_t repeat = kLargeBytes / body.size();
  GeneratedSource generated(head, body, repeat);
  WindowWatch source(generated);
  const auto parsed = parse_log(source, {});
  ASSERT_TRUE(parsed) << parsed.error().message;
  EXPECT_EQ(generated.given(), generated.total());
  EXPECT_LE(source.largest(), kTwoChunks);
  ASSERT_EQ(parsed->samples.size(), 2 * repeat);
  EXPECT_EQ(parsed->samples[Channel::mx][0], 1.5);
  EXPECT_EQ(parsed->samples[Channel::my][2 * repeat - 2], -2.25);
  EXPECT_EQ(parsed->samples[Channel::mz][2 * repeat - 1], 14);
  EXPECT_TRUE(parsed->extra_columns.empty());  // "a" is no number

  std::string whole = head;
  for (std::size_t i = 0; i < repeat; ++i) whole += body;
  const auto in_memory = parse_log(whole);
  ASSERT_TRUE(in_memory);
  std::string why;
  EXPECT_TRUE(testing::same_log(*in_memory, *parsed, why)) << why;
}

TEST(StreamingNmea, ReadsIncrementallyAndRefusesAnEarlyFaultAfterAFewChunks) {
  // Every refusal of the NMEA parser itself needs the whole capture (a bad
  // sentence is a warning); what the first lines can hold is a reader's
  // refusal, and it must come as early.
  const std::string line = xdr(100, -50) + "\n";
  GeneratedSource source(line + "\xFF" + line, line, kHugeBytes / line.size());
  ParseOptions options;
  options.max_bytes = source.total();
  const auto parsed = parse_log(source, options);
  ASSERT_FALSE(parsed);
  EXPECT_EQ(parsed.error().kind, Kind::BadEncoding);
  EXPECT_EQ(parsed.error().line, 2U);
  EXPECT_EQ(parsed.error().byte_offset, line.size());
  EXPECT_LT(source.given(), kFewChunks);
}

TEST(StreamingNmea, ReadsALargeLogWithAWindowOfTwoChunks) {
  const std::string head = "# HMR3000\n" + sentence("PTNTHPR,85.9,N,-0.9,N,0.7,N") + "\n";
  const std::string body = "0.10 " + sentence("HCXDR,A,-0.9,D,PITCH,A,0.7,D,ROLL,G,101.5,,MAGX,G,-48.0,,MAGY,G,"
                                              "401.0,,MAGZ,G,415.3,,MAGT") +
                           "\n" + sentence("HCHDG,85.8,0.0,E,0.0,E") + "\n";
  const std::size_t repeat = kLargeBytes / body.size();
  GeneratedSource generated(head, body, repeat);
  WindowWatch source(generated);
  const auto parsed = parse_log(source, {});
  ASSERT_TRUE(parsed) << parsed.error().message;
  EXPECT_EQ(generated.given(), generated.total());
  EXPECT_LE(source.largest(), kTwoChunks);
  ASSERT_EQ(parsed->samples.size(), repeat);
  EXPECT_EQ(parsed->unit, "mG");
  EXPECT_EQ(parsed->samples[Channel::mx][repeat - 1], 101.5);
  EXPECT_EQ(parsed->samples[Channel::my][0], -48.0);
  EXPECT_EQ(parsed->samples[Channel::mz][repeat / 2], 401.0);
  EXPECT_EQ(parsed->samples[Channel::pitch][repeat - 1], -0.9);
  EXPECT_EQ(parsed->samples[Channel::t][repeat - 1], 0.1);
  EXPECT_EQ(parsed->skipped_lines, repeat + 1);  // the comment and every $HCHDG
}

}  // namespace
}  // namespace swinglab::ingest
