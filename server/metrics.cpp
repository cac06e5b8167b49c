// Prometheus text rendering of the request metrics.
#include "server/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace swinglab::server {

void Metrics::observe(int status, double seconds) {
  if (status >= 0 && status < kStatusSlots) {
    by_status_[static_cast<std::size_t>(status)].fetch_add(1, std::memory_order_relaxed);
  }
  for (std::size_t i = 0; i < kLatencyBuckets.size(); ++i) {
    if (seconds <= kLatencyBuckets[i]) {
      bucket_counts_[i].fetch_add(1, std::memory_order_relaxed);
      break;
    }
  }
  count_.fetch_add(1, std::memory_order_relaxed);
  const double micros = std::max(0.0, seconds * 1e6);
  sum_microseconds_.fetch_add(static_cast<std::uint64_t>(std::llround(micros)), std::memory_order_relaxed);
}

std::uint64_t Metrics::requests_total() const { return count_.load(std::memory_order_relaxed); }

void Metrics::reject(Rejection reason) {
  (reason == Rejection::ConnectionLimit ? rejected_limit_ : rejected_client_).fetch_add(1, std::memory_order_relaxed);
}

void Metrics::evict() { evicted_.fetch_add(1, std::memory_order_relaxed); }

std::string Metrics::prometheus_text() const {
  std::ostringstream out;
  out << "# HELP swinglab_http_requests_total HTTP requests answered, by status code.\n"
      << "# TYPE swinglab_http_requests_total counter\n";
  for (int status = 0; status < kStatusSlots; ++status) {
    const std::uint64_t n = by_status_[static_cast<std::size_t>(status)].load(std::memory_order_relaxed);
    if (n > 0) out << "swinglab_http_requests_total{status=\"" << status << "\"} " << n << '\n';
  }
  out << "# HELP swinglab_http_request_duration_seconds Time from a complete request to its response.\n"
      << "# TYPE swinglab_http_request_duration_seconds histogram\n";
  std::uint64_t cumulative = 0;
  for (std::size_t i = 0; i < kLatencyBuckets.size(); ++i) {
    cumulative += bucket_counts_[i].load(std::memory_order_relaxed);
    out << "swinglab_http_request_duration_seconds_bucket{le=\"" << kLatencyBuckets[i] << "\"} " << cumulative
        << '\n';
  }
  const std::uint64_t count = count_.load(std::memory_order_relaxed);
  out << "swinglab_http_request_duration_seconds_bucket{le=\"+Inf\"} " << count << '\n'
      << "swinglab_http_request_duration_seconds_sum "
      << static_cast<double>(sum_microseconds_.load(std::memory_order_relaxed)) / 1e6 << '\n'
      << "swinglab_http_request_duration_seconds_count " << count << '\n'
      << "# HELP swinglab_http_connections_rejected_total Connections answered 503 unread, by the limit reached.\n"
      << "# TYPE swinglab_http_connections_rejected_total counter\n"
      << "swinglab_http_connections_rejected_total{reason=\"max_connections\"} "
      << rejected_limit_.load(std::memory_order_relaxed) << '\n'
      << "swinglab_http_connections_rejected_total{reason=\"max_connections_per_client\"} "
      << rejected_client_.load(std::memory_order_relaxed) << '\n'
      << "# HELP swinglab_http_connections_evicted_total Connections still waiting for request headers, closed to "
         "admit a new one at the connection limit.\n"
      << "# TYPE swinglab_http_connections_evicted_total counter\n"
      << "swinglab_http_connections_evicted_total " << evicted_.load(std::memory_order_relaxed) << '\n';
  return out.str();
}

}  // namespace swinglab::server
