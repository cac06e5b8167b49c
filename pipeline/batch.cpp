// Re-analysis of a filtered set of stored logs, resumable from a job's cursor.
#include "pipeline/batch.hpp"

#include <algorithm>
#include <condition_variable>
#include <exception>
#include <map>
#include <mutex>
#include <set>
#include <span>
#include <thread>
#include <utility>

#include <nlohmann/json.hpp>

#include "pipeline/analyze.hpp"
#include "pipeline/device_history.hpp"
#include "pipeline/log_filter.hpp"

namespace swinglab::pipeline {
namespace {

using nlohmann::json;

ParametersError invalid(std::string message) {
  return ParametersError{ParametersError::Kind::InvalidField, std::move(message)};
}

std::expected<storage::LogFilter, ParametersError> parse_filter(const json& object) {
  storage::LogFilter filter;
  if (object.is_null()) return filter;
  if (!object.is_object()) return std::unexpected(invalid("\"filter\" must be an object"));
  for (const auto& [key, value] : object.items()) {
    const LogFilterField* field = find_log_filter_field(key);
    if (field == nullptr) {
      return std::unexpected(invalid("unknown filter field \"" + key + "\"; known: " + log_filter_names()));
    }
    if (value.is_null()) continue;
    if (!value.is_string()) return std::unexpected(invalid("filter field \"" + key + "\" must be a string"));
    // An empty form field means "any", as in GET /logs.
    if (std::expected<void, std::string> set = set_log_filter_field(filter, *field, value.get<std::string>()); !set) {
      return std::unexpected(invalid("filter field " + set.error()));
    }
  }
  return filter;
}

std::string failure_message(const analysis::AnalysisError& error) {
  return std::string("refused: ") + std::string(analysis::to_string(error.kind)) + ": " + error.message;
}

std::string failure_message(const PipelineError& error) {
  return std::string(to_string(error.kind)) + ": " + error.message;
}

}  // namespace

std::expected<ReprocessRequest, ParametersError> parse_reprocess_request(std::string_view json_text) {
  ReprocessRequest request;
  if (json_text.find_first_not_of(" \t\r\n") == std::string_view::npos) return request;
  const json doc = json::parse(json_text, nullptr, false);
  if (doc.is_discarded()) {
    return std::unexpected(ParametersError{ParametersError::Kind::Malformed, "reprocess request is not valid JSON"});
  }
  if (!doc.is_object()) {
    return std::unexpected(
        ParametersError{ParametersError::Kind::Malformed, "reprocess request must be a JSON object"});
  }
  for (const auto& [key, value] : doc.items()) {
    if (key == "filter") {
      std::expected<storage::LogFilter, ParametersError> filter = parse_filter(value);
      if (!filter) return std::unexpected(filter.error());
      request.filter = std::move(*filter);
    } else if (key == "parameters") {
      if (value.is_null()) continue;
      if (!value.is_object()) return std::unexpected(invalid("\"parameters\" must be an object"));
      std::expected<AnalysisParameters, ParametersError> parameters = parse_analysis_parameters(value.dump());
      if (!parameters) return std::unexpected(parameters.error());
      request.parameters = *parameters;
    } else {
      return std::unexpected(invalid("unknown reprocess field \"" + key + "\"; known: filter, parameters"));
    }
  }
  return request;
}

std::string reprocess_request_text(const ReprocessRequest& request) {
  json filter = json::object();
  for (const LogFilterField& field : log_filter_fields()) {
    if (!field.alias_of.empty()) continue;
    const std::optional<std::string>& value = request.filter.*(field.member);
    if (value) filter[field.name] = *value;
  }
  json out = json::object();
  out["filter"] = std::move(filter);
  out["parameters"] = json::parse(analysis_parameters_text(request.parameters));
  return out.dump();
}

storage::JobProgress batch_scope(std::span<const std::int64_t> ids, const storage::JobProgress& resume_from) {
  if (!resume_from.cursor && !resume_from.through) {
    // A fresh batch (or one recorded before cursors existed): every matching log.
    storage::JobProgress fresh;
    fresh.total = static_cast<std::int64_t>(ids.size());
    if (!ids.empty()) fresh.through = ids.back();
    return fresh;
  }
  storage::JobProgress scope = resume_from;
  const std::int64_t remaining = static_cast<std::int64_t>(pending_logs(ids, resume_from).size());
  // Logs of the batch deleted while it was interrupted are no longer listed.
  const std::int64_t accounted = scope.done + scope.skipped + remaining;
  if (accounted < scope.total) scope.skipped += scope.total - accounted;
  scope.total = scope.done + scope.skipped + remaining;
  return scope;
}

std::vector<storage::JobProgress> batch_parts_of(std::span<const std::int64_t> ids, std::size_t logs_per_part) {
  const std::size_t size = std::max<std::size_t>(1, logs_per_part);
  std::vector<storage::JobProgress> parts;
  for (std::size_t first = 0; first < ids.size(); first += size) {
    const std::size_t count = std::min(size, ids.size() - first);
    storage::JobProgress part;
    part.total = static_cast<std::int64_t>(count);
    if (first > 0) part.cursor = ids[first - 1];
    part.through = ids[first + count - 1];
    parts.push_back(part);
  }
  return parts;
}

std::span<const std::int64_t> pending_logs(std::span<const std::int64_t> ids, const storage::JobProgress& progress) {
  if (!progress.through) return {};
  const auto first = progress.cursor ? std::upper_bound(ids.begin(), ids.end(), *progress.cursor) : ids.begin();
  const auto last = std::upper_bound(first, ids.end(), *progress.through);
  return {first, last};
}

namespace {

// Runs one log of a batch: the result to save, or why there is none.
storage::BatchStep batch_step(storage::Store& store, std::int64_t log_id, const AnalysisParameters& parameters,
                              std::string& failure) {
  std::expected<ComputedResult, PipelineError> computed = compute_result(store, log_id, parameters);
  for (int attempt = 1; !computed && computed.error().retryable() && attempt < kBatchBusyRetries; ++attempt) {
    computed = compute_result(store, log_id, parameters);
  }
  storage::BatchStep step{log_id};
  if (!computed) {
    // A log deleted since the list was read has nothing left to analyse.
    const bool deleted = computed.error().kind == PipelineError::Kind::NotFound;
    step.kind = deleted ? storage::BatchStepKind::Skipped : storage::BatchStepKind::Failed;
    if (!deleted) failure = failure_message(computed.error());
    return step;
  }
  step.kind = computed->refusal ? storage::BatchStepKind::Failed : storage::BatchStepKind::Analysed;
  if (computed->refusal) failure = failure_message(*computed->refusal);
  step.result = std::move(computed->analysis);
  return step;
}

// Saves a step with the job's cursor (job_id set) or on its own (a batch
// outside the job queue). A log deleted between its analysis and the save
// becomes Skipped.
std::expected<storage::JobProgress, PipelineError> commit_step(storage::Store& store, std::optional<std::int64_t> job_id,
                                                          storage::BatchStep step, storage::JobProgress progress) {
  const auto save = [&]() -> storage::Result<storage::JobProgress> {
    if (job_id) return store.record_batch_step(*job_id, step);
    if (step.result) {
      const storage::NewAnalysis& analysis = *step.result;
      storage::Result<storage::AnalysisRecord> saved =
          store.save_analysis(step.log_id, analysis.analysis_version, analysis.parameters_key, analysis.result);
      if (!saved) return std::unexpected(saved.error());
    }
    return storage::advanced(progress, std::span<const storage::BatchStep>(&step, 1));
  };
  storage::Result<storage::JobProgress> saved = save();
  for (int attempt = 1; !saved && saved.error().kind == storage::StorageError::Kind::Busy &&
                        attempt < kBatchBusyRetries;
       ++attempt) {
    saved = save();
  }
  if (!saved && saved.error().kind == storage::StorageError::Kind::NotFound && step.result) {
    step = storage::BatchStep{step.log_id, storage::BatchStepKind::Skipped};
    saved = save();
  }
  if (!saved) return std::unexpected(from_storage(saved.error()));
  return *saved;
}

// Logs analysed ahead of the commit on worker threads, at most kWindowPerThread
// per thread ahead of the log being committed, handed over in id order.
// Workers stop when it is destroyed; a worker's exception (an infrastructure
// failure such as bad_alloc) is carried to the thread that takes the step.
class AnalysedAhead {
 public:
  AnalysedAhead(storage::Store& store, std::span<const std::int64_t> ids, const AnalysisParameters& parameters,
                std::size_t threads)
      : store_(store), ids_(ids), parameters_(parameters), slots_(kWindowPerThread * threads) {
    for (std::size_t i = 0; i < threads; ++i) workers_.emplace_back([this] { work(); });
  }
  AnalysedAhead(const AnalysedAhead&) = delete;
  AnalysedAhead& operator=(const AnalysedAhead&) = delete;
  ~AnalysedAhead() {
    {
      std::lock_guard lock(mutex_);
      stopping_ = true;
    }
    changed_.notify_all();
    for (std::thread& worker : workers_) worker.join();
  }

  // The step of ids[index], waiting for it; indices are taken in order.
  std::pair<storage::BatchStep, std::string> take(std::size_t index) {
    std::unique_lock lock(mutex_);
    Slot& slot = slots_[index % slots_.size()];
    changed_.wait(lock, [&] { return slot.ready; });
    Slot taken = std::move(slot);
    slot = Slot{};
    next_take_ = index + 1;
    lock.unlock();
    changed_.notify_all();
    if (taken.error) std::rethrow_exception(taken.error);
    return {std::move(*taken.step), std::move(taken.failure)};
  }

 private:
  // Enough to keep every thread busy while the committer waits for the disk.
  static constexpr std::size_t kWindowPerThread = 4;

  struct Slot {
    bool ready = false;
    std::optional<storage::BatchStep> step;
    std::string failure;
    std::exception_ptr error;
  };

  void work() {
    for (;;) {
      std::unique_lock lock(mutex_);
      changed_.wait(lock, [&] { return stopping_ || next_claim_ >= ids_.size() || next_claim_ < next_take_ + slots_.size(); });
      if (stopping_ || next_claim_ >= ids_.size()) return;
      const std::size_t index = next_claim_++;
      lock.unlock();
      Slot done{true, std::nullopt, {}, nullptr};
      try {
        done.step = batch_step(store_, ids_[index], parameters_, done.failure);
      } catch (...) {
        done.error = std::current_exception();
      }
      lock.lock();
      slots_[index % slots_.size()] = std::move(done);
      lock.unlock();
      changed_.notify_all();
    }
  }

  storage::Store& store_;
  std::span<const std::int64_t> ids_;
  const AnalysisParameters& parameters_;
  std::vector<Slot> slots_;
  std::mutex mutex_;
  std::condition_variable changed_;
  std::size_t next_claim_ = 0;
  std::size_t next_take_ = 0;
  bool stopping_ = false;
  std::vector<std::thread> workers_;
};

// Retries a storage read or write of the batch while the database is Busy.
template <typename Call>
auto retry_busy(Call call) {
  auto result = call();
  for (int attempt = 1; !result && result.error().kind == storage::StorageError::Kind::Busy &&
                        attempt < kBatchBusyRetries;
       ++attempt) {
    result = call();
  }
  return result;
}

// The calibration_changed warnings of a batch (pipeline/device_history.hpp).
// Each analysed log is compared with its device's reference swing when it is
// committed, on the committing thread: logs are committed in id order, which is
// upload order, so every log is judged against the new results of the earlier
// logs of the batch. Afterwards the devices whose later logs were judged on
// results the batch replaced (logs outside the batch, or committed before an
// earlier-uploaded one) are refreshed.
class BatchHistory {
 public:
  explicit BatchHistory(storage::Store& store) : store_(store) {}

  // The device of a step that saves a result ("" for none, for a step with
  // nothing to save, and for a log deleted since it was analysed, which the
  // commit counts as skipped). A later log of the same device is judged on
  // this step's result, so it must be committed first.
  std::expected<std::string, PipelineError> device(const storage::BatchStep& step) {
    if (!step.result) return std::string();
    storage::Result<storage::LogRecord> log = retry_busy([&] { return store_.get_log(step.log_id); });
    if (!log && log.error().kind == storage::StorageError::Kind::NotFound) return std::string();
    if (!log) return std::unexpected(from_storage(log.error()));
    device_of_[log->id] = log->metadata.device_id;
    return log->metadata.device_id;
  }

  // Adds the warning to an analysed step's result before it is committed;
  // device(step) first.
  std::expected<void, PipelineError> annotate(storage::BatchStep& step) {
    if (step.kind != storage::BatchStepKind::Analysed || !step.result) return {};
    const auto known = device_of_.find(step.log_id);
    if (known == device_of_.end() || known->second.empty()) return {};
    std::expected<ChangeDetector*, PipelineError> detector = detector_of(known->second);
    if (!detector) return std::unexpected(detector.error());
    std::expected<void, PipelineError> warned = (*detector)->annotate(step.log_id, step.result->result);
    for (int attempt = 1; !warned && warned.error().retryable() && attempt < kBatchBusyRetries; ++attempt) {
      warned = (*detector)->annotate(step.log_id, step.result->result);
    }
    return warned;
  }

  // After the step of log_id was committed: its result is the stored one now.
  // When its stamp cannot be read the detector merely forgets the figures and
  // reads the stored result again if a later log needs it: nothing to report.
  void committed(std::int64_t log_id) {
    const auto device = device_of_.find(log_id);
    if (device == device_of_.end() || device->second.empty()) return;
    const auto detector = detectors_.find(device->second);
    if (detector != detectors_.end()) static_cast<void>(detector->second.saved(log_id, std::nullopt));
  }

  // Refreshes the devices of the batch's logs (`scope`, ascending ids) where a
  // judgement made before the batch, or out of upload order, may be stale.
  std::expected<void, PipelineError> refresh(std::span<const std::int64_t> scope) {
    std::map<std::string, std::set<std::int64_t>> by_device;
    for (std::int64_t id : scope) {
      auto known = device_of_.find(id);
      if (known == device_of_.end()) {
        storage::Result<storage::LogRecord> log = retry_busy([&] { return store_.get_log(id); });
        if (!log && log.error().kind == storage::StorageError::Kind::NotFound) continue;
        if (!log) return std::unexpected(from_storage(log.error()));
        known = device_of_.emplace(id, log->metadata.device_id).first;
      }
      if (!known->second.empty()) by_device[known->second].insert(id);
    }
    for (const auto& [device, ids] : by_device) {
      storage::Result<std::vector<storage::LogRecord>> logs = retry_busy([&] { return store_.logs_of_device(device); });
      if (!logs) return std::unexpected(from_storage(logs.error()));
      const std::optional<std::int64_t> from = stale_from(*logs, ids);
      if (!from) continue;
      std::expected<ChangeDetector*, PipelineError> detector = detector_of(device);
      if (!detector) return std::unexpected(detector.error());
      std::expected<std::vector<storage::AnalysisRecord>, PipelineError> refreshed = (*detector)->refresh(from);
      for (int attempt = 1; !refreshed && refreshed.error().retryable() && attempt < kBatchBusyRetries; ++attempt) {
        refreshed = (*detector)->refresh(from);
      }
      if (!refreshed) return std::unexpected(refreshed.error());
    }
    return {};
  }

 private:
  // One detector per device, opened at its first log: it keeps the figures of
  // the device's results it read or committed, so each log is compared without
  // reading its reference's document again. Logs uploaded meanwhile come after
  // every log of the batch, so its list of the device's logs still holds each
  // batch log's earlier logs.
  std::expected<ChangeDetector*, PipelineError> detector_of(const std::string& device) {
    const auto open = detectors_.find(device);
    if (open != detectors_.end()) return &open->second;
    std::expected<ChangeDetector, PipelineError> opened = ChangeDetector::open(store_, device);
    for (int attempt = 1; !opened && opened.error().retryable() && attempt < kBatchBusyRetries; ++attempt) {
      opened = ChangeDetector::open(store_, device);
    }
    if (!opened) return std::unexpected(opened.error());
    return &detectors_.emplace(device, std::move(*opened)).first->second;
  }

  // The first of the device's logs (oldest first) whose judgement may rest on
  // a result the batch replaced after it was made: a log after the batch's
  // first one that the batch did not analyse, or a batch log committed before
  // an earlier-uploaded one (a higher id uploaded earlier).
  static std::optional<std::int64_t> stale_from(const std::vector<storage::LogRecord>& logs,
                                                const std::set<std::int64_t>& batch) {
    bool started = false;
    std::int64_t highest = 0;
    for (const storage::LogRecord& log : logs) {
      const bool in_batch = batch.contains(log.id);
      if (!started) {
        started = in_batch;
        highest = log.id;  // of the batch's first log once started
        continue;
      }
      if (!in_batch || log.id < highest) return log.id;
      highest = std::max(highest, log.id);
    }
    return std::nullopt;
  }

  storage::Store& store_;
  std::map<std::int64_t, std::string> device_of_;
  std::map<std::string, ChangeDetector> detectors_;
};

// Logs committed together in one transaction at most: enough to spread the
// cost of a write transaction (BEGIN IMMEDIATE, the cursor's update, the WAL
// commit) thin, few enough that a group holds a few MB of results and the
// write lock for milliseconds, and that a stop waits for little.
constexpr std::size_t kCommitGroupSize = 32;

// The analysed logs waiting to be committed together, in id order, and how
// they are committed: in one transaction (Store::record_batch_steps for a
// job, else Store::save_batch_results), or one by one (commit_step) when a
// log of the group was deleted meanwhile, so that log counts as skipped and
// the others are saved. A group holds at most one log per device, since a
// log is judged on the committed results of its device's earlier logs
// (BatchHistory); the caller flushes before a device repeats.
class CommitGroup {
 public:
  CommitGroup(storage::Store& store, std::optional<std::int64_t> job_id, BatchHistory& history, BatchResult& batch)
      : store_(store), job_id_(job_id), history_(history), batch_(batch) {}

  bool holds_device(const std::string& device) const { return !device.empty() && devices_.contains(device); }
  bool full() const { return steps_.size() >= kCommitGroupSize; }

  void add(storage::BatchStep step, std::string failure, std::string device) {
    steps_.push_back(std::move(step));
    failures_.push_back(std::move(failure));
    if (!device.empty()) devices_.insert(std::move(device));
  }

  // Commits the group; returns how many logs it held.
  std::expected<std::size_t, PipelineError> flush() {
    const std::size_t count = steps_.size();
    if (count == 0) return count;
    std::expected<void, PipelineError> committed = commit_together();
    if (!committed && committed.error().kind == PipelineError::Kind::NotFound) committed = commit_one_by_one();
    steps_.clear();
    failures_.clear();
    devices_.clear();
    if (!committed) return std::unexpected(committed.error());
    return count;
  }

 private:
  std::expected<void, PipelineError> commit_together() {
    const storage::Result<storage::JobProgress> saved = retry_busy([&]() -> storage::Result<storage::JobProgress> {
      if (job_id_) return store_.record_batch_steps(*job_id_, steps_);
      storage::Result<void> results = store_.save_batch_results(steps_);
      if (!results) return std::unexpected(results.error());
      return storage::advanced(batch_.progress, steps_);
    });
    if (!saved) return std::unexpected(from_storage(saved.error()));
    for (std::size_t i = 0; i < steps_.size(); ++i) {
      history_.committed(steps_[i].log_id);
      if (steps_[i].kind == storage::BatchStepKind::Failed) report_failure(i);
    }
    batch_.progress = *saved;
    return {};
  }

  std::expected<void, PipelineError> commit_one_by_one() {
    for (std::size_t i = 0; i < steps_.size(); ++i) {
      const std::int64_t log_id = steps_[i].log_id;
      std::expected<storage::JobProgress, PipelineError> committed =
          commit_step(store_, job_id_, std::move(steps_[i]), batch_.progress);
      if (!committed) return std::unexpected(committed.error());
      history_.committed(log_id);
      if (committed->failed > batch_.progress.failed) report_failure(i);
      batch_.progress = *committed;
    }
    return {};
  }

  void report_failure(std::size_t i) {
    if (batch_.failures.size() < kMaxReportedFailures) {
      batch_.failures.push_back({steps_[i].log_id, std::move(failures_[i])});
    }
  }

  storage::Store& store_;
  std::optional<std::int64_t> job_id_;
  BatchHistory& history_;
  BatchResult& batch_;
  std::vector<storage::BatchStep> steps_;
  std::vector<std::string> failures_;
  std::set<std::string> devices_;
};

std::size_t thread_count(std::size_t requested) {
  if (requested > 0) return requested;
  return std::max<std::size_t>(1, std::thread::hardware_concurrency());
}

}  // namespace

std::expected<BatchResult, PipelineError> run_batch(storage::Store& store, const ReprocessRequest& request,
                                               const storage::JobProgress& resume_from,
                                               const BatchCallbacks& callbacks) {
  storage::Result<std::vector<std::int64_t>> ids = store.find_log_ids(request.filter);
  if (!ids) return std::unexpected(from_storage(ids.error()));

  BatchResult batch;
  batch.progress = batch_scope(*ids, resume_from);
  if (callbacks.job_id) {
    storage::Result<void> scoped = store.update_job_progress(*callbacks.job_id, batch.progress);
    if (!scoped) return std::unexpected(from_storage(scoped.error()));
  }
  const auto report = [&] {
    if (callbacks.on_progress) callbacks.on_progress(batch.progress);
  };
  report();

  const std::size_t interval = std::max<std::size_t>(1, callbacks.progress_interval);
  std::size_t since_report = 0;
  const std::span<const std::int64_t> pending = pending_logs(*ids, batch.progress);
  AnalysedAhead analysed(store, pending, request.parameters,
                         std::min(thread_count(callbacks.analysis_threads), std::max<std::size_t>(1, pending.size())));
  BatchHistory history(store);
  CommitGroup group(store, callbacks.job_id, history, batch);
  const auto flush = [&]() -> std::expected<void, PipelineError> {
    std::expected<std::size_t, PipelineError> flushed = group.flush();
    if (!flushed) return std::unexpected(flushed.error());
    since_report += *flushed;
    if (since_report >= interval) {
      since_report = 0;
      report();
    }
    return {};
  };
  for (std::size_t index = 0; index < pending.size(); ++index) {
    if (callbacks.should_stop && callbacks.should_stop()) {
      batch.stopped = true;
      break;
    }
    auto [step, failure] = analysed.take(index);
    std::expected<std::string, PipelineError> device = history.device(step);
    if (!device) return std::unexpected(device.error());
    if (group.holds_device(*device)) {
      if (std::expected<void, PipelineError> flushed = flush(); !flushed) return std::unexpected(flushed.error());
    }
    if (std::expected<void, PipelineError> warned = history.annotate(step); !warned) {
      return std::unexpected(warned.error());
    }
    group.add(std::move(step), std::move(failure), std::move(*device));
    if (group.full()) {
      if (std::expected<void, PipelineError> flushed = flush(); !flushed) return std::unexpected(flushed.error());
    }
  }
  // The logs analysed before a stop are saved too: the cursor is then past them.
  if (std::expected<void, PipelineError> flushed = flush(); !flushed) return std::unexpected(flushed.error());
  report();
  if (!batch.stopped) {
    // Every log of the batch, those of an earlier interrupted run included.
    const auto last = batch.progress.through ? std::upper_bound(ids->begin(), ids->end(), *batch.progress.through)
                                             : ids->begin();
    if (std::expected<void, PipelineError> refreshed = history.refresh({ids->begin(), last}); !refreshed) {
      return std::unexpected(refreshed.error());
    }
  }
  return batch;
}

}  // namespace swinglab::pipeline
