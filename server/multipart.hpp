// A multipart/form-data reader (RFC 7578) for browser uploads: the file part
// and the metadata fields of the upload form.
#pragma once

#include <cstddef>
#include <expected>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace swinglab::server {

// The upload form sends one file and about ten text fields. Without a cap, a
// body of millions of empty parts costs ~200 bytes of bookkeeping per 11
// bytes of input (a 44 MB body reached 880 MB); 64 parts bound that to a
// few kilobytes whatever the body size.
constexpr std::size_t kMaxMultipartParts = 64;

struct MultipartPart {
  std::string name;       // form field name
  std::string file_name;  // empty for plain fields; filename* (RFC 8187) decoded to UTF-8 when present
  std::string content_type;
  std::string_view body;  // within the body given to parse_multipart
};

// The boundary parameter of a multipart Content-Type, or nullopt.
std::optional<std::string> multipart_boundary(std::string_view content_type);

// Splits the body into its parts, whose bodies point into it (a file part of a
// spooled upload is not copied); parameter values may be quoted strings
// with backslash escapes. Fails with a message when a delimiter, the closing
// delimiter or a part's header block is missing, or when the body has more
// than kMaxMultipartParts parts (the message names the limit).
std::expected<std::vector<MultipartPart>, std::string> parse_multipart(std::string_view body,
                                                                       std::string_view boundary);

}  // namespace swinglab::server
