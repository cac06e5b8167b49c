// The one way the format parsers see their input: a window over the bytes of
// the file that is refilled from a ByteSource as the parser moves on (or the
// whole file at once when it is already in memory). Offsets are file offsets;
// text positions (line, character column) count from where the text begins
// (after a byte order mark). Not part of the public API.
#pragma once

#include "ingest/detail.hpp"
#include "ingest/source.hpp"

#include <cstddef>
#include <expected>
#include <optional>
#include <string>
#include <string_view>

namespace swinglab::ingest::detail {

class ChunkReader {
 public:
  // All of `bytes` at once: nothing is read or copied.
  explicit ChunkReader(std::string_view bytes);
  // `source` a chunk at a time; more than max_bytes in all is TooLarge.
  ChunkReader(ByteSource& source, std::size_t max_bytes, std::size_t chunk_bytes = kDefaultChunkBytes);

  // The bytes from the current position read so far, at least n of them
  // unless the input ends first (fewer then). Reads, moves and grows the
  // window as needed: every view handed out before is then invalid. A read
  // failure, TooLarge or (after begin_text) an encoding fault comes back as
  // the error.
  std::expected<std::string_view, ParseError> peek(std::size_t n);
  // The bytes from the current position already in the window (no read).
  std::string_view available() const;
  // Moves the position on by n (at most available().size()).
  void consume(std::size_t n);
  // File offset of the current position.
  std::size_t offset() const { return base_ + begin_; }
  // Bytes from the current position to the end of the input, when the
  // source knows (ByteSource::remaining); a hint for reservations.
  std::optional<std::size_t> remaining() const;
  // True when the whole input is in the window (the in-memory form).
  bool whole() const { return source_ == nullptr; }
  // True when the input has ended and every byte was consumed.
  bool at_end() const { return ended_ && begin_ == end_; }

  // From the current position on the input is text: every byte there and
  // after must be UTF-8 without NUL (BadEncoding / UnknownFormat with line,
  // column and byte offset otherwise), and that position is line 1, column 1.
  std::expected<void, ParseError> begin_text();
  // The next line without its '\n' (a '\r' before it is kept), std::nullopt
  // at the end. The view is valid until the next call of any reading member.
  std::expected<std::optional<std::string_view>, ParseError> next_line();
  // 1-based number of the last line next_line returned (0 before the first).
  std::size_t line_number() const { return line_number_; }
  // Line and character column of a text byte still in the window
  // (offset >= window_start()).
  TextPosition position(std::size_t file_offset) const;
  // File offset of the first byte still in the window. Bytes before the
  // current position leave it at the next read unless pinned.
  std::size_t window_start() const { return base_; }
  // Keeps the bytes from file_offset (>= window_start()) on in the window
  // across reads, so that position() and held() still reach them; nullopt
  // releases the pin.
  void pin(std::optional<std::size_t> file_offset) { pin_ = file_offset; }
  // The bytes from file_offset (>= window_start()) to the end of the window.
  std::string_view held(std::size_t file_offset) const;

 private:
  std::expected<void, ParseError> fill(std::size_t n);
  std::expected<void, ParseError> validate(bool final);
  void discard_front(std::size_t count);
  const char* data() const { return whole_ != nullptr ? whole_ : buffer_.data(); }

  ByteSource* source_ = nullptr;
  const char* whole_ = nullptr;
  std::string buffer_;
  std::size_t max_bytes_ = 0;
  std::size_t chunk_bytes_ = kDefaultChunkBytes;
  std::size_t base_ = 0;   // file offset of data()[0]
  std::optional<std::size_t> pin_;  // file offset kept across reads
  std::size_t begin_ = 0;  // index of the current position
  std::size_t end_ = 0;    // index past the last byte read
  std::size_t read_total_ = 0;
  bool ended_ = false;
  std::size_t scan_ = 0;   // next_line: index up to which no '\n' was found
  std::size_t line_number_ = 0;
  // Text: file offset where it begins, how far it is checked, and the lines
  // and characters of the current line before data()[0].
  bool text_ = false;
  std::size_t text_origin_ = 0;
  std::size_t checked_ = 0;  // index up to which the bytes are validated
  std::size_t lines_before_ = 0;
  std::size_t line_chars_before_ = 0;
};

// error_at for a byte still in the reader's window.
ParseError error_at(ParseError::Kind kind, const ChunkReader& reader, std::size_t file_offset,
                    const std::string& message, std::string column_name = {});

}  // namespace swinglab::ingest::detail
