// Health, metrics and the OpenAPI document (generated from the route table, so
// the description cannot drift from the router).
#include <set>

#include <nlohmann/json.hpp>

#include "server/api_dto.hpp"
#include "server/api_handlers.hpp"
#include "server/problem.hpp"
#include "server/router.hpp"

namespace swinglab::server {

using nlohmann::json;

Response handle_healthz(const Request& request, Services& services) {
  storage::Result<int> version = services.store.schema_version();
  if (!version) {
    return problem_response({ApiErrorKind::Busy, "The database does not answer: " + version.error().message, {}, {}},
                            request.path);
  }
  return json_response(200, json{{"status", "ok"}, {"schema_version", *version}}.dump());
}

Response handle_metrics(const Request& request, Services& services) {
  storage::Result<storage::JobCounts> jobs = services.store.count_jobs_by_state();
  if (!jobs) return storage_problem(jobs.error(), request);
  storage::Result<std::int64_t> logs = services.store.count_logs();
  if (!logs) return storage_problem(logs.error(), request);
  std::expected<std::int64_t, storage::StorageError> due = count_devices_due(services);
  if (!due) return storage_problem(due.error(), request);
  std::string text = services.metrics.prometheus_text();
  text += "# HELP swinglab_jobs Jobs in the database, by state.\n# TYPE swinglab_jobs gauge\n";
  text += "swinglab_jobs{state=\"queued\"} " + std::to_string(jobs->queued) + '\n';
  text += "swinglab_jobs{state=\"running\"} " + std::to_string(jobs->running) + '\n';
  text += "swinglab_jobs{state=\"succeeded\"} " + std::to_string(jobs->succeeded) + '\n';
  text += "swinglab_jobs{state=\"failed\"} " + std::to_string(jobs->failed) + '\n';
  text += "# HELP swinglab_logs_stored Rotation logs in the archive.\n# TYPE swinglab_logs_stored gauge\n";
  text += "swinglab_logs_stored " + std::to_string(*logs) + '\n';
  text += "# HELP swinglab_devices_due Devices due a swing: interval passed, calibration changed or out of tolerance.\n"
          "# TYPE swinglab_devices_due gauge\n";
  text += "swinglab_devices_due " + std::to_string(*due) + '\n';
  Response response;
  response.content_type = "text/plain; version=0.0.4; charset=utf-8";
  response.body = std::move(text);
  return response;
}

namespace {

std::string reason_for(int status) {
  switch (status) {
    case 200: return "OK";
    case 201: return "Created";
    case 202: return "Accepted: a job is queued or running";
    case 204: return "Deleted";
    case 400: return "Malformed request (problem+json)";
    case 401: return "Token required (problem+json)";
    case 403: return "Wrong token (problem+json)";
    case 404: return "Unknown id (problem+json)";
    case 409: return "Illegal state (problem+json)";
    case 413: return "Body too large (problem+json)";
    case 422: return "Unparseable log or refused analysis (problem+json, errors[] with line/column)";
    case 503: return "Database busy (problem+json)";
    default: return "See problem+json";
  }
}

json openapi_document() {
  json paths = json::object();
  for (const Route& route : routes()) {
    json operation = {{"summary", route.summary},
                      {"operationId", to_lower(route.method) + route.pattern}};
    json parameters = json::array();
    std::size_t start = 0;
    while ((start = route.pattern.find('{', start)) != std::string::npos) {
      const std::size_t end = route.pattern.find('}', start);
      parameters.push_back({{"name", route.pattern.substr(start + 1, end - start - 1)},
                            {"in", "path"},
                            {"required", true},
                            {"schema", route.pattern.starts_with("/api/v1/sessions/") ? json{{"type", "string"}} : json{{"type", "integer"}, {"minimum", 1}}}});
      start = end;
    }
    for (const std::string& name : route.query) {
      parameters.push_back({{"name", name}, {"in", "query"}, {"required", false}, {"schema", {{"type", "string"}}}});
    }
    if (!parameters.empty()) operation["parameters"] = std::move(parameters);
    json responses = json::object();
    std::set<int> statuses(route.statuses.begin(), route.statuses.end());
    if (route.access != Access::Open) statuses.insert({401, 403});
    for (int status : statuses) responses[std::to_string(status)] = {{"description", reason_for(status)}};
    operation["responses"] = std::move(responses);
    if (route.access != Access::Open) operation["security"] = json::array({json{{"bearer", json::array()}}});
    if (route.method == "POST" || route.method == "PATCH") {
      json content = {{"application/json", {{"schema", {{"type", "object"}}}}}};
      if (route.pattern == "/api/v1/logs") {
        content = {{"multipart/form-data", {{"schema", {{"type", "object"}}}}},
                   {"text/csv", {{"schema", {{"type", "string"}}}}},
                   {"application/json", {{"schema", {{"type", "object"}}}}},
                   {"text/plain", {{"schema", {{"type", "string"}}}}}};
      }
      operation["requestBody"] = {{"required", route.method == "PATCH" || route.pattern == "/api/v1/logs"},
                                  {"content", std::move(content)}};
    }
    paths[route.pattern][to_lower(route.method)] = std::move(operation);
  }
  return json{{"openapi", "3.1.0"},
              {"info",
               {{"title", "swinglab"},
                {"version", "1"},
                {"description", "Magnetic compass calibration from rotation logs; errors are RFC 9457 problems."}}},
              {"components", {{"securitySchemes", {{"bearer", {{"type", "http"}, {"scheme", "bearer"}}}}}}},
              {"paths", std::move(paths)}};
}

}  // namespace

Response handle_openapi(const Request&, Services&) { return json_response(200, openapi_document().dump(2)); }

}  // namespace swinglab::server
