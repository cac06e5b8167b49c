// The one route table of the server and the dispatcher that matches requests
// against it: path patterns with {name} segments, 404/405, access control, and
// exception containment. Callable without a socket.
#pragma once

#include <functional>
#include <map>
#include <string>
#include <vector>

#include "server/http_message.hpp"

namespace swinglab::server {

struct Services;

// Who may call a route: Open (health probes), Read (read token if one is
// configured) or Write (write token if one is configured).
enum class Access { Open, Read, Write };

using Handler = std::function<Response(const Request&, Services&)>;

struct Route {
  std::string method;   // "GET", "POST", "PATCH", "DELETE"
  std::string pattern;  // "/api/v1/logs/{id}"
  Handler handler;
  Access access = Access::Read;
  std::string summary;  // one line for the OpenAPI document
  std::vector<int> statuses;  // documented response codes
  std::vector<std::string> query = {};  // documented query parameters
};

// Every API route of the server, in the order the OpenAPI document lists them.
const std::vector<Route>& routes();

// Matches `pattern` against `path`; on success fills `params` with the {name}
// segments and returns true.
bool match_pattern(const std::string& pattern, const std::string& path,
                   std::map<std::string, std::string, std::less<>>& params);

// Answers one request: API routes from routes(), anything else outside /api/
// from the web root. Unknown API path → 404 problem, known path with another
// method → 405 with Allow; tokens are checked per route. A state-changing
// request that a browser marks as cross-site (Sec-Fetch-Site other than
// same-origin/none, or an Origin that is not the Host) → 403 problem. Never
// throws: a JSON error in a handler becomes 400, any other exception 500.
Response dispatch(Request request, Services& services);

// Same, against a caller's table (tests use small tables).
Response dispatch(Request request, Services& services, const std::vector<Route>& table);

// True when a and b are equal, in time independent of where they differ.
bool constant_time_equal(std::string_view a, std::string_view b);

}  // namespace swinglab::server
