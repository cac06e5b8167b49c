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
    case ApiErrorKind::Internal: return "Internal server error";
    case ApiErrorKind::NotImplemented: return "Not implemented";
  }
  return "Internal server error";
}

namespace {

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
    case ApiErrorKind::Internal: return "internal";
    case ApiErrorKind::NotImplemented: return "not-implemented";
  }
  return "internal";
}

}  // namespace

Response problem_response(const ApiError& error, const std::string& instance) {
  const int status = status_for(error.kind);
  nlohmann::json body = {
      {"type", std::string("/problems/") + type_slug(error.kind)},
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
      R"({"type":"/problems/internal","title":"Internal server error","status":500,)"
      R"("detail":"The server failed to handle the request; see the server log."})";
  return response;
}

}  // namespace swinglab::server
