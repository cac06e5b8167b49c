// Worker threads that take jobs from the SQLite job table and run them. The state
// lives in the database, so jobs survive restarts and can be shared by processes.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <expected>
#include <functional>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "pipeline/batch.hpp"
#include "pipeline/result_document.hpp"
#include "storage/store.hpp"

namespace swinglab::server::jobs {

struct JobEngineOptions {
  // Analysis is CPU-bound: one worker per core is the useful maximum.
  int workers = 2;
  // How often an idle worker looks for jobs queued by another process (the
  // in-process wake() is immediate); a second keeps the table query negligible.
  std::chrono::milliseconds poll_interval{1000};
  // A claimed job belongs to this engine until the lease ends; a crashed process's
  // jobs become claimable again after it. One analysis takes milliseconds and a
  // batch renews its lease, so a minute is ample and recovery stays prompt.
  std::chrono::seconds lease{60};
  // Running jobs' leases are renewed this often: a third of the lease leaves two
  // renewals of slack before another process may consider the job stale.
  std::chrono::milliseconds lease_renewal{20000};
  // Stale jobs of other, crashed processes are looked for this often (and at start).
  std::chrono::milliseconds stale_check_interval{30000};
  // When a Busy failure is retried, the next try waits this long.
  std::chrono::milliseconds busy_backoff{200};
  std::size_t series_points = pipeline::kStoredSeriesPoints;
  // 0: a batch reprocess runs as one job on the worker that claims it (one
  // server). N: its first run splits it into parts of N logs
  // (Store::split_batch_job), queued jobs that the workers of every server
  // sharing the database claim; the batch's worker helps with queued work and
  // finishes the batch when its last part has finished.
  std::size_t batch_part_logs = 0;
  // Called in the worker right after a job is claimed (tests count executions).
  std::function<void(const storage::JobRecord&)> on_claimed;
};

// What this engine has done since start.
struct JobEngineStats {
  std::int64_t claimed = 0;
  std::int64_t succeeded = 0;
  std::int64_t failed = 0;
  std::int64_t requeued = 0;  // returned to the queue by stop()
};

class JobEngine {
 public:
  // The store must outlive the engine and be safe to share between threads.
  explicit JobEngine(storage::Store& store, JobEngineOptions options = {});
  JobEngine(const JobEngine&) = delete;
  JobEngine& operator=(const JobEngine&) = delete;
  ~JobEngine();  // stop()

  // Re-queues jobs left running by a crashed process (recover_stale_jobs) and
  // starts the workers. Fails with the storage error of the recovery; calling
  // start twice is a bug (std::logic_error).
  std::expected<storage::StaleJobRecovery, storage::StorageError> start();

  // Wakes an idle worker at once (call after queueing a job).
  void wake();

  // Stops claiming, lets running analysis jobs finish, returns a running batch job
  // to the queue (its progress is in the database, so it resumes), and joins the
  // threads. Idempotent.
  void stop();

  JobEngineStats stats() const;

 private:
  void worker_loop();
  void maintenance_loop();
  void run_job(const storage::JobRecord& job);
  void run_analyze_job(const storage::JobRecord& job);
  void run_reprocess_job(const storage::JobRecord& job);
  void run_split_batch(const storage::JobRecord& job, const pipeline::ReprocessRequest& request);
  // Until every part of the batch has finished: runs a queued job when there
  // is one, else waits a poll interval. false when the engine stops first.
  bool help_until_parts_finish(const storage::JobRecord& job);
  void finish_split_batch(const storage::JobRecord& job, const std::vector<storage::JobRecord>& parts);
  void finish(const storage::JobRecord& job, storage::JobOutcome outcome, const std::string& error);
  // Writes a failed claim to stderr the first time its message is seen, so a
  // database that keeps refusing claims is reported without flooding the log.
  void log_claim_error(const storage::StorageError& error);
  bool stopping() const { return stopping_.load(); }

  storage::Store& store_;
  JobEngineOptions options_;
  std::atomic<bool> stopping_{false};
  bool started_ = false;
  mutable std::mutex mutex_;
  std::condition_variable wake_cv_;
  std::uint64_t wake_count_ = 0;
  std::set<std::int64_t> running_;  // ids whose lease this engine renews
  std::set<std::string> logged_claim_errors_;
  JobEngineStats stats_;
  std::vector<std::thread> workers_;
  std::thread maintenance_;
};

}  // namespace swinglab::server::jobs
