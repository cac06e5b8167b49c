// Process wiring for the server: archive, job workers, io threads, signals.
#include "server/serve.hpp"

#include <sys/resource.h>

#include <algorithm>
#include <csignal>
#include <iostream>
#include <thread>
#include <vector>

#include <boost/asio/io_context.hpp>
#include <boost/asio/signal_set.hpp>

#include "server/http_server.hpp"
#include "server/jobs/job_engine.hpp"
#include "server/metrics.hpp"
#include "server/services.hpp"
#include "storage/store.hpp"

namespace swinglab::server {

namespace {

// Sessions catch what they expect; anything else thrown by a completion
// handler leaves io.run(). Logging it and running on costs that one
// connection, never the process.
void run_io(boost::asio::io_context& io) {
  while (true) {
    try {
      io.run();
      return;
    } catch (const std::exception& error) {
      std::cerr << "error: an io handler failed: " << error.what() << '\n';
    } catch (...) {
      std::cerr << "error: an io handler failed with a non-standard exception\n";
    }
  }
}

// Descriptors beyond the connections: the database and its WAL, the
// listening socket, stdio, and connections being rejected.
constexpr rlim_t kDescriptorsBesidesConnections = 128;

// Debian's default soft limit (1024) is below max_connections plus what the
// process needs besides; at the limit accept fails with EMFILE. Raises the
// soft limit towards the hard one and warns when even that is too low.
void fit_descriptor_limit(std::size_t max_connections) {
  rlimit limit{};
  if (getrlimit(RLIMIT_NOFILE, &limit) != 0) return;
  const rlim_t wanted = static_cast<rlim_t>(max_connections) + kDescriptorsBesidesConnections;
  if (limit.rlim_cur >= wanted) return;
  limit.rlim_cur = limit.rlim_max == RLIM_INFINITY ? wanted : std::min(wanted, limit.rlim_max);
  if (setrlimit(RLIMIT_NOFILE, &limit) != 0 || limit.rlim_cur < wanted) {
    std::cerr << "warning: the descriptor limit (" << limit.rlim_cur << ") is below max_connections + "
              << kDescriptorsBesidesConnections << "; new connections may fail\n";
  }
}

}  // namespace

std::expected<void, std::string> serve(const ServerConfig& config) {
  fit_descriptor_limit(config.max_connections);
  storage::Result<storage::Store> opened = storage::Store::open(config.db_path);
  if (!opened) return std::unexpected("cannot open database " + config.db_path + ": " + opened.error().message);
  storage::Store store = std::move(*opened);

  jobs::JobEngineOptions engine_options;
  engine_options.workers = std::max(1, config.worker_threads);
  engine_options.lease = config.job_lease;
  engine_options.poll_interval = config.job_poll;
  engine_options.lease_renewal = std::chrono::duration_cast<std::chrono::milliseconds>(config.job_lease) / 3;
  engine_options.stale_check_interval = std::chrono::duration_cast<std::chrono::milliseconds>(config.job_lease) / 2;
  engine_options.batch_part_logs =
      config.batch_part_logs.value_or(storage::is_postgres_url(config.db_path) ? kSharedBatchPartLogs : 0);
  jobs::JobEngine engine(store, engine_options);
  std::expected<storage::StaleJobRecovery, storage::StorageError> recovered = engine.start();
  if (!recovered) return std::unexpected("cannot recover the job queue: " + recovered.error().message);
  if (recovered->requeued > 0 || recovered->failed > 0) {
    std::cerr << "job queue: " << recovered->requeued << " interrupted jobs requeued, " << recovered->failed
              << " out of attempts\n";
  }

  Metrics metrics;
  ResponseCache response_cache(config.response_cache_bytes);
  Services services{store, config, metrics, [&engine] { engine.wake(); }, &response_cache,
                    !storage::is_postgres_url(config.db_path)};

  const int io_threads = std::max(1, config.io_threads);
  boost::asio::io_context io(io_threads);
  std::expected<std::unique_ptr<HttpServer>, std::string> server = HttpServer::create(io, config, services);
  if (!server) return std::unexpected(server.error());

  // A write past the file size limit (ulimit -f) fails with EFBIG instead of
  // ending the process: a spooled body is then refused, a database write fails.
  std::signal(SIGXFSZ, SIG_IGN);
  boost::asio::signal_set signals(io, SIGINT, SIGTERM);
  signals.async_wait([&](const boost::system::error_code& ec, int) {
    if (ec) return;
    std::cerr << "shutting down: finishing requests in flight\n";
    (*server)->shutdown();
  });

  (*server)->start();
  std::cout << "listening on http://" << config.address << ':' << (*server)->port() << std::endl;

  std::vector<std::thread> threads;
  for (int i = 1; i < io_threads; ++i) threads.emplace_back([&io] { run_io(io); });
  run_io(io);
  for (std::thread& thread : threads) thread.join();
  // Requests are done; running analyses finish, a running batch is requeued.
  engine.stop();
  std::cerr << "stopped\n";
  return {};
}

}  // namespace swinglab::server
