// The job table's state machine: claim order, legal and illegal transitions,
// progress, stale-job recovery, listing, and concurrent claiming.
#include "storage/store.hpp"

#include "test/storage/backends.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <filesystem>
#include <mutex>
#include <set>
#include <thread>

namespace swinglab::storage {
namespace {

namespace fs = std::filesystem;
using Kind = StorageError::Kind;
using namespace std::chrono_literals;

// Long enough that no lease expires while a test runs.
constexpr std::chrono::seconds kLease{600};

using testing_backends::OnEachBackend;

class Jobs : public OnEachBackend {};
SWINGLAB_ON_EACH_BACKEND(Jobs);

std::int64_t add_log(Store& store, int seed) {
  NewLog log;
  log.bytes = "log " + std::to_string(seed);
  log.samples[Channel::mx] = {1, 2, 3, 4, 5};
  log.samples[Channel::my] = {5, 4, 3, 2, 1};
  return store.insert_log(log).value().log.id;
}

TEST_P(Jobs, ClaimTakesOldestQueuedFirstAndCountsAttempts) {
  Store store = open_store();
  const std::int64_t log = add_log(store, 1);
  auto a = store.create_job(JobKind::Analyze, log, "a").value();
  auto b = store.create_job(JobKind::Reprocess, std::nullopt, "b").value();
  EXPECT_EQ(a.state, JobState::Queued);
  EXPECT_EQ(a.attempts, 0);
  EXPECT_FALSE(a.started_at.has_value());

  auto first = store.claim_next_job(kLease);
  ASSERT_TRUE(first.has_value()) << first.error().message;
  ASSERT_TRUE(first->has_value());
  EXPECT_EQ((*first)->id, a.id);
  EXPECT_EQ((*first)->state, JobState::Running);
  EXPECT_EQ((*first)->attempts, 1);
  EXPECT_TRUE((*first)->started_at.has_value());
  ASSERT_TRUE((*first)->lease_expires_at.has_value());
  EXPECT_GT(*(*first)->lease_expires_at, *(*first)->started_at);

  auto second = store.claim_next_job(kLease).value();
  ASSERT_TRUE(second.has_value());
  EXPECT_EQ(second->id, b.id);
  EXPECT_EQ(second->kind, JobKind::Reprocess);
  EXPECT_EQ(second->payload, "b");
  EXPECT_EQ(store.claim_next_job(kLease).value(), std::nullopt);
}

TEST_P(Jobs, FinishOnlyFromRunning) {
  Store store = open_store();
  auto job = store.create_job(JobKind::Analyze, std::nullopt, "{}").value();
  auto early = store.finish_job(job.id, JobOutcome::Succeeded);
  ASSERT_FALSE(early.has_value());
  EXPECT_EQ(early.error().kind, Kind::Conflict);
  EXPECT_EQ(early.error().message, "cannot finish job " + std::to_string(job.id) + ": it is queued, not running");

  ASSERT_TRUE(store.claim_next_job(kLease).value().has_value());
  auto done = store.finish_job(job.id, JobOutcome::Succeeded, "ignored for success");
  ASSERT_TRUE(done.has_value()) << done.error().message;
  EXPECT_EQ(done->state, JobState::Succeeded);
  EXPECT_TRUE(done->finished_at.has_value());
  EXPECT_FALSE(done->lease_expires_at.has_value());
  EXPECT_FALSE(done->error.has_value());

  auto twice = store.finish_job(job.id, JobOutcome::Failed, "late");
  ASSERT_FALSE(twice.has_value());
  EXPECT_EQ(twice.error().kind, Kind::Conflict);
  EXPECT_EQ(store.requeue_job(job.id).error().kind, Kind::Conflict);
  EXPECT_EQ(store.get_job(job.id).value(), *done);
  EXPECT_EQ(store.finish_job(4242, JobOutcome::Succeeded).error().kind, Kind::NotFound);
}

TEST_P(Jobs, FailedJobKeepsItsReason) {
  Store store = open_store();
  auto job = store.create_job(JobKind::Analyze, std::nullopt, "{}").value();
  ASSERT_TRUE(store.claim_next_job(kLease).value().has_value());
  auto failed = store.finish_job(job.id, JobOutcome::Failed, "fit: points are collinear");
  ASSERT_TRUE(failed.has_value());
  EXPECT_EQ(failed->state, JobState::Failed);
  EXPECT_EQ(failed->error, "fit: points are collinear");
  EXPECT_EQ(store.claim_next_job(kLease).value(), std::nullopt);  // never retried
}

TEST_P(Jobs, RequeueReturnsRunningJobWithoutCountingTheAttempt) {
  Store store = open_store();
  auto job = store.create_job(JobKind::Analyze, std::nullopt, "{}").value();
  EXPECT_EQ(store.requeue_job(job.id).error().kind, Kind::Conflict);
  ASSERT_TRUE(store.claim_next_job(kLease).value().has_value());
  auto requeued = store.requeue_job(job.id);
  ASSERT_TRUE(requeued.has_value()) << requeued.error().message;
  EXPECT_EQ(requeued->state, JobState::Queued);
  EXPECT_EQ(requeued->attempts, 0);
  EXPECT_FALSE(requeued->started_at.has_value());
  EXPECT_FALSE(requeued->lease_expires_at.has_value());
  auto again = store.claim_next_job(kLease).value();
  ASSERT_TRUE(again.has_value());
  EXPECT_EQ(again->id, job.id);
  EXPECT_EQ(again->attempts, 1);
}

TEST_P(Jobs, ProgressAndLeaseOnlyWhileRunning) {
  Store store = open_store();
  auto job = store.create_job(JobKind::Reprocess, std::nullopt, "{}").value();
  EXPECT_EQ(store.update_job_progress(job.id, 1, 10, 0).error().kind, Kind::Conflict);
  EXPECT_EQ(store.extend_job_lease(job.id, kLease).error().kind, Kind::Conflict);
  auto claimed = store.claim_next_job(1s).value().value();
  ASSERT_TRUE(store.update_job_progress(job.id, 7, 10, 2).has_value());
  EXPECT_EQ(store.get_job(job.id).value().progress, (JobProgress{7, 10, 2}));
  EXPECT_EQ(store.update_job_progress(job.id, -1, 10, 0).error().kind, Kind::Invalid);
  ASSERT_TRUE(store.extend_job_lease(job.id, kLease).has_value());
  EXPECT_GT(store.get_job(job.id).value().lease_expires_at.value(), claimed.lease_expires_at.value());
  EXPECT_EQ(store.update_job_progress(999, 1, 1, 1).error().kind, Kind::NotFound);
}

TEST_P(Jobs, RecoversStaleJobsAfterACrash) {
  Store store = open_store();
  const auto now = std::chrono::system_clock::now();
  const auto later = now + 1h;  // every short lease below has ended by then
  auto retry = store.create_job(JobKind::Analyze, std::nullopt, "retry", 2).value();
  auto exhausted = store.create_job(JobKind::Analyze, std::nullopt, "exhausted", 1).value();
  auto alive = store.create_job(JobKind::Analyze, std::nullopt, "alive", 1).value();
  ASSERT_EQ(store.claim_next_job(1s).value()->id, retry.id);
  ASSERT_EQ(store.claim_next_job(1s).value()->id, exhausted.id);
  ASSERT_EQ(store.claim_next_job(24h).value()->id, alive.id);

  auto recovery = store.recover_stale_jobs(later);
  ASSERT_TRUE(recovery.has_value()) << recovery.error().message;
  EXPECT_EQ(recovery->requeued, 1);
  EXPECT_EQ(recovery->failed, 1);

  auto requeued = store.get_job(retry.id).value();
  EXPECT_EQ(requeued.state, JobState::Queued);
  EXPECT_EQ(requeued.attempts, 1);
  auto failed = store.get_job(exhausted.id).value();
  EXPECT_EQ(failed.state, JobState::Failed);
  ASSERT_TRUE(failed.error.has_value());
  EXPECT_NE(failed.error->find("abandoned while running"), std::string::npos) << *failed.error;
  EXPECT_NE(failed.error->find("after 1 of 1 attempts"), std::string::npos) << *failed.error;
  EXPECT_EQ(store.get_job(alive.id).value().state, JobState::Running);

  // Second crash of the retried job: now out of attempts.
  ASSERT_EQ(store.claim_next_job(1s).value()->attempts, 2);
  recovery = store.recover_stale_jobs(later);
  EXPECT_EQ(recovery->requeued, 0);
  EXPECT_EQ(recovery->failed, 1);
  EXPECT_EQ(store.get_job(retry.id).value().state, JobState::Failed);
  EXPECT_EQ(store.recover_stale_jobs(now).value().requeued, 0);
}

TEST_P(Jobs, ListsNewestFirstAndCountsByState) {
  Store store = open_store();
  std::vector<std::int64_t> ids;
  for (int i = 0; i < 5; ++i) ids.push_back(store.create_job(JobKind::Analyze, std::nullopt, "{}").value().id);
  auto running = store.claim_next_job(kLease).value().value();
  ASSERT_TRUE(store.finish_job(store.claim_next_job(kLease).value()->id, JobOutcome::Failed, "x").has_value());
  EXPECT_EQ(store.count_jobs_by_state().value(), (JobCounts{.queued = 3, .running = 1, .succeeded = 0, .failed = 1}));

  auto all = store.list_jobs(std::nullopt, Page{.limit = 2, .offset = 0});
  ASSERT_TRUE(all.has_value());
  EXPECT_EQ(all->total, 5);
  ASSERT_EQ(all->rows.size(), 2U);
  EXPECT_EQ(all->rows[0].id, ids[4]);
  EXPECT_EQ(all->rows[1].id, ids[3]);
  auto queued = store.list_jobs(JobState::Queued, Page{.limit = 10, .offset = 0}).value();
  EXPECT_EQ(queued.total, 3);
  auto only_running = store.list_jobs(JobState::Running).value();
  ASSERT_EQ(only_running.rows.size(), 1U);
  EXPECT_EQ(only_running.rows[0].id, running.id);
  EXPECT_EQ(store.list_jobs(std::nullopt, Page{.limit = 0, .offset = 0}).error().kind, Kind::Invalid);
}

TEST_P(Jobs, CreateRefusesUnknownLogAndBadAttempts) {
  Store store = open_store();
  auto missing = store.create_job(JobKind::Analyze, 12345, "{}");
  ASSERT_FALSE(missing.has_value());
  EXPECT_EQ(missing.error().kind, Kind::NotFound);
  EXPECT_EQ(store.create_job(JobKind::Analyze, std::nullopt, "{}", 0).error().kind, Kind::Invalid);
  EXPECT_EQ(store.count_jobs_by_state().value(), JobCounts{});
  EXPECT_EQ(job_state_from_string("running"), JobState::Running);
  EXPECT_EQ(job_kind_from_string("reprocess"), JobKind::Reprocess);
  EXPECT_EQ(job_state_from_string("paused"), std::nullopt);
}

TEST_P(Jobs, ConcurrentWorkersClaimEachJobOnce) {
  {
    Store store = open_store();
    constexpr int kJobs = 200;
    constexpr int kWorkers = 6;
    for (int i = 0; i < kJobs; ++i) ASSERT_TRUE(store.create_job(JobKind::Analyze, std::nullopt, "{}").has_value());
    std::mutex mutex;
    std::multiset<std::int64_t> claimed;
    std::atomic<int> errors{0};
    std::vector<std::thread> workers;
    for (int w = 0; w < kWorkers; ++w) {
      workers.emplace_back([&] {
        while (true) {
          auto job = store.claim_next_job(kLease);
          if (!job) { ++errors; return; }
          if (!*job) return;
          if (!store.finish_job((*job)->id, JobOutcome::Succeeded)) ++errors;
          std::lock_guard lock(mutex);
          claimed.insert((*job)->id);
        }
      });
    }
    for (std::thread& worker : workers) worker.join();
    EXPECT_EQ(errors.load(), 0);
    EXPECT_EQ(claimed.size(), static_cast<std::size_t>(kJobs));
    EXPECT_EQ(std::set<std::int64_t>(claimed.begin(), claimed.end()).size(), static_cast<std::size_t>(kJobs));
    EXPECT_EQ(store.count_jobs_by_state().value().succeeded, kJobs);
  }
}

}  // namespace
}  // namespace swinglab::storage
