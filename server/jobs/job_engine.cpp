// Job workers over the SQLite job table: claim, run, finish; leases renewed while
// a job runs; stale jobs of crashed processes re-queued.
#include "server/jobs/job_engine.hpp"

#include <algorithm>
#include <iostream>
#include <stdexcept>
#include <string>
#include <utility>

#include "pipeline/analyze.hpp"
#include "pipeline/batch.hpp"

namespace swinglab::server::jobs {
namespace {

// Finishing a job is retried this often on Busy; if it still fails the job stays
// running until its lease ends and recovery re-queues it (the result is saved and
// idempotent, so running it again is harmless).
constexpr int kFinishRetries = 5;

}  // namespace

JobEngine::JobEngine(storage::Store& store, JobEngineOptions options)
    : store_(store), options_(std::move(options)) {}

JobEngine::~JobEngine() { stop(); }

std::expected<storage::StaleJobRecovery, storage::StorageError> JobEngine::start() {
  if (started_) throw std::logic_error("JobEngine::start called twice");
  storage::Result<storage::StaleJobRecovery> recovered =
      store_.recover_stale_jobs(std::chrono::system_clock::now());
  if (!recovered) return std::unexpected(recovered.error());
  started_ = true;
  const int count = std::max(1, options_.workers);
  for (int i = 0; i < count; ++i) workers_.emplace_back([this] { worker_loop(); });
  maintenance_ = std::thread([this] { maintenance_loop(); });
  return *recovered;
}

void JobEngine::wake() {
  {
    std::lock_guard lock(mutex_);
    ++wake_count_;
  }
  wake_cv_.notify_all();
}

void JobEngine::stop() {
  {
    std::lock_guard lock(mutex_);
    stopping_.store(true);
  }
  wake_cv_.notify_all();
  for (std::thread& worker : workers_) {
    if (worker.joinable()) worker.join();
  }
  if (maintenance_.joinable()) maintenance_.join();
}

JobEngineStats JobEngine::stats() const {
  std::lock_guard lock(mutex_);
  return stats_;
}

void JobEngine::worker_loop() {
  while (!stopping()) {
    std::uint64_t seen = 0;
    {
      std::lock_guard lock(mutex_);
      seen = wake_count_;
    }
    storage::Result<std::optional<storage::JobRecord>> claimed = store_.claim_next_job(options_.lease);
    if (claimed && *claimed) {
      // Claimed as the engine stops (another worker may just have put it
      // back): hand it back untouched for the next start.
      if (stopping()) {
        (void)store_.requeue_job((*claimed)->id);
        break;
      }
      run_job(**claimed);
      continue;
    }
    if (!claimed) log_claim_error(claimed.error());
    // Nothing queued (or the database is busy): sleep until woken or the poll
    // interval passes, whichever is first. A wake() since `seen` returns at once.
    std::unique_lock lock(mutex_);
    wake_cv_.wait_for(lock, options_.poll_interval, [&] { return stopping_.load() || wake_count_ != seen; });
  }
}

void JobEngine::log_claim_error(const storage::StorageError& error) {
  {
    std::lock_guard lock(mutex_);
    if (!logged_claim_errors_.insert(error.message).second) return;
  }
  std::cerr << "error: job engine: cannot claim a job: " << error.message << '\n';
}

void JobEngine::maintenance_loop() {
  using Clock = std::chrono::steady_clock;
  Clock::time_point next_renewal = Clock::now() + options_.lease_renewal;
  Clock::time_point next_stale_check = Clock::now() + options_.stale_check_interval;
  std::unique_lock lock(mutex_);
  while (!stopping_.load()) {
    wake_cv_.wait_until(lock, std::min(next_renewal, next_stale_check), [&] { return stopping_.load(); });
    if (stopping_.load()) break;
    const Clock::time_point now = Clock::now();
    if (now >= next_renewal) {
      next_renewal = now + options_.lease_renewal;
      const std::set<std::int64_t> running = running_;
      lock.unlock();
      // A job may finish between the copy and the call: Conflict then, harmless.
      for (std::int64_t id : running) (void)store_.extend_job_lease(id, options_.lease);
      lock.lock();
    }
    if (now >= next_stale_check) {
      next_stale_check = now + options_.stale_check_interval;
      lock.unlock();
      storage::Result<storage::StaleJobRecovery> recovered =
          store_.recover_stale_jobs(std::chrono::system_clock::now());
      lock.lock();
      if (recovered && recovered->requeued > 0) {
        ++wake_count_;
        wake_cv_.notify_all();
      }
    }
  }
}

void JobEngine::run_job(const storage::JobRecord& job) {
  {
    std::lock_guard lock(mutex_);
    running_.insert(job.id);
    ++stats_.claimed;
  }
  if (options_.on_claimed) options_.on_claimed(job);
  if (job.kind == storage::JobKind::Reprocess) {
    run_reprocess_job(job);
  } else {
    run_analyze_job(job);
  }
  std::lock_guard lock(mutex_);
  running_.erase(job.id);
}

void JobEngine::run_analyze_job(const storage::JobRecord& job) {
  std::expected<pipeline::AnalysisParameters, pipeline::ParametersError> parameters = pipeline::parse_analysis_parameters(job.payload);
  if (!parameters) {
    finish(job, storage::JobOutcome::Failed, "invalid analysis parameters: " + parameters.error().message);
    return;
  }
  if (!job.log_id) {
    finish(job, storage::JobOutcome::Failed, "analyze job names no log");
    return;
  }
  // Busy is retried here, each try counting as an attempt against max_attempts
  // (the claim counted the first); bad data and missing logs fail at once.
  int attempts = job.attempts;
  std::expected<pipeline::RunOutcome, pipeline::PipelineError> outcome = pipeline::run_analysis(store_, *job.log_id, *parameters, options_.series_points);
  while (!outcome && outcome.error().retryable() && attempts < job.max_attempts && !stopping()) {
    std::this_thread::sleep_for(options_.busy_backoff);
    ++attempts;
    outcome = pipeline::run_analysis(store_, *job.log_id, *parameters, options_.series_points);
  }
  if (!outcome) {
    const pipeline::PipelineError& error = outcome.error();
    if (error.retryable() && stopping()) {
      // Shutting down mid-retry: the job goes back to the queue for the next start.
      if (store_.requeue_job(job.id)) {
        std::lock_guard lock(mutex_);
        ++stats_.requeued;
        return;
      }
    }
    std::string message = std::string(pipeline::to_string(error.kind)) + ": " + error.message;
    if (error.retryable()) message += " (after " + std::to_string(attempts) + " attempts)";
    finish(job, storage::JobOutcome::Failed, message);
    return;
  }
  if (outcome->refusal) {
    finish(job, storage::JobOutcome::Failed,
           std::string("analysis refused: ") + std::string(analysis::to_string(outcome->refusal->kind)) + ": " +
               outcome->refusal->message);
    return;
  }
  finish(job, storage::JobOutcome::Succeeded, {});
}

void JobEngine::run_reprocess_job(const storage::JobRecord& job) {
  std::expected<pipeline::ReprocessRequest, pipeline::ParametersError> request = pipeline::parse_reprocess_request(job.payload);
  if (!request) {
    finish(job, storage::JobOutcome::Failed, "invalid reprocess request: " + request.error().message);
    return;
  }
  // A batch to share is split into parts; a part, like an unshared batch,
  // runs below as a batch of its own over its scope (its progress).
  if (!job.parent_id && options_.batch_part_logs > 0) {
    run_split_batch(job, *request);
    return;
  }
  pipeline::BatchCallbacks callbacks;
  callbacks.should_stop = [this] { return stopping(); };
  // Each log's result is saved with the job's cursor, so the progress in the
  // database is always exact and a retry resumes from it.
  callbacks.job_id = job.id;
  callbacks.analysis_threads = 0;  // a batch is the long job: every core analyses
  int attempts = job.attempts;
  std::expected<pipeline::BatchResult, pipeline::PipelineError> batch = pipeline::run_batch(store_, *request, job.progress, callbacks);
  while (!batch && batch.error().retryable() && attempts < job.max_attempts && !stopping()) {
    std::this_thread::sleep_for(options_.busy_backoff);
    ++attempts;
    storage::Result<storage::JobRecord> saved = store_.get_job(job.id);
    if (!saved) continue;
    batch = pipeline::run_batch(store_, *request, saved->progress, callbacks);
  }
  if ((batch && batch->stopped) || (!batch && batch.error().retryable() && stopping())) {
    if (store_.requeue_job(job.id)) {
      std::lock_guard lock(mutex_);
      ++stats_.requeued;
      return;
    }
  }
  if (!batch) {
    finish(job, storage::JobOutcome::Failed,
           std::string(to_string(batch.error().kind)) + ": " + batch.error().message);
    return;
  }
  // Logs refused by the analysis are counted in progress.failed and have their
  // refusal stored as their result; the batch itself succeeded.
  finish(job, storage::JobOutcome::Succeeded, {});
}

void JobEngine::run_split_batch(const storage::JobRecord& job, const pipeline::ReprocessRequest& request) {
  storage::Result<std::vector<storage::JobRecord>> parts = store_.batch_parts(job.id);
  if (parts && parts->empty()) {
    // The first run: the logs are listed once and the parts queued; a batch
    // resumed after a crash finds its parts and only waits for them.
    storage::Result<std::vector<std::int64_t>> ids = store_.find_log_ids(request.filter);
    if (!ids) {
      finish(job, storage::JobOutcome::Failed, "cannot list the batch's logs: " + ids.error().message);
      return;
    }
    if (ids->empty()) {
      (void)store_.update_job_progress(job.id, storage::JobProgress{});
      finish(job, storage::JobOutcome::Succeeded, {});
      return;
    }
    const std::vector<storage::JobProgress> scopes = pipeline::batch_parts_of(*ids, options_.batch_part_logs);
    parts = store_.split_batch_job(job.id, scopes);
    wake();  // this server's idle workers join at once; the others' poll
  }
  if (!parts) {
    finish(job, storage::JobOutcome::Failed, "cannot split the batch into parts: " + parts.error().message);
    return;
  }
  if (help_until_parts_finish(job)) return;
  if (store_.requeue_job(job.id)) {
    std::lock_guard lock(mutex_);
    ++stats_.requeued;
  }
}

bool JobEngine::help_until_parts_finish(const storage::JobRecord& job) {
  while (!stopping()) {
    std::uint64_t seen = 0;
    {
      std::lock_guard lock(mutex_);
      seen = wake_count_;
    }
    storage::Result<std::vector<storage::JobRecord>> parts = store_.batch_parts(job.id);
    const bool finished = parts && std::all_of(parts->begin(), parts->end(), [](const storage::JobRecord& part) {
      return part.state == storage::JobState::Succeeded || part.state == storage::JobState::Failed;
    });
    if (finished) {
      finish_split_batch(job, *parts);
      return true;
    }
    storage::Result<std::optional<storage::JobRecord>> claimed = store_.claim_next_job(options_.lease);
    if (claimed && *claimed) {
      run_job(**claimed);
      continue;
    }
    // A part finished here wakes this wait at once; one finished on another
    // server is seen at the next poll.
    std::unique_lock lock(mutex_);
    wake_cv_.wait_for(lock, options_.poll_interval, [&] { return stopping_.load() || wake_count_ != seen; });
  }
  return false;
}

void JobEngine::finish_split_batch(const storage::JobRecord& job, const std::vector<storage::JobRecord>& parts) {
  std::string failures;
  for (const storage::JobRecord& part : parts) {
    if (part.state != storage::JobState::Failed) continue;
    if (!failures.empty()) failures += "; ";
    failures += "part " + std::to_string(part.id) + ": " + part.error.value_or("failed");
  }
  finish(job, failures.empty() ? storage::JobOutcome::Succeeded : storage::JobOutcome::Failed, failures);
}

void JobEngine::finish(const storage::JobRecord& job, storage::JobOutcome outcome, const std::string& error) {
  storage::Result<storage::JobRecord> finished = store_.finish_job(job.id, outcome, error);
  for (int attempt = 1; !finished && finished.error().kind == storage::StorageError::Kind::Busy &&
                        attempt < kFinishRetries;
       ++attempt) {
    std::this_thread::sleep_for(options_.busy_backoff);
    finished = store_.finish_job(job.id, outcome, error);
  }
  std::lock_guard lock(mutex_);
  if (outcome == storage::JobOutcome::Succeeded) {
    ++stats_.succeeded;
  } else {
    ++stats_.failed;
  }
  if (job.parent_id) {
    // The batch's worker, if it waits here, looks at its parts again.
    ++wake_count_;
    wake_cv_.notify_all();
  }
}

}  // namespace swinglab::server::jobs
