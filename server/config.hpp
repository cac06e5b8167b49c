// Settings of `swinglab serve`, each with the reason for its default. Filled
// from flags and environment by the serve command.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#ifndef SWINGLAB_DEFAULT_WEB_ROOT
#define SWINGLAB_DEFAULT_WEB_ROOT "web"
#endif

namespace swinglab::server {

// Logs per part of a shared batch: enough that a part's transactions and its
// device refresh are amortised (a few seconds of analysis), few enough that
// two servers' workers get parts to share in a batch of a thousand logs.
inline constexpr std::size_t kSharedBatchPartLogs = 128;

struct ServerConfig {
  // Loopback by default: the archive is not meant to be exposed without a token.
  std::string address = "127.0.0.1";
  // 0 asks the kernel for a free port (tests); the chosen port is printed.
  std::uint16_t port = 8080;
  std::string db_path = "./swinglab.db";
  // The built web UI; the compile definition points at the source tree's web/.
  std::string web_root = SWINGLAB_DEFAULT_WEB_ROOT;
  // Requests are short (SQLite reads, parsing); two threads keep one slow
  // upload from stalling every other client on a 2-core machine.
  int io_threads = 2;
  // Handlers (parsing an upload, comparing cases, fitting a calibration) run
  // on their own pool so a slow one never stalls the io threads that read and
  // write every other connection; four covers two cores plus SQLite waits.
  int handler_threads = 4;
  // Analysis is CPU-bound: one worker per core is the useful maximum.
  int worker_threads = 2;
  // How long a claimed job stays this server's without a renewal (renewed
  // every third of it): after a crash, another server (or the next start)
  // takes the job over within about one and a half leases.
  std::chrono::seconds job_lease{60};
  // How often an idle worker looks for jobs queued by another server.
  std::chrono::milliseconds job_poll{1000};
  // Logs per part of a batch reprocess (JobEngineOptions::batch_part_logs);
  // absent: kSharedBatchPartLogs on PostgreSQL, where several servers share
  // the work, and 0 (one job) on SQLite.
  std::optional<std::size_t> batch_part_logs;
  // Matches ingest's 64 MiB file limit, so every file the parser accepts can be
  // uploaded; a multipart envelope adds only a few hundred bytes.
  std::size_t body_limit = 64U * 1024U * 1024U + 64U * 1024U;
  // A body larger than this, or chunked with no length, is written to an
  // unlinked temporary file in spool_dir as it arrives and mapped for the
  // handler, instead of held in memory: a 3,600-sample CSV (about 300 kB) stays
  // in memory, while concurrent 64 MiB uploads cost page cache, not heap.
  std::size_t spool_threshold = 1024U * 1024U;
  // Where spooled bodies go; empty: the system's temporary folder ($TMPDIR).
  std::string spool_dir;
  // Real clients send well under 8 KiB of headers; 16 KiB leaves room for
  // cookies while bounding what a hostile client can make us buffer.
  std::size_t header_limit = 16U * 1024U;
  // Serialised analysis results and gzip forms of tagged bodies kept in
  // memory: 64 MiB holds about 500 full results (130 kB each) or the whole
  // web UI several times over, small beside the analysis workers' memory.
  std::size_t response_cache_bytes = 64U * 1024U * 1024U;
  // The request line and headers of a new connection must arrive within this
  // time, counted once from the accept (not renewed per byte). Real clients
  // send them in one packet within milliseconds; 10 s covers a poor mobile
  // link while a client that trickles header bytes frees its slot three times
  // sooner than with read_timeout.
  std::chrono::seconds header_timeout{10};
  // A request body must arrive within this time: 64 MiB takes a few seconds
  // even on a slow LAN; slower clients are dropped.
  std::chrono::seconds read_timeout{30};
  // Idle keep-alive connections are closed after this, freeing their slot.
  std::chrono::seconds idle_timeout{15};
  // Keep-alive saves a TCP handshake per chart request from the web UI.
  bool keep_alive = true;
  // Bounds sockets and buffers; at the limit, the connection that has waited
  // longest for its request headers (a slow or idle client) is closed to make
  // room, and only when none is waiting does a new connection get a 503. A
  // benchmark or a busy browser user keeps hundreds of keep-alive connections:
  // 1024 leaves headroom over wrk's 256 plus reconnects, and serve raises the
  // descriptor limit to fit it.
  std::size_t max_connections = 1024;
  // One client address may hold at most this many connections (503 above), so
  // no single client can take every slot; half of max_connections leaves the
  // other half to everyone else while still fitting a 256-connection benchmark.
  std::size_t max_connections_per_client = 512;
  // A device is due a swing when its last analysed swing is older than this:
  // compass swings are repeated yearly and after any change to the vehicle.
  double swing_interval_days = 365.0;
  // A device whose last swing leaves more heading error after compensation than
  // this is due: the seed paper's +-1 deg target.
  double heading_tolerance_deg = 1.0;
  // When non-empty, state-changing requests need "Authorization: Bearer <token>".
  std::string write_token;
  // When non-empty, reads need the read or the write token as well.
  std::string read_token;
  // Origins ("https://fleet.example.com") whose pages may call the API from a
  // browser (CORS). Empty, the default: only the server's own web UI can.
  std::vector<std::string> cors_origins;
  // The server's address as clients reach it ("https://swinglab.example.com"),
  // for the absolute problem type URIs; empty: http:// and the request's Host.
  std::string public_url;
};

}  // namespace swinglab::server
