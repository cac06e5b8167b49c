// The real swinglab executable on a free loopback port with a given database,
// and a small blocking Beast client, for tests that stop and restart a server.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace swinglab::server::test_support {

struct Reply {
  int status = 0;
  std::map<std::string, std::string> headers;
  std::string body;
  nlohmann::json parsed() const { return nlohmann::json::parse(body, nullptr, false); }
};

class ServerProcess {
 public:
  // Starts `swinglab serve --port 0 --db db extra...` and reads the port it
  // reports; stderr goes to db + ".log".
  explicit ServerProcess(const std::filesystem::path& db, std::vector<std::string> extra = {}) {
    std::vector<std::string> args = {SWINGLAB_EXECUTABLE, "serve", "--port", "0", "--db", db.string()};
    args.insert(args.end(), extra.begin(), extra.end());
    int out[2];
    if (pipe(out) != 0) throw std::runtime_error("pipe failed");
    pid_ = fork();
    if (pid_ == 0) {
      dup2(out[1], STDOUT_FILENO);
      const int log = open((db.string() + ".log").c_str(), O_WRONLY | O_CREAT | O_APPEND, 0600);
      if (log >= 0) dup2(log, STDERR_FILENO);
      close(out[0]);
      std::vector<char*> argv;
      for (std::string& arg : args) argv.push_back(arg.data());
      argv.push_back(nullptr);
      execv(argv[0], argv.data());
      _exit(127);
    }
    close(out[1]);
    stdout_ = fdopen(out[0], "r");
    char line[256];
    const std::string prefix = "listening on http://127.0.0.1:";
    while (std::fgets(line, sizeof line, stdout_) != nullptr) {
      const std::string text(line);
      if (text.starts_with(prefix)) {
        port_ = static_cast<unsigned short>(std::stoi(text.substr(prefix.size())));
        break;
      }
    }
    if (port_ == 0) ADD_FAILURE() << "server did not report its port";
  }

  ServerProcess(const ServerProcess&) = delete;
  ServerProcess& operator=(const ServerProcess&) = delete;
  ~ServerProcess() { stop(SIGTERM); }

  // Sends the signal and waits for the process; returns its wait status.
  int stop(int signal_number) {
    if (pid_ <= 0) return -1;
    kill(pid_, signal_number);
    int status = 0;
    waitpid(pid_, &status, 0);
    pid_ = -1;
    if (stdout_ != nullptr) std::fclose(stdout_);
    stdout_ = nullptr;
    return status;
  }

  Reply request(boost::beast::http::verb method, const std::string& target, std::string body = {},
                const std::string& content_type = "text/csv") const {
    namespace asio = boost::asio;
    namespace http = boost::beast::http;
    asio::io_context io;
    asio::ip::tcp::socket socket(io);
    socket.connect({asio::ip::make_address("127.0.0.1"), port_});
    http::request<http::string_body> req(method, target, 11);
    req.set(http::field::host, "127.0.0.1");
    if (!body.empty()) req.set(http::field::content_type, content_type);
    req.body() = std::move(body);
    req.prepare_payload();
    http::write(socket, req);
    boost::beast::flat_buffer buffer;
    http::response_parser<http::string_body> parser;
    parser.body_limit(kReplyLimit);
    http::read(socket, buffer, parser);
    Reply reply;
    reply.status = static_cast<int>(parser.get().result_int());
    for (const auto& field : parser.get()) {
      reply.headers[std::string(field.name_string())] = std::string(field.value());
    }
    reply.body = parser.get().body();
    return reply;
  }

  Reply get(const std::string& target) const { return request(boost::beast::http::verb::get, target); }

 private:
  // Downloads of whole logs stay far below this.
  static constexpr std::uint64_t kReplyLimit = 256U * 1024U * 1024U;

  pid_t pid_ = -1;
  FILE* stdout_ = nullptr;
  unsigned short port_ = 0;
};

}  // namespace swinglab::server::test_support
