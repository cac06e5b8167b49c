// Hostile-input tests of the HTTP layer: invalid UTF-8, paths outside the web
// root, cross-site writes and malformed framing must each get a problem
// document, never a crash or a file they should not see. Dispatch-level tests
// run without sockets; the Served* tests use the real executable.
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "server/metrics.hpp"
#include "server/problem.hpp"
#include "server/router.hpp"
#include "server/services.hpp"
#include "server/static_files.hpp"
#include "storage/store.hpp"
#include "test/server/server_process.hpp"

namespace swinglab::server {
namespace {

using nlohmann::json;
using testing::Reply;
using testing::ServerProcess;

class HardeningTest : public ::testing::Test {
 protected:
  HardeningTest() : store_(std::move(*storage::Store::open(":memory:"))), services_{store_, config_, metrics_, {}} {}

  Response call(std::string method, std::string_view target, std::string body = {},
                std::vector<std::pair<std::string, std::string>> headers = {}) {
    return dispatch(make_request(std::move(method), target, std::move(headers), std::move(body)), services_);
  }

  ServerConfig config_;
  Metrics metrics_;
  storage::Store store_;
  Services services_;
};

Route test_route(std::string method, std::string pattern, Handler handler) {
  return Route{std::move(method), std::move(pattern), std::move(handler), Access::Open, "test route", {200}, {}};
}

// The body is a problem document that parses as JSON, with the given status.
void expect_problem(const Response& response, int status, const std::string& instance) {
  EXPECT_EQ(response.status, status) << response.body;
  EXPECT_EQ(response.content_type, "application/problem+json");
  const json body = json::parse(response.body, nullptr, false);
  ASSERT_FALSE(body.is_discarded()) << response.body;
  EXPECT_EQ(body.at("status"), status);
  EXPECT_EQ(body.at("instance"), instance);
}

TEST_F(HardeningTest, InvalidUtf8InThePathIsPercentEncodedInTheProblem) {
  expect_problem(call("GET", "/api/%FF"), 404, "/api/%FF");
  expect_problem(call("PUT", "/api/v1/logs/%FF%FE"), 405, "/api/v1/logs/%FF%FE");
  expect_problem(call("GET", "/../%FF"), 400, "/../%FF");
  expect_problem(call("GET", "/api/v1/logs/%C3%28"), 404, "/api/v1/logs/%C3(");
  config_.read_token = "reader";
  expect_problem(call("GET", "/api/v1/logs/%FF"), 401, "/api/v1/logs/%FF");
}

TEST_F(HardeningTest, ValidUtf8AndReservedBytesInTheInstanceAreEncoded) {
  // A newline or quote in the instance would end a log line or confuse a
  // client that prints it; non-ASCII is encoded as its UTF-8 bytes.
  expect_problem(call("GET", "/api/a%0Ab%22c%C3%A9"), 404, "/api/a%0Ab%22c%C3%A9");
  EXPECT_EQ(percent_encode_path("/a b/%/~x:@!"), "/a%20b/%25/~x:@!");
}

TEST_F(HardeningTest, JsonErrorQuotingInvalidUtf8BecomesBadRequest) {
  const std::vector<Route> table = {test_route("POST", "/api/echo", [](const Request& request, Services&) {
    return json_response(200, json::parse(request.body).dump());
  })};
  const Response response =
      dispatch(make_request("POST", "/api/echo", {}, "[\"\xFF\xFE\", 1"), services_, table);
  expect_problem(response, 400, "/api/echo");
}

TEST_F(HardeningTest, HandlerExceptionWithInvalidUtf8IsInternalProblem) {
  const std::vector<Route> table = {test_route(
      "GET", "/api/boom", [](const Request&, Services&) -> Response { throw std::runtime_error("bad \xFF byte"); })};
  expect_problem(dispatch(make_request("GET", "/api/boom"), services_, table), 500, "/api/boom");
}

TEST_F(HardeningTest, LastResortProblemIsValidJson) {
  const Response response = internal_error_response();
  EXPECT_EQ(response.status, 500);
  const json body = json::parse(response.body, nullptr, false);
  ASSERT_FALSE(body.is_discarded());
  EXPECT_EQ(body.at("type"), "/problems/internal");
}

class ServedHardening : public testing::ServerTest {};

// The reproductions of the crash, sent as raw bytes: each answers a problem
// and the process lives on.
TEST_F(ServedHardening, InvalidUtf8PathsNeverEndTheProcess) {
  ServerProcess server(db(), {"--token", "sekret"});
  const std::vector<std::pair<std::string, int>> cases = {
      {"GET /api/%FF HTTP/1.1\r\nHost: h\r\n\r\n", 404},
      {"POST /api/v1/logs/%FF HTTP/1.1\r\nHost: h\r\nContent-Length: 0\r\n\r\n", 405},
      {"DELETE /api/v1/logs/%FF HTTP/1.1\r\nHost: h\r\n\r\n", 401},
      {"GET /../%FF HTTP/1.1\r\nHost: h\r\n\r\n", 400},
      {"GET /api/\xFF\xFE HTTP/1.1\r\nHost: h\r\n\r\n", 404},
  };
  for (const auto& [raw, status] : cases) {
    const Reply reply = server.raw(raw);
    EXPECT_EQ(reply.status, status) << raw;
    EXPECT_EQ(reply.header("Content-Type"), "application/problem+json") << raw;
    EXPECT_FALSE(reply.parsed().is_discarded()) << reply.body;
    ASSERT_TRUE(server.alive()) << raw;
  }
  EXPECT_EQ(server.get("/healthz").status, 200);
  const std::string log = server.log_text();
  EXPECT_NE(log.find("GET /api/%FF 404"), std::string::npos) << log;
  EXPECT_EQ(log.find('\xFF'), std::string::npos);
}

}  // namespace
}  // namespace swinglab::server
