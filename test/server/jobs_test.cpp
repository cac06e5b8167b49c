// Tests of the job engine and analysis runner on a real SQLite file: results,
// idempotence, permanent failures, crash recovery, concurrency, batches, shutdown.
#include "server/jobs/job_engine.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <mutex>
#include <random>
#include <string>
#include <thread>

#include "pipeline/analyze.hpp"
#include "pipeline/batch.hpp"
#include "pipeline/result_document.hpp"
#include "simulation/presets.hpp"
#include "simulation/simulator.hpp"
#include "storage/store.hpp"

namespace swinglab::server::jobs {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;
using namespace swinglab::pipeline;

// Generous: a few hundred small analyses take well under a second, but the test
// machine is shared; a hang fails instead of blocking the suite.
constexpr auto kJobDeadline = 60s;
// Recovered centre within 0.2% of the radius (issue 2's figure at 0.5% noise).
constexpr double kCentreTolerance = 0.002;
// Small logs keep the many-log tests fast; 720 samples (one per half degree) fit
// as well as 3600 for these checks.
constexpr std::size_t kSamples = 720;

class TempDatabase {
 public:
  TempDatabase() {
    std::random_device random;
    const std::string name = "swinglab-jobs-" + std::to_string(random()) + "-" +
                             ::testing::UnitTest::GetInstance()->current_test_info()->name();
    dir_ = std::filesystem::temp_directory_path() / name;
    std::filesystem::create_directories(dir_);
  }
  ~TempDatabase() {
    std::error_code ignored;
    std::filesystem::remove_all(dir_, ignored);
  }
  std::string path() const { return (dir_ / "swinglab.db").string(); }
  std::filesystem::path dir() const { return dir_; }

  storage::Store open() const {
    storage::Result<storage::Store> store = storage::Store::open(path());
    if (!store) throw std::runtime_error("cannot open test database: " + store.error().message);
    return std::move(*store);
  }

 private:
  std::filesystem::path dir_;
};

simulation::SimulatedLog simulated(std::string_view preset, std::uint64_t seed) {
  std::expected<simulation::SwingSpec, simulation::SimulationError> spec = simulation::preset(preset);
  if (!spec) throw std::runtime_error(spec.error().message);
  spec->sample_count = kSamples;
  std::expected<simulation::SimulatedLog, simulation::SimulationError> log = simulation::simulate(*spec, seed);
  if (!log) throw std::runtime_error(log.error().message);
  return std::move(*log);
}

// Stores a log; bytes only need to be unique (the content hash is the identity).
storage::InsertOutcome insert(storage::Store& store, const SampleTable& samples, const std::string& name,
                              bool enqueue, const std::string& session = {}) {
  storage::NewLog log;
  log.bytes = "test log " + name;
  log.samples = samples;
  log.metadata.file_name = name + ".csv";
  log.metadata.unit = "counts";
  log.metadata.session_id = session;
  log.enqueue_analysis = enqueue;
  storage::Result<storage::InsertOutcome> outcome = store.insert_log(log);
  if (!outcome) throw std::runtime_error("insert_log: " + outcome.error().message);
  return std::move(*outcome);
}

// A sensor that never turned: every sample the same, so no ellipse exists.
SampleTable static_sensor() {
  SampleTable table;
  table[Channel::t] = std::vector<double>(100, 0.0);
  for (std::size_t i = 0; i < 100; ++i) table[Channel::t][i] = 0.1 * static_cast<double>(i);
  table[Channel::mx] = std::vector<double>(100, 250.0);
  table[Channel::my] = std::vector<double>(100, -40.0);
  return table;
}

bool terminal(storage::JobState state) {
  return state == storage::JobState::Succeeded || state == storage::JobState::Failed;
}

storage::JobRecord wait_for_job(storage::Store& store, std::int64_t id) {
  const auto deadline = std::chrono::steady_clock::now() + kJobDeadline;
  while (true) {
    storage::Result<storage::JobRecord> job = store.get_job(id);
    if (!job) throw std::runtime_error("get_job: " + job.error().message);
    if (terminal(job->state) || std::chrono::steady_clock::now() > deadline) return *job;
    std::this_thread::sleep_for(10ms);
  }
}

bool wait_until_idle(storage::Store& store) {
  const auto deadline = std::chrono::steady_clock::now() + kJobDeadline;
  while (std::chrono::steady_clock::now() < deadline) {
    storage::Result<storage::JobCounts> counts = store.count_jobs_by_state();
    if (counts && counts->queued == 0 && counts->running == 0) return true;
    std::this_thread::sleep_for(10ms);
  }
  return false;
}

JobEngineOptions fast_options() {
  JobEngineOptions options;
  options.poll_interval = 50ms;
  return options;
}

json stored_result(storage::Store& store, std::int64_t log_id, const AnalysisParameters& parameters = {}) {
  storage::Result<std::optional<storage::AnalysisRecord>> record =
      store.find_analysis(log_id, std::string(analysis::kAnalysisVersion), parameters_key(parameters));
  if (!record || !*record) return json();
  return json::parse((*record)->result);
}

TEST(JobEngine, QueuedAnalysisIsSavedWithTheFittedEllipse) {
  TempDatabase db;
  storage::Store store = db.open();
  const simulation::SimulatedLog log = simulated("hard1", 1);
  const storage::InsertOutcome inserted = insert(store, log.table, "hard1", true);
  ASSERT_TRUE(inserted.job.has_value());

  JobEngine engine(store, fast_options());
  ASSERT_TRUE(engine.start().has_value());
  engine.wake();
  const storage::JobRecord job = wait_for_job(store, inserted.job->id);
  EXPECT_EQ(job.state, storage::JobState::Succeeded) << job.error.value_or("");
  EXPECT_EQ(job.attempts, 1);

  const json result = stored_result(store, inserted.log.id);
  ASSERT_TRUE(result.is_object());
  EXPECT_EQ(result.at("status"), "ok");
  EXPECT_EQ(result.at("log_id"), inserted.log.id);
  EXPECT_EQ(result.at("unit"), "counts");
  const analysis::Ellipse& truth = log.truth.horizontal_ellipse;
  EXPECT_NEAR(result.at("ellipse").at("cx").get<double>(), truth.center.x(), kCentreTolerance * log.truth.radius);
  EXPECT_NEAR(result.at("ellipse").at("cy").get<double>(), truth.center.y(), kCentreTolerance * log.truth.radius);
  EXPECT_NEAR(result.at("ellipse").at("rx").get<double>(), truth.rx, kCentreTolerance * log.truth.radius);
  EXPECT_NEAR(result.at("ellipse").at("ry").get<double>(), truth.ry, kCentreTolerance * log.truth.radius);
  EXPECT_EQ(result.at("series").at("index").size(), kSamples);  // below kStoredSeriesPoints: all kept
}

TEST(AnalysisRunner, RerunReplacesTheSameRow) {
  TempDatabase db;
  storage::Store store = db.open();
  const storage::InsertOutcome inserted = insert(store, simulated("original", 2).table, "original", false);
  std::expected<RunOutcome, PipelineError> first = run_analysis(store, inserted.log.id, {});
  std::expected<RunOutcome, PipelineError> second = run_analysis(store, inserted.log.id, {});
  ASSERT_TRUE(first && second);
  EXPECT_FALSE(first->refusal.has_value());
  EXPECT_EQ(first->record.id, second->record.id);
  EXPECT_EQ(first->record.result, second->record.result);
  storage::Result<std::optional<storage::AnalysisRecord>> latest =
      store.latest_analysis(inserted.log.id, std::string(analysis::kAnalysisVersion));
  ASSERT_TRUE(latest && *latest);
  EXPECT_EQ((*latest)->id, first->record.id);

  // Other parameters are another result beside it, not a replacement.
  AnalysisParameters uniform;
  uniform.reference_mode = analysis::ReferenceMode::UniformRotation;
  std::expected<RunOutcome, PipelineError> third = run_analysis(store, inserted.log.id, uniform);
  ASSERT_TRUE(third.has_value());
  EXPECT_NE(third->record.id, first->record.id);
  EXPECT_EQ(stored_result(store, inserted.log.id, uniform).at("reference").at("source"), "uniform_rotation");
  EXPECT_EQ(stored_result(store, inserted.log.id).at("reference").at("source"), "column");
}

TEST(AnalysisRunner, MissingLogIsNotFound) {
  TempDatabase db;
  storage::Store store = db.open();
  std::expected<RunOutcome, PipelineError> outcome = run_analysis(store, 999, {});
  ASSERT_FALSE(outcome.has_value());
  EXPECT_EQ(outcome.error().kind, PipelineError::Kind::NotFound);
  EXPECT_FALSE(outcome.error().retryable());
}

TEST(JobEngine, RefusedDataFailsOnceWithItsReasonStored) {
  TempDatabase db;
  storage::Store store = db.open();
  const storage::InsertOutcome inserted = insert(store, static_sensor(), "static", true);
  ASSERT_TRUE(inserted.job.has_value());

  JobEngine engine(store, fast_options());
  ASSERT_TRUE(engine.start().has_value());
  engine.wake();
  const storage::JobRecord job = wait_for_job(store, inserted.job->id);
  ASSERT_EQ(job.state, storage::JobState::Failed);
  EXPECT_EQ(job.attempts, 1);  // bad data is not retried
  ASSERT_TRUE(job.error.has_value());
  EXPECT_NE(job.error->find("static_sensor"), std::string::npos) << *job.error;
  // Give the workers several poll intervals to (wrongly) pick it up again.
  std::this_thread::sleep_for(300ms);
  EXPECT_EQ(store.get_job(job.id)->attempts, 1);
  EXPECT_EQ(engine.stats().claimed, 1);

  storage::Result<std::optional<storage::AnalysisRecord>> record = store.find_analysis(
      inserted.log.id, std::string(analysis::kAnalysisVersion), parameters_key(AnalysisParameters{}));
  ASSERT_TRUE(record && *record);
  std::expected<ResultStatus, std::string> status = read_result_status((*record)->result);
  ASSERT_TRUE(status.has_value());
  EXPECT_TRUE(status->refused);
  EXPECT_EQ(status->error_kind, "static_sensor");
  EXPECT_FALSE(status->error_message.empty());
}

TEST(JobEngine, InvalidPayloadFailsWithoutRetry) {
  TempDatabase db;
  storage::Store store = db.open();
  const storage::InsertOutcome inserted = insert(store, simulated("original", 3).table, "original", false);
  storage::Result<storage::JobRecord> job =
      store.create_job(storage::JobKind::Analyze, inserted.log.id, R"({"reference_mode":"sideways"})");
  ASSERT_TRUE(job.has_value());
  JobEngine engine(store, fast_options());
  ASSERT_TRUE(engine.start().has_value());
  engine.wake();
  const storage::JobRecord done = wait_for_job(store, job->id);
  EXPECT_EQ(done.state, storage::JobState::Failed);
  EXPECT_EQ(done.attempts, 1);
  EXPECT_NE(done.error.value_or("").find("sideways"), std::string::npos);
}

TEST(JobEngine, StaleRunningJobIsRequeuedAtStartAndCompleted) {
  TempDatabase db;
  storage::Store store = db.open();
  const storage::InsertOutcome inserted = insert(store, simulated("hard2", 4).table, "hard2", true);
  ASSERT_TRUE(inserted.job.has_value());
  {
    // A process that claimed the job and died: the lease ends at once.
    storage::Store crashed = db.open();
    storage::Result<std::optional<storage::JobRecord>> claimed = crashed.claim_next_job(0s);
    ASSERT_TRUE(claimed && *claimed);
    EXPECT_EQ((**claimed).id, inserted.job->id);
  }
  std::this_thread::sleep_for(20ms);  // timestamps have millisecond resolution
  ASSERT_EQ(store.get_job(inserted.job->id)->state, storage::JobState::Running);

  JobEngine engine(store, fast_options());
  std::expected<storage::StaleJobRecovery, storage::StorageError> recovered = engine.start();
  ASSERT_TRUE(recovered.has_value());
  EXPECT_EQ(recovered->requeued, 1);
  engine.wake();
  const storage::JobRecord job = wait_for_job(store, inserted.job->id);
  EXPECT_EQ(job.state, storage::JobState::Succeeded) << job.error.value_or("");
  EXPECT_EQ(job.attempts, 2);
  EXPECT_EQ(stored_result(store, inserted.log.id).at("status"), "ok");
}

TEST(JobEngine, TwoEnginesNeverRunTheSameJobTwice) {
  TempDatabase db;
  constexpr int kLogs = 40;
  storage::Store store_a = db.open();
  storage::Store store_b = db.open();  // a second process would have its own connections
  const simulation::SimulatedLog base = simulated("original", 5);
  for (int i = 0; i < kLogs; ++i) {
    SampleTable samples = base.table;
    samples[Channel::mx][0] += i;  // distinct content, same geometry
    insert(store_a, samples, "log" + std::to_string(i), true);
  }

  std::mutex mutex;
  std::map<std::int64_t, int> executions;
  JobEngineOptions options = fast_options();
  options.on_claimed = [&](const storage::JobRecord& job) {
    std::lock_guard lock(mutex);
    ++executions[job.id];
  };
  JobEngine a(store_a, options);
  JobEngine b(store_b, options);
  ASSERT_TRUE(a.start().has_value());
  ASSERT_TRUE(b.start().has_value());
  a.wake();
  b.wake();
  ASSERT_TRUE(wait_until_idle(store_a));
  a.stop();
  b.stop();

  EXPECT_EQ(static_cast<int>(executions.size()), kLogs);
  for (const auto& [id, count] : executions) EXPECT_EQ(count, 1) << "job " << id;
  EXPECT_EQ(a.stats().claimed + b.stats().claimed, kLogs);
  EXPECT_EQ(store_a.count_jobs_by_state()->succeeded, kLogs);
}

TEST(JobEngine, BatchReprocessCountsEveryLogAndItsFailures) {
  TempDatabase db;
  storage::Store store = db.open();
  constexpr int kGood = 6;
  for (int i = 0; i < kGood; ++i) insert(store, simulated("soft1", 10 + i).table, "good" + std::to_string(i), false, "s1");
  insert(store, static_sensor(), "static", false, "s1");
  SampleTable three;
  three[Channel::mx] = {1.0, 0.0, -1.0};
  three[Channel::my] = {0.0, 1.0, 0.0};
  insert(store, three, "three", false, "s1");
  insert(store, simulated("soft1", 99).table, "other-session", false, "s2");

  ReprocessRequest request;
  request.filter.session = "s1";
  storage::Result<storage::JobRecord> job =
      store.create_job(storage::JobKind::Reprocess, std::nullopt, reprocess_request_text(request));
  ASSERT_TRUE(job.has_value());
  JobEngine engine(store, fast_options());
  ASSERT_TRUE(engine.start().has_value());
  engine.wake();
  const storage::JobRecord done = wait_for_job(store, job->id);
  EXPECT_EQ(done.state, storage::JobState::Succeeded) << done.error.value_or("");
  EXPECT_EQ(done.progress.total, kGood + 2);
  EXPECT_EQ(done.progress.done, done.progress.total);
  EXPECT_EQ(done.progress.failed, 2);
  // The other session was not touched; the refused logs have their reason stored.
  storage::Result<storage::LogPage> s2 = store.find_logs(storage::LogFilter{.session = "s2"});
  ASSERT_TRUE(s2 && s2->rows.size() == 1);
  EXPECT_TRUE(stored_result(store, s2->rows[0].id).is_null());
  storage::Result<storage::LogPage> statics = store.find_logs(storage::LogFilter{.text = "static"});
  ASSERT_TRUE(statics && statics->rows.size() == 1);
  EXPECT_EQ(stored_result(store, statics->rows[0].id).at("status"), "refused");
}

TEST(ReprocessRequest, RoundTripsFilterAndParameters) {
  ReprocessRequest request;
  request.filter.device = "hmr-1";
  request.filter.text = "turntable";
  request.filter.uploaded_from = "2026-01-01T00:00:00.000Z";
  request.parameters.reference_mode = analysis::ReferenceMode::Column;
  std::expected<ReprocessRequest, ParametersError> parsed = parse_reprocess_request(reprocess_request_text(request));
  ASSERT_TRUE(parsed.has_value()) << parsed.error().message;
  EXPECT_EQ(parsed->filter.device, request.filter.device);
  EXPECT_EQ(parsed->filter.text, request.filter.text);
  EXPECT_EQ(parsed->filter.uploaded_from, request.filter.uploaded_from);
  EXPECT_FALSE(parsed->filter.session.has_value());
  EXPECT_EQ(parsed->parameters, request.parameters);
  // The web form's names; empty fields mean "any".
  std::expected<ReprocessRequest, ParametersError> form =
      parse_reprocess_request(R"({"filter":{"q":"north","case_label":"","from":"2026-02-01T00:00:00.000Z"}})");
  ASSERT_TRUE(form.has_value());
  EXPECT_EQ(form->filter.text, "north");
  EXPECT_FALSE(form->filter.case_label.has_value());
  EXPECT_FALSE(parse_reprocess_request(R"({"filter":{"colour":"red"}})"));
  EXPECT_FALSE(parse_reprocess_request(R"({"filter":{"device":3}})"));
  EXPECT_FALSE(parse_reprocess_request(R"({"filters":{}})"));
  EXPECT_EQ(parse_reprocess_request("{").error().kind, ParametersError::Kind::Malformed);
}

TEST(JobEngine, StopWhileBusyLeavesNothingRunningAndTheBatchResumes) {
  TempDatabase db;
  storage::Store store = db.open();
  constexpr int kLogs = 150;
  const simulation::SimulatedLog base = simulated("combined", 6);
  for (int i = 0; i < kLogs; ++i) {
    SampleTable samples = base.table;
    samples[Channel::my][0] += i;
    insert(store, samples, "log" + std::to_string(i), false);
  }
  storage::Result<storage::JobRecord> batch =
      store.create_job(storage::JobKind::Reprocess, std::nullopt, reprocess_request_text({}));
  ASSERT_TRUE(batch.has_value());

  JobEngineOptions options = fast_options();
  {
    JobEngine engine(store, options);
    ASSERT_TRUE(engine.start().has_value());
    engine.wake();
    // Stop once the batch is under way.
    const auto deadline = std::chrono::steady_clock::now() + kJobDeadline;
    while (store.get_job(batch->id)->progress.done < 10 && std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(1ms);
    }
    engine.stop();
    EXPECT_EQ(engine.stats().requeued, 1);
  }
  EXPECT_EQ(store.count_jobs_by_state()->running, 0);
  const storage::JobRecord paused = *store.get_job(batch->id);
  EXPECT_EQ(paused.state, storage::JobState::Queued);
  EXPECT_GE(paused.progress.done, 10);
  EXPECT_LT(paused.progress.done, kLogs);
  EXPECT_EQ(paused.attempts, 0);  // the interrupted attempt does not count

  JobEngine resumed(store, options);
  ASSERT_TRUE(resumed.start().has_value());
  resumed.wake();
  const storage::JobRecord done = wait_for_job(store, batch->id);
  EXPECT_EQ(done.state, storage::JobState::Succeeded) << done.error.value_or("");
  EXPECT_EQ(done.progress.total, kLogs);
  EXPECT_EQ(done.progress.done, kLogs);
  EXPECT_EQ(done.progress.failed, 0);
}

TEST(ReprocessCommand, PrintsProgressAndSummaryWithReasons) {
  TempDatabase db;
  {
    storage::Store store = db.open();
    insert(store, simulated("original", 20).table, "a", false);
    insert(store, simulated("hard1", 21).table, "b", false);
    insert(store, static_sensor(), "static", false);
  }
  const std::string output_path = (db.dir() / "out.txt").string();
  const std::string command = std::string(SWINGLAB_EXECUTABLE) + " reprocess --db '" + db.path() + "' >'" +
                              output_path + "' 2>&1 </dev/null";
  ASSERT_EQ(std::system(command.c_str()), 0);
  std::FILE* file = std::fopen(output_path.c_str(), "r");
  ASSERT_NE(file, nullptr);
  std::string output;
  char buffer[4096];
  for (std::size_t n; (n = std::fread(buffer, 1, sizeof buffer, file)) > 0;) output.append(buffer, n);
  std::fclose(file);
  // Not a terminal: a line per 10%, ending at 100%.
  EXPECT_NE(output.find("reprocess: 100% (3/3 logs, 1 failed)"), std::string::npos) << output;
  EXPECT_NE(output.find("reprocessed 3 of 3 logs"), std::string::npos) << output;
  EXPECT_NE(output.find("2 analysed, 1 failed"), std::string::npos) << output;
  EXPECT_NE(output.find("refused: static_sensor"), std::string::npos) << output;

  storage::Store store = db.open();
  storage::Result<storage::LogPage> logs = store.find_logs({});
  ASSERT_TRUE(logs && logs->rows.size() == 3);
  for (const storage::LogRecord& log : logs->rows) EXPECT_TRUE(stored_result(store, log.id).is_object());
}

}  // namespace
}  // namespace swinglab::server::jobs
