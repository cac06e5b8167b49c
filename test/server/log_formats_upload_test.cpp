// Uploads of real-world logs through HTTP: the columns mapping (query and
// multipart field), time_unit, unit and instance parameters, the binary
// formats, and their refusals as 422 problems that say where.
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "test/server/server_process.hpp"

namespace swinglab::server {
namespace {

using nlohmann::json;
using testing::Reply;
namespace http = boost::beast::http;

std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

std::string fixture(const std::string& name) {
  return read_bytes(std::string(SWINGLAB_SOURCE_DIR) + "/test/ingest/fixtures/" + name);
}

class LogFormatsUpload : public testing::ServerTest {};

TEST_F(LogFormatsUpload, HeaderlessCsvByPositionIsStoredWithItsMapping) {
  testing::ServerProcess server(db());
  const Reply refused = server.request(http::verb::post, "/api/v1/logs", fixture("headerless.csv"));
  ASSERT_EQ(refused.status, 422) << refused.body;
  EXPECT_NE(refused.parsed().at("detail").get<std::string>().find("columns=mx:1,my:2"), std::string::npos);
  const Reply created = server.request(http::verb::post, "/api/v1/logs?columns=t:1,mx:2,my:3,ref:4&time_unit=s",
                                       fixture("headerless.csv"));
  ASSERT_EQ(created.status, 201) << created.body;
  const json body = created.parsed();
  EXPECT_EQ(body.at("log").at("sample_count"), 8);
  EXPECT_EQ(body.at("read_as").at("columns"), "heading_ref:4,mx:2,my:3,t:1");
  EXPECT_EQ(body.at("read_as").at("time_unit"), "s");
  EXPECT_EQ(server.get("/api/v1/logs?limit=1").parsed().at("total"), 1);
}

TEST_F(LogFormatsUpload, MappingAndUnitRefusalsAre422WithThePosition) {
  testing::ServerProcess server(db());
  const Reply mapping = server.request(http::verb::post, "/api/v1/logs?columns=mx:a,speed:b", fixture("basic.csv"));
  ASSERT_EQ(mapping.status, 422) << mapping.body;
  EXPECT_EQ(mapping.headers.at("Content-Type"), "application/problem+json");
  EXPECT_EQ(mapping.parsed().at("errors").at(0).at("column"), 6);
  const Reply unit = server.request(http::verb::post, "/api/v1/logs?unit=furlongs", fixture("basic.csv"));
  ASSERT_EQ(unit.status, 422) << unit.body;
  EXPECT_NE(unit.body.find("bad_unit"), std::string::npos) << unit.body;
  const Reply in_file = server.request(http::verb::post, "/api/v1/logs", fixture("unknown_unit.csv"));
  ASSERT_EQ(in_file.status, 422) << in_file.body;
  EXPECT_EQ(in_file.parsed().at("errors").at(0).at("line"), 1);
  EXPECT_EQ(in_file.parsed().at("errors").at(0).at("column"), 2);
  EXPECT_EQ(server.get("/api/v1/logs?limit=1").parsed().at("total"), 0);
}

TEST_F(LogFormatsUpload, UnitIsCanonicalOnUploadAndValidatedOnPatch) {
  testing::ServerProcess server(db());
  const Reply created = server.request(http::verb::post, "/api/v1/logs?unit=gauss", fixture("basic.csv"));
  ASSERT_EQ(created.status, 201) << created.body;
  const json log = created.parsed().at("log");
  EXPECT_EQ(log.at("unit"), "G");
  const std::string target = "/api/v1/logs/" + std::to_string(log.at("id").get<std::int64_t>());
  const Reply patched = server.request(http::verb::patch, target, R"({"unit": "microtesla"})", "application/json");
  ASSERT_EQ(patched.status, 200) << patched.body;
  EXPECT_EQ(patched.parsed().at("log").at("unit"), "uT");
  const Reply bad = server.request(http::verb::patch, target, R"({"unit": "furlongs"})", "application/json");
  EXPECT_EQ(bad.status, 422) << bad.body;
}

TEST_F(LogFormatsUpload, Px4ULogAndItsTruncationAsTheRawBody) {
  testing::ServerProcess server(db());
  const std::string ulog = read_bytes(std::string(SWINGLAB_REAL_LOGS_DIR) + "/px4-pyulog-sample/sample.ulg");
  ASSERT_GT(ulog.size(), 4000000U);
  const Reply cut = server.request(http::verb::post, "/api/v1/logs", ulog.substr(0, 1000000), "application/octet-stream");
  ASSERT_EQ(cut.status, 422) << cut.body;
  const json error = cut.parsed().at("errors").at(0);
  ASSERT_TRUE(error.contains("byte_offset")) << cut.body;
  EXPECT_LE(error.at("byte_offset").get<std::int64_t>(), 1000000);
  EXPECT_GT(error.at("byte_offset").get<std::int64_t>(), 1000000 - 65539);
  const Reply created = server.request(http::verb::post, "/api/v1/logs?columns=ref:yaw&file_name=sample.ulg", ulog,
                                       "application/octet-stream");
  ASSERT_EQ(created.status, 201) << created.body;
  const json body = created.parsed();
  EXPECT_EQ(body.at("log").at("source_format"), "ulog");
  EXPECT_EQ(body.at("log").at("unit"), "G");
  EXPECT_EQ(body.at("log").at("sample_count"), 6759);
  EXPECT_EQ(body.at("read_as").at("instance"), 0);
  EXPECT_EQ(body.at("read_as").at("time_unit"), "us");
}

TEST_F(LogFormatsUpload, MultipartFieldsCarryTheMapping) {
  testing::ServerProcess server(db());
  const std::string boundary = "swinglab-boundary";
  std::string body;
  auto field = [&](const std::string& name, const std::string& value) {
    body += "--" + boundary + "\r\nContent-Disposition: form-data; name=\"" + name + "\"\r\n\r\n" + value + "\r\n";
  };
  field("columns", "mx:compass_raw_x,my:compass_raw_y");
  field("case_label", "original");
  body += "--" + boundary + "\r\nContent-Disposition: form-data; name=\"file\"; filename=\"unmapped_names.csv\"\r\n"
          "Content-Type: text/csv\r\n\r\n" + fixture("unmapped_names.csv") + "\r\n--" + boundary + "--\r\n";
  const Reply created = server.request(http::verb::post, "/api/v1/logs", body,
                                       "multipart/form-data; boundary=" + boundary);
  ASSERT_EQ(created.status, 201) << created.body;
  EXPECT_EQ(created.parsed().at("read_as").at("columns"), "mx:compass_raw_x,my:compass_raw_y");
  EXPECT_EQ(created.parsed().at("log").at("file_name"), "unmapped_names.csv");
}

}  // namespace
}  // namespace swinglab::server
