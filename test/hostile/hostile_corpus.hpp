// The hostile-input corpus shared by the server and CLI tests: the manifest
// written by test/hostile/generate.py, the big inputs built at run time, and a
// child-process runner with a deadline so that a hang fails instead of blocking.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

namespace swinglab::hostile {

// Where an expected refusal must point (see test/hostile/README.md).
struct Location {
  enum class Kind { None, Any, Exact };
  Kind kind = Kind::None;
  long long low = 0;   // Exact: the accepted range [low, high]
  long long high = 0;
};

struct Entry {
  std::string file;  // relative to the corpus folder, or to the run-time folder for big inputs
  std::string family;
  std::string expect;  // "refuse", "accept" or "either"
  std::vector<int> statuses;  // accepted refusal statuses
  Location line;
  Location column;
  std::optional<std::int64_t> samples;
  std::vector<std::string> channels;  // sorted; empty = not checked
  std::string content_type;
  std::filesystem::path path;  // absolute path of the bytes
};

inline std::filesystem::path corpus_dir() { return std::filesystem::path(SWINGLAB_SOURCE_DIR) / "test" / "hostile"; }

inline std::string read_bytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open " + path.string());
  std::ostringstream bytes;
  bytes << in.rdbuf();
  return std::move(bytes).str();
}

inline void write_bytes(const std::filesystem::path& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!out) throw std::runtime_error("cannot write " + path.string());
}

inline Location location_of(const nlohmann::json& value) {
  Location location;
  if (value.is_null()) return location;
  if (value.is_string()) {
    if (value.get<std::string>() != "any") throw std::runtime_error("bad location " + value.dump());
    location.kind = Location::Kind::Any;
    return location;
  }
  location.kind = Location::Kind::Exact;
  if (value.is_array()) {
    location.low = value.at(0).get<long long>();
    location.high = value.at(1).get<long long>();
  } else {
    location.low = location.high = value.get<long long>();
  }
  return location;
}

// Every entry of manifest.json, with its absolute path.
inline std::vector<Entry> load_manifest() {
  const nlohmann::json manifest = nlohmann::json::parse(read_bytes(corpus_dir() / "manifest.json"));
  std::vector<Entry> entries;
  for (const nlohmann::json& item : manifest.at("files")) {
    Entry entry;
    entry.file = item.at("file").get<std::string>();
    entry.family = item.at("family").get<std::string>();
    entry.expect = item.at("expect").get<std::string>();
    if (!item.at("status").is_null()) entry.statuses = item.at("status").get<std::vector<int>>();
    entry.line = location_of(item.at("line"));
    entry.column = location_of(item.at("column"));
    if (!item.at("samples").is_null()) entry.samples = item.at("samples").get<std::int64_t>();
    if (!item.at("channels").is_null()) entry.channels = item.at("channels").get<std::vector<std::string>>();
    entry.content_type = item.at("content_type").get<std::string>();
    entry.path = corpus_dir() / entry.file;
    entries.push_back(std::move(entry));
  }
  return entries;
}

// The inputs too big to commit (the review flags tracked files over 2 MiB),
// written into `folder`. Same expectations format as the manifest.
inline std::vector<Entry> write_big_inputs(const std::filesystem::path& folder) {
  constexpr int kRows = 24;
  std::vector<Entry> entries;
  const auto add = [&](std::string name, const std::string& bytes, std::string expect, std::vector<int> statuses,
                       Location line, Location column, std::optional<std::int64_t> samples,
                       std::vector<std::string> channels, std::string content_type) {
    Entry entry{name, "big", std::move(expect), std::move(statuses), line, column, samples, std::move(channels),
                std::move(content_type), folder / name};
    write_bytes(entry.path, bytes);
    entries.push_back(std::move(entry));
  };
  const auto row = [](int i) {
    return std::to_string(i) + "," + std::to_string(100 + (i % 7) * 10) + "," + std::to_string(-20 + (i % 5) * 9);
  };
  const Location none;
  const Location any{Location::Kind::Any, 0, 0};
  const auto exact = [](long long low, long long high) { return Location{Location::Kind::Exact, low, high}; };
  constexpr std::size_t kTenMegabytes = 10U * 1024U * 1024U;

  // A 10 MB cell in a column that is not used: valid, or refused for its length.
  std::string text = "t,mx,my,note\n";
  for (int i = 0; i < kRows; ++i) text += row(i) + "," + (i == 3 ? std::string(kTenMegabytes, 'x') : "n") + "\n";
  add("line_10mb_text_cell.csv", text, "either", {413, 422}, exact(5, 5), none, kRows, {"mx", "my", "t"}, "text/csv");

  // A 10 MB number: far above the double range, on line 5, field 2.
  text = "t,mx,my\n";
  for (int i = 0; i < kRows; ++i) {
    text += i == 3 ? "3," + std::string(kTenMegabytes, '1') + ",7\n" : row(i) + "\n";
  }
  add("line_10mb_number.csv", text, "refuse", {413, 422}, exact(5, 5), exact(2, 2), std::nullopt, {}, "text/csv");

  // A million columns, five rows: valid, or refused for its width.
  constexpr int kColumns = 1'000'000;
  text = "t,mx,my";
  for (int c = 3; c < kColumns; ++c) text += ",c" + std::to_string(c);
  text += '\n';
  std::string zeros;
  zeros.reserve(2U * kColumns);
  for (int c = 3; c < kColumns; ++c) zeros += ",0";
  for (int i = 0; i < 5; ++i) text += row(i) + zeros + "\n";
  add("million_columns.csv", text, "either", {413, 422}, any, none, 5, {"mx", "my", "t"}, "text/csv");

  // 30 MB of [[],[],...]: samples[0] is not an object.
  constexpr std::size_t kEmptyArrays = 10'000'000;
  text.clear();
  text.reserve(3 * kEmptyArrays + 2);
  text += '[';
  for (std::size_t i = 0; i < kEmptyArrays; ++i) text += i == 0 ? "[]" : ",[]";
  text += ']';
  add("empty_arrays_30mb.json", text, "refuse", {413, 422}, exact(1, 1), exact(2, 3), std::nullopt, {},
      "application/json");

  // The deepest reproduction of the stack overflow (400 KB).
  constexpr std::size_t kDepth = 200'000;
  text = "[{\"t\":0,\"mx\":" + std::string(kDepth, '[') + std::string(kDepth, ']') + ",\"my\":1}]";
  add("deep_in_value_200000.json", text, "refuse", {413, 422}, exact(1, 1), any, std::nullopt, {},
      "application/json");
  return entries;
}

struct ChildResult {
  bool timed_out = false;
  int status = 0;  // as from waitpid
  std::string out;
  std::string err;
};

// Runs argv with stdout and stderr in files under `scratch`; kills it after `timeout`.
inline ChildResult run_child(std::vector<std::string> argv, const std::filesystem::path& scratch,
                             std::chrono::seconds timeout) {
  const std::filesystem::path out_path = scratch / "child.out";
  const std::filesystem::path err_path = scratch / "child.err";
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("fork failed");
  if (pid == 0) {
    const int out = open(out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
    const int err = open(err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
    if (out < 0 || err < 0) _exit(126);
    dup2(out, STDOUT_FILENO);
    dup2(err, STDERR_FILENO);
    std::vector<char*> args;
    for (std::string& arg : argv) args.push_back(arg.data());
    args.push_back(nullptr);
    execv(args[0], args.data());
    _exit(127);
  }
  ChildResult result;
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (true) {
    const pid_t done = waitpid(pid, &result.status, WNOHANG);
    if (done == pid) break;
    if (std::chrono::steady_clock::now() >= deadline) {
      kill(pid, SIGKILL);
      waitpid(pid, &result.status, 0);
      result.timed_out = true;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  result.out = read_bytes(out_path);
  result.err = read_bytes(err_path);
  return result;
}

// True when text names "line N" (N exact, not a prefix of a longer number).
inline bool names_line(const std::string& text, long long line) {
  const std::string needle = "line " + std::to_string(line);
  for (std::size_t pos = text.find(needle); pos != std::string::npos; pos = text.find(needle, pos + 1)) {
    const std::size_t after = pos + needle.size();
    if (after >= text.size() || text[after] < '0' || text[after] > '9') return true;
  }
  return false;
}

inline bool names_any_line(const std::string& text) {
  for (std::size_t pos = text.find("line "); pos != std::string::npos; pos = text.find("line ", pos + 1)) {
    const std::size_t after = pos + 5;
    if (after < text.size() && text[after] >= '1' && text[after] <= '9') return true;
  }
  return false;
}

}  // namespace swinglab::hostile
