// GET /api/v1/logs on the real executable: each row carries the outcome of its
// analysis (status, heading RMS after compensation, warnings count, refusal
// reason), so the web UI's list shows failed analyses without opening them.
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <string>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "ingest/parse.hpp"
#include "simulation/presets.hpp"
#include "simulation/simulator.hpp"
#include "test/server/server_process.hpp"

namespace swinglab::server {
namespace {

namespace http = boost::beast::http;
using nlohmann::json;
using testing::Reply;
using testing::ServerProcess;

constexpr auto kAnalysisDeadline = std::chrono::seconds(60);

class LogListOutcome : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() / ("swinglab-list-outcome-" + std::to_string(getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  std::filesystem::path dir_;
};

std::string original_csv() {
  std::expected<simulation::SwingSpec, simulation::SimulationError> spec = simulation::preset("original");
  if (!spec) throw std::runtime_error(spec.error().message);
  spec->sample_count = 720;
  std::expected<simulation::SimulatedLog, simulation::SimulationError> log = simulation::simulate(*spec, 3);
  if (!log) throw std::runtime_error(log.error().message);
  return ingest::write_csv(log->table, "counts");
}

// Waits until the log's analysis is no longer queued or running; returns its final answer.
Reply settled(const ServerProcess& server, std::int64_t id) {
  const auto deadline = std::chrono::steady_clock::now() + kAnalysisDeadline;
  Reply reply = server.get("/api/v1/logs/" + std::to_string(id) + "/analysis");
  while (reply.status == 202 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    reply = server.get("/api/v1/logs/" + std::to_string(id) + "/analysis");
  }
  return reply;
}

// Uploads a good swing and a straight line (refused: no ellipse); their ids.
std::pair<std::int64_t, std::int64_t> upload_good_and_line(const ServerProcess& server) {
  const Reply good = server.request(http::verb::post, "/api/v1/logs?file_name=good.csv", original_csv(), "text/csv");
  EXPECT_EQ(good.status, 201) << good.body;
  std::string line = "t,mx,my\n";
  for (int i = 0; i < 60; ++i) line += std::to_string(i) + "," + std::to_string(10 * i) + "," + std::to_string(20 * i) + "\n";
  const Reply bad = server.request(http::verb::post, "/api/v1/logs?file_name=line.csv", line, "text/csv");
  EXPECT_EQ(bad.status, 201) << bad.body;
  return {json::parse(good.body).at("log").at("id").get<std::int64_t>(),
          json::parse(bad.body).at("log").at("id").get<std::int64_t>()};
}

TEST_F(LogListOutcome, RowsCarryStatusRmsWarningsAndRefusalReason) {
  ServerProcess server(dir_ / "swinglab.db");
  const auto [good_id, bad_id] = upload_good_and_line(server);
  const Reply result = settled(server, good_id);
  ASSERT_EQ(result.status, 200) << result.body;
  const Reply refusal = settled(server, bad_id);
  ASSERT_EQ(refusal.status, 422) << refusal.body;

  const Reply list = server.get("/api/v1/logs?sort=id&order=asc");
  ASSERT_EQ(list.status, 200) << list.body;
  const json items = json::parse(list.body).at("items");
  ASSERT_EQ(items.size(), 2U);
  const json doc = json::parse(result.body);
  const json& ok = items.at(0).at("analysis");
  EXPECT_EQ(ok.at("status"), "ok");
  EXPECT_DOUBLE_EQ(ok.at("heading_rms_after_deg").get<double>(),
                   doc.at("deviation").at("after").at("stats").at("absolute_rms_deg").get<double>());
  EXPECT_EQ(ok.at("warnings"), doc.at("warnings").size());
  EXPECT_TRUE(ok.at("error").is_null());
  const json& refused = items.at(1).at("analysis");
  EXPECT_EQ(refused.at("status"), "refused");
  EXPECT_TRUE(refused.at("heading_rms_after_deg").is_null());
  const std::string detail = json::parse(refusal.body).at("detail").get<std::string>();
  // The problem detail is "kind: message"; the list carries the message.
  EXPECT_TRUE(detail.ends_with(refused.at("error").get<std::string>())) << detail;
  EXPECT_FALSE(refused.at("error").get<std::string>().empty());
}

TEST_F(LogListOutcome, StatusFilterSelectsTheRowsThatShowThatStatus) {
  ServerProcess server(dir_ / "swinglab.db");
  const auto [good_id, bad_id] = upload_good_and_line(server);
  ASSERT_EQ(settled(server, good_id).status, 200);
  ASSERT_EQ(settled(server, bad_id).status, 422);
  auto ids_with = [&](const std::string& status) {
    const Reply list = server.get("/api/v1/logs?sort=id&order=asc&status=" + status);
    EXPECT_EQ(list.status, 200) << list.body;
    std::vector<std::int64_t> ids;
    const json page = json::parse(list.body);
    for (const json& item : page.at("items")) {
      EXPECT_EQ(item.at("analysis").at("status"), status);  // the filter and the row agree
      ids.push_back(item.at("id").get<std::int64_t>());
    }
    return ids;
  };
  EXPECT_EQ(ids_with("ok"), std::vector<std::int64_t>{good_id});
  EXPECT_EQ(ids_with("refused"), std::vector<std::int64_t>{bad_id});
  EXPECT_TRUE(ids_with("queued").empty());
  EXPECT_TRUE(ids_with("none").empty());
  EXPECT_EQ(server.get("/api/v1/logs?status=broken").status, 400);
  // The reprocess filter takes it too: re-run only the refused logs.
  const Reply job = server.request(http::verb::post, "/api/v1/reprocess", R"({"filter":{"status":"refused"}})",
                                   "application/json");
  ASSERT_EQ(job.status, 202) << job.body;
  const std::int64_t job_id = json::parse(job.body).at("job").at("id").get<std::int64_t>();
  json state;
  for (int i = 0; i < 600; ++i) {
    state = json::parse(server.get("/api/v1/jobs/" + std::to_string(job_id)).body);
    if (state.contains("job")) state = state.at("job");
    if (state.at("state") == "succeeded" || state.at("state") == "failed") break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_EQ(state.at("progress").at("total"), 1) << state.dump();
}

}  // namespace
}  // namespace swinglab::server
