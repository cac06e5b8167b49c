// Fuzzes parse_log with the format forced to Delimited: delimited text (CSV, semicolon, TSV, whitespace).
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "fuzz/check.hpp"
#include "ingest/parse.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace swinglab;
  ingest::ParseOptions options;
  options.format = ingest::LogFormat::Delimited;
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  fuzz::check_parse(bytes, options);
  return 0;
}
