// A multipart/form-data reader (RFC 7578) for browser uploads: the file part
// and the metadata fields of the upload form.
#pragma once

#include <expected>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace swinglab::server {

struct MultipartPart {
  std::string name;       // form field name
  std::string file_name;  // empty for plain fields
  std::string content_type;
  std::string body;
};

// The boundary parameter of a multipart Content-Type, or nullopt.
std::optional<std::string> multipart_boundary(std::string_view content_type);

// Splits the body into its parts. Fails with a message when a delimiter, the
// closing delimiter or a part's header block is missing.
std::expected<std::vector<MultipartPart>, std::string> parse_multipart(std::string_view body,
                                                                       std::string_view boundary);

}  // namespace swinglab::server
