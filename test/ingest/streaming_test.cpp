// The streamed parse (parse_log from a ByteSource) against the in-memory one,
// on every fixture and real recording, and the reader's own edges: the byte
// order mark, encoding faults across chunk edges, read failures, the size limit.
#include "ingest/parse.hpp"
#include "test/ingest/chunked_source.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

namespace swinglab::ingest {
namespace {

using Kind = ParseError::Kind;
using testing::ChunkedSource;
using testing::expect_stream_matches;
using testing::FailingSource;

std::string read_bytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

TEST(Streaming, EveryFixtureParsesAlikeInMemoryAndStreamed) {
  std::size_t files = 0;
  for (const auto& entry :
       std::filesystem::directory_iterator(std::string(SWINGLAB_SOURCE_DIR) + "/test/ingest/fixtures")) {
    SCOPED_TRACE(entry.path().filename().string());
    const std::string bytes = read_bytes(entry.path());
    expect_stream_matches(bytes, {}, {1, 5, 4093});
    ++files;
  }
  EXPECT_GT(files, 40U);
}

TEST(Streaming, EveryRealRecordingParsesAlikeInMemoryAndStreamed) {
  std::size_t files = 0;
  for (const auto& entry : std::filesystem::recursive_directory_iterator(SWINGLAB_REAL_LOGS_DIR)) {
    if (!entry.is_regular_file() || entry.path().extension() == ".md") continue;
    if (entry.file_size() > 8U * 1024U * 1024U) continue;
    SCOPED_TRACE(entry.path().string());
    expect_stream_matches(read_bytes(entry.path()), {}, {4093, 65536});
    ++files;
  }
  EXPECT_GT(files, 0U);
}

TEST(Streaming, AByteOrderMarkAndItsFaultsAreTheSameStreamed) {
  const std::string csv = "mx,my\n1,2\n3,4\n5,6\n7,8\n9,10\n";
  expect_stream_matches("\xEF\xBB\xBF" + csv);
  expect_stream_matches("\xEF\xBB\xBF\xEF\xBB\xBF" + csv);
  expect_stream_matches("\xEF\xBB" + csv);
  expect_stream_matches("\xFF\xFEm\0x\0");
}

TEST(Streaming, EncodingFaultsAcrossChunkEdgesKeepTheirPosition) {
  // A two-, three- and four-byte character straddling every read edge, then a
  // bad byte after them: same offset, line and column at any read size.
  std::string csv = "mx,my,label\n";
  for (int i = 0; i < 40; ++i) csv += "1,2,\xC3\xA9\xE2\x82\xAC\xF0\x9F\x98\x80\n";
  expect_stream_matches(csv);
  expect_stream_matches(csv + "1,2,\xC3(\n");
  expect_stream_matches(csv + "1,2,\xF0\x9F\x98");
  std::string nul = csv;
  nul[100] = '\0';
  expect_stream_matches(nul);
}

TEST(Streaming, AFailingSourceIsReadFailedAndSaysAfterHowManyBytes) {
  const std::string csv = "mx,my\n1,2\n3,4\n5,6\n7,8\n9,10\n";
  FailingSource source(csv, 12);
  const auto parsed = parse_log(source, {}, 4);
  ASSERT_FALSE(parsed);
  EXPECT_EQ(parsed.error().kind, Kind::ReadFailed);
  EXPECT_EQ(parsed.error().message, "after 12 bytes: device unplugged");
}

TEST(Streaming, MoreThanTheLimitIsTooLargeOnceRead) {
  const std::string csv = "mx,my\n1,2\n3,4\n5,6\n7,8\n9,10\n";
  ParseOptions options;
  options.max_bytes = csv.size() - 1;
  ChunkedSource source(csv, 5);
  const auto parsed = parse_log(source, options, 8);
  ASSERT_FALSE(parsed);
  EXPECT_EQ(parsed.error().kind, Kind::TooLarge);
  options.max_bytes = csv.size();
  ChunkedSource exact(csv, 5);
  const auto accepted = parse_log(exact, options, 8);
  ASSERT_TRUE(accepted) << accepted.error().message;
  EXPECT_EQ(accepted->samples.size(), 5U);
}

TEST(Streaming, EmptyAndBlankInputsAreEmptyStreamed) {
  expect_stream_matches("");
  expect_stream_matches(" \n\t\r\n  ");
  expect_stream_matches("# only a comment\n");
}

}  // namespace
}  // namespace swinglab::ingest
