// Route matching, access control and exception containment.
#include "server/router.hpp"

#include <algorithm>
#include <charconv>
#include <exception>
#include <iostream>
#include <optional>
#include <string_view>

#include <nlohmann/json.hpp>

#include "pipeline/log_filter.hpp"
#include "server/problem.hpp"
#include "server/services.hpp"
#include "server/http_cache.hpp"
#include "server/static_files.hpp"

namespace swinglab::server {
namespace {

constexpr std::string_view kApiPrefix = "/api/";
// A refused parameter value is quoted back up to this many bytes: enough to
// recognise it, never a whole hostile query string.
constexpr std::size_t kQuotedValueLimit = 64;
constexpr std::string_view kBearerPrefix = "Bearer ";

// nullopt when the request may proceed, else the 401/403 problem.
std::optional<ApiError> check_access(const Request& request, Access access, const ServerConfig& config) {
  if (access == Access::Open) return std::nullopt;
  // Writes need the write token; with only a read token configured, writes
  // need that one, so writing is never more open than reading.
  std::vector<std::string_view> accepted;
  if (access == Access::Write) {
    if (!config.write_token.empty()) {
      accepted.push_back(config.write_token);
    } else if (!config.read_token.empty()) {
      accepted.push_back(config.read_token);
    }
  } else if (!config.read_token.empty()) {
    accepted.push_back(config.read_token);
    if (!config.write_token.empty()) accepted.push_back(config.write_token);
  }
  if (accepted.empty()) return std::nullopt;
  const std::optional<std::string_view> header = request.header("authorization");
  if (!header || header->size() < kBearerPrefix.size() ||
      to_lower(header->substr(0, kBearerPrefix.size())) != to_lower(kBearerPrefix)) {
    return ApiError{ApiErrorKind::Unauthorized, "This request needs an Authorization: Bearer token.", {}, {}};
  }
  const std::string_view token = header->substr(kBearerPrefix.size());
  bool ok = false;
  for (std::string_view candidate : accepted) ok = constant_time_equal(token, candidate) || ok;
  if (!ok) return ApiError{ApiErrorKind::Forbidden, "The token does not grant this request.", {}, {}};
  return std::nullopt;
}

// Browsers send these with every request (Fetch Metadata, Origin); other
// clients (the CLI, curl, scripts) send neither and are not affected.
constexpr std::string_view kSafeMethods[] = {"GET", "HEAD", "OPTIONS"};

// The authority of a URL origin ("http://host:8080" -> "host:8080"), lower
// case, without the scheme's default port, so it compares with a Host header.
std::string origin_authority(std::string_view origin) {
  const std::size_t scheme_end = origin.find("://");
  if (scheme_end == std::string_view::npos) return {};
  const std::string scheme = to_lower(origin.substr(0, scheme_end));
  std::string authority = to_lower(origin.substr(scheme_end + 3));
  const std::string default_port = scheme == "https" ? ":443" : scheme == "http" ? ":80" : "";
  if (!default_port.empty() && authority.ends_with(default_port)) authority.resize(authority.size() - default_port.size());
  return authority;
}

std::string host_authority(std::string_view host) {
  std::string authority = to_lower(host);
  if (authority.ends_with(":80")) authority.resize(authority.size() - 3);
  return authority;
}

// The request's Origin when it is one of the configured CORS origins (scheme
// and host compare case-insensitively, as URL origins do); nullopt otherwise.
std::optional<std::string> allowed_origin(const Request& request, const ServerConfig& config) {
  const std::optional<std::string_view> origin = request.header("origin");
  if (!origin || config.cors_origins.empty()) return std::nullopt;
  const std::string wanted = to_lower(*origin);
  for (const std::string& allowed : config.cors_origins) {
    std::string_view trimmed = allowed;
    while (trimmed.ends_with('/')) trimmed.remove_suffix(1);
    if (to_lower(trimmed) == wanted) return std::string(*origin);
  }
  return std::nullopt;
}

// Browsers cache a preflight for this long (seconds): ten minutes keeps a
// fleet dashboard from sending one per request while a changed setting is
// picked up soon.
constexpr std::string_view kPreflightMaxAge = "600";

std::string join_methods(const std::vector<std::string>& methods) {
  std::string out;
  for (std::size_t i = 0; i < methods.size(); ++i) {
    if (std::find(methods.begin(), methods.begin() + static_cast<std::ptrdiff_t>(i), methods[i]) !=
        methods.begin() + static_cast<std::ptrdiff_t>(i)) {
      continue;
    }
    if (!out.empty()) out += ", ";
    out += methods[i];
  }
  return out;
}

// OPTIONS on a known path: 204 with Allow and, for an allowed origin, the CORS
// preflight answer. Authorization is an allowed header only when the server
// has a token: that is the only credential swinglab reads (no cookies, so
// Access-Control-Allow-Credentials is never sent).
Response options_response(const Request& request, std::vector<std::string> allow, const ServerConfig& config) {
  allow.push_back("OPTIONS");
  Response response;
  response.status = 204;
  response.content_type.clear();
  response.headers.emplace_back("Allow", join_methods(allow));
  if (allowed_origin(request, config) && request.header("access-control-request-method")) {
    response.headers.emplace_back("Access-Control-Allow-Methods", join_methods(allow));
    const bool tokens = !config.write_token.empty() || !config.read_token.empty();
    response.headers.emplace_back("Access-Control-Allow-Headers", tokens ? "Content-Type, If-None-Match, Authorization"
                                                                   : "Content-Type, If-None-Match");
    response.headers.emplace_back("Access-Control-Max-Age", std::string(kPreflightMaxAge));
  }
  return response;
}

// The route's parameter of that name, or nullptr.
const QueryParam* find_param(const Route& route, std::string_view name) {
  for (const QueryParam& param : route.query) {
    if (param.name == name) return &param;
  }
  return nullptr;
}

// A 400 for the first query parameter the route does not take or that is
// outside its type; nullopt when every one is fine.
std::optional<ApiError> refuse_query(const Request& request, const Route& route) {
  for (const auto& [name, value] : request.query) {
    const QueryParam* param = find_param(route, name);
    if (param == nullptr) {
      std::string known;
      for (const QueryParam& p : route.query) {
        if (!p.alias_of.empty()) continue;
        known += (known.empty() ? "" : ", ") + p.name;
      }
      return ApiError{ApiErrorKind::MalformedRequest,
                      "Unknown query parameter \"" + name + "\"; " +
                          (known.empty() ? std::string("this route takes none.") : "this route takes: " + known + "."),
                      {}, {}};
    }
    if (std::optional<std::string> wrong = query_param_error(*param, value)) {
      return ApiError{ApiErrorKind::MalformedRequest, *wrong, {}, {}};
    }
  }
  return std::nullopt;
}

}  // namespace

std::string problem_base_url(std::string_view host, const ServerConfig& config) {
  if (!config.public_url.empty()) {
    std::string_view url = config.public_url;
    while (url.ends_with('/')) url.remove_suffix(1);
    return std::string(url);
  }
  const bool plain = !host.empty() && host.size() <= 255 &&
                     host.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789.-:[]") ==
                         std::string::npos;
  return "http://" + (plain ? std::string(host) : std::string("localhost"));
}

void make_problem_type_absolute(Response& response, const std::string& base) {
  if (response.content_type != "application/problem+json") return;
  nlohmann::json body = nlohmann::json::parse(response.body, nullptr, false);
  if (body.is_discarded() || !body.is_object() || !body.contains("type") || !body.at("type").is_string()) return;
  const std::string type = body.at("type").get<std::string>();
  if (!type.starts_with('/')) return;
  body["type"] = base + type;
  response.body = body.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

namespace {

// CORS response headers for an allowed origin on an API or docs path.
void add_cors_headers(Response& response, const std::string& origin) {
  response.headers.emplace_back("Access-Control-Allow-Origin", origin);
  add_vary(response, "Origin");
  response.headers.emplace_back("Access-Control-Expose-Headers",
                                "Location, Retry-After, Allow, Content-Disposition, ETag");
}

// A page on another site can make a browser send a "simple" POST (text/plain,
// form data) that no CORS preflight stops, with the user's network position;
// with no token configured nothing else would refuse it. nullopt when the
// request is safe, same-origin, or from a non-browser client.
std::optional<ApiError> refuse_cross_site(const Request& request, const ServerConfig& config) {
  for (std::string_view safe : kSafeMethods) {
    if (request.method == safe) return std::nullopt;
  }
  // An origin the operator allowed (CORS) may write, with the token as usual.
  if (allowed_origin(request, config)) return std::nullopt;
  // "same-site" includes other ports and subdomains of the same host (another
  // local service), so only same-origin and user-initiated ("none") pass.
  if (const std::optional<std::string_view> site = request.header("sec-fetch-site")) {
    const std::string value = to_lower(*site);
    if (value != "same-origin" && value != "none") {
      return ApiError{ApiErrorKind::CrossSite,
                      "A state-changing request from another site is refused (Sec-Fetch-Site: " + value + ").", {}, {}};
    }
  }
  if (const std::optional<std::string_view> origin = request.header("origin")) {
    const std::optional<std::string_view> host = request.header("host");
    if (!host || origin_authority(*origin) != host_authority(*host)) {
      return ApiError{ApiErrorKind::CrossSite,
                      "A state-changing request from another origin is refused (Origin: " + std::string(*origin) +
                          ", Host: " + std::string(host.value_or("none")) + ").",
                      {},
                      {}};
    }
  }
  return std::nullopt;
}

}  // namespace

bool constant_time_equal(std::string_view a, std::string_view b) {
  // Compare over the longer length so neither content nor a shared prefix
  // shows in the timing; only the fact of a length mismatch is folded in.
  const std::size_t n = std::max(a.size(), b.size());
  unsigned diff = a.size() == b.size() ? 0U : 1U;
  for (std::size_t i = 0; i < n; ++i) {
    const unsigned char x = i < a.size() ? static_cast<unsigned char>(a[i]) : 0;
    const unsigned char y = i < b.size() ? static_cast<unsigned char>(b[i]) : 0;
    diff |= static_cast<unsigned>(x ^ y);
  }
  return diff == 0;
}

bool match_pattern(const std::string& pattern, const std::string& path,
                   std::map<std::string, std::string, std::less<>>& params) {
  // Segment by segment, without splitting either string: every request is
  // matched against every route until one fits.
  if (std::ranges::count(pattern, '/') != std::ranges::count(path, '/')) return false;
  std::map<std::string, std::string, std::less<>> captured;
  std::size_t p = 0;
  std::size_t q = 0;
  while (true) {
    const std::size_t p_end = std::min(pattern.find('/', p), pattern.size());
    const std::size_t q_end = std::min(path.find('/', q), path.size());
    const std::string_view want(pattern.data() + p, p_end - p);
    const std::string_view have(path.data() + q, q_end - q);
    if (want.size() >= 2 && want.front() == '{' && want.back() == '}') {
      if (have.empty()) return false;
      captured.emplace(std::string(want.substr(1, want.size() - 2)), std::string(have));
    } else if (want != have) {
      return false;
    }
    if (p_end == pattern.size()) break;  // both end together: they hold as many '/'
    p = p_end + 1;
    q = q_end + 1;
  }
  params = std::move(captured);
  return true;
}

Response dispatch(Request request, Services& services) { return dispatch(std::move(request), services, routes()); }

std::optional<std::string> query_param_error(const QueryParam& param, std::string_view value) {
  if (value.empty()) return std::nullopt;
  const std::string quoted = "\"" + std::string(value.substr(0, kQuotedValueLimit)) +
                             (value.size() > kQuotedValueLimit ? "…" : "") + "\"";
  switch (param.type) {
    case ParamType::String:
      return std::nullopt;
    case ParamType::Integer: {
      std::int64_t number = 0;
      const auto [end, ec] = std::from_chars(value.data(), value.data() + value.size(), number);
      if (ec == std::errc{} && end == value.data() + value.size() && number >= param.min && number <= param.max) {
        return std::nullopt;
      }
      return "query parameter " + param.name + " must be an integer in [" + std::to_string(param.min) + ", " +
             std::to_string(param.max) + "], got " + quoted;
    }
    case ParamType::Boolean:
      if (value == "true" || value == "false") return std::nullopt;
      return "query parameter " + param.name + " must be true or false, got " + quoted;
    case ParamType::Timestamp: {
      std::expected<std::string, std::string> stamp = pipeline::canonical_timestamp(value);
      if (stamp) return std::nullopt;
      return "query parameter " + param.name + " " + quoted + ": " + stamp.error();
    }
    case ParamType::Enum: {
      std::string choices;
      for (const std::string& choice : param.values) {
        if (choice == value) return std::nullopt;
        choices += (choices.empty() ? "" : ", ") + choice;
      }
      return "query parameter " + param.name + " must be one of " + choices + ", got " + quoted;
    }
  }
  return std::nullopt;
}

namespace {

// Which part of a request dispatch runs: a quick route's quick handler only
// (anything else is nullopt, for the handler pool), or the full handlers.
enum class Stage { Quick, Full };

// The route's handler, with a JSON error as 400 and any other exception as 500.
template <typename Call>
auto run_handler(const Call& call, Request& request, Services& services, const std::string& instance)
    -> decltype(call(request, services)) {
  try {
    return call(request, services);
  } catch (const nlohmann::json::exception& error) {
    return problem_response({ApiErrorKind::MalformedRequest, std::string("Invalid JSON body: ") + error.what(), {}, {}},
                            instance);
  } catch (const std::exception& error) {
    return problem_response({ApiErrorKind::Internal, error.what(), {}, {}}, instance);
  }
}

std::optional<Response> dispatch_unguarded(Request& request, Services& services, const std::vector<Route>& table,
                                           Stage stage) {
  const std::string instance = request.path;
  // HEAD is answered like GET; the session drops the body.
  const std::string method = request.method == "HEAD" ? "GET" : request.method;
  if (std::optional<ApiError> refused = refuse_cross_site(request, services.config)) {
    return problem_response(*refused, instance);
  }
  std::vector<std::string> allow;
  for (const Route& route : table) {
    std::map<std::string, std::string, std::less<>> params;
    if (!match_pattern(route.pattern, request.path, params)) continue;
    if (route.method != method) {
      allow.push_back(route.method);
      continue;
    }
    if (stage == Stage::Quick && !route.quick) return std::nullopt;
    if (std::optional<ApiError> denied = check_access(request, route.access, services.config)) {
      return problem_response(*denied, instance);
    }
    if (std::optional<ApiError> refused = refuse_query(request, route)) return problem_response(*refused, instance);
    request.path_params = std::move(params);
    if (stage == Stage::Quick) return run_handler(route.quick, request, services, instance);
    return run_handler(route.handler, request, services, instance);
  }
  if (stage == Stage::Quick) return std::nullopt;
  if (!allow.empty() && request.method == "OPTIONS") return options_response(request, allow, services.config);
  if (!allow.empty()) {
    return problem_response({ApiErrorKind::MethodNotAllowed, request.method + " is not allowed on this path.", {}, allow},
                            instance);
  }
  if (request.path.starts_with(kApiPrefix)) {
    return problem_response({ApiErrorKind::NotFound, "No API route matches this path.", {}, {}}, instance);
  }
  // Everything outside /api/ that is not a route is the web UI.
  if (request.method == "OPTIONS") return options_response(request, {"GET", "HEAD"}, services.config);
  if (method != "GET") {
    return problem_response({ApiErrorKind::MethodNotAllowed, "Static files are read-only.", {}, {"GET", "HEAD"}},
                            instance);
  }
  return serve_static(services.config.web_root, request.path);
}

// dispatch_unguarded with what every answer gets: absolute problem types, the
// conditional GET and gzip, CORS.
std::optional<Response> dispatch_staged(Request& request, Services& services, const std::vector<Route>& table,
                                        Stage stage) {
  // The route catch blocks build problems themselves; should that (or the
  // matching, or static files) throw, the client still gets a problem.
  try {
    const std::string base = problem_base_url(request.header("host").value_or(""), services.config);
    const std::optional<std::string> origin =
        request.path.starts_with(kApiPrefix) ? allowed_origin(request, services.config) : std::nullopt;
    const ConditionalRequest conditions = conditional_request(request);
    std::optional<Response> answered = dispatch_unguarded(request, services, table, stage);
    if (!answered) return std::nullopt;
    Response& response = *answered;
    make_problem_type_absolute(response, base);
    finish_get(conditions, response, services.response_cache);
    if (origin) add_cors_headers(response, *origin);
    return answered;
  } catch (const std::exception& error) {
    std::cerr << "error: dispatch failed: " << error.what() << '\n';
  } catch (...) {
    std::cerr << "error: dispatch failed with a non-standard exception\n";
  }
  return internal_error_response();
}

}  // namespace

Response dispatch(Request request, Services& services, const std::vector<Route>& table) {
  return *dispatch_staged(request, services, table, Stage::Full);
}

std::optional<Response> answer_quickly(Request& request, Services& services) {
  return answer_quickly(request, services, routes());
}

std::optional<Response> answer_quickly(Request& request, Services& services, const std::vector<Route>& table) {
  if (!services.quick_reads) return std::nullopt;
  return dispatch_staged(request, services, table, Stage::Quick);
}

}  // namespace swinglab::server
