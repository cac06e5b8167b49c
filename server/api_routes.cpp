// The route table of the REST API; the handlers live in api_*.cpp.
#include "server/router.hpp"

#include <limits>

#include "pipeline/calibration.hpp"
#include "pipeline/enum_names.hpp"
#include "pipeline/log_filter.hpp"
#include "server/api_dto.hpp"
#include "server/api_handlers.hpp"
#include "storage/store.hpp"

namespace swinglab::server {
namespace {

QueryParam text(std::string name, std::string description) {
  return {std::move(name), ParamType::String, std::move(description)};
}

QueryParam integer(std::string name, std::int64_t min, std::int64_t max, std::string description) {
  return {std::move(name), ParamType::Integer, std::move(description), min, max};
}

QueryParam choice(std::string name, std::vector<std::string> values, std::string description) {
  return {std::move(name), ParamType::Enum, std::move(description), 0, 0, std::move(values)};
}

QueryParam flag(std::string name, std::string description) {
  return {std::move(name), ParamType::Boolean, std::move(description)};
}

QueryParam stamp(std::string name, std::string description) {
  return {std::move(name), ParamType::Timestamp, std::move(description)};
}

std::vector<QueryParam> with(std::vector<QueryParam> first, const std::vector<QueryParam>& more) {
  first.insert(first.end(), more.begin(), more.end());
  return first;
}

const std::vector<QueryParam>& paging() {
  static const std::vector<QueryParam> params = {
      integer("limit", 1, storage::kMaxPageLimit, "Page size (default 50)"),
      integer("offset", 0, std::numeric_limits<std::int64_t>::max(), "Items to skip (default 0)")};
  return params;
}

// GET /logs and the reprocess filter share one vocabulary (pipeline/log_filter).
std::vector<QueryParam> log_filters() {
  std::vector<QueryParam> params;
  for (const pipeline::LogFilterField& field : pipeline::log_filter_fields()) {
    QueryParam param{std::string(field.name), field.timestamp ? ParamType::Timestamp : ParamType::String,
                     std::string(field.description)};
    if (field.member == &storage::LogFilter::outcome) {
      param.type = ParamType::Enum;
      param.values.assign(std::begin(storage::kOutcomeStatuses), std::end(storage::kOutcomeStatuses));
    }
    param.alias_of = std::string(field.alias_of);
    params.push_back(std::move(param));
  }
  return params;
}

std::vector<std::string> calibration_formats() {
  return pipeline::names_of(pipeline::kCalibrationFormats,
                            [](pipeline::CalibrationFormat f) { return pipeline::to_string(f); });
}

std::vector<std::string> job_state_names() {
  return pipeline::names_of(storage::kJobStates, [](storage::JobState s) { return storage::to_string(s); });
}

}  // namespace

const std::vector<Route>& routes() {
  static const std::vector<Route> table = {
      {"GET", "/healthz", handle_healthz, Access::Open, "Liveness and database check", {200, 503}, {},
       {{200, "Health"}}},
      {"GET", "/metrics", handle_metrics, Access::Read, "Prometheus metrics", {200}},
      {"GET", "/api/v1/openapi.json", handle_openapi, Access::Open, "This API description", {200}},
      {"GET", "/docs/problems", handle_problem_docs, Access::Open,
       "What each problem type means and what to do about it (the targets of problem \"type\" URIs)", {200}},
      {"POST", "/api/v1/logs", handle_upload_log, Access::Write,
       "Upload a rotation log (multipart/form-data or raw body)", {200, 201, 400, 413, 422},
       upload_fields(), {{200, "UploadDuplicate"}, {201, "UploadCreated"}}, "UploadForm"},
      {"GET", "/api/v1/logs", handle_list_logs, Access::Read, "Search logs with filters, sort and paging", {200, 400},
       with(log_filters(),
            with({text("sort", "uploaded_at (default), id, file_name, device_id, case_label or sample_count"),
                  choice("order", {"asc", "desc"}, "Sort direction (default desc)")},
                 paging())),
       {{200, "LogPage"}}},
      {"GET", "/api/v1/logs/{id}", handle_get_log, Access::Read, "One log's metadata and latest job", {200, 404}, {},
       {{200, "LogDetail"}}},
      {"PATCH", "/api/v1/logs/{id}", handle_patch_log, Access::Write, "Change a log's metadata", {200, 400, 404, 422},
       {}, {{200, "LogResponse"}}, "LogPatch"},
      {"DELETE", "/api/v1/logs/{id}", handle_delete_log, Access::Write,
       "Delete a log with its samples, results and jobs", {204, 404, 409}},
      {"GET", "/api/v1/logs/{id}/raw", handle_log_raw, Access::Read, "The original file, byte for byte", {200, 404}},
      {"GET", "/api/v1/logs/{id}/samples", handle_log_samples, Access::Read,
       "Samples as JSON columns or CSV, optionally decimated", {200, 400, 404},
       {choice("format", {"json", "csv"}, "Body format (default json)"),
        integer("max_points", 2, kMaxChartPoints, "Decimate evenly to at most this many samples")},
       {{200, "Samples"}}},
      {"GET", "/api/v1/logs/{id}/analysis", handle_log_analysis, Access::Read,
       "Latest analysis for the current analysis version (202 while queued; an older version's result with "
       "stale: true); never queues work. Tagged (ETag; If-None-Match -> 304) and gzip-encoded on request",
       {200, 202, 304, 404, 422},
       {choice("include", {"series"},
               "series: add the per-sample series (raw and compensated field, headings, deviation, outlier flags; "
               "about 130 kB for 720 points) that the charts draw; without it the document holds the figures only")},
       {{200, "AnalysisResponse"}, {202, "JobResponse"}}, "", quick_log_analysis},
      {"POST", "/api/v1/logs/{id}/analysis", handle_reprocess_log, Access::Write,
       "Queue the analysis of this log with the current analysis version (202 with the job); optional body "
       "{parameters}, else the parameters of its latest result. A job already queued or running for the log "
       "with the same parameters is answered as is; with other parameters, 409",
       {202, 400, 404, 409}, {}, {{202, "JobResponse"}}, "AnalysisRequest"},
      {"GET", "/api/v1/logs/{id}/calibration", handle_log_calibration, Access::Read,
       "Three-axis ellipsoid calibration as swinglab JSON, ArduPilot or PX4 parameters, or a C header",
       {200, 400, 404, 422}, {choice("format", calibration_formats(), "Body format (default json)")},
       {{200, "CalibrationDocument"}}},
      {"POST", "/api/v1/comparisons", handle_post_comparison, Access::Read,
       "Table-1 comparison of logs against a baseline log, with classification", {200, 400, 404, 422}, {},
       {{200, "Comparison"}}, "ComparisonRequest"},
      {"GET", "/api/v1/sessions/{id}/comparison", handle_session_comparison, Access::Read,
       "Comparison of a session's logs against its \"original\" log (or ?baseline=ID)", {200, 404, 409, 422},
       {integer("baseline", 1, std::numeric_limits<std::int64_t>::max(), "Log id of the baseline (default: the "
                                                                           "session's \"original\" log)")},
       {{200, "Comparison"}}},
      {"POST", "/api/v1/reprocess", handle_reprocess, Access::Write,
       "Queue one batch job re-analysing every matching log", {202, 400}, {}, {{202, "JobResponse"}},
       "ReprocessRequest"},
      {"GET", "/api/v1/jobs", handle_list_jobs, Access::Read, "Jobs, newest first", {200, 400},
       with({choice("state", job_state_names(), "Only jobs in this state")}, paging()), {{200, "JobPage"}}},
      {"GET", "/api/v1/jobs/{id}", handle_get_job, Access::Read, "One job with its progress", {200, 404}, {},
       {{200, "Job"}}},
      {"GET", "/api/v1/devices", handle_list_devices, Access::Read,
       "Devices with their last swing, log count and whether a swing is due", {200, 400},
       with({flag("due", "Only devices that are (true) or are not (false) due a swing")}, paging()),
       {{200, "DevicePage"}}},
      {"GET", "/api/v1/devices/{id}/history", handle_device_history, Access::Read,
       "A device's analysed swings in time order, each with its change against the device's reference swing",
       {200, 400, 404},
       with({stamp("from", "Swings uploaded at or after (ISO-8601 date or date-time)"),
             stamp("to", "Swings uploaded before (ISO-8601 date or date-time)"),
             text("case_label", "Only swings with this case label")},
            paging()),
       {{200, "DeviceHistory"}}},
  };
  return table;
}

nlohmann::json route_request_schemas() {
  using nlohmann::json;
  // POST /reprocess: the filter takes the names and forms of GET /logs.
  json filter = {{"type", "object"},
                 {"description", "Which logs: every field optional, all must match (the names of GET /logs)"},
                 {"properties", json::object()},
                 {"additionalProperties", false}};
  for (const QueryParam& field : log_filters()) {
    json schema = json_fields::with_null(param_schema(field));
    schema["description"] = field.alias_of.empty() ? field.description
                                                   : field.description + " (deprecated alias of " + field.alias_of + ")";
    if (!field.alias_of.empty()) schema["deprecated"] = true;
    filter["properties"][field.name] = std::move(schema);
  }
  json reprocess = {
      {"type", "object"},
      {"description", "Which logs to re-analyse and with which parameters; {} (or no body) is every log with the defaults"},
      {"properties",
       {{"filter", {{"$ref", "#/components/schemas/ReprocessFilter"}}},
        {"parameters", {{"$ref", "#/components/schemas/AnalysisParametersRequest"}}}}},
      {"additionalProperties", false},
      {"examples", json::array({json{{"filter", {{"session_id", "table1"}}}, {"parameters", {{"reference_mode", "column"}}}}})}};
  return {{"ReprocessFilter", std::move(filter)}, {"ReprocessRequest", std::move(reprocess)}};
}
}  // namespace swinglab::server
