// Real-socket tests: start the swinglab executable on a free loopback port
// with a temporary database and talk HTTP to it with a small Beast client.
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <thread>

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "ingest/parse.hpp"
#include "simulation/presets.hpp"
#include "simulation/simulator.hpp"
#include "test/server/server_process.hpp"

namespace swinglab::server {
namespace {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
using nlohmann::json;

// A whole analysis takes milliseconds, but a job left running by a killed
// server is reclaimed only when its 60 s lease ends: allow for that and a
// loaded test machine.
constexpr std::chrono::seconds kAnalysisDeadline{120};

std::string preset_csv(std::string_view name, std::size_t samples = 720, std::uint64_t seed = 11) {
  std::expected<simulation::SwingSpec, simulation::SimulationError> spec = simulation::preset(name);
  if (!spec) ADD_FAILURE() << spec.error().message;
  spec->sample_count = samples;
  std::expected<simulation::SimulatedLog, simulation::SimulationError> log = simulation::simulate(*spec, seed);
  if (!log) ADD_FAILURE() << log.error().message;
  return ingest::write_csv(log->table, "counts");
}

using testing::Reply;

// The shared test server, with the integration tests' token argument and polls.
class ServerProcess : public testing::ServerProcess {
 public:
  using testing::ServerProcess::ServerProcess;

  Reply request(http::verb method, const std::string& target, std::string body = {},
                std::string content_type = "text/csv", std::string token = {}) const {
    std::vector<std::pair<std::string, std::string>> headers;
    if (!body.empty()) headers.emplace_back("Content-Type", std::move(content_type));
    if (!token.empty()) headers.emplace_back("Authorization", "Bearer " + token);
    return testing::ServerProcess::request(method, target, std::move(body), std::move(headers));
  }

  Reply get(const std::string& target) const { return request(http::verb::get, target); }

  // Polls until the log's analysis is no longer pending (202).
  Reply wait_for_analysis(std::int64_t id) const {
    const auto deadline = std::chrono::steady_clock::now() + kAnalysisDeadline;
    Reply reply;
    while (std::chrono::steady_clock::now() < deadline) {
      reply = get("/api/v1/logs/" + std::to_string(id) + "/analysis");
      if (reply.status != 202) return reply;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return reply;
  }

  std::int64_t log_count() const { return get("/api/v1/logs?limit=1").parsed().at("total").get<std::int64_t>(); }
};

class Integration : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("swinglab-it-" + std::to_string(getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path db() const { return dir_ / "swinglab.db"; }

  std::filesystem::path dir_;
};

TEST_F(Integration, UploadIsAnalysedWithTheTable1Centre) {
  ServerProcess server(db());
  const Reply created = server.request(http::verb::post, "/api/v1/logs?case_label=hard_iron", preset_csv("hard1"));
  ASSERT_EQ(created.status, 201) << created.body;
  const std::int64_t id = created.parsed().at("log").at("id").get<std::int64_t>();
  const Reply result = server.wait_for_analysis(id);
  ASSERT_EQ(result.status, 200) << result.body;
  const json ellipse = result.parsed().at("ellipse");
  // Noise is 0.5% of a 6460 radius (32 units); over 720 samples the centre's
  // sigma is about 2 units, so 15 units is a five-sigma bound.
  constexpr double kCentreTolerance = 15.0;
  EXPECT_NEAR(ellipse.at("cx").get<double>(), 480.8, kCentreTolerance);
  EXPECT_NEAR(ellipse.at("cy").get<double>(), 5734.0, kCentreTolerance);

  const Reply duplicate = server.request(http::verb::post, "/api/v1/logs", preset_csv("hard1"));
  EXPECT_EQ(duplicate.status, 200);
  EXPECT_TRUE(duplicate.parsed().at("duplicate").get<bool>());
  EXPECT_EQ(server.log_count(), 1);
  EXPECT_EQ(server.get("/healthz").status, 200);
  EXPECT_EQ(server.stop(SIGTERM), 0);
}

TEST_F(Integration, ErrorsAreProblemsAndLeaveTheDatabaseUnchanged) {
  ServerProcess server(db(), {"--body-limit", "4096"});
  ASSERT_EQ(server.request(http::verb::post, "/api/v1/logs", preset_csv("original", 40)).status, 201);
  const Reply bad = server.request(http::verb::post, "/api/v1/logs", "t,mx,my\n0,1,2\n1,abc,3\n");
  EXPECT_EQ(bad.status, 422);
  EXPECT_EQ(bad.headers.at("Content-Type"), "application/problem+json");
  EXPECT_EQ(bad.parsed().at("errors").at(0).at("line"), 3);
  const Reply large = server.request(http::verb::post, "/api/v1/logs", std::string(20000, '1'));
  EXPECT_EQ(large.status, 413);
  EXPECT_EQ(server.get("/api/v1/logs/12345").status, 404);
  const Reply wrong = server.request(http::verb::delete_, "/api/v1/logs");
  EXPECT_EQ(wrong.status, 405);
  EXPECT_NE(wrong.headers.at("Allow").find("POST"), std::string::npos);
  EXPECT_EQ(server.log_count(), 1);
}

TEST_F(Integration, TokenGuardsWritesWhenConfigured) {
  ServerProcess server(db(), {"--token", "sekret"});
  const std::string csv = preset_csv("original", 40);
  EXPECT_EQ(server.request(http::verb::post, "/api/v1/logs", csv).status, 401);
  EXPECT_EQ(server.request(http::verb::post, "/api/v1/logs", csv, "text/csv", "wrong").status, 403);
  EXPECT_EQ(server.request(http::verb::post, "/api/v1/logs", csv, "text/csv", "sekret").status, 201);
  EXPECT_EQ(server.get("/api/v1/logs").status, 200);
  EXPECT_EQ(server.log_count(), 1);
}

TEST_F(Integration, SessionComparisonClassifiesTable1Cases) {
  ServerProcess server(db());
  std::map<std::string, std::string> expected = {{"hard1", "hard_iron"}, {"hard2", "hard_iron"},
                                                 {"soft1", "soft_iron"}, {"soft2", "soft_iron"},
                                                 {"combined", "combined"}};
  std::map<std::int64_t, std::string> names;
  for (const simulation::Table1Row& row : simulation::kTable1) {
    const std::string label = row.name == std::string_view("original") ? "original" : std::string(row.name);
    const Reply created = server.request(http::verb::post, "/api/v1/logs?session_id=t1&case_label=" + label,
                                         preset_csv(row.name, 3600));
    ASSERT_EQ(created.status, 201) << created.body;
    names[created.parsed().at("log").at("id").get<std::int64_t>()] = std::string(row.name);
  }
  const Reply comparison = server.get("/api/v1/sessions/t1/comparison");
  ASSERT_EQ(comparison.status, 200) << comparison.body;
  const json cases = comparison.parsed().at("cases");
  ASSERT_EQ(cases.size(), 5U);
  for (const json& c : cases) {
    const std::string name = names.at(c.at("log_id").get<std::int64_t>());
    EXPECT_EQ(c.at("classification"), expected.at(name)) << name << ": " << c.at("reason");
  }
}

TEST_F(Integration, ComparisonListsRefusedLogBesideTheOthers) {
  ServerProcess server(db());
  const auto upload = [&](const std::string& label, const std::string& csv) {
    const Reply created = server.request(http::verb::post, "/api/v1/logs?session_id=s&case_label=" + label, csv);
    EXPECT_EQ(created.status, 201) << created.body;
    return created.parsed().at("log").at("id").get<std::int64_t>();
  };
  const std::int64_t original = upload("original", preset_csv("original", 720));
  const std::int64_t hard = upload("hard1", preset_csv("hard1", 720));
  // Every point on one line: the parser stores it, the ellipse fit refuses it.
  std::string line = "t,mx,my\n";
  for (int i = 0; i < 60; ++i) line += std::to_string(i) + "," + std::to_string(10 * i) + "," + std::to_string(20 * i) + "\n";
  const std::int64_t collinear = upload("line", line);

  const Reply comparison = server.get("/api/v1/sessions/s/comparison");
  ASSERT_EQ(comparison.status, 200) << comparison.body;
  const json doc = comparison.parsed();
  ASSERT_EQ(doc.at("cases").size(), 1U);
  EXPECT_EQ(doc.at("cases").at(0).at("log_id"), hard);
  ASSERT_EQ(doc.at("refused").size(), 1U);
  EXPECT_EQ(doc.at("refused").at(0).at("log_id"), collinear);
  EXPECT_FALSE(doc.at("refused").at(0).at("kind").get<std::string>().empty());
  EXPECT_FALSE(doc.at("refused").at(0).at("message").get<std::string>().empty());
  // Both near-circular fits say why phi is undetermined.
  EXPECT_FALSE(doc.at("baseline").at("ellipse").at("phi_determined").get<bool>());
  EXPECT_NE(doc.at("baseline").at("ellipse").at("phi_undetermined_reason").get<std::string>().find("axis ratio"),
            std::string::npos);

  // A refused baseline leaves nothing to compare against.
  const Reply no_baseline = server.get("/api/v1/sessions/s/comparison?baseline=" + std::to_string(collinear));
  EXPECT_EQ(no_baseline.status, 422) << no_baseline.body;
  EXPECT_EQ(server.get("/api/v1/logs/" + std::to_string(original)).status, 200);
}

TEST_F(Integration, ReprocessReportsProgressAndFinishes) {
  ServerProcess server(db());
  constexpr int kLogs = 4;
  for (int i = 0; i < kLogs; ++i) {
    ASSERT_EQ(server.request(http::verb::post, "/api/v1/logs", preset_csv("original", 200, 100 + i)).status, 201);
  }
  const Reply queued = server.request(http::verb::post, "/api/v1/reprocess", "{}", "application/json");
  ASSERT_EQ(queued.status, 202) << queued.body;
  const std::string path = "/api/v1/jobs/" + std::to_string(queued.parsed().at("job").at("id").get<std::int64_t>());
  const auto deadline = std::chrono::steady_clock::now() + kAnalysisDeadline;
  json job;
  while (std::chrono::steady_clock::now() < deadline) {
    job = server.get(path).parsed();
    if (job.at("state") == "succeeded" || job.at("state") == "failed") break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_EQ(job.at("state"), "succeeded") << job.dump();
  EXPECT_EQ(job.at("progress").at("total"), kLogs);
  EXPECT_EQ(job.at("progress").at("done"), kLogs);
  EXPECT_EQ(job.at("progress").at("failed"), 0);
}

TEST_F(Integration, SigkillWithQueuedJobsLosesNothing) {
  constexpr int kLogs = 8;
  std::vector<std::int64_t> ids;
  {
    ServerProcess server(db(), {"--workers", "1"});
    for (int i = 0; i < kLogs; ++i) {
      const Reply created = server.request(http::verb::post, "/api/v1/logs", preset_csv("soft1", 3600, 200 + i));
      ASSERT_EQ(created.status, 201);
      ids.push_back(created.parsed().at("log").at("id").get<std::int64_t>());
    }
    server.stop(SIGKILL);
  }
  ServerProcess restarted(db());
  EXPECT_EQ(restarted.log_count(), kLogs);
  for (std::int64_t id : ids) EXPECT_EQ(restarted.wait_for_analysis(id).status, 200) << "log " << id;
}

}  // namespace
}  // namespace swinglab::server
