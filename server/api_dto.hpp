// JSON DTOs of the REST API (server-internal: nlohmann_json is private to this
// library) and the conversions of module errors into API errors.
#pragma once

#include <cstdint>
#include <expected>
#include <optional>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "core/sample_table.hpp"
#include "ingest/parse.hpp"
#include "pipeline/json_fields.hpp"
#include "server/http_message.hpp"
#include "server/problem.hpp"
#include "server/router.hpp"
#include "storage/store.hpp"

namespace swinglab::storage {

// Written through server::log_table() and job_table().
void to_json(nlohmann::json& out, const LogRecord& log);
void to_json(nlohmann::json& out, const JobRecord& job);

}  // namespace swinglab::storage

namespace swinglab::server {

// ---- response bodies ---------------------------------------------------------
// Each is written through its field table (pipeline/json_fields.hpp), and the
// same tables describe them in the OpenAPI document's components/schemas.

const json_fields::Object<storage::LogRecord>& log_table();
const json_fields::Object<storage::JobRecord>& job_table();

// A list row's analysis outcome (GET /logs): "ok" or "refused" from the stored
// result of the current analysis version, else the latest job's state, else "none".
struct LogOutcome {
  std::string status = "none";
  std::optional<double> heading_rms_after_deg;
  std::optional<std::int64_t> warnings;
  std::optional<std::string> error;
};

struct ListedLog {
  storage::LogRecord log;
  LogOutcome analysis;
};

struct LogListBody {
  std::vector<ListedLog> items;
  std::int64_t total = 0;
  storage::Page page;
};

struct JobListBody {
  std::vector<storage::JobRecord> items;
  std::int64_t total = 0;
  storage::Page page;
};

// How an upload was read, as the 201 tells it.
struct ReadAs {
  std::string columns;
  std::optional<std::string> time_unit;
  std::optional<std::int64_t> instance;
  std::vector<std::string> extra_columns;
};

struct UploadCreated {
  storage::LogRecord log;
  std::optional<storage::JobRecord> job;
  std::vector<ingest::ParseWarning> warnings;
  ReadAs read_as;
};

struct UploadDuplicate {
  storage::LogRecord log;
  std::vector<std::string> metadata_differences;
};

struct LogDetail {
  storage::LogRecord log;
  std::optional<storage::JobRecord> latest_job;
};

struct SamplesBody {
  std::int64_t log_id = 0;
  std::string unit;
  std::size_t sample_count = 0;
  std::vector<std::size_t> index;
  SampleTable channels;  // the picked samples; absent channels empty
};

struct Health {
  int schema_version = 0;
};

// What GET .../analysis adds to a stored result document.
struct ServedStamp {
  std::string analysis_version;  // of the stored result
  std::string analysed_at;       // when it was saved
  bool stale = false;
};

std::string write_body(const LogListBody& body);
std::string write_body(const JobListBody& body);
std::string write_body(const UploadCreated& body);
std::string write_body(const UploadDuplicate& body);
std::string write_body(const LogDetail& body);
std::string write_body(const SamplesBody& body);
std::string write_body(const Health& body);
// {"log": ...} and {"job": ...}.
std::string log_body(const storage::LogRecord& log);
std::string job_body(const storage::JobRecord& job);
// Sets the ServedStamp fields on a stored result document.
void stamp_result(nlohmann::json& document, const ServedStamp& stamp);

// Every schema of the API's JSON bodies, keyed by name, for components/schemas:
// the tables above, the pipeline's documents and the comparison's.
nlohmann::json api_schemas();

// The comparison's schemas (api_comparisons.cpp), written from its tables.
void add_comparison_schemas(nlohmann::json& components);

// Request schemas, each next to the code that reads the body: LogPatch and
// AnalysisRequest (api_logs.cpp), UploadForm, ReprocessFilter and
// ReprocessRequest (api_routes.cpp, from the route table's field lists).
nlohmann::json log_request_schemas();
nlohmann::json route_request_schemas();

// The JSON Schema of a query parameter's value (api_system.cpp).
nlohmann::json param_schema(const QueryParam& param);

// NotFound → 404, Conflict → 409, Busy → 503, Invalid → 400, the rest → 500.
ApiError api_error(const storage::StorageError& error);

// Any parse refusal is a 422 with the position, except TooLarge (413).
ApiError api_error(const ingest::ParseError& error);

// The problem response for a storage error about the request's path.
Response storage_problem(const storage::StorageError& error, const Request& request);

// A 400 problem about the request's path.
Response bad_request(std::string detail, const Request& request);

// A positive integer path parameter, or nullopt (caller answers 404: an id
// that cannot exist names no resource).
std::optional<std::int64_t> parse_id(std::string_view text);

// Parses an optional non-negative integer query parameter; nullopt value when
// absent, an error message when present but not a number in [min, max].
std::expected<std::optional<std::int64_t>, std::string> int_param(const Request& request, std::string_view name,
                                                                  std::int64_t min, std::int64_t max);

// At most this many points per series in a chart request (max_points): the
// web UI asks for 2000; this bound keeps one response within a few MB.
inline constexpr std::int64_t kMaxChartPoints = 100000;

// The page asked for by the limit (1..kMaxPageLimit) and offset query
// parameters, defaults for absent ones; an error message for a bad value.
std::expected<storage::Page, std::string> page_param(const Request& request);

// Serialises with replacement of invalid UTF-8 so user text never throws.
std::string dump(const nlohmann::json& value);

}  // namespace swinglab::server
