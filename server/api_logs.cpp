// /api/v1/logs: upload, search, metadata, raw bytes, samples and analysis.
#include <algorithm>
#include <array>
#include <charconv>
#include <iostream>
#include <limits>
#include <sstream>

#include <nlohmann/json.hpp>

#include "analysis/swing_analysis.hpp"
#include "ingest/parse.hpp"
#include "pipeline/device_history.hpp"
#include "pipeline/result_document.hpp"
#include "pipeline/log_filter.hpp"
#include "server/api_dto.hpp"
#include "server/api_handlers.hpp"
#include "server/content_disposition.hpp"
#include "server/http_cache.hpp"
#include "server/multipart.hpp"

namespace swinglab::server {
namespace {

using nlohmann::json;

std::vector<std::string> split_tags(const std::vector<std::string>& values) {
  std::vector<std::string> tags;
  for (const std::string& value : values) {
    std::stringstream stream(value);
    std::string tag;
    while (std::getline(stream, tag, ',')) {
      const std::size_t first = tag.find_first_not_of(" \t");
      if (first == std::string::npos) continue;
      const std::size_t last = tag.find_last_not_of(" \t");
      tags.push_back(tag.substr(first, last - first + 1));
    }
  }
  return tags;
}

// The parts of an upload request; bytes point into the request's body.
struct Upload {
  std::string_view bytes;
  std::string file_name;
  std::string content_type;
  std::vector<std::pair<std::string, std::string>> fields;

  std::string field(std::string_view name) const {
    for (const auto& [key, value] : fields) {
      if (key == name) return value;
    }
    return {};
  }
  std::vector<std::string> all(std::string_view name) const {
    std::vector<std::string> out;
    for (const auto& [key, value] : fields) {
      if (key == name) out.push_back(value);
    }
    return out;
  }
};

// Why a multipart form field is refused, as dispatch refuses a raw upload's
// query parameter: a name upload_fields() does not hold, or a value outside its
// type; nullopt when it is fine.
std::optional<std::string> form_field_error(std::string_view name, std::string_view value) {
  const std::vector<QueryParam>& fields = upload_fields();
  const auto field = std::find_if(fields.begin(), fields.end(), [&](const QueryParam& f) { return f.name == name; });
  if (field != fields.end()) return query_param_error(*field, value);
  std::string known = "file";
  for (const QueryParam& f : fields) known += ", " + f.name;
  return "Unknown form field \"" + std::string(name) + "\"; an upload takes: " + known + ".";
}

std::expected<Upload, Response> read_upload(const Request& request) {
  Upload upload;
  const std::string content_type(request.header("content-type").value_or(""));
  if (std::optional<std::string> boundary = multipart_boundary(content_type)) {
    std::expected<std::vector<MultipartPart>, std::string> parts = parse_multipart(request.body.view(), *boundary);
    if (!parts) return std::unexpected(bad_request("Malformed multipart body: " + parts.error(), request));
    bool have_file = false;
    for (MultipartPart& part : *parts) {
      if (part.name == "file") {
        upload.bytes = part.body;
        upload.file_name = part.file_name;
        upload.content_type = part.content_type;
        have_file = true;
      } else if (std::optional<std::string> wrong = form_field_error(part.name, part.body)) {
        return std::unexpected(bad_request(std::move(*wrong), request));
      } else {
        upload.fields.emplace_back(part.name, std::string(part.body));
      }
    }
    if (!have_file) return std::unexpected(bad_request("The multipart body has no \"file\" part.", request));
  } else {
    upload.bytes = request.body.view();
    upload.content_type = content_type;
    upload.fields = request.query;
  }
  if (const std::string name = upload.field("file_name"); !name.empty()) upload.file_name = name;
  if (upload.bytes.empty()) return std::unexpected(bad_request("The uploaded file is empty.", request));
  return upload;
}

// A content type chooses the parser when no format field is given; anything
// else (text/plain, octet-stream) is left to detection.
ingest::LogFormat format_for_content_type(std::string_view content_type) {
  const std::string type = to_lower(content_type.substr(0, content_type.find(';')));
  if (type == "application/json") return ingest::LogFormat::Json;
  if (type == "text/csv" || type == "text/tab-separated-values") return ingest::LogFormat::Delimited;
  if (type == "application/x-nmea" || type == "text/x-nmea") return ingest::LogFormat::Nmea;
  return ingest::LogFormat::Auto;
}

// The upload's reading options: columns (mapping text or JSON object),
// time_unit, unit and instance, as form fields or query parameters.
std::expected<void, ingest::ParseError> read_options(const Upload& upload, ingest::ParseOptions& options) {
  auto refused = [](std::string message) {
    return std::unexpected(ingest::ParseError{ingest::ParseError::Kind::BadMapping, std::move(message), 0, 0, {}, {}});
  };
  if (const std::string columns = upload.field("columns"); !columns.empty()) {
    std::expected<ingest::ColumnMapping, ingest::ParseError> mapping = ingest::parse_column_mapping(columns);
    if (!mapping) return std::unexpected(std::move(mapping.error()));
    options.column_mapping = std::move(*mapping);
  }
  if (const std::string clock = upload.field("time_unit"); !clock.empty()) {
    std::optional<ingest::TimeUnit> unit = ingest::time_unit_from_string(clock);
    if (!unit) {
      return std::unexpected(ingest::ParseError{ingest::ParseError::Kind::BadUnit,
                                                "time_unit \"" + clock + "\" is not s, ms, us or ns", 0, 0, {}, {}});
    }
    options.time_unit = *unit;
  }
  options.unit = upload.field("unit");
  if (const std::string instance = upload.field("instance"); !instance.empty()) {
    std::size_t value = 0;
    const auto [end, ec] = std::from_chars(instance.data(), instance.data() + instance.size(), value);
    if (ec != std::errc{} || end != instance.data() + instance.size() || value > 255) {
      return refused("instance \"" + instance + "\" is not a magnetometer instance (0 to 255)");
    }
    options.instance = value;
  }
  return {};
}

// The analysis parameters of an upload: its "parameters" field, a JSON object
// in the form of the reprocess body's "parameters" (pipeline/parameters.hpp),
// or the defaults. Bounded before it is parsed: every valid object is short.
constexpr std::size_t kMaxParametersBytes = 4096;

std::expected<pipeline::AnalysisParameters, std::string> upload_parameters(const Upload& upload) {
  const std::string text = upload.field("parameters");
  if (text.empty()) return pipeline::AnalysisParameters{};
  if (text.size() > kMaxParametersBytes) {
    return std::unexpected("parameters: " + std::to_string(text.size()) + " bytes, more than the " +
                           std::to_string(kMaxParametersBytes) + " any set of analysis parameters needs");
  }
  std::expected<pipeline::AnalysisParameters, pipeline::ParametersError> parsed =
      pipeline::parse_analysis_parameters(text);
  if (!parsed) return std::unexpected("parameters: " + parsed.error().message);
  return *parsed;
}

// The outcome of a log's analysis for the list (LogOutcome).
std::expected<LogOutcome, storage::StorageError> log_outcome(std::int64_t id, Services& services) {
  LogOutcome out;
  storage::Result<std::optional<storage::AnalysisRecord>> result =
      services.store.latest_analysis(id, std::string(analysis::kAnalysisVersion));
  if (!result) return std::unexpected(result.error());
  if (*result) {
    const json doc = json::parse((*result)->result, nullptr, false);
    if (!doc.is_discarded() && doc.is_object()) {
      out.status = doc.value("status", "ok");
      if (doc.contains("error") && doc.at("error").is_object()) out.error = doc.at("error").value("message", "");
      const json::json_pointer rms("/deviation/after/stats/absolute_rms_deg");
      if (doc.contains(rms) && doc.at(rms).is_number()) out.heading_rms_after_deg = doc.at(rms).get<double>();
      if (doc.contains("warnings") && doc.at("warnings").is_array()) {
        out.warnings = static_cast<std::int64_t>(doc.at("warnings").size());
      }
      return out;
    }
  }
  storage::Result<std::optional<storage::JobRecord>> job = services.store.latest_job_for_log(id);
  if (!job) return std::unexpected(job.error());
  if (*job) {
    out.status = std::string(storage::to_string((*job)->state));
    if ((*job)->error) out.error = *(*job)->error;
  }
  return out;
}

}  // namespace

const std::vector<QueryParam>& upload_fields() {
  const auto text = [](std::string name, std::string description) {
    return QueryParam{std::move(name), ParamType::String, std::move(description)};
  };
  static const std::vector<QueryParam> fields = {
      text("file_name", "Name to store the log under (default: the multipart file name)"),
      text("format", "auto (default), csv, json, nmea, ulog or dataflash"),
      text("columns", "Column mapping, e.g. t:time_ms,mx:field_a,my:field_b (docs/log-formats.md)"),
      text("time_unit", "Clock of the time column: s, ms, us or ns (default: from the name or spacing)"),
      text("unit", "Field unit: T, mT, uT, nT, G, mG, counts or counts*SCALE UNIT"),
      QueryParam{"instance", ParamType::Integer,
                 "Magnetometer instance in a ULog or DataFlash log (default: the first)", 0, 255},
      text("device_id", "Device the log was recorded on"),
      text("platform", "Vehicle or platform"),
      text("case_label", "Disturbance case (original, hard1, soft1, ...)"),
      text("session_id", "Session the log belongs to"),
      text("tags", "Comma-separated tags; repeatable"),
      text("notes", "Free text"),
      text("parameters",
           "Analysis parameters, a JSON object as the reprocess body's \"parameters\" "
           "(reference_mode, reference_column, axes, rate_mode, baseline_zero_deg, attitude); kept for reprocessing")};
  return fields;
}

Response handle_upload_log(const Request& request, Services& services) {
  std::expected<Upload, Response> upload = read_upload(request);
  if (!upload) return std::move(upload.error());
  ingest::ParseOptions options;
  // The body limit (--body-limit) bounds an upload; the parser adds none of its own.
  options.max_bytes = storage::kMaxStoredBytes;
  options.format = format_for_content_type(upload->content_type);
  if (const std::string format = upload->field("format"); !format.empty()) {
    std::optional<ingest::LogFormat> chosen = ingest::from_string(format);
    if (!chosen) {
      return bad_request("Unknown format \"" + format + "\" (auto, csv, json, nmea, ulog, dataflash).", request);
    }
    options.format = *chosen;
  }
  // How to read the file (docs/log-formats.md): a refusal is a 422 that says where.
  if (std::expected<void, ingest::ParseError> read_as = read_options(*upload, options); !read_as) {
    return problem_response(api_error(read_as.error()), request.path);
  }
  std::expected<pipeline::AnalysisParameters, std::string> parameters = upload_parameters(*upload);
  if (!parameters) return bad_request(parameters.error(), request);
  std::expected<ingest::ParsedLog, ingest::ParseError> parsed = ingest::parse_log(upload->bytes, options);
  if (!parsed) return problem_response(api_error(parsed.error()), request.path);

  storage::NewLog log;
  log.metadata.file_name = upload->file_name;
  log.metadata.source_format = std::string(ingest::to_string(parsed->format));
  log.metadata.unit = parsed->unit;
  log.metadata.device_id = upload->field("device_id");
  log.metadata.platform = upload->field("platform");
  log.metadata.case_label = upload->field("case_label");
  log.metadata.session_id = upload->field("session_id");
  log.metadata.notes = upload->field("notes");
  log.metadata.column_mapping = ingest::format_column_mapping(options.column_mapping);
  if (options.time_unit) log.metadata.time_unit = std::string(ingest::to_string(*options.time_unit));
  if (options.instance) log.metadata.instance = static_cast<std::int64_t>(*options.instance);
  log.metadata.tags = split_tags(upload->all("tags"));
  log.samples = std::move(parsed->samples);
  log.bytes = storage::LogBytes::borrowed(upload->bytes);  // the request outlives the insert
  log.enqueue_analysis = true;
  log.analysis_payload = pipeline::analysis_parameters_text(*parameters);
  storage::Result<storage::InsertOutcome> inserted = services.store.insert_log(log);
  if (!inserted) return storage_problem(inserted.error(), request);
  if (inserted->duplicate) {
    return json_response(200, write_body(UploadDuplicate{inserted->log, inserted->metadata_differences}));
  }
  if (services.wake_workers) services.wake_workers();
  UploadCreated created{inserted->log, inserted->job, parsed->warnings, {}};
  created.read_as.columns = log.metadata.column_mapping;
  if (parsed->time_unit) created.read_as.time_unit = std::string(ingest::to_string(*parsed->time_unit));
  if (parsed->instance) created.read_as.instance = static_cast<std::int64_t>(*parsed->instance);
  for (const ingest::NamedColumn& column : parsed->extra_columns) created.read_as.extra_columns.push_back(column.name);
  Response response = json_response(201, write_body(created));
  response.headers.emplace_back("Location", "/api/v1/logs/" + std::to_string(inserted->log.id));
  return response;
}

Response handle_list_logs(const Request& request, Services& services) {
  storage::LogFilter filter;
  for (const pipeline::LogFilterField& field : pipeline::log_filter_fields()) {
    const std::optional<std::string_view> value = request.query_param(field.name);
    if (!value) continue;
    if (std::expected<void, std::string> set = pipeline::set_log_filter_field(filter, field, *value); !set) {
      return bad_request(set.error(), request);
    }
  }
  storage::Sort sort;
  if (std::optional<std::string_view> field = request.query_param("sort")) {
    std::optional<storage::SortField> parsed = storage::sort_field_from_string(*field);
    if (!parsed) {
      return bad_request("Unknown sort field \"" + std::string(*field) +
                             "\" (uploaded_at, id, file_name, device_id, case_label, sample_count).",
                         request);
    }
    sort.field = *parsed;
  }
  if (std::optional<std::string_view> order = request.query_param("order")) {
    if (*order != "asc" && *order != "desc") return bad_request("order must be asc or desc.", request);
    sort.descending = *order == "desc";
  }
  std::expected<storage::Page, std::string> requested_page = page_param(request);
  if (!requested_page) return bad_request(requested_page.error(), request);
  const storage::Page page = *requested_page;
  storage::Result<storage::LogPage> found = services.store.find_logs(filter, sort, page);
  if (!found) return storage_problem(found.error(), request);
  LogListBody body{{}, found->total, page};
  for (storage::LogRecord& row : found->rows) {
    std::expected<LogOutcome, storage::StorageError> outcome = log_outcome(row.id, services);
    if (!outcome) return storage_problem(outcome.error(), request);
    body.items.push_back({std::move(row), std::move(*outcome)});
  }
  return json_response(200, write_body(body));
}

Response handle_get_log(const Request& request, Services& services) {
  const std::optional<std::int64_t> id = parse_id(request.path_param("id"));
  if (!id) return problem_response({ApiErrorKind::NotFound, "No log with this id.", {}, {}}, request.path);
  storage::Result<storage::LogRecord> log = services.store.get_log(*id);
  if (!log) return storage_problem(log.error(), request);
  storage::Result<std::optional<storage::JobRecord>> job = services.store.latest_job_for_log(*id);
  if (!job) return storage_problem(job.error(), request);
  return json_response(200, write_body(LogDetail{std::move(*log), std::move(*job)}));
}

namespace {

// The text fields PATCH /logs/{id} takes (besides tags); the handler and its
// request schema both read this list.
struct PatchField {
  std::string_view name;
  std::optional<std::string> storage::LogPatch::*member;
  std::string_view description;
};

constexpr std::array<PatchField, 7> kPatchTextFields = {{
    {"file_name", &storage::LogPatch::file_name, "Name to store the log under"},
    {"unit", &storage::LogPatch::unit, "Field unit: T, mT, uT, nT, G, mG, counts or counts*SCALE UNIT (422 otherwise)"},
    {"device_id", &storage::LogPatch::device_id, "Device the log was recorded on"},
    {"platform", &storage::LogPatch::platform, "Vehicle or platform"},
    {"case_label", &storage::LogPatch::case_label, "Disturbance case (original, hard1, soft1, ...)"},
    {"session_id", &storage::LogPatch::session_id, "Session the log belongs to"},
    {"notes", &storage::LogPatch::notes, "Free text"},
}};

}  // namespace

json log_request_schemas() {
  json patch = {{"type", "object"},
                {"description", "The metadata fields to change; others are kept. An unknown field is 400"},
                {"properties",
                 {{"tags", {{"type", "array"}, {"items", {{"type", "string"}}}, {"description", "Replaces the tags"}}}}},
                {"additionalProperties", false},
                {"examples", json::array({json{{"case_label", "hard1"}, {"tags", json::array({"yard"})}}})}};
  for (const PatchField& field : kPatchTextFields) {
    patch["properties"][std::string(field.name)] = {{"type", "string"}, {"description", field.description}};
  }
  // POST /logs/{id}/analysis (reprocess_parameters below).
  json analysis = {{"type", "object"},
                   {"description", "Parameters of the new analysis; without a body, those of the log's latest result"},
                   {"properties", {{"parameters", {{"$ref", "#/components/schemas/AnalysisParametersRequest"}}}}},
                   {"additionalProperties", false}};
  // The upload form: the file and upload_fields() (the raw upload's query parameters).
  json form = {{"type", "object"},
               {"description", "multipart/form-data: a part named file and the metadata fields"},
               {"required", json::array({"file"})},
               {"properties", {{"file", {{"type", "string"}, {"format", "binary"}, {"description", "The log file"}}}}},
               {"additionalProperties", false}};
  for (const QueryParam& field : upload_fields()) {
    json schema = param_schema(field);
    schema["description"] = field.description;
    form["properties"][field.name] = std::move(schema);
  }
  return {{"LogPatch", std::move(patch)}, {"AnalysisRequest", std::move(analysis)}, {"UploadForm", std::move(form)}};
}

namespace {

// The edit stands even when the refresh fails (a busy store): the warnings
// follow at the device's next analysis, so the failure is logged, not answered.
void refresh_histories(Services& services, const storage::LogRecord& before,
                       const std::optional<storage::LogRecord>& after, const Request& request) {
  std::expected<void, pipeline::PipelineError> refreshed = pipeline::refresh_after_log_change(services.store, before, after);
  if (!refreshed) {
    std::cerr << "warning: " << percent_encode_path(request.path) << ": the device history's change warnings were not refreshed: "
              << refreshed.error().message << '\n';
  }
}

}  // namespace

Response handle_patch_log(const Request& request, Services& services) {
  const std::optional<std::int64_t> id = parse_id(request.path_param("id"));
  if (!id) return problem_response({ApiErrorKind::NotFound, "No log with this id.", {}, {}}, request.path);
  const json body = json::parse(request.body.view(), nullptr, false);
  if (body.is_discarded() || !body.is_object()) return bad_request("The body must be a JSON object.", request);
  storage::LogPatch patch;
  for (const auto& [key, value] : body.items()) {
    const auto field = std::find_if(kPatchTextFields.begin(), kPatchTextFields.end(),
                                    [&](const PatchField& entry) { return entry.name == key; });
    if (field != kPatchTextFields.end()) {
      if (!value.is_string()) return bad_request("Field \"" + key + "\" must be a string.", request);
      patch.*(field->member) = value.get<std::string>();
      if (key == "unit" && !patch.unit->empty()) {
        std::expected<std::string, std::string> unit = ingest::normalize_unit(*patch.unit);
        if (!unit) {
          return problem_response(
              api_error(ingest::ParseError{ingest::ParseError::Kind::BadUnit, "Field \"unit\": " + unit.error(), 0, 0, "unit", {}}),
              request.path);
        }
        *patch.unit = *unit;
      }
    } else if (key == "tags") {
      if (!value.is_array()) return bad_request("Field \"tags\" must be an array of strings.", request);
      std::vector<std::string> tags;
      for (const json& tag : value) {
        if (!tag.is_string()) return bad_request("Field \"tags\" must be an array of strings.", request);
        tags.push_back(tag.get<std::string>());
      }
      patch.tags = std::move(tags);
    } else {
      return bad_request("Unknown or read-only field \"" + key + "\".", request);
    }
  }
  storage::Result<storage::LogRecord> before = services.store.get_log(*id);
  if (!before) return storage_problem(before.error(), request);
  storage::Result<storage::LogRecord> updated = services.store.update_log_metadata(*id, patch);
  if (!updated) return storage_problem(updated.error(), request);
  refresh_histories(services, *before, *updated, request);
  return json_response(200, log_body(*updated));
}

Response handle_delete_log(const Request& request, Services& services) {
  const std::optional<std::int64_t> id = parse_id(request.path_param("id"));
  if (!id) return problem_response({ApiErrorKind::NotFound, "No log with this id.", {}, {}}, request.path);
  storage::Result<storage::LogRecord> before = services.store.get_log(*id);
  if (!before) return storage_problem(before.error(), request);
  storage::Result<void> deleted = services.store.delete_log(*id);
  if (!deleted) return storage_problem(deleted.error(), request);
  refresh_histories(services, *before, std::nullopt, request);
  Response response;
  response.status = 204;
  response.content_type.clear();  // no content, so no content type
  return response;
}

Response handle_log_raw(const Request& request, Services& services) {
  const std::optional<std::int64_t> id = parse_id(request.path_param("id"));
  if (!id) return problem_response({ApiErrorKind::NotFound, "No log with this id.", {}, {}}, request.path);
  storage::Result<storage::LogRecord> log = services.store.get_log(*id);
  if (!log) return storage_problem(log.error(), request);
  storage::Result<std::string> bytes = services.store.load_original(*id);
  if (!bytes) return storage_problem(bytes.error(), request);
  const std::string name =
      log->metadata.file_name.empty() ? "log-" + std::to_string(*id) : log->metadata.file_name;
  Response response;
  response.content_type = "application/octet-stream";
  response.headers.emplace_back("Content-Disposition", attachment_disposition(name));
  response.body = std::move(*bytes);
  return response;
}

Response handle_log_samples(const Request& request, Services& services) {
  const std::optional<std::int64_t> id = parse_id(request.path_param("id"));
  if (!id) return problem_response({ApiErrorKind::NotFound, "No log with this id.", {}, {}}, request.path);
  const std::string format(request.query_param("format").value_or("json"));
  if (format != "json" && format != "csv") return bad_request("format must be json or csv.", request);
  // One chart point per screen pixel is the most a chart can use.
  auto max_points = int_param(request, "max_points", 2, kMaxChartPoints);
  if (!max_points) return bad_request(max_points.error(), request);
  storage::Result<storage::LogRecord> log = services.store.get_log(*id);
  if (!log) return storage_problem(log.error(), request);
  storage::Result<SampleTable> samples = services.store.load_samples(*id);
  if (!samples) return storage_problem(samples.error(), request);
  const std::size_t count = samples->size();
  const std::vector<std::size_t> keep =
      pipeline::decimation_indices(count, *max_points ? static_cast<std::size_t>(**max_points) : count);
  SampleTable picked;
  for (std::size_t c = 0; c < kChannelCount; ++c) {
    const std::vector<double>& column = samples->channels[c];
    if (column.empty()) continue;
    for (std::size_t index : keep) picked.channels[c].push_back(column[index]);
  }
  if (format == "csv") {
    Response response;
    response.content_type = "text/csv; charset=utf-8";
    response.body = ingest::write_csv(picked, log->metadata.unit);
    return response;
  }
  return json_response(200, write_body(SamplesBody{*id, log->metadata.unit, count, keep, std::move(picked)}));
}

namespace {

// The body of a stored result as the API serves it, or the problem it stands
// for (a refusal, an unreadable document): the document with "stale" (false
// for the current analysis version), the version the server runs now beside
// the version that produced it, and the per-sample series only when asked for.
std::expected<std::string, Response> served_document(const storage::AnalysisRecord& record, const Request& request,
                                                     bool series) {
  std::expected<pipeline::ResultStatus, std::string> status = pipeline::read_result_status(record.result);
  if (!status) {
    return std::unexpected(problem_response(
        {ApiErrorKind::Internal, "stored result unreadable: " + status.error(), {}, {}}, request.path));
  }
  const bool stale = record.analysis_version != analysis::kAnalysisVersion;
  if (status->refused) {
    std::string detail = status->error_kind + ": " + status->error_message;
    if (stale) detail += " (analysis version " + record.analysis_version + ", stale: reprocess to update)";
    return std::unexpected(
        problem_response({ApiErrorKind::AnalysisRefused, std::move(detail), {}, {}}, request.path));
  }
  std::expected<std::string, std::string> served =
      pipeline::stamped_result_text(record.result, {record.analysis_version, record.created_at, stale}, series);
  if (!served) {
    return std::unexpected(problem_response(
        {ApiErrorKind::Internal, "stored result unreadable: " + served.error(), {}, {}}, request.path));
  }
  return std::move(*served);
}

bool wants_series(const Request& request) { return request.query_param("include") == "series"; }

// The tag of a stored result as served: its row (a save that replaces it
// counts a revision and stamps a new time), the version the server runs and
// the choice of series. Read from the row alone, without its result text.
std::string result_tag(const storage::AnalysisRecord& row, bool series) {
  return content_digest(std::to_string(row.log_id) + '|' + std::to_string(row.id) + '|' +
                        std::to_string(row.revision) + '|' + row.created_at + '|' + row.parameters_key + '|' +
                        row.analysis_version + '|' + std::string(analysis::kAnalysisVersion) +
                        (series ? "|series" : "|"));
}

std::string result_cache_key(const std::string& tag) { return "analysis " + tag; }

Response tagged_result(std::shared_ptr<const std::string> body, const std::string& tag) {
  Response response;
  response.shared_body = std::move(body);
  response.headers.emplace_back("ETag", entity_tag(tag));
  // Stored results change only by reprocessing: revalidate with the tag (304).
  response.headers.emplace_back("Cache-Control", "no-cache");
  return response;
}

// The cached body of the result `stamp` names (a row read without its
// result), or nullopt when it has not been served since it was saved.
std::optional<Response> cached_result_response(const storage::AnalysisRecord& stamp, const Request& request,
                                               Services& services) {
  if (services.response_cache == nullptr) return std::nullopt;
  const std::string tag = result_tag(stamp, wants_series(request));
  std::shared_ptr<const std::string> body = services.response_cache->find(result_cache_key(tag));
  if (!body) return std::nullopt;
  return tagged_result(std::move(body), tag);
}

// A stored result, tagged, so that a repeated GET is a 304 or a cached body
// with no JSON work; only served (200) bodies are cached.
Response stored_result_response(const storage::AnalysisRecord& record, const Request& request, Services& services) {
  const bool series = wants_series(request);
  const std::string tag = result_tag(record, series);
  ResponseCache* cache = services.response_cache;
  std::shared_ptr<const std::string> body = cache != nullptr ? cache->find(result_cache_key(tag)) : nullptr;
  if (!body) {
    std::expected<std::string, Response> served = served_document(record, request, series);
    if (!served) return std::move(served.error());
    if (cache == nullptr) {
      Response response = tagged_result(nullptr, tag);
      response.body = std::move(*served);
      return response;
    }
    body = cache->insert(result_cache_key(tag), std::move(*served));
  }
  return tagged_result(std::move(body), tag);
}

// The cached bytes of the log's latest result, found by its stamp; nullopt
// when they are not cached or the stamp cannot be read (the caller then reads
// the whole row, and explains a failure).
std::optional<Response> cached_latest_result(const Request& request, Services& services,
                                             storage::Store::Acquire acquire) {
  const std::optional<std::int64_t> id = parse_id(request.path_param("id"));
  if (!id || services.response_cache == nullptr) return std::nullopt;
  storage::Result<std::optional<storage::AnalysisRecord>> stamp =
      services.store.latest_analysis_stamp(*id, std::string(analysis::kAnalysisVersion), acquire);
  if (!stamp || !*stamp) return std::nullopt;
  return cached_result_response(**stamp, request, services);
}

}  // namespace

std::optional<Response> quick_log_analysis(const Request& request, Services& services) {
  // Never waits for a connection: with none idle the handler pool answers.
  return cached_latest_result(request, services, storage::Store::Acquire::IdleOnly);
}

// A read never queues work: the current version's result, else the job that
// is computing it (202), else an older version's result marked stale, else 404.
// Reprocessing is explicit (POST .../analysis or POST /reprocess).
Response handle_log_analysis(const Request& request, Services& services) {
  const std::optional<std::int64_t> id = parse_id(request.path_param("id"));
  if (!id) return problem_response({ApiErrorKind::NotFound, "No log with this id.", {}, {}}, request.path);
  const std::string version(analysis::kAnalysisVersion);
  // With quick reads on, the I/O thread has looked for the cached bytes already.
  if (!services.quick_reads) {
    if (auto cached = cached_latest_result(request, services, storage::Store::Acquire::Wait)) return *cached;
  }
  storage::Result<std::optional<storage::AnalysisRecord>> result = services.store.latest_analysis(*id, version);
  if (!result) return storage_problem(result.error(), request);
  if (*result) return stored_result_response(**result, request, services);
  storage::Result<std::optional<storage::JobRecord>> job = services.store.latest_job_for_log(*id);
  if (!job) return storage_problem(job.error(), request);
  if (*job && ((*job)->state == storage::JobState::Queued || (*job)->state == storage::JobState::Running)) {
    return json_response(202, job_body(**job));
  }
  if (*job && (*job)->state == storage::JobState::Failed && (*job)->kind == storage::JobKind::Analyze) {
    return problem_response({ApiErrorKind::AnalysisRefused,
                             "The analysis job failed: " + (*job)->error.value_or("no reason recorded"), {}, {}},
                            request.path);
  }
  storage::Result<std::optional<storage::AnalysisRecord>> older = services.store.latest_analysis_any_version(*id);
  if (!older) return storage_problem(older.error(), request);
  if (*older) return stored_result_response(**older, request, services);
  return problem_response({ApiErrorKind::NotFound,
                           "Log " + std::to_string(*id) + " has no analysis yet: POST /api/v1/logs/" +
                               std::to_string(*id) + "/analysis queues one.",
                           {}, {}},
                          request.path);
}

// The parameters a reprocess of one log runs with: the body's "parameters"
// when it has a body, else those of the log's latest result (chosen at upload
// or at an earlier reprocess, kept as its parameters key), else the defaults.
std::expected<pipeline::AnalysisParameters, Response> reprocess_parameters(const Request& request, std::int64_t id,
                                                                          Services& services) {
  if (!request.body.empty()) {
    const json body = json::parse(request.body.view(), nullptr, false);
    if (!body.is_object()) return std::unexpected(bad_request("The body is not a JSON object.", request));
    for (const auto& [key, value] : body.items()) {
      if (key != "parameters") {
        return std::unexpected(bad_request("Unknown field \"" + key + "\" (the body takes \"parameters\").", request));
      }
    }
    std::expected<pipeline::AnalysisParameters, pipeline::ParametersError> parsed =
        pipeline::parse_analysis_parameters(body.contains("parameters") ? body.at("parameters").dump() : "");
    if (!parsed) return std::unexpected(bad_request("parameters: " + parsed.error().message, request));
    return *parsed;
  }
  storage::Result<std::optional<storage::AnalysisRecord>> latest = services.store.latest_analysis_any_version(id);
  if (!latest) return std::unexpected(storage_problem(latest.error(), request));
  if (!*latest) return pipeline::AnalysisParameters{};
  std::expected<pipeline::AnalysisParameters, pipeline::ParametersError> kept =
      pipeline::parse_analysis_parameters((*latest)->parameters_key);
  // A key written by an older version that this one no longer reads: defaults.
  return kept ? *kept : pipeline::AnalysisParameters{};
}

// Explicit reprocessing of one log: queues an analyze job (202 with the job)
// with the parameters above, or answers 202 with the job already queued or
// running for it, so repeating the request does not pile up work.
Response handle_reprocess_log(const Request& request, Services& services) {
  const std::optional<std::int64_t> id = parse_id(request.path_param("id"));
  if (!id) return problem_response({ApiErrorKind::NotFound, "No log with this id.", {}, {}}, request.path);
  // The request is checked before any running job is looked at, so that a bad
  // body is refused the same way whatever the queue holds.
  std::expected<pipeline::AnalysisParameters, Response> parameters = reprocess_parameters(request, *id, services);
  if (!parameters) return std::move(parameters.error());
  const std::string payload = pipeline::analysis_parameters_text(*parameters);
  storage::Result<std::optional<storage::JobRecord>> job = services.store.latest_job_for_log(*id);
  if (!job) return storage_problem(job.error(), request);
  if (*job && ((*job)->state == storage::JobState::Queued || (*job)->state == storage::JobState::Running)) {
    if ((*job)->payload == payload) return json_response(202, job_body(**job));
    return problem_response({ApiErrorKind::Conflict,
                             "Job " + std::to_string((*job)->id) + " is still analysing this log with other "
                             "parameters; send the request again when it has ended (GET /api/v1/jobs/" +
                             std::to_string((*job)->id) + ").",
                             {}, {}},
                            request.path);
  }
  storage::Result<storage::JobRecord> created = services.store.create_job(storage::JobKind::Analyze, *id, payload);
  if (!created) return storage_problem(created.error(), request);
  if (services.wake_workers) services.wake_workers();
  return json_response(202, job_body(*created));
}

}  // namespace swinglab::server
