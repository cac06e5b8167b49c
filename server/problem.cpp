// RFC 9457 problem details: status mapping and serialisation.
#include "server/problem.hpp"

#include <iostream>

#include <nlohmann/json.hpp>

namespace swinglab::server {

int status_for(ApiErrorKind kind) {
  switch (kind) {
    case ApiErrorKind::MalformedRequest: return 400;
    case ApiErrorKind::Unauthorized: return 401;
    case ApiErrorKind::Forbidden: return 403;
    case ApiErrorKind::CrossSite: return 403;
    case ApiErrorKind::NotFound: return 404;
    case ApiErrorKind::MethodNotAllowed: return 405;
    case ApiErrorKind::Conflict: return 409;
    case ApiErrorKind::PayloadTooLarge: return 413;
    case ApiErrorKind::UnsupportedMediaType: return 415;
    case ApiErrorKind::UnprocessableLog: return 422;
    case ApiErrorKind::AnalysisRefused: return 422;
    case ApiErrorKind::Busy: return 503;
    case ApiErrorKind::InsufficientStorage: return 507;
    case ApiErrorKind::Internal: return 500;
    case ApiErrorKind::NotImplemented: return 501;
  }
  return 500;
}

ApiError api_error(const pipeline::PipelineError& error) {
  ApiErrorKind kind = ApiErrorKind::Internal;
  switch (error.kind) {
    case pipeline::PipelineError::Kind::NotFound:
      kind = ApiErrorKind::NotFound;
      break;
    case pipeline::PipelineError::Kind::InvalidPayload:
    case pipeline::PipelineError::Kind::UnknownFormat:
      kind = ApiErrorKind::MalformedRequest;
      break;
    case pipeline::PipelineError::Kind::NotThreeAxis:
    case pipeline::PipelineError::Kind::Refused:
    case pipeline::PipelineError::Kind::Unit:
      kind = ApiErrorKind::AnalysisRefused;
      break;
    case pipeline::PipelineError::Kind::Busy:
      kind = ApiErrorKind::Busy;
      break;
    case pipeline::PipelineError::Kind::Storage:
      kind = ApiErrorKind::Internal;
      break;
  }
  return ApiError{kind, error.message, {}, {}};
}

const char* title_for(ApiErrorKind kind) {
  switch (kind) {
    case ApiErrorKind::MalformedRequest: return "Malformed request";
    case ApiErrorKind::Unauthorized: return "Authentication required";
    case ApiErrorKind::Forbidden: return "Invalid token";
    case ApiErrorKind::CrossSite: return "Cross-site request refused";
    case ApiErrorKind::NotFound: return "Not found";
    case ApiErrorKind::MethodNotAllowed: return "Method not allowed";
    case ApiErrorKind::Conflict: return "Conflict";
    case ApiErrorKind::PayloadTooLarge: return "Payload too large";
    case ApiErrorKind::UnsupportedMediaType: return "Unsupported media type";
    case ApiErrorKind::UnprocessableLog: return "Unprocessable log";
    case ApiErrorKind::AnalysisRefused: return "Analysis refused";
    case ApiErrorKind::Busy: return "Database busy";
    case ApiErrorKind::InsufficientStorage: return "Insufficient storage";
    case ApiErrorKind::Internal: return "Internal server error";
    case ApiErrorKind::NotImplemented: return "Not implemented";
  }
  return "Internal server error";
}

// Stable URI per kind so clients can branch on "type" rather than on wording.
const char* type_slug(ApiErrorKind kind) {
  switch (kind) {
    case ApiErrorKind::MalformedRequest: return "malformed-request";
    case ApiErrorKind::Unauthorized: return "unauthorized";
    case ApiErrorKind::Forbidden: return "forbidden";
    case ApiErrorKind::CrossSite: return "cross-site";
    case ApiErrorKind::NotFound: return "not-found";
    case ApiErrorKind::MethodNotAllowed: return "method-not-allowed";
    case ApiErrorKind::Conflict: return "conflict";
    case ApiErrorKind::PayloadTooLarge: return "payload-too-large";
    case ApiErrorKind::UnsupportedMediaType: return "unsupported-media-type";
    case ApiErrorKind::UnprocessableLog: return "unprocessable-log";
    case ApiErrorKind::AnalysisRefused: return "analysis-refused";
    case ApiErrorKind::Busy: return "busy";
    case ApiErrorKind::InsufficientStorage: return "insufficient-storage";
    case ApiErrorKind::Internal: return "internal";
    case ApiErrorKind::NotImplemented: return "not-implemented";
  }
  return "internal";
}

const std::vector<ApiErrorKind>& all_error_kinds() {
  static const std::vector<ApiErrorKind> kinds = {
      ApiErrorKind::MalformedRequest, ApiErrorKind::Unauthorized,     ApiErrorKind::Forbidden,
      ApiErrorKind::CrossSite,        ApiErrorKind::NotFound,         ApiErrorKind::MethodNotAllowed,
      ApiErrorKind::Conflict,         ApiErrorKind::PayloadTooLarge,  ApiErrorKind::UnsupportedMediaType,
      ApiErrorKind::UnprocessableLog, ApiErrorKind::AnalysisRefused,  ApiErrorKind::Busy,
      ApiErrorKind::InsufficientStorage, ApiErrorKind::Internal, ApiErrorKind::NotImplemented};
  return kinds;
}

const char* advice_for(ApiErrorKind kind) {
  switch (kind) {
    case ApiErrorKind::MalformedRequest:
      return "The request itself is wrong: a query parameter the route does not take or of the wrong form, "
             "a body that is not the JSON the route expects, a broken multipart envelope. The detail names the "
             "parameter or field; correct it and send again. The API description (/api/v1/openapi.json) lists "
             "every parameter with its type.";
    case ApiErrorKind::Unauthorized:
      return "The server is run with a token and the request carried none. Send Authorization: Bearer <token>.";
    case ApiErrorKind::Forbidden:
      return "The token sent does not grant this request: a wrong token, or the read token on a request that "
             "changes state. Use the write token for uploads, edits, deletes and reprocessing.";
    case ApiErrorKind::CrossSite:
      return "A browser sent a state-changing request from a page of another site. Use swinglab's own web UI, "
             "or have the operator allow your origin with --cors-origin.";
    case ApiErrorKind::NotFound:
      return "No route matches the path, or no log, job or device has that id. Check the id against GET "
             "/api/v1/logs; a deleted log is gone with its results.";
    case ApiErrorKind::MethodNotAllowed:
      return "The path exists but not with this method. The Allow header lists the methods it takes.";
    case ApiErrorKind::Conflict:
      return "The request conflicts with the current state, e.g. deleting a log while its analysis runs. Wait "
             "for the job (GET /api/v1/jobs/{id}) and retry.";
    case ApiErrorKind::PayloadTooLarge:
      return "The body is above the server's limit (64 MiB files by default). Split the log or ask the operator "
             "to raise --body-limit.";
    case ApiErrorKind::UnsupportedMediaType:
      return "The request's Content-Type is not one the route reads; the route's requestBody in "
             "/api/v1/openapi.json lists those it does.";
    case ApiErrorKind::UnprocessableLog:
      return "The file could not be read as a rotation log. The errors member gives the line, column and byte "
             "offset of the first problem and what was expected there; fix the file or say how to read it "
             "(columns, time_unit, unit, format), then upload again. Nothing was stored.";
    case ApiErrorKind::AnalysisRefused:
      return "The log was read but the analysis refused it: too few samples, too little of the circle covered, "
             "a static sensor, a three-dimensional tumble where a level turn was expected. The detail names "
             "the reason and what to record instead.";
    case ApiErrorKind::Busy:
      return "The database stayed locked past its busy timeout, or the server is at its connection limit. "
             "Retry after a short wait (Retry-After, when sent).";
    case ApiErrorKind::InsufficientStorage:
      return "The server could not write the request body to its spool folder: its disk is full, or the "
             "operator's file size limit was reached. Nothing was stored. Retry later, or ask the operator to "
             "free space in --spool-dir.";
    case ApiErrorKind::Internal:
      return "The server failed; the detail is in its log, never in the answer. Report it with the request and "
             "the time.";
    case ApiErrorKind::NotImplemented:
      return "The request uses a transfer coding the server does not decode (only chunked and identity are). "
             "Send the body plainly.";
  }
  return "";
}

Response problem_response(const ApiError& error, const std::string& instance) {
  const int status = status_for(error.kind);
  nlohmann::json body = {
      // Relative here; dispatch makes it absolute with the request's base URL.
      {"type", std::string(kProblemDocsPath) + "#" + type_slug(error.kind)},
      {"title", title_for(error.kind)},
      {"status", status},
      // The decoded path may hold any byte; re-encoded it is a valid URI
      // reference (RFC 9457 section 3.1.5) and valid UTF-8.
      {"instance", percent_encode_path(instance)},
  };
  if (error.kind == ApiErrorKind::Internal) {
    // Internals (SQL text, paths) stay in the server log.
    std::cerr << "error: " << percent_encode_path(instance) << ": " << error.detail << '\n';
    body["detail"] = "The server failed to handle the request; see the server log.";
  } else {
    body["detail"] = error.detail;
  }
  if (!error.errors.empty()) {
    nlohmann::json list = nlohmann::json::array();
    for (const FieldError& e : error.errors) {
      nlohmann::json item = {{"message", e.message}};
      item["line"] = e.line ? nlohmann::json(*e.line) : nlohmann::json(nullptr);
      item["column"] = e.column ? nlohmann::json(*e.column) : nlohmann::json(nullptr);
      item["byte_offset"] = e.byte_offset ? nlohmann::json(*e.byte_offset) : nlohmann::json(nullptr);
      item["column_name"] = e.column_name.empty() ? nlohmann::json(nullptr) : nlohmann::json(e.column_name);
      list.push_back(std::move(item));
    }
    body["errors"] = std::move(list);
  }
  Response response;
  response.status = status;
  response.content_type = "application/problem+json";
  // Details and field errors quote client input, which need not be UTF-8:
  // replacing invalid bytes keeps serialisation total.
  response.body = body.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  if (!error.allow.empty()) {
    std::string allow;
    for (const std::string& method : error.allow) {
      if (!allow.empty()) allow += ", ";
      allow += method;
    }
    response.headers.emplace_back("Allow", allow);
  }
  if (error.kind == ApiErrorKind::Unauthorized) response.headers.emplace_back("WWW-Authenticate", "Bearer");
  return response;
}

Response internal_error_response() {
  Response response;
  response.status = 500;
  response.content_type = "application/problem+json";
  response.body =
      R"({"type":"/docs/problems#internal","title":"Internal server error","status":500,)"
      R"("detail":"The server failed to handle the request; see the server log."})";
  return response;
}

}  // namespace swinglab::server
