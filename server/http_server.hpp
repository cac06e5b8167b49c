// The asynchronous Boost.Beast HTTP/1.1 server: accepts connections, reads
// requests within the configured limits, hands them to dispatch() and writes
// the responses, with one access-log line per request. Shuts down gracefully.
#pragma once

#include <cstdint>
#include <expected>
#include <memory>
#include <string>

#include <boost/asio/io_context.hpp>

#include "server/config.hpp"
#include "server/services.hpp"

namespace swinglab::server {

class HttpServer {
 public:
  // Binds and listens on config.address:config.port (0 = any free port).
  // Returns the server, or a message when the address is bad or taken.
  static std::expected<std::unique_ptr<HttpServer>, std::string> create(boost::asio::io_context& io,
                                                                        const ServerConfig& config,
                                                                        Services& services);
  ~HttpServer();
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  // The bound port (the kernel's choice when config.port was 0).
  std::uint16_t port() const;

  // Starts accepting; the io_context threads do the work.
  void start();

  // Stops accepting, closes idle connections and lets requests already being
  // read or handled finish; the io_context then runs out of work. Thread-safe.
  void shutdown();

  struct State;

 private:
  explicit HttpServer(std::shared_ptr<State> state);
  std::shared_ptr<State> state_;
};

}  // namespace swinglab::server
