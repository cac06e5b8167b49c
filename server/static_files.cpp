// Static file serving for the web UI.
#include "server/static_files.hpp"

#include <algorithm>
#include <array>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <utility>

#include <nlohmann/json.hpp>

#include "server/http_cache.hpp"
#include "server/problem.hpp"

namespace swinglab::server {
namespace {

constexpr std::array<std::pair<std::string_view, std::string_view>, 16> kMimeTypes = {{
    {".html", "text/html; charset=utf-8"},
    {".htm", "text/html; charset=utf-8"},
    {".js", "text/javascript; charset=utf-8"},
    {".mjs", "text/javascript; charset=utf-8"},
    {".css", "text/css; charset=utf-8"},
    {".json", "application/json"},
    {".map", "application/json"},
    {".svg", "image/svg+xml"},
    {".png", "image/png"},
    {".jpg", "image/jpeg"},
    {".jpeg", "image/jpeg"},
    {".ico", "image/x-icon"},
    {".woff2", "font/woff2"},
    {".txt", "text/plain; charset=utf-8"},
    {".csv", "text/csv; charset=utf-8"},
    {".wasm", "application/wasm"},
}};

// The UI loads only its own scripts (no inline script, no eval); Plotly sets
// inline styles, hence 'unsafe-inline' for styles only; the favicon is a
// data: URL. Framing is refused so no other page can overlay the UI
// (X-Frame-Options for browsers without frame-ancestors).
constexpr std::string_view kUiContentSecurityPolicy =
    "default-src 'self'; script-src 'self'; style-src 'self' 'unsafe-inline'; img-src 'self' data: blob:; "
    "connect-src 'self'; object-src 'none'; base-uri 'none'; form-action 'self'; frame-ancestors 'none'";

// A path is safe when it is a sequence of plain names: no segment climbs out
// of the root, and no empty segment ("//", or "/%2f" once decoded) can make
// the rest an absolute path that replaces the root when joined.
bool is_safe(const std::string& path) {
  if (path.empty() || path.front() != '/') return false;
  if (path.find('\\') != std::string::npos || path.find('\0') != std::string::npos) return false;
  std::size_t start = 1;
  while (start < path.size()) {
    const std::size_t end = std::min(path.find('/', start), path.size());
    const std::string_view segment(path.data() + start, end - start);
    // A trailing '/' (a folder URL) is the only empty segment allowed.
    if (segment == ".." || segment == "." || (segment.empty() && end != path.size())) return false;
    start = end + 1;
  }
  return true;
}

// True when `file` lies inside `root`, both canonical: compared by path
// components, so a sibling "web-secret" is not inside "web".
bool is_within(const std::filesystem::path& root, const std::filesystem::path& file) {
  const auto [root_end, file_end] = std::mismatch(root.begin(), root.end(), file.begin(), file.end());
  return root_end == root.end() && file_end != file.end();
}

// npm assets under a versioned URL, /vendor/<package>@<version>/<file>, are
// the bytes of node_modules/<package>/<file> while that package's installed
// version is <version>; the URL changes with the version, so a browser may
// keep them for a year without asking again.
constexpr std::string_view kVendorPrefix = "/vendor/";
constexpr std::string_view kImmutable = "public, max-age=31536000, immutable";
// Every other file is revalidated on each load (a 304 when unchanged):
// index.html names the vendor URLs and the app's own modules change with it.
constexpr std::string_view kRevalidate = "no-cache";

struct VendorPath {
  std::string package;  // "plotly.js-strict-dist-min" or "@scope/name"
  std::string version;
  std::string file;     // the rest of the path, from its leading '/'
};

// Splits /vendor/<package>@<version>/<file>; nullopt when `path` is not one.
std::optional<VendorPath> vendor_path(std::string_view path) {
  if (!path.starts_with(kVendorPrefix)) return std::nullopt;
  path.remove_prefix(kVendorPrefix.size());
  // A scoped package name has one '/' of its own after the leading '@'.
  const std::size_t name_start = path.starts_with('@') ? path.find('/') : 0;
  if (name_start == std::string_view::npos) return std::nullopt;
  const std::size_t slash = path.find('/', name_start + 1);
  const std::size_t at = path.substr(0, slash).rfind('@');
  if (slash == std::string_view::npos || at == std::string_view::npos || at == 0 || at + 1 >= slash) {
    return std::nullopt;
  }
  return VendorPath{std::string(path.substr(0, at)), std::string(path.substr(at + 1, slash - at - 1)),
                    std::string(path.substr(slash))};
}

// The "version" of node_modules/<package>/package.json; empty when unreadable.
std::string installed_version(const std::filesystem::path& root, const std::string& package) {
  std::ifstream in(root / "node_modules" / package / "package.json", std::ios::binary);
  if (!in) return {};
  const nlohmann::json manifest = nlohmann::json::parse(in, nullptr, false);
  if (!manifest.is_object() || !manifest.contains("version") || !manifest.at("version").is_string()) return {};
  return manifest.at("version").get<std::string>();
}

// A validator from the file's size and modification time: cheap, and it
// changes whenever install or an edit rewrites the file.
std::string file_tag(const std::filesystem::path& file, std::uintmax_t size) {
  std::error_code ec;
  const auto modified = std::filesystem::last_write_time(file, ec).time_since_epoch().count();
  // The file clock's epoch is not 1970: its count may be negative.
  return entity_tag("f" + std::to_string(size) + "-" + std::to_string(static_cast<std::uint64_t>(ec ? 0 : modified)));
}

std::optional<std::string> read_file(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return std::nullopt;
  std::ostringstream content;
  content << in.rdbuf();
  return std::move(content).str();
}

}  // namespace

std::string_view mime_type(std::string_view file_name) {
  const std::size_t dot = file_name.rfind('.');
  if (dot == std::string_view::npos) return "application/octet-stream";
  const std::string extension = to_lower(file_name.substr(dot));
  for (const auto& [ext, type] : kMimeTypes) {
    if (ext == extension) return type;
  }
  return "application/octet-stream";
}

Response serve_static(const std::string& web_root, const std::string& path) {
  if (!is_safe(path)) {
    return problem_response({ApiErrorKind::MalformedRequest, "The path is not allowed.", {}, {}}, path);
  }
  const Response not_found = problem_response({ApiErrorKind::NotFound, "No such file.", {}, {}}, path);
  std::error_code ec;
  // canonical() resolves every symlink, so a link inside the root that points
  // out of it is judged by where it leads.
  const std::filesystem::path root = std::filesystem::canonical(web_root, ec);
  if (ec) return not_found;
  std::string_view cache_control = kRevalidate;
  std::string relative = path.substr(1);
  if (const std::optional<VendorPath> vendor = vendor_path(path)) {
    const std::string installed = installed_version(root, vendor->package);
    if (installed != vendor->version) {
      return problem_response({ApiErrorKind::NotFound,
                               "No " + vendor->package + "@" + vendor->version + " here: the installed version is " +
                                   (installed.empty() ? std::string("none (run web/install.sh)") : installed) + ".",
                               {}, {}},
                              path);
    }
    relative = "node_modules/" + vendor->package + vendor->file;
    cache_control = kImmutable;
  }
  std::filesystem::path file = root / std::filesystem::path(relative).relative_path();
  if (path.size() <= 1 || !std::filesystem::is_regular_file(file, ec)) {
    if (cache_control == kImmutable) return not_found;  // a versioned URL never falls back to the page
    file = root / "index.html";
  }
  const std::filesystem::path resolved = std::filesystem::canonical(file, ec);
  if (ec || !is_within(root, resolved) || !std::filesystem::is_regular_file(resolved, ec)) return not_found;
  std::optional<std::string> content = read_file(resolved);
  if (!content) return not_found;
  Response response;
  response.content_type = std::string(mime_type(resolved.filename().string()));
  response.headers.emplace_back("ETag", file_tag(resolved, content->size()));
  response.body = std::move(*content);
  response.headers.emplace_back("Cache-Control", std::string(cache_control));
  response.headers.emplace_back("Content-Security-Policy", std::string(kUiContentSecurityPolicy));
  response.headers.emplace_back("X-Frame-Options", "DENY");
  return response;
}

}  // namespace swinglab::server
