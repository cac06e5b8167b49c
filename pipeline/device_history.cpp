// A device's swings over time, the due rule, and the calibration_changed
// warning on stored results (see the header for the rules).
#include "pipeline/device_history.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <map>
#include <utility>

#include <nlohmann/json.hpp>

#include "analysis/swing_analysis.hpp"
#include "ingest/parse.hpp"

namespace swinglab::pipeline {
namespace {

using nlohmann::json;
// Rewrites keep the document's own key order.
using ordered_json = nlohmann::ordered_json;

constexpr double kSecondsPerDay = 86400.0;
// A refresh that keeps losing races to other writers stops after this many
// readings of the device: each of those writers refreshes after its own save.
constexpr int kRefreshAttempts = 4;

// ---- reading a stored result -----------------------------------------------

// What change detection and the history read from one stored result.
struct StoredSwing {
  SwingStatus status = SwingStatus::NotAnalysed;
  std::optional<analysis::SwingFigures> figures;  // in the log's own unit
  std::optional<double> rms_before_deg;
  std::optional<double> rms_after_deg;
  // The document's calibration_changed warnings, as dumped JSON ("[]" for none).
  std::string stored_warnings = "[]";
};

// Which stored row a StoredSwing was read from, and at which revision.
struct Stamp {
  std::int64_t id = 0;
  std::int64_t revision = 0;
  friend bool operator==(const Stamp&, const Stamp&) = default;
};

double number_at(const json& doc, const char* pointer) {
  const json::json_pointer at(pointer);
  return doc.contains(at) && doc.at(at).is_number() ? doc.at(at).get<double>() : std::nan("");
}

std::optional<double> finite_at(const json& doc, const char* pointer) {
  const double value = number_at(doc, pointer);
  return std::isfinite(value) ? std::optional<double>(value) : std::nullopt;
}

template <typename Json>
bool is_calibration_warning(const Json& warning) {
  if (!warning.is_object()) return false;
  const auto code = warning.find("code");
  return code != warning.end() && code->is_string() && code->template get<std::string>() == kCalibrationChangedCode;
}

// The figures of an "ok" result document (the keys analysis_result_text writes).
std::optional<analysis::SwingFigures> figures_of(const json& doc) {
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

// Reads a result document without its per-sample series (most of its bytes,
// never needed here).
StoredSwing read_document(std::string_view text) {
  const json::parser_callback_t skip_series = [](int, json::parse_event_t event, json& parsed) {
    return !(event == json::parse_event_t::key && parsed == "series");
  };
  const json doc = json::parse(text, skip_series, false);
  StoredSwing out;
  if (doc.is_discarded() || !doc.is_object()) {
    out.status = SwingStatus::Unreadable;
    return out;
  }
  const std::string status = doc.contains("status") && doc.at("status").is_string() ? doc.at("status").get<std::string>() : "";
  if (status == "refused") {
    out.status = SwingStatus::Refused;
    return out;
  }
  out.figures = status == "ok" ? figures_of(doc) : std::nullopt;
  if (!out.figures) {
    out.status = SwingStatus::Unreadable;
    return out;
  }
  out.status = SwingStatus::Ok;
  out.rms_before_deg = finite_at(doc, "/deviation/before/stats/absolute_rms_deg");
  out.rms_after_deg = finite_at(doc, "/deviation/after/stats/absolute_rms_deg");
  json warnings = json::array();
  if (doc.contains("warnings") && doc.at("warnings").is_array()) {
    for (const json& warning : doc.at("warnings")) {
      if (is_calibration_warning(warning)) warnings.push_back(warning);
    }
  }
  out.stored_warnings = warnings.dump();
  return out;
}

// The document with its calibration_changed warnings replaced by `warnings`
// (a JSON array as text); everything else as it was, in its order.
std::string with_calibration_warnings(std::string_view document, std::string_view warnings) {
  ordered_json doc = ordered_json::parse(document);
  ordered_json kept = ordered_json::array();
  if (doc.contains("warnings") && doc.at("warnings").is_array()) {
    for (ordered_json& warning : doc.at("warnings")) {
      if (!is_calibration_warning(warning)) kept.push_back(std::move(warning));
    }
  }
  for (ordered_json& warning : ordered_json::parse(warnings)) kept.push_back(std::move(warning));
  doc["warnings"] = std::move(kept);
  return doc.dump();
}

// ---- units -----------------------------------------------------------------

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

bool is_baseline(const storage::LogRecord& log) {
  return std::find(log.metadata.tags.begin(), log.metadata.tags.end(), kBaselineTag) != log.metadata.tags.end();
}

// ---- the reference and the comparison --------------------------------------

// The device's logs, oldest first, with their stored results read on demand
// and kept by log id: a comparison reads only the swing and the earlier ones
// its reference needs. After recheck(), a kept result is checked against its
// row's stamp (id, revision) before it is used again and read anew if another
// writer saved the log meanwhile.
class HistoryReader {
 public:
  HistoryReader(storage::Store& store, std::vector<storage::LogRecord> logs, const analysis::ChangePolicy& policy)
      : store_(store), logs_(std::move(logs)), policy_(policy) {}

  storage::Store& store() { return store_; }
  const std::vector<storage::LogRecord>& logs() const { return logs_; }
  // A new reading of the device's logs; the kept results stay, by log id.
  void set_logs(std::vector<storage::LogRecord> logs) { logs_ = std::move(logs); }
  void recheck() { ++generation_; }

  // The stored result of logs()[i] (the latest of the current analysis
  // version), or the computed one put() in its place.
  storage::Result<const StoredSwing*> at(std::size_t i) {
    const std::int64_t id = logs_[i].id;
    const auto kept = entries_.find(id);
    if (kept != entries_.end()) {
      Entry& entry = kept->second;
      if (entry.pending || entry.generation == generation_) return &entry.swing;
      storage::Result<std::optional<Stamp>> now = stamp_in_store(id);
      if (!now) return std::unexpected(now.error());
      if (*now == entry.stamp) {
        entry.generation = generation_;
        return &entry.swing;
      }
    }
    storage::Result<std::optional<storage::AnalysisRecord>> stored =
        store_.latest_analysis(id, std::string(analysis::kAnalysisVersion));
    // A log deleted while the history is read is not analysed any more.
    if (!stored && stored.error().kind != storage::StorageError::Kind::NotFound) return std::unexpected(stored.error());
    Entry entry{StoredSwing{}, std::nullopt, false, generation_};
    if (stored && *stored) {
      entry.swing = read_document((*stored)->result);
      entry.stamp = Stamp{(*stored)->id, (*stored)->revision};
    }
    Entry& placed = entries_[id] = std::move(entry);
    return &placed.swing;
  }

  // Puts a result in place of the log's stored one: a computed result not
  // saved yet (pending, never checked against the store), or the one just
  // saved (with its row's stamp).
  void put(std::int64_t log_id, StoredSwing swing, std::optional<Stamp> stamp, bool pending) {
    entries_[log_id] = Entry{std::move(swing), stamp, pending, generation_};
  }
  // The pending result of log_id is the stored row `stamp` now.
  void mark_saved(std::int64_t log_id, Stamp stamp) {
    const auto found = entries_.find(log_id);
    if (found == entries_.end()) return;
    found->second.pending = false;
    found->second.stamp = stamp;
    found->second.generation = generation_;
  }
  void forget(std::int64_t log_id) { entries_.erase(log_id); }
  void forget_pending() {
    std::erase_if(entries_, [](const auto& entry) { return entry.second.pending; });
  }
  // The kept result of a log, with its stamp.
  std::optional<std::pair<StoredSwing, std::optional<Stamp>>> kept(std::int64_t log_id) const {
    const auto found = entries_.find(log_id);
    if (found == entries_.end() || found->second.pending) return std::nullopt;
    return std::pair{found->second.swing, found->second.stamp};
  }
  bool pending(std::int64_t log_id) const {
    const auto found = entries_.find(log_id);
    return found != entries_.end() && found->second.pending;
  }

  storage::Result<std::optional<Stamp>> stamp_in_store(std::int64_t log_id) {
    storage::Result<std::optional<storage::AnalysisRecord>> row =
        store_.latest_analysis_stamp(log_id, std::string(analysis::kAnalysisVersion));
    if (!row && row.error().kind == storage::StorageError::Kind::NotFound) return std::nullopt;
    if (!row) return std::unexpected(row.error());
    if (!*row) return std::nullopt;
    return Stamp{(*row)->id, (*row)->revision};
  }

  // logs()[i] against its reference; std::nullopt when there is none or the
  // pair's units do not compare.
  storage::Result<std::optional<SwingComparison>> comparison(std::size_t i) {
    storage::Result<const StoredSwing*> current = at(i);
    if (!current) return std::unexpected(current.error());
    if (!(*current)->figures || is_baseline(logs_[i])) return std::nullopt;
    storage::Result<std::optional<std::pair<std::size_t, const StoredSwing*>>> reference = reference_of(i);
    if (!reference) return std::unexpected(reference.error());
    if (!*reference) return std::nullopt;
    const auto [r, stored_reference] = **reference;
    analysis::SwingFigures before = *stored_reference->figures;
    analysis::SwingFigures after = *(*current)->figures;
    SwingComparison out;
    out.reference_log_id = logs_[r].id;
    const std::string& unit_before = logs_[r].metadata.unit;
    const std::string& unit_after = logs_[i].metadata.unit;
    const std::optional<double> to_ut_before = microtesla_factor(unit_before);
    const std::optional<double> to_ut_after = microtesla_factor(unit_after);
    if (to_ut_before && to_ut_after) {
      scale(before, *to_ut_before);
      scale(after, *to_ut_after);
      out.unit = "uT";
    } else if (unit_before == unit_after) {
      out.unit = unit_after;
    } else {
      return std::nullopt;
    }
    out.change = analysis::compare_swings(before, after, policy_);
    out.change.reference_index = r;
    return out;
  }

 private:
  struct Entry {
    StoredSwing swing;
    std::optional<Stamp> stamp;  // std::nullopt: no stored row (or pending)
    bool pending = false;
    unsigned generation = 0;
  };

  // The latest analysed baseline before i, else the analysed swing just before it.
  storage::Result<std::optional<std::pair<std::size_t, const StoredSwing*>>> reference_of(std::size_t i) {
    for (const bool baselines_only : {true, false}) {
      for (std::size_t j = i; j-- > 0;) {
        if (baselines_only && !is_baseline(logs_[j])) continue;
        storage::Result<const StoredSwing*> swing = at(j);
        if (!swing) return std::unexpected(swing.error());
        if ((*swing)->figures) return std::pair{j, *swing};
      }
    }
    return std::nullopt;
  }

  storage::Store& store_;
  std::vector<storage::LogRecord> logs_;
  analysis::ChangePolicy policy_;
  std::map<std::int64_t, Entry> entries_;
  unsigned generation_ = 0;
};

std::optional<std::size_t> index_of(const std::vector<storage::LogRecord>& logs, std::int64_t log_id) {
  const auto found = std::find_if(logs.begin(), logs.end(), [&](const storage::LogRecord& l) { return l.id == log_id; });
  return found == logs.end() ? std::nullopt : std::optional<std::size_t>(found - logs.begin());
}

// One unit for the field figures of a history: microtesla when every analysed
// swing's unit converts, else the common unit when all agree, else none (each
// swing stays in its own unit). Scales the figures in place.
std::optional<std::string> unify_units(std::vector<DeviceSwing>& swings) {
  std::vector<std::string> units;
  bool convertible = true;
  for (const DeviceSwing& swing : swings) {
    if (!swing.figures) continue;
    if (std::find(units.begin(), units.end(), swing.log.metadata.unit) == units.end()) units.push_back(swing.log.metadata.unit);
    convertible = convertible && microtesla_factor(swing.log.metadata.unit).has_value();
  }
  if (units.size() <= 1 && !convertible) return units.empty() ? std::string() : units.front();
  if (!convertible) return std::nullopt;
  for (DeviceSwing& swing : swings) {
    if (swing.figures) scale(*swing.figures, *microtesla_factor(swing.log.metadata.unit));
  }
  return std::string("uT");
}

// ---- JSON of a comparison ----------------------------------------------------

json comparison_json(const SwingComparison& comparison) {
  const analysis::CalibrationChange& c = comparison.change;
  const auto optional_number = [](const std::optional<double>& value) { return value ? json(*value) : json(nullptr); };
  return json{{"reference_log_id", comparison.reference_log_id},
              {"changed", c.changed()},
              {"classification", std::string(analysis::to_string(c.disturbance))},
              {"unit", comparison.unit},
              {"center_shift", c.center_shift},
              {"center_shift_sigma", c.center_shift_sigma},
              {"center_heading_deg", c.center_heading_deg},
              {"anisotropy_change", c.anisotropy_change},
              {"anisotropy_sigma", c.anisotropy_sigma},
              {"anisotropy_heading_deg", c.anisotropy_heading_deg},
              {"smith_heading_deg", optional_number(c.smith_heading_deg)},
              {"smith_sigma_deg", optional_number(c.smith_sigma_deg)},
              {"field_change_pct", 100.0 * c.field_change_fraction},
              {"field_magnitude_changed", c.field_magnitude_changed},
              {"reason", c.reason}};
}

json warning_json(const SwingComparison& comparison) {
  json out = comparison_json(comparison);
  out["code"] = kCalibrationChangedCode;
  out["message"] = "calibration changed since log " + std::to_string(comparison.reference_log_id) + " (" +
                   std::string(analysis::to_string(comparison.change.disturbance)) + "): " + comparison.change.reason;
  return out;
}

// The calibration_changed warnings a swing's result should carry, as a JSON array text.
std::string wanted_warnings(const std::optional<SwingComparison>& comparison) {
  json out = json::array();
  if (comparison && comparison->change.changed()) out.push_back(warning_json(*comparison));
  return out.dump();
}

// ---- time ------------------------------------------------------------------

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

}  // namespace

std::string_view to_string(SwingStatus status) {
  switch (status) {
    case SwingStatus::NotAnalysed: return "not_analysed";
    case SwingStatus::Ok: return "ok";
    case SwingStatus::Refused: return "refused";
    case SwingStatus::Unreadable: return "unreadable";
  }
  return "unreadable";
}

std::string swing_comparison_text(const SwingComparison& comparison) { return comparison_json(comparison).dump(); }

std::string calibration_warning_text(const SwingComparison& comparison) { return warning_json(comparison).dump(); }

storage::Result<DeviceHistory> device_history(storage::Store& store, const std::string& device_id,
                                              const analysis::ChangePolicy& policy) {
  storage::Result<std::vector<storage::LogRecord>> logs = store.logs_of_device(device_id);
  if (!logs) return std::unexpected(logs.error());
  HistoryReader reader(store, *logs, policy);
  DeviceHistory history;
  history.device_id = device_id;
  for (std::size_t i = 0; i < logs->size(); ++i) {
    storage::Result<const StoredSwing*> stored = reader.at(i);
    if (!stored) return std::unexpected(stored.error());
    storage::Result<std::optional<SwingComparison>> comparison = reader.comparison(i);
    if (!comparison) return std::unexpected(comparison.error());
    DeviceSwing swing;
    swing.log = (*logs)[i];
    swing.status = (*stored)->status;
    swing.baseline = is_baseline(swing.log);
    swing.figures = (*stored)->figures;
    swing.heading_rms_before_deg = (*stored)->rms_before_deg;
    swing.heading_rms_after_deg = (*stored)->rms_after_deg;
    swing.comparison = std::move(*comparison);
    history.swings.push_back(std::move(swing));
  }
  history.unit = unify_units(history.swings);
  return history;
}

DeviceStatus device_status(const storage::DeviceRecord& device, const DeviceHistory& history,
                           const DuePolicy& policy, std::chrono::system_clock::time_point now) {
  DeviceStatus out;
  out.device = device;
  const auto last = std::find_if(history.swings.rbegin(), history.swings.rend(),
                                 [](const DeviceSwing& s) { return s.figures.has_value(); });
  if (last == history.swings.rend()) {
    out.due_reasons.push_back("no analysed swing");
    return out;
  }
  out.last_swing = *last;
  const double now_seconds = std::chrono::duration<double>(now.time_since_epoch()).count();
  const double due_at = epoch_seconds(last->log.uploaded_at).value_or(now_seconds) +
                        policy.swing_interval_days * kSecondsPerDay;
  out.due_at = iso_from_epoch(due_at);
  if (now_seconds >= due_at) out.due_reasons.push_back("last swing older than the swing interval");
  if (last->changed()) out.due_reasons.push_back("calibration changed at the last swing");
  if (last->heading_rms_after_deg && *last->heading_rms_after_deg > policy.heading_tolerance_deg) {
    out.due_reasons.push_back("heading error after compensation above the tolerance");
  }
  return out;
}

storage::Result<std::vector<DeviceStatus>> fleet_status(storage::Store& store, const DuePolicy& policy,
                                                        std::chrono::system_clock::time_point now) {
  storage::Result<std::vector<storage::DeviceRecord>> devices = store.list_devices();
  if (!devices) return std::unexpected(devices.error());
  std::vector<DeviceStatus> out;
  for (const storage::DeviceRecord& device : *devices) {
    storage::Result<DeviceHistory> history = device_history(store, device.device_id);
    if (!history) return std::unexpected(history.error());
    out.push_back(device_status(device, *history, policy, now));
  }
  return out;
}

struct ChangeDetector::Impl {
  std::string device_id;
  HistoryReader reader;

  std::expected<void, PipelineError> annotate(std::int64_t log_id, std::string& document) {
    std::optional<std::size_t> index = index_of(reader.logs(), log_id);
    if (!index) {
      // Moved to the device since it was opened: read its logs again.
      storage::Result<std::vector<storage::LogRecord>> logs = reader.store().logs_of_device(device_id);
      if (!logs) return std::unexpected(from_storage(logs.error()));
      reader.set_logs(std::move(*logs));
      index = index_of(reader.logs(), log_id);
      if (!index) return {};
    }
    // Earlier results may have been saved by other writers since the last call.
    reader.recheck();
    StoredSwing current = read_document(document);
    reader.put(log_id, current, std::nullopt, true);
    if (!current.figures) return {};
    storage::Result<std::optional<SwingComparison>> comparison = reader.comparison(*index);
    if (!comparison) return std::unexpected(from_storage(comparison.error()));
    const std::string wanted = wanted_warnings(*comparison);
    if (wanted == current.stored_warnings) return {};
    document = with_calibration_warnings(document, wanted);
    current.stored_warnings = wanted;
    reader.put(log_id, std::move(current), std::nullopt, true);
    return {};
  }

  std::expected<void, PipelineError> saved(std::int64_t log_id, const std::optional<storage::AnalysisRecord>& row) {
    if (!reader.pending(log_id)) return {};
    std::optional<Stamp> stamp;
    if (row) {
      stamp = Stamp{row->id, row->revision};
    } else {
      storage::Result<std::optional<Stamp>> stored = reader.stamp_in_store(log_id);
      if (!stored) {
        reader.forget(log_id);  // read from the store when next needed
        return std::unexpected(from_storage(stored.error()));
      }
      stamp = *stored;
    }
    // Not saved after all (the log was deleted): read it from the store when needed.
    if (!stamp) {
      reader.forget(log_id);
      return {};
    }
    reader.mark_saved(log_id, *stamp);
    return {};
  }

  std::expected<std::vector<storage::AnalysisRecord>, PipelineError> refresh(std::optional<std::int64_t> from_log_id) {
    std::vector<storage::AnalysisRecord> rewritten;
    reader.forget_pending();
    for (int attempt = 0; attempt < kRefreshAttempts; ++attempt) {
      storage::Result<std::vector<storage::LogRecord>> logs = reader.store().logs_of_device(device_id);
      if (!logs) return std::unexpected(from_storage(logs.error()));
      reader.set_logs(std::move(*logs));
      reader.recheck();
      // A log that is no longer the device's: every later judgement may depend on it.
      const std::size_t start = from_log_id ? index_of(reader.logs(), *from_log_id).value_or(0) : 0;
      bool raced = false;
      for (std::size_t i = start; i < reader.logs().size() && !raced; ++i) {
        storage::Result<const StoredSwing*> stored = reader.at(i);
        if (!stored) return std::unexpected(from_storage(stored.error()));
        if (!(*stored)->figures) continue;
        storage::Result<std::optional<SwingComparison>> comparison = reader.comparison(i);
        if (!comparison) return std::unexpected(from_storage(comparison.error()));
        const std::string wanted = wanted_warnings(*comparison);
        if (wanted == (*stored)->stored_warnings) continue;
        std::expected<std::optional<storage::AnalysisRecord>, PipelineError> replaced = rewrite(i, wanted);
        if (!replaced) return std::unexpected(replaced.error());
        if (!*replaced) {
          raced = true;
          continue;
        }
        rewritten.push_back(std::move(**replaced));
      }
      if (!raced) return rewritten;
    }
    return rewritten;
  }

  // Rewrites the warnings of logs()[i]'s stored result, if it is still the row
  // its figures were read from; std::nullopt when another writer got there first.
  std::expected<std::optional<storage::AnalysisRecord>, PipelineError> rewrite(std::size_t i, const std::string& wanted) {
    const std::int64_t log_id = reader.logs()[i].id;
    const std::optional<std::pair<StoredSwing, std::optional<Stamp>>> kept = reader.kept(log_id);
    storage::Result<std::optional<storage::AnalysisRecord>> row =
        reader.store().latest_analysis(log_id, std::string(analysis::kAnalysisVersion));
    if (!row && row.error().kind != storage::StorageError::Kind::NotFound) return std::unexpected(from_storage(row.error()));
    if (!kept || !kept->second || !row || !*row || Stamp{(*row)->id, (*row)->revision} != *kept->second) {
      return std::nullopt;
    }
    storage::Result<storage::AnalysisRecord> replaced = reader.store().replace_analysis_result(
        (*row)->id, (*row)->revision, with_calibration_warnings((*row)->result, wanted));
    if (!replaced) {
      const storage::StorageError::Kind kind = replaced.error().kind;
      if (kind == storage::StorageError::Kind::Conflict || kind == storage::StorageError::Kind::NotFound) {
        return std::nullopt;
      }
      return std::unexpected(from_storage(replaced.error()));
    }
    StoredSwing swing = kept->first;
    swing.stored_warnings = wanted;
    reader.put(log_id, std::move(swing), Stamp{replaced->id, replaced->revision}, false);
    return std::optional<storage::AnalysisRecord>(std::move(*replaced));
  }
};

ChangeDetector::ChangeDetector(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
ChangeDetector::ChangeDetector(ChangeDetector&&) noexcept = default;
ChangeDetector& ChangeDetector::operator=(ChangeDetector&&) noexcept = default;
ChangeDetector::~ChangeDetector() = default;

std::expected<ChangeDetector, PipelineError> ChangeDetector::open(storage::Store& store, const std::string& device_id,
                                                                  const analysis::ChangePolicy& policy) {
  std::vector<storage::LogRecord> logs;
  if (!device_id.empty()) {
    storage::Result<std::vector<storage::LogRecord>> read = store.logs_of_device(device_id);
    if (!read) return std::unexpected(from_storage(read.error()));
    logs = std::move(*read);
  }
  return ChangeDetector(std::make_unique<Impl>(Impl{device_id, HistoryReader(store, std::move(logs), policy)}));
}

std::expected<void, PipelineError> ChangeDetector::annotate(std::int64_t log_id, std::string& document) {
  return impl_->annotate(log_id, document);
}

std::expected<void, PipelineError> ChangeDetector::saved(std::int64_t log_id,
                                                         const std::optional<storage::AnalysisRecord>& row) {
  return impl_->saved(log_id, row);
}

std::expected<std::vector<storage::AnalysisRecord>, PipelineError> ChangeDetector::refresh(
    std::optional<std::int64_t> from_log_id) {
  if (impl_->device_id.empty()) return std::vector<storage::AnalysisRecord>{};
  return impl_->refresh(from_log_id);
}

std::expected<std::vector<storage::AnalysisRecord>, PipelineError> refresh_calibration_warnings(
    storage::Store& store, const std::string& device_id, std::optional<std::int64_t> from_log_id,
    const analysis::ChangePolicy& policy) {
  std::expected<ChangeDetector, PipelineError> detector = ChangeDetector::open(store, device_id, policy);
  if (!detector) return std::unexpected(detector.error());
  return detector->refresh(from_log_id);
}

}  // namespace swinglab::pipeline
