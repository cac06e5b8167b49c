// Fuzzes parse_log with the format forced to Json: JSON logs (rows or columns, with metadata).
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "fuzz/check.hpp"
#include "ingest/parse.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace swinglab;
  ingest::ParseOptions options;
  options.format = ingest::LogFormat::Json;
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  fuzz::check_parse(bytes, options);
  return 0;
}
