// Where a batch starts and resumes: the logs after its cursor up to its highest
// id, and an honest total when logs were deleted while it was interrupted.
#include <gtest/gtest.h>

#include <vector>

#include "pipeline/batch.hpp"

namespace swinglab::pipeline {
namespace {

std::vector<std::int64_t> pending(const std::vector<std::int64_t>& ids, const storage::JobProgress& progress) {
  const std::span<const std::int64_t> rest = pending_logs(ids, progress);
  return {rest.begin(), rest.end()};
}

TEST(BatchScope, FreshBatchCoversEveryListedLogThroughTheHighest) {
  const std::vector<std::int64_t> ids = {3, 5, 8, 13};
  const storage::JobProgress scope = batch_scope(ids, {});
  EXPECT_EQ(scope, (storage::JobProgress{.total = 4, .through = 13}));
  EXPECT_EQ(pending(ids, scope), ids);
  EXPECT_EQ(batch_scope({}, {}), storage::JobProgress{});
  EXPECT_TRUE(pending({}, batch_scope({}, {})).empty());
}

TEST(BatchScope, ResumeContinuesAfterTheCursorNotAfterACount) {
  // Ten logs, five done (cursor at 5), then logs 2 and 4 (done) were deleted:
  // an index of 5 into the new list would skip logs 6 and 7.
  const std::vector<std::int64_t> ids = {1, 3, 5, 6, 7, 8, 9, 10};
  const storage::JobProgress saved{.done = 5, .total = 10, .cursor = 5, .through = 10};
  const storage::JobProgress scope = batch_scope(ids, saved);
  EXPECT_EQ(scope, saved);
  EXPECT_EQ(pending(ids, scope), (std::vector<std::int64_t>{6, 7, 8, 9, 10}));
}

TEST(BatchScope, LogsDeletedBeforeTheBatchReachedThemAreSkipped) {
  // Logs 7 and 9 were deleted while the batch was stopped at cursor 5.
  const std::vector<std::int64_t> ids = {1, 2, 3, 4, 5, 6, 8, 10};
  const storage::JobProgress saved{.done = 4, .total = 10, .failed = 1, .skipped = 1, .cursor = 5, .through = 10};
  const storage::JobProgress scope = batch_scope(ids, saved);
  EXPECT_EQ(scope, (storage::JobProgress{.done = 4, .total = 10, .failed = 1, .skipped = 3, .cursor = 5, .through = 10}));
  EXPECT_EQ(pending(ids, scope), (std::vector<std::int64_t>{6, 8, 10}));
  EXPECT_EQ(scope.done + scope.skipped + static_cast<std::int64_t>(pending(ids, scope).size()), scope.total);
}

TEST(BatchScope, LogsUploadedAfterTheStartAreNotPartOfTheBatch) {
  const std::vector<std::int64_t> ids = {1, 2, 3, 4, 20, 21};
  const storage::JobProgress saved{.done = 2, .total = 4, .cursor = 2, .through = 4};
  const storage::JobProgress scope = batch_scope(ids, saved);
  EXPECT_EQ(scope.total, 4);
  EXPECT_EQ(pending(ids, scope), (std::vector<std::int64_t>{3, 4}));
}

TEST(BatchScope, OldLogThatStartedToMatchRaisesTheTotal) {
  // Log 3 was edited to match the filter while the batch was stopped.
  const std::vector<std::int64_t> ids = {1, 2, 3, 4};
  const storage::JobProgress saved{.done = 1, .total = 3, .cursor = 1, .through = 4};
  const storage::JobProgress scope = batch_scope(ids, saved);
  EXPECT_EQ(scope.total, 4);
  EXPECT_EQ(scope.skipped, 0);
  EXPECT_EQ(pending(ids, scope), (std::vector<std::int64_t>{2, 3, 4}));
}

TEST(BatchScope, AFinishedBatchHasNothingPending) {
  const std::vector<std::int64_t> ids = {1, 2, 3};
  const storage::JobProgress saved{.done = 3, .total = 3, .cursor = 3, .through = 3};
  EXPECT_TRUE(pending(ids, batch_scope(ids, saved)).empty());
  EXPECT_EQ(batch_scope(ids, saved), saved);
}

TEST(BatchParts, RunsOfConsecutiveIdsEachAfterThePreviousPartsLastLog) {
  const std::vector<std::int64_t> ids = {2, 3, 5, 8, 13, 21, 34};
  const std::vector<storage::JobProgress> parts = batch_parts_of(ids, 3);
  ASSERT_EQ(parts.size(), 3U);
  EXPECT_EQ(parts[0], (storage::JobProgress{.total = 3, .through = 5}));
  EXPECT_EQ(parts[1], (storage::JobProgress{.total = 3, .cursor = 5, .through = 21}));
  EXPECT_EQ(parts[2], (storage::JobProgress{.total = 1, .cursor = 21, .through = 34}));
  // Each part resumes over exactly its own logs.
  std::vector<std::int64_t> covered;
  for (const storage::JobProgress& part : parts) {
    for (std::int64_t id : pending_logs(ids, part)) covered.push_back(id);
    EXPECT_EQ(batch_scope(ids, part), part);
  }
  EXPECT_EQ(covered, ids);
  EXPECT_TRUE(batch_parts_of({}, 3).empty());
  EXPECT_EQ(batch_parts_of(ids, 0).size(), ids.size());
}

}  // namespace
}  // namespace swinglab::pipeline
