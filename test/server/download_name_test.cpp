// Downloads on the real executable carry RFC 6266 names: the raw log keeps its
// non-ASCII, quoted upload name in filename* and an ASCII fallback, and the
// calibration export uses the same form.
#include <signal.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "ingest/parse.hpp"
#include "simulation/simulator.hpp"
#include "test/server/server_process.hpp"

namespace swinglab::server {
namespace {

namespace http = boost::beast::http;
using testing::Reply;
using testing::ServerProcess;

// A sensor tumbled by hand: three turns with wide pitch and roll, so the
// three-axis calibration has the whole sphere to fit.
std::string tumbled_csv() {
  simulation::SwingSpec spec;
  spec.sample_count = 3000;
  spec.sample_rate_hz = 50.0;
  spec.earth.horizontal = 200.0;
  spec.earth.inclination_deg = 60.0;
  spec.rotation.turns = 3.0;
  spec.attitude.pitch_wobble_deg = 70.0;
  spec.attitude.pitch_wobble_hz = 0.37;
  spec.attitude.roll_wobble_deg = 150.0;
  spec.attitude.roll_wobble_hz = 0.23;
  spec.noise.sigma = 0.002;
  spec.noise.relative = true;
  auto log = simulation::simulate(spec, 5);
  if (!log) throw std::runtime_error(log.error().message);
  return ingest::write_csv(log->table, "mGauss");
}

class DownloadName : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("swinglab-download-" + std::to_string(getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  std::filesystem::path dir_;
};

TEST_F(DownloadName, RawLogUploadedWithUmlautsAndQuotesDownloadsUnderRfc6266Names) {
  ServerProcess server(dir_ / "swinglab.db");
  const std::string csv = tumbled_csv();
  // Kompaß "Düsseldorf".csv, percent-encoded in the query.
  const Reply created = server.request(
      http::verb::post, "/api/v1/logs?unit=mGauss&file_name=Kompa%C3%9F%20%22D%C3%BCsseldorf%22.csv", csv);
  ASSERT_EQ(created.status, 201) << created.body;
  const std::int64_t id = created.parsed().at("log").at("id").get<std::int64_t>();
  ASSERT_EQ(created.parsed().at("log").at("file_name"), "Kompa\xC3\x9F \"D\xC3\xBCsseldorf\".csv");

  const Reply raw = server.get("/api/v1/logs/" + std::to_string(id) + "/raw");
  ASSERT_EQ(raw.status, 200);
  EXPECT_EQ(raw.body, csv);
  EXPECT_EQ(raw.headers.at("Content-Disposition"),
            "attachment; filename=\"Kompa_ _D_sseldorf_.csv\"; "
            "filename*=UTF-8''Kompa%C3%9F%20%22D%C3%BCsseldorf%22.csv");

  const std::string stem = "log-" + std::to_string(id) + "-";
  const Reply calibration = server.get("/api/v1/logs/" + std::to_string(id) + "/calibration?format=ardupilot");
  ASSERT_EQ(calibration.status, 200) << calibration.body;
  const std::string name = stem + "ardupilot.param";
  EXPECT_EQ(calibration.headers.at("Content-Disposition"),
            "attachment; filename=\"" + name + "\"; filename*=UTF-8''" + name);
  EXPECT_EQ(server.stop(SIGTERM), 0);
}

}  // namespace
}  // namespace swinglab::server
