// A batch analysed on several threads saves exactly what one thread saves:
// the same result for every log, the same failures in id order, the cursor at
// the last log; stopping early leaves a cursor with every log before it saved.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <map>
#include <string>

#include "analysis/swing_analysis.hpp"
#include "pipeline/batch.hpp"
#include "simulation/presets.hpp"
#include "simulation/simulator.hpp"
#include "storage/store.hpp"

namespace swinglab::pipeline {
namespace {

constexpr int kLogs = 14;
constexpr int kRefusedEvery = 5;  // logs 5 and 10 hold one repeated sample: refused

class ParallelBatch : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = std::filesystem::temp_directory_path() /
            ("swinglab-parallel-batch-" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + "-" +
             ::testing::UnitTest::GetInstance()->current_test_info()->name() + ".db");
    std::filesystem::remove(path_);
    storage::Result<storage::Store> opened = storage::Store::open(path_.string());
    ASSERT_TRUE(opened.has_value()) << opened.error().message;
    store_.emplace(std::move(*opened));
    const char* presets[] = {"original", "hard1", "hard2", "soft1", "soft2", "combined"};
    for (int i = 1; i <= kLogs; ++i) {
      auto spec = simulation::preset(presets[i % 6]);
      ASSERT_TRUE(spec.has_value());
      spec->sample_count = 720;
      auto log = simulation::simulate(*spec, static_cast<std::uint64_t>(100 + i));
      ASSERT_TRUE(log.has_value());
      storage::NewLog new_log;
      new_log.samples = log->table;
      if (i % kRefusedEvery == 0) {
        for (Channel channel : {Channel::mx, Channel::my}) {
          std::fill(new_log.samples[channel].begin(), new_log.samples[channel].end(), 12.5);
        }
      }
      new_log.bytes = "simulated log " + std::to_string(i);
      storage::Result<storage::InsertOutcome> inserted = store_->insert_log(new_log);
      ASSERT_TRUE(inserted.has_value()) << inserted.error().message;
    }
  }
  void TearDown() override {
    store_.reset();
    for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(path_.string() + suffix);
  }

  // Every log's saved result text by id.
  std::map<std::int64_t, std::string> results() {
    std::map<std::int64_t, std::string> out;
    for (std::int64_t id = 1; id <= kLogs; ++id) {
      auto stored = store_->latest_analysis(id, std::string(analysis::kAnalysisVersion));
      EXPECT_TRUE(stored.has_value());
      if (stored && *stored) out[id] = (*stored)->result;
    }
    return out;
  }

  std::filesystem::path path_;
  std::optional<storage::Store> store_;
};

TEST_F(ParallelBatch, ThreeThreadsSaveWhatOneThreadSaves) {
  BatchCallbacks one;
  std::expected<BatchResult, PipelineError> serial = run_batch(*store_, {}, {}, one);
  ASSERT_TRUE(serial.has_value()) << serial.error().message;
  const std::map<std::int64_t, std::string> expected = results();
  ASSERT_EQ(expected.size(), static_cast<std::size_t>(kLogs));

  BatchCallbacks three;
  three.analysis_threads = 3;
  std::vector<std::int64_t> progress_cursors;
  three.on_progress = [&](const storage::JobProgress& p) { progress_cursors.push_back(p.cursor.value_or(0)); };
  std::expected<BatchResult, PipelineError> parallel = run_batch(*store_, {}, {}, three);
  ASSERT_TRUE(parallel.has_value()) << parallel.error().message;
  EXPECT_EQ(parallel->progress.done, kLogs);
  EXPECT_EQ(parallel->progress.failed, kLogs / kRefusedEvery);
  EXPECT_EQ(parallel->progress.cursor, kLogs);
  ASSERT_EQ(parallel->failures.size(), serial->failures.size());
  for (std::size_t i = 0; i < parallel->failures.size(); ++i) {
    EXPECT_EQ(parallel->failures[i].log_id, kRefusedEvery * static_cast<std::int64_t>(i + 1));
    EXPECT_EQ(parallel->failures[i].message, serial->failures[i].message);
  }
  // Committed in id order: the cursor only ever moves forward.
  EXPECT_TRUE(std::is_sorted(progress_cursors.begin(), progress_cursors.end()));
  const std::map<std::int64_t, std::string> again = results();
  ASSERT_EQ(again.size(), expected.size());
  for (const auto& [id, text] : expected) EXPECT_EQ(again.at(id), text) << "log " << id;  // to the byte
}

TEST_F(ParallelBatch, StoppingEarlyLeavesEveryLogBeforeTheCursorSaved) {
  BatchCallbacks callbacks;
  callbacks.analysis_threads = 4;
  int checks = 0;
  callbacks.should_stop = [&] { return ++checks > 6; };  // six logs, then stop
  std::expected<BatchResult, PipelineError> batch = run_batch(*store_, {}, {}, callbacks);
  ASSERT_TRUE(batch.has_value()) << batch.error().message;
  EXPECT_TRUE(batch->stopped);
  EXPECT_EQ(batch->progress.done, 6);
  EXPECT_EQ(batch->progress.cursor, 6);
  const std::map<std::int64_t, std::string> saved = results();
  for (std::int64_t id = 1; id <= kLogs; ++id) EXPECT_EQ(saved.contains(id), id <= 6) << "log " << id;
}

}  // namespace
}  // namespace swinglab::pipeline
