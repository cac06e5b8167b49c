// GET /logs/{id}/analysis only reads: it never queues a job; an older analysis
// version's result is served marked stale; POST .../analysis queues explicitly.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <string>

#include "analysis/swing_analysis.hpp"
#include "pipeline/analyze.hpp"
#include "server/router.hpp"
#include "server/services.hpp"
#include "simulation/presets.hpp"
#include "simulation/simulator.hpp"
#include "storage/store.hpp"

namespace swinglab::server {
namespace {

class AnalysisReadTest : public ::testing::Test {
 protected:
  void SetUp() override {
    storage::Result<storage::Store> opened = storage::Store::open(":memory:");
    ASSERT_TRUE(opened.has_value()) << opened.error().message;
    store_.emplace(std::move(*opened));
    auto spec = simulation::preset("hard1");
    ASSERT_TRUE(spec.has_value());
    auto log = simulation::simulate(*spec, 41);
    ASSERT_TRUE(log.has_value());
    storage::NewLog new_log;
    new_log.samples = log->table;
    new_log.bytes = "simulated hard1";
    storage::Result<storage::InsertOutcome> outcome = store_->insert_log(new_log);
    ASSERT_TRUE(outcome.has_value()) << outcome.error().message;
    id_ = outcome->log.id;
  }

  Response request(const std::string& method, const std::string& body = {}) {
    Services services{*store_, config_, metrics_, {}};
    return dispatch(make_request(method, "/api/v1/logs/" + std::to_string(id_) + "/analysis", {}, body), services);
  }

  bool has_job() {
    storage::Result<std::optional<storage::JobRecord>> job = store_->latest_job_for_log(id_);
    EXPECT_TRUE(job.has_value());
    return job.has_value() && job->has_value();
  }

  std::optional<storage::Store> store_;
  ServerConfig config_;
  Metrics metrics_;
  std::int64_t id_ = 0;
};

TEST_F(AnalysisReadTest, ReadingALogWithoutAResultQueuesNothing) {
  const Response first = request("GET");
  EXPECT_EQ(first.status, 404);
  EXPECT_NE(first.body.find("POST /api/v1/logs/"), std::string::npos) << first.body;
  EXPECT_EQ(request("GET").status, 404);
  EXPECT_FALSE(has_job());
}

TEST_F(AnalysisReadTest, OlderVersionIsServedStaleWithItsVersion) {
  std::expected<pipeline::ComputedResult, pipeline::PipelineError> computed =
      pipeline::compute_result(*store_, id_, {});
  ASSERT_TRUE(computed.has_value()) << computed.error().message;
  ASSERT_TRUE(store_->save_analysis(id_, "0", computed->analysis.parameters_key, computed->analysis.result));

  const Response stale = request("GET");
  ASSERT_EQ(stale.status, 200) << stale.body;
  const nlohmann::json document = nlohmann::json::parse(stale.body);
  EXPECT_TRUE(document.at("stale").get<bool>());
  EXPECT_EQ(document.at("analysis_version"), "0");
  EXPECT_EQ(document.at("current_analysis_version"), std::string(analysis::kAnalysisVersion));
  EXPECT_FALSE(has_job());

  ASSERT_TRUE(store_->save_analysis(id_, std::string(analysis::kAnalysisVersion), computed->analysis.parameters_key,
                                    computed->analysis.result));
  const nlohmann::json current = nlohmann::json::parse(request("GET").body);
  EXPECT_FALSE(current.at("stale").get<bool>());
}

TEST_F(AnalysisReadTest, ReprocessingIsAnExplicitPost) {
  const Response queued = request("POST");
  ASSERT_EQ(queued.status, 202) << queued.body;
  EXPECT_TRUE(has_job());
  EXPECT_EQ(request("GET").status, 202);
  // Asking again while the job waits returns the same job instead of a second one.
  const nlohmann::json first = nlohmann::json::parse(queued.body);
  const nlohmann::json again = nlohmann::json::parse(request("POST").body);
  EXPECT_EQ(first.at("job").at("id"), again.at("job").at("id"));
}

TEST_F(AnalysisReadTest, ABadBodyIsRefusedWhileAJobWaits) {
  ASSERT_EQ(request("POST").status, 202);
  const Response bad = request("POST", R"({"parameters": {"reference_mode": "sideways"}})");
  EXPECT_EQ(bad.status, 400) << bad.body;
  EXPECT_NE(bad.body.find("sideways"), std::string::npos) << bad.body;
}

TEST_F(AnalysisReadTest, OtherParametersWhileAJobWaitsAreAConflict) {
  const nlohmann::json first = nlohmann::json::parse(request("POST").body);
  const Response other = request("POST", R"({"parameters": {"reference_mode": "uniform_rotation"}})");
  EXPECT_EQ(other.status, 409) << other.body;
  const std::string job = "Job " + std::to_string(first.at("job").at("id").get<std::int64_t>());
  EXPECT_NE(other.body.find(job), std::string::npos) << other.body;
  storage::Result<std::optional<storage::JobRecord>> latest = store_->latest_job_for_log(id_);
  ASSERT_TRUE(latest.has_value() && latest->has_value());
  EXPECT_EQ((*latest)->id, first.at("job").at("id").get<std::int64_t>());  // no second job queued
}

}  // namespace
}  // namespace swinglab::server
