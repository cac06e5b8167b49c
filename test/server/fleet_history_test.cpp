// Fleet history on a real server: a device's swings in time order with the
// change against its reference swing, the due list and its /metrics gauge.
// The histories are simulated with known steps: a hard-iron shift of 2 % of the
// field after the fourth swing of one vehicle, clean re-swings of another.
#include <chrono>
#include <string>
#include <thread>
#include <vector>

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

// Analyses take milliseconds; the deadline covers a loaded, instrumented run.
constexpr std::chrono::seconds kAnalysisDeadline{120};

// A swing of the Table 1 "original" vehicle, with `shift` (field units) added
// to its hard iron; the turntable starts at another mark each time.
std::string swing_csv(std::uint64_t seed, double shift = 0.0) {
  simulation::SwingSpec spec = simulation::preset("original").value();
  spec.sample_count = 720;
  spec.rotation.start_heading_deg = 23.0 * static_cast<double>(seed);
  spec.hard_iron += Eigen::Vector3d(0.6 * shift, 0.8 * shift, 0.0);
  return ingest::write_csv(simulation::simulate(spec, seed).value().table, "counts");
}

// The same vehicle's swing with the field in gauss (scale 1) or milligauss (1000).
std::string swing_in_unit(std::uint64_t seed, double per_gauss, const char* unit) {
  simulation::SwingSpec spec = simulation::preset("original").value();
  spec.sample_count = 720;
  // Table 1's raw scale to a gauss-sized field (0.215 G), then to the unit.
  const double to_unit = per_gauss / 30000.0;
  spec.soft_iron *= to_unit;
  spec.hard_iron *= to_unit;
  return ingest::write_csv(simulation::simulate(spec, seed).value().table, unit);
}

double field_radius() {
  const simulation::Table1Row& row = simulation::kTable1[0];
  return 0.5 * (row.rx + row.ry);
}

class FleetHistory : public testing::ServerTest {
 protected:
  std::int64_t upload(const ServerProcess& server, const std::string& device, const std::string& case_label,
                      const std::string& csv) {
    const Reply created = server.request(http::verb::post, "/api/v1/logs?device_id=" + device +
                                                               "&case_label=" + case_label, csv);
    EXPECT_EQ(created.status, 201) << created.body;
    const std::int64_t id = json::parse(created.body).at("log").at("id").get<std::int64_t>();
    const auto deadline = std::chrono::steady_clock::now() + kAnalysisDeadline;
    while (server.get("/api/v1/logs/" + std::to_string(id) + "/analysis").status == 202 &&
           std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return id;
  }

  static json get_json(const ServerProcess& server, const std::string& target, int status = 200) {
    const Reply reply = server.get(target);
    EXPECT_EQ(reply.status, status) << target << ": " << reply.body;
    return json::parse(reply.body, nullptr, false);
  }

  static json device(const json& list, const std::string& id) {
    for (const json& item : list.at("items"))
      if (item.at("device_id") == id) return item;
    ADD_FAILURE() << "no device " << id << " in " << list.dump();
    return json::object();
  }

  // The calibration_changed warnings of the log's stored result (GET .../analysis).
  static json stored_warnings(const ServerProcess& server, std::int64_t id) {
    const json doc = get_json(server, "/api/v1/logs/" + std::to_string(id) + "/analysis");
    json out = json::array();
    for (const json& warning : doc.at("warnings"))
      if (warning.at("code") == "calibration_changed") out.push_back(warning);
    return out;
  }

  // Reprocesses a device's logs as a batch job and waits for it.
  static void reprocess_device(const ServerProcess& server, const std::string& device) {
    const Reply queued = server.request(http::verb::post, "/api/v1/reprocess",
                                        R"({"filter":{"device_id":")" + device + R"("}})", "application/json");
    ASSERT_EQ(queued.status, 202) << queued.body;
    const std::string path = "/api/v1/jobs/" + std::to_string(json::parse(queued.body).at("job").at("id").get<std::int64_t>());
    const auto deadline = std::chrono::steady_clock::now() + kAnalysisDeadline;
    json job = get_json(server, path);
    while (job.at("state") != "succeeded" && job.at("state") != "failed" && std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      job = get_json(server, path);
    }
    ASSERT_EQ(job.at("state"), "succeeded") << job.dump();
  }

  static double due_gauge(const ServerProcess& server) {
    const std::string text = server.get("/metrics").body;
    const std::string name = "\nswinglab_devices_due ";
    const std::size_t at = text.find(name);
    EXPECT_NE(at, std::string::npos) << text;
    return at == std::string::npos ? -1.0 : std::stod(text.substr(at + name.size()));
  }
};

TEST_F(FleetHistory, TheStepIsFlaggedOnTheRightSwingAndTheDueListFollows) {
  std::vector<std::int64_t> van7;
  {
    ServerProcess server(db());
    const double shift = 0.02 * field_radius();
    for (std::uint64_t i = 0; i < 6; ++i) {
      van7.push_back(upload(server, "van-7", i < 4 ? "annual" : "after_repair", swing_csv(10 + i, i < 4 ? 0.0 : shift)));
    }
    for (std::uint64_t i = 0; i < 2; ++i) upload(server, "van-8", "annual", swing_csv(30 + i));
    upload(server, "van-9", "annual", swing_csv(40));
    upload(server, "van-9", "after_repair", swing_csv(41, shift));

    const json history = get_json(server, "/api/v1/devices/van-7/history");
    ASSERT_EQ(history.at("total"), 6);
    EXPECT_EQ(history.at("unit"), "counts");
    const json& items = history.at("items");
    EXPECT_TRUE(items[0].at("change").is_null());
    for (std::size_t i = 1; i < 6; ++i) {
      const json& change = items[i].at("change");
      EXPECT_EQ(change.at("reference_log_id"), van7[i - 1]);
      EXPECT_EQ(change.at("changed").get<bool>(), i == 4) << i << ": " << change.dump();
      EXPECT_EQ(items[i].at("warnings").size(), i == 4 ? 1U : 0U);
    }
    EXPECT_EQ(items[4].at("change").at("classification"), "hard_iron");
    EXPECT_NEAR(items[4].at("change").at("center_heading_deg").get<double>(), 1.146, 0.1);
    EXPECT_EQ(items[4].at("warnings")[0].at("code"), "calibration_changed");
    // The figures of each swing are there, in the log's unit.
    EXPECT_NEAR(items[0].at("field_magnitude").get<double>(), field_radius(), 0.005 * field_radius());
    EXPECT_NEAR(items[0].at("heading_rms_after_deg").get<double>(), 0.0, 0.3);
    EXPECT_TRUE(items[0].at("smith_before").is_object());

    // The stored result of the swing after the step carries the warning, with
    // the same figures as the history's change; no other swing's result does.
    for (std::size_t i = 0; i < 6; ++i) {
      const json warnings = stored_warnings(server, van7[i]);
      ASSERT_EQ(warnings.size(), i == 4 ? 1U : 0U) << i << ": " << warnings.dump();
    }
    const json on_result = stored_warnings(server, van7[4])[0];
    EXPECT_EQ(on_result.at("reference_log_id"), van7[3]);
    EXPECT_EQ(on_result.at("classification"), "hard_iron");
    EXPECT_EQ(on_result, items[4].at("warnings")[0]);
    for (const char* key : {"center_shift", "center_shift_sigma", "center_heading_deg", "reason"}) {
      EXPECT_EQ(on_result.at(key), items[4].at("change").at(key)) << key;
    }
    // The log list counts it among the result's warnings.
    const json listed = get_json(server, "/api/v1/logs?device_id=van-7&sort=id&order=asc");
    EXPECT_GE(listed.at("items")[4].at("analysis").at("warnings").get<int>(), 1) << listed.at("items")[4].dump();

    // Reprocessing the device's logs as a batch rebuilds the history: the
    // warning is still on the swing after the step, and only there.
    reprocess_device(server, "van-7");
    for (std::size_t i = 0; i < 6; ++i) {
      const json warnings = stored_warnings(server, van7[i]);
      ASSERT_EQ(warnings.size(), i == 4 ? 1U : 0U) << i << ": " << warnings.dump();
    }
    EXPECT_EQ(stored_warnings(server, van7[4])[0].at("reference_log_id"), van7[3]);
    EXPECT_EQ(get_json(server, "/api/v1/devices/van-7/history").at("items"), items);

    // Paging and filters list a part; the changes stay judged on the whole history.
    const json page = get_json(server, "/api/v1/devices/van-7/history?limit=2&offset=4");
    ASSERT_EQ(page.at("items").size(), 2U);
    EXPECT_EQ(page.at("items")[0].at("log_id"), van7[4]);
    EXPECT_TRUE(page.at("items")[0].at("change").at("changed").get<bool>());
    const json repaired = get_json(server, "/api/v1/devices/van-7/history?case_label=after_repair");
    EXPECT_EQ(repaired.at("total"), 2);
    get_json(server, "/api/v1/devices/no-such-van/history", 404);
    get_json(server, "/api/v1/devices?due=maybe", 400);

    // Within the interval, only the device whose last swing changed is due.
    const json fleet = get_json(server, "/api/v1/devices");
    EXPECT_EQ(fleet.at("total"), 3);
    EXPECT_FALSE(device(fleet, "van-7").at("due").get<bool>()) << device(fleet, "van-7").dump();
    EXPECT_FALSE(device(fleet, "van-8").at("due").get<bool>());
    EXPECT_TRUE(device(fleet, "van-9").at("due").get<bool>());
    EXPECT_EQ(device(fleet, "van-9").at("due_reasons"), json::array({"calibration changed at the last swing"}));
    EXPECT_EQ(device(fleet, "van-7").at("log_count"), 6);
    const json due = get_json(server, "/api/v1/devices?due=true");
    ASSERT_EQ(due.at("total"), 1);
    EXPECT_EQ(due.at("items")[0].at("device_id"), "van-9");
    EXPECT_EQ(due_gauge(server), 1.0);

    // The swing after the repair becomes van-7's baseline: later swings are compared with it.
    const Reply tagged = server.request(http::verb::patch, "/api/v1/logs/" + std::to_string(van7[1]),
                                        R"({"tags":["baseline"]})", "application/json");
    ASSERT_EQ(tagged.status, 200) << tagged.body;
    const json against = get_json(server, "/api/v1/devices/van-7/history").at("items");
    EXPECT_TRUE(against[1].at("baseline").get<bool>());
    EXPECT_TRUE(against[1].at("change").is_null());
    for (std::size_t i = 2; i < 6; ++i) {
      EXPECT_EQ(against[i].at("change").at("reference_log_id"), van7[1]);
      EXPECT_EQ(against[i].at("change").at("changed").get<bool>(), i >= 4) << i;
    }
  }
  // With a swing interval of zero every device is due, for that reason too.
  ServerProcess server(db(), {"--swing-interval-days", "0"});
  const json fleet = get_json(server, "/api/v1/devices?due=true");
  EXPECT_EQ(fleet.at("total"), 3);
  const json reasons = device(fleet, "van-8").at("due_reasons");
  EXPECT_EQ(reasons, json::array({"last swing older than the swing interval"}));
  EXPECT_EQ(due_gauge(server), 3.0);
}

TEST_F(FleetHistory, SwingsInGaussAndMilligaussAreComparedInMicrotesla) {
  ServerProcess server(db());
  upload(server, "van-g", "annual", swing_in_unit(50, 1.0, "G"));
  upload(server, "van-g", "annual", swing_in_unit(51, 1000.0, "mG"));
  const json history = get_json(server, "/api/v1/devices/van-g/history");
  EXPECT_EQ(history.at("unit"), "uT");
  EXPECT_TRUE(history.at("warnings").empty());
  const json& items = history.at("items");
  ASSERT_EQ(items.size(), 2U);
  // 0.2154 G is 21.54 uT whichever unit the file used; the same vehicle, so no change.
  const double expected = field_radius() / 30000.0 * 100.0;
  for (const json& item : items) EXPECT_NEAR(item.at("field_magnitude").get<double>(), expected, 0.005 * expected);
  EXPECT_EQ(items[1].at("stored_unit"), "mG");
  EXPECT_FALSE(items[1].at("change").at("changed").get<bool>()) << items[1].dump();
  // A counts log beside them cannot be converted: the history says so and judges nothing.
  upload(server, "van-g", "annual", swing_csv(52));
  const json mixed = get_json(server, "/api/v1/devices/van-g/history");
  EXPECT_TRUE(mixed.at("unit").is_null());
  ASSERT_EQ(mixed.at("warnings").size(), 1U);
  EXPECT_EQ(mixed.at("warnings")[0].at("code"), "mixed_units");
  EXPECT_TRUE(mixed.at("items")[2].at("change").is_null());
}

}  // namespace
}  // namespace swinglab::server
