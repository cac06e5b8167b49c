// Socket-free HTTP request and response: what handlers see and return, so the
// route table can be exercised by tests without Beast or a network.
#pragma once

#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "io/mapped_file.hpp"

namespace swinglab::server {

// A request body: held in memory, or spooled by the server to an unlinked
// temporary file and mapped (bodies above ServerConfig::spool_threshold), read
// through view() either way, without a copy.
class RequestBody {
 public:
  RequestBody() = default;
  RequestBody(std::string text) : text_(std::move(text)) {}  // implicit, as a string
  RequestBody(const char* text) : text_(text) {}             // implicit, as a string
  explicit RequestBody(std::shared_ptr<const io::MappedFile> spooled) : spooled_(std::move(spooled)) {}

  std::string_view view() const { return spooled_ ? spooled_->view() : std::string_view(text_); }
  bool empty() const { return view().empty(); }

 private:
  std::string text_;
  std::shared_ptr<const io::MappedFile> spooled_;
};

struct Request {
  std::string method;  // upper case, as sent: "GET", "POST", ...
  std::string path;    // percent-decoded path, no query string
  std::vector<std::pair<std::string, std::string>> query;    // decoded, in order
  std::vector<std::pair<std::string, std::string>> headers;  // names lower-cased
  RequestBody body;
  std::map<std::string, std::string, std::less<>> path_params;  // filled by dispatch

  // The first header with this (case-insensitive) name, or nullopt.
  std::optional<std::string_view> header(std::string_view name) const;
  // The first query parameter with this name, or nullopt.
  std::optional<std::string_view> query_param(std::string_view name) const;
  // Every value of a repeated query parameter, in order (empty when absent).
  std::vector<std::string> query_params(std::string_view name) const;
  // The {name} segment captured by the route pattern; empty when absent.
  std::string_view path_param(std::string_view name) const;
};

struct Response {
  int status = 200;
  std::string content_type = "application/json";
  std::vector<std::pair<std::string, std::string>> headers;  // extra headers
  std::string body;
  // When set, the body instead, shared with a cache and written without a
  // copy (body stays empty).
  std::shared_ptr<const std::string> shared_body;

  // Value of an extra header (case-insensitive), or nullopt.
  std::optional<std::string_view> header(std::string_view name) const;
  // The body, wherever it is kept.
  std::string_view content() const;
};

// Builds a Request from a raw request target ("/api/v1/logs?tag=a%20b");
// percent-decoding the path and query, '+' as space in the query. Never fails:
// malformed escapes are kept literally.
Request make_request(std::string method, std::string_view target,
                     std::vector<std::pair<std::string, std::string>> headers = {},
                     RequestBody body = {});

// Percent-decodes `text`; '+' becomes a space when `plus_is_space`.
std::string percent_decode(std::string_view text, bool plus_is_space);

// `text` with every byte for which `keep` is false written as %XX.
std::string percent_encode_except(std::string_view text, bool (*keep)(unsigned char));

// `path` as an RFC 3986 path: every byte outside pchar and '/' (controls,
// spaces, '%', non-ASCII and invalid UTF-8 alike) becomes %XX, so the result
// is printable ASCII that JSON and log lines carry unchanged.
std::string percent_encode_path(std::string_view path);

// Splits an application/x-www-form-urlencoded string into decoded pairs.
std::vector<std::pair<std::string, std::string>> parse_query(std::string_view query);

// True when `a` and `b` are equal ignoring ASCII case (header names, tokens).
bool iequals(std::string_view a, std::string_view b);

// Lower-cases ASCII letters.
std::string to_lower(std::string_view text);

// A JSON response with the given status.
Response json_response(int status, std::string body);

}  // namespace swinglab::server
