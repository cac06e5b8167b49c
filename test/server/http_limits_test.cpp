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
    EXPECT_EQ(reply.parsed().at("type"), "/problems/not-implemented") << coding;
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

}  // namespace
}  // namespace swinglab::server
