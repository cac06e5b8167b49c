// GET /api/v1/logs/{id}/calibration: the ellipsoid calibration of a three-axis log
// in the format fleet tooling asks for (?format=json|ardupilot|px4|c-header).
#include "server/api_handlers.hpp"

#include <expected>

#include <string>

#include "pipeline/calibration.hpp"
#include "server/api_dto.hpp"
#include "server/content_disposition.hpp"
#include "server/problem.hpp"

namespace swinglab::server {

Response handle_log_calibration(const Request& request, Services& services) {
  const std::optional<std::int64_t> id = parse_id(request.path_param("id"));
  if (!id) return problem_response({ApiErrorKind::NotFound, "No log with this id.", {}, {}}, request.path);
  const std::string format(request.query_param("format").value_or("json"));
  // The ellipsoid fit is one pass over the samples (milliseconds for a long
  // log), so it runs here rather than as a queued job.
  std::expected<pipeline::CalibrationFormat, pipeline::PipelineError> parsed = pipeline::parse_calibration_format(format);
  if (!parsed) return problem_response(api_error(parsed.error()), request.path);
  std::expected<pipeline::CalibrationDocument, pipeline::PipelineError> document =
      pipeline::calibrate_log(services.store, *id, *parsed);
  if (!document) return problem_response(api_error(document.error()), request.path);
  Response response;
  response.content_type = document->content_type;
  if (*parsed != pipeline::CalibrationFormat::Json) {
    response.headers.emplace_back("Content-Disposition", attachment_disposition(document->file_name));
  }
  response.body = std::move(document->body);
  return response;
}

}  // namespace swinglab::server
