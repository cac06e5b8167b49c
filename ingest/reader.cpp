// The refillable window over a log's bytes, with the text checks (UTF-8,
// NUL) applied to each chunk as it arrives.
#include "ingest/reader.hpp"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <sys/stat.h>
#include <unistd.h>

namespace swinglab::ingest {

DescriptorSource::DescriptorSource(int fd) : fd_(fd) {
  struct stat info {};
  const off_t at = ::lseek(fd, 0, SEEK_CUR);
  if (::fstat(fd, &info) == 0 && S_ISREG(info.st_mode) && at >= 0 && info.st_size >= at) {
    size_ = static_cast<std::size_t>(info.st_size - at);
  }
}

std::optional<std::size_t> DescriptorSource::remaining() const {
  if (!size_) return std::nullopt;
  return *size_ - std::min(*size_, given_);
}

std::expected<std::size_t, std::string> DescriptorSource::read(std::span<char> out) {
  for (;;) {
    const ssize_t got = ::read(fd_, out.data(), out.size());
    if (got >= 0) {
      given_ += static_cast<std::size_t>(got);
      return static_cast<std::size_t>(got);
    }
    if (errno != EINTR) return std::unexpected(std::string("read failed: ") + std::strerror(errno));
  }
}

std::expected<std::size_t, std::string> MemorySource::read(std::span<char> out) {
  const std::size_t n = std::min({out.size(), step_, bytes_.size() - given_});
  std::memcpy(out.data(), bytes_.data() + given_, n);
  given_ += n;
  return n;
}

}  // namespace swinglab::ingest

namespace swinglab::ingest::detail {
namespace {

bool is_continuation(char byte) { return (static_cast<unsigned char>(byte) & 0xC0U) == 0x80U; }

// Bytes at the end of `bytes` that may begin a UTF-8 sequence that the next
// chunk completes: held back from the check until then.
std::size_t open_sequence_tail(std::string_view bytes) {
  // A sequence is at most 4 bytes: its lead is among the last 3.
  constexpr std::size_t kMaxTail = 3;
  for (std::size_t k = 1; k <= std::min(kMaxTail, bytes.size()); ++k) {
    const auto byte = static_cast<unsigned char>(bytes[bytes.size() - k]);
    if (byte < 0x80U) return 0;
    if (!is_continuation(static_cast<char>(byte))) {
      const std::size_t length = byte >= 0xF0U ? 4 : byte >= 0xE0U ? 3 : 2;
      return length > k ? k : 0;
    }
  }
  return 0;
}

}  // namespace

ChunkReader::ChunkReader(std::string_view bytes)
    : whole_(bytes.data()), end_(bytes.size()), read_total_(bytes.size()), ended_(true) {}

ChunkReader::ChunkReader(ByteSource& source, std::size_t max_bytes, std::size_t chunk_bytes)
    : source_(&source), max_bytes_(max_bytes), chunk_bytes_(std::max<std::size_t>(chunk_bytes, 1)) {}

std::optional<std::size_t> ChunkReader::remaining() const {
  if (whole()) return end_ - begin_;
  const std::optional<std::size_t> unread = source_->remaining();
  if (!unread) return std::nullopt;
  return end_ - begin_ + *unread;
}

std::string_view ChunkReader::available() const { return {data() + begin_, end_ - begin_}; }

void ChunkReader::consume(std::size_t n) {
  begin_ += std::min(n, end_ - begin_);
  scan_ = std::max(scan_, begin_);
}

std::string_view ChunkReader::held(std::size_t file_offset) const {
  const std::size_t index = std::min(file_offset - std::min(file_offset, base_), end_);
  return {data() + index, end_ - index};
}

std::expected<std::string_view, ParseError> ChunkReader::peek(std::size_t n) {
  if (end_ - begin_ < n && !ended_) {
    if (auto filled = fill(n); !filled) return std::unexpected(std::move(filled.error()));
  }
  return available();
}

// Drops the first `count` bytes of the buffer, counting the lines of the
// text that leaves it.
void ChunkReader::discard_front(std::size_t count) {
  if (count == 0) return;
  if (text_) {
    const std::string_view gone(buffer_.data(), count);
    const std::size_t from = text_origin_ > base_ ? std::min(text_origin_ - base_, count) : 0;
    const std::string_view counted = gone.substr(from);
    const std::size_t last = counted.rfind('\n');
    lines_before_ += static_cast<std::size_t>(std::count(counted.begin(), counted.end(), '\n'));
    const std::string_view tail = last == std::string_view::npos ? counted : counted.substr(last + 1);
    const auto characters = static_cast<std::size_t>(
        std::count_if(tail.begin(), tail.end(), [](char c) { return !is_continuation(c); }));
    line_chars_before_ = last == std::string_view::npos ? line_chars_before_ + characters : characters;
  }
  std::memmove(buffer_.data(), buffer_.data() + count, end_ - count);
  base_ += count;
  begin_ -= count;
  end_ -= count;
  scan_ -= count;
  checked_ -= std::min(checked_, count);
}

std::expected<void, ParseError> ChunkReader::fill(std::size_t n) {
  // Only what the parser no longer needs leaves the window.
  const std::size_t pinned = pin_ ? (*pin_ > base_ ? *pin_ - base_ : 0) : begin_;
  discard_front(std::min(pinned, begin_));
  while (end_ - begin_ < n && !ended_) {
    // Room for a chunk after the bytes kept (a partial line or message): the
    // buffer grows beyond a chunk and a sixteenth only for a longer record.
    if (buffer_.size() < end_ + chunk_bytes_) {
      buffer_.resize(std::max(end_ + chunk_bytes_ + chunk_bytes_ / 16, buffer_.size() * 2));
    }
    std::expected<std::size_t, std::string> got =
        source_->read(std::span(buffer_.data() + end_, buffer_.size() - end_));
    if (!got) {
      return std::unexpected(make_error(ParseError::Kind::ReadFailed,
                                        "after " + std::to_string(read_total_) + " bytes: " + got.error()));
    }
    if (*got == 0) ended_ = true;
    end_ += *got;
    read_total_ += *got;
    if (read_total_ > max_bytes_) {
      return std::unexpected(make_error(ParseError::Kind::TooLarge, "file is more than the limit of " +
                                                                        std::to_string(max_bytes_) + " bytes"));
    }
    if (text_) {
      if (auto valid = validate(ended_); !valid) return valid;
    }
  }
  return {};
}

std::expected<void, ParseError> ChunkReader::validate(bool final) {
  std::string_view fresh(data() + checked_, end_ - checked_);
  if (!final) fresh.remove_suffix(open_sequence_tail(fresh));
  if (const void* nul = std::memchr(fresh.data(), '\0', fresh.size()); nul != nullptr) {
    const std::size_t at = base_ + checked_ + static_cast<std::size_t>(static_cast<const char*>(nul) - fresh.data());
    return std::unexpected(error_at(ParseError::Kind::UnknownFormat, *this, at, binary_content_message(at)));
  }
  if (const std::optional<std::size_t> bad = first_invalid_utf8(fresh)) {
    const std::size_t at = base_ + checked_ + *bad;
    return std::unexpected(error_at(ParseError::Kind::BadEncoding, *this, at,
                                    invalid_utf8_message(static_cast<unsigned char>(fresh[*bad]), at)));
  }
  checked_ += fresh.size();
  return {};
}

std::expected<void, ParseError> ChunkReader::begin_text() {
  text_ = true;
  text_origin_ = offset();
  checked_ = begin_;
  lines_before_ = 0;
  line_chars_before_ = 0;
  line_number_ = 0;
  return validate(ended_);
}

std::expected<std::optional<std::string_view>, ParseError> ChunkReader::next_line() {
  for (;;) {
    const char* start = data() + scan_;
    if (const void* found = std::memchr(start, '\n', end_ - scan_); found != nullptr) {
      const std::size_t stop = static_cast<std::size_t>(static_cast<const char*>(found) - data());
      const std::string_view line(data() + begin_, stop - begin_);
      begin_ = stop + 1;
      scan_ = begin_;
      ++line_number_;
      return line;
    }
    scan_ = end_;
    if (ended_) break;
    const std::size_t have = end_ - begin_;
    if (auto more = fill(have + 1); !more) return std::unexpected(std::move(more.error()));
  }
  if (begin_ == end_) return std::optional<std::string_view>();
  const std::string_view line(data() + begin_, end_ - begin_);
  begin_ = end_;
  scan_ = end_;
  ++line_number_;
  return line;
}

TextPosition ChunkReader::position(std::size_t file_offset) const {
  const std::size_t origin = std::max(text_origin_, base_);
  const std::size_t index = std::clamp(file_offset, origin, base_ + end_) - base_;
  const std::size_t from = origin - base_;
  const std::string_view before(data() + from, index - from);
  const std::size_t last = before.rfind('\n');
  const auto lines = static_cast<std::size_t>(std::count(before.begin(), before.end(), '\n'));
  const std::string_view head = last == std::string_view::npos ? before : before.substr(last + 1);
  const auto characters = static_cast<std::size_t>(
      std::count_if(head.begin(), head.end(), [](char c) { return !is_continuation(c); }));
  const bool same_line = last == std::string_view::npos;
  return TextPosition{lines_before_ + lines + 1, (same_line ? line_chars_before_ : 0) + characters + 1};
}

ParseError error_at(ParseError::Kind kind, const ChunkReader& reader, std::size_t file_offset,
                    const std::string& message, std::string column_name) {
  const TextPosition where = reader.position(file_offset);
  ParseError error = make_error(kind, position_text(where) + ": " + message, where.line, where.column,
                                std::move(column_name));
  error.byte_offset = file_offset;
  return error;
}

}  // namespace swinglab::ingest::detail
