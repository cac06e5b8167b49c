// Two processes writing one database file at once (WAL, busy timeout, BEGIN
// IMMEDIATE): both succeed and no Busy error reaches the caller.
#include "storage/store.hpp"

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <thread>

namespace swinglab::storage {
namespace {

namespace fs = std::filesystem;

// Per process: enough imports of a realistic size (3,600 samples, like the
// benchmark) that the two writers overlap many times.
constexpr int kLogsPerProcess = 40;
constexpr std::size_t kSamples = 3600;
// Logs both processes upload: exactly one copy of each may be stored.
constexpr int kSharedLogs = 5;

NewLog make_log(const std::string& label) {
  NewLog log;
  log.bytes = "t,mx,my\n# " + label + "\n";
  for (std::size_t i = 0; i < kSamples; ++i) {
    const double angle = 2.0 * M_PI * static_cast<double>(i) / static_cast<double>(kSamples);
    log.samples[Channel::t].push_back(0.1 * static_cast<double>(i));
    log.samples[Channel::mx].push_back(6497.2 * std::cos(angle) - 287.8);
    log.samples[Channel::my].push_back(6427.7 * std::sin(angle) - 310.8);
  }
  log.metadata.file_name = label + ".csv";
  log.metadata.session_id = "concurrency";
  log.enqueue_analysis = true;
  return log;
}

// Child body: waits for the start signal, imports, returns the exit status.
int import_child(const std::string& path, int process, int start_fd) {
  char go = 0;
  if (::read(start_fd, &go, 1) < 0) return 2;
  auto store = Store::open(path);
  if (!store) {
    std::fprintf(stderr, "child %d open: %s\n", process, store.error().message.c_str());
    return 1;
  }
  for (int i = 0; i < kLogsPerProcess; ++i) {
    const std::string label = i < kSharedLogs ? "shared-" + std::to_string(i)
                                              : "p" + std::to_string(process) + "-" + std::to_string(i);
    auto outcome = store->insert_log(make_log(label));
    if (!outcome) {
      std::fprintf(stderr, "child %d insert %d: [%s] %s\n", process, i,
                   std::string(to_string(outcome.error().kind)).c_str(), outcome.error().message.c_str());
      return 1;
    }
  }
  return 0;
}

// Forks two importers released together and checks what they stored.
void run_two_importers(const std::string& path) {
  int start[2];
  ASSERT_EQ(::pipe(start), 0);
  pid_t children[2];
  for (int p = 0; p < 2; ++p) {
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      ::close(start[1]);
      ::_exit(import_child(path, p, start[0]));
    }
    children[p] = pid;
  }
  ::close(start[0]);
  ::close(start[1]);  // EOF releases both children at once
  for (pid_t pid : children) {
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 0) << "an importer failed; see its message above";
  }
  auto store = Store::open(path);
  ASSERT_TRUE(store.has_value()) << store.error().message;
  const std::int64_t expected = 2 * (kLogsPerProcess - kSharedLogs) + kSharedLogs;
  EXPECT_EQ(store->count_logs().value(), expected);
  EXPECT_EQ(store->count_jobs_by_state().value().queued, expected);
  auto shared = store->find_logs(LogFilter{.text = "shared-"});
  EXPECT_EQ(shared->total, kSharedLogs);
  auto first_page = store->find_logs({}, {}, Page{.limit = 10, .offset = 0});
  ASSERT_TRUE(first_page.has_value());
  for (const LogRecord& log : first_page->rows) {
    auto samples = store->load_samples(log.id);
    ASSERT_TRUE(samples.has_value()) << samples.error().message;
    EXPECT_EQ(samples->size(), kSamples);
  }
}

class TwoProcesses : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = (fs::temp_directory_path() / "swinglab-processes-XXXXXX").string();
    ASSERT_NE(mkdtemp(pattern.data()), nullptr);
    dir = pattern;
  }
  void TearDown() override { fs::remove_all(dir); }
  fs::path dir;
};

TEST_F(TwoProcesses, ImportIntoOneExistingFile) {
  const std::string path = (dir / "swinglab.db").string();
  ASSERT_TRUE(Store::open(path).has_value());
  run_two_importers(path);
}

TEST_F(TwoProcesses, CreateAndMigrateOneNewFile) {
  // Neither process finds a database: both race to switch to WAL and migrate.
  run_two_importers((dir / "fresh.db").string());
}

TEST_F(TwoProcesses, BusyAfterTimeoutWhileReadersContinue) {
  const std::string path = (dir / "locked.db").string();
  // A short timeout keeps the test quick; the wait itself is SQLite's.
  constexpr std::chrono::milliseconds kShortTimeout{200};
  auto store = Store::open(path, OpenOptions{.busy_timeout = kShortTimeout});
  ASSERT_TRUE(store.has_value()) << store.error().message;
  ASSERT_TRUE(store->insert_log(make_log("before")).has_value());

  // Another writer (as another process would) holds the write lock.
  sqlite3* other = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &other), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(other, "BEGIN IMMEDIATE", nullptr, nullptr, nullptr), SQLITE_OK);
  const auto started = std::chrono::steady_clock::now();
  auto blocked = store->insert_log(make_log("during"));
  const auto waited = std::chrono::steady_clock::now() - started;
  ASSERT_FALSE(blocked.has_value());
  EXPECT_EQ(blocked.error().kind, StorageError::Kind::Busy) << blocked.error().message;
  EXPECT_GE(waited, kShortTimeout);
  EXPECT_EQ(store->count_logs().value(), 1);  // WAL: reads go on meanwhile
  ASSERT_EQ(sqlite3_exec(other, "ROLLBACK", nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(other);

  auto after = store->insert_log(make_log("during"));
  ASSERT_TRUE(after.has_value()) << after.error().message;
  EXPECT_FALSE(after->duplicate);  // the refused attempt stored nothing
  EXPECT_EQ(store->count_logs().value(), 2);
}

TEST(ThreadsSharingOneStore, ImportAndReadAtOnce) {
  const fs::path dir = fs::temp_directory_path() / ("swinglab-threads-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  {
    auto store = Store::open((dir / "threads.db").string(), OpenOptions{.pool_size = 3});
    ASSERT_TRUE(store.has_value()) << store.error().message;
    constexpr int kThreads = 6;
    constexpr int kLogsPerThread = 10;
    std::vector<std::thread> threads;
    std::vector<int> failures(kThreads, 0);
    for (int t = 0; t < kThreads; ++t) {
      threads.emplace_back([&, t] {
        for (int i = 0; i < kLogsPerThread; ++i) {
          auto outcome = store->insert_log(make_log("t" + std::to_string(t) + "-" + std::to_string(i)));
          if (!outcome) { ++failures[t]; continue; }
          auto samples = store->load_samples(outcome->log.id);
          if (!samples || samples->size() != kSamples) ++failures[t];
          if (!store->find_logs(LogFilter{.session = "concurrency"})) ++failures[t];
        }
      });
    }
    for (std::thread& thread : threads) thread.join();
    for (int t = 0; t < kThreads; ++t) EXPECT_EQ(failures[t], 0) << "thread " << t;
    EXPECT_EQ(store->count_logs().value(), kThreads * kLogsPerThread);
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace swinglab::storage
