// A device's calibration over time (issue 17): its swings in time order, read
// from the stored results of the current analysis version, each compared with
// the device's reference swing (analysis/calibration_history.hpp); which devices
// are due a swing; and the `calibration_changed` warning that the analysis of a
// device's log writes into its stored result document.
//
// One rule everywhere: the reference of a swing is chosen among the device's
// EARLIER logs (uploaded_at, then id): the latest analysed ("ok") log tagged
// `baseline` before it, else the analysed log just before it (its last accepted
// swing). A log tagged `baseline`, the first analysed swing and a refused log
// have no reference. A swing's change therefore depends only on it and on the
// logs before it, so the history shown by the API and the warnings stored in
// the results agree, and later uploads never change an earlier judgement.
//
// Two swings are compared in microtesla when both logs' units convert, else
// as stored when both have the same unit; otherwise they are not compared.
//
// No HTTP and no JSON types here: the API writes the typed history, and the
// one JSON form of a change (the history's `change` object and the figures of
// the warning) is the field tables of pipeline/device_history_tables.hpp.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <expected>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "analysis/calibration_history.hpp"
#include "pipeline/error.hpp"
#include "storage/store.hpp"

namespace swinglab::pipeline {

// A log tagged so is its device's baseline: later swings are compared with it
// instead of with the swing before them (the latest such log before a swing).
inline constexpr std::string_view kBaselineTag = "baseline";
// The code of the warning a changed swing carries, on its stored result and in the history.
inline constexpr std::string_view kCalibrationChangedCode = "calibration_changed";

// What the stored result of the current analysis version says about a log.
enum class SwingStatus { NotAnalysed, Ok, Refused, Unreadable };
// Every status, in the order the schema lists them.
inline constexpr SwingStatus kSwingStatuses[] = {SwingStatus::Ok, SwingStatus::Refused, SwingStatus::NotAnalysed,
                                                 SwingStatus::Unreadable};
// "not_analysed", "ok", "refused", "unreadable".
std::string_view to_string(SwingStatus status);

// A swing compared with its reference swing.
struct SwingComparison {
  std::int64_t reference_log_id = 0;
  // Of change.center_shift and center_shift_sigma: "uT" when both logs' units
  // convert to microtesla, else the unit both logs share.
  std::string unit;
  analysis::CalibrationChange change;  // change.reference_index: index in the device's history
};

// One log of a device, as its history lists it.
struct DeviceSwing {
  storage::LogRecord log;
  SwingStatus status = SwingStatus::NotAnalysed;
  bool baseline = false;  // tagged kBaselineTag
  // The figures of an "ok" result, in DeviceHistory::unit (in the log's own
  // unit when the history has none).
  std::optional<analysis::SwingFigures> figures;
  std::optional<double> heading_rms_before_deg;  // deviation.before.stats.absolute_rms_deg
  std::optional<double> heading_rms_after_deg;   // deviation.stats.absolute_rms_deg
  // Against the reference; absent for the first analysed swing, a baseline, a
  // swing that is not "ok", and a pair of logs whose units do not compare.
  std::optional<SwingComparison> comparison;

  bool changed() const { return comparison && comparison->change.changed(); }
};

struct DeviceHistory {
  std::string device_id;
  std::vector<DeviceSwing> swings;  // every log of the device, oldest first
  // The unit of the listed field figures: "uT" when every analysed swing's
  // unit converts, else the one unit they share; std::nullopt when they are
  // mixed and do not all convert (each swing then stays in its own unit).
  std::optional<std::string> unit;
};

// The history of one device (empty swings when no log names it). Fails only
// when the store does; an unreadable stored result is SwingStatus::Unreadable.
storage::Result<DeviceHistory> device_history(storage::Store& store, const std::string& device_id,
                                              const analysis::ChangePolicy& policy = {});

// When a device is due a swing.
struct DuePolicy {
  double swing_interval_days = 365.0;
  double heading_tolerance_deg = 1.0;  // heading RMS after compensation
};

// A device's line in the fleet: its last analysed swing and whether it is due.
struct DeviceStatus {
  storage::DeviceRecord device;
  std::optional<DeviceSwing> last_swing;  // the last "ok" swing
  std::optional<std::string> due_at;      // last swing's upload + the interval, "YYYY-MM-DDTHH:MM:SSZ"
  // Why it is due, in this order: "no analysed swing", "last swing older than
  // the swing interval", "calibration changed at the last swing", "heading
  // error after compensation above the tolerance".
  std::vector<std::string> due_reasons;

  bool due() const { return !due_reasons.empty(); }
};

DeviceStatus device_status(const storage::DeviceRecord& device, const DeviceHistory& history,
                           const DuePolicy& policy, std::chrono::system_clock::time_point now);

// Every device named by a log, by name, with its status.
storage::Result<std::vector<DeviceStatus>> fleet_status(storage::Store& store, const DuePolicy& policy,
                                                        std::chrono::system_clock::time_point now);

// The `calibration_changed` warning of a changed swing: {code, message} and the
// fields of the comparison ({reference_log_id, changed, classification, unit,
// center_shift, ...}), written by calibration_warning_table()
// (pipeline/device_history_tables.hpp), which with calibration_change_table()
// also writes the history's `change` object.
std::string calibration_warning_text(const SwingComparison& comparison);

// ---- the warning on stored results -----------------------------------------

// Judges one device's logs as they are analysed, and keeps what it read for
// the next one (a batch commits a device's logs one after the other): a stored
// result it relies on again is first checked against the row's revision
// stamp, so a result saved meanwhile by another writer is read anew. Holds no
// result documents, only their figures. Not thread-safe; the store must
// outlive it.
class ChangeDetector {
 public:
  // Reads the device's logs (oldest first). Fails with Busy or Storage.
  static std::expected<ChangeDetector, PipelineError> open(storage::Store& store, const std::string& device_id,
                                                           const analysis::ChangePolicy& policy = {});
  ChangeDetector(ChangeDetector&&) noexcept;
  ChangeDetector& operator=(ChangeDetector&&) noexcept;
  ~ChangeDetector();

  // Compares the freshly computed result `document` of the device's log
  // `log_id` with the device's reference swing among its earlier logs and,
  // when the calibration changed, adds the `calibration_changed` warning to the
  // document's "warnings". A refused document, a baseline and a swing without
  // an earlier analysed swing are left as they are; so is a log the device did
  // not have when it was opened. The document stands in for the log's stored
  // result until saved() is called. Fails with Busy or Storage.
  std::expected<void, PipelineError> annotate(std::int64_t log_id, std::string& document);

  // The annotated document of log_id was saved as `row` (std::nullopt: read
  // the row's stamp from the store, e.g. after a batch step). On failure the
  // detector forgets the document and reads the log's stored result when it
  // next needs it. Fails with Busy or Storage.
  std::expected<void, PipelineError> saved(std::int64_t log_id, const std::optional<storage::AnalysisRecord>& row);

  // Brings the `calibration_changed` warnings of the device's stored results,
  // for its logs from `from_log_id` on in time order (every log when absent
  // or no longer the device's), in line with the results they compare: a
  // result whose warning is missing, stale or no longer due is rewritten
  // (Store::replace_analysis_result, only if nobody saved it meanwhile; on
  // such a race the device is read again). Reads the device's logs again
  // first. Run after a result of the device is saved, so that the logs after
  // it follow it (a re-analysed or refused earlier swing, two logs analysed at
  // once) and it is judged again on what the store holds now. Returns the rows
  // rewritten. Fails with Busy or Storage.
  std::expected<std::vector<storage::AnalysisRecord>, PipelineError> refresh(std::optional<std::int64_t> from_log_id);

 private:
  struct Impl;
  explicit ChangeDetector(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// ChangeDetector::open, then refresh.
std::expected<std::vector<storage::AnalysisRecord>, PipelineError> refresh_calibration_warnings(
    storage::Store& store, const std::string& device_id, std::optional<std::int64_t> from_log_id = std::nullopt,
    const analysis::ChangePolicy& policy = {});

// A log's metadata was changed (`after`) or the log deleted (std::nullopt):
// when that moved it to another device, or tagged or untagged it as the
// baseline, the `calibration_changed` warnings of the device it left and of
// the one it joined are refreshed, since what their swings compare with may
// have changed. Other edits change nothing. Fails with Busy or Storage (the
// edit itself stands; the next analysis of the device refreshes again).
std::expected<void, PipelineError> refresh_after_log_change(storage::Store& store, const storage::LogRecord& before,
                                                            const std::optional<storage::LogRecord>& after);

}  // namespace swinglab::pipeline
