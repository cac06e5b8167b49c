// Calibration export of stored logs: a tumbled three-axis log gives its hard iron
// in every format; level, two-axis and unknown-format requests are refused with a reason.
#include "pipeline/calibration.hpp"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <string>

#include "server/router.hpp"
#include "server/services.hpp"
#include "simulation/simulator.hpp"
#include "storage/store.hpp"

namespace swinglab::server {
namespace {

using CalibrationError = pipeline::PipelineError;

// The format by name, then the calibration: what the handler and the CLI do.
std::expected<pipeline::CalibrationDocument, pipeline::PipelineError> export_calibration(storage::Store& store,
                                                                                      std::int64_t id,
                                                                                      std::string_view name) {
  std::expected<pipeline::CalibrationFormat, pipeline::PipelineError> format = pipeline::parse_calibration_format(name);
  if (!format) return std::unexpected(format.error());
  return pipeline::calibrate_log(store, id, *format);
}

// A hand tumbling the sensor: three heading turns while pitch and roll swing
// widely at unrelated rates, so the field visits the whole sphere.
simulation::SwingSpec tumbling_spec() {
  simulation::SwingSpec spec;
  spec.sample_count = 6000;
  spec.sample_rate_hz = 50.0;
  spec.earth.horizontal = 200.0;  // mGauss, |B| = 400 at 60 deg inclination
  spec.earth.inclination_deg = 60.0;
  spec.rotation.turns = 3.0;
  spec.attitude.pitch_wobble_deg = 70.0;
  spec.attitude.pitch_wobble_hz = 0.37;
  spec.attitude.roll_wobble_deg = 150.0;
  spec.attitude.roll_wobble_hz = 0.23;
  spec.hard_iron = Eigen::Vector3d(120.0, -80.0, 45.0);
  spec.noise.sigma = 0.002;
  spec.noise.relative = true;
  return spec;
}

class CalibrationExportTest : public ::testing::Test {
 protected:
  void SetUp() override {
    storage::Result<storage::Store> opened = storage::Store::open(":memory:");
    ASSERT_TRUE(opened.has_value()) << opened.error().message;
    store_.emplace(std::move(*opened));
  }

  std::int64_t insert(const simulation::SwingSpec& spec, bool keep_mz, const std::string& unit) {
    auto log = simulation::simulate(spec, 11);
    EXPECT_TRUE(log.has_value());
    storage::NewLog new_log;
    new_log.samples = log->table;
    if (!keep_mz) new_log.samples[Channel::mz].clear();
    new_log.bytes = "simulated " + std::to_string(++inserted_) + (keep_mz ? " 3d" : " 2d");
    new_log.metadata.unit = unit;
    storage::Result<storage::InsertOutcome> outcome = store_->insert_log(new_log);
    EXPECT_TRUE(outcome.has_value()) << outcome.error().message;
    return outcome->log.id;
  }

  std::optional<storage::Store> store_;
  int inserted_ = 0;
};

TEST_F(CalibrationExportTest, JsonRecoversTheHardIronOfATumbledLog) {
  const std::int64_t id = insert(tumbling_spec(), true, "mGauss");
  auto document = export_calibration(*store_, id, "json");
  ASSERT_TRUE(document.has_value()) << document.error().message;
  EXPECT_EQ(document->content_type, "application/json");
  nlohmann::json json = nlohmann::json::parse(document->body);
  const nlohmann::json& hard_iron = json.at("calibration").at("hard_iron");
  // 0.2% noise on a 400 mG field over 6000 samples: the centre is known to well under 1 mG.
  EXPECT_NEAR(hard_iron.at(0).get<double>(), 120.0, 1.0);
  EXPECT_NEAR(hard_iron.at(1).get<double>(), -80.0, 1.0);
  EXPECT_NEAR(hard_iron.at(2).get<double>(), 45.0, 1.0);
  EXPECT_NEAR(json.at("calibration").at("field_magnitude").get<double>(), 400.0, 4.0);
  EXPECT_EQ(json.at("unit"), "mGauss");
  EXPECT_GE(json.at("models").size(), 1U);
}

TEST_F(CalibrationExportTest, ArduPilotOffsetsAreTheNegatedHardIronInMilligauss) {
  const std::int64_t id = insert(tumbling_spec(), true, "mGauss");
  auto document = export_calibration(*store_, id, "ardupilot");
  ASSERT_TRUE(document.has_value()) << document.error().message;
  EXPECT_NE(document->body.find("COMPASS_OFS_X,-1"), std::string::npos) << document->body;  // ≈ -120
  EXPECT_NE(document->body.find("COMPASS_OFS_Y,8"), std::string::npos) << document->body;   // ≈ +80
  EXPECT_NE(document->body.find("COMPASS_DIA_X"), std::string::npos);
  EXPECT_EQ(document->file_name, "log-1-ardupilot.param");
}

TEST_F(CalibrationExportTest, PxFourOffsetsAreInGauss) {
  const std::int64_t id = insert(tumbling_spec(), true, "mGauss");
  auto document = export_calibration(*store_, id, "px4");
  ASSERT_TRUE(document.has_value()) << document.error().message;
  EXPECT_NE(document->body.find("param set CAL_MAG0_XOFF 0.12"), std::string::npos) << document->body;
}

TEST_F(CalibrationExportTest, LevelSwingIsRefusedAsPlanar) {
  simulation::SwingSpec level = tumbling_spec();
  level.attitude = simulation::Attitude{};
  const std::int64_t id = insert(level, true, "mGauss");
  auto document = export_calibration(*store_, id, "json");
  ASSERT_FALSE(document.has_value());
  EXPECT_EQ(document.error().kind, CalibrationError::Kind::Refused);
  EXPECT_NE(document.error().message.find("one axis"), std::string::npos) << document.error().message;
}

TEST_F(CalibrationExportTest, TwoAxisLogAndUnknownFormatAndMissingLogAreRefused) {
  const std::int64_t id = insert(tumbling_spec(), false, "mGauss");
  EXPECT_EQ(export_calibration(*store_, id, "json").error().kind, CalibrationError::Kind::NotThreeAxis);
  EXPECT_EQ(export_calibration(*store_, id, "yaml").error().kind, CalibrationError::Kind::UnknownFormat);
  EXPECT_EQ(export_calibration(*store_, 999, "json").error().kind, CalibrationError::Kind::NotFound);
}

TEST_F(CalibrationExportTest, CountsCannotBeExportedToAnAutopilot) {
  const std::int64_t id = insert(tumbling_spec(), true, "counts");
  EXPECT_EQ(export_calibration(*store_, id, "ardupilot").error().kind, CalibrationError::Kind::Unit);
  EXPECT_TRUE(export_calibration(*store_, id, "c-header").has_value());
}

TEST_F(CalibrationExportTest, RouteAnswersEachFormatAndRefusalWithItsStatus) {
  const std::int64_t tumbled = insert(tumbling_spec(), true, "mGauss");
  simulation::SwingSpec level = tumbling_spec();
  level.attitude = simulation::Attitude{};
  const std::int64_t planar = insert(level, true, "mGauss");
  ServerConfig config;
  Metrics metrics;
  Services services{*store_, config, metrics, {}};
  auto get = [&](const std::string& target) { return dispatch(make_request("GET", target, {}, {}), services); };

  Response px4 = get("/api/v1/logs/" + std::to_string(tumbled) + "/calibration?format=px4");
  EXPECT_EQ(px4.status, 200);
  EXPECT_NE(px4.body.find("CAL_MAG0_XOFF"), std::string::npos);
  EXPECT_EQ(px4.header("Content-Disposition").value_or(""),
            "attachment; filename=\"log-1-px4.txt\"; filename*=UTF-8''log-1-px4.txt");
  EXPECT_EQ(get("/api/v1/logs/" + std::to_string(tumbled) + "/calibration").status, 200);
  EXPECT_EQ(get("/api/v1/logs/" + std::to_string(tumbled) + "/calibration?format=yaml").status, 400);
  Response refused = get("/api/v1/logs/" + std::to_string(planar) + "/calibration");
  EXPECT_EQ(refused.status, 422);
  EXPECT_EQ(refused.content_type, "application/problem+json");
  EXPECT_EQ(get("/api/v1/logs/999/calibration").status, 404);
}

}  // namespace
}  // namespace swinglab::server
