// The samples of one rotation log, held column by column.
// Shared by ingestion (which fills it), storage (which keeps it as columnar
// blobs) and the server (which hands it to the analysis).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string_view>
#include <vector>

namespace swinglab {

// Every channel a log may carry. Angles (heading_ref, pitch, roll) are degrees;
// time is seconds; field (mx, my, mz) and acceleration (ax, ay, az) keep the
// sensor's own unit, which travels beside the table as a string. The body
// angular rate (gx, gy, gz) is in deg/s about the sensor's x, y, z axes. The
// attitude quaternion (qw, qx, qy, qz; Hamilton, scalar first) rotates body
// vectors into NED: v_ned = q v_body q*, i.e. R_ned<-body (analysis/tilt.hpp frames).
// New channels go at the end: storage keeps channels by name, and the order is
// the canonical CSV's column order.
enum class Channel : std::uint8_t { t, mx, my, mz, heading_ref, pitch, roll, ax, ay, az, gx, gy, gz, qw, qx, qy, qz };

inline constexpr std::size_t kChannelCount = 17;

// Canonical channel names, used in CSV headers, JSON keys and storage.
inline constexpr std::array<std::string_view, kChannelCount> kChannelNames = {
    "t", "mx", "my", "mz", "heading_ref", "pitch", "roll", "ax", "ay", "az", "gx", "gy", "gz", "qw", "qx", "qy", "qz"};

constexpr std::string_view channel_name(Channel channel) {
  return kChannelNames[static_cast<std::size_t>(channel)];
}

constexpr std::optional<Channel> channel_from_name(std::string_view name) {
  for (std::size_t i = 0; i < kChannelCount; ++i) {
    if (kChannelNames[i] == name) return static_cast<Channel>(i);
  }
  return std::nullopt;
}

// A channel that the log does not have is an empty vector; every present
// channel has exactly size() values.
struct SampleTable {
  std::array<std::vector<double>, kChannelCount> channels;

  std::vector<double>& operator[](Channel channel) {
    return channels[static_cast<std::size_t>(channel)];
  }
  const std::vector<double>& operator[](Channel channel) const {
    return channels[static_cast<std::size_t>(channel)];
  }
  bool has(Channel channel) const { return !(*this)[channel].empty(); }
  std::size_t size() const { return (*this)[Channel::mx].size(); }

  friend bool operator==(const SampleTable&, const SampleTable&) = default;
};

}  // namespace swinglab
