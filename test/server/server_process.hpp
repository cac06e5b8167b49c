// Test helper: starts the real swinglab executable on a free loopback port with
// a temporary database, and talks to it over real sockets, either with a
// well-formed request or with raw bytes exactly as a hostile client sends them.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <stdexcept>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace swinglab::server::testing {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;

// Long enough for a loaded test machine, short enough that a hung server
// fails the test instead of stalling the suite.
constexpr std::chrono::seconds kReplyDeadline{20};

struct Reply {
  int status = 0;  // 0 when the server closed or reset without answering
  std::map<std::string, std::string> headers;
  std::string body;
  nlohmann::json parsed() const { return nlohmann::json::parse(body, nullptr, false); }
  std::string header(const std::string& name) const {
    const auto it = headers.find(name);
    return it == headers.end() ? std::string{} : it->second;
  }
};

// Reads one response from `stream`; status 0 when there is none.
inline Reply read_reply(beast::tcp_stream& stream, beast::flat_buffer& buffer) {
  Reply reply;
  http::response_parser<http::string_body> parser;
  // Downloads of whole logs stay far below this.
  parser.body_limit(256U * 1024U * 1024U);
  beast::error_code ec;
  stream.expires_after(kReplyDeadline);
  http::read(stream, buffer, parser, ec);
  if (ec) return reply;
  reply.status = static_cast<int>(parser.get().result_int());
  for (const auto& field : parser.get()) reply.headers[std::string(field.name_string())] = std::string(field.value());
  reply.body = parser.get().body();
  return reply;
}

// A connection from `source` (any 127.0.0.0/8 address reaches the server on
// 127.0.0.1, so tests can play several clients).
inline beast::tcp_stream connect_to(unsigned short port, const std::string& source = "127.0.0.1") {
  // Blocking sockets never run the context; one for the whole test binary.
  static asio::io_context io;
  asio::ip::tcp::socket socket(io);
  socket.open(asio::ip::tcp::v4());
  socket.bind({asio::ip::make_address(source), 0});
  socket.connect({asio::ip::make_address("127.0.0.1"), port});
  return beast::tcp_stream(std::move(socket));
}

class ServerProcess {
 public:
  // db: a SQLite file or a PostgreSQL URL; the server's stderr goes to log
  // (default: beside the file, db + ".log").
  explicit ServerProcess(const std::filesystem::path& db, std::vector<std::string> extra = {},
                         const std::optional<std::filesystem::path>& log_file = std::nullopt)
      : log_(log_file ? log_file->string() : db.string() + ".log") {
    std::vector<std::string> args = {SWINGLAB_EXECUTABLE, "serve", "--port", "0", "--db", db.string()};
    args.insert(args.end(), extra.begin(), extra.end());
    int out[2];
    if (pipe(out) != 0) throw std::runtime_error("pipe failed");
    pid_ = fork();
    if (pid_ == 0) {
      dup2(out[1], STDOUT_FILENO);
      const int log = open(log_.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0600);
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

  ~ServerProcess() { stop(SIGTERM); }
  ServerProcess(const ServerProcess&) = delete;
  ServerProcess& operator=(const ServerProcess&) = delete;

  unsigned short port() const { return port_; }

  // True while the process has not exited.
  bool alive() const {
    int status = 0;
    return pid_ > 0 && waitpid(pid_, &status, WNOHANG) == 0;
  }

  // Sends the signal and waits for the process; returns its exit status.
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

  // The server's stderr so far (access log and error lines).
  std::string log_text() const {
    std::FILE* file = std::fopen(log_.c_str(), "r");
    if (file == nullptr) return {};
    std::string text;
    char chunk[4096];
    std::size_t n = 0;
    while ((n = std::fread(chunk, 1, sizeof chunk, file)) > 0) text.append(chunk, n);
    std::fclose(file);
    return text;
  }

  // The log once it holds `needle`, or as it is after `timeout`: a request's
  // access line is written by a server thread after its response has gone.
  std::string log_text_with(const std::string& needle,
                            std::chrono::milliseconds timeout = std::chrono::milliseconds(5000)) const {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    std::string text = log_text();
    while (text.find(needle) == std::string::npos && std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
      text = log_text();
    }
    return text;
  }

  // Sends `raw` as is and reads one response.
  Reply raw(const std::string& raw, const std::string& source = "127.0.0.1") const {
    beast::tcp_stream stream = connect_to(port_, source);
    beast::error_code ec;
    stream.expires_after(kReplyDeadline);
    asio::write(stream, asio::buffer(raw), ec);
    beast::flat_buffer buffer;
    return read_reply(stream, buffer);
  }

  // A well-formed HTTP/1.1 request with Host and the given extra headers.
  Reply request(http::verb method, const std::string& target, std::string body = {},
                std::vector<std::pair<std::string, std::string>> headers = {}) const {
    beast::tcp_stream stream = connect_to(port_);
    http::request<http::string_body> req(method, target, 11);
    req.set(http::field::host, "127.0.0.1:" + std::to_string(port_));
    // A log upload is CSV unless the caller says otherwise.
    if (!body.empty()) req.set(http::field::content_type, "text/csv");
    for (const auto& [name, value] : headers) req.set(name, value);
    req.body() = std::move(body);
    req.prepare_payload();
    beast::error_code ec;
    stream.expires_after(kReplyDeadline);
    http::write(stream, req, ec);
    beast::flat_buffer buffer;
    return read_reply(stream, buffer);
  }

  // The same with a Content-Type for the body.
  Reply request(http::verb method, const std::string& target, std::string body,
                const std::string& content_type) const {
    return request(method, target, std::move(body), {{"Content-Type", content_type}});
  }

  Reply get(const std::string& target) const { return request(http::verb::get, target); }

 private:
  std::string log_;
  pid_t pid_ = -1;
  FILE* stdout_ = nullptr;
  unsigned short port_ = 0;
};

// A fresh folder per test, removed afterwards.
class ServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("swinglab-" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->test_suite_name()) +
            "-" + std::to_string(getpid()) + "-" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path db() const { return dir_ / "swinglab.db"; }

  std::filesystem::path dir_;
};

}  // namespace swinglab::server::testing
