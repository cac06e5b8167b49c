// Invariant checks shared by the fuzz harnesses: a broken invariant prints what
// was expected and aborts, which libFuzzer reports as a crash with its input.
#pragma once

#include <cmath>
#include <expected>
#include <cstdio>
#include <cstdlib>
#include <string_view>
#include <vector>

#include "ingest/parse.hpp"
#include "ingest/source.hpp"

namespace swinglab::fuzz {

// Aborts with `what` when `condition` is false.
inline void check(bool condition, std::string_view what) {
  if (condition) return;
  std::fprintf(stderr, "swinglab fuzz invariant broken: %.*s\n", static_cast<int>(what.size()), what.data());
  std::abort();
}

// What parse_log promises about any result, accepted or refused.
inline void check_parse_result(const std::expected<ingest::ParsedLog, ingest::ParseError>& result,
                               const ingest::ParseOptions& options) {
  if (!result) {
    check(!result.error().message.empty(), "a refusal carries a message");
    return;
  }
  const ingest::ParsedLog& log = *result;
  check(log.format != ingest::LogFormat::Auto, "the parsed format is never Auto");
  check(options.format == ingest::LogFormat::Auto || log.format == options.format,
        "a forced format is the format parsed");
  const SampleTable& samples = log.samples;
  check(samples.has(Channel::mx) && samples.has(Channel::my), "mx and my are present");
  check(samples.size() >= options.min_samples, "at least min_samples samples");
  for (const std::vector<double>& channel : samples.channels) {
    check(channel.empty() || channel.size() == samples.size(), "every present channel has size() values");
    for (const double value : channel) check(std::isfinite(value), "every stored value is finite");
  }
  const std::vector<double>& t = samples[Channel::t];
  for (std::size_t i = 1; i < t.size(); ++i) check(t[i] >= t[i - 1], "time never goes backwards");
}

// Parses the bytes in memory and streamed (reads and window chunks of a size
// taken from the input), checks both results, and that the streamed parse
// accepts exactly what the in-memory one accepts, with the same samples.
// (Refusals may differ in which of several faults they name.) Returns the
// in-memory result.
inline std::expected<ingest::ParsedLog, ingest::ParseError> check_parse(std::string_view bytes,
                                                                        const ingest::ParseOptions& options) {
  // Read sizes 1..61: every message and line edge falls on a read edge somewhere.
  constexpr std::size_t kMaxStep = 61;
  std::expected<ingest::ParsedLog, ingest::ParseError> whole = ingest::parse_log(bytes, options);
  check_parse_result(whole, options);
  const std::size_t step = 1 + bytes.size() % kMaxStep;
  ingest::MemorySource source(bytes, step);
  const std::expected<ingest::ParsedLog, ingest::ParseError> streamed = ingest::parse_log(source, options, step);
  check_parse_result(streamed, options);
  check(whole.has_value() == streamed.has_value(), "the streamed parse accepts what the in-memory parse accepts");
  if (whole) {
    check(whole->samples == streamed->samples, "the streamed parse reads the same samples");
    check(whole->unit == streamed->unit, "the streamed parse reads the same unit");
  }
  return whole;
}

}  // namespace swinglab::fuzz
