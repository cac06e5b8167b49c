// DTO serialisation and error conversion for the REST API.
#include "server/api_dto.hpp"

#include <algorithm>
#include <charconv>
#include <initializer_list>
#include <limits>
#include <memory>
#include <numbers>
#include <span>

#include "analysis/swing_analysis.hpp"
#include "pipeline/calibration.hpp"
#include "pipeline/device_history_tables.hpp"
#include "pipeline/enum_names.hpp"
#include "pipeline/result_document.hpp"
#include "pipeline/result_tables.hpp"

namespace swinglab::server {
namespace {

using json_fields::Meta;
using json_fields::Object;
using nlohmann::json;

template <class T, class Build>
std::unique_ptr<const Object<T>> table(std::string name, std::string description, Build build) {
  auto t = std::make_unique<Object<T>>(std::move(name), std::move(description));
  build(*t);
  return t;
}

const Meta kTimestamp{.format = "date-time", .example = json("2026-12-01T08:30:00.000Z")};

std::vector<std::string> channel_names() { return {kChannelNames.begin(), kChannelNames.end()}; }

const Object<storage::LogRecord>& metadata_table() {
  static const auto t = table<storage::LogRecord>("LogMetadata", "A log's metadata as given at upload or by PATCH",
                                                  [](auto& o) {
    using L = storage::LogRecord;
    o.field("file_name", "Name the log is stored under", [](const L& l) -> const auto& { return l.metadata.file_name; })
        .field("source_format", "Format the file was read as (csv, json, nmea, ulog, dataflash)",
               [](const L& l) -> const auto& { return l.metadata.source_format; })
        .field("unit", "Field unit (T, mT, uT, nT, G, mG, counts ...); empty when the log names none",
               [](const L& l) -> const auto& { return l.metadata.unit; })
        .field("device_id", "Device the log was recorded on", [](const L& l) -> const auto& { return l.metadata.device_id; })
        .field("platform", "Vehicle or platform", [](const L& l) -> const auto& { return l.metadata.platform; })
        .field("case_label", "Disturbance case (original, hard1, soft1, ...)",
               [](const L& l) -> const auto& { return l.metadata.case_label; })
        .field("session_id", "Session the log belongs to", [](const L& l) -> const auto& { return l.metadata.session_id; })
        .field("tags", "Tags, sorted, without duplicates", [](const L& l) -> const auto& { return l.metadata.tags; })
        .field("notes", "Free text", [](const L& l) -> const auto& { return l.metadata.notes; });
  });
  return *t;
}

}  // namespace

const Object<storage::LogRecord>& log_table() {
  static const auto t = table<storage::LogRecord>("Log", "A stored rotation log", [](auto& o) {
    using L = storage::LogRecord;
    o.field("id", "Log id", &L::id)
        .merge(metadata_table(), [](const L& l) -> const L& { return l; })
        .field("content_hash", "SHA-256 of the uploaded bytes (hex)", &L::content_hash)
        .field("uploaded_at", "Upload time (UTC)", &L::uploaded_at, kTimestamp)
        .field("sample_count", "Samples", &L::sample_count)
        .field("byte_size", "Bytes of the uploaded file", &L::byte_size)
        .field("channels", "Channels the log holds",
               [](const L& l) {
                 std::vector<std::string> out;
                 for (Channel channel : l.channels) out.emplace_back(channel_name(channel));
                 return out;
               });
    // The items of "channels" are channel names.
  });
  return *t;
}

namespace {

const Object<storage::JobProgress>& progress_table() {
  static const auto t = table<storage::JobProgress>(
      "JobProgress", "Progress of a job; done + skipped = total once a batch has finished", [](auto& o) {
        using P = storage::JobProgress;
        o.field("done", "Logs processed", &P::done)
            .field("total", "Logs the job covers", &P::total)
            .field("failed", "Logs whose analysis was refused or failed (counted in done)", &P::failed)
            .field("skipped", "Logs deleted before the batch reached them", &P::skipped)
            .field("cursor", "Last log id processed; null before the first", &P::cursor);
      });
  return *t;
}

std::vector<std::string> job_kinds() {
  return {std::string(storage::to_string(storage::JobKind::Analyze)),
          std::string(storage::to_string(storage::JobKind::Reprocess))};
}

std::vector<std::string> job_states() {
  std::vector<std::string> out;
  for (storage::JobState state : {storage::JobState::Queued, storage::JobState::Running, storage::JobState::Succeeded,
                                  storage::JobState::Failed}) {
    out.emplace_back(storage::to_string(state));
  }
  return out;
}

}  // namespace

const Object<storage::JobRecord>& job_table() {
  static const auto t = table<storage::JobRecord>("Job", "An analysis job (one log) or a reprocess batch", [](auto& o) {
    using J = storage::JobRecord;
    o.field("id", "Job id", &J::id)
        .field("kind", "analyze (one log) or reprocess (a batch)", [](const J& j) { return storage::to_string(j.kind); },
               Meta{.values = job_kinds()})
        .field("state", "Where the job is", [](const J& j) { return storage::to_string(j.state); },
               Meta{.values = job_states()})
        .field("log_id", "The log of an analyze job; null for a batch", &J::log_id)
        .field("parent_id",
               "For a part of a batch shared by several servers: the batch job, whose progress sums its parts'; "
               "null otherwise",
               &J::parent_id)
        .field("attempts", "Runs started", &J::attempts)
        .field("max_attempts", "Runs allowed before the job fails", &J::max_attempts)
        .field("error", "Why it failed; null otherwise", &J::error)
        .object("progress", "Progress", progress_table(), &J::progress)
        .field("created_at", "When it was queued (UTC)", &J::created_at, kTimestamp)
        .field("started_at", "When its latest run started; null before", &J::started_at, kTimestamp)
        .field("finished_at", "When it finished; null before", &J::finished_at, kTimestamp);
  });
  return *t;
}

namespace {

const Object<LogOutcome>& outcome_table() {
  static const auto t = table<LogOutcome>(
      "LogOutcome",
      "The outcome of a log's analysis: ok or refused (a stored result of the current analysis version), else the "
      "latest job's state, else none",
      [](auto& o) {
        o.field("status", "Outcome", &LogOutcome::status,
                Meta{.values = {std::begin(storage::kOutcomeStatuses), std::end(storage::kOutcomeStatuses)}})
            .field("heading_rms_after_deg", "Heading RMS error after compensation (deviation.after.stats.absolute_rms_deg)",
                   &LogOutcome::heading_rms_after_deg)
            .field("warnings", "Warnings of the result", &LogOutcome::warnings, Meta{.minimum = 0})
            .field("error", "A refusal's message, or the failed job's error", &LogOutcome::error);
      });
  return *t;
}

const Object<ListedLog>& listed_log_table() {
  static const auto t = table<ListedLog>("ListedLog", "A log with its analysis outcome", [](auto& o) {
    o.merge(log_table(), [](const ListedLog& l) -> const auto& { return l.log; })
        .object("analysis", "Its analysis outcome", outcome_table(), &ListedLog::analysis);
  });
  return *t;
}

template <class Body, class Item>
void page_fields(Object<Body>& o, const Object<Item>& items) {
  o.object("items", "This page", items, &Body::items)
      .field("total", "Matches in all", &Body::total, Meta{.minimum = 0})
      .field("limit", "Page size", [](const Body& b) { return b.page.limit; }, Meta{.minimum = 1})
      .field("offset", "Items skipped", [](const Body& b) { return b.page.offset; }, Meta{.minimum = 0});
}

const Object<LogListBody>& log_list_table() {
  static const auto t = table<LogListBody>("LogPage", "A page of logs", [](auto& o) { page_fields(o, listed_log_table()); });
  return *t;
}

const Object<JobListBody>& job_list_table() {
  static const auto t = table<JobListBody>("JobPage", "A page of jobs, newest first", [](auto& o) { page_fields(o, job_table()); });
  return *t;
}

const Object<storage::LogRecord>& log_envelope_table() {
  static const auto t = table<storage::LogRecord>("LogResponse", "One log", [](auto& o) {
    o.object("log", "The log", log_table(), [](const storage::LogRecord& l) -> const auto& { return l; });
  });
  return *t;
}

const Object<storage::JobRecord>& job_envelope_table() {
  static const auto t = table<storage::JobRecord>("JobResponse", "The job queued or running for the request",
                                                  [](auto& o) {
    o.object("job", "The job", job_table(), [](const storage::JobRecord& j) -> const auto& { return j; });
  });
  return *t;
}

const Object<LogDetail>& log_detail_table() {
  static const auto t = table<LogDetail>("LogDetail", "One log's metadata and latest job", [](auto& o) {
    o.object("log", "The log", log_table(), &LogDetail::log)
        .object("latest_job", "Its latest job; null when none", job_table(), &LogDetail::latest_job);
  });
  return *t;
}

const Object<ingest::ParseWarning>& parse_warning_table() {
  static const auto t = table<ingest::ParseWarning>("ParseWarning", "Something the parser noticed but accepted",
                                                    [](auto& o) {
    o.field("code", "Stable code", &ingest::ParseWarning::code)
        .field("message", "What it noticed", &ingest::ParseWarning::message)
        .field("line", "1-based line; 0 when not about one line", &ingest::ParseWarning::line);
  });
  return *t;
}

const Object<ReadAs>& read_as_table() {
  static const auto t = table<ReadAs>("ReadAs", "How the file was read", [](auto& o) {
    o.field("columns", "Column mapping used (channel:column, ...); empty when the names were recognised",
            &ReadAs::columns)
        .field("time_unit", "Clock of the time column (s, ms, us, ns); null when there is none", &ReadAs::time_unit)
        .field("instance", "Magnetometer instance read from a ULog or DataFlash log; null otherwise", &ReadAs::instance)
        .field("extra_columns", "Numeric columns that feed no channel", &ReadAs::extra_columns);
  });
  return *t;
}

const Object<UploadCreated>& upload_created_table() {
  static const auto t = table<UploadCreated>("UploadCreated", "A new log, stored, with its analysis queued",
                                             [](auto& o) {
    o.object("log", "The stored log", log_table(), &UploadCreated::log)
        .object("job", "Its analysis job", job_table(), &UploadCreated::job)
        .field("duplicate", "false: new bytes", [](const UploadCreated&) { return false; })
        .object("warnings", "What the parser noticed", parse_warning_table(), &UploadCreated::warnings)
        .object("read_as", "How the file was read", read_as_table(), &UploadCreated::read_as);
  });
  return *t;
}

const Object<UploadDuplicate>& upload_duplicate_table() {
  static const auto t = table<UploadDuplicate>(
      "UploadDuplicate", "The same bytes were stored before: nothing was written", [](auto& o) {
        o.object("log", "The stored log", log_table(), &UploadDuplicate::log)
            .field("duplicate", "true: bytes already stored", [](const UploadDuplicate&) { return true; })
            .field("metadata_differences", "Each metadata field of the upload that differs from the stored log",
                   &UploadDuplicate::metadata_differences);
      });
  return *t;
}

const Object<SampleTable>& channels_table() {
  static const auto t = table<SampleTable>(
      "SampleChannels", "One array per channel the log holds (absent channels are left out), values in the log's unit "
                        "(t seconds, headings and angles degrees)",
      [](auto& o) {
        for (std::size_t c = 0; c < kChannelCount; ++c) {
          o.field(std::string(kChannelNames[c]), "", [c](const SampleTable& table) {
            const std::vector<double>& column = table.channels[c];
            return column.empty() ? std::nullopt : std::optional<std::vector<double>>(column);
          }, Meta{.optional = true});
        }
      });
  return *t;
}

const Object<SamplesBody>& samples_table() {
  static const auto t = table<SamplesBody>("Samples", "A log's samples as JSON columns", [](auto& o) {
    o.field("log_id", "The log", &SamplesBody::log_id)
        .field("unit", "Field unit of the log (empty when it names none)", &SamplesBody::unit)
        .field("sample_count", "Samples in the log", &SamplesBody::sample_count)
        .field("returned", "Samples returned (after max_points)", [](const SamplesBody& b) { return b.index.size(); })
        .field("index", "Sample index of each returned sample", &SamplesBody::index)
        .object("channels", "The columns", channels_table(), &SamplesBody::channels);
  });
  return *t;
}

const Object<Health>& health_table() {
  static const auto t = table<Health>("Health", "The server and its database answer", [](auto& o) {
    o.field("status", "ok", [](const Health&) { return std::string_view("ok"); }, Meta{.values = {"ok"}})
        .field("schema_version", "Database schema version", &Health::schema_version);
  });
  return *t;
}

std::vector<std::string> swing_statuses() {
  return pipeline::names_of(pipeline::kSwingStatuses, [](pipeline::SwingStatus s) { return pipeline::to_string(s); });
}

const Object<analysis::SmithCoefficients>& swing_smith_table() {
  static const auto t = table<analysis::SmithCoefficients>(
      "SwingSmith", "A-E of the raw heading's error (the result's deviation.before.coefficients), degrees",
      [](auto& o) { pipeline::smith_term_fields(o, pipeline::SmithKeys::Upper); });
  return *t;
}

// A figure of an analysed swing: left out of a swing that has none.
template <class Get>
auto figure(Get get) {
  return [get](const SwingItem& item) {
    using Value = std::invoke_result_t<Get, const analysis::SwingFigures&, const pipeline::DeviceSwing&>;
    const pipeline::DeviceSwing& swing = *item.swing;
    return swing.figures ? std::optional<Value>(get(*swing.figures, swing)) : std::nullopt;
  };
}

const Object<SwingItem>& swing_table() {
  static const auto t = table<SwingItem>(
      "Swing", "One swing of a device; the figures (center ... heading_rms_after_deg) only when analysed",
      [](auto& o) {
        using I = SwingItem;
        using F = analysis::SwingFigures;
        using S = pipeline::DeviceSwing;
        const Meta analysed{.optional = true};
        o.field("log_id", "The swing's log", [](const I& i) { return i.swing->log.id; })
            .field("file_name", "Its file name", [](const I& i) -> const auto& { return i.swing->log.metadata.file_name; })
            .field("case_label", "Its case label",
                   [](const I& i) -> const auto& { return i.swing->log.metadata.case_label; })
            .field("uploaded_at", "Upload time (UTC)", [](const I& i) -> const auto& { return i.swing->log.uploaded_at; },
                   kTimestamp)
            .field("unit", "Unit of the field figures: the history's unit, else the log's own", &I::unit)
            .field("stored_unit", "The log's own unit", [](const I& i) -> const auto& { return i.swing->log.metadata.unit; })
            .field("baseline", "Tagged baseline: later swings are compared with it", [](const I& i) { return i.swing->baseline; })
            .field("status", "What the stored result of the current analysis version says",
                   [](const I& i) { return pipeline::to_string(i.swing->status); }, Meta{.values = swing_statuses()})
            .field("analysis_version", "The analysis version the figures come from",
                   [](const I&) { return analysis::kAnalysisVersion; })
            .object("change", "Against the reference swing; null without one", pipeline::calibration_change_table(),
                    [](const I& i) -> const auto& { return i.swing->comparison; })
            .object("warnings", "The calibration_changed warning of a changed swing", pipeline::calibration_warning_table(),
                    [](const I& i) {
                      const pipeline::DeviceSwing& s = *i.swing;
                      return s.changed() ? std::span<const pipeline::SwingComparison>(&*s.comparison, 1)
                                         : std::span<const pipeline::SwingComparison>();
                    })
            .field("center", "Ellipse centre [x, y] (hard iron), in unit",
                   figure([](const F& f, const S&) { return std::array<double, 2>{f.ellipse.center.x(), f.ellipse.center.y()}; }),
                   analysed)
            .field("center_sigma", "Its 1-sigma [x, y]",
                   figure([](const F& f, const S&) { return std::array<double, 2>{f.sigma.cx, f.sigma.cy}; }), analysed)
            .field("rx", "Semi-major axis", figure([](const F& f, const S&) { return f.ellipse.rx; }), analysed)
            .field("ry", "Semi-minor axis", figure([](const F& f, const S&) { return f.ellipse.ry; }), analysed)
            .field("phi_deg", "Rotation of the major axis, degrees",
                   figure([](const F& f, const S&) { return f.ellipse.phi * 180.0 / std::numbers::pi; }), analysed)
            .field("phi_determined", "false for a near-circular fit: phi means nothing",
                   figure([](const F& f, const S&) { return f.phi_determined; }), analysed)
            .field("field_magnitude", "Mean radius (rx + ry) / 2",
                   figure([](const F& f, const S&) { return 0.5 * (f.ellipse.rx + f.ellipse.ry); }), analysed)
            .object("smith_before", "A-E of the raw heading; null when the log had no reference heading",
                    swing_smith_table(), figure([](const F& f, const S&) { return f.smith; }), analysed)
            .field("heading_rms_before_deg", "Heading RMS error before compensation; null when unknown",
                   figure([](const F&, const S& s) { return s.heading_rms_before_deg; }), analysed)
            .field("heading_rms_after_deg", "Heading RMS error after compensation; null when unknown",
                   figure([](const F&, const S& s) { return s.heading_rms_after_deg; }), analysed);
      });
  return *t;
}

const Object<pipeline::DeviceSwing>& last_swing_table() {
  static const auto t = table<pipeline::DeviceSwing>("LastSwing", "A device's last analysed swing", [](auto& o) {
    using S = pipeline::DeviceSwing;
    o.field("log_id", "Its log", [](const S& s) { return s.log.id; })
        .field("uploaded_at", "Upload time (UTC)", [](const S& s) -> const auto& { return s.log.uploaded_at; }, kTimestamp)
        .field("heading_rms_after_deg", "Heading RMS error after compensation; null when unknown",
               &S::heading_rms_after_deg)
        .object("change", "Against its reference swing; null without one", pipeline::calibration_change_table(),
                &S::comparison);
  });
  return *t;
}

const Object<pipeline::DeviceStatus>& device_table() {
  static const auto t = table<pipeline::DeviceStatus>(
      "Device", "A device with its last swing and whether a swing is due", [](auto& o) {
        using D = pipeline::DeviceStatus;
        o.field("device_id", "The device", [](const D& d) -> const auto& { return d.device.device_id; })
            .field("log_count", "Logs recorded on it", [](const D& d) { return d.device.log_count; })
            .field("last_uploaded_at", "Upload time of its latest log (UTC)",
                   [](const D& d) -> const auto& { return d.device.last_uploaded_at; }, kTimestamp)
            .object("last_swing", "Its last analysed swing; null when none", last_swing_table(), &D::last_swing)
            .field("due_at", "When the next swing is due (last swing + the interval); null without one", &D::due_at,
                   kTimestamp)
            .field("due", "A swing is due now", [](const D& d) { return d.due(); })
            .field("due_reasons", "Why it is due; empty when it is not", &D::due_reasons);
      });
  return *t;
}

const Object<DevicePageBody>& device_page_table() {
  static const auto t = table<DevicePageBody>("DevicePage", "A page of devices, by name", [](auto& o) {
    page_fields(o, device_table());
    o.field("swing_interval_days", "A swing is due this long after the last one", &DevicePageBody::swing_interval_days)
        .field("heading_tolerance_deg", "A swing is due when the heading RMS error after compensation exceeds this",
               &DevicePageBody::heading_tolerance_deg);
  });
  return *t;
}

const Object<HistoryWarning>& history_warning_table() {
  static const auto t = table<HistoryWarning>("HistoryWarning", "Something about the history as a whole", [](auto& o) {
    o.field("code", "Stable code, e.g. mixed_units", &HistoryWarning::code)
        .field("message", "What it means for the figures", &HistoryWarning::message);
  });
  return *t;
}

const Object<DeviceHistoryBody>& device_history_table() {
  static const auto t = table<DeviceHistoryBody>("DeviceHistory", "A device's swings, oldest first", [](auto& o) {
    o.field("device_id", "The device", &DeviceHistoryBody::device_id)
        .field("unit", "Unit of the swings' field figures; null when mixed (each swing in its own unit)",
               &DeviceHistoryBody::unit);
    page_fields(o, swing_table());
    o.object("warnings", "About the history as a whole", history_warning_table(), &DeviceHistoryBody::warnings);
  });
  return *t;
}

}  // namespace

std::string write_body(const LogListBody& body) { return dump(log_list_table().write(body)); }
std::string write_body(const JobListBody& body) { return dump(job_list_table().write(body)); }
std::string write_body(const UploadCreated& body) { return dump(upload_created_table().write(body)); }
std::string write_body(const UploadDuplicate& body) { return dump(upload_duplicate_table().write(body)); }
std::string write_body(const LogDetail& body) { return dump(log_detail_table().write(body)); }
std::string write_body(const SamplesBody& body) { return dump(samples_table().write(body)); }
std::string write_body(const Health& body) { return dump(health_table().write(body)); }
std::string write_body(const DevicePageBody& body) { return dump(device_page_table().write(body)); }
std::string write_body(const DeviceHistoryBody& body) { return dump(device_history_table().write(body)); }
std::string log_body(const storage::LogRecord& log) { return dump(log_envelope_table().write(log)); }
std::string job_body(const storage::JobRecord& job) { return dump(job_envelope_table().write(job)); }

json api_schemas() {
  json components = json::parse(pipeline::result_schemas_text());
  components.update(json::parse(pipeline::calibration_schemas_text()));
  for (const json_fields::Node* node :
       std::initializer_list<const json_fields::Node*>{&log_list_table(), &job_list_table(), &log_envelope_table(),
                                                       &job_envelope_table(), &log_detail_table(),
                                                       &upload_created_table(), &upload_duplicate_table(),
                                                       &samples_table(), &health_table(), &device_page_table(),
                                                       &device_history_table()}) {
    node->collect(components);
  }
  add_comparison_schemas(components);
  components.update(log_request_schemas());
  components.update(route_request_schemas());
  // Channel names are a closed set.
  components["Log"]["properties"]["channels"]["items"]["enum"] = channel_names();
  // The served result: the stored document with the stamp's fields, its
  // per-sample series only with include=series.
  json served = components.at("AnalysisResult");
  const json stamp = json::parse(pipeline::result_stamp_schema_text());
  served["properties"].update(stamp.at("properties"));
  for (const json& name : stamp.at("required")) {
    if (std::find(served["required"].begin(), served["required"].end(), name) == served["required"].end()) {
      served["required"].push_back(name);
    }
  }
  served["properties"]["stale"] = {{"const", false}, {"description", "false: the current analysis version"}};
  served["description"] = "The latest analysis of a log for the current analysis version";
  components["ServedAnalysis"] = std::move(served);
  components.erase("AnalysisResult");  // only served as ServedAnalysis
  // A result of an older analysis version keeps that version's fields: only
  // what every version has is described.
  components["StaleAnalysis"] = {
      {"type", "object"},
      {"description", "A result of an older analysis version (stale: reprocess to update), in that version's form"},
      {"required", json::array({"status", "analysis_version", "stale", "current_analysis_version"})},
      {"properties",
       {{"status", {{"type", "string"}, {"enum", json::array({"ok"})}}},
        {"analysis_version", {{"type", "string"}}},
        {"stale", {{"const", true}}},
        {"current_analysis_version", {{"type", "string"}}}}},
      {"additionalProperties", true}};
  components["AnalysisResponse"] = {
      {"description", "The current version's result, or an older version's marked stale"},
      {"anyOf", json::array({json{{"$ref", "#/components/schemas/ServedAnalysis"}},
                             json{{"$ref", "#/components/schemas/StaleAnalysis"}}})}};
  return components;
}

ApiError api_error(const storage::StorageError& error) {
  using Kind = storage::StorageError::Kind;
  switch (error.kind) {
    case Kind::NotFound: return {ApiErrorKind::NotFound, error.message, {}, {}};
    case Kind::Conflict: return {ApiErrorKind::Conflict, error.message, {}, {}};
    case Kind::Busy: return {ApiErrorKind::Busy, "The database is busy; retry shortly.", {}, {}};
    case Kind::Invalid: return {ApiErrorKind::MalformedRequest, error.message, {}, {}};
    case Kind::Corrupt:
    case Kind::SchemaTooNew:
    case Kind::Io: break;
  }
  return {ApiErrorKind::Internal, std::string(storage::to_string(error.kind)) + ": " + error.message, {}, {}};
}

ApiError api_error(const ingest::ParseError& error) {
  FieldError field;
  if (error.line > 0) field.line = static_cast<long long>(error.line);
  if (error.column > 0) field.column = static_cast<long long>(error.column);
  if (error.byte_offset) field.byte_offset = static_cast<long long>(*error.byte_offset);
  field.column_name = error.column_name;
  field.message = std::string(ingest::to_string(error.kind)) + ": " + error.message;
  const ApiErrorKind kind =
      error.kind == ingest::ParseError::Kind::TooLarge ? ApiErrorKind::PayloadTooLarge : ApiErrorKind::UnprocessableLog;
  return {kind, error.message, {std::move(field)}, {}};
}

Response storage_problem(const storage::StorageError& error, const Request& request) {
  return problem_response(api_error(error), request.path);
}

Response bad_request(std::string detail, const Request& request) {
  return problem_response({ApiErrorKind::MalformedRequest, std::move(detail), {}, {}}, request.path);
}

std::optional<std::int64_t> parse_id(std::string_view text) {
  std::int64_t value = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (ec != std::errc{} || end != text.data() + text.size() || value <= 0) return std::nullopt;
  return value;
}

std::expected<std::optional<std::int64_t>, std::string> int_param(const Request& request, std::string_view name,
                                                                  std::int64_t min, std::int64_t max) {
  const std::optional<std::string_view> text = request.query_param(name);
  if (!text) return std::optional<std::int64_t>{};
  std::int64_t value = 0;
  const auto [end, ec] = std::from_chars(text->data(), text->data() + text->size(), value);
  if (ec != std::errc{} || end != text->data() + text->size() || value < min || value > max) {
    return std::unexpected("query parameter " + std::string(name) + " must be an integer in [" +
                           std::to_string(min) + ", " + std::to_string(max) + "], got \"" + std::string(*text) +
                           "\"");
  }
  return std::optional<std::int64_t>(value);
}

std::string dump(const nlohmann::json& value) {
  return value.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

std::expected<storage::Page, std::string> page_param(const Request& request) {
  storage::Page page;
  auto limit = int_param(request, "limit", 1, storage::kMaxPageLimit);
  if (!limit) return std::unexpected(limit.error());
  auto offset = int_param(request, "offset", 0, std::numeric_limits<std::int64_t>::max());
  if (!offset) return std::unexpected(offset.error());
  if (*limit) page.limit = **limit;
  if (*offset) page.offset = **offset;
  return page;
}

}  // namespace swinglab::server

namespace swinglab::storage {

void to_json(nlohmann::json& out, const LogRecord& log) { out = server::log_table().write(log); }
void to_json(nlohmann::json& out, const JobRecord& job) { out = server::job_table().write(job); }

}  // namespace swinglab::storage
