// A job row whose state or kind the schema does not know (a file altered
// outside swinglab) is reported as Corrupt, never read as a queued job; a
// claim fails a queued job of an unknown kind rather than stall the queue.
#include "storage/store.hpp"

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <cstdlib>
#include <filesystem>
#include <string>

namespace swinglab::storage {
namespace {

namespace fs = std::filesystem;
using Kind = StorageError::Kind;

class CorruptJobs : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = (fs::temp_directory_path() / "swinglab-corrupt-XXXXXX").string();
    ASSERT_NE(::mkdtemp(pattern.data()), nullptr);
    dir = pattern;
    path = (dir / "swinglab.db").string();
  }
  void TearDown() override { fs::remove_all(dir); }

  // Rewrites one column of a job through a second connection, past the
  // schema's CHECK constraints, as a damaged or hand-edited file would hold it.
  void overwrite(std::int64_t job_id, const std::string& column, const std::string& text) {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
    ASSERT_EQ(sqlite3_exec(db, "PRAGMA ignore_check_constraints = ON", nullptr, nullptr, nullptr), SQLITE_OK);
    const std::string update = "UPDATE jobs SET " + column + " = ?1 WHERE id = ?2";
    sqlite3_stmt* statement = nullptr;
    ASSERT_EQ(sqlite3_prepare_v2(db, update.c_str(), -1, &statement, nullptr), SQLITE_OK);
    sqlite3_bind_text(statement, 1, text.c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_int64(statement, 2, job_id);
    EXPECT_EQ(sqlite3_step(statement), SQLITE_DONE);
    EXPECT_EQ(sqlite3_changes(db), 1);
    sqlite3_finalize(statement);
    sqlite3_close(db);
  }

  // One text column of a job, read through a second connection (the store
  // refuses to read a row of an unknown kind).
  std::string read_text(std::int64_t job_id, const std::string& column) {
    sqlite3* db = nullptr;
    EXPECT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
    const std::string select = "SELECT " + column + " FROM jobs WHERE id = ?1";
    sqlite3_stmt* statement = nullptr;
    EXPECT_EQ(sqlite3_prepare_v2(db, select.c_str(), -1, &statement, nullptr), SQLITE_OK);
    sqlite3_bind_int64(statement, 1, job_id);
    std::string text;
    if (sqlite3_step(statement) == SQLITE_ROW && sqlite3_column_text(statement, 0) != nullptr) {
      text = reinterpret_cast<const char*>(sqlite3_column_text(statement, 0));
    } else {
      ADD_FAILURE() << "job " << job_id << " has no " << column;
    }
    sqlite3_finalize(statement);
    sqlite3_close(db);
    return text;
  }

  fs::path dir;
  std::string path;
};

void expect_corrupt(const StorageError& error, std::int64_t job_id, const std::string& text) {
  EXPECT_EQ(error.kind, Kind::Corrupt) << error.message;
  EXPECT_NE(error.message.find("job " + std::to_string(job_id)), std::string::npos) << error.message;
  EXPECT_NE(error.message.find("\"" + text + "\""), std::string::npos) << error.message;
}

TEST_F(CorruptJobs, UnknownStateIsCorruptNotQueued) {
  auto store = Store::open(path);
  ASSERT_TRUE(store.has_value()) << store.error().message;
  const std::int64_t good = store->create_job(JobKind::Reprocess, std::nullopt, "{}").value().id;
  const std::int64_t bad = store->create_job(JobKind::Reprocess, std::nullopt, "{}").value().id;
  overwrite(bad, "state", "bogus");

  auto job = store->get_job(bad);
  ASSERT_FALSE(job.has_value());
  expect_corrupt(job.error(), bad, "bogus");

  auto all = store->list_jobs(std::nullopt);
  ASSERT_FALSE(all.has_value());
  expect_corrupt(all.error(), bad, "bogus");

  auto counts = store->count_jobs_by_state();
  ASSERT_FALSE(counts.has_value());
  expect_corrupt(counts.error(), bad, "bogus");

  // The state machine refuses to move it rather than treating it as queued.
  auto finished = store->finish_job(bad, JobOutcome::Succeeded);
  ASSERT_FALSE(finished.has_value());
  expect_corrupt(finished.error(), bad, "bogus");

  // The sound job is still listed, claimed and finished normally.
  auto queued = store->list_jobs(JobState::Queued);
  ASSERT_TRUE(queued.has_value()) << queued.error().message;
  ASSERT_EQ(queued->rows.size(), 1u);
  EXPECT_EQ(queued->rows[0].id, good);
  auto claimed = store->claim_next_job(std::chrono::seconds{600});
  ASSERT_TRUE(claimed.has_value()) << claimed.error().message;
  ASSERT_TRUE(claimed->has_value());
  EXPECT_EQ((*claimed)->id, good);
  EXPECT_TRUE(store->finish_job(good, JobOutcome::Succeeded).has_value());
}

TEST_F(CorruptJobs, UnknownKindIsCorrupt) {
  auto store = Store::open(path);
  ASSERT_TRUE(store.has_value()) << store.error().message;
  const std::int64_t bad = store->create_job(JobKind::Analyze, std::nullopt, "{}").value().id;
  const std::int64_t good = store->create_job(JobKind::Reprocess, std::nullopt, "{}").value().id;
  overwrite(bad, "kind", "defragment");

  auto job = store->get_job(bad);
  ASSERT_FALSE(job.has_value());
  expect_corrupt(job.error(), bad, "defragment");

  // The claim fails the bad job instead of stalling on it, and takes the
  // sound job queued behind it.
  auto claimed = store->claim_next_job(std::chrono::seconds{600});
  ASSERT_TRUE(claimed.has_value()) << claimed.error().message;
  ASSERT_TRUE(claimed->has_value());
  EXPECT_EQ((*claimed)->id, good);
  EXPECT_EQ((*claimed)->state, JobState::Running);

  EXPECT_EQ(read_text(bad, "state"), "failed");
  EXPECT_EQ(read_text(bad, "kind"), "defragment");
  const std::string error = read_text(bad, "error");
  EXPECT_NE(error.find("job " + std::to_string(bad)), std::string::npos) << error;
  EXPECT_NE(error.find("unknown kind \"defragment\""), std::string::npos) << error;
  EXPECT_FALSE(read_text(bad, "finished_at").empty());

  // Nothing else is queued; the failed job is not claimed again.
  auto next = store->claim_next_job(std::chrono::seconds{600});
  ASSERT_TRUE(next.has_value()) << next.error().message;
  EXPECT_FALSE(next->has_value());
}

}  // namespace
}  // namespace swinglab::storage
