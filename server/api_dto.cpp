// DTO serialisation and error conversion for the REST API.
#include "server/api_dto.hpp"

#include <limits>

#include <charconv>

namespace swinglab::storage {

void to_json(nlohmann::json& out, const LogMetadata& metadata) {
  out = nlohmann::json{{"file_name", metadata.file_name},   {"source_format", metadata.source_format},
                       {"unit", metadata.unit},             {"device_id", metadata.device_id},
                       {"platform", metadata.platform},     {"case_label", metadata.case_label},
                       {"session_id", metadata.session_id}, {"tags", metadata.tags},
                       {"notes", metadata.notes}};
}

void to_json(nlohmann::json& out, const LogRecord& log) {
  out = nlohmann::json(log.metadata);
  out["id"] = log.id;
  out["content_hash"] = log.content_hash;
  out["uploaded_at"] = log.uploaded_at;
  out["sample_count"] = log.sample_count;
  out["byte_size"] = log.byte_size;
  nlohmann::json channels = nlohmann::json::array();
  for (Channel channel : log.channels) channels.push_back(std::string(channel_name(channel)));
  out["channels"] = std::move(channels);
}

void to_json(nlohmann::json& out, const JobProgress& progress) {
  // done + skipped = total once a batch has finished; skipped logs were deleted
  // before the batch reached them. The cursor is the last log id processed.
  out = nlohmann::json{{"done", progress.done},
                       {"total", progress.total},
                       {"failed", progress.failed},
                       {"skipped", progress.skipped},
                       {"cursor", progress.cursor ? nlohmann::json(*progress.cursor) : nlohmann::json(nullptr)}};
}

void to_json(nlohmann::json& out, const JobRecord& job) {
  const auto optional_text = [](const std::optional<std::string>& text) {
    return text ? nlohmann::json(*text) : nlohmann::json(nullptr);
  };
  out = nlohmann::json{{"id", job.id},
                       {"kind", std::string(to_string(job.kind))},
                       {"state", std::string(to_string(job.state))},
                       {"log_id", job.log_id ? nlohmann::json(*job.log_id) : nlohmann::json(nullptr)},
                       {"attempts", job.attempts},
                       {"max_attempts", job.max_attempts},
                       {"error", optional_text(job.error)},
                       {"progress", job.progress},
                       {"created_at", job.created_at},
                       {"started_at", optional_text(job.started_at)},
                       {"finished_at", optional_text(job.finished_at)}};
}

}  // namespace swinglab::storage

namespace swinglab::server {

ApiError api_error(const storage::StorageError& error) {
  using Kind = storage::StorageError::Kind;
  switch (error.kind) {
    case Kind::NotFound: return {ApiErrorKind::NotFound, error.message, {}, {}};
    case Kind::Conflict: return {ApiErrorKind::Conflict, error.message, {}, {}};
    case Kind::Busy: return {ApiErrorKind::Busy, "The database is busy; retry shortly.", {}, {}};
    case Kind::Invalid: return {ApiErrorKind::MalformedRequest, error.message, {}, {}};
    case Kind::Corrupt:
    case Kind::SchemaTooNew:
    case Kind::Io: break;
  }
  return {ApiErrorKind::Internal, std::string(storage::to_string(error.kind)) + ": " + error.message, {}, {}};
}

ApiError api_error(const ingest::ParseError& error) {
  FieldError field;
  if (error.line > 0) field.line = static_cast<long long>(error.line);
  if (error.column > 0) field.column = static_cast<long long>(error.column);
  if (error.byte_offset) field.byte_offset = static_cast<long long>(*error.byte_offset);
  field.column_name = error.column_name;
  field.message = std::string(ingest::to_string(error.kind)) + ": " + error.message;
  const ApiErrorKind kind =
      error.kind == ingest::ParseError::Kind::TooLarge ? ApiErrorKind::PayloadTooLarge : ApiErrorKind::UnprocessableLog;
  return {kind, error.message, {std::move(field)}, {}};
}

Response storage_problem(const storage::StorageError& error, const Request& request) {
  return problem_response(api_error(error), request.path);
}

Response bad_request(std::string detail, const Request& request) {
  return problem_response({ApiErrorKind::MalformedRequest, std::move(detail), {}, {}}, request.path);
}

std::optional<std::int64_t> parse_id(std::string_view text) {
  std::int64_t value = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (ec != std::errc{} || end != text.data() + text.size() || value <= 0) return std::nullopt;
  return value;
}

std::expected<std::optional<std::int64_t>, std::string> int_param(const Request& request, std::string_view name,
                                                                  std::int64_t min, std::int64_t max) {
  const std::optional<std::string_view> text = request.query_param(name);
  if (!text) return std::optional<std::int64_t>{};
  std::int64_t value = 0;
  const auto [end, ec] = std::from_chars(text->data(), text->data() + text->size(), value);
  if (ec != std::errc{} || end != text->data() + text->size() || value < min || value > max) {
    return std::unexpected("query parameter " + std::string(name) + " must be an integer in [" +
                           std::to_string(min) + ", " + std::to_string(max) + "], got \"" + std::string(*text) +
                           "\"");
  }
  return std::optional<std::int64_t>(value);
}

std::string dump(const nlohmann::json& value) {
  return value.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

std::expected<storage::Page, std::string> page_param(const Request& request) {
  storage::Page page;
  auto limit = int_param(request, "limit", 1, storage::kMaxPageLimit);
  if (!limit) return std::unexpected(limit.error());
  auto offset = int_param(request, "offset", 0, std::numeric_limits<std::int64_t>::max());
  if (!offset) return std::unexpected(offset.error());
  if (*limit) page.limit = **limit;
  if (*offset) page.offset = **offset;
  return page;
}

}  // namespace swinglab::server
