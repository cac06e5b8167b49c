// Connection-level rules of the real server: request framing (Host,
// Transfer-Encoding), slow clients and the connection limits, each checked
// with raw sockets against the swinglab executable.
#include <chrono>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "test/server/server_process.hpp"

namespace swinglab::server {
namespace {

using testing::Reply;
using testing::ServerProcess;

class HttpLimits : public testing::ServerTest {};

TEST_F(HttpLimits, Http11WithoutExactlyOneHostIsBadRequest) {
  ServerProcess server(db());
  const Reply missing = server.raw("GET /healthz HTTP/1.1\r\n\r\n");
  EXPECT_EQ(missing.status, 400);
  EXPECT_NE(missing.parsed().at("detail").get<std::string>().find("Host"), std::string::npos);
  EXPECT_EQ(server.raw("GET /healthz HTTP/1.1\r\nHost: a\r\nHost: b\r\n\r\n").status, 400);
  // HTTP/1.0 predates Host; it stays allowed.
  EXPECT_EQ(server.raw("GET /healthz HTTP/1.0\r\n\r\n").status, 200);
  EXPECT_EQ(server.raw("GET /healthz HTTP/1.1\r\nHost: a\r\n\r\n").status, 200);
}

TEST_F(HttpLimits, UnknownTransferCodingIsNotImplemented) {
  ServerProcess server(db());
  for (const std::string coding : {"xchunked", "gzip, chunked", "identity"}) {
    const Reply reply = server.raw("POST /api/v1/reprocess HTTP/1.1\r\nHost: h\r\nTransfer-Encoding: " + coding +
                                   "\r\n\r\n2\r\n{}\r\n0\r\n\r\n");
    EXPECT_EQ(reply.status, 501) << coding;
    EXPECT_EQ(reply.parsed().at("type"), "http://h/docs/problems#not-implemented") << coding;
  }
  EXPECT_EQ(server.raw("POST /api/v1/reprocess HTTP/1.1\r\nHost: h\r\nTransfer-Encoding: chunked, chunked\r\n\r\n"
                       "2\r\n{}\r\n0\r\n\r\n")
                .status,
            400);
  // Nothing was read as an empty body and queued.
  EXPECT_EQ(server.get("/api/v1/jobs").parsed().at("total"), 0);
  const Reply chunked =
      server.raw("POST /api/v1/reprocess HTTP/1.1\r\nHost: h\r\nTransfer-Encoding: chunked\r\n\r\n2\r\n{}\r\n0\r\n\r\n");
  EXPECT_EQ(chunked.status, 202) << chunked.body;
}

// A client that has sent part of its request line and then goes quiet (or
// trickles a byte at a time).
testing::beast::tcp_stream slow_client(unsigned short port, const std::string& source) {
  testing::beast::tcp_stream stream = testing::connect_to(port, source);
  testing::asio::write(stream, testing::asio::buffer(std::string("GET /healthz HTTP/1.1\r\nHo")));
  return stream;
}

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

TEST_F(HttpLimits, SlowClientsCannotLockOutANormalClient) {
  constexpr int kMaxConnections = 16;
  constexpr int kPerClient = 8;
  ServerProcess server(db(), {"--max-connections", std::to_string(kMaxConnections), "--max-connections-per-client",
                              std::to_string(kPerClient), "--header-timeout", "30"});
  std::vector<testing::beast::tcp_stream> slow;
  for (int i = 0; i < kPerClient; ++i) slow.push_back(slow_client(server.port(), "127.0.0.2"));
  // One address cannot take more than its share.
  const Reply over_share = server.raw("GET /healthz HTTP/1.1\r\nHost: h\r\n\r\n", "127.0.0.2");
  EXPECT_EQ(over_share.status, 503);
  EXPECT_EQ(over_share.header("Retry-After"), "1");
  for (int i = 0; i < kMaxConnections - kPerClient; ++i) slow.push_back(slow_client(server.port(), "127.0.0.3"));
  // Every slot is held; once the slow ones have waited past the eviction
  // threshold, a normal client (and a health probe) still gets through.
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  for (const char* target : {"/healthz", "/api/v1/logs"}) {
    const auto start = std::chrono::steady_clock::now();
    const Reply normal = server.get(target);
    EXPECT_EQ(normal.status, 200) << target << ": " << normal.body;
    EXPECT_LT(seconds_since(start), 1.0) << target;
  }
  const std::string metrics = server.get("/metrics").body;
  EXPECT_NE(metrics.find("swinglab_http_connections_rejected_total{reason=\"max_connections_per_client\"} 1"),
            std::string::npos)
      << metrics;
  EXPECT_NE(metrics.find("swinglab_http_requests_total{status=\"503\"} 1"), std::string::npos) << metrics;
  EXPECT_EQ(metrics.find("swinglab_http_connections_evicted_total 0"), std::string::npos) << metrics;
  const std::string log = server.log_text_with("max_connections_per_client");
  EXPECT_NE(log.find("- - 503 "), std::string::npos) << log;
  EXPECT_NE(log.find("max_connections_per_client"), std::string::npos) << log;
}

TEST_F(HttpLimits, HeaderDeadlineIsNotRenewedByTricklingBytes) {
  constexpr int kHeaderTimeout = 2;
  ServerProcess server(db(), {"--header-timeout", std::to_string(kHeaderTimeout)});
  testing::beast::tcp_stream stream = slow_client(server.port(), "127.0.0.1");
  const auto start = std::chrono::steady_clock::now();
  testing::beast::error_code ec;
  // One header byte every 200 ms until the server hangs up (a write then
  // fails) or well past the deadline.
  while (!ec && seconds_since(start) < 4.0 * kHeaderTimeout) {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    testing::asio::write(stream.socket(), testing::asio::buffer(std::string("x")), ec);
  }
  EXPECT_TRUE(ec) << "the trickling client was never dropped";
  EXPECT_LT(seconds_since(start), kHeaderTimeout + 1.5);
  EXPECT_EQ(server.get("/healthz").status, 200);
}

}  // namespace
}  // namespace swinglab::server
