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
    return json_response(200, json::parse(request.body.view()).dump());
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
  EXPECT_EQ(body.at("type"), "/docs/problems#internal");
}

// A web root with siblings whose names start with its own, and links that
// lead out of it.
class WebRootFixture {
 public:
  WebRootFixture()
      : base_(std::filesystem::temp_directory_path() / ("swinglab-webroot-" + std::to_string(getpid()))) {
    namespace fs = std::filesystem;
    fs::remove_all(base_);
    fs::create_directories(web());
    fs::create_directories(base_ / "web-secret");
    fs::create_directories(base_ / "web.bak");
    std::ofstream(web() / "index.html") << "<html>index</html>";
    std::ofstream(web() / "app.js") << "console.log(1)";
    std::ofstream(base_ / "web-secret" / "secret.txt") << "SECRET-SIBLING";
    std::ofstream(base_ / "web.bak" / "old.txt") << "SECRET-BACKUP";
    std::ofstream(base_ / "secret.txt") << "SECRET-PARENT";
    fs::create_symlink("../web-secret/secret.txt", web() / "sibling-link");
    fs::create_symlink("../web.bak", web() / "backup-link");
    fs::create_symlink(base_ / "secret.txt", web() / "parent-link");
  }
  ~WebRootFixture() { std::filesystem::remove_all(base_); }

  std::filesystem::path web() const { return base_ / "web"; }
  std::filesystem::path base() const { return base_; }

 private:
  std::filesystem::path base_;
};

bool leaks_secret(const Response& response) { return response.body.find("SECRET") != std::string::npos; }

TEST_F(HardeningTest, StaticPathsCannotLeaveTheWebRoot) {
  const WebRootFixture files;
  config_.web_root = files.web().string();
  const std::string sibling = (files.base() / "web-secret" / "secret.txt").string();
  std::string encoded = sibling;
  for (std::size_t at = encoded.find('/'); at != std::string::npos; at = encoded.find('/', at + 3)) {
    encoded.replace(at, 1, "%2f");
  }
  const std::vector<std::pair<std::string, int>> refused = {
      {"/" + sibling, 400},       // "//tmp/.../secret.txt": an absolute path once joined
      {"/" + encoded, 400},       // "/%2ftmp%2f...": the same, encoded
      {"/a//b", 400},             // any empty segment
      {"/./app.js", 400},
      {"/sibling-link", 404},     // a link into "web-secret", which starts with "web"
      {"/backup-link/old.txt", 404},
      {"/parent-link", 404},
  };
  for (const auto& [target, status] : refused) {
    const Response response = call("GET", target);
    EXPECT_EQ(response.status, status) << target;
    EXPECT_FALSE(leaks_secret(response)) << target << ": " << response.body;
  }
  EXPECT_EQ(call("GET", "/app.js").body, "console.log(1)");
  EXPECT_EQ(call("GET", "/logs/42").body, "<html>index</html>");
  EXPECT_EQ(call("GET", "/logs/").body, "<html>index</html>");
}

TEST_F(HardeningTest, WebRootGivenWithDotsOrTrailingSlashStillServes) {
  const WebRootFixture files;
  config_.web_root = (files.web() / ".." / "web" / "").string();
  EXPECT_EQ(call("GET", "/app.js").body, "console.log(1)");
  EXPECT_EQ(call("GET", "/sibling-link").status, 404);
}

TEST_F(HardeningTest, CrossSiteWritesAreRefusedAndChangeNothing) {
  using Headers = std::vector<std::pair<std::string, std::string>>;
  const std::vector<Headers> cross_site = {
      {{"Host", "127.0.0.1:8080"}, {"Origin", "http://evil.example"}},
      {{"Host", "127.0.0.1:8080"}, {"Origin", "http://127.0.0.1:3000"}},  // another local service
      {{"Host", "127.0.0.1:8080"}, {"Origin", "null"}},                  // sandboxed frame, file: page
      {{"Host", "127.0.0.1:8080"}, {"Sec-Fetch-Site", "cross-site"}},
      {{"Host", "127.0.0.1:8080"}, {"Sec-Fetch-Site", "same-site"}},
      {{"Origin", "http://127.0.0.1:8080"}},  // no Host to compare with
  };
  for (const Headers& headers : cross_site) {
    const Response reprocess = call("POST", "/api/v1/reprocess", "{}", headers);
    EXPECT_EQ(reprocess.status, 403) << headers.back().second;
    EXPECT_TRUE(json::parse(reprocess.body).at("type").get<std::string>().ends_with("/docs/problems#cross-site"))
        << reprocess.body;
    const Response upload = call("POST", "/api/v1/logs", "t,mx,my\n0,1,2\n", headers);
    EXPECT_EQ(upload.status, 403);
  }
  EXPECT_EQ(json::parse(call("GET", "/api/v1/jobs").body).at("total"), 0);
  EXPECT_EQ(*store_.count_logs(), 0);
}

TEST_F(HardeningTest, SameOriginAndNonBrowserWritesPass) {
  using Headers = std::vector<std::pair<std::string, std::string>>;
  const std::vector<Headers> allowed = {
      {},  // curl, the CLI
      {{"Host", "127.0.0.1:8080"}, {"Origin", "http://127.0.0.1:8080"}, {"Sec-Fetch-Site", "same-origin"}},
      {{"Host", "Swinglab.local"}, {"Origin", "http://swinglab.local:80"}},
      {{"Host", "127.0.0.1:8080"}, {"Sec-Fetch-Site", "none"}},  // typed by the user
  };
  for (const Headers& headers : allowed) EXPECT_EQ(call("POST", "/api/v1/reprocess", "{}", headers).status, 202);
  // Reads stay open to any origin: they change nothing.
  EXPECT_EQ(call("GET", "/api/v1/jobs", {}, {{"Origin", "http://evil.example"}, {"Sec-Fetch-Site", "cross-site"}}).status,
            200);
}

TEST_F(HardeningTest, StaticResponsesCarryTheUiPolicy) {
  const WebRootFixture files;
  config_.web_root = files.web().string();
  const Response page = call("GET", "/");
  const std::string policy(page.header("content-security-policy").value_or(""));
  EXPECT_NE(policy.find("script-src 'self'"), std::string::npos) << policy;
  EXPECT_NE(policy.find("frame-ancestors 'none'"), std::string::npos) << policy;
  EXPECT_EQ(policy.find("script-src 'self' 'unsafe-inline'"), std::string::npos) << policy;
  EXPECT_EQ(page.header("x-frame-options").value_or(""), "DENY");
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
  const std::string log = server.log_text_with("GET /api/%FF 404");
  EXPECT_NE(log.find("GET /api/%FF 404"), std::string::npos) << log;
  EXPECT_EQ(log.find('\xFF'), std::string::npos);
}

TEST_F(ServedHardening, AbsoluteStaticPathsAreRefused) {
  const WebRootFixture files;
  ServerProcess server(db(), {"--web-root", files.web().string()});
  const std::string sibling = (files.base() / "web-secret" / "secret.txt").string();
  for (const std::string& target : {"/" + sibling, "/%2f" + sibling.substr(1), std::string("/sibling-link")}) {
    const Reply reply = server.raw("GET " + target + " HTTP/1.1\r\nHost: h\r\n\r\n");
    EXPECT_GE(reply.status, 400) << target;
    EXPECT_EQ(reply.body.find("SECRET"), std::string::npos) << target;
  }
  EXPECT_EQ(server.get("/app.js").body, "console.log(1)");
}

TEST_F(ServedHardening, EveryResponseForbidsSniffing) {
  const WebRootFixture files;
  ServerProcess server(db(), {"--web-root", files.web().string()});
  const std::vector<Reply> replies = {server.get("/healthz"), server.get("/api/v1/nope"), server.get("/app.js"),
                                      server.raw("GET / HTTP/1.1\r\n\r\n")};
  for (const Reply& reply : replies) {
    EXPECT_EQ(reply.header("X-Content-Type-Options"), "nosniff") << reply.status;
    EXPECT_NE(reply.header("Content-Security-Policy").find("frame-ancestors 'none'"), std::string::npos);
  }
  EXPECT_NE(replies[2].header("Content-Security-Policy").find("script-src 'self'"), std::string::npos);
  EXPECT_EQ(replies[0].header("Content-Security-Policy"), "default-src 'none'; frame-ancestors 'none'");
}

TEST_F(ServedHardening, CrossSitePostFromABrowserIsRefused) {
  ServerProcess server(db());
  const Reply refused = server.request(boost::beast::http::verb::post, "/api/v1/reprocess", "{}",
                                       {{"Content-Type", "text/plain"}, {"Origin", "http://evil.example"}});
  EXPECT_EQ(refused.status, 403);
  EXPECT_EQ(refused.parsed().at("type"), "http://127.0.0.1:" + std::to_string(server.port()) + "/docs/problems#cross-site");
  const Reply same = server.request(boost::beast::http::verb::post, "/api/v1/reprocess", "{}",
                                    {{"Origin", "http://127.0.0.1:" + std::to_string(server.port())}});
  EXPECT_EQ(same.status, 202) << same.body;
  EXPECT_EQ(server.get("/api/v1/jobs").parsed().at("total"), 1);
}

}  // namespace
}  // namespace swinglab::server
