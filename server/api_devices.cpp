// GET /api/v1/devices and /api/v1/devices/{id}/history: the HTTP side of the
// fleet history. Which swing is a device's reference, the comparison and the
// due rule are the pipeline's (pipeline/device_history.hpp); here are the query
// parameters and the paging; the typed history is written by its field tables
// (api_dto.cpp).
#include <algorithm>
#include <chrono>
#include <iterator>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/device_history.hpp"
#include "pipeline/log_filter.hpp"
#include "server/api_dto.hpp"
#include "server/api_handlers.hpp"

namespace swinglab::server {
namespace {

pipeline::DuePolicy due_policy(const ServerConfig& config) {
  return pipeline::DuePolicy{config.swing_interval_days, config.heading_tolerance_deg};
}

// The page of a list built in memory.
template <class T>
std::vector<T> page_of(std::vector<T> matching, const storage::Page& page) {
  const auto total = static_cast<std::int64_t>(matching.size());
  const std::int64_t first = std::min(total, page.offset);
  const std::int64_t last = std::min(total, first + std::min(page.limit, total - first));
  return {std::make_move_iterator(matching.begin() + first), std::make_move_iterator(matching.begin() + last)};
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
  std::vector<pipeline::DeviceStatus> matching;
  for (pipeline::DeviceStatus& status : *fleet) {
    if (!due_filter || status.due() == *due_filter) matching.push_back(std::move(status));
  }
  DevicePageBody body{{}, static_cast<std::int64_t>(matching.size()), *page, services.config.swing_interval_days,
                      services.config.heading_tolerance_deg};
  body.items = page_of(std::move(matching), *page);
  return json_response(200, write_body(body));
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
  std::vector<SwingItem> matching;
  for (const pipeline::DeviceSwing& swing : history->swings) {
    const std::string& at = swing.log.uploaded_at;
    if ((!from.empty() && at < from) || (!to.empty() && at >= to)) continue;
    if (!case_label.empty() && swing.log.metadata.case_label != case_label) continue;
    matching.push_back({&swing, history->unit.value_or(swing.log.metadata.unit)});
  }
  DeviceHistoryBody body{device, history->unit, {}, static_cast<std::int64_t>(matching.size()), *page, {}};
  body.items = page_of(std::move(matching), *page);
  if (!history->unit) {
    body.warnings.push_back({"mixed_units",
                             "the device's logs are in different units and not all convert to uT (counts): each "
                             "swing's figures are in its own unit, and a swing is compared with its reference only "
                             "when their units agree or both convert"});
  }
  return json_response(200, write_body(body));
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
