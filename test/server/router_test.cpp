// Dispatch-level tests: routing, 404/405, problem mapping, access control,
// uploads and the OpenAPI document against the route table, without sockets.
#include "server/router.hpp"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <set>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "server/api_handlers.hpp"
#include "server/multipart.hpp"
#include "server/problem.hpp"
#include "server/services.hpp"
#include "server/static_files.hpp"
#include "ingest/parse.hpp"
#include "simulation/presets.hpp"
#include "simulation/simulator.hpp"

namespace swinglab::server {
namespace {

using nlohmann::json;

// The canonical CSV of a simulated preset ("original", "hard1", ...), with a
// sample count small enough for fast tests.
inline std::string preset_csv(std::string_view name, std::size_t samples = 720, std::uint64_t seed = 7) {
  std::expected<simulation::SwingSpec, simulation::SimulationError> spec = simulation::preset(name);
  if (!spec) ADD_FAILURE() << spec.error().message;
  spec->sample_count = samples;
  std::expected<simulation::SimulatedLog, simulation::SimulationError> log = simulation::simulate(*spec, seed);
  if (!log) ADD_FAILURE() << log.error().message;
  return ingest::write_csv(log->table, "counts");
}


class DispatchTest : public ::testing::Test {
 protected:
  DispatchTest()
      : store_(std::move(*storage::Store::open(":memory:"))), services_{store_, config_, metrics_, {}} {}

  Response call(std::string method, std::string_view target, std::string body = {},
                std::vector<std::pair<std::string, std::string>> headers = {}) {
    return dispatch(make_request(std::move(method), target, std::move(headers), std::move(body)), services_);
  }

  std::int64_t log_count() { return *store_.count_logs(); }

  ServerConfig config_;
  Metrics metrics_;
  storage::Store store_;
  Services services_;
};

TEST(MatchPattern, CapturesNamedSegments) {
  std::map<std::string, std::string, std::less<>> params;
  ASSERT_TRUE(match_pattern("/api/v1/logs/{id}/raw", "/api/v1/logs/42/raw", params));
  EXPECT_EQ(params.at("id"), "42");
  EXPECT_FALSE(match_pattern("/api/v1/logs/{id}", "/api/v1/logs/42/raw", params));
  EXPECT_FALSE(match_pattern("/api/v1/logs/{id}", "/api/v1/logs/", params));
  EXPECT_FALSE(match_pattern("/api/v1/logs", "/api/v1/jobs", params));
  EXPECT_FALSE(match_pattern("/api/v1/logs/{id}", "/api/v1/logs/42/", params));
  EXPECT_FALSE(match_pattern("/api/v1/logs/{id}/raw", "/api/v1/logs//raw", params));
  EXPECT_FALSE(match_pattern("/api/v1/logs/{id}/raw", "/api/v1/logs/42/rawx", params));
  EXPECT_FALSE(match_pattern("/api/v1/logs", "/api/v1/log", params));
  EXPECT_FALSE(match_pattern("/api/v1/logs", "", params));
  EXPECT_EQ(params.at("id"), "42") << "a failed match leaves the last captures alone";
  ASSERT_TRUE(match_pattern("/a/{x}/b/{y}", "/a/1/b/22", params));
  EXPECT_EQ(params, (std::map<std::string, std::string, std::less<>>{{"x", "1"}, {"y", "22"}}));
  ASSERT_TRUE(match_pattern("/healthz", "/healthz", params));
  EXPECT_TRUE(params.empty());
}

// A small table: one route with a quick handler that answers only for id 1,
// one without, so that what goes to the handler pool is visible.
std::vector<Route> quick_table(int& quick_calls, int& full_calls) {
  const auto full = [&full_calls](const Request& request, Services&) {
    ++full_calls;
    return json_response(200, "{\"full\":\"" + std::string(request.path_param("id")) + "\"}");
  };
  const auto quick = [&quick_calls](const Request& request, Services&) -> std::optional<Response> {
    ++quick_calls;
    if (request.path_param("id") != "1") return std::nullopt;
    Response response = json_response(200, "{\"quick\":1}");
    response.headers.emplace_back("ETag", "\"q1\"");
    return response;
  };
  std::vector<Route> table;
  table.push_back({"GET", "/api/v1/things/{id}", full, Access::Read, "with a quick handler", {200}, {}, {}, "", quick});
  table.push_back({"GET", "/api/v1/other/{id}", full, Access::Read, "without", {200}});
  return table;
}

TEST_F(DispatchTest, QuickHandlersAnswerOnlyWhenTurnedOnAndTheyAccept) {
  int quick_calls = 0;
  int full_calls = 0;
  const std::vector<Route> table = quick_table(quick_calls, full_calls);
  const auto quickly = [&](std::string_view target, std::vector<std::pair<std::string, std::string>> headers = {}) {
    Request request = make_request("GET", target, std::move(headers), std::string());
    return answer_quickly(request, services_, table);
  };
  EXPECT_FALSE(quickly("/api/v1/things/1")) << "off unless the archive is embedded";
  EXPECT_EQ(quick_calls, 0);
  services_.quick_reads = true;
  std::optional<Response> answered = quickly("/api/v1/things/1");
  ASSERT_TRUE(answered);
  EXPECT_EQ(answered->status, 200);
  EXPECT_EQ(answered->content(), "{\"quick\":1}");
  EXPECT_FALSE(quickly("/api/v1/things/2")) << "declined: the full handler answers";
  EXPECT_FALSE(quickly("/api/v1/other/1")) << "no quick handler";
  EXPECT_FALSE(quickly("/api/v1/nothing")) << "404s and static files are the full dispatch's";
  EXPECT_EQ(quick_calls, 2);
  EXPECT_EQ(full_calls, 0) << "the quick stage never runs a full handler";
  // What dispatch adds to every answer applies to quick ones too.
  std::optional<Response> revalidated = quickly("/api/v1/things/1", {{"If-None-Match", "\"q1\""}});
  ASSERT_TRUE(revalidated);
  EXPECT_EQ(revalidated->status, 304);
  config_.read_token = "secret";
  std::optional<Response> denied = quickly("/api/v1/things/1");
  ASSERT_TRUE(denied);
  EXPECT_EQ(denied->status, 401);
  EXPECT_EQ(quick_calls, 3);
}

TEST_F(DispatchTest, AQuickHandlerThatThrowsIsAProblemNotACrash) {
  std::vector<Route> table = {{"GET", "/api/v1/boom", [](const Request&, Services&) { return json_response(200, "{}"); },
                               Access::Read, "throws", {200}, {}, {}, "",
                               [](const Request&, Services&) -> std::optional<Response> {
                                 throw std::runtime_error("quick handler failed");
                               }}};
  services_.quick_reads = true;
  Request request = make_request("GET", "/api/v1/boom", {}, std::string());
  std::optional<Response> answered = answer_quickly(request, services_, table);
  ASSERT_TRUE(answered);
  EXPECT_EQ(answered->status, 500);
}

TEST(Problem, MapsEveryKindToItsStatus) {
  EXPECT_EQ(status_for(ApiErrorKind::MalformedRequest), 400);
  EXPECT_EQ(status_for(ApiErrorKind::Unauthorized), 401);
  EXPECT_EQ(status_for(ApiErrorKind::Forbidden), 403);
  EXPECT_EQ(status_for(ApiErrorKind::NotFound), 404);
  EXPECT_EQ(status_for(ApiErrorKind::MethodNotAllowed), 405);
  EXPECT_EQ(status_for(ApiErrorKind::Conflict), 409);
  EXPECT_EQ(status_for(ApiErrorKind::PayloadTooLarge), 413);
  EXPECT_EQ(status_for(ApiErrorKind::UnprocessableLog), 422);
  EXPECT_EQ(status_for(ApiErrorKind::AnalysisRefused), 422);
  EXPECT_EQ(status_for(ApiErrorKind::Busy), 503);
  EXPECT_EQ(status_for(ApiErrorKind::Internal), 500);
}

TEST(Problem, InternalDetailIsGeneric) {
  const Response response = problem_response({ApiErrorKind::Internal, "SELECT secret FROM t", {}, {}}, "/x");
  EXPECT_EQ(response.status, 500);
  EXPECT_EQ(response.content_type, "application/problem+json");
  const json body = json::parse(response.body);
  EXPECT_EQ(body.at("instance"), "/x");
  EXPECT_EQ(body.at("detail").get<std::string>().find("secret"), std::string::npos);
}

TEST(ConstantTimeEqual, ComparesContentAndLength) {
  EXPECT_TRUE(constant_time_equal("s3cret", "s3cret"));
  EXPECT_FALSE(constant_time_equal("s3cret", "s3creT"));
  EXPECT_FALSE(constant_time_equal("s3cret", "s3cret2"));
  EXPECT_FALSE(constant_time_equal("", "x"));
}

TEST_F(DispatchTest, UnknownApiPathIsNotFoundProblem) {
  const Response response = call("GET", "/api/v1/nothing");
  EXPECT_EQ(response.status, 404);
  EXPECT_EQ(response.content_type, "application/problem+json");
  EXPECT_EQ(json::parse(response.body).at("status"), 404);
}

TEST_F(DispatchTest, WrongMethodIsMethodNotAllowedWithAllow) {
  const Response response = call("PUT", "/api/v1/logs/1");
  EXPECT_EQ(response.status, 405);
  const std::string allow(response.header("Allow").value_or(""));
  EXPECT_NE(allow.find("GET"), std::string::npos);
  EXPECT_NE(allow.find("PATCH"), std::string::npos);
  EXPECT_NE(allow.find("DELETE"), std::string::npos);
  EXPECT_EQ(allow.find("POST"), std::string::npos);
}

TEST_F(DispatchTest, UnknownIdIsNotFound) {
  EXPECT_EQ(call("GET", "/api/v1/logs/999").status, 404);
  EXPECT_EQ(call("GET", "/api/v1/logs/abc").status, 404);
  EXPECT_EQ(call("GET", "/api/v1/jobs/5").status, 404);
}

TEST_F(DispatchTest, HealthzReportsSchema) {
  const Response response = call("GET", "/healthz");
  ASSERT_EQ(response.status, 200);
  EXPECT_EQ(json::parse(response.body).at("status"), "ok");
}

TEST_F(DispatchTest, WriteTokenGuardsStateChangesOnly) {
  config_.write_token = "w-token";
  EXPECT_EQ(call("POST", "/api/v1/logs", "x").status, 401);
  EXPECT_EQ(call("POST", "/api/v1/logs", "x", {{"Authorization", "Bearer nope"}}).status, 403);
  EXPECT_EQ(call("DELETE", "/api/v1/logs/1", "", {{"Authorization", "Bearer nope"}}).status, 403);
  // Past the gate the request is judged on its merits: an unparseable log.
  EXPECT_EQ(call("POST", "/api/v1/logs", "x", {{"Authorization", "Bearer w-token"}}).status, 422);
  EXPECT_EQ(call("GET", "/api/v1/logs").status, 200);
}

TEST_F(DispatchTest, ReadTokenGuardsReadsButNotHealth) {
  config_.write_token = "w-token";
  config_.read_token = "r-token";
  EXPECT_EQ(call("GET", "/api/v1/logs").status, 401);
  EXPECT_EQ(call("GET", "/api/v1/logs", "", {{"Authorization", "Bearer r-token"}}).status, 200);
  EXPECT_EQ(call("GET", "/api/v1/logs", "", {{"Authorization", "Bearer w-token"}}).status, 200);
  EXPECT_EQ(call("GET", "/api/v1/logs", "", {{"Authorization", "Bearer x"}}).status, 403);
  EXPECT_EQ(call("POST", "/api/v1/logs", "x", {{"Authorization", "Bearer r-token"}}).status, 403);
  EXPECT_EQ(call("GET", "/healthz").status, 200);
}

TEST_F(DispatchTest, RawUploadStoresLogAndQueuesJob) {
  const std::string csv = preset_csv("hard1");
  const Response created = call("POST", "/api/v1/logs?case_label=hard_iron&device_id=hmr-1&tags=a,b&tags=c", csv,
                                {{"Content-Type", "text/csv"}});
  ASSERT_EQ(created.status, 201) << created.body;
  const json body = json::parse(created.body);
  EXPECT_EQ(body.at("log").at("sample_count"), 720);
  EXPECT_EQ(body.at("log").at("case_label"), "hard_iron");
  EXPECT_EQ(body.at("log").at("tags"), json({"a", "b", "c"}));
  EXPECT_EQ(body.at("job").at("state"), "queued");
  EXPECT_EQ(log_count(), 1);

  const Response duplicate =
      call("POST", "/api/v1/logs?device_id=hmr-2", csv, {{"Content-Type", "text/csv"}});
  ASSERT_EQ(duplicate.status, 200) << duplicate.body;
  const json dup = json::parse(duplicate.body);
  EXPECT_TRUE(dup.at("duplicate").get<bool>());
  EXPECT_EQ(dup.at("log").at("id"), body.at("log").at("id"));
  EXPECT_FALSE(dup.at("metadata_differences").empty());
  EXPECT_EQ(log_count(), 1);

  // Before a worker runs, the analysis is pending: 202 with the job.
  const std::string id = std::to_string(body.at("log").at("id").get<std::int64_t>());
  EXPECT_EQ(call("GET", "/api/v1/logs/" + id + "/analysis").status, 202);
}

TEST_F(DispatchTest, MultipartUploadReadsFileAndFields) {
  const std::string csv = preset_csv("original");
  const std::string boundary = "----swinglabBoundary42";
  std::string body;
  const auto field = [&](const std::string& name, const std::string& value) {
    body += "--" + boundary + "\r\nContent-Disposition: form-data; name=\"" + name + "\"\r\n\r\n" + value + "\r\n";
  };
  field("case_label", "original");
  field("session_id", "s-1");
  body += "--" + boundary + "\r\nContent-Disposition: form-data; name=\"file\"; filename=\"run1.csv\"\r\n" +
          "Content-Type: text/csv\r\n\r\n" + csv + "\r\n--" + boundary + "--\r\n";
  const Response created =
      call("POST", "/api/v1/logs", body, {{"Content-Type", "multipart/form-data; boundary=" + boundary}});
  ASSERT_EQ(created.status, 201) << created.body;
  const json log = json::parse(created.body).at("log");
  EXPECT_EQ(log.at("file_name"), "run1.csv");
  EXPECT_EQ(log.at("session_id"), "s-1");
  const Response raw = call("GET", "/api/v1/logs/" + std::to_string(log.at("id").get<int>()) + "/raw");
  EXPECT_EQ(raw.body, csv);
  EXPECT_NE(std::string(raw.header("Content-Disposition").value_or("")).find("run1.csv"), std::string::npos);
}

// A form takes the fields a raw upload takes as query parameters, checked alike.
TEST_F(DispatchTest, MultipartUploadRefusesAFieldTheUploadDoesNotTake) {
  const std::string csv = preset_csv("original", 40);
  const std::string boundary = "----swinglabBoundary43";
  const auto form = [&](const std::string& name, const std::string& value) {
    return "--" + boundary + "\r\nContent-Disposition: form-data; name=\"" + name + "\"\r\n\r\n" + value + "\r\n--" +
           boundary + "\r\nContent-Disposition: form-data; name=\"file\"; filename=\"run1.csv\"\r\n" +
           "Content-Type: text/csv\r\n\r\n" + csv + "\r\n--" + boundary + "--\r\n";
  };
  const std::vector<std::pair<std::string, std::string>> type = {
      {"Content-Type", "multipart/form-data; boundary=" + boundary}};
  const Response unknown = call("POST", "/api/v1/logs", form("device", "van-7"), type);
  ASSERT_EQ(unknown.status, 400) << unknown.body;
  EXPECT_NE(unknown.body.find("device_id"), std::string::npos) << unknown.body;
  EXPECT_EQ(call("POST", "/api/v1/logs", form("instance", "256"), type).status, 400);
  // "-0" is an integer in [0, 255] to the field check, but no instance: the
  // upload's reading options refuse it (a 422, like any unreadable option).
  const Response negative_zero = call("POST", "/api/v1/logs", form("instance", "-0"), type);
  EXPECT_EQ(negative_zero.status, 422) << negative_zero.body;
  EXPECT_NE(negative_zero.body.find("is not a magnetometer instance"), std::string::npos) << negative_zero.body;
  EXPECT_EQ(call("POST", "/api/v1/logs?device=van-7", csv, {{"Content-Type", "text/csv"}}).status, 400);
  EXPECT_EQ(log_count(), 0);
  EXPECT_EQ(call("POST", "/api/v1/logs", form("device_id", "van-7"), type).status, 201);
}

TEST_F(DispatchTest, BadUploadIsUnprocessableWithPositionAndStoresNothing) {
  std::string csv = preset_csv("original", 50);
  const std::size_t third_line = csv.find('\n', csv.find('\n') + 1) + 1;
  csv.replace(csv.find(',', third_line) + 1, 1, "x.y");  // line 3, field mx
  const Response response = call("POST", "/api/v1/logs", csv, {{"Content-Type", "text/csv"}});
  ASSERT_EQ(response.status, 422) << response.body;
  EXPECT_EQ(response.content_type, "application/problem+json");
  const json error = json::parse(response.body).at("errors").at(0);
  EXPECT_EQ(error.at("line"), 3);
  EXPECT_EQ(error.at("column"), 2);
  EXPECT_EQ(log_count(), 0);
}

TEST_F(DispatchTest, MalformedPatchBodyIsBadRequest) {
  const Response created = call("POST", "/api/v1/logs", preset_csv("original", 40));
  ASSERT_EQ(created.status, 201);
  const std::string path = "/api/v1/logs/" + std::to_string(json::parse(created.body).at("log").at("id").get<int>());
  EXPECT_EQ(call("PATCH", path, "{not json").status, 400);
  EXPECT_EQ(call("PATCH", path, R"({"sample_count": 3})").status, 400);
  const Response patched = call("PATCH", path, R"({"notes": "turntable B", "tags": ["x"]})");
  ASSERT_EQ(patched.status, 200);
  EXPECT_EQ(json::parse(patched.body).at("log").at("notes"), "turntable B");
  // 204 has neither body nor a content type claiming JSON (a fuzz finding).
  const Response deleted = call("DELETE", path);
  EXPECT_EQ(deleted.status, 204);
  EXPECT_TRUE(deleted.body.empty());
  EXPECT_TRUE(deleted.content_type.empty());
  EXPECT_EQ(call("GET", path).status, 404);
}

TEST_F(DispatchTest, SamplesDecimationKeepsFirstAndLast) {
  const Response created = call("POST", "/api/v1/logs", preset_csv("original", 500));
  ASSERT_EQ(created.status, 201);
  const std::string path =
      "/api/v1/logs/" + std::to_string(json::parse(created.body).at("log").at("id").get<int>()) + "/samples";
  const json all = json::parse(call("GET", path).body);
  const json some = json::parse(call("GET", path + "?max_points=50").body);
  EXPECT_EQ(all.at("returned"), 500);
  EXPECT_EQ(some.at("returned"), 50);
  EXPECT_EQ(some.at("channels").at("mx").front(), all.at("channels").at("mx").front());
  EXPECT_EQ(some.at("channels").at("mx").back(), all.at("channels").at("mx").back());
  EXPECT_EQ(call("GET", path + "?max_points=abc").status, 400);
  const Response csv = call("GET", path + "?format=csv&max_points=10");
  EXPECT_EQ(std::count(csv.body.begin(), csv.body.end(), '\n'), 11);
}

TEST_F(DispatchTest, ListFiltersAndPages) {
  ASSERT_EQ(call("POST", "/api/v1/logs?device_id=a", preset_csv("original", 40, 1)).status, 201);
  ASSERT_EQ(call("POST", "/api/v1/logs?device_id=b", preset_csv("original", 40, 2)).status, 201);
  ASSERT_EQ(call("POST", "/api/v1/logs?device_id=b", preset_csv("original", 40, 3)).status, 201);
  const json page = json::parse(call("GET", "/api/v1/logs?device=b&limit=1").body);
  EXPECT_EQ(page.at("total"), 2);
  EXPECT_EQ(page.at("items").size(), 1U);
  EXPECT_EQ(call("GET", "/api/v1/logs?sort=bogus").status, 400);
  EXPECT_EQ(call("GET", "/api/v1/logs?limit=0").status, 400);
}

TEST_F(DispatchTest, OpenApiListsExactlyTheRoutes) {
  const Response response = call("GET", "/api/v1/openapi.json");
  ASSERT_EQ(response.status, 200);
  const json document = json::parse(response.body);
  std::set<std::pair<std::string, std::string>> documented;
  for (const auto& [path, operations] : document.at("paths").items()) {
    for (const auto& [method, operation] : operations.items()) documented.emplace(path, method);
  }
  std::set<std::pair<std::string, std::string>> routed;
  for (const Route& route : routes()) {
    std::string method = route.method;
    for (char& c : method) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    routed.emplace(route.pattern, method);
  }
  EXPECT_EQ(documented, routed);
}

TEST_F(DispatchTest, MetricsCountRequestsJobsAndLogs) {
  metrics_.observe(200, 0.002);
  metrics_.observe(404, 0.0005);
  ASSERT_EQ(call("POST", "/api/v1/logs", preset_csv("original", 40)).status, 201);
  const std::string text = call("GET", "/metrics").body;
  EXPECT_NE(text.find("swinglab_http_requests_total{status=\"404\"} 1"), std::string::npos);
  EXPECT_NE(text.find("swinglab_http_request_duration_seconds_count 2"), std::string::npos);
  EXPECT_NE(text.find("swinglab_jobs{state=\"queued\"} 1"), std::string::npos);
  EXPECT_NE(text.find("swinglab_logs_stored 1"), std::string::npos);
}

TEST_F(DispatchTest, StaticFilesFallBackToIndexAndRefuseTraversal) {
  const std::filesystem::path root = std::filesystem::temp_directory_path() / "swinglab-web-test";
  std::filesystem::create_directories(root / "assets");
  std::ofstream(root / "index.html") << "<html>index</html>";
  std::ofstream(root / "assets" / "app.js") << "console.log(1)";
  config_.web_root = root.string();
  const Response page = call("GET", "/logs/42");
  EXPECT_EQ(page.status, 200);
  EXPECT_EQ(page.body, "<html>index</html>");
  EXPECT_EQ(page.content_type, "text/html; charset=utf-8");
  const Response script = call("GET", "/assets/app.js");
  EXPECT_EQ(script.body, "console.log(1)");
  EXPECT_EQ(script.content_type, "text/javascript; charset=utf-8");
  EXPECT_EQ(call("GET", "/../etc/passwd").status, 400);
  EXPECT_EQ(call("GET", "/assets/%2e%2e/%2e%2e/etc/passwd").status, 400);
  EXPECT_EQ(call("POST", "/index.html").status, 405);
  std::filesystem::remove_all(root);
}

TEST(Multipart, RefusesMissingClosingDelimiter) {
  const std::string body = "--b\r\nContent-Disposition: form-data; name=\"file\"\r\n\r\ndata";
  EXPECT_FALSE(parse_multipart(body, "b").has_value());
  EXPECT_EQ(multipart_boundary("multipart/form-data; boundary=\"abc\"").value_or(""), "abc");
  EXPECT_FALSE(multipart_boundary("text/csv").has_value());
}

}  // namespace
}  // namespace swinglab::server
