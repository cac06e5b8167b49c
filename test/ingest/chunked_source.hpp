// Test sources for the streaming parse: bytes handed out a few at a time, or
// a large log generated as it is read, and the check that a streamed parse
// gives exactly what the in-memory parse gives.
#pragma once

#include "ingest/parse.hpp"
#include "ingest/source.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <functional>
#include <string>
#include <string_view>

namespace swinglab::ingest::testing {

// Bytes handed out at most `step` per read, counting what was given.
using ChunkedSource = MemorySource;

// A head, then `repeat` copies of `body` made on the fly: a log of many
// megabytes that never exists in memory. Counts the bytes it gave.
class GeneratedSource final : public ByteSource {
 public:
  GeneratedSource(std::string head, std::string body, std::size_t repeat)
      : head_(std::move(head)), body_(std::move(body)), total_(head_.size() + body_.size() * repeat) {}
  std::expected<std::size_t, std::string> read(std::span<char> out) override {
    std::size_t n = 0;
    while (n < out.size() && given_ < total_) {
      const bool in_head = given_ < head_.size();
      const std::string& piece = in_head ? head_ : body_;
      const std::size_t at = in_head ? given_ : (given_ - head_.size()) % body_.size();
      const std::size_t take = std::min(out.size() - n, piece.size() - at);
      std::memcpy(out.data() + n, piece.data() + at, take);
      n += take;
      given_ += take;
    }
    return n;
  }
  std::size_t given() const { return given_; }
  std::size_t total() const { return total_; }

 private:
  std::string head_;
  std::string body_;
  std::size_t total_;
  std::size_t given_ = 0;
};

// A source whose read fails after `good` bytes of `bytes`.
class FailingSource final : public ByteSource {
 public:
  FailingSource(std::string_view bytes, std::size_t good) : bytes_(bytes), good_(good) {}
  std::expected<std::size_t, std::string> read(std::span<char> out) override {
    if (given_ >= good_) return std::unexpected(std::string("device unplugged"));
    const std::size_t n = std::min({out.size(), good_ - given_, bytes_.size() - given_});
    std::memcpy(out.data(), bytes_.data() + given_, n);
    given_ += n;
    return n;
  }

 private:
  std::string_view bytes_;
  std::size_t good_;
  std::size_t given_ = 0;
};

inline bool same_log(const ParsedLog& a, const ParsedLog& b, std::string& why) {
  if (a.format != b.format) return why = "format", false;
  for (std::size_t c = 0; c < kChannelCount; ++c) {
    if (a.samples.channels[c] != b.samples.channels[c]) return why = "channel " + std::to_string(c), false;
  }
  if (a.unit != b.unit) return why = "unit", false;
  if (a.metadata != b.metadata) return why = "metadata", false;
  if (a.source_columns != b.source_columns) return why = "source_columns", false;
  if (a.warnings.size() != b.warnings.size()) return why = "warning count", false;
  for (std::size_t i = 0; i < a.warnings.size(); ++i) {
    if (a.warnings[i].code != b.warnings[i].code || a.warnings[i].message != b.warnings[i].message ||
        a.warnings[i].line != b.warnings[i].line) {
      return why = "warning " + std::to_string(i) + ": " + a.warnings[i].message + " / " + b.warnings[i].message,
             false;
    }
  }
  if (a.bad_sentences != b.bad_sentences || a.skipped_lines != b.skipped_lines) return why = "counts", false;
  if (a.extra_columns.size() != b.extra_columns.size()) return why = "extra column count", false;
  for (std::size_t i = 0; i < a.extra_columns.size(); ++i) {
    if (a.extra_columns[i].name != b.extra_columns[i].name || a.extra_columns[i].values != b.extra_columns[i].values) {
      return why = "extra column " + a.extra_columns[i].name, false;
    }
  }
  if (a.time_unit != b.time_unit || a.instance != b.instance) return why = "time unit or instance", false;
  return true;
}

// Parses `bytes` in memory and streamed through reads of each size in
// `steps` (and with a window chunk of each), and expects the same log or the
// same refusal, field by field.
inline void expect_stream_matches(std::string_view bytes, const ParseOptions& options = {},
                                  std::initializer_list<std::size_t> steps = {1, 2, 3, 7, 64, 4093}) {
  const auto whole = parse_log(bytes, options);
  for (const std::size_t step : steps) {
    for (const std::size_t chunk : {step, std::size_t{4096}}) {
      SCOPED_TRACE("read step " + std::to_string(step) + ", chunk " + std::to_string(chunk));
      ChunkedSource source(bytes, step);
      const auto streamed = parse_log(source, options, chunk);
      ASSERT_EQ(whole.has_value(), streamed.has_value())
          << (whole ? "streamed refused: " + streamed.error().message : "streamed accepted: " + whole.error().message);
      if (whole) {
        std::string why;
        EXPECT_TRUE(same_log(*whole, *streamed, why)) << why;
      } else {
        EXPECT_EQ(whole.error().kind, streamed.error().kind);
        EXPECT_EQ(whole.error().message, streamed.error().message);
        EXPECT_EQ(whole.error().line, streamed.error().line);
        EXPECT_EQ(whole.error().column, streamed.error().column);
        EXPECT_EQ(whole.error().column_name, streamed.error().column_name);
        EXPECT_EQ(whole.error().byte_offset, streamed.error().byte_offset);
      }
    }
  }
}

}  // namespace swinglab::ingest::testing
