// A batch reprocess interrupted by SIGKILL or SIGTERM, with logs deleted while
// it runs, resumes after the last log it saved: on the real executable, every
// remaining log is analysed exactly once by the batch and the counts add up.
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <expected>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "analysis/swing_analysis.hpp"
#include "ingest/parse.hpp"
#include "pipeline/result_document.hpp"
#include "simulation/presets.hpp"
#include "simulation/simulator.hpp"
#include "storage/store.hpp"
#include "test/server/job_api.hpp"
#include "test/server/server_process.hpp"

namespace swinglab::server {
namespace {

namespace http = boost::beast::http;
using nlohmann::json;
using testing::Reply;
using testing::ServerProcess;
using testing::get_job;
using testing::jobs_in_state;

constexpr int kLogs = 200;
// Small logs keep the 200 uploads fast; each analysis still takes long enough
// that the batch is mid-way when the deletes and the signal arrive.
constexpr std::size_t kSamples = 720;
// The deletes wait for this many logs of the batch to be done.
constexpr std::int64_t kDoneBeforeDeletes = 40;
// Already processed logs deleted mid-batch: positions [kFirstDeleted, + kDeletedDone).
constexpr int kFirstDeleted = 10;
constexpr int kDeletedDone = 10;
// Logs not yet reached, deleted mid-batch: the last kDeletedPending.
constexpr int kDeletedPending = 5;
// The batch's parameters differ from the upload's defaults, so its results are
// rows of their own: revision 1 means analysed once by the batch.
constexpr const char* kBatchParameters = R"({"baseline_zero_deg": 1.5})";
// A job left running by a killed server is reclaimed when its 60 s lease ends
// and the next 30 s stale check runs; allow for that and a loaded machine.
constexpr std::chrono::seconds kJobDeadline{180};
constexpr std::chrono::milliseconds kPoll{5};

std::string batch_parameters_key() {
  std::expected<pipeline::AnalysisParameters, pipeline::ParametersError> parameters =
      pipeline::parse_analysis_parameters(kBatchParameters);
  if (!parameters) throw std::runtime_error(parameters.error().message);
  return pipeline::parameters_key(*parameters);
}

json wait_for_finished_job(const ServerProcess& server, std::int64_t id) {
  const auto deadline = std::chrono::steady_clock::now() + kJobDeadline;
  json job;
  while (std::chrono::steady_clock::now() < deadline) {
    job = get_job(server, id);
    if (job.at("state") == "succeeded" || job.at("state") == "failed") break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return job;
}

class BatchResume : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("swinglab-batch-" + std::to_string(getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path db() const { return dir_ / "swinglab.db"; }

  // Uploads kLogs logs, starts the batch, deletes logs once it is under way and
  // stops the server with the signal mid-batch. Returns the job id.
  std::int64_t start_and_interrupt(int signal_number) {
    ServerProcess server(db());
    for (int i = 0; i < kLogs; ++i) {
      const Reply created = server.request(http::verb::post, "/api/v1/logs", testing::simulated_csv(1000 + i, kSamples));
      if (created.status != 201) ADD_FAILURE() << created.body;
      ids_.push_back(created.parsed().at("log").at("id").get<std::int64_t>());
    }
    EXPECT_TRUE(testing::wait_until_idle(server, kJobDeadline, kPoll));
    const Reply queued = server.request(http::verb::post, "/api/v1/reprocess",
                                        std::string(R"({"parameters": )") + kBatchParameters + "}", "application/json");
    EXPECT_EQ(queued.status, 202) << queued.body;
    const std::int64_t job_id = queued.parsed().at("job").at("id").get<std::int64_t>();

    const auto deadline = std::chrono::steady_clock::now() + kJobDeadline;
    while (get_job(server, job_id).at("progress").at("done").get<std::int64_t>() < kDoneBeforeDeletes &&
           std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(kPoll);
    }
    for (int i = kFirstDeleted; i < kFirstDeleted + kDeletedDone; ++i) delete_log(server, i);
    for (int i = kLogs - kDeletedPending; i < kLogs; ++i) delete_log(server, i);
    // The deletes must land mid-batch, before it reached the last logs.
    const json during = get_job(server, job_id);
    EXPECT_EQ(during.at("state"), "running") << during.dump();
    EXPECT_LT(during.at("progress").at("done").get<std::int64_t>(), kLogs - kDeletedPending) << during.dump();
    server.stop(signal_number);
    return job_id;
  }

  void delete_log(const ServerProcess& server, int position) {
    const std::int64_t id = ids_.at(static_cast<std::size_t>(position));
    EXPECT_EQ(server.request(http::verb::delete_, "/api/v1/logs/" + std::to_string(id)).status, 204) << id;
    deleted_.push_back(id);
  }

  // Restarts the server, waits for the batch, and checks the job's counts and
  // that each remaining log carries exactly one batch result.
  void resume_and_check(std::int64_t job_id) {
    {
      ServerProcess restarted(db());
      const json job = wait_for_finished_job(restarted, job_id);
      EXPECT_EQ(job.at("state"), "succeeded") << job.dump();
      const json& progress = job.at("progress");
      EXPECT_EQ(progress.at("total"), kLogs) << job.dump();
      // The logs deleted after their analysis were done by the batch; those
      // deleted before it reached them are skipped, neither done nor failed.
      EXPECT_EQ(progress.at("done"), kLogs - kDeletedPending) << job.dump();
      EXPECT_EQ(progress.at("skipped"), kDeletedPending) << job.dump();
      EXPECT_EQ(progress.at("failed"), 0) << job.dump();
      // The last logs were deleted, so the last one analysed is the cursor.
      EXPECT_EQ(progress.at("cursor"), ids_.at(kLogs - kDeletedPending - 1)) << job.dump();
      EXPECT_EQ(restarted.stop(SIGTERM), 0);
    }
    storage::Result<storage::Store> store = storage::Store::open(db().string());
    ASSERT_TRUE(store.has_value()) << store.error().message;
    const std::string version(analysis::kAnalysisVersion);
    const std::string key = batch_parameters_key();
    int analysed_once = 0;
    for (std::int64_t id : ids_) {
      if (std::find(deleted_.begin(), deleted_.end(), id) != deleted_.end()) {
        EXPECT_EQ(store->get_log(id).error().kind, storage::StorageError::Kind::NotFound) << id;
        continue;
      }
      storage::Result<std::optional<storage::AnalysisRecord>> result = store->find_analysis(id, version, key);
      ASSERT_TRUE(result.has_value()) << result.error().message;
      if (!*result) {
        ADD_FAILURE() << "log " << id << " was never analysed by the batch";
        continue;
      }
      EXPECT_EQ((*result)->revision, 1) << "log " << id << " was analysed " << (*result)->revision << " times";
      if ((*result)->revision == 1) ++analysed_once;
    }
    EXPECT_EQ(analysed_once, kLogs - kDeletedDone - kDeletedPending);
  }

  std::filesystem::path dir_;
  std::vector<std::int64_t> ids_;
  std::vector<std::int64_t> deleted_;
};

TEST_F(BatchResume, SigkillMidBatchWithDeletedLogsAnalysesEveryRemainingLogOnce) {
  const std::int64_t job_id = start_and_interrupt(SIGKILL);
  resume_and_check(job_id);
}

TEST_F(BatchResume, SigtermMidBatchWithDeletedLogsAnalysesEveryRemainingLogOnce) {
  const std::int64_t job_id = start_and_interrupt(SIGTERM);
  resume_and_check(job_id);
}

}  // namespace
}  // namespace swinglab::server
