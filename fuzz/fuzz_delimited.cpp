// Fuzzes parse_log with the format forced to Delimited: delimited text (CSV, semicolon, TSV, whitespace);
// and the rows read in runs of lines on several threads give what one thread gives, refusals included.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "fuzz/check.hpp"
#include "ingest/parse.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace swinglab;
  // Thread counts 2..8: short inputs are cut into runs of a line or two.
  constexpr std::size_t kThreadCounts = 7;
  ingest::ParseOptions options;
  options.format = ingest::LogFormat::Delimited;
  options.threads = 1;
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  const auto serial = fuzz::check_parse(bytes, options);
  ingest::ParseOptions split = options;
  split.threads = 2 + size % kThreadCounts;
  const auto parallel = ingest::parse_log(bytes, split);
  fuzz::check_parse_result(parallel, split);
  fuzz::check(serial.has_value() == parallel.has_value(), "runs on threads accept what one thread accepts");
  if (serial) {
    fuzz::check(serial->samples == parallel->samples, "runs on threads read the same samples");
    fuzz::check(serial->extra_columns.size() == parallel->extra_columns.size(), "and the same extra columns");
  } else {
    fuzz::check(serial.error().message == parallel.error().message && serial.error().line == parallel.error().line &&
                    serial.error().column == parallel.error().column,
                "runs on threads refuse with the fault one thread names");
  }
  return 0;
}
