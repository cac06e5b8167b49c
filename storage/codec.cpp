// Timestamps, hashes, sample blobs and channel lists as stored; see codec.hpp.
#include "storage/codec.hpp"

#include "storage/store.hpp"

#include <openssl/evp.h>

#include <bit>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <stdexcept>

namespace swinglab::storage {

std::string format_timestamp(std::chrono::system_clock::time_point time) {
  const auto millis = std::chrono::floor<std::chrono::milliseconds>(time);
  const auto seconds = std::chrono::floor<std::chrono::seconds>(millis);
  const std::time_t t = std::chrono::system_clock::to_time_t(seconds);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buffer[64];  // generous: the compiler cannot bound tm fields
  const auto ms = (millis - seconds).count();
  std::snprintf(buffer, sizeof buffer, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900,
                tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec, static_cast<int>(ms));
  return buffer;
}

namespace codec {

std::string now_text() { return format_timestamp(std::chrono::system_clock::now()); }

std::string lease_end(std::chrono::seconds lease) {
  return format_timestamp(std::chrono::system_clock::now() + lease);
}

bool is_timestamp(std::string_view text) {
  constexpr std::string_view kShape = "dddd-dd-ddTdd:dd:dd";
  if (text.size() != kShape.size() + 1 && text.size() != kShape.size() + 5) return false;
  for (std::size_t i = 0; i < kShape.size(); ++i) {
    const bool digit = text[i] >= '0' && text[i] <= '9';
    if (kShape[i] == 'd' ? !digit : text[i] != kShape[i]) return false;
  }
  if (text.size() == kShape.size() + 5) {
    if (text[kShape.size()] != '.') return false;
    for (std::size_t i = kShape.size() + 1; i < kShape.size() + 4; ++i) {
      if (text[i] < '0' || text[i] > '9') return false;
    }
  }
  return text.back() == 'Z';
}

std::string sha256_hex(std::string_view bytes) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int length = 0;
  if (EVP_Digest(bytes.data(), bytes.size(), digest, &length, EVP_sha256(), nullptr) != 1) {
    throw std::runtime_error("OpenSSL SHA-256 failed");
  }
  static constexpr char kHex[] = "0123456789abcdef";
  std::string hex;
  hex.reserve(2 * length);
  for (unsigned int i = 0; i < length; ++i) {
    hex.push_back(kHex[digest[i] >> 4]);
    hex.push_back(kHex[digest[i] & 0x0f]);
  }
  return hex;
}

std::string encode_doubles(const std::vector<double>& values) {
  std::string out(values.size() * sizeof(double), '\0');
  if constexpr (std::endian::native == std::endian::little) {
    if (!values.empty()) std::memcpy(out.data(), values.data(), out.size());
  } else {
    for (std::size_t i = 0; i < values.size(); ++i) {
      const std::uint64_t bits = std::byteswap(std::bit_cast<std::uint64_t>(values[i]));
      std::memcpy(out.data() + i * sizeof bits, &bits, sizeof bits);
    }
  }
  return out;
}

std::vector<double> decode_doubles(std::string_view blob) {
  std::vector<double> values(blob.size() / sizeof(double));
  if constexpr (std::endian::native == std::endian::little) {
    if (!values.empty()) std::memcpy(values.data(), blob.data(), values.size() * sizeof(double));
  } else {
    for (std::size_t i = 0; i < values.size(); ++i) {
      std::uint64_t bits = 0;
      std::memcpy(&bits, blob.data() + i * sizeof bits, sizeof bits);
      values[i] = std::bit_cast<double>(std::byteswap(bits));
    }
  }
  return values;
}

std::string join_channels(const std::vector<Channel>& channels) {
  std::string text;
  for (Channel channel : channels) {
    if (!text.empty()) text += ',';
    text += channel_name(channel);
  }
  return text;
}

std::vector<Channel> split_channels(std::string_view text) {
  std::vector<Channel> channels;
  while (!text.empty()) {
    const std::size_t comma = text.find(',');
    const std::string_view name = text.substr(0, comma);
    if (auto channel = channel_from_name(name)) channels.push_back(*channel);
    if (comma == std::string_view::npos) break;
    text.remove_prefix(comma + 1);
  }
  return channels;
}

}  // namespace codec
}  // namespace swinglab::storage
