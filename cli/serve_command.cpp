// `swinglab serve`: flags and environment variables for the HTTP server.
#include "cli/commands.hpp"
#include "cli/cli_support.hpp"

#include <CLI/CLI.hpp>

#include <memory>

#include "server/config.hpp"
#include "server/serve.hpp"

namespace swinglab::cli {

void add_serve_command(CLI::App& app) {
  auto config = std::make_shared<server::ServerConfig>();
  CLI::App* serve = app.add_subcommand("serve", "Run the HTTP server and the analysis workers");
  serve->add_option("--address", config->address, "Listen address")->envname("SWINGLAB_ADDRESS")->capture_default_str();
  serve->add_option("--port", config->port, "Listen port (0 = any free port)")
      ->envname("SWINGLAB_PORT")
      ->capture_default_str();
  serve->add_option("--db", config->db_path, kDatabaseOptionHelp)->envname("SWINGLAB_DB")->capture_default_str();
  serve->add_option("--web-root", config->web_root, "Folder with the web UI")
      ->envname("SWINGLAB_WEB_ROOT")
      ->capture_default_str();
  serve->add_option("--io-threads", config->io_threads, "Threads answering HTTP requests")
      ->envname("SWINGLAB_IO_THREADS")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  serve->add_option("--handler-threads", config->handler_threads, "Threads running request handlers")
      ->envname("SWINGLAB_HANDLER_THREADS")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  serve->add_option("--workers", config->worker_threads, "Analysis worker threads")
      ->envname("SWINGLAB_WORKERS")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  auto job_lease = std::make_shared<long long>(config->job_lease.count());
  serve->add_option("--job-lease", *job_lease,
                    "Seconds a claimed job stays this server's without a renewal; after a crash another server "
                    "takes it over within about 1.5 leases")
      ->envname("SWINGLAB_JOB_LEASE")
      ->check(CLI::Range(3LL, 3600LL))
      ->capture_default_str();
  auto job_poll = std::make_shared<long long>(config->job_poll.count());
  serve->add_option("--job-poll-ms", *job_poll, "Milliseconds between an idle worker's looks for jobs queued by "
                                                "another server")
      ->envname("SWINGLAB_JOB_POLL_MS")
      ->check(CLI::Range(10LL, 60000LL))
      ->capture_default_str();
  serve->add_option("--batch-part-logs", config->batch_part_logs,
                    "Logs per part of a batch reprocess, parts that every server's workers share (0: one job; "
                    "default: " + std::to_string(server::kSharedBatchPartLogs) + " on PostgreSQL, 0 on SQLite)")
      ->envname("SWINGLAB_BATCH_PART_LOGS");
  serve->add_option("--body-limit", config->body_limit, "Largest request body in bytes (413 above)")
      ->envname("SWINGLAB_BODY_LIMIT")
      ->capture_default_str();
  serve->add_option("--spool-threshold", config->spool_threshold,
                    "Request bodies above this many bytes (and chunked ones) are spooled to a temporary file, "
                    "not held in memory")
      ->envname("SWINGLAB_SPOOL_THRESHOLD")
      ->capture_default_str();
  serve->add_option("--spool-dir", config->spool_dir, "Folder for spooled request bodies (default: $TMPDIR or /tmp)")
      ->envname("SWINGLAB_SPOOL_DIR")
      ->check(CLI::ExistingDirectory);
  serve->add_option("--header-limit", config->header_limit, "Largest request header block in bytes")
      ->envname("SWINGLAB_HEADER_LIMIT")
      ->capture_default_str();
  auto header_timeout = std::make_shared<long long>(config->header_timeout.count());
  serve->add_option("--header-timeout", *header_timeout,
                    "Seconds a new connection has to send its request headers (not renewed per byte)")
      ->envname("SWINGLAB_HEADER_TIMEOUT")
      ->check(CLI::Range(1LL, 3600LL))
      ->capture_default_str();
  auto read_timeout = std::make_shared<long long>(config->read_timeout.count());
  serve->add_option("--read-timeout", *read_timeout, "Seconds a client has to send a request body")
      ->envname("SWINGLAB_READ_TIMEOUT")
      ->check(CLI::Range(1LL, 3600LL))
      ->capture_default_str();
  auto idle_timeout = std::make_shared<long long>(config->idle_timeout.count());
  serve->add_option("--idle-timeout", *idle_timeout, "Seconds an idle keep-alive connection stays open")
      ->envname("SWINGLAB_IDLE_TIMEOUT")
      ->check(CLI::Range(1LL, 3600LL))
      ->capture_default_str();
  auto no_keep_alive = std::make_shared<bool>(false);
  serve->add_flag("--no-keep-alive", *no_keep_alive, "Close every connection after one response")
      ->envname("SWINGLAB_NO_KEEP_ALIVE");
  serve->add_option("--max-connections", config->max_connections, "Open connections; at the limit a slow one is closed, else new ones get 503")
      ->envname("SWINGLAB_MAX_CONNECTIONS")
      ->capture_default_str();
  serve->add_option("--max-connections-per-client", config->max_connections_per_client,
                    "Open connections one client address may hold before new ones get 503")
      ->envname("SWINGLAB_MAX_CONNECTIONS_PER_CLIENT")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  serve->add_option("--swing-interval-days", config->swing_interval_days,
                    "Days after its last swing when a device is due a swing again")
      ->envname("SWINGLAB_SWING_INTERVAL_DAYS")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  serve->add_option("--heading-tolerance", config->heading_tolerance_deg,
                    "Heading error after compensation (deg RMS) above which a device is due")
      ->envname("SWINGLAB_HEADING_TOLERANCE")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  serve->add_option("--cors-origin", config->cors_origins,
                    "An origin (scheme://host[:port]) whose pages may call the API; repeatable. Default: none")
      ->envname("SWINGLAB_CORS_ORIGINS")
      ->delimiter(',');
  serve->add_option("--public-url", config->public_url,
                    "The address clients reach the server at, for absolute problem type URIs "
                    "(default: http:// and the request's Host)")
      ->envname("SWINGLAB_PUBLIC_URL");
  serve->add_option("--token", config->write_token, "Bearer token required for requests that change state")
      ->envname("SWINGLAB_TOKEN");
  serve->add_option("--read-token", config->read_token, "Bearer token required for reads as well")
      ->envname("SWINGLAB_READ_TOKEN");
  serve->callback([config, header_timeout, read_timeout, idle_timeout, no_keep_alive, job_lease, job_poll] {
    config->job_lease = std::chrono::seconds(*job_lease);
    config->job_poll = std::chrono::milliseconds(*job_poll);
    config->header_timeout = std::chrono::seconds(*header_timeout);
    config->read_timeout = std::chrono::seconds(*read_timeout);
    config->idle_timeout = std::chrono::seconds(*idle_timeout);
    config->keep_alive = !*no_keep_alive;
    std::expected<void, std::string> served = server::serve(*config);
    if (!served) throw CommandFailed(served.error());
  });
}

}  // namespace swinglab::cli
