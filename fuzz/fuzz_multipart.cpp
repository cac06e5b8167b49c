// Fuzzes the multipart/form-data reader. The input's first line is the
// Content-Type header value (which yields the boundary), the rest the body.
#include <cstddef>
#include <cstdint>
#include <expected>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "fuzz/check.hpp"
#include "server/multipart.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace swinglab;
  const std::string_view input(reinterpret_cast<const char*>(data), size);
  const std::size_t newline = input.find('\n');
  const std::string_view content_type = input.substr(0, newline);
  const std::string_view body = newline == std::string_view::npos ? std::string_view{} : input.substr(newline + 1);

  const std::optional<std::string> boundary = server::multipart_boundary(content_type);
  if (!boundary) return 0;
  fuzz::check(!boundary->empty(), "a boundary is never empty");
  const std::expected<std::vector<server::MultipartPart>, std::string> parts =
      server::parse_multipart(body, *boundary);
  if (!parts) {
    fuzz::check(!parts.error().empty(), "a refusal carries a message");
    return 0;
  }
  std::size_t part_bytes = 0;
  for (const server::MultipartPart& part : *parts) part_bytes += part.body.size();
  fuzz::check(part_bytes <= body.size(), "the parts' bodies are no larger than the body");
  return 0;
}
