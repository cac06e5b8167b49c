// The one route table of the server and the dispatcher that matches requests
// against it: path patterns with {name} segments, 404/405, access control, and
// exception containment. Callable without a socket.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "server/config.hpp"
#include "server/http_message.hpp"

namespace swinglab::server {

struct Services;

// Who may call a route: Open (health probes), Read (read token if one is
// configured) or Write (write token if one is configured).
enum class Access { Open, Read, Write };

using Handler = std::function<Response(const Request&, Services&)>;
// A route's answer from memory and at most one indexed read of an embedded
// archive on a connection already idle in the pool, tried on the I/O thread
// before the request goes to the handler pool; nullopt when the request needs
// the full handler (a cache miss, no idle connection, an error to explain, any
// real work). What dispatch adds to the answer runs there too: the first gzip
// request of a cached body compresses it, once per tag.
using QuickHandler = std::function<std::optional<Response>(const Request&, Services&)>;

// The type of a query parameter, checked by dispatch before the handler runs
// and written to the OpenAPI document: one table for both.
enum class ParamType { String, Integer, Boolean, Timestamp, Enum };

struct QueryParam {
  std::string name;
  ParamType type = ParamType::String;
  std::string description;
  std::int64_t min = 0;                 // Integer: inclusive bounds
  std::int64_t max = 0;
  std::vector<std::string> values = {};  // Enum: the accepted values
  std::string alias_of = {};             // a deprecated name of that parameter
};

struct Route {
  std::string method;   // "GET", "POST", "PATCH", "DELETE"
  std::string pattern;  // "/api/v1/logs/{id}"
  Handler handler;
  Access access = Access::Read;
  std::string summary;  // one line for the OpenAPI document
  std::vector<int> statuses;  // documented response codes
  std::vector<QueryParam> query = {};  // every query parameter the route takes; others are 400
  // The components/schemas name of the JSON body of each status that has one
  // (api_dto.cpp's api_schemas()); error statuses are problems.
  std::vector<std::pair<int, std::string>> bodies = {};
  std::string request_body = {};  // the components/schemas name of a JSON request body
  QuickHandler quick = {};        // see QuickHandler; most routes have none
};

// Every API route of the server, in the order the OpenAPI document lists them.
const std::vector<Route>& routes();

// Matches `pattern` against `path`; on success fills `params` with the {name}
// segments and returns true.
bool match_pattern(const std::string& pattern, const std::string& path,
                   std::map<std::string, std::string, std::less<>>& params);

// Answers one request: API routes from routes(), anything else outside /api/
// from the web root. Unknown API path → 404 problem, known path with another
// method → 405 with Allow; tokens are checked per route; a query parameter the
// route does not take, or one outside its type, → 400 naming it. OPTIONS is
// answered with Allow, and as a CORS preflight for the configured origins. A state-changing
// request that a browser marks as cross-site (Sec-Fetch-Site other than
// same-origin/none, or an Origin that is not the Host) → 403 problem. Never
// throws: a JSON error in a handler becomes 400, any other exception 500.
Response dispatch(Request request, Services& services);

// Same, against a caller's table (tests use small tables).
Response dispatch(Request request, Services& services, const std::vector<Route>& table);

// The answer of the matching route's quick handler, with everything dispatch
// adds to a response (access and query checks, conditional GET, gzip, CORS),
// or nullopt when the request must go to dispatch on the handler pool: no
// quick handler, or it declined, or Services::quick_reads is off. Never throws.
std::optional<Response> answer_quickly(Request& request, Services& services);
std::optional<Response> answer_quickly(Request& request, Services& services, const std::vector<Route>& table);

// True when a and b are equal, in time independent of where they differ.
bool constant_time_equal(std::string_view a, std::string_view b);

// The scheme and authority problem type URIs start with: the configured
// public URL, else http:// and the request's Host when it looks like a host
// name (a hostile Host falls back to localhost).
std::string problem_base_url(std::string_view host, const ServerConfig& config);

// Problem "type" members are built relative ("/docs/problems#busy"); with the
// base they become absolute URIs (RFC 9457 section 3.1.1). Other responses
// are left alone.
void make_problem_type_absolute(Response& response, const std::string& base);

// Why `value` is not a valid `param` ("limit must be an integer in [1, 500]"),
// or nullopt when it is. An empty value always passes: it means "not given".
std::optional<std::string> query_param_error(const QueryParam& param, std::string_view value);

}  // namespace swinglab::server
