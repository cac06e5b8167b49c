// JSON DTOs of the REST API (server-internal: nlohmann_json is private to this
// library) and the conversions of module errors into API errors.
#pragma once

#include <cstdint>
#include <expected>
#include <optional>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "ingest/parse.hpp"
#include "server/http_message.hpp"
#include "server/problem.hpp"
#include "storage/store.hpp"

namespace swinglab::storage {

// Field names of these DTOs are the API's; see server/README.md.
void to_json(nlohmann::json& out, const LogMetadata& metadata);
void to_json(nlohmann::json& out, const LogRecord& log);
void to_json(nlohmann::json& out, const JobProgress& progress);
void to_json(nlohmann::json& out, const JobRecord& job);

}  // namespace swinglab::storage

namespace swinglab::server {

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
