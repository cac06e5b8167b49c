// Fuzzes the HTTP request path without a socket: raw bytes → Beast's request
// parser with the server's limits → make_request → dispatch against a real
// in-memory archive → a response, which must be well-formed on the wire.
// The archive is created once and reused, so an input may see logs stored by
// earlier inputs; it starts again empty (plus one known log) after
// kUploadsBeforeReset stored uploads, so long runs stay bounded in memory.
#include <cstddef>
#include <cstdint>
#include <expected>
#include <optional>
#include <sstream>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <boost/beast/core/error.hpp>
#include <boost/beast/http.hpp>
#include <nlohmann/json.hpp>

#include "fuzz/check.hpp"
#include "ingest/parse.hpp"
#include "server/config.hpp"
#include "server/http_message.hpp"
#include "server/metrics.hpp"
#include "server/router.hpp"
#include "server/services.hpp"
#include "simulation/presets.hpp"
#include "simulation/simulator.hpp"
#include "storage/store.hpp"

namespace {

namespace http = boost::beast::http;
using namespace swinglab;

// The write token of the fuzzed server; the dictionary and seeds carry it so
// that state-changing routes are reached past the 401.
constexpr std::string_view kWriteToken = "fuzz-write-token";
// Enough stored logs for paging and comparisons to have work; bounded so the
// in-memory archive never dominates the RSS limit.
constexpr int kUploadsBeforeReset = 500;
// A small known log (id 1) so that id routes find something from the start.
constexpr std::string_view kSeedPreset = "hard1";
constexpr std::size_t kSeedSamples = 90;
constexpr std::uint64_t kSeedRandom = 7;
constexpr int kFirstStatus = 100;
constexpr int kLastStatus = 599;
// DELETE answers this with neither body nor content type (RFC 9110 section 15.3.5).
constexpr int kNoContent = 204;
constexpr int kCreated = 201;

struct Fixture {
  Fixture() : store(open_store()), services{store, config, metrics, {}} {
    config.write_token = std::string(kWriteToken);
    store_seed_log();
  }

  static storage::Store open_store() {
    auto store = storage::Store::open(":memory:");
    fuzz::check(store.has_value(), "the in-memory archive opens");
    return std::move(*store);
  }

  void store_seed_log() {
    std::expected<simulation::SwingSpec, simulation::SimulationError> spec = simulation::preset(kSeedPreset);
    fuzz::check(spec.has_value(), "the seed preset exists");
    spec->sample_count = kSeedSamples;
    const auto log = simulation::simulate(*spec, kSeedRandom);
    fuzz::check(log.has_value(), "the seed log simulates");
    const server::Response response = server::dispatch(
        server::make_request("POST", "/api/v1/logs?session_id=fuzz",
                             {{"authorization", "Bearer " + std::string(kWriteToken)}, {"content-type", "text/csv"}},
                             ingest::write_csv(log->table, "counts")),
        services);
    fuzz::check(response.status == kCreated, "the seed log is stored");
  }

  server::ServerConfig config;
  server::Metrics metrics;
  storage::Store store;
  server::Services services;
  int stored_uploads = 0;
};

Fixture& fixture() {
  static std::optional<Fixture> instance;
  if (!instance || instance->stored_uploads >= kUploadsBeforeReset) instance.emplace();
  return *instance;
}

// A header name is a token; a value carries no line break or NUL that could
// split the response.
bool header_safe(std::string_view name, std::string_view value) {
  if (name.empty()) return false;
  for (const char c : name) {
    if (c <= ' ' || c == ':' || c == '\x7f') return false;
  }
  return value.find_first_of(std::string_view("\r\n\0", 3)) == std::string_view::npos;
}

void check_response(const server::Response& response) {
  fuzz::check(response.status >= kFirstStatus && response.status <= kLastStatus, "the status is in 100..599");
  fuzz::check(header_safe("content-type", response.content_type), "the content type is a safe header value");
  for (const auto& [name, value] : response.headers) fuzz::check(header_safe(name, value), "extra headers are safe");

  if (response.status == kNoContent) {
    fuzz::check(response.body.empty(), "a 204 response has no body");
    fuzz::check(response.content_type.empty(), "a 204 response has no content type");
  }
  const std::string_view type = response.content_type;
  const bool problem = type.starts_with("application/problem+json");
  if (problem || type.starts_with("application/json")) {
    const nlohmann::json body = nlohmann::json::parse(response.body, nullptr, false);
    fuzz::check(!body.is_discarded(), "a JSON response body parses as JSON");
    if (problem) {
      fuzz::check(body.is_object(), "a problem document is an object");
      fuzz::check(body.contains("status") && body["status"] == response.status, "a problem's status is the status");
      fuzz::check(body.contains("title") && body["title"].is_string(), "a problem has a title");
    }
  }

  // What the session writes: Beast must serialise it.
  http::response<http::string_body> message(static_cast<http::status>(response.status), 11);
  message.set(http::field::server, "swinglab");
  message.set(http::field::content_type, response.content_type);
  for (const auto& [name, value] : response.headers) message.set(name, value);
  message.body() = response.body;
  message.prepare_payload();
  std::ostringstream wire;
  wire << message;
  fuzz::check(wire.str().starts_with("HTTP/1.1 "), "the response serialises");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Fixture& f = fixture();
  http::request_parser<http::string_body> parser;
  parser.header_limit(static_cast<std::uint32_t>(f.config.header_limit));
  parser.body_limit(f.config.body_limit);
  parser.eager(true);

  boost::beast::error_code ec;
  std::size_t used = 0;
  while (!ec && !parser.is_done() && used < size) {
    const std::size_t n = parser.put(boost::asio::buffer(data + used, size - used), ec);
    used += n;
    if (n == 0) break;
  }
  if (ec == http::error::need_more) ec = {};
  // A body delimited by the end of the connection ends with the input.
  if (!ec && !parser.is_done() && parser.is_header_done()) parser.put_eof(ec);
  // A syntax or limit error is answered by the session itself; an incomplete
  // request waits for its timeout. Neither reaches dispatch.
  if (ec || !parser.is_done()) return 0;

  http::request<http::string_body> message = parser.release();
  std::vector<std::pair<std::string, std::string>> headers;
  for (const auto& field : message) headers.emplace_back(std::string(field.name_string()), std::string(field.value()));
  server::Request request =
      server::make_request(std::string(message.method_string()),
                           std::string_view(message.target().data(), message.target().size()), std::move(headers),
                           std::move(message.body()));
  const server::Response response = server::dispatch(std::move(request), f.services);
  check_response(response);
  if (response.status == kCreated) ++f.stored_uploads;
  return 0;
}
