// The API contract a fleet client relies on: one parameter vocabulary with its
// types enforced, dates checked, absolute problem types documented on a page
// the server serves, CORS for configured origins only, and an OpenAPI
// document that describes all of it. Dispatch-level, without sockets.
#include <gtest/gtest.h>
#include <cctype>
#include <chrono>
#include <nlohmann/json.hpp>

#include "ingest/parse.hpp"
#include "pipeline/analyze.hpp"
#include "pipeline/batch.hpp"
#include "pipeline/log_filter.hpp"
#include "server/metrics.hpp"
#include "server/problem.hpp"
#include "server/router.hpp"
#include "server/services.hpp"
#include "simulation/presets.hpp"
#include "simulation/simulator.hpp"
#include "storage/store.hpp"

namespace swinglab::server {
namespace {

using nlohmann::json;
using Headers = std::vector<std::pair<std::string, std::string>>;

std::string original_csv(std::uint64_t seed = 3) {
  std::expected<simulation::SwingSpec, simulation::SimulationError> spec = simulation::preset("original");
  if (!spec) ADD_FAILURE() << spec.error().message;
  spec->sample_count = 90;
  std::expected<simulation::SimulatedLog, simulation::SimulationError> log = simulation::simulate(*spec, seed);
  if (!log) ADD_FAILURE() << log.error().message;
  return ingest::write_csv(log->table, "uT");
}

class ApiContract : public ::testing::Test {
 protected:
  ApiContract() : store_(std::move(*storage::Store::open(":memory:"))), services_{store_, config_, metrics_, {}} {}

  Response call(std::string method, std::string_view target, std::string body = {}, Headers headers = {}) {
    return dispatch(make_request(std::move(method), target, std::move(headers), std::move(body)), services_);
  }

  json problem(const Response& response, int status) {
    EXPECT_EQ(response.status, status) << response.body;
    EXPECT_EQ(response.content_type, "application/problem+json");
    return json::parse(response.body, nullptr, false);
  }

  // Each upload is a different simulated swing, so none is a duplicate.
  std::int64_t upload(std::string_view query) {
    const Response created =
        call("POST", "/api/v1/logs?" + std::string(query), original_csv(++uploads_), {{"content-type", "text/csv"}});
    EXPECT_EQ(created.status, 201) << created.body;
    return json::parse(created.body).at("log").at("id").get<std::int64_t>();
  }

  std::int64_t total(std::string_view query) {
    const Response listed = call("GET", "/api/v1/logs?" + std::string(query));
    EXPECT_EQ(listed.status, 200) << listed.body;
    return json::parse(listed.body).at("total").get<std::int64_t>();
  }

  ServerConfig config_;
  Metrics metrics_;
  storage::Store store_;
  Services services_;
  std::uint64_t uploads_ = 100;
};

TEST_F(ApiContract, UnknownQueryParameterIsRefusedWithItsNameAndTheKnownOnes) {
  upload("file_name=a.csv&session_id=s1");
  // The name of the upload's field on the list: before, this returned every log.
  const json refused = problem(call("GET", "/api/v1/logs?sesion_id=s1"), 400);
  const std::string detail = refused.at("detail");
  EXPECT_NE(detail.find("\"sesion_id\""), std::string::npos) << detail;
  EXPECT_NE(detail.find("session_id"), std::string::npos) << detail;
  // Deprecated aliases are not offered.
  EXPECT_EQ(detail.find(" session,"), std::string::npos) << detail;
  EXPECT_EQ(problem(call("GET", "/api/v1/jobs?stat=queued"), 400).at("detail").get<std::string>().find("state"),
            std::string("Unknown query parameter \"stat\"; this route takes: ").size());
  problem(call("GET", "/api/v1/openapi.json?x=1"), 400);
}

TEST_F(ApiContract, UploadAndListShareTheVocabularyAndTheOldNamesStillWork) {
  upload("file_name=a.csv&session_id=s1&device_id=van-1");
  upload("file_name=b.csv&session_id=s2&device_id=van-2");
  EXPECT_EQ(total("session_id=s1"), 1);
  EXPECT_EQ(total("device_id=van-2"), 1);
  EXPECT_EQ(total("session=s1"), 1);  // deprecated alias, one version
  EXPECT_EQ(total("device=van-1"), 1);
  EXPECT_EQ(total(""), 2);
  // The reprocess filter takes the same names and stores the canonical ones.
  std::expected<pipeline::ReprocessRequest, pipeline::ParametersError> request =
      pipeline::parse_reprocess_request(R"({"filter":{"session":"s1","device_id":"van-1"}})");
  ASSERT_TRUE(request) << request.error().message;
  EXPECT_EQ(json::parse(pipeline::reprocess_request_text(*request)).at("filter"),
            json({{"device_id", "van-1"}, {"session_id", "s1"}}));
}

TEST_F(ApiContract, InvalidDatesAreRefusedNamingTheParameter) {
  for (const char* bad : {"2026-13-01", "yesterday", "2026-02-30", "2026-12-01T25:00:00Z", "2026-12-01T10:00:00"}) {
    const json refused = problem(call("GET", std::string("/api/v1/logs?from=") + bad), 400);
    EXPECT_NE(refused.at("detail").get<std::string>().find("from"), std::string::npos) << bad;
  }
  const json to = problem(call("GET", "/api/v1/devices/van/history?to=2026-00-10"), 400);
  EXPECT_NE(to.at("detail").get<std::string>().find("month 0 is not 1-12"), std::string::npos) << to.dump();
  const json reprocess = problem(call("POST", "/api/v1/reprocess", R"({"filter":{"to":"soon"}})"), 400);
  EXPECT_NE(reprocess.at("detail").get<std::string>().find("to \"soon\""), std::string::npos) << reprocess.dump();
}

TEST(CanonicalTimestamp, DatesAndOffsetsBecomeUtcWithMilliseconds) {
  EXPECT_EQ(pipeline::canonical_timestamp("2026-12-01"), "2026-12-01T00:00:00.000Z");
  EXPECT_EQ(pipeline::canonical_timestamp("2026-12-01T08:30Z"), "2026-12-01T08:30:00.000Z");
  EXPECT_EQ(pipeline::canonical_timestamp("2026-12-01T00:30:00.25+01:00"), "2026-11-30T23:30:00.250Z");
  EXPECT_EQ(pipeline::canonical_timestamp("2024-02-29T23:00:00-02:00"), "2024-03-01T01:00:00.000Z");
  EXPECT_FALSE(pipeline::canonical_timestamp("2025-02-29"));
  EXPECT_FALSE(pipeline::canonical_timestamp("2026-12-01T08:30:00+0100"));
  EXPECT_FALSE(pipeline::canonical_timestamp("2026-12-01T08:30:00Zjunk"));
}

TEST_F(ApiContract, DateFiltersCompareInstantsWhateverTheOffset) {
  const std::int64_t id = upload("file_name=a.csv");
  const std::string at = json::parse(call("GET", "/api/v1/logs/" + std::to_string(id)).body).at("log").at("uploaded_at");
  // A date is midnight UTC; an offset moves the instant, not the text.
  const std::string day = at.substr(0, 10);
  EXPECT_EQ(total("from=" + day), 1);
  EXPECT_EQ(total("to=" + day), 0);
  EXPECT_EQ(total("from=2999-01-01T00:00:00%2B01:00"), 0);
  EXPECT_EQ(total("to=2999-01-01T00:00:00-05:00"), 1);
}

TEST_F(ApiContract, TypedParametersAreCheckedBeforeTheHandler) {
  const std::int64_t id = upload("file_name=a.csv");
  const std::string samples = "/api/v1/logs/" + std::to_string(id) + "/samples";
  EXPECT_NE(problem(call("GET", samples + "?max_points=1"), 400).at("detail").get<std::string>().find("max_points"),
            std::string::npos);
  EXPECT_NE(problem(call("GET", samples + "?format=xml"), 400).at("detail").get<std::string>().find("json, csv"),
            std::string::npos);
  EXPECT_EQ(call("GET", samples + "?format=csv&max_points=10").status, 200);
  EXPECT_NE(problem(call("GET", "/api/v1/devices?due=yes"), 400).at("detail").get<std::string>().find("true or false"),
            std::string::npos);
  EXPECT_NE(problem(call("GET", "/api/v1/logs?limit=0"), 400).at("detail").get<std::string>().find("[1, 1000]"),
            std::string::npos);
  // A long hostile value is quoted back only in part.
  const std::string long_value(5000, 'x');
  EXPECT_LT(problem(call("GET", "/api/v1/logs?order=" + long_value), 400).at("detail").get<std::string>().size(), 200U);
}

TEST_F(ApiContract, ProblemTypesAreAbsoluteAndDocumentedOnAServedPage) {
  const json missing = problem(call("GET", "/api/v1/logs/999", {}, {{"host", "swing.example:8080"}}), 404);
  EXPECT_EQ(missing.at("type"), "http://swing.example:8080/docs/problems#not-found");
  // A Host that is not a host name never reaches the URI.
  const json hostile = problem(call("GET", "/api/v1/logs/999", {}, {{"host", "evil\"<x>"}}), 404);
  EXPECT_EQ(hostile.at("type"), "http://localhost/docs/problems#not-found");
  config_.public_url = "https://swinglab.example.com/";
  EXPECT_EQ(problem(call("GET", "/api/v1/logs/999"), 404).at("type"),
            "https://swinglab.example.com/docs/problems#not-found");

  const Response page = call("GET", "/docs/problems");
  ASSERT_EQ(page.status, 200);
  EXPECT_EQ(page.content_type, "text/html; charset=utf-8");
  for (ApiErrorKind kind : all_error_kinds()) {
    EXPECT_NE(page.body.find("id=\"" + std::string(type_slug(kind)) + "\""), std::string::npos) << type_slug(kind);
    EXPECT_FALSE(std::string(advice_for(kind)).empty()) << type_slug(kind);
  }
}

TEST_F(ApiContract, CorsIsOffByDefaultAndAnsweredForConfiguredOrigins) {
  const Headers preflight = {{"origin", "https://fleet.example.com"},
                             {"access-control-request-method", "POST"},
                             {"host", "127.0.0.1:8080"}};
  const Response closed = call("OPTIONS", "/api/v1/logs", {}, preflight);
  EXPECT_EQ(closed.status, 204);
  EXPECT_EQ(closed.header("allow"), "POST, GET, OPTIONS");
  EXPECT_FALSE(closed.header("access-control-allow-origin"));
  // Without the setting a write from that origin is still refused as cross-site.
  const Headers write = {{"origin", "https://fleet.example.com"}, {"host", "127.0.0.1:8080"},
                         {"content-type", "text/csv"}};
  EXPECT_EQ(call("POST", "/api/v1/logs?file_name=a.csv", original_csv(), write).status, 403);

  config_.cors_origins = {"https://fleet.example.com"};
  const Response open = call("OPTIONS", "/api/v1/logs", {}, preflight);
  EXPECT_EQ(open.status, 204);
  EXPECT_EQ(open.header("access-control-allow-origin"), "https://fleet.example.com");
  EXPECT_EQ(open.header("access-control-allow-methods"), "POST, GET, OPTIONS");
  EXPECT_EQ(open.header("access-control-allow-headers"), "Content-Type, If-None-Match");  // no token: no Authorization
  EXPECT_FALSE(open.header("access-control-allow-credentials"));
  const Response created = call("POST", "/api/v1/logs?file_name=a.csv", original_csv(), write);
  EXPECT_EQ(created.status, 201) << created.body;
  EXPECT_EQ(created.header("access-control-allow-origin"), "https://fleet.example.com");
  EXPECT_EQ(created.header("vary"), "Origin");
  // Another origin gets no CORS headers and stays refused.
  const Headers other = {{"origin", "https://evil.example"}, {"host", "127.0.0.1:8080"}};
  EXPECT_FALSE(call("GET", "/api/v1/logs", {}, other).header("access-control-allow-origin"));
  EXPECT_EQ(call("DELETE", "/api/v1/logs/1", {}, other).status, 403);

  config_.write_token = "secret";
  EXPECT_EQ(call("OPTIONS", "/api/v1/logs", {}, preflight).header("access-control-allow-headers"),
            "Content-Type, If-None-Match, Authorization");
  // The preflight itself needs no token; the request after it does.
  Headers tokenless = write;
  EXPECT_EQ(call("POST", "/api/v1/logs?file_name=b.csv", original_csv(), tokenless).status, 401);
}

TEST_F(ApiContract, OpenApiDescribesTypesAliasesSecurityAndProblems) {
  const json document = json::parse(call("GET", "/api/v1/openapi.json").body);
  EXPECT_FALSE(document.at("servers").empty());
  EXPECT_TRUE(document.at("info").contains("license"));
  std::set<std::string> operation_ids;
  for (const auto& [path, operations] : document.at("paths").items()) {
    for (const auto& [method, operation] : operations.items()) {
      const std::string id = operation.at("operationId");
      EXPECT_EQ(id.find_first_not_of("abcdefghijklmnopqrstuvwxyz0123456789_"), std::string::npos) << id;
      EXPECT_TRUE(operation_ids.insert(id).second) << id;
      EXPECT_TRUE(operation.contains("security")) << path;
      bool has_4xx = false;
      for (const auto& [status, response] : operation.at("responses").items()) {
        if (status.starts_with('4')) {
          has_4xx = true;
          EXPECT_TRUE(response.at("content").contains("application/problem+json")) << path << ' ' << status;
        }
      }
      EXPECT_TRUE(has_4xx) << path;
    }
  }
  EXPECT_EQ(document.at("paths").at("/healthz").at("get").at("security"), json::array());
  const json& list = document.at("paths").at("/api/v1/logs").at("get").at("parameters");
  std::map<std::string, json> by_name;
  for (const json& p : list) by_name[p.at("name")] = p;
  EXPECT_EQ(by_name.at("limit").at("schema").at("type"), "integer");
  EXPECT_EQ(by_name.at("limit").at("schema").at("maximum"), storage::kMaxPageLimit);
  EXPECT_EQ(by_name.at("order").at("schema").at("enum"), json({"asc", "desc"}));
  EXPECT_TRUE(by_name.at("session").at("deprecated").get<bool>());
  EXPECT_FALSE(by_name.at("session_id").contains("deprecated"));
  EXPECT_EQ(document.at("paths").at("/api/v1/reprocess").at("post").at("requestBody").at("required"), false);
  EXPECT_EQ(document.at("paths").at("/api/v1/comparisons").at("post").at("requestBody").at("required"), true);
}

// Every JSON body, answered or sent, is a named schema of components/schemas
// (written from the field tables), and every operation documents 405.
TEST_F(ApiContract, EveryJsonBodyIsDescribedByANamedSchema) {
  const json document = json::parse(call("GET", "/api/v1/openapi.json").body);
  const json& schemas = document.at("components").at("schemas");
  const auto named = [&](const json& schema, const std::string& where) {
    ASSERT_TRUE(schema.contains("$ref")) << where << ": " << schema.dump();
    const std::string ref = schema.at("$ref");
    EXPECT_TRUE(schemas.contains(ref.substr(ref.rfind('/') + 1))) << where << ": " << ref;
  };
  for (const auto& [path, operations] : document.at("paths").items()) {
    for (const auto& [method, operation] : operations.items()) {
      const std::string where = method + ' ' + path;
      EXPECT_TRUE(operation.at("responses").contains("405")) << where;
      for (const auto& [status, response] : operation.at("responses").items()) {
        if (!response.contains("content") || !response.at("content").contains("application/json")) continue;
        if (path == "/api/v1/openapi.json") continue;  // the document itself
        named(response.at("content").at("application/json").at("schema"), where + ' ' + status);
      }
      if (operation.contains("requestBody")) {
        const json& content = operation.at("requestBody").at("content");
        named(content.contains("multipart/form-data") ? content.at("multipart/form-data").at("schema")
                                                      : content.at("application/json").at("schema"),
              where + " request");
      }
    }
  }
  // Closed objects: a field the table does not name is refused by a validator.
  for (const char* name : {"Log", "Job", "ServedAnalysis", "Ellipse", "DeviationReport", "Comparison",
                           "CalibrationDocument", "LogPage", "AnalysisParameters"}) {
    ASSERT_TRUE(schemas.contains(name)) << name;
    EXPECT_EQ(schemas.at(name).at("additionalProperties"), false) << name;
  }
  // The same table writes the body: a served log has exactly the schema's fields.
  const std::int64_t id = upload("file_name=fields.csv&unit=uT");
  const json log = json::parse(call("GET", "/api/v1/logs/" + std::to_string(id)).body).at("log");
  std::set<std::string> written, described;
  for (const auto& [key, value] : log.items()) written.insert(key);
  for (const auto& [key, value] : schemas.at("Log").at("properties").items()) described.insert(key);
  EXPECT_EQ(written, described);
  EXPECT_EQ(schemas.at("Log").at("properties").at("uploaded_at").at("format"), "date-time");
  EXPECT_EQ(schemas.at("Job").at("properties").at("log_id").at("type"), json({"integer", "null"}));
}

}  // namespace
}  // namespace swinglab::server

namespace swinglab::server {
namespace {

// The analysis options given at upload are the job's parameters, and a
// reprocess of that log keeps them unless its body names others.
TEST_F(ApiContract, UploadParametersAreAnalysedAndKeptByAReprocess) {
  const std::string chosen = R"({"reference_mode":"uniform_rotation","rate_mode":"whole_turns"})";
  const std::int64_t id = upload("parameters=" + percent_encode_except(chosen, [](unsigned char c) {
                                   return std::isalnum(c) != 0 || c == '_';
                                 }));
  // The parameters of the log's latest job, after a worker has run it.
  const auto run_latest_job = [&]() -> std::optional<pipeline::AnalysisParameters> {
    storage::Result<std::optional<storage::JobRecord>> claimed = store_.claim_next_job(std::chrono::seconds(60));
    if (!claimed || !*claimed) return std::nullopt;
    std::expected<pipeline::AnalysisParameters, pipeline::ParametersError> parameters =
        pipeline::parse_analysis_parameters((*claimed)->payload);
    if (!parameters || !pipeline::run_analysis(store_, id, *parameters)) return std::nullopt;
    if (!store_.finish_job((*claimed)->id, storage::JobOutcome::Succeeded)) return std::nullopt;
    return *parameters;
  };
  const std::optional<pipeline::AnalysisParameters> queued = run_latest_job();
  ASSERT_TRUE(queued.has_value());
  EXPECT_EQ(queued->reference_mode, analysis::ReferenceMode::UniformRotation);
  EXPECT_EQ(queued->rate_mode, analysis::RateMode::WholeTurns);

  const std::string reprocess = "/api/v1/logs/" + std::to_string(id) + "/analysis";
  ASSERT_EQ(call("POST", reprocess).status, 202);
  EXPECT_EQ(run_latest_job(), queued);  // kept from the stored result

  const Response other =
      call("POST", reprocess, R"({"parameters":{"reference_mode":"column"}})", {{"content-type", "application/json"}});
  ASSERT_EQ(other.status, 202) << other.body;
  const std::optional<pipeline::AnalysisParameters> named = run_latest_job();
  ASSERT_TRUE(named.has_value());
  EXPECT_EQ(named->reference_mode, analysis::ReferenceMode::Column);
  EXPECT_EQ(named->rate_mode, analysis::RateMode::Auto);
  problem(call("POST", reprocess, R"({"parameter":{}})"), 400);
}

TEST_F(ApiContract, BadUploadParametersAreRefusedBeforeAnythingIsStored) {
  const auto refused = [&](const std::string& parameters) {
    const Response response = call("POST", "/api/v1/logs?parameters=" + parameters, original_csv(7),
                                   {{"content-type", "text/csv"}});
    return problem(response, 400).at("detail").get<std::string>();
  };
  EXPECT_NE(refused("%7B%22reference_mod%22%3A%22column%22%7D").find("reference_mod"), std::string::npos);
  EXPECT_NE(refused("%7B%22reference_mode%22%3A%22sideways%22%7D").find("sideways"), std::string::npos);
  EXPECT_NE(refused("not-json").find("parameters"), std::string::npos);
  EXPECT_NE(refused(std::string(5000, '[')).find("4096"), std::string::npos);
  EXPECT_EQ(total(""), 0);
}

}  // namespace
}  // namespace swinglab::server
