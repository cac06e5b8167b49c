// GET /api/v1/logs/{id}/calibration: the ellipsoid calibration of a three-axis log
// in the format fleet tooling asks for (?format=json|ardupilot|px4|c-header).
#include "server/api_handlers.hpp"

#include <string>

#include "server/api_dto.hpp"
#include "server/calibration_export.hpp"
#include "server/content_disposition.hpp"
#include "server/problem.hpp"

namespace swinglab::server {

Response handle_log_calibration(const Request& request, Services& services) {
  const std::optional<std::int64_t> id = parse_id(request.path_param("id"));
  if (!id) return problem_response({ApiErrorKind::NotFound, "No log with this id.", {}, {}}, request.path);
  const std::string format(request.query_param("format").value_or("json"));
  // The ellipsoid fit is one pass over the samples (milliseconds for a long
  // log), so it runs here rather than as a queued job.
  auto document = export_calibration(services.store, *id, format);
  if (!document) {
    const CalibrationError& error = document.error();
    ApiErrorKind kind = ApiErrorKind::Internal;
    switch (error.kind) {
      case CalibrationError::Kind::UnknownFormat:
        kind = ApiErrorKind::MalformedRequest;
        break;
      case CalibrationError::Kind::NotFound:
        kind = ApiErrorKind::NotFound;
        break;
      case CalibrationError::Kind::NotThreeAxis:
      case CalibrationError::Kind::Refused:
      case CalibrationError::Kind::Unit:
        kind = ApiErrorKind::AnalysisRefused;
        break;
      case CalibrationError::Kind::Busy:
        kind = ApiErrorKind::Busy;
        break;
      case CalibrationError::Kind::Storage:
        kind = ApiErrorKind::Internal;
        break;
    }
    return problem_response({kind, error.message, {}, {}}, request.path);
  }
  Response response;
  response.content_type = document->content_type;
  if (format != "json") {
    response.headers.emplace_back("Content-Disposition", attachment_disposition(document->file_name));
  }
  response.body = std::move(document->body);
  return response;
}

}  // namespace swinglab::server
