// GET /api/v1/devices and /api/v1/devices/{id}/history: each device's swings in
// time order with the change against its reference swing (analysis/
// calibration_history.hpp), and which devices are due for a swing.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "analysis/calibration_history.hpp"
#include "analysis/comparison.hpp"
#include "analysis/swing_analysis.hpp"
#include "ingest/parse.hpp"
#include "pipeline/log_filter.hpp"
#include "server/api_dto.hpp"
#include "server/api_handlers.hpp"

namespace swinglab::server {
namespace {

using nlohmann::json;

// A log tagged so is its device's baseline: later swings are compared with it
// instead of with the swing before them (the latest such log counts).
constexpr std::string_view kBaselineTag = "baseline";
constexpr double kSecondsPerDay = 86400.0;

// One swing of a device: the log, its stored result for the current analysis
// version (if any), and the figures change detection reads from an "ok" one.
struct Swing {
  storage::LogRecord log;
  json result;  // null when never analysed
  std::optional<analysis::SwingFigures> figures;
  std::optional<analysis::CalibrationChange> change;
  std::optional<std::int64_t> reference_log_id;
};

double number_at(const json& doc, const char* pointer) {
  const json::json_pointer at(pointer);
  return doc.contains(at) && doc.at(at).is_number() ? doc.at(at).get<double>() : std::nan("");
}

// The figures of an "ok" result document (the keys analysis_json writes).
std::optional<analysis::SwingFigures> figures_of(const json& doc) {
  if (!doc.is_object() || doc.value("status", "ok") != "ok") return std::nullopt;
  analysis::SwingFigures f;
  f.ellipse.center = Eigen::Vector2d(number_at(doc, "/ellipse/cx"), number_at(doc, "/ellipse/cy"));
  f.ellipse.rx = number_at(doc, "/ellipse/rx");
  f.ellipse.ry = number_at(doc, "/ellipse/ry");
  f.ellipse.phi = number_at(doc, "/ellipse/phi_rad");
  f.sigma = {number_at(doc, "/ellipse/sigma/cx"), number_at(doc, "/ellipse/sigma/cy"),
             number_at(doc, "/ellipse/sigma/rx"), number_at(doc, "/ellipse/sigma/ry"),
             number_at(doc, "/ellipse/sigma/phi_rad")};
  const json::json_pointer determined("/fit/phi_determined");
  f.phi_determined = doc.contains(determined) && doc.at(determined).is_boolean() && doc.at(determined).get<bool>();
  const bool finite = std::isfinite(f.ellipse.center.x()) && std::isfinite(f.ellipse.center.y()) &&
                      std::isfinite(f.ellipse.rx) && std::isfinite(f.ellipse.ry) && f.ellipse.rx > 0.0 &&
                      f.ellipse.ry > 0.0 && std::isfinite(f.sigma.cx) && std::isfinite(f.sigma.cy);
  if (!finite) return std::nullopt;
  const json::json_pointer smith("/deviation/before/coefficients");
  if (doc.contains(smith) && doc.at(smith).is_object()) {
    const json& k = doc.at(smith);
    f.smith = analysis::SmithCoefficients{k.value("a", 0.0), k.value("b", 0.0), k.value("c", 0.0),
                                          k.value("d", 0.0), k.value("e", 0.0), k.value("residual_rms_deg", 0.0),
                                          k.value("count", std::size_t{0})};
  }
  return f;
}

bool is_baseline(const storage::LogRecord& log) {
  return std::find(log.metadata.tags.begin(), log.metadata.tags.end(), kBaselineTag) != log.metadata.tags.end();
}

// Microtesla per unit of a stored log's unit, when it names a field unit.
std::optional<double> microtesla_factor(const std::string& unit) {
  std::expected<std::string, std::string> canonical = ingest::normalize_unit(unit);
  return canonical ? ingest::microtesla_per(*canonical) : std::nullopt;
}

void scale(analysis::SwingFigures& f, double factor) {
  f.ellipse.center *= factor;
  f.ellipse.rx *= factor;
  f.ellipse.ry *= factor;
  f.sigma.cx *= factor;
  f.sigma.cy *= factor;
  f.sigma.rx *= factor;
  f.sigma.ry *= factor;
}

// One unit for the field figures of a history: microtesla when every analysed
// swing's unit converts, else the common unit when all agree, else none (the
// figures stay as stored and the history warns). Scales the figures in place.
std::optional<std::string> unify_units(std::vector<Swing>& swings) {
  std::vector<std::string> units;
  bool convertible = true;
  for (const Swing& swing : swings) {
    if (!swing.figures) continue;
    if (std::find(units.begin(), units.end(), swing.log.metadata.unit) == units.end()) units.push_back(swing.log.metadata.unit);
    convertible = convertible && microtesla_factor(swing.log.metadata.unit).has_value();
  }
  if (units.size() <= 1 && !convertible) return units.empty() ? std::string() : units.front();
  if (!convertible) return std::nullopt;
  for (Swing& swing : swings) {
    if (swing.figures) scale(*swing.figures, *microtesla_factor(swing.log.metadata.unit));
  }
  return std::string("uT");
}

struct History {
  std::vector<Swing> swings;
  std::optional<std::string> unit;  // of the field figures; nullopt: mixed, not comparable
};

// The device's swings, oldest first, with the change of each analysed one.
std::expected<History, storage::StorageError> device_swings(const std::string& device, Services& services) {
  storage::Result<std::vector<storage::LogRecord>> logs = services.store.logs_of_device(device);
  if (!logs) return std::unexpected(logs.error());
  std::vector<Swing> swings;
  std::vector<analysis::SwingFigures> analysed;
  std::vector<std::size_t> analysed_index;  // into swings
  std::optional<std::size_t> baseline;      // into analysed
  for (storage::LogRecord& log : *logs) {
    storage::Result<std::optional<storage::AnalysisRecord>> stored =
        services.store.latest_analysis(log.id, std::string(analysis::kAnalysisVersion));
    if (!stored) return std::unexpected(stored.error());
    Swing swing{std::move(log), json(nullptr), std::nullopt, std::nullopt, std::nullopt};
    if (*stored) swing.result = json::parse((*stored)->result, nullptr, false);
    swing.figures = figures_of(swing.result);
    swings.push_back(std::move(swing));
  }
  const std::optional<std::string> unit = unify_units(swings);
  for (std::size_t i = 0; i < swings.size(); ++i) {
    if (!swings[i].figures) continue;
    if (is_baseline(swings[i].log)) baseline = analysed.size();
    analysed.push_back(*swings[i].figures);
    analysed_index.push_back(i);
  }
  // Field figures in different units cannot be compared: no change is judged.
  if (!unit) return History{std::move(swings), unit};
  const std::vector<std::optional<analysis::CalibrationChange>> changes = analysis::detect_changes(analysed, baseline);
  for (std::size_t k = 0; k < changes.size(); ++k) {
    if (!changes[k]) continue;
    Swing& swing = swings[analysed_index[k]];
    swing.change = changes[k];
    swing.reference_log_id = swings[analysed_index[changes[k]->reference_index]].log.id;
  }
  return History{std::move(swings), unit};
}

json change_json(const Swing& swing) {
  if (!swing.change) return nullptr;
  const analysis::CalibrationChange& c = *swing.change;
  return json{{"reference_log_id", *swing.reference_log_id},
              {"changed", c.changed()},
              {"classification", std::string(analysis::to_string(c.disturbance))},
              {"center_shift", c.center_shift},
              {"center_shift_sigma", c.center_shift_sigma},
              {"center_heading_deg", c.center_heading_deg},
              {"anisotropy_heading_deg", c.anisotropy_heading_deg},
              {"smith_heading_deg", c.smith_heading_deg ? json(*c.smith_heading_deg) : json(nullptr)},
              {"field_change_pct", 100.0 * c.field_change_fraction},
              {"field_magnitude_changed", c.field_magnitude_changed},
              {"reason", c.reason}};
}

json rms_at(const json& doc, const char* pointer) {
  const double value = number_at(doc, pointer);
  return std::isfinite(value) ? json(value) : json(nullptr);
}

std::string status_of(const Swing& swing) {
  if (swing.result.is_null()) return "not_analysed";
  return swing.result.is_object() ? swing.result.value("status", "ok") : "unreadable";
}

json swing_json(const Swing& swing, const std::optional<std::string>& unit) {
  json out{{"log_id", swing.log.id},
           {"file_name", swing.log.metadata.file_name},
           {"case_label", swing.log.metadata.case_label},
           {"uploaded_at", swing.log.uploaded_at},
           {"unit", unit ? *unit : swing.log.metadata.unit},
           {"stored_unit", swing.log.metadata.unit},
           {"baseline", is_baseline(swing.log)},
           {"status", status_of(swing)},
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
  out["heading_rms_before_deg"] = rms_at(swing.result, "/deviation/before/stats/absolute_rms_deg");
  out["heading_rms_after_deg"] = rms_at(swing.result, "/deviation/after/stats/absolute_rms_deg");
  if (swing.change && swing.change->changed()) {
    out["warnings"].push_back(json{{"code", "calibration_changed"},
                                   {"message", "calibration changed since log " +
                                                   std::to_string(*swing.reference_log_id) + " (" +
                                                   std::string(analysis::to_string(swing.change->disturbance)) +
                                                   "): " + swing.change->reason}});
  }
  return out;
}

// Seconds since the epoch of a stored "YYYY-MM-DDTHH:MM:SS[.mmm]Z".
std::optional<double> epoch_seconds(const std::string& timestamp) {
  std::tm tm{};
  int millis = 0;
  const int read = std::sscanf(timestamp.c_str(), "%4d-%2d-%2dT%2d:%2d:%2d.%3d", &tm.tm_year, &tm.tm_mon, &tm.tm_mday,
                               &tm.tm_hour, &tm.tm_min, &tm.tm_sec, &millis);
  if (read < 6) return std::nullopt;
  tm.tm_year -= 1900;
  tm.tm_mon -= 1;
  return static_cast<double>(timegm(&tm)) + millis / 1000.0;
}

std::string iso_from_epoch(double seconds) {
  const std::time_t whole = static_cast<std::time_t>(std::floor(seconds));
  std::tm tm{};
  gmtime_r(&whole, &tm);
  char buffer[32];
  std::strftime(buffer, sizeof buffer, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buffer;
}

// A device's line in the fleet list, with whether (and why) it is due a swing.
json device_json(const storage::DeviceRecord& device, const std::vector<Swing>& swings, const ServerConfig& config,
                 double now) {
  const auto last = std::find_if(swings.rbegin(), swings.rend(), [](const Swing& s) { return s.figures.has_value(); });
  json out{{"device_id", device.device_id}, {"log_count", device.log_count},
           {"last_uploaded_at", device.last_uploaded_at}};
  json reasons = json::array();
  if (last == swings.rend()) {
    out["last_swing"] = nullptr;
    out["due_at"] = nullptr;
    reasons.push_back("no analysed swing");
  } else {
    const double rms = number_at(last->result, "/deviation/after/stats/absolute_rms_deg");
    const std::optional<double> when = epoch_seconds(last->log.uploaded_at);
    const double due_at = when.value_or(now) + config.swing_interval_days * kSecondsPerDay;
    out["last_swing"] = json{{"log_id", last->log.id}, {"uploaded_at", last->log.uploaded_at},
                             {"heading_rms_after_deg", std::isfinite(rms) ? json(rms) : json(nullptr)},
                             {"change", change_json(*last)}};
    out["due_at"] = iso_from_epoch(due_at);
    if (now >= due_at) reasons.push_back("last swing older than the swing interval");
    if (last->change && last->change->changed()) reasons.push_back("calibration changed at the last swing");
    if (std::isfinite(rms) && rms > config.heading_tolerance_deg) {
      reasons.push_back("heading error after compensation above the tolerance");
    }
  }
  out["due"] = !reasons.empty();
  out["due_reasons"] = std::move(reasons);
  return out;
}

double now_seconds() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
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
  storage::Result<std::vector<storage::DeviceRecord>> devices = services.store.list_devices();
  if (!devices) return storage_problem(devices.error(), request);
  json matching = json::array();
  const double now = now_seconds();
  for (const storage::DeviceRecord& device : *devices) {
    std::expected<History, storage::StorageError> history = device_swings(device.device_id, services);
    if (!history) return storage_problem(history.error(), request);
    json line = device_json(device, history->swings, services.config, now);
    if (!due_filter || line.at("due").get<bool>() == *due_filter) matching.push_back(std::move(line));
  }
  const std::int64_t total = static_cast<std::int64_t>(matching.size());
  json items = json::array();
  for (std::int64_t i = page->offset; i < std::min(total, page->offset + page->limit); ++i) items.push_back(matching[static_cast<std::size_t>(i)]);
  return json_response(200, dump(json{{"items", std::move(items)}, {"total", total}, {"limit", page->limit},
                                      {"offset", page->offset}, {"swing_interval_days", services.config.swing_interval_days},
                                      {"heading_tolerance_deg", services.config.heading_tolerance_deg}}));
}

// The device's swings oldest first; ?from, ?to (upload time) and ?case_label
// choose which are listed, the changes are always judged on the whole history.
Response handle_device_history(const Request& request, Services& services) {
  const std::string device(request.path_param("id"));
  std::expected<storage::Page, std::string> page = page_param(request);
  if (!page) return bad_request(page.error(), request);
  std::expected<History, storage::StorageError> history = device_swings(device, services);
  if (!history) return storage_problem(history.error(), request);
  const std::vector<Swing>* swings = &history->swings;
  if (swings->empty()) {
    return problem_response({ApiErrorKind::NotFound, "No log names device \"" + device + "\".", {}, {}}, request.path);
  }
  std::string from, to;
  for (auto [name, target] : {std::pair{"from", &from}, std::pair{"to", &to}}) {
    const std::string_view text = request.query_param(name).value_or("");
    if (text.empty()) continue;
    std::expected<std::string, std::string> stamp = pipeline::canonical_timestamp(text);
    if (!stamp) return bad_request(std::string(name) + ": " + stamp.error(), request);
    *target = std::move(*stamp);
  }
  const std::string case_label(request.query_param("case_label").value_or(""));
  json matching = json::array();
  for (const Swing& swing : *swings) {
    const std::string at = swing.log.uploaded_at;
    if ((!from.empty() && at < from) || (!to.empty() && at >= to)) continue;
    if (!case_label.empty() && swing.log.metadata.case_label != case_label) continue;
    matching.push_back(swing_json(swing, history->unit));
  }
  const std::int64_t total = static_cast<std::int64_t>(matching.size());
  json items = json::array();
  for (std::int64_t i = page->offset; i < std::min(total, page->offset + page->limit); ++i) items.push_back(matching[static_cast<std::size_t>(i)]);
  json warnings = json::array();
  if (!history->unit) {
    warnings.push_back(json{{"code", "mixed_units"},
                            {"message", "the device's logs are in different units and not all convert to uT "
                                        "(counts): field figures are not comparable and no change is judged"}});
  }
  return json_response(200, dump(json{{"device_id", device}, {"unit", history->unit ? json(*history->unit) : json(nullptr)},
                                      {"items", std::move(items)}, {"total", total}, {"limit", page->limit},
                                      {"offset", page->offset}, {"warnings", std::move(warnings)}}));
}

// Devices due a swing now, for /metrics.
std::expected<std::int64_t, storage::StorageError> count_devices_due(Services& services) {
  storage::Result<std::vector<storage::DeviceRecord>> devices = services.store.list_devices();
  if (!devices) return std::unexpected(devices.error());
  std::int64_t due = 0;
  const double now = now_seconds();
  for (const storage::DeviceRecord& device : *devices) {
    std::expected<History, storage::StorageError> history = device_swings(device.device_id, services);
    if (!history) return std::unexpected(history.error());
    if (device_json(device, history->swings, services.config, now).at("due").get<bool>()) ++due;
  }
  return due;
}

}  // namespace swinglab::server
