// Uploads every file of the hostile-input corpus (test/hostile) to one real
// swinglab server, raw and as multipart, and checks each answer: a problem
// document with the right status and location, or a 201 for valid files; the
// server alive after each; the archive unchanged by every refusal.
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <boost/asio/buffer.hpp>
#include <boost/beast/http.hpp>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "ingest/parse.hpp"
#include "simulation/presets.hpp"
#include "simulation/simulator.hpp"
#include "test/hostile/hostile_corpus.hpp"

namespace swinglab::server {
namespace {

namespace fs = std::filesystem;
namespace http = boost::beast::http;
using nlohmann::json;
using hostile::Entry;
using hostile::Location;

// A hang fails the file rather than blocking ctest; parsing any corpus file
// takes milliseconds, the 30 MB inputs well under a second.
constexpr std::chrono::seconds kRequestTimeout{20};
// The issue asks refusals to cap what they quote from the input.
constexpr std::size_t kMaxProblemBytes = 16U * 1024U;
// Issue 9: peak memory for any upload stays under 4x the body limit.
constexpr std::size_t kDefaultBodyLimit = 64U * 1024U * 1024U + 64U * 1024U;

struct Reply {
  int status = 0;  // 0: no answer (see error)
  std::string error;
  std::map<std::string, std::string> headers;  // lower-case names
  std::string body;
};

// One request on a fresh loopback connection, with a deadline for the whole exchange.
Reply http_exchange(unsigned short port, const std::string& request) {
  Reply reply;
  const auto deadline = std::chrono::steady_clock::now() + kRequestTimeout;
  const auto remaining_ms = [&] {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    return static_cast<int>(std::max<long long>(0, left.count()));
  };
  const int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) {
    reply.error = "socket failed";
    return reply;
  }
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(port);
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (connect(fd, reinterpret_cast<const sockaddr*>(&address), sizeof address) != 0) {
    close(fd);
    reply.error = "connection refused";
    return reply;
  }
  fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) | O_NONBLOCK);
  // The server may answer (413, 422) and close before the body is sent: a
  // failed send is not an error as long as an answer can be read.
  std::size_t sent = 0;
  while (sent < request.size()) {
    pollfd waiting{fd, POLLOUT, 0};
    if (poll(&waiting, 1, remaining_ms()) <= 0) break;
    const ssize_t n = send(fd, request.data() + sent, request.size() - sent, MSG_NOSIGNAL);
    if (n < 0 && (errno == EAGAIN || errno == EINTR)) continue;
    if (n <= 0) break;
    sent += static_cast<std::size_t>(n);
  }
  http::response_parser<http::string_body> parser;
  parser.body_limit(64U * 1024U * 1024U);
  parser.eager(true);
  std::string pending;
  char buffer[65536];
  boost::beast::error_code ec;
  while (!parser.is_done()) {
    if (!pending.empty()) {
      const std::size_t used = parser.put(boost::asio::buffer(pending), ec);
      pending.erase(0, used);
      if (ec == http::error::need_more) {
        ec = {};
      } else if (ec) {
        break;
      }
      if (parser.is_done()) break;
      if (used > 0) continue;
    }
    pollfd waiting{fd, POLLIN, 0};
    const int ready = poll(&waiting, 1, remaining_ms());
    if (ready == 0) {
      reply.error = "no answer within " + std::to_string(kRequestTimeout.count()) + " s";
      break;
    }
    const ssize_t n = recv(fd, buffer, sizeof buffer, 0);
    if (n < 0 && (errno == EAGAIN || errno == EINTR)) continue;
    if (n <= 0) {
      // Beast's put_eof completes an untouched parser as a default 200.
      if (parser.got_some()) {
        parser.put_eof(ec);
      } else {
        reply.error = "connection closed without an answer";
      }
      break;
    }
    pending.append(buffer, static_cast<std::size_t>(n));
  }
  close(fd);
  if (!reply.error.empty()) return reply;
  if (ec || !parser.is_done()) {
    if (reply.error.empty()) reply.error = ec ? "bad answer: " + ec.message() : "connection closed without an answer";
    return reply;
  }
  reply.status = static_cast<int>(parser.get().result_int());
  for (const auto& field : parser.get()) {
    std::string name(field.name_string());
    std::transform(name.begin(), name.end(), name.begin(), [](unsigned char c) { return std::tolower(c); });
    reply.headers[name] = std::string(field.value());
  }
  reply.body = parser.get().body();
  return reply;
}

std::string request_text(const std::string& method, const std::string& target, const std::string& content_type,
                         const std::string& body) {
  std::string text = method + " " + target + " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n";
  if (!content_type.empty()) text += "Content-Type: " + content_type + "\r\n";
  if (method != "GET") text += "Content-Length: " + std::to_string(body.size()) + "\r\n";
  return text + "\r\n" + body;
}

// The real executable on a free loopback port; restartable on the same database.
class Server {
 public:
  explicit Server(fs::path db) : db_(std::move(db)) { start(); }
  ~Server() { stop(); }

  void start() {
    int out[2];
    if (pipe(out) != 0) throw std::runtime_error("pipe failed");
    std::vector<std::string> args = {SWINGLAB_EXECUTABLE, "serve", "--port", "0", "--db", db_.string()};
    pid_ = fork();
    if (pid_ == 0) {
      dup2(out[1], STDOUT_FILENO);
      const int log = open((db_.string() + ".log").c_str(), O_WRONLY | O_CREAT | O_APPEND, 0600);
      if (log >= 0) dup2(log, STDERR_FILENO);
      close(out[0]);
      std::vector<char*> argv;
      for (std::string& arg : args) argv.push_back(arg.data());
      argv.push_back(nullptr);
      execv(argv[0], argv.data());
      _exit(127);
    }
    close(out[1]);
    FILE* stdout_of_server = fdopen(out[0], "r");
    char line[256];
    const std::string prefix = "listening on http://127.0.0.1:";
    port_ = 0;
    while (std::fgets(line, sizeof line, stdout_of_server) != nullptr) {
      const std::string text(line);
      if (text.starts_with(prefix)) {
        port_ = static_cast<unsigned short>(std::stoi(text.substr(prefix.size())));
        break;
      }
    }
    // Keep the pipe open (the server prints nothing more); closed on stop.
    stdout_ = stdout_of_server;
    if (port_ == 0) throw std::runtime_error("server did not report its port");
  }

  void stop() {
    if (pid_ > 0) {
      kill(pid_, SIGTERM);
      int status = 0;
      waitpid(pid_, &status, 0);
    }
    pid_ = -1;
    if (stdout_ != nullptr) std::fclose(stdout_);
    stdout_ = nullptr;
  }

  // Empty while the process runs; else how it ended ("killed by signal 11").
  std::string ended() {
    if (pid_ <= 0) return "not running";
    int status = 0;
    if (waitpid(pid_, &status, WNOHANG) != pid_) return {};
    pid_ = -1;
    if (WIFSIGNALED(status)) return "killed by signal " + std::to_string(WTERMSIG(status));
    return "exited with status " + std::to_string(WEXITSTATUS(status));
  }

  // After a crash or a hang: a fresh process on the same database.
  void restart() {
    if (pid_ > 0) {
      kill(pid_, SIGKILL);
      int status = 0;
      waitpid(pid_, &status, 0);
      pid_ = -1;
    }
    if (stdout_ != nullptr) std::fclose(stdout_);
    stdout_ = nullptr;
    start();
  }

  Reply send(const std::string& method, const std::string& target, const std::string& content_type = {},
             const std::string& body = {}) const {
    return http_exchange(port_, request_text(method, target, content_type, body));
  }

  // Notes the running process's peak resident memory (VmHWM).
  void record_peak() {
    if (pid_ <= 0) return;
    std::ifstream status("/proc/" + std::to_string(pid_) + "/status");
    std::string key;
    while (status >> key) {
      if (key == "VmHWM:") {
        std::size_t kilobytes = 0;
        status >> kilobytes;
        peak_ = std::max(peak_, kilobytes * 1024U);
        return;
      }
      std::getline(status, key);
    }
  }
  // The largest peak recorded over every process started; 0 if none was read.
  std::size_t peak_memory() const { return peak_; }

  // Waits a little for a process that stopped answering to end; empty if it still runs.
  std::string wait_for_end() {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(2);
    std::string ended_how = ended();
    while (ended_how.empty() && std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      ended_how = ended();
    }
    return ended_how;
  }

 private:
  fs::path db_;
  pid_t pid_ = -1;
  FILE* stdout_ = nullptr;
  unsigned short port_ = 0;
  std::size_t peak_ = 0;
};

std::string multipart_body(const std::string& boundary, const std::string& file_name, const std::string& content_type,
                           const std::string& bytes) {
  return "--" + boundary + "\r\nContent-Disposition: form-data; name=\"file\"; filename=\"" + file_name +
         "\"\r\nContent-Type: " + content_type + "\r\n\r\n" + bytes + "\r\n--" + boundary +
         "\r\nContent-Disposition: form-data; name=\"notes\"\r\n\r\nhostile corpus\r\n--" + boundary + "--\r\n";
}

// A boundary that does not occur in the bytes (the corpus holds some dashes).
std::string boundary_for(const std::string& bytes) {
  std::string boundary = "swinglab-hostile-boundary";
  while (bytes.find(boundary) != std::string::npos) boundary += "-x";
  return boundary;
}

std::string safe_name(const std::string& file) {
  std::string name = fs::path(file).filename().string();
  for (char& c : name) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '.' && c != '_' && c != '-') c = '_';
  }
  return name;
}

std::string describe(const Location& location) {
  if (location.kind == Location::Kind::Any) return "any";
  if (location.low == location.high) return std::to_string(location.low);
  return "[" + std::to_string(location.low) + ", " + std::to_string(location.high) + "]";
}

// Failures of one answer against its entry, empty when it is right.
std::vector<std::string> check_refusal(const Entry& entry, const Reply& reply) {
  std::vector<std::string> problems;
  if (std::find(entry.statuses.begin(), entry.statuses.end(), reply.status) == entry.statuses.end()) {
    problems.push_back("status " + std::to_string(reply.status) + ", expected one of " +
                       json(entry.statuses).dump() + ": " + reply.body.substr(0, 300));
  }
  const auto type = reply.headers.find("content-type");
  if (type == reply.headers.end() || type->second != "application/problem+json") {
    problems.push_back("Content-Type \"" + (type == reply.headers.end() ? std::string() : type->second) +
                       "\", expected application/problem+json");
  }
  if (reply.body.size() > kMaxProblemBytes) {
    problems.push_back("problem document of " + std::to_string(reply.body.size()) + " bytes quotes too much input");
  }
  const json body = json::parse(reply.body, nullptr, false);
  if (body.is_discarded() || !body.is_object()) {
    problems.push_back("body is not a JSON object");
    return problems;
  }
  if (!body.contains("status") || body.at("status") != reply.status) {
    problems.push_back("body status " + (body.contains("status") ? body.at("status").dump() : "missing") +
                       " differs from HTTP " + std::to_string(reply.status));
  }
  if (reply.status != 422) return problems;
  if (!body.contains("errors") || !body.at("errors").is_array() || body.at("errors").empty() ||
      !body.at("errors").at(0).is_object() || !body.at("errors").at(0).contains("line") ||
      !body.at("errors").at(0).contains("column")) {
    problems.push_back("422 without errors[0].line and errors[0].column");
    return problems;
  }
  const json& error = body.at("errors").at(0);
  const auto check = [&](const char* name, const Location& expected) {
    if (expected.kind == Location::Kind::None) return;
    const json& value = error.at(name);
    if (!value.is_number_integer() || value.get<long long>() < 1) {
      problems.push_back(std::string(name) + " is " + value.dump() + ", expected " + describe(expected) + " (" +
                         error.value("message", std::string()).substr(0, 200) + ")");
      return;
    }
    const long long got = value.get<long long>();
    if (expected.kind == Location::Kind::Exact && (got < expected.low || got > expected.high)) {
      problems.push_back(std::string(name) + " is " + std::to_string(got) + ", expected " + describe(expected) + " (" +
                         error.value("message", std::string()).substr(0, 200) + ")");
    }
  };
  check("line", entry.line);
  check("column", entry.column);
  return problems;
}

std::vector<std::string> check_accepted(const Entry& entry, const Reply& reply) {
  std::vector<std::string> problems;
  const json body = json::parse(reply.body, nullptr, false);
  if (body.is_discarded() || !body.contains("log")) return {"201 without a log: " + reply.body.substr(0, 200)};
  const json& log = body.at("log");
  if (entry.samples && log.value("sample_count", -1) != *entry.samples) {
    problems.push_back("stored " + log.value("sample_count", json()).dump() + " samples, expected " +
                       std::to_string(*entry.samples));
  }
  if (!entry.channels.empty()) {
    std::vector<std::string> channels = log.value("channels", std::vector<std::string>{});
    std::sort(channels.begin(), channels.end());
    if (channels != entry.channels) {
      problems.push_back("stored channels " + json(channels).dump() + ", expected " + json(entry.channels).dump());
    }
  }
  return problems;
}

std::string preset_csv(std::string_view name, std::uint64_t seed) {
  std::expected<simulation::SwingSpec, simulation::SimulationError> spec = simulation::preset(name);
  if (!spec) throw std::runtime_error(spec.error().message);
  spec->sample_count = 360;
  std::expected<simulation::SimulatedLog, simulation::SimulationError> log = simulation::simulate(*spec, seed);
  if (!log) throw std::runtime_error(log.error().message);
  return ingest::write_csv(log->table, "counts");
}

class HostileUpload : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("swinglab-hostile-" + std::to_string(getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Uploads every entry raw and as multipart and checks each answer. Returns
  // the ids of the logs stored; restarts the server after a crash or hang.
  std::set<std::int64_t> upload_all(Server& server, const std::vector<Entry>& entries) {
    std::set<std::int64_t> stored;
    std::size_t failed_files = 0;
    for (const Entry& entry : entries) {
      const std::string bytes = hostile::read_bytes(entry.path);
      const std::string name = safe_name(entry.file);
      std::vector<std::string> problems;
      std::optional<std::int64_t> raw_id;
      int raw_status = 0;
      for (const char* form_name : {"raw", "multipart"}) {
        const std::string form(form_name);
        Reply reply;
        if (form == "raw") {
          reply = server.send("POST", "/api/v1/logs?file_name=" + name, entry.content_type, bytes);
        } else {
          const std::string boundary = boundary_for(bytes);
          reply = server.send("POST", "/api/v1/logs", "multipart/form-data; boundary=" + boundary,
                              multipart_body(boundary, name, entry.content_type, bytes));
        }
        const auto note = [&](const std::string& problem) { problems.push_back(form + ": " + problem); };
        if (reply.status == 0) {
          note(reply.error);
        } else if (reply.status == 201 || reply.status == 200) {
          const json body = json::parse(reply.body, nullptr, false);
          const std::int64_t id = body.is_discarded() ? 0 : body.at("log").value("id", std::int64_t{0});
          if (entry.expect == "refuse") {
            note("stored as log " + std::to_string(id) + " (" + std::to_string(reply.status) +
                 "), expected a refusal " + json(entry.statuses).dump());
          }
          if (form == "raw") {
            if (reply.status != 201) note("first upload answered " + std::to_string(reply.status) + ", not 201");
            for (const std::string& problem : check_accepted(entry, reply)) note(problem);
            raw_id = id;
          } else if (raw_id && (reply.status != 200 || id != *raw_id)) {
            note("same bytes again answered " + std::to_string(reply.status) + " log " + std::to_string(id) +
                 ", expected 200 with log " + std::to_string(*raw_id));
          } else if (!raw_id) {
            note("accepted as multipart (log " + std::to_string(id) + ") but refused raw (" +
                 std::to_string(raw_status) + ")");
          }
          if (id > 0) stored.insert(id);
        } else {
          if (entry.expect == "accept") note("valid file refused: " + reply.body.substr(0, 300));
          if (entry.expect != "accept") {
            for (const std::string& problem : check_refusal(entry, reply)) note(problem);
          }
          if (form == "raw") raw_status = reply.status;
          if (form == "multipart" && raw_id) note("stored raw but refused as multipart (" + std::to_string(reply.status) + ")");
          if (form == "multipart" && !raw_id && raw_status != 0 && reply.status != raw_status) {
            note("status " + std::to_string(reply.status) + " as multipart, " + std::to_string(raw_status) + " raw");
          }
        }
        // The server must survive every file: the process runs and answers.
        server.record_peak();
        std::string ended = server.ended();
        const Reply health = ended.empty() ? server.send("GET", "/healthz") : Reply{};
        if (ended.empty() && health.status != 200) ended = server.wait_for_end();
        if (!ended.empty() || health.status != 200) {
          note("server " + (ended.empty() ? "not healthy (healthz " + std::to_string(health.status) + " " +
                                                health.error + ")"
                                          : ended));
          server.restart();
        }
      }
      if (!problems.empty()) {
        ++failed_files;
        std::string text;
        for (const std::string& problem : problems) text += "\n  " + problem;
        ADD_FAILURE() << entry.file << " [" << entry.family << ", expect " << entry.expect << "]:" << text;
      }
    }
    std::printf("hostile uploads: %zu of %zu files answered as the corpus README says\n",
                entries.size() - failed_files, entries.size());
    return stored;
  }

  fs::path dir_;
};

json list_logs(const Server& server) {
  const Reply reply = server.send("GET", "/api/v1/logs?limit=1000&sort=id&order=asc");
  if (reply.status != 200) throw std::runtime_error("list failed: " + std::to_string(reply.status) + reply.error);
  return json::parse(reply.body);
}

// The archive after the uploads: what it held before plus exactly the logs
// the server acknowledged, the old ones untouched.
void expect_archive(const json& before, const json& after, const std::set<std::int64_t>& stored) {
  EXPECT_EQ(after.at("total").get<std::int64_t>(),
            before.at("total").get<std::int64_t>() + static_cast<std::int64_t>(stored.size()));
  // What is stored of a log; its analysis outcome may move on meanwhile (queued, then done).
  const auto stored_part = [](json log) {
    log.erase("analysis");
    return log;
  };
  json kept = json::array();
  json was = json::array();
  std::set<std::int64_t> found;
  for (const json& log : after.at("items")) {
    const std::int64_t id = log.at("id").get<std::int64_t>();
    if (stored.count(id) != 0) {
      found.insert(id);
    } else {
      kept.push_back(stored_part(log));
    }
  }
  for (const json& log : before.at("items")) was.push_back(stored_part(log));
  EXPECT_EQ(kept, was) << "a refused upload changed the archive";
  EXPECT_EQ(found, stored) << "an acknowledged upload is missing from the archive";
}

TEST_F(HostileUpload, EveryCorpusFileIsRefusedCleanlyOrStored) {
  const std::vector<Entry> entries = hostile::load_manifest();
  // The manifest and the folders agree, and the corpus is the size the issue asks for.
  std::set<std::string> listed;
  for (const Entry& entry : entries) listed.insert(entry.file);
  std::set<std::string> on_disk;
  for (const char* folder : {"delimited", "json", "nmea", "binary"}) {
    for (const fs::directory_entry& file : fs::directory_iterator(hostile::corpus_dir() / folder)) {
      on_disk.insert(std::string(folder) + "/" + file.path().filename().string());
    }
  }
  EXPECT_EQ(listed, on_disk) << "run test/hostile/generate.py";
  EXPECT_GE(entries.size(), 200U);

  Server server(dir_ / "swinglab.db");
  // Two ordinary logs first, so that "unchanged" is about something.
  for (std::uint64_t seed : {1U, 2U}) {
    const Reply created = server.send("POST", "/api/v1/logs?case_label=original", "text/csv",
                                      preset_csv(seed == 1 ? "original" : "hard1", seed));
    ASSERT_EQ(created.status, 201) << created.body;
  }
  const json before = list_logs(server);
  ASSERT_EQ(before.at("total"), 2);

  const std::set<std::int64_t> stored = upload_all(server, entries);
  expect_archive(before, list_logs(server), stored);
  std::size_t valid = 0;
  for (const Entry& entry : entries) valid += entry.expect == "accept" ? 1U : 0U;
  EXPECT_GE(stored.size(), valid);
  EXPECT_EQ(server.send("GET", "/healthz").status, 200);
}

TEST_F(HostileUpload, BigInputsAreRefusedOrStoredWithinTheMemoryBound) {
  const std::vector<Entry> entries = hostile::write_big_inputs(dir_);
  Server server(dir_ / "swinglab.db");
  const json before = list_logs(server);
  const std::set<std::int64_t> stored = upload_all(server, entries);
  expect_archive(before, list_logs(server), stored);
  const std::size_t peak = server.peak_memory();
  EXPECT_GT(peak, 0U);
#if !defined(__SANITIZE_ADDRESS__)
  // AddressSanitizer's shadow memory and quarantine inflate the resident set;
  // the bound is checked by the plain build.
  EXPECT_LT(peak, 4U * kDefaultBodyLimit) << "peak resident memory " << peak / (1024U * 1024U) << " MiB";
#endif
}

}  // namespace
}  // namespace swinglab::server
