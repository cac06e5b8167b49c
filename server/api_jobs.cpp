// /api/v1/jobs and /api/v1/reprocess.
#include <limits>

#include <nlohmann/json.hpp>

#include "server/api_dto.hpp"
#include "server/api_handlers.hpp"
#include "pipeline/batch.hpp"

namespace swinglab::server {

using nlohmann::json;

Response handle_get_job(const Request& request, Services& services) {
  const std::optional<std::int64_t> id = parse_id(request.path_param("id"));
  if (!id) return problem_response({ApiErrorKind::NotFound, "No job with this id.", {}, {}}, request.path);
  storage::Result<storage::JobRecord> job = services.store.get_job(*id);
  if (!job) return storage_problem(job.error(), request);
  return json_response(200, dump(json(*job)));
}

Response handle_list_jobs(const Request& request, Services& services) {
  std::optional<storage::JobState> state;
  if (std::optional<std::string_view> text = request.query_param("state")) {
    state = storage::job_state_from_string(*text);
    if (!state) return bad_request("state must be queued, running, succeeded or failed.", request);
  }
  std::expected<storage::Page, std::string> requested_page = page_param(request);
  if (!requested_page) return bad_request(requested_page.error(), request);
  const storage::Page page = *requested_page;
  storage::Result<storage::JobPage> jobs = services.store.list_jobs(state, page);
  if (!jobs) return storage_problem(jobs.error(), request);
  return json_response(200, write_body(JobListBody{std::move(jobs->rows), jobs->total, page}));
}

Response handle_reprocess(const Request& request, Services& services) {
  std::expected<pipeline::ReprocessRequest, pipeline::ParametersError> parsed = pipeline::parse_reprocess_request(request.body.view());
  if (!parsed) return bad_request(parsed.error().message, request);
  storage::Result<storage::JobRecord> job =
      services.store.create_job(storage::JobKind::Reprocess, std::nullopt, pipeline::reprocess_request_text(*parsed));
  if (!job) return storage_problem(job.error(), request);
  if (services.wake_workers) services.wake_workers();
  Response response = json_response(202, job_body(*job));
  response.headers.emplace_back("Location", "/api/v1/jobs/" + std::to_string(job->id));
  return response;
}

}  // namespace swinglab::server
