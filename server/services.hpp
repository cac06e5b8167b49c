// What handlers may use: the archive, the configuration, the metrics and a way
// to wake the job workers. Owned by the serve wiring; tests build their own.
#pragma once

#include <functional>

#include "server/config.hpp"
#include "server/http_cache.hpp"
#include "server/metrics.hpp"
#include "storage/store.hpp"

namespace swinglab::server {

struct Services {
  storage::Store& store;
  const ServerConfig& config;
  Metrics& metrics;
  // Called after a job is queued so an idle worker picks it up at once;
  // empty when no job engine runs (dispatch-level tests).
  std::function<void()> wake_workers;
  // Serialised and compressed GET bodies; none in tests that do not set it.
  ResponseCache* response_cache = nullptr;
  // Whether routes' quick handlers run on the I/O threads: a read of an
  // embedded SQLite archive takes microseconds, while one of a network
  // database is a round trip that would hold up every connection of the
  // thread, so serve turns this on for SQLite only.
  bool quick_reads = false;
};

}  // namespace swinglab::server
