// Health, metrics and the OpenAPI document (generated from the route table, so
// the description cannot drift from the router).
#include <set>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "pipeline/version.hpp"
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
  return json_response(200, write_body(Health{*version}));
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

json param_schema(const QueryParam& param) {
  switch (param.type) {
    case ParamType::String: return {{"type", "string"}};
    case ParamType::Integer:
      return {{"type", "integer"}, {"format", "int64"}, {"minimum", param.min}, {"maximum", param.max}};
    case ParamType::Boolean: return {{"type", "boolean"}};
    case ParamType::Timestamp:
      // A date alone is midnight UTC; the pattern admits both forms.
      return {{"type", "string"},
              {"pattern", R"(^\d{4}-\d{2}-\d{2}([Tt ]\d{2}:\d{2}(:\d{2}([.,]\d+)?)?([Zz]|[+-]\d{2}:\d{2}))?$)"},
              {"examples", json::array({"2026-12-01", "2026-12-01T08:30:00Z"})}};
    case ParamType::Enum: return {{"type", "string"}, {"enum", param.values}};
  }
  return {{"type", "string"}};
}

namespace {

std::string reason_for(int status) {
  switch (status) {
    case 200: return "OK";
    case 201: return "Created";
    case 202: return "Accepted: a job is queued or running";
    case 204: return "Deleted";
    case 304: return "Not modified: the If-None-Match tag is still current (no body)";
    case 400: return "Malformed request (problem+json)";
    case 401: return "Token required (problem+json)";
    case 403: return "Wrong token (problem+json)";
    case 404: return "Unknown id (problem+json)";
    case 409: return "Illegal state (problem+json)";
    case 413: return "Body too large (problem+json)";
    case 422: return "Unparseable log or refused analysis (problem+json, errors[] with line/column)";
    case 500: return "Internal error (problem+json)";
    case 503: return "Database busy (problem+json)";
    case 507: return "No room for the request body on the server (problem+json)";
    case 405: return "Method not allowed on this path (problem+json, Allow header)";
    default: return "See problem+json";
  }
}

json parameters_of(const Route& route) {
  json parameters = json::array();
  std::size_t start = 0;
  while ((start = route.pattern.find('{', start)) != std::string::npos) {
    const std::size_t end = route.pattern.find('}', start);
    const bool text_id = route.pattern.starts_with("/api/v1/sessions/") || route.pattern.starts_with("/api/v1/devices/");
    parameters.push_back({{"name", route.pattern.substr(start + 1, end - start - 1)},
                          {"in", "path"},
                          {"required", true},
                          {"description", text_id ? "The id as given at upload" : "The numeric id"},
                          {"schema", text_id ? json{{"type", "string"}}
                                             : json{{"type", "integer"}, {"format", "int64"}, {"minimum", 1}}}});
    start = end;
  }
  for (const QueryParam& param : route.query) {
    json item = {{"name", param.name}, {"in", "query"}, {"required", false}, {"schema", param_schema(param)}};
    item["description"] = param.alias_of.empty() ? param.description
                                                 : param.description + " (kept for one version; use " +
                                                       param.alias_of + ")";
    if (!param.alias_of.empty()) item["deprecated"] = true;
    parameters.push_back(std::move(item));
  }
  return parameters;
}

// "get_api_v1_logs_id": URL-safe, unique per method and path.
std::string operation_id(const Route& route) {
  std::string id = to_lower(route.method);
  for (char c : route.pattern) {
    const bool alnum = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9');
    if (alnum) {
      id += c;
    } else if (!id.ends_with('_')) {
      id += '_';
    }
  }
  while (id.ends_with('_')) id.pop_back();
  return id;
}

json schema_ref(const std::string& name) { return {{"$ref", "#/components/schemas/" + name}}; }

json success_content(const Route& route, int status) {
  if (status == 204 || status == 304) return nullptr;
  if (route.pattern == "/metrics") return {{"text/plain", {{"schema", {{"type", "string"}}}}}};
  if (route.pattern == "/docs/problems") return {{"text/html", {{"schema", {{"type", "string"}}}}}};
  if (route.pattern.ends_with("/raw")) {
    return {{"application/octet-stream", {{"schema", {{"type", "string"}, {"format", "binary"}}}}}};
  }
  json schema = {{"type", "object"}};
  for (const auto& [code, name] : route.bodies) {
    if (code == status) schema = schema_ref(name);
  }
  json content = {{"application/json", {{"schema", std::move(schema)}}}};
  if (route.pattern.ends_with("/samples")) content["text/csv"] = {{"schema", {{"type", "string"}}}};
  if (route.pattern.ends_with("/calibration")) {
    content["text/plain"] = {{"schema", {{"type", "string"}, {"description", "ardupilot, px4 or c-header"}}}};
  }
  return content;
}

json responses_of(const Route& route) {
  std::set<int> statuses(route.statuses.begin(), route.statuses.end());
  // Dispatch refuses unknown or mistyped query parameters on every route, a
  // method the path does not take with 405, and answers 500 for a failure of
  // its own; a busy database is 503.
  statuses.insert({400, 405, 500, 503});
  if (route.access != Access::Open) statuses.insert({401, 403});
  // Any body over the server's limit is refused before the handler runs.
  if (route.method == "POST" || route.method == "PATCH") statuses.insert(413);
  json responses = json::object();
  for (int status : statuses) {
    json response = {{"description", reason_for(status)}};
    if (status >= 400) {
      response["content"] = {{"application/problem+json", {{"schema", schema_ref("Problem")}}}};
    } else if (json content = success_content(route, status); !content.is_null()) {
      response["content"] = std::move(content);
    }
    if (status == 405) response["headers"] = {{"Allow", {{"description", "The methods the path takes"}, {"schema", {{"type", "string"}}}}}};
    responses[std::to_string(status)] = std::move(response);
  }
  return responses;
}

json request_body_of(const Route& route) {
  json content = {{"application/json", {{"schema", schema_ref(route.request_body)}}}};
  if (route.pattern == "/api/v1/logs") {
    // A raw body takes the form's fields as query parameters.
    content = {{"multipart/form-data", {{"schema", schema_ref(route.request_body)}}},
               {"text/csv", {{"schema", {{"type", "string"}}}}},
               {"application/json", {{"schema", {{"type", "string"}, {"description", "A JSON log file"}}}}},
               {"text/plain", {{"schema", {{"type", "string"}}}}},
               {"application/octet-stream", {{"schema", {{"type", "string"}, {"format", "binary"}}}}}};
  }
  // A reprocess (every log with the defaults, or one log with its kept
  // parameters) may come without a body.
  const bool optional = route.pattern == "/api/v1/reprocess" || route.pattern == "/api/v1/logs/{id}/analysis";
  return {{"required", !optional}, {"content", std::move(content)}};
}

// Every $ref of `value` names a schema of `components` (a table and a route
// that disagree are a bug, found by the contract tests).
void check_refs(const json& value, const json& components) {
  if (value.is_object()) {
    if (auto ref = value.find("$ref"); ref != value.end()) {
      const std::string name = ref->get<std::string>().substr(std::string("#/components/schemas/").size());
      if (!components.contains(name)) throw std::logic_error("OpenAPI: no schema named " + name);
    }
    for (const auto& item : value) check_refs(item, components);
  } else if (value.is_array()) {
    for (const auto& item : value) check_refs(item, components);
  }
}

json problem_schema() {
  return {{"type", "object"},
          {"description", "RFC 9457 problem details; type is an absolute URI to /docs/problems#<kind>"},
          {"required", json::array({"type", "title", "status"})},
          {"properties",
           {{"type", {{"type", "string"}, {"format", "uri"}}},
            {"title", {{"type", "string"}}},
            {"status", {{"type", "integer"}}},
            {"detail", {{"type", "string"}}},
            {"instance", {{"type", "string"}}},
            {"errors",
             {{"type", "array"},
              {"items",
               {{"type", "object"},
                {"properties",
                 {{"message", {{"type", "string"}}},
                  {"line", {{"type", {"integer", "null"}}}},
                  {"column", {{"type", {"integer", "null"}}}},
                  {"byte_offset", {{"type", {"integer", "null"}}}},
                  {"column_name", {{"type", {"string", "null"}}}}}}}}}}}}};
}

json openapi_document() {
  json schemas = api_schemas();
  schemas["Problem"] = problem_schema();
  json paths = json::object();
  for (const Route& route : routes()) {
    json operation = {{"summary", route.summary}, {"operationId", operation_id(route)}};
    if (json parameters = parameters_of(route); !parameters.empty()) operation["parameters"] = std::move(parameters);
    operation["responses"] = responses_of(route);
    operation["security"] = route.access == Access::Open ? json::array()
                                                         : json::array({json{{"bearer", json::array()}}});
    if (route.method == "POST" || route.method == "PATCH") operation["requestBody"] = request_body_of(route);
    paths[route.pattern][to_lower(route.method)] = std::move(operation);
  }
  json document{{"openapi", "3.1.0"},
              {"info",
               {{"title", "swinglab"},
                {"version", pipeline::software_version()},
                // An SPDX LicenseRef: swinglab is not published under an open licence.
                {"license", {{"name", "Proprietary; all rights reserved"}, {"identifier", "LicenseRef-swinglab-proprietary"}}},
                {"description", "Magnetic compass calibration from rotation logs; errors are RFC 9457 problems."}}},
              {"servers", json::array({json{{"url", "/"}, {"description", "The server that serves this document"}}})},
              {"security", json::array({json{{"bearer", json::array()}}})},
              {"components",
               {{"securitySchemes", {{"bearer", {{"type", "http"}, {"scheme", "bearer"}}}}},
                {"schemas", std::move(schemas)}}},
              {"paths", std::move(paths)}};
  check_refs(document, document["components"]["schemas"]);
  return document;
}

// HTML text with &, < and > escaped (the page holds only fixed strings, but
// one escape keeps it safe should that change).
std::string html_escape(std::string_view text) {
  std::string out;
  for (char c : text) {
    if (c == '&') out += "&amp;";
    else if (c == '<') out += "&lt;";
    else if (c == '>') out += "&gt;";
    else out += c;
  }
  return out;
}

}  // namespace

Response handle_openapi(const Request&, Services&) {
  // The route table and the field tables are fixed at start: one document.
  static const std::string text = openapi_document().dump(2);
  return json_response(200, text);
}

Response handle_problem_docs(const Request&, Services&) {
  std::string html =
      "<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>swinglab problem types</title>"
      "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\"></head><body>\n"
      "<h1>Problem types</h1>\n<p>Every error of the swinglab API is an RFC 9457 problem document "
      "(application/problem+json) whose <code>type</code> points at one of the sections below.</p>\n";
  for (ApiErrorKind kind : all_error_kinds()) {
    html += "<section id=\"" + std::string(type_slug(kind)) + "\"><h2>" + html_escape(title_for(kind)) + " (" +
            std::to_string(status_for(kind)) + ")</h2><p>" + html_escape(advice_for(kind)) + "</p></section>\n";
  }
  html += "</body></html>\n";
  Response response;
  response.content_type = "text/html; charset=utf-8";
  response.body = std::move(html);
  return response;
}

}  // namespace swinglab::server
