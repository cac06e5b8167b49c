// A batch analysed on several threads saves exactly what one thread saves:
// the same result for every log, the same failures in id order, the cursor at
// the last log; stopping early leaves a cursor with every log before it saved.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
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

TEST_F(ParallelBatch, ALogDeletedMidBatchIsSkippedAndEveryOtherLogSavedOnce) {
  BatchCallbacks one;
  ASSERT_TRUE(run_batch(*store_, {}, {}, one).has_value());
  const std::map<std::int64_t, std::string> expected = results();
  // Each log's revision before the batch, which saves each once more.
  std::map<std::int64_t, std::int64_t> revision;
  for (std::int64_t id = 1; id <= kLogs; ++id) {
    revision[id] = store_->latest_analysis(id, std::string(analysis::kAnalysisVersion)).value()->revision;
  }

  constexpr std::int64_t kDeleted = 8;
  BatchCallbacks callbacks;
  callbacks.analysis_threads = 3;
  int checks = 0;
  // Before log 9 is taken: log 8 has been analysed and waits, with logs 1 to
  // 7, in a commit group that is not full yet.
  callbacks.should_stop = [&] {
    if (++checks == kDeleted + 1) {
      EXPECT_TRUE(store_->delete_log(kDeleted).has_value());
    }
    return false;
  };
  std::expected<BatchResult, PipelineError> batch = run_batch(*store_, {}, {}, callbacks);
  ASSERT_TRUE(batch.has_value()) << batch.error().message;
  EXPECT_EQ(batch->progress.done, kLogs - 1);
  EXPECT_EQ(batch->progress.skipped, 1);
  EXPECT_EQ(batch->progress.failed, kLogs / kRefusedEvery);
  EXPECT_EQ(batch->progress.cursor, kLogs);
  for (std::int64_t id = 1; id <= kLogs; ++id) {
    auto stored = store_->latest_analysis(id, std::string(analysis::kAnalysisVersion));
    if (id == kDeleted) {
      ASSERT_FALSE(stored.has_value());
      EXPECT_EQ(stored.error().kind, storage::StorageError::Kind::NotFound);
      continue;
    }
    ASSERT_TRUE(stored.has_value() && stored->has_value()) << "log " << id;
    EXPECT_EQ((*stored)->revision, revision[id] + 1) << "log " << id;  // saved exactly once
    EXPECT_EQ((*stored)->result, expected.at(id)) << "log " << id;
  }
}

TEST_F(ParallelBatch, AJobStoppedMidGroupResumesFromItsCursorWithNoLogTwiceOrSkipped) {
  BatchCallbacks one;
  ASSERT_TRUE(run_batch(*store_, {}, {}, one).has_value());
  const std::map<std::int64_t, std::string> expected = results();
  ASSERT_TRUE(store_->create_job(storage::JobKind::Reprocess, std::nullopt, "{}").has_value());
  const std::optional<storage::JobRecord> job = store_->claim_next_job(std::chrono::seconds(600)).value();
  ASSERT_TRUE(job.has_value());

  BatchCallbacks callbacks;
  callbacks.analysis_threads = 2;
  callbacks.job_id = job->id;
  int checks = 0;
  callbacks.should_stop = [&] { return ++checks > 9; };  // nine logs, then stop, inside one group
  std::expected<BatchResult, PipelineError> first = run_batch(*store_, {}, job->progress, callbacks);
  ASSERT_TRUE(first.has_value()) << first.error().message;
  EXPECT_TRUE(first->stopped);
  const storage::JobProgress stopped = store_->get_job(job->id).value().progress;
  EXPECT_EQ(stopped, first->progress);
  EXPECT_EQ(stopped.done, 9);
  EXPECT_EQ(stopped.cursor, 9);
  EXPECT_EQ(stopped.total, kLogs);

  callbacks.should_stop = {};
  std::expected<BatchResult, PipelineError> resumed = run_batch(*store_, {}, stopped, callbacks);
  ASSERT_TRUE(resumed.has_value()) << resumed.error().message;
  EXPECT_FALSE(resumed->stopped);
  const storage::JobProgress done = store_->get_job(job->id).value().progress;
  EXPECT_EQ(done, resumed->progress);
  EXPECT_EQ(done.done, kLogs);
  EXPECT_EQ(done.failed, kLogs / kRefusedEvery);
  EXPECT_EQ(done.skipped, 0);
  EXPECT_EQ(done.cursor, kLogs);
  // Each log saved by exactly one of the two runs, after the first batch's save.
  for (std::int64_t id = 1; id <= kLogs; ++id) {
    const storage::AnalysisRecord stored =
        store_->latest_analysis(id, std::string(analysis::kAnalysisVersion)).value().value();
    EXPECT_EQ(stored.revision, 2) << "log " << id;
    EXPECT_EQ(stored.result, expected.at(id)) << "log " << id;
  }
}

}  // namespace
}  // namespace swinglab::pipeline
