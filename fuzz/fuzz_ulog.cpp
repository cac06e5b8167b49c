// Fuzzes parse_log with the format forced to ULog: PX4 ULog binaries (.ulg).
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "fuzz/check.hpp"
#include "ingest/parse.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace swinglab;
  ingest::ParseOptions options;
  options.format = ingest::LogFormat::ULog;
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  fuzz::check_parse(bytes, options);
  // A chosen instance and a mapping take the other paths through the reader.
  options.instance = size % 3;
  options.column_mapping = {{"heading_ref", "yaw"}};
  fuzz::check_parse(bytes, options);
  return 0;
}
