// Two `swinglab serve` processes on one PostgreSQL database, as a fleet runs
// them behind a load balancer: uploads through both, a batch reprocess whose
// parts both servers' workers share, and one server SIGKILLed mid-batch. The
// other takes over the killed server's jobs when their leases end; every log
// is reprocessed exactly once and every acknowledged upload is kept byte for
// byte. Runs on the PostgreSQL test database of scripts/test.sh.
#include <signal.h>

#include <chrono>
#include <cstdint>
#include <expected>
#include <filesystem>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "analysis/swing_analysis.hpp"
#include "ingest/parse.hpp"
#include "pipeline/parameters.hpp"
#include "simulation/presets.hpp"
#include "simulation/simulator.hpp"
#include "storage/store.hpp"
#include "test/server/job_api.hpp"
#include "test/server/server_process.hpp"
#include "test/storage/backends.hpp"

namespace swinglab::server {
namespace {

namespace http = boost::beast::http;
using nlohmann::json;
using storage::testing_backends::Backend;
using storage::testing_backends::TestArchive;
using testing::Reply;
using testing::ServerProcess;
using testing::get_job;
using testing::jobs_in_state;

// The issue's floor for a batch shared by servers.
constexpr int kLogs = 520;
// Small logs keep the uploads quick; the batch still runs for seconds.
constexpr std::size_t kSamples = 3600;
// Parts of this many logs: about twenty, so both servers get several.
constexpr const char* kPartLogs = "25";
// A short lease so that the killed server's jobs are taken over within
// seconds (renewed every second, looked for every 1.5 s).
constexpr const char* kLeaseSeconds = "3";
// Idle workers look for queued parts this often, so that both servers' are
// at work within a moment of the split.
constexpr const char* kPollMs = "20";
// The batch is killed into once more jobs run than one server's two workers
// can hold besides the batch itself (its worker runs parts too): the killed
// server then holds at least one part.
constexpr std::int64_t kRunningWithBothServers = 4;
// Parameters unlike the upload's defaults: the batch's results are rows of
// their own, so revision 1 means saved once by the batch.
constexpr const char* kBatchParameters = R"({"baseline_zero_deg": 2.5})";
constexpr std::chrono::seconds kDeadline{240};
constexpr std::chrono::milliseconds kPoll{20};

class SharedDatabase : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!storage::testing_backends::postgres_test_url()) {
      if (storage::testing_backends::postgres_required()) FAIL() << "SWINGLAB_TEST_POSTGRES_URL is not set";
      GTEST_SKIP() << "no PostgreSQL test database (SWINGLAB_TEST_POSTGRES_URL); scripts/test.sh starts one";
    }
    archive_ = std::make_unique<TestArchive>(Backend::Postgres);
    logs_ = std::filesystem::temp_directory_path() / ("swinglab-shared-" + std::to_string(getpid()));
    std::filesystem::create_directories(logs_);
  }
  void TearDown() override {
    if (!logs_.empty()) std::filesystem::remove_all(logs_);
  }

  std::unique_ptr<ServerProcess> start(const std::string& name) const {
    const std::vector<std::string> flags = {"--job-lease", kLeaseSeconds, "--batch-part-logs", kPartLogs,
                                            "--workers", "2", "--job-poll-ms", kPollMs};
    return std::make_unique<ServerProcess>(archive_->name(), flags, logs_ / (name + ".log"));
  }

  std::unique_ptr<TestArchive> archive_;
  std::filesystem::path logs_;
};

TEST_F(SharedDatabase, TwoServersShareABatchAndOneKilledMidBatchLosesNothing) {
  std::unique_ptr<ServerProcess> a = start("a");
  std::unique_ptr<ServerProcess> b = start("b");
  ASSERT_NE(a->port(), 0);
  ASSERT_NE(b->port(), 0);

  // Uploads alternate between the servers, as a load balancer spreads them.
  std::vector<std::int64_t> ids;
  std::vector<std::string> uploaded;
  for (int i = 0; i < kLogs; ++i) {
    const ServerProcess& server = i % 2 == 0 ? *a : *b;
    std::string bytes = testing::simulated_csv(7000 + static_cast<std::uint64_t>(i), kSamples);
    const Reply created = server.request(http::verb::post, "/api/v1/logs", bytes);
    ASSERT_EQ(created.status, 201) << created.body;
    ids.push_back(created.parsed().at("log").at("id").get<std::int64_t>());
    uploaded.push_back(std::move(bytes));
  }
  ASSERT_TRUE(testing::wait_until_idle(*a, kDeadline, kPoll));

  const Reply queued = a->request(http::verb::post, "/api/v1/reprocess",
                                  std::string(R"({"parameters": )") + kBatchParameters + "}", "application/json");
  ASSERT_EQ(queued.status, 202) << queued.body;
  const std::int64_t job_id = queued.parsed().at("job").at("id").get<std::int64_t>();
  auto deadline = std::chrono::steady_clock::now() + kDeadline;
  while (jobs_in_state(*a, "running") < kRunningWithBothServers && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  const json during = get_job(*a, job_id);
  ASSERT_EQ(during.at("state"), "running") << during.dump();
  ASSERT_LT(during.at("progress").at("done").get<std::int64_t>(), kLogs) << "the batch ended before the kill";
  b->stop(SIGKILL);

  json job;
  deadline = std::chrono::steady_clock::now() + kDeadline;
  while (std::chrono::steady_clock::now() < deadline) {
    job = get_job(*a, job_id);
    if (job.at("state") == "succeeded" || job.at("state") == "failed") break;
    std::this_thread::sleep_for(kPoll);
  }
  EXPECT_EQ(job.at("state"), "succeeded") << job.dump();
  const json& progress = job.at("progress");
  EXPECT_EQ(progress.at("total"), kLogs) << job.dump();
  EXPECT_EQ(progress.at("done"), kLogs) << job.dump();
  EXPECT_EQ(progress.at("failed"), 0) << job.dump();
  EXPECT_EQ(progress.at("skipped"), 0) << job.dump();
  EXPECT_EQ(a->stop(SIGTERM), 0);

  storage::Store store = archive_->open();
  const std::vector<storage::JobRecord> parts = store.batch_parts(job_id).value();
  EXPECT_GE(parts.size(), static_cast<std::size_t>(kLogs / 25));
  // The killed server held parts (or the batch itself) at the kill: the other
  // server took them over when their leases ended, a second attempt each.
  int taken_over = 0;
  for (const storage::JobRecord& part : parts) taken_over += part.attempts > 1 ? 1 : 0;
  taken_over += store.get_job(job_id).value().attempts > 1 ? 1 : 0;
  EXPECT_GE(taken_over, 1) << "no job of the killed server was taken over";
  const std::string version(analysis::kAnalysisVersion);
  const std::string key = pipeline::parameters_key(pipeline::parse_analysis_parameters(kBatchParameters).value());
  int saved_once = 0;
  for (std::size_t i = 0; i < ids.size(); ++i) {
    EXPECT_EQ(store.load_original(ids[i]).value(), uploaded[i]) << "log " << ids[i];
    const std::optional<storage::AnalysisRecord> result = store.find_analysis(ids[i], version, key).value();
    if (!result) {
      ADD_FAILURE() << "log " << ids[i] << " was never reprocessed";
      continue;
    }
    EXPECT_EQ(result->revision, 1) << "log " << ids[i] << " was saved " << result->revision << " times";
    if (result->revision == 1) ++saved_once;
  }
  EXPECT_EQ(saved_once, kLogs);
}

}  // namespace
}  // namespace swinglab::server
