// Fuzzes the format-detecting entry parse_log (LogFormat::Auto), and checks the
// promise of write_csv: an accepted log written as canonical CSV reads back to
// the same samples and unit.
#include <cstddef>
#include <cstdint>
#include <expected>
#include <string>
#include <string_view>

#include "fuzz/check.hpp"
#include "ingest/parse.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace swinglab;
  const ingest::ParseOptions options;
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  const std::expected<ingest::ParsedLog, ingest::ParseError> parsed = fuzz::check_parse(bytes, options);
  if (!parsed) return 0;

  const std::string csv = ingest::write_csv(parsed->samples, parsed->unit);
  const std::expected<ingest::ParsedLog, ingest::ParseError> again = ingest::parse_log(csv, options);
  fuzz::check(again.has_value(), "the canonical CSV of an accepted log is accepted");
  fuzz::check(again->samples == parsed->samples, "the canonical CSV reads back to the same samples");
  fuzz::check(again->unit == parsed->unit, "the canonical CSV reads back to the same unit");
  return 0;
}
