// The web UI: files under the web root with a MIME table, traversal refused,
// and index.html for every other page route so the single-page app can route.
#pragma once

#include <string>
#include <string_view>

#include "server/http_message.hpp"

namespace swinglab::server {

// MIME type for a file name by extension; application/octet-stream if unknown.
std::string_view mime_type(std::string_view file_name);

// The file at `path` (a decoded URL path) under `web_root`; index.html of the
// root when no such file exists. 400 problem for a path with a "." or ".."
// segment, an empty segment ("//"), a backslash or NUL; 404 problem when the
// file resolves (through symlinks) outside the web root, or when even
// index.html is missing. /vendor/<package>@<version>/<file> is the file of
// node_modules/<package> while that version is installed (404 otherwise),
// cached by browsers for a year; every file carries an ETag (304 on a match).
Response serve_static(const std::string& web_root, const std::string& path);

}  // namespace swinglab::server
