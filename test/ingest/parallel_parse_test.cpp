// A delimited log in memory is read in runs of lines on several threads
// (ParseOptions::threads): every case gives, at any thread count, the log or
// the refusal that one thread gives, field by field, wherever the runs are
// cut: a fault in a later run, rows and time steps on the cut, quoted
// fields, CRLF, calendar time, extra columns, and files too small to split.
#include "ingest/parse.hpp"
#include "test/ingest/chunked_source.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

namespace swinglab::ingest {
namespace {

using Kind = ParseError::Kind;
using testing::same_log;

// Thread counts that cut a short text in two, in a few and in more runs
// than it has lines.
constexpr std::initializer_list<std::size_t> kThreadCounts = {2, 3, 4, 7, kMaxParseThreads};

// Parses `bytes` with one thread and with each of kThreadCounts; expects the
// same log or the same refusal. Returns the one-thread result.
std::expected<ParsedLog, ParseError> expect_threads_match(std::string_view bytes, ParseOptions options = {}) {
  options.threads = 1;
  auto serial = parse_log(bytes, options);
  for (const std::size_t threads : kThreadCounts) {
    SCOPED_TRACE("threads " + std::to_string(threads));
    options.threads = threads;
    const auto parallel = parse_log(bytes, options);
    EXPECT_EQ(serial.has_value(), parallel.has_value())
        << (serial ? "parallel refused: " + parallel.error().message : "parallel accepted: " + serial.error().message);
    if (!serial.has_value() || !parallel.has_value()) {
      if (serial.has_value() == parallel.has_value()) {
        EXPECT_EQ(serial.error().kind, parallel.error().kind);
        EXPECT_EQ(serial.error().message, parallel.error().message);
        EXPECT_EQ(serial.error().line, parallel.error().line);
        EXPECT_EQ(serial.error().column, parallel.error().column);
        EXPECT_EQ(serial.error().column_name, parallel.error().column_name);
        EXPECT_EQ(serial.error().byte_offset, parallel.error().byte_offset);
      }
      continue;
    }
    std::string why;
    EXPECT_TRUE(same_log(*serial, *parallel, why)) << why;
  }
  return serial;
}

// "t,mx,my,label" and `rows` rows, t = row / 50, the label a number.
std::string numbered_csv(std::size_t rows, std::string_view newline = "\n") {
  std::string out = "t,mx,my,label";
  out += newline;
  char line[128];
  for (std::size_t i = 0; i < rows; ++i) {
    std::snprintf(line, sizeof line, "%.17g,%.17g,%.17g,%zu", static_cast<double>(i) / 50.0,
                  300.0 + 0.125 * static_cast<double>(i % 97), -41.5 - 1e-3 * static_cast<double>(i), i % 7);
    out += line;
    out += newline;
  }
  return out;
}

// The text with its line `number` (1-based) replaced.
std::string with_line(std::string text, std::size_t number, std::string_view replacement) {
  std::size_t begin = 0;
  for (std::size_t k = 1; k < number; ++k) begin = text.find('\n', begin) + 1;
  const std::size_t end = text.find_first_of("\r\n", begin);
  return text.replace(begin, end - begin, replacement);
}

// The text with field `field` (0-based) of its line `number` replaced.
std::string with_field(const std::string& text, std::size_t number, std::size_t field, std::string_view replacement) {
  std::size_t begin = 0;
  for (std::size_t k = 1; k < number; ++k) begin = text.find('\n', begin) + 1;
  for (std::size_t k = 0; k < field; ++k) begin = text.find(',', begin) + 1;
  const std::size_t end = text.find_first_of(",\r\n", begin);
  return std::string(text).replace(begin, end - begin, replacement);
}

TEST(ParallelParse, CleanLogIsTheSameAtAnyThreadCount) {
  const auto log = expect_threads_match(numbered_csv(2000));
  ASSERT_TRUE(log.has_value());
  EXPECT_EQ(log->samples.size(), 2000U);
  ASSERT_EQ(log->extra_columns.size(), 1U);
  EXPECT_EQ(log->extra_columns[0].values.size(), 2000U);
}

TEST(ParallelParse, CanonicalCsvRoundTripsAtAnyThreadCount) {
  SampleTable table;
  for (std::size_t i = 0; i < 3000; ++i) {
    const double x = static_cast<double>(i);
    table[Channel::t].push_back(x / 50.0);
    table[Channel::mx].push_back(-287.8 + 6497.2 * std::cos(x / 100.0));
    table[Channel::my].push_back(-310.8 - 6427.7 * std::sin(x / 100.0));
    table[Channel::heading_ref].push_back(std::fmod(x * 0.12, 360.0));
  }
  const std::string csv = write_csv(table, "mG");
  const auto log = expect_threads_match(csv);
  ASSERT_TRUE(log.has_value());
  for (const Channel c : {Channel::t, Channel::mx, Channel::my, Channel::heading_ref}) {
    EXPECT_EQ(log->samples[c], table[c]) << channel_name(c);
  }
}

// Every row of a short log in turn on the cut of two, three and more runs:
// the text before the rows grows a byte at a time, so the cut moves through
// every byte of the rows around the middle.
TEST(ParallelParse, RowsStraddlingTheCutAreReadWhole) {
  const std::string body = numbered_csv(40);
  for (std::size_t pad = 0; pad < 80; ++pad) {
    SCOPED_TRACE("comment of " + std::to_string(pad) + " bytes");
    expect_threads_match("#" + std::string(pad, 'x') + "\n" + body);
  }
}

TEST(ParallelParse, FaultInALaterRunIsTheFirstInTheFile) {
  const std::string csv = numbered_csv(1000);
  for (const std::size_t line : {2U, 400U, 502U, 503U, 760U, 1001U}) {
    SCOPED_TRACE("bad line " + std::to_string(line));
    const auto bad_number = expect_threads_match(with_field(csv, line, 2, "abc"));
    ASSERT_FALSE(bad_number.has_value());
    EXPECT_EQ(bad_number.error().kind, Kind::NotANumber);
    EXPECT_EQ(bad_number.error().line, line);
    EXPECT_EQ(bad_number.error().column, 3U);
    const auto ragged = expect_threads_match(with_line(csv, line, "1.0,2.0"));
    ASSERT_FALSE(ragged.has_value());
    EXPECT_EQ(ragged.error().kind, Kind::RaggedRow);
    EXPECT_EQ(ragged.error().line, line);
  }
  // Faults in the first and the last run: the first one is refused.
  const auto both = expect_threads_match(with_line(with_line(csv, 900, "1,2"), 300, "x,1,2,3"));
  ASSERT_FALSE(both.has_value());
  EXPECT_EQ(both.error().line, 300U);
}

// The time going backwards on each row near the middle, so once exactly
// across the cut: refused at that row, naming the row before it.
TEST(ParallelParse, TimeBackwardsAcrossTheCutIsRefusedAtItsRow) {
  const std::string csv = numbered_csv(200);
  for (std::size_t line = 80; line < 140; ++line) {
    SCOPED_TRACE("backwards on line " + std::to_string(line));
    const auto refused = expect_threads_match(with_line(csv, line, "0.001,1,2,3"));
    ASSERT_FALSE(refused.has_value());
    EXPECT_EQ(refused.error().kind, Kind::TimeBackwards);
    EXPECT_EQ(refused.error().line, line);
  }
}

TEST(ParallelParse, QuotedFieldsCrlfAndSkippedLines) {
  std::string csv = "t,mx,\"my\",name,\"note, with comma\"\r\n";
  for (std::size_t i = 0; i < 300; ++i) {
    const std::string t = std::to_string(i) + ".5";
    if (i % 37 == 0) csv += "# a comment\r\n\r\n   \r\n";
    csv += t + ",\"" + std::to_string(i) + "\", 2.25 ,\"unit, " + std::to_string(i % 3) + "\"," + t + "\r\n";
  }
  const auto log = expect_threads_match(csv);
  ASSERT_TRUE(log.has_value());
  EXPECT_EQ(log->samples.size(), 300U);
  EXPECT_GT(log->skipped_lines, 0U);
}

TEST(ParallelParse, ExtraColumnDroppedInOneRunIsDroppedWhole) {
  const std::string csv = numbered_csv(600);
  const auto log = expect_threads_match(with_field(csv, 500, 3, "label"));
  ASSERT_TRUE(log.has_value());
  EXPECT_TRUE(log->extra_columns.empty());
}

TEST(ParallelParse, CalendarTimeAndDecimalCommas) {
  std::string calendar = "time;mx;my\n";
  std::string commas = "t;mx;my\n";
  for (std::size_t i = 0; i < 400; ++i) {
    char line[96];
    std::snprintf(line, sizeof line, "2024-05-01 12:%02zu:%02zu.%03zu;%zu,5;-%zu,25\n", i / 60 % 60, i % 60,
                  i * 7 % 1000, i, i);
    calendar += line;
    std::snprintf(line, sizeof line, "%zu,5;%zu;-%zu,75\n", i, i * 3, i);
    commas += line;
  }
  const auto timed = expect_threads_match(calendar);
  ASSERT_TRUE(timed.has_value());
  EXPECT_EQ(timed->metadata.at("start_time"), "2024-05-01 12:00:00.000");
  ASSERT_TRUE(expect_threads_match(commas).has_value());
}

TEST(ParallelParse, HeaderlessAndWhitespaceLogs) {
  std::string headerless;
  std::string spaced = "t mx my\n";
  for (std::size_t i = 0; i < 300; ++i) {
    headerless += std::to_string(i) + "," + std::to_string(i * 2) + "," + std::to_string(i * 3) + "\n";
    spaced += std::to_string(i) + "  " + std::to_string(i * 2) + "\t" + std::to_string(i * 3) + "\n";
  }
  ParseOptions positions;
  positions.column_mapping = {{"t", "1"}, {"mx", "2"}, {"my", "3"}};
  ASSERT_TRUE(expect_threads_match(headerless, positions).has_value());
  ASSERT_TRUE(expect_threads_match(spaced).has_value());
}

TEST(ParallelParse, FilesTooSmallToSplit) {
  ASSERT_TRUE(expect_threads_match("t,mx,my\n0,1,2\n1,2,3\n2,3,4\n3,4,5\n4,5,6\n").has_value());
  ASSERT_TRUE(expect_threads_match("t,mx,my\r\n0,1,2\r\n1,2,3\r\n2,3,4\r\n3,4,5\r\n4,5,6").has_value());
  ASSERT_FALSE(expect_threads_match("t,mx,my\n0,1,2\n").has_value());  // too few samples
  ASSERT_FALSE(expect_threads_match("t,mx,my\n").has_value());        // no rows
  ASSERT_FALSE(expect_threads_match("t,mx,my\n\n\n# only comments\n").has_value());
}

// ParseOptions::threads = 0 splits a log of several kMinChunkBytes by the
// hardware's threads; the result is the one-thread one.
TEST(ParallelParse, DefaultThreadsOnALargeLog) {
  const std::string csv = numbered_csv(3 * kMinChunkBytes / 40);
  ASSERT_GT(csv.size(), 2 * kMinChunkBytes);
  ParseOptions one;
  one.threads = 1;
  const auto serial = parse_log(csv, one);
  const auto automatic = parse_log(csv);
  ASSERT_TRUE(serial.has_value());
  ASSERT_TRUE(automatic.has_value());
  std::string why;
  EXPECT_TRUE(same_log(*serial, *automatic, why)) << why;
  const auto bad = parse_log(with_line(csv, 70000, "1,2,3"));
  ASSERT_FALSE(bad.has_value());
  EXPECT_EQ(bad.error().kind, Kind::RaggedRow);
  EXPECT_EQ(bad.error().line, 70000U);
}

}  // namespace
}  // namespace swinglab::ingest
