// Text-level checks shared by every format: UTF-8 validation, byte order
// marks, positions (line and character column) and capped quotation of input.
#include "ingest/detail.hpp"

#include <algorithm>
#include <cstdint>
#include <cstring>

namespace swinglab::ingest::detail {
namespace {

// Shown after a quotation that was cut at kMaxQuotedChars.
constexpr std::string_view kEllipsis = "\xE2\x80\xA6";

bool is_continuation(unsigned char byte) { return (byte & 0xC0U) == 0x80U; }

// Bytes tested at once for a high bit by check_utf8: four 64-bit words, which
// the compiler keeps in registers; text without non-ASCII skips decoding.
constexpr std::size_t kAsciiBlock = 32;

// True when none of the kAsciiBlock bytes at `data` has its high bit set.
bool ascii_block(const char* data) {
  std::uint64_t any = 0;
  for (std::size_t word = 0; word < kAsciiBlock / sizeof any; ++word) {
    std::uint64_t bits = 0;
    std::memcpy(&bits, data + word * sizeof bits, sizeof bits);
    any |= bits;
  }
  return (any & 0x8080808080808080ULL) == 0;
}

// Length of the well-formed UTF-8 sequence at bytes[pos] (Unicode 15, Table 3-7:
// no overlong forms, no surrogates, nothing above U+10FFFF), or 0.
std::size_t sequence_length(std::string_view bytes, std::size_t pos) {
  const auto at = [&](std::size_t k) {
    return pos + k < bytes.size() ? static_cast<unsigned char>(bytes[pos + k]) : 0U;
  };
  const unsigned lead = at(0);
  if (lead < 0x80U) return 1;
  std::size_t length = 0;
  unsigned low = 0x80U;  // allowed range of the second byte
  unsigned high = 0xBFU;
  if (lead >= 0xC2U && lead <= 0xDFU) {
    length = 2;
  } else if (lead >= 0xE0U && lead <= 0xEFU) {
    length = 3;
    if (lead == 0xE0U) low = 0xA0U;   // overlong below U+0800
    if (lead == 0xEDU) high = 0x9FU;  // U+D800..U+DFFF are surrogates
  } else if (lead >= 0xF0U && lead <= 0xF4U) {
    length = 4;
    if (lead == 0xF0U) low = 0x90U;   // overlong below U+10000
    if (lead == 0xF4U) high = 0x8FU;  // above U+10FFFF
  } else {
    return 0;
  }
  if (at(1) < low || at(1) > high) return 0;
  for (std::size_t k = 2; k < length; ++k) {
    if (!is_continuation(static_cast<unsigned char>(at(k)))) return 0;
  }
  return length;
}

std::string hex(unsigned char byte) {
  constexpr std::string_view kDigits = "0123456789ABCDEF";
  return std::string("0x") + kDigits[byte >> 4U] + kDigits[byte & 0xFU];
}

}  // namespace

TextPosition locate(std::string_view bytes, std::size_t offset) {
  const std::string_view before = bytes.substr(0, std::min(offset, bytes.size()));
  const std::size_t last_newline = before.rfind('\n');
  const std::size_t line_start = last_newline == std::string_view::npos ? 0 : last_newline + 1;
  const auto lines = static_cast<std::size_t>(std::count(before.begin(), before.end(), '\n'));
  const std::string_view head = before.substr(line_start);
  const auto characters =
      static_cast<std::size_t>(std::count_if(head.begin(), head.end(), [](char c) {
        return !is_continuation(static_cast<unsigned char>(c));
      }));
  return TextPosition{lines + 1, characters + 1};
}

std::string position_text(const TextPosition& position) {
  return "line " + std::to_string(position.line) + ", column " + std::to_string(position.column);
}

void set_position(ParseError& error, std::string_view bytes, std::size_t offset) {
  const TextPosition position = locate(bytes, offset);
  error.line = position.line;
  error.column = position.column;
  error.byte_offset = offset;
}

ParseError error_at(ParseError::Kind kind, std::string_view bytes, std::size_t offset,
                    const std::string& message, std::string column_name) {
  ParseError error = make_error(kind, position_text(locate(bytes, offset)) + ": " + message, 0, 0,
                                std::move(column_name));
  set_position(error, bytes, offset);
  return error;
}

std::expected<std::string_view, ParseError> strip_bom(std::string_view bytes) {
  const std::size_t stripped = bytes.starts_with(kUtf8Bom) ? kUtf8Bom.size() : 0;
  const std::string_view text = bytes.substr(stripped);
  std::string reason;
  if (text.starts_with(kUtf8Bom)) {
    reason =
        "a second UTF-8 byte order mark (EF BB BF) follows the first; save the log with at "
        "most one";
  } else if (text.starts_with(kUtf8Bom.substr(0, 2))) {
    reason =
        "incomplete UTF-8 byte order mark (EF BB without BF); the file is truncated or was "
        "re-encoded";
  } else {
    return text;
  }
  // The first mark is not a character of line 1; the offset counts it.
  ParseError error = error_at(ParseError::Kind::BadEncoding, text, 0, reason);
  error.byte_offset = stripped;
  return std::unexpected(std::move(error));
}

std::optional<std::size_t> first_invalid_utf8(std::string_view bytes) {
  std::size_t pos = 0;
  while (pos < bytes.size()) {
    // ASCII runs dominate real logs: skip them a block, then a byte, at a time.
    if (pos + kAsciiBlock <= bytes.size() && ascii_block(bytes.data() + pos)) {
      pos += kAsciiBlock;
      continue;
    }
    if (static_cast<unsigned char>(bytes[pos]) < 0x80U) {
      ++pos;
      continue;
    }
    const std::size_t length = sequence_length(bytes, pos);
    if (length == 0) return pos;
    pos += length;
  }
  return std::nullopt;
}

std::string invalid_utf8_message(unsigned char byte, std::size_t file_offset) {
  return "invalid UTF-8 (byte " + hex(byte) + " at offset " + std::to_string(file_offset) +
         "); save the log as UTF-8";
}

std::string binary_content_message(std::size_t file_offset) {
  return "binary content (NUL byte at offset " + std::to_string(file_offset) +
         "); expected CSV, JSON or NMEA text, a PX4 ULog (starts \"ULog\") or an ArduPilot "
         "DataFlash log (starts A3 95)";
}

std::expected<void, ParseError> check_utf8(std::string_view bytes) {
  const std::optional<std::size_t> bad = first_invalid_utf8(bytes);
  if (!bad) return {};
  return std::unexpected(error_at(ParseError::Kind::BadEncoding, bytes, *bad,
                                  invalid_utf8_message(static_cast<unsigned char>(bytes[*bad]), *bad)));
}

std::string quote_input(std::string_view text) {
  std::size_t characters = 0;
  std::size_t cut = 0;
  while (cut < text.size()) {
    if (!is_continuation(static_cast<unsigned char>(text[cut]))) {
      if (characters == kMaxQuotedChars) break;
      ++characters;
    }
    ++cut;
  }
  if (cut == text.size()) return std::string(text);
  return std::string(text.substr(0, cut)) + std::string(kEllipsis);
}

}  // namespace swinglab::ingest::detail
