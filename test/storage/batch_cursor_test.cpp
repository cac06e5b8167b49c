// A batch job's cursor: each log's result and the job's progress are written in
// one transaction, a cursor never moves back, and a replaced result counts its
// revisions.
#include "storage/store.hpp"

#include "test/storage/backends.hpp"

#include <gtest/gtest.h>

#include <stdexcept>
#include <vector>

namespace swinglab::storage {
namespace {

using Kind = StorageError::Kind;

// Long enough that no lease expires while a test runs.
constexpr std::chrono::seconds kLease{600};

using testing_backends::OnEachBackend;

class BatchCursor : public OnEachBackend {};
SWINGLAB_ON_EACH_BACKEND(BatchCursor);
class AnalysisRevision : public OnEachBackend {};
SWINGLAB_ON_EACH_BACKEND(AnalysisRevision);

std::int64_t add_log(Store& store, int seed) {
  NewLog log;
  log.bytes = "log " + std::to_string(seed);
  log.samples[Channel::mx] = {1, 2, 3, 4, 5};
  log.samples[Channel::my] = {5, 4, 3, 2, 1};
  return store.insert_log(log).value().log.id;
}

// A reprocess job, claimed.
std::int64_t running_batch(Store& store) {
  const JobRecord job = store.create_job(JobKind::Reprocess, std::nullopt, "{}").value();
  const std::optional<JobRecord> claimed = store.claim_next_job(kLease).value();
  if (!claimed || claimed->id != job.id) throw std::runtime_error("the batch job was not claimed");
  return job.id;
}

NewAnalysis result(const std::string& text) { return NewAnalysis{"v1", "default", text}; }

TEST_P(BatchCursor, StepSavesTheResultAndMovesTheCursorTogether) {
  Store store = open_store();
  const std::int64_t a = add_log(store, 1);
  const std::int64_t b = add_log(store, 2);
  const std::int64_t job = running_batch(store);
  ASSERT_TRUE(store.update_job_progress(job, JobProgress{.total = 2, .through = b}).has_value());

  const JobProgress first = store.record_batch_step(job, {a, BatchStepKind::Analysed, result("{\"a\":1}")}).value();
  EXPECT_EQ(first, (JobProgress{.done = 1, .total = 2, .cursor = a, .through = b}));
  const JobProgress second = store.record_batch_step(job, {b, BatchStepKind::Failed, result("{\"b\":0}")}).value();
  EXPECT_EQ(second, (JobProgress{.done = 2, .total = 2, .failed = 1, .cursor = b, .through = b}));
  EXPECT_EQ(store.get_job(job).value().progress, second);
  EXPECT_EQ(store.find_analysis(a, "v1", "default").value()->result, "{\"a\":1}");
  EXPECT_EQ(store.find_analysis(b, "v1", "default").value()->result, "{\"b\":0}");
}

TEST_P(BatchCursor, CursorNeverMovesBackSoNoLogIsSavedTwice) {
  Store store = open_store();
  const std::int64_t a = add_log(store, 1);
  const std::int64_t b = add_log(store, 2);
  const std::int64_t job = running_batch(store);
  ASSERT_TRUE(store.record_batch_step(job, {b, BatchStepKind::Analysed, result("first")}).has_value());

  for (std::int64_t log : {a, b}) {
    const auto again = store.record_batch_step(job, {log, BatchStepKind::Analysed, result("second")});
    ASSERT_FALSE(again.has_value());
    EXPECT_EQ(again.error().kind, Kind::Conflict);
  }
  // The refused steps wrote nothing.
  EXPECT_FALSE(store.find_analysis(a, "v1", "default").value().has_value());
  EXPECT_EQ(store.find_analysis(b, "v1", "default").value()->result, "first");
  EXPECT_EQ(store.find_analysis(b, "v1", "default").value()->revision, 1);
  EXPECT_EQ(store.get_job(job).value().progress.done, 1);
}

TEST_P(BatchCursor, DeletedLogIsNotFoundWithAResultAndCountsAsSkippedWithout) {
  Store store = open_store();
  const std::int64_t a = add_log(store, 1);
  const std::int64_t job = running_batch(store);
  ASSERT_TRUE(store.delete_log(a).has_value());

  const auto with_result = store.record_batch_step(job, {a, BatchStepKind::Analysed, result("x")});
  ASSERT_FALSE(with_result.has_value());
  EXPECT_EQ(with_result.error().kind, Kind::NotFound);
  EXPECT_EQ(store.get_job(job).value().progress, JobProgress{});  // rolled back

  const JobProgress skipped = store.record_batch_step(job, {a, BatchStepKind::Skipped}).value();
  EXPECT_EQ(skipped, (JobProgress{.skipped = 1, .cursor = a}));
  const auto invalid = store.record_batch_step(job, {a + 1, BatchStepKind::Skipped, result("x")});
  ASSERT_FALSE(invalid.has_value());
  EXPECT_EQ(invalid.error().kind, Kind::Invalid);
}

TEST_P(BatchCursor, OnlyARunningJobRecordsSteps) {
  Store store = open_store();
  const std::int64_t a = add_log(store, 1);
  const JobRecord queued = store.create_job(JobKind::Reprocess, std::nullopt, "{}").value();
  EXPECT_EQ(store.record_batch_step(queued.id, {a, BatchStepKind::Skipped}).error().kind, Kind::Conflict);
  EXPECT_EQ(store.update_job_progress(queued.id, JobProgress{.total = 1}).error().kind, Kind::Conflict);
  EXPECT_EQ(store.record_batch_step(999, {a, BatchStepKind::Skipped}).error().kind, Kind::NotFound);
}

TEST_P(BatchCursor, FullProgressSurvivesRequeueAndClaim) {
  Store store = open_store();
  const std::int64_t job = running_batch(store);
  const JobProgress progress{.done = 7, .total = 12, .failed = 2, .skipped = 3, .cursor = 41, .through = 50};
  ASSERT_TRUE(store.update_job_progress(job, progress).has_value());
  EXPECT_EQ(store.update_job_progress(job, JobProgress{.skipped = -1}).error().kind, Kind::Invalid);
  EXPECT_EQ(store.requeue_job(job).value().progress, progress);
  EXPECT_EQ(store.claim_next_job(kLease).value()->progress, progress);
}

TEST_P(BatchCursor, StepsOfAGroupAreSavedAndCountedWithTheCursorMovedOnce) {
  Store store = open_store();
  const std::int64_t a = add_log(store, 1);
  const std::int64_t b = add_log(store, 2);
  const std::int64_t c = add_log(store, 3);
  const std::int64_t job = running_batch(store);
  ASSERT_TRUE(store.update_job_progress(job, JobProgress{.total = 4, .skipped = 1, .through = c}).has_value());

  const std::vector<BatchStep> group{{a, BatchStepKind::Analysed, result("{\"a\":1}")},
                                     {b, BatchStepKind::Failed, result("{\"b\":0}")},
                                     {c, BatchStepKind::Failed}};
  const JobProgress progress = store.record_batch_steps(job, group).value();
  EXPECT_EQ(progress, (JobProgress{.done = 3, .total = 4, .failed = 2, .skipped = 1, .cursor = c, .through = c}));
  EXPECT_EQ(store.get_job(job).value().progress, progress);
  EXPECT_EQ(store.find_analysis(a, "v1", "default").value()->result, "{\"a\":1}");
  EXPECT_EQ(store.find_analysis(b, "v1", "default").value()->result, "{\"b\":0}");
  EXPECT_EQ(store.find_analysis(b, "v1", "default").value()->revision, 1);
  EXPECT_FALSE(store.find_analysis(c, "v1", "default").value().has_value());
  // The cursor is past every log of the group now.
  EXPECT_EQ(store.record_batch_steps(job, std::vector<BatchStep>{{b, BatchStepKind::Skipped}}).error().kind,
            Kind::Conflict);
  EXPECT_EQ(store.record_batch_steps(job, {}).value(), progress);
}

TEST_P(BatchCursor, AGroupWithADeletedLogSavesNothing) {
  Store store = open_store();
  const std::int64_t a = add_log(store, 1);
  const std::int64_t b = add_log(store, 2);
  const std::int64_t c = add_log(store, 3);
  const std::int64_t job = running_batch(store);
  ASSERT_TRUE(store.delete_log(b).has_value());
  const std::vector<BatchStep> group{{a, BatchStepKind::Analysed, result("a")},
                                     {b, BatchStepKind::Analysed, result("b")},
                                     {c, BatchStepKind::Analysed, result("c")}};

  const auto recorded = store.record_batch_steps(job, group);
  ASSERT_FALSE(recorded.has_value());
  EXPECT_EQ(recorded.error().kind, Kind::NotFound);
  EXPECT_EQ(store.get_job(job).value().progress, JobProgress{});  // rolled back, cursor included
  EXPECT_FALSE(store.find_analysis(a, "v1", "default").value().has_value());
  EXPECT_EQ(store.save_batch_results(group).error().kind, Kind::NotFound);
  EXPECT_FALSE(store.find_analysis(a, "v1", "default").value().has_value());

  const std::vector<BatchStep> without_b{group[0], group[2]};
  ASSERT_TRUE(store.save_batch_results(without_b).has_value());
  EXPECT_EQ(store.find_analysis(a, "v1", "default").value()->result, "a");
  EXPECT_EQ(store.find_analysis(c, "v1", "default").value()->result, "c");
}

TEST_P(BatchCursor, AGroupOutOfLogOrderIsInvalid) {
  Store store = open_store();
  const std::int64_t a = add_log(store, 1);
  const std::int64_t b = add_log(store, 2);
  const std::int64_t job = running_batch(store);
  const std::vector<BatchStep> backwards{{b, BatchStepKind::Analysed, result("b")},
                                         {a, BatchStepKind::Analysed, result("a")}};
  EXPECT_EQ(store.record_batch_steps(job, backwards).error().kind, Kind::Invalid);
  EXPECT_FALSE(store.find_analysis(b, "v1", "default").value().has_value());
}

class BatchParts : public OnEachBackend {};
SWINGLAB_ON_EACH_BACKEND(BatchParts);

TEST_P(BatchParts, APartsStepsAndCountsAddToItsBatch) {
  Store store = open_store();
  std::vector<std::int64_t> logs;
  for (int i = 0; i < 5; ++i) logs.push_back(add_log(store, 10 + i));
  const std::int64_t batch = running_batch(store);
  // Logs 0-2 in the first part, 3-4 in the second.
  const std::vector<JobProgress> scopes = {JobProgress{.total = 3, .through = logs[2]},
                                           JobProgress{.total = 2, .cursor = logs[2], .through = logs[4]}};
  const std::vector<JobRecord> parts = store.split_batch_job(batch, scopes).value();
  ASSERT_EQ(parts.size(), 2U);
  EXPECT_EQ(parts[0].parent_id, batch);
  EXPECT_EQ(parts[1].state, JobState::Queued);
  EXPECT_EQ(parts[1].progress, scopes[1]);
  EXPECT_EQ(store.batch_parts(batch).value(), parts);
  EXPECT_EQ(store.get_job(batch).value().progress, (JobProgress{.total = 5, .through = logs[4]}));
  EXPECT_EQ(store.split_batch_job(batch, scopes).error().kind, Kind::Conflict);

  // Both parts are claimed (by any worker) and record their logs.
  const JobRecord first = store.claim_next_job(kLease).value().value();
  const JobRecord second = store.claim_next_job(kLease).value().value();
  EXPECT_EQ(first.id, parts[0].id);
  EXPECT_EQ(second.id, parts[1].id);
  ASSERT_TRUE(store.record_batch_step(second.id, {logs[3], BatchStepKind::Failed, result("{}")}).has_value());
  const std::vector<BatchStep> steps = {{logs[0], BatchStepKind::Analysed, result("{}")},
                                        {logs[1], BatchStepKind::Skipped}};
  auto recorded = store.record_batch_steps(first.id, steps);
  ASSERT_TRUE(recorded.has_value()) << recorded.error().message;
  // A resumed part rewrites its counts: only the change reaches the batch.
  JobProgress rewritten = store.get_job(second.id).value().progress;
  rewritten.skipped += 1;
  ASSERT_TRUE(store.update_job_progress(second.id, rewritten).has_value());
  EXPECT_EQ(store.get_job(batch).value().progress,
            (JobProgress{.done = 2, .total = 5, .failed = 1, .skipped = 2, .through = logs[4]}));
  EXPECT_TRUE(store.batch_parts(parts[0].id).value().empty());  // a part has no parts
}

TEST_P(BatchParts, PartsMustCoverAscendingDisjointRangesOfARunningJob) {
  Store store = open_store();
  const std::int64_t a = add_log(store, 1);
  const std::int64_t b = add_log(store, 2);
  const JobRecord queued = store.create_job(JobKind::Reprocess, std::nullopt, "{}").value();
  const std::vector<JobProgress> one = {JobProgress{.total = 2, .through = b}};
  EXPECT_EQ(store.split_batch_job(queued.id, one).error().kind, Kind::Conflict);
  const std::int64_t batch = store.claim_next_job(kLease).value().value().id;
  ASSERT_EQ(batch, queued.id);
  EXPECT_EQ(store.split_batch_job(batch, {}).error().kind, Kind::Invalid);
  const std::vector<JobProgress> overlapping = {JobProgress{.total = 2, .through = b},
                                                JobProgress{.total = 1, .cursor = a, .through = b}};
  EXPECT_EQ(store.split_batch_job(batch, overlapping).error().kind, Kind::Invalid);
  const std::vector<JobProgress> open_ended = {JobProgress{.total = 2}};
  EXPECT_EQ(store.split_batch_job(batch, open_ended).error().kind, Kind::Invalid);
  EXPECT_TRUE(store.batch_parts(batch).value().empty());
}

TEST_P(AnalysisRevision, EachReplacingSaveAddsOne) {
  Store store = open_store();
  const std::int64_t a = add_log(store, 1);
  EXPECT_EQ(store.save_analysis(a, "v1", "default", "one").value().revision, 1);
  EXPECT_EQ(store.save_analysis(a, "v1", "default", "two").value().revision, 2);
  EXPECT_EQ(store.save_analysis(a, "v1", "other", "one").value().revision, 1);
  const std::int64_t job = running_batch(store);
  ASSERT_TRUE(store.record_batch_step(job, {a, BatchStepKind::Analysed, result("three")}).has_value());
  const AnalysisRecord stored = store.find_analysis(a, "v1", "default").value().value();
  EXPECT_EQ(stored.result, "three");
  EXPECT_EQ(stored.revision, 3);
}

}  // namespace
}  // namespace swinglab::storage
