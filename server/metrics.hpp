// Request counters and a latency histogram for GET /metrics (Prometheus text).
// Updated from every io and handler thread, so the counters are atomics.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <string>

namespace swinglab::server {

class Metrics {
 public:
  // Upper bounds in seconds: API reads take about a millisecond, uploads of a
  // large log up to seconds; the buckets span both.
  static constexpr std::array<double, 10> kLatencyBuckets = {0.001, 0.0025, 0.005, 0.01, 0.025,
                                                             0.05,  0.1,    0.25,  1.0,  5.0};

  // Counts one finished request with its status and duration.
  void observe(int status, double seconds);

  // The request metrics in Prometheus text exposition format (no trailing
  // job/log gauges: the /metrics handler adds those from the database).
  std::string prometheus_text() const;

  std::uint64_t requests_total() const;

  // Why a connection was answered 503 before any request was read.
  enum class Rejection { ConnectionLimit, ClientLimit };
  // Counts one such connection (the 503 itself is counted by observe()).
  void reject(Rejection reason);
  // Counts one connection closed to make room for a new one.
  void evict();

 private:
  static constexpr int kStatusSlots = 600;  // status codes 0..599
  std::array<std::atomic<std::uint64_t>, kStatusSlots> by_status_{};
  std::array<std::atomic<std::uint64_t>, kLatencyBuckets.size()> bucket_counts_{};
  std::atomic<std::uint64_t> count_{0};
  std::atomic<std::uint64_t> sum_microseconds_{0};
  std::atomic<std::uint64_t> rejected_limit_{0};
  std::atomic<std::uint64_t> rejected_client_{0};
  std::atomic<std::uint64_t> evicted_{0};
};

}  // namespace swinglab::server
