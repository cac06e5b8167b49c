// GET /api/v1/devices and /api/v1/devices/{id}/history: the HTTP side of the
// fleet history. Which swing is a device's reference, the comparison and the
// due rule are the pipeline's (pipeline/device_history.hpp); here are the query
// parameters, the paging and the JSON of the typed history.
#include <algorithm>
#include <chrono>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "analysis/swing_analysis.hpp"
#include "pipeline/device_history.hpp"
#include "pipeline/log_filter.hpp"
#include "server/api_dto.hpp"
#include "server/api_handlers.hpp"

namespace swinglab::server {
namespace {

using nlohmann::json;

json optional_number(const std::optional<double>& value) { return value ? json(*value) : json(nullptr); }

// The history's `change` object (the pipeline writes it, as in the result's warning).
json change_json(const pipeline::DeviceSwing& swing) {
  return swing.comparison ? json::parse(pipeline::swing_comparison_text(*swing.comparison)) : json(nullptr);
}

json swing_json(const pipeline::DeviceSwing& swing, const std::optional<std::string>& unit) {
  json out{{"log_id", swing.log.id},
           {"file_name", swing.log.metadata.file_name},
           {"case_label", swing.log.metadata.case_label},
           {"uploaded_at", swing.log.uploaded_at},
           {"unit", unit ? *unit : swing.log.metadata.unit},
           {"stored_unit", swing.log.metadata.unit},
           {"baseline", swing.baseline},
           {"status", std::string(pipeline::to_string(swing.status))},
           {"analysis_version", std::string(analysis::kAnalysisVersion)},
           {"change", change_json(swing)},
           {"warnings", json::array()}};
  if (!swing.figures) return out;
  const analysis::SwingFigures& f = *swing.figures;
  out["center"] = json::array({f.ellipse.center.x(), f.ellipse.center.y()});
  out["center_sigma"] = json::array({f.sigma.cx, f.sigma.cy});
  out["rx"] = f.ellipse.rx;
  out["ry"] = f.ellipse.ry;
  out["phi_deg"] = f.ellipse.phi * 180.0 / std::numbers::pi;
  out["phi_determined"] = f.phi_determined;
  out["field_magnitude"] = 0.5 * (f.ellipse.rx + f.ellipse.ry);
  out["smith_before"] = f.smith ? json{{"A", f.smith->a}, {"B", f.smith->b}, {"C", f.smith->c}, {"D", f.smith->d},
                                       {"E", f.smith->e}}
                                : json(nullptr);
  out["heading_rms_before_deg"] = optional_number(swing.heading_rms_before_deg);
  out["heading_rms_after_deg"] = optional_number(swing.heading_rms_after_deg);
  if (swing.changed()) out["warnings"].push_back(json::parse(pipeline::calibration_warning_text(*swing.comparison)));
  return out;
}

// A device's line in the fleet list, with whether (and why) it is due a swing.
json device_json(const pipeline::DeviceStatus& status) {
  json out{{"device_id", status.device.device_id},
           {"log_count", status.device.log_count},
           {"last_uploaded_at", status.device.last_uploaded_at},
           {"last_swing", nullptr},
           {"due_at", status.due_at ? json(*status.due_at) : json(nullptr)},
           {"due", status.due()},
           {"due_reasons", status.due_reasons}};
  if (status.last_swing) {
    const pipeline::DeviceSwing& last = *status.last_swing;
    out["last_swing"] = json{{"log_id", last.log.id},
                             {"uploaded_at", last.log.uploaded_at},
                             {"heading_rms_after_deg", optional_number(last.heading_rms_after_deg)},
                             {"change", change_json(last)}};
  }
  return out;
}

pipeline::DuePolicy due_policy(const ServerConfig& config) {
  return pipeline::DuePolicy{config.swing_interval_days, config.heading_tolerance_deg};
}

// The page of a list built in memory.
json page_of(const json& matching, const storage::Page& page) {
  const std::int64_t total = static_cast<std::int64_t>(matching.size());
  json items = json::array();
  for (std::int64_t i = page.offset; i < std::min(total, page.offset + page.limit); ++i) {
    items.push_back(matching[static_cast<std::size_t>(i)]);
  }
  return items;
}

}  // namespace

// Every device with its status; ?due=true|false filters by the due flag.
Response handle_list_devices(const Request& request, Services& services) {
  std::optional<bool> due_filter;
  if (std::optional<std::string_view> due = request.query_param("due")) {
    if (*due != "true" && *due != "false") return bad_request("\"due\" must be true or false", request);
    due_filter = *due == "true";
  }
  std::expected<storage::Page, std::string> page = page_param(request);
  if (!page) return bad_request(page.error(), request);
  storage::Result<std::vector<pipeline::DeviceStatus>> fleet =
      pipeline::fleet_status(services.store, due_policy(services.config), std::chrono::system_clock::now());
  if (!fleet) return storage_problem(fleet.error(), request);
  json matching = json::array();
  for (const pipeline::DeviceStatus& status : *fleet) {
    if (!due_filter || status.due() == *due_filter) matching.push_back(device_json(status));
  }
  return json_response(200, dump(json{{"items", page_of(matching, *page)},
                                      {"total", matching.size()},
                                      {"limit", page->limit},
                                      {"offset", page->offset},
                                      {"swing_interval_days", services.config.swing_interval_days},
                                      {"heading_tolerance_deg", services.config.heading_tolerance_deg}}));
}

// The device's swings oldest first; ?from, ?to (upload time) and ?case_label
// choose which are listed, each change is judged against the swings before it.
Response handle_device_history(const Request& request, Services& services) {
  const std::string device(request.path_param("id"));
  std::expected<storage::Page, std::string> page = page_param(request);
  if (!page) return bad_request(page.error(), request);
  std::string from, to;
  for (auto [name, target] : {std::pair{"from", &from}, std::pair{"to", &to}}) {
    const std::string_view text = request.query_param(name).value_or("");
    if (text.empty()) continue;
    std::expected<std::string, std::string> stamp = pipeline::canonical_timestamp(text);
    if (!stamp) return bad_request(std::string(name) + ": " + stamp.error(), request);
    *target = std::move(*stamp);
  }
  storage::Result<pipeline::DeviceHistory> history = pipeline::device_history(services.store, device);
  if (!history) return storage_problem(history.error(), request);
  if (history->swings.empty()) {
    return problem_response({ApiErrorKind::NotFound, "No log names device \"" + device + "\".", {}, {}}, request.path);
  }
  const std::string case_label(request.query_param("case_label").value_or(""));
  json matching = json::array();
  for (const pipeline::DeviceSwing& swing : history->swings) {
    const std::string& at = swing.log.uploaded_at;
    if ((!from.empty() && at < from) || (!to.empty() && at >= to)) continue;
    if (!case_label.empty() && swing.log.metadata.case_label != case_label) continue;
    matching.push_back(swing_json(swing, history->unit));
  }
  json warnings = json::array();
  if (!history->unit) {
    warnings.push_back(json{{"code", "mixed_units"},
                            {"message", "the device's logs are in different units and not all convert to uT "
                                        "(counts): each swing's figures are in its own unit, and a swing is "
                                        "compared with its reference only when their units agree or both convert"}});
  }
  return json_response(200, dump(json{{"device_id", device},
                                      {"unit", history->unit ? json(*history->unit) : json(nullptr)},
                                      {"items", page_of(matching, *page)},
                                      {"total", matching.size()},
                                      {"limit", page->limit},
                                      {"offset", page->offset},
                                      {"warnings", std::move(warnings)}}));
}

// Devices due a swing now, for /metrics.
std::expected<std::int64_t, storage::StorageError> count_devices_due(Services& services) {
  storage::Result<std::vector<pipeline::DeviceStatus>> fleet =
      pipeline::fleet_status(services.store, due_policy(services.config), std::chrono::system_clock::now());
  if (!fleet) return std::unexpected(fleet.error());
  return static_cast<std::int64_t>(std::count_if(fleet->begin(), fleet->end(),
                                                 [](const pipeline::DeviceStatus& s) { return s.due(); }));
}

}  // namespace swinglab::server
