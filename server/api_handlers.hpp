// REST handlers of /api/v1: each takes the request and the services and
// returns the response (a problem+json one on failure); none touches a socket.
#pragma once

#include <cstdint>
#include <expected>
#include <optional>
#include <vector>

#include "server/http_message.hpp"
#include "server/router.hpp"
#include "server/services.hpp"

namespace swinglab::server {

Response handle_healthz(const Request& request, Services& services);
Response handle_metrics(const Request& request, Services& services);
Response handle_openapi(const Request& request, Services& services);
Response handle_problem_docs(const Request& request, Services& services);

Response handle_upload_log(const Request& request, Services& services);
// The fields an upload takes besides its file (multipart form fields, or the
// query parameters of a raw body): the one list that the route's query
// parameters, the UploadForm schema and the handler's check of a form use.
const std::vector<QueryParam>& upload_fields();
Response handle_list_logs(const Request& request, Services& services);
Response handle_get_log(const Request& request, Services& services);
Response handle_patch_log(const Request& request, Services& services);
Response handle_delete_log(const Request& request, Services& services);
Response handle_log_raw(const Request& request, Services& services);
Response handle_log_calibration(const Request& request, Services& services);
Response handle_log_samples(const Request& request, Services& services);
Response handle_log_analysis(const Request& request, Services& services);
// The analysis GET of a result whose served bytes are cached (the result row's
// stamp read, then the cache): nullopt for anything else.
std::optional<Response> quick_log_analysis(const Request& request, Services& services);
Response handle_reprocess_log(const Request& request, Services& services);

Response handle_post_comparison(const Request& request, Services& services);
Response handle_session_comparison(const Request& request, Services& services);

Response handle_get_job(const Request& request, Services& services);
Response handle_list_jobs(const Request& request, Services& services);
Response handle_reprocess(const Request& request, Services& services);

Response handle_list_devices(const Request& request, Services& services);
Response handle_device_history(const Request& request, Services& services);
// Devices due a swing now (the gauge swinglab_devices_due of /metrics).
std::expected<std::int64_t, storage::StorageError> count_devices_due(Services& services);

}  // namespace swinglab::server
