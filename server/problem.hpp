// Errors at the HTTP boundary: one error-kind enum, one mapping to status codes,
// and RFC 9457 application/problem+json responses built from it.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "pipeline/error.hpp"
#include "server/http_message.hpp"

namespace swinglab::server {

enum class ApiErrorKind {
  MalformedRequest,      // 400: bad JSON, bad parameter, bad multipart
  Unauthorized,          // 401: a token is required and none was sent
  Forbidden,             // 403: the token sent is wrong
  CrossSite,             // 403: a browser sent a state-changing request from another site
  NotFound,              // 404: unknown route or id
  MethodNotAllowed,      // 405: the path exists with other methods
  Conflict,              // 409: illegal state (e.g. deleting a log with a running job)
  PayloadTooLarge,       // 413: body above the configured limit
  UnsupportedMediaType,  // 415: a content type the upload does not understand
  UnprocessableLog,      // 422: the log file cannot be parsed
  AnalysisRefused,       // 422: the analysis refused the data (FitError)
  Busy,                  // 503: the database stayed locked past its busy timeout
  InsufficientStorage,   // 507: the server's disk took no more of a request body (spool full)
  Internal,              // 500: anything else (details logged, never sent)
  NotImplemented,        // 501: a transfer coding the server does not decode
};

// One located problem in an uploaded file (RFC 9457 extension member "errors").
struct FieldError {
  std::optional<long long> line;
  std::optional<long long> column;
  std::optional<long long> byte_offset;  // 0-based offset in the uploaded file, when known
  std::string column_name;
  std::string message;
};

struct ApiError {
  ApiErrorKind kind;
  std::string detail;               // human message sent to the client (not for Internal)
  std::vector<FieldError> errors;   // parse errors with their position
  std::vector<std::string> allow;   // methods for a 405 Allow header
};

// The HTTP status of an error kind: the single place where kinds become codes.
int status_for(ApiErrorKind kind);

// The API error of a pipeline failure: the single place where the pipeline's
// kinds become HTTP kinds (Internal keeps the message for the log only).
ApiError api_error(const pipeline::PipelineError& error);

// Short, fixed title of an error kind (RFC 9457 "title").
const char* title_for(ApiErrorKind kind);

// Every kind, in the order the problem documentation lists them.
const std::vector<ApiErrorKind>& all_error_kinds();

// The fragment of the kind's type URI ("/docs/problems#busy" -> "busy").
const char* type_slug(ApiErrorKind kind);

// Where problem types are documented: each type is kProblemDocsPath#slug.
inline constexpr const char* kProblemDocsPath = "/docs/problems";

// What the kind means and what a client should do about it, for the docs page.
const char* advice_for(ApiErrorKind kind);

// The problem+json response for `error` about `instance` (the request path).
// Internal errors are written to stderr and answered with a generic detail.
Response problem_response(const ApiError& error, const std::string& instance);

// A fixed 500 problem built without the JSON library, for the last-resort
// catch blocks around dispatch: it depends on nothing that can fail but memory.
Response internal_error_response();

}  // namespace swinglab::server
