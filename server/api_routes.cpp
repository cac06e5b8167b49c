// The route table of the REST API; the handlers live in api_*.cpp.
#include "server/router.hpp"

#include "server/api_handlers.hpp"

namespace swinglab::server {

const std::vector<Route>& routes() {
  static const std::vector<Route> table = {
      {"GET", "/healthz", handle_healthz, Access::Open, "Liveness and database check", {200, 503}},
      {"GET", "/metrics", handle_metrics, Access::Read, "Prometheus metrics", {200}},
      {"GET", "/api/v1/openapi.json", handle_openapi, Access::Open, "This API description", {200}},
      {"POST", "/api/v1/logs", handle_upload_log, Access::Write,
       "Upload a rotation log (multipart/form-data or raw body)", {200, 201, 400, 413, 422},
       {"case_label", "device_id", "platform", "session_id", "tags", "notes", "format", "file_name", "unit"}},
      {"GET", "/api/v1/logs", handle_list_logs, Access::Read, "Search logs with filters, sort and paging", {200, 400},
       {"device", "platform", "case_label", "session", "tag", "from", "to", "q", "sort", "order", "limit", "offset"}},
      {"GET", "/api/v1/logs/{id}", handle_get_log, Access::Read, "One log's metadata and latest job", {200, 404}},
      {"PATCH", "/api/v1/logs/{id}", handle_patch_log, Access::Write, "Change a log's metadata", {200, 400, 404}},
      {"DELETE", "/api/v1/logs/{id}", handle_delete_log, Access::Write,
       "Delete a log with its samples, results and jobs", {204, 404, 409}},
      {"GET", "/api/v1/logs/{id}/raw", handle_log_raw, Access::Read, "The original file, byte for byte", {200, 404}},
      {"GET", "/api/v1/logs/{id}/samples", handle_log_samples, Access::Read,
       "Samples as JSON columns or CSV, optionally decimated", {200, 400, 404}, {"format", "max_points"}},
      {"GET", "/api/v1/logs/{id}/analysis", handle_log_analysis, Access::Read,
       "Latest analysis for the current analysis version (202 while queued; an older version's result with "
       "stale: true); never queues work",
       {200, 202, 404, 422}},
      {"POST", "/api/v1/logs/{id}/analysis", handle_reprocess_log, Access::Write,
       "Queue the analysis of this log with the current analysis version (202 with the job)", {202, 404}},
      {"GET", "/api/v1/logs/{id}/calibration", handle_log_calibration, Access::Read,
       "Three-axis ellipsoid calibration as swinglab JSON, ArduPilot or PX4 parameters, or a C header",
       {200, 400, 404, 422}, {"format"}},
      {"POST", "/api/v1/comparisons", handle_post_comparison, Access::Read,
       "Table-1 comparison of logs against a baseline log, with classification", {200, 400, 404, 422}},
      {"GET", "/api/v1/sessions/{id}/comparison", handle_session_comparison, Access::Read,
       "Comparison of a session's logs against its \"original\" log (or ?baseline=ID)", {200, 404, 409, 422},
       {"baseline"}},
      {"POST", "/api/v1/reprocess", handle_reprocess, Access::Write,
       "Queue one batch job re-analysing every matching log", {202, 400}},
      {"GET", "/api/v1/jobs", handle_list_jobs, Access::Read, "Jobs, newest first", {200, 400}, {"state", "limit", "offset"}},
      {"GET", "/api/v1/jobs/{id}", handle_get_job, Access::Read, "One job with its progress", {200, 404}},
      {"GET", "/api/v1/devices", handle_list_devices, Access::Read,
       "Devices with their last swing, log count and whether a swing is due", {200, 400}, {"due", "limit", "offset"}},
      {"GET", "/api/v1/devices/{id}/history", handle_device_history, Access::Read,
       "A device's analysed swings in time order, each with its change against the device's reference swing",
       {200, 400, 404}, {"from", "to", "case_label", "limit", "offset"}},
  };
  return table;
}

}  // namespace swinglab::server
