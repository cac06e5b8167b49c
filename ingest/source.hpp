// Where a log's bytes come from when they are not all in memory: a file, a
// pipe, standard input. parse_log(ByteSource&) reads them once, in order, a
// chunk at a time, so that its memory is the longest record plus the columns,
// not the file.
#pragma once

#include <cstddef>
#include <expected>
#include <limits>
#include <optional>
#include <span>
#include <string>
#include <string_view>

namespace swinglab::ingest {

// Bytes a parser asks of its source per read: large enough that the calls
// cost nothing beside the parse, small enough to stay in the cache's reach.
inline constexpr std::size_t kDefaultChunkBytes = std::size_t{1} << 20U;

class ByteSource {
 public:
  ByteSource() = default;
  ByteSource(const ByteSource&) = delete;
  ByteSource& operator=(const ByteSource&) = delete;
  virtual ~ByteSource() = default;

  // Copies the next bytes into `out` (at most out.size()) and says how many;
  // 0 only at the end of the input. A failure to read is a message.
  virtual std::expected<std::size_t, std::string> read(std::span<char> out) = 0;
  // How many bytes are still to come, when the source knows (a regular file,
  // memory): the parsers reserve their columns from it. Only a hint.
  virtual std::optional<std::size_t> remaining() const { return std::nullopt; }

 protected:
  ByteSource(ByteSource&&) = default;
  ByteSource& operator=(ByteSource&&) = default;
};

// Reads an open file descriptor (a file, a pipe, a socket) with read(2),
// retrying interrupted calls. Does not own or close it.
class DescriptorSource final : public ByteSource {
 public:
  explicit DescriptorSource(int fd);
  std::expected<std::size_t, std::string> read(std::span<char> out) override;
  std::optional<std::size_t> remaining() const override;

 private:
  int fd_;
  std::optional<std::size_t> size_;  // a regular file's size from its offset at the start
  std::size_t given_ = 0;
};

// Bytes already in memory, handed out at most `step` per read: a pipe that
// delivers little at a time, for tests, the fuzz harnesses and benchmarks
// (parse_log(std::string_view) reads memory without this copy).
class MemorySource final : public ByteSource {
 public:
  explicit MemorySource(std::string_view bytes, std::size_t step = std::numeric_limits<std::size_t>::max())
      : bytes_(bytes), step_(step) {}
  std::expected<std::size_t, std::string> read(std::span<char> out) override;
  std::optional<std::size_t> remaining() const override { return bytes_.size() - given_; }
  // Bytes handed out so far.
  std::size_t given() const { return given_; }

 private:
  std::string_view bytes_;
  std::size_t step_;
  std::size_t given_ = 0;
};

}  // namespace swinglab::ingest
