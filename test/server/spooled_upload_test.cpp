// Request bodies above --spool-threshold go to an unlinked temporary file and
// are parsed and stored from its map: checked against the real server, raw,
// multipart and chunked, with the stored bytes read back byte for byte.
#include <sys/resource.h>

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "test/server/server_process.hpp"

namespace swinglab::server {
namespace {

using testing::Reply;
using testing::ServerProcess;
namespace http = testing::http;

// Small enough that every upload below is spooled, large enough for a header.
constexpr std::size_t kThreshold = 4096;

// A full turn of a 200-unit field with a 15-unit hard iron: `rows` samples,
// `comment` making the bytes (and so the log) unique.
std::string turn_csv(std::size_t rows, const std::string& comment) {
  std::string text = "# " + comment + "\nt,mx,my,heading_ref\n";
  for (std::size_t i = 0; i < rows; ++i) {
    const double heading = 360.0 * static_cast<double>(i) / static_cast<double>(rows);
    const double rad = heading * M_PI / 180.0;
    text += std::to_string(0.02 * static_cast<double>(i)) + "," + std::to_string(15.0 + 200.0 * std::cos(rad)) + "," +
            std::to_string(-200.0 * std::sin(rad)) + "," + std::to_string(heading) + "\n";
  }
  return text;
}

// The same body in chunks of `size` bytes (RFC 9112 section 7.1).
std::string chunked(const std::string& body, std::size_t size) {
  std::string out;
  char length[32];
  for (std::size_t at = 0; at < body.size(); at += size) {
    const std::size_t n = std::min(size, body.size() - at);
    std::snprintf(length, sizeof length, "%zx\r\n", n);
    out += length;
    out += body.substr(at, n);
    out += "\r\n";
  }
  return out + "0\r\n\r\n";
}

class SpooledUpload : public testing::ServerTest {
 protected:
  std::filesystem::path spool() const { return dir_ / "spool"; }

  ServerProcess start(std::vector<std::string> extra = {}) {
    std::filesystem::create_directories(spool());
    std::vector<std::string> args = {"--spool-threshold", std::to_string(kThreshold), "--spool-dir",
                                     spool().string()};
    args.insert(args.end(), extra.begin(), extra.end());
    return ServerProcess(db(), args);
  }

  // The stored original of an upload's reply, and its sample count.
  static void expect_stored(const ServerProcess& server, const Reply& created, const std::string& bytes,
                            std::size_t rows) {
    ASSERT_EQ(created.status, 201) << created.body;
    const std::string id = std::to_string(created.parsed().at("log").at("id").get<long long>());
    const Reply raw = server.get("/api/v1/logs/" + id + "/raw");
    ASSERT_EQ(raw.status, 200);
    EXPECT_EQ(raw.body.size(), bytes.size());
    EXPECT_TRUE(raw.body == bytes) << "the stored original differs from the upload";
    EXPECT_EQ(server.get("/api/v1/logs/" + id).parsed().at("log").at("sample_count"), rows);
  }

  // The spool folder keeps no file once a request is answered.
  void expect_spool_empty() const { EXPECT_TRUE(std::filesystem::is_empty(spool())); }
};

TEST_F(SpooledUpload, RawMultipartAndChunkedBodiesAreStoredByteForByte) {
  ServerProcess server = start();
  constexpr std::size_t kRows = 3000;  // about 110 kB, 27 times the threshold

  const std::string raw = turn_csv(kRows, "raw");
  ASSERT_GT(raw.size(), 20 * kThreshold);
  expect_stored(server, server.request(http::verb::post, "/api/v1/logs?device_id=spool", raw), raw, kRows);

  const std::string file = turn_csv(kRows, "multipart");
  const std::string boundary = "swinglab-test-boundary";
  const std::string form = "--" + boundary +
                           "\r\nContent-Disposition: form-data; name=\"device_id\"\r\n\r\nspool\r\n--" + boundary +
                           "\r\nContent-Disposition: form-data; name=\"file\"; filename=\"turn.csv\"\r\n"
                           "Content-Type: text/csv\r\n\r\n" +
                           file + "\r\n--" + boundary + "--\r\n";
  expect_stored(server,
                server.request(http::verb::post, "/api/v1/logs", form, "multipart/form-data; boundary=" + boundary),
                file, kRows);

  const std::string streamed = turn_csv(kRows, "chunked");
  const Reply created = server.raw(
      "POST /api/v1/logs?device_id=spool HTTP/1.1\r\nHost: h\r\nContent-Type: text/csv\r\nTransfer-Encoding: chunked\r\n\r\n" +
      chunked(streamed, 1000));
  expect_stored(server, created, streamed, kRows);

  EXPECT_EQ(server.get("/api/v1/logs?device_id=spool").parsed().at("total"), 3);
  expect_spool_empty();
}

TEST_F(SpooledUpload, OnlyBodiesAboveTheThresholdGoThroughTheSpoolFolder) {
  ServerProcess server = start();
  // Without its folder the server cannot spool: a large body is refused, a
  // small one is still taken from memory.
  std::filesystem::remove_all(spool());
  const std::string small = turn_csv(60, "small");
  ASSERT_LT(small.size(), kThreshold);
  EXPECT_EQ(server.request(http::verb::post, "/api/v1/logs", small).status, 201);
  const std::string large = turn_csv(1000, "large");
  const Reply refused = server.request(http::verb::post, "/api/v1/logs", large);
  EXPECT_EQ(refused.status, 500) << refused.body;
  EXPECT_NE(server.log_text_with("cannot spool a request body").find("cannot spool a request body"), std::string::npos)
      << server.log_text();
  EXPECT_EQ(server.get("/api/v1/logs").parsed().at("total"), 1);
  std::filesystem::create_directories(spool());
  expect_stored(server, server.request(http::verb::post, "/api/v1/logs", large), large, 1000);
}

TEST_F(SpooledUpload, ARefusedSpooledFileSaysWhereAndStoresNothing) {
  ServerProcess server = start();
  std::string bad = turn_csv(2000, "bad");
  // Line 1 is the comment, line 2 the header: the 1000th row is line 1002.
  std::size_t at = 0;
  for (int line = 1; line < 1002; ++line) at = bad.find('\n', at) + 1;
  bad.insert(at, "19.99,abc,1,2\n");  // between the times of its neighbours
  const Reply refused = server.request(http::verb::post, "/api/v1/logs", bad);
  ASSERT_EQ(refused.status, 422) << refused.body;
  const nlohmann::json error = refused.parsed().at("errors").at(0);
  EXPECT_EQ(error.at("line"), 1002);
  EXPECT_EQ(error.at("column_name"), "mx");
  EXPECT_EQ(server.get("/api/v1/logs").parsed().at("total"), 0);
  expect_spool_empty();
}

TEST_F(SpooledUpload, TheBodyLimitHoldsForSpooledAndChunkedBodies) {
  constexpr std::size_t kLimit = 50000;
  ServerProcess server = start({"--body-limit", std::to_string(kLimit)});
  const std::string big = turn_csv(3000, "too big");
  ASSERT_GT(big.size(), kLimit);
  EXPECT_EQ(server.request(http::verb::post, "/api/v1/logs", big).status, 413);
  const Reply streamed = server.raw(
      "POST /api/v1/logs HTTP/1.1\r\nHost: h\r\nContent-Type: text/csv\r\nTransfer-Encoding: chunked\r\n\r\n" +
      chunked(big, 4000));
  EXPECT_EQ(streamed.status, 413) << streamed.body;
  // Below the limit but above the threshold it is taken.
  const std::string fits = turn_csv(1000, "fits");
  ASSERT_LT(fits.size(), kLimit);
  EXPECT_EQ(server.request(http::verb::post, "/api/v1/logs", fits).status, 201);
  EXPECT_EQ(server.get("/api/v1/logs").parsed().at("total"), 1);
  expect_spool_empty();
}

// The file size limit stands in for a full disk: the server's writes past it
// fail (EFBIG) the way they would with no space left.
class FileSizeLimit {
 public:
  explicit FileSizeLimit(rlim_t bytes) {
    getrlimit(RLIMIT_FSIZE, &saved_);
    rlimit lowered = saved_;
    lowered.rlim_cur = bytes;
    setrlimit(RLIMIT_FSIZE, &lowered);
  }
  FileSizeLimit(const FileSizeLimit&) = delete;
  FileSizeLimit& operator=(const FileSizeLimit&) = delete;
  ~FileSizeLimit() { setrlimit(RLIMIT_FSIZE, &saved_); }

 private:
  rlimit saved_{};
};

class SpoolWithoutRoom : public SpooledUpload {
 protected:
  // The limit is inherited by the server when it starts, then lifted here.
  ServerProcess start_with_file_limit(rlim_t bytes) {
    const FileSizeLimit limit(bytes);
    return start();
  }
};

TEST_F(SpoolWithoutRoom, ASpoolFileThatCannotGrowIsAnsweredAndStoresNothing) {
  constexpr rlim_t kFileLimit = 1 << 20;
  ServerProcess server = start_with_file_limit(kFileLimit);
  const std::string large = turn_csv(40000, "larger than the file limit");
  ASSERT_GT(large.size(), kFileLimit);
  const Reply refused = server.request(http::verb::post, "/api/v1/logs", large);
  EXPECT_EQ(refused.status, 507) << refused.body;
  EXPECT_EQ(refused.header("Content-Type"), "application/problem+json");
  EXPECT_NE(refused.body.find("nothing was stored"), std::string::npos) << refused.body;
  ASSERT_TRUE(server.alive()) << "a write past the file size limit must not end the server";
  EXPECT_NE(server.log_text_with("cannot spool a request body").find("cannot spool a request body"), std::string::npos)
      << server.log_text();
  EXPECT_EQ(server.get("/api/v1/logs").parsed().at("total"), 0);
  const std::string small = turn_csv(1000, "fits");
  expect_stored(server, server.request(http::verb::post, "/api/v1/logs", small), small, 1000);
  expect_spool_empty();
}

}  // namespace
}  // namespace swinglab::server
