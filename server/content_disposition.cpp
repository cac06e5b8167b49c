// RFC 6266 Content-Disposition values with an RFC 8187 filename*.
#include "server/content_disposition.hpp"

namespace swinglab::server {
namespace {

constexpr char kReplacement = '_';
constexpr unsigned char kFirstPrintable = 0x20;
constexpr unsigned char kDelete = 0x7f;
constexpr unsigned char kNonAscii = 0x80;
// UTF-8 continuation bytes are 10xxxxxx.
constexpr unsigned char kContinuationMask = 0xc0;
constexpr unsigned char kContinuationBits = 0x80;

bool is_continuation(unsigned char byte) { return (byte & kContinuationMask) == kContinuationBits; }

// '%' is replaced too: some browsers percent-decode the fallback name.
bool fallback_keeps(unsigned char byte) {
  return byte >= kFirstPrintable && byte < kDelete && byte != '"' && byte != '\\' && byte != '%';
}

std::string ascii_fallback(std::string_view name) {
  std::string out;
  bool in_sequence = false;
  for (const char c : name) {
    const auto byte = static_cast<unsigned char>(c);
    if (byte >= kNonAscii && in_sequence && is_continuation(byte)) continue;
    in_sequence = byte >= kNonAscii;
    out += fallback_keeps(byte) ? c : kReplacement;
  }
  return out;
}

// RFC 8187 section 3.2.1: attr-char = ALPHA / DIGIT / "!" / "#" / "$" / "&" /
// "+" / "-" / "." / "^" / "_" / "`" / "|" / "~".
bool is_attr_char(unsigned char byte) {
  if ((byte >= 'A' && byte <= 'Z') || (byte >= 'a' && byte <= 'z') || (byte >= '0' && byte <= '9')) return true;
  return std::string_view("!#$&+-.^_`|~").find(static_cast<char>(byte)) != std::string_view::npos;
}

std::string percent_encoded(std::string_view name) {
  constexpr std::string_view kHex = "0123456789ABCDEF";
  constexpr unsigned kNibble = 4;
  constexpr unsigned kLowNibble = 0x0f;
  std::string out;
  for (const char c : name) {
    const auto byte = static_cast<unsigned char>(c);
    if (is_attr_char(byte)) {
      out += c;
      continue;
    }
    out += '%';
    out += kHex[byte >> kNibble];
    out += kHex[byte & kLowNibble];
  }
  return out;
}

}  // namespace

std::string attachment_disposition(std::string_view file_name) {
  return "attachment; filename=\"" + ascii_fallback(file_name) + "\"; filename*=UTF-8''" + percent_encoded(file_name);
}

}  // namespace swinglab::server
