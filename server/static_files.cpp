// Static file serving for the web UI.
#include "server/static_files.hpp"

#include <algorithm>
#include <array>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <utility>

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
  std::filesystem::path file = root / std::filesystem::path(path.substr(1)).relative_path();
  if (path.size() <= 1 || !std::filesystem::is_regular_file(file, ec)) file = root / "index.html";
  const std::filesystem::path resolved = std::filesystem::canonical(file, ec);
  if (ec || !is_within(root, resolved) || !std::filesystem::is_regular_file(resolved, ec)) return not_found;
  std::optional<std::string> content = read_file(resolved);
  if (!content) return not_found;
  Response response;
  response.content_type = std::string(mime_type(resolved.filename().string()));
  response.body = std::move(*content);
  // index.html names hashed assets; it must be revalidated on each load.
  response.headers.emplace_back("Cache-Control", "no-cache");
  response.headers.emplace_back("Content-Security-Policy", std::string(kUiContentSecurityPolicy));
  response.headers.emplace_back("X-Frame-Options", "DENY");
  return response;
}

}  // namespace swinglab::server
