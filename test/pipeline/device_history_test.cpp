// The calibration_changed warning on stored results, with known truth: simulated
// histories of one vehicle with a hard-iron step of 2 % of the field after the
// fourth swing, and noise-only histories. The warning must sit on the log after
// the step, name the log before it, and follow the results when they are
// analysed out of order, reprocessed as a batch (several threads, a new
// analysis version) or when an earlier swing's result changes.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "analysis/swing_analysis.hpp"
#include "pipeline/analyze.hpp"
#include "pipeline/batch.hpp"
#include "pipeline/device_history.hpp"
#include "simulation/presets.hpp"
#include "simulation/simulator.hpp"
#include "storage/store.hpp"

namespace swinglab::pipeline {
namespace {

using nlohmann::json;

double field_radius() {
  const simulation::Table1Row& row = simulation::kTable1[0];
  return 0.5 * (row.rx + row.ry);
}

// A swing of the Table 1 "original" vehicle with `shift` (field units) added
// to its hard iron; the turntable starts at another mark each time.
SampleTable swing(std::uint64_t seed, double shift = 0.0) {
  simulation::SwingSpec spec = simulation::preset("original").value();
  spec.sample_count = 720;
  spec.rotation.start_heading_deg = 23.0 * static_cast<double>(seed);
  spec.hard_iron += Eigen::Vector3d(0.6 * shift, 0.8 * shift, 0.0);
  return simulation::simulate(spec, seed).value().table;
}

class DeviceHistoryWarnings : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = std::filesystem::temp_directory_path() /
            ("swinglab-device-history-" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + "-" +
             ::testing::UnitTest::GetInstance()->current_test_info()->name() + ".db");
    remove_files();
    storage::Result<storage::Store> opened = storage::Store::open(path_.string());
    ASSERT_TRUE(opened.has_value()) << opened.error().message;
    store_.emplace(std::move(*opened));
  }
  void TearDown() override {
    store_.reset();
    remove_files();
  }
  void remove_files() {
    for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(path_.string() + suffix);
  }

  std::int64_t insert(const std::string& device, SampleTable samples, std::optional<std::string> uploaded_at = {}) {
    storage::NewLog log;
    log.samples = std::move(samples);
    log.bytes = "swing " + std::to_string(++inserted_);
    log.metadata.device_id = device;
    log.metadata.unit = "counts";
    log.uploaded_at = std::move(uploaded_at);
    storage::Result<storage::InsertOutcome> stored = store_->insert_log(log);
    EXPECT_TRUE(stored.has_value()) << stored.error().message;
    return stored ? stored->log.id : 0;
  }

  // Six swings of one van, the last two after a 2 % hard-iron step.
  std::vector<std::int64_t> insert_step_history(const std::string& device = "van-7") {
    std::vector<std::int64_t> ids;
    for (std::uint64_t i = 0; i < 6; ++i) ids.push_back(insert(device, swing(10 + i, i < 4 ? 0.0 : 0.02 * field_radius())));
    return ids;
  }

  void analyse(std::int64_t id) {
    std::expected<RunOutcome, PipelineError> run = run_analysis(*store_, id, {});
    ASSERT_TRUE(run.has_value()) << run.error().message;
  }

  storage::AnalysisRecord stored(std::int64_t id) {
    storage::Result<std::optional<storage::AnalysisRecord>> row =
        store_->latest_analysis(id, std::string(analysis::kAnalysisVersion));
    EXPECT_TRUE(row.has_value() && row->has_value()) << id;
    return row && *row ? **row : storage::AnalysisRecord{};
  }

  // The calibration_changed warnings of the log's stored result.
  std::vector<json> warnings_of(std::int64_t id) {
    const json doc = json::parse(stored(id).result);
    std::vector<json> out;
    for (const json& warning : doc.at("warnings")) {
      if (warning.at("code") == "calibration_changed") out.push_back(warning);
    }
    return out;
  }

  // Expects the warning on ids[4] against ids[3] and none on the other logs.
  void expect_step_flagged(const std::vector<std::int64_t>& ids) {
    for (std::size_t i = 0; i < ids.size(); ++i) {
      const std::vector<json> warnings = warnings_of(ids[i]);
      if (i != 4) {
        EXPECT_TRUE(warnings.empty()) << "log " << i << ": " << json(warnings).dump();
        continue;
      }
      ASSERT_EQ(warnings.size(), 1U);
      const json& w = warnings[0];
      EXPECT_EQ(w.at("reference_log_id"), ids[3]);
      EXPECT_EQ(w.at("classification"), "hard_iron");
      EXPECT_TRUE(w.at("changed").get<bool>());
      EXPECT_EQ(w.at("unit"), "counts");
      // 2 % of the field: atan(0.02) = 1.146 deg of heading, many sigmas.
      EXPECT_NEAR(w.at("center_shift").get<double>(), 0.02 * field_radius(), 0.002 * field_radius());
      EXPECT_NEAR(w.at("center_heading_deg").get<double>(), 1.146, 0.1);
      EXPECT_GT(w.at("center_shift").get<double>(), 10.0 * w.at("center_shift_sigma").get<double>());
      EXPECT_NE(w.at("message").get<std::string>().find("since log " + std::to_string(ids[3])), std::string::npos);
    }
  }

  std::filesystem::path path_;
  std::optional<storage::Store> store_;
  int inserted_ = 0;
};

TEST_F(DeviceHistoryWarnings, TheLogAfterAHardIronStepCarriesTheWarningOnItsStoredResult) {
  const std::vector<std::int64_t> ids = insert_step_history();
  for (std::int64_t id : ids) analyse(id);
  expect_step_flagged(ids);
  // The history the API lists judges the same: one function writes both.
  storage::Result<DeviceHistory> history = device_history(*store_, "van-7");
  ASSERT_TRUE(history.has_value());
  ASSERT_EQ(history->swings.size(), 6U);
  EXPECT_FALSE(history->swings[0].comparison.has_value());
  for (std::size_t i = 1; i < 6; ++i) EXPECT_EQ(history->swings[i].changed(), i == 4) << i;
  EXPECT_EQ(json::parse(calibration_warning_text(*history->swings[4].comparison)), warnings_of(ids[4])[0]);
  // Analysing a log again is idempotent: the same document, warning included.
  const std::string before = stored(ids[4]).result;
  analyse(ids[4]);
  EXPECT_EQ(stored(ids[4]).result, before);
  // A log without a device is never compared.
  const std::int64_t loose = insert("", swing(20, 0.05 * field_radius()));
  analyse(loose);
  EXPECT_TRUE(warnings_of(loose).empty());
}

TEST_F(DeviceHistoryWarnings, NothingIsFlaggedOnANoiseOnlyHistoryOfAHundredSwings) {
  std::vector<std::int64_t> ids;
  for (std::uint64_t i = 0; i < 100; ++i) ids.push_back(insert("van-quiet", swing(1000 + i)));
  for (std::int64_t id : ids) analyse(id);
  for (std::int64_t id : ids) EXPECT_TRUE(warnings_of(id).empty()) << "log " << id;
  // And after a batch reprocess on several threads, still none.
  BatchCallbacks callbacks;
  callbacks.analysis_threads = 3;
  std::expected<BatchResult, PipelineError> batch = run_batch(*store_, {}, {}, callbacks);
  ASSERT_TRUE(batch.has_value()) << batch.error().message;
  for (std::int64_t id : ids) EXPECT_TRUE(warnings_of(id).empty()) << "log " << id;
  storage::Result<DeviceHistory> history = device_history(*store_, "van-quiet");
  ASSERT_TRUE(history.has_value());
  for (const DeviceSwing& swing : history->swings) EXPECT_FALSE(swing.changed()) << swing.log.id;
}

TEST_F(DeviceHistoryWarnings, NoEarlierSwingNoWarning) {
  // The first swing of a device has nothing to be compared with, whatever its iron.
  const std::int64_t first = insert("van-new", swing(30, 0.05 * field_radius()));
  analyse(first);
  EXPECT_TRUE(warnings_of(first).empty());
}

TEST_F(DeviceHistoryWarnings, ABatchWithANewAnalysisVersionPutsTheWarningsOnTheRightLogs) {
  // Results of an older analysis version only: the current version's history is empty.
  const std::vector<std::int64_t> ids = insert_step_history();
  for (std::int64_t id : ids) ASSERT_TRUE(store_->save_analysis(id, "0-old", "default", R"({"status":"ok"})"));
  BatchCallbacks callbacks;
  callbacks.analysis_threads = 3;  // analysed ahead in parallel, judged at the commit
  std::expected<BatchResult, PipelineError> batch = run_batch(*store_, {}, {}, callbacks);
  ASSERT_TRUE(batch.has_value()) << batch.error().message;
  EXPECT_EQ(batch->progress.done, 6);
  expect_step_flagged(ids);
  // Reprocessing again changes nothing.
  std::vector<std::string> first;
  for (std::int64_t id : ids) first.push_back(stored(id).result);
  ASSERT_TRUE(run_batch(*store_, {}, {}, callbacks).has_value());
  for (std::size_t i = 0; i < ids.size(); ++i) EXPECT_EQ(stored(ids[i]).result, first[i]) << i;
}

TEST_F(DeviceHistoryWarnings, ABatchOutOfUploadOrderIsRefreshedAtTheEnd) {
  // The step swing was stored first (lowest id) but recorded after the clean
  // swings: the batch commits it before its earlier swings have results.
  const std::int64_t step = insert("van-old", swing(44, 0.02 * field_radius()), "2025-04-01T10:00:00.000Z");
  std::vector<std::int64_t> clean;
  for (int i = 0; i < 3; ++i) {
    clean.push_back(insert("van-old", swing(40 + static_cast<std::uint64_t>(i)),
                           "2025-0" + std::to_string(i + 1) + "-01T10:00:00.000Z"));
  }
  const std::int64_t after = insert("van-old", swing(45, 0.02 * field_radius()), "2025-05-01T10:00:00.000Z");
  ASSERT_TRUE(run_batch(*store_, {}, {}, {}).has_value());
  const std::vector<json> flagged = warnings_of(step);
  ASSERT_EQ(flagged.size(), 1U);
  EXPECT_EQ(flagged[0].at("reference_log_id"), clean.back());
  for (std::int64_t id : clean) EXPECT_TRUE(warnings_of(id).empty());
  EXPECT_TRUE(warnings_of(after).empty());
}

TEST_F(DeviceHistoryWarnings, ABatchCommittingDevicesTogetherJudgesAsOneLogAtATime) {
  // Logs without a device, then two vans with a step each uploaded
  // interleaved, then a third van's two swings in a row: the batch commits
  // several logs per transaction, and commits a group before a device seen in
  // it comes again.
  const auto upload = [&] {
    std::vector<std::int64_t> loose, van_a, van_b, van_c;
    for (std::uint64_t i = 0; i < 3; ++i) loose.push_back(insert("", swing(50 + i)));
    for (std::uint64_t i = 0; i < 6; ++i) {
      const double shift = i < 4 ? 0.0 : 0.02 * field_radius();
      van_a.push_back(insert("van-a", swing(60 + i, shift)));
      van_b.push_back(insert("van-b", swing(70 + i, shift)));
    }
    van_c.push_back(insert("van-c", swing(80)));
    van_c.push_back(insert("van-c", swing(81, 0.02 * field_radius())));
    return std::vector<std::vector<std::int64_t>>{loose, van_a, van_b, van_c};
  };
  const std::vector<std::vector<std::int64_t>> ids = upload();
  const std::int64_t last = ids.back().back();
  BatchCallbacks callbacks;
  callbacks.analysis_threads = 3;
  std::expected<BatchResult, PipelineError> batch = run_batch(*store_, {}, {}, callbacks);
  ASSERT_TRUE(batch.has_value()) << batch.error().message;
  EXPECT_EQ(batch->progress.done, last);
  expect_step_flagged(ids[1]);
  expect_step_flagged(ids[2]);
  EXPECT_TRUE(warnings_of(ids[3][0]).empty());
  ASSERT_EQ(warnings_of(ids[3][1]).size(), 1U);
  EXPECT_EQ(warnings_of(ids[3][1])[0].at("reference_log_id"), ids[3][0]);
  std::map<std::int64_t, std::string> batched;
  for (std::int64_t id = 1; id <= last; ++id) batched[id] = stored(id).result;

  // The same logs in a fresh database, each analysed and saved on its own in
  // id order: the same documents, warnings included, to the byte.
  store_.reset();
  remove_files();
  storage::Result<storage::Store> reopened = storage::Store::open(path_.string());
  ASSERT_TRUE(reopened.has_value()) << reopened.error().message;
  store_.emplace(std::move(*reopened));
  inserted_ = 0;
  ASSERT_EQ(upload(), ids);
  for (std::int64_t id = 1; id <= last; ++id) {
    analyse(id);
    EXPECT_EQ(stored(id).result, batched.at(id)) << "log " << id;
  }
}

TEST_F(DeviceHistoryWarnings, LaterLogsFollowWhenTheyWereAnalysedFirst) {
  // Two workers: the log after the step finished before the swings before it.
  const std::vector<std::int64_t> ids = insert_step_history();
  analyse(ids[4]);
  EXPECT_TRUE(warnings_of(ids[4]).empty());  // nothing earlier was analysed yet
  analyse(ids[5]);
  for (std::size_t i = 0; i < 4; ++i) analyse(ids[i]);
  expect_step_flagged(ids);
}

TEST_F(DeviceHistoryWarnings, AReplacedEarlierResultMovesTheReference) {
  const std::vector<std::int64_t> ids = insert_step_history();
  for (std::int64_t id : ids) analyse(id);
  // The swing before the step is refused now (as a new analysis version might):
  // the step is judged against the accepted swing before it.
  const storage::AnalysisRecord before_step = stored(ids[3]);
  ASSERT_TRUE(store_->save_analysis(ids[3], before_step.analysis_version, before_step.parameters_key,
                                    R"({"status":"refused","error":{"kind":"not_an_ellipse","message":"x"}})"));
  std::expected<std::vector<storage::AnalysisRecord>, PipelineError> refreshed =
      refresh_calibration_warnings(*store_, "van-7", ids[3]);
  ASSERT_TRUE(refreshed.has_value()) << refreshed.error().message;
  ASSERT_EQ(refreshed->size(), 1U);
  EXPECT_EQ(refreshed->front().log_id, ids[4]);
  ASSERT_EQ(warnings_of(ids[4]).size(), 1U);
  EXPECT_EQ(warnings_of(ids[4])[0].at("reference_log_id"), ids[2]);
  // A second refresh finds everything current and writes nothing.
  refreshed = refresh_calibration_warnings(*store_, "van-7");
  ASSERT_TRUE(refreshed.has_value());
  EXPECT_TRUE(refreshed->empty());
  // Re-analysing the swing brings the reference back.
  analyse(ids[3]);
  expect_step_flagged(ids);
}

TEST_F(DeviceHistoryWarnings, TheLatestBaselineBeforeASwingIsItsReference) {
  const std::vector<std::int64_t> ids = insert_step_history();
  for (std::int64_t id : ids) {
    storage::LogPatch patch;
    if (id == ids[1] || id == ids[4]) patch.tags = std::vector<std::string>{std::string(kBaselineTag)};
    ASSERT_TRUE(store_->update_log_metadata(id, patch).has_value());
  }
  for (std::int64_t id : ids) analyse(id);
  storage::Result<DeviceHistory> history = device_history(*store_, "van-7");
  ASSERT_TRUE(history.has_value());
  const std::vector<DeviceSwing>& swings = history->swings;
  EXPECT_FALSE(swings[1].comparison.has_value());  // a baseline is not compared
  EXPECT_EQ(swings[2].comparison->reference_log_id, ids[1]);
  EXPECT_EQ(swings[3].comparison->reference_log_id, ids[1]);
  // The second baseline (after the step) is the reference from then on: no change.
  EXPECT_FALSE(swings[4].comparison.has_value());
  EXPECT_EQ(swings[5].comparison->reference_log_id, ids[4]);
  EXPECT_FALSE(swings[5].changed());
  for (std::int64_t id : ids) EXPECT_TRUE(warnings_of(id).empty()) << id;
}

// Metadata edits that change what a swing compares with refresh the stored
// warnings at once (the server calls refresh_after_log_change after PATCH and
// DELETE), not at the device's next analysis.
TEST_F(DeviceHistoryWarnings, TaggingMovingAndDeletingALogRefreshTheWarnings) {
  const std::vector<std::int64_t> ids = insert_step_history();
  for (std::int64_t id : ids) analyse(id);
  expect_step_flagged(ids);
  auto edit = [&](std::int64_t id, const storage::LogPatch& patch) {
    storage::Result<storage::LogRecord> before = store_->get_log(id);
    ASSERT_TRUE(before.has_value());
    storage::Result<storage::LogRecord> after = store_->update_log_metadata(id, patch);
    ASSERT_TRUE(after.has_value());
    ASSERT_TRUE(refresh_after_log_change(*store_, *before, *after).has_value());
  };
  // The swing after the step becomes the baseline: it is no longer compared.
  edit(ids[4], {.tags = std::vector<std::string>{std::string(kBaselineTag)}});
  for (std::int64_t id : ids) EXPECT_TRUE(warnings_of(id).empty()) << id;
  edit(ids[4], {.tags = std::vector<std::string>{}});
  expect_step_flagged(ids);
  // Moved to another vehicle: the next swing of van-7 now shows the step.
  edit(ids[4], {.device_id = "van-8"});
  EXPECT_TRUE(warnings_of(ids[4]).empty());
  ASSERT_EQ(warnings_of(ids[5]).size(), 1U);
  EXPECT_EQ(warnings_of(ids[5])[0].at("reference_log_id"), ids[3]);
  edit(ids[4], {.device_id = "van-7"});
  expect_step_flagged(ids);
  // Deleted: the same.
  storage::Result<storage::LogRecord> removed = store_->get_log(ids[4]);
  ASSERT_TRUE(removed.has_value());
  ASSERT_TRUE(store_->delete_log(ids[4]).has_value());
  ASSERT_TRUE(refresh_after_log_change(*store_, *removed, std::nullopt).has_value());
  ASSERT_EQ(warnings_of(ids[5]).size(), 1U);
  EXPECT_EQ(warnings_of(ids[5])[0].at("reference_log_id"), ids[3]);
  // A note changes nothing and reads no history.
  const std::string kept = stored(ids[5]).result;
  edit(ids[5], {.notes = "after the repair"});
  EXPECT_EQ(stored(ids[5]).result, kept);
}

TEST_F(DeviceHistoryWarnings, TheDueRuleReadsTheLastSwing) {
  const std::vector<std::int64_t> ids = insert_step_history();
  for (std::int64_t id : ids) analyse(id);
  storage::Result<std::vector<DeviceStatus>> fleet = fleet_status(*store_, {}, std::chrono::system_clock::now());
  ASSERT_TRUE(fleet.has_value());
  ASSERT_EQ(fleet->size(), 1U);
  // The last swing is unchanged against the step swing before it, and recent.
  EXPECT_FALSE(fleet->front().due()) << fleet->front().due_reasons.size();
  EXPECT_EQ(fleet->front().last_swing->log.id, ids[5]);
  const std::int64_t late = insert("van-7", swing(99, 0.04 * field_radius()));
  analyse(late);
  fleet = fleet_status(*store_, {}, std::chrono::system_clock::now());
  ASSERT_TRUE(fleet.has_value());
  EXPECT_EQ(fleet->front().due_reasons, std::vector<std::string>{"calibration changed at the last swing"});
  fleet = fleet_status(*store_, {.swing_interval_days = 0.0}, std::chrono::system_clock::now() + std::chrono::hours(1));
  ASSERT_TRUE(fleet.has_value());
  EXPECT_EQ(fleet->front().due_reasons.front(), "last swing older than the swing interval");
}

}  // namespace
}  // namespace swinglab::pipeline
