// Rewriting a stored result in place (a document's warnings brought up to
// date): only from the revision it was read at, keeping its time and its place
// among the log's results.
#include "storage/store.hpp"

#include "test/storage/backends.hpp"

#include <gtest/gtest.h>

#include <stdexcept>
#include <thread>

namespace swinglab::storage {
namespace {

using Kind = StorageError::Kind;

using testing_backends::OnEachBackend;

class AnalysisRewrite : public OnEachBackend {};
SWINGLAB_ON_EACH_BACKEND(AnalysisRewrite);

std::int64_t add_log(Store& store) {
  NewLog log;
  log.bytes = "log";
  log.samples[Channel::mx] = {1, 2, 3, 4, 5};
  log.samples[Channel::my] = {5, 4, 3, 2, 1};
  return store.insert_log(log).value().log.id;
}

TEST_P(AnalysisRewrite, ReplacesTheTextAtTheRevisionItWasReadAt) {
  Store store = open_store();
  const std::int64_t log = add_log(store);
  const AnalysisRecord saved = store.save_analysis(log, "v1", "default", R"({"a":1})").value();
  const AnalysisRecord rewritten = store.replace_analysis_result(saved.id, saved.revision, R"({"a":2})").value();
  EXPECT_EQ(rewritten.id, saved.id);
  EXPECT_EQ(rewritten.result, R"({"a":2})");
  EXPECT_EQ(rewritten.revision, saved.revision + 1);
  EXPECT_EQ(rewritten.created_at, saved.created_at);
  EXPECT_EQ(store.latest_analysis(log, "v1").value().value(), rewritten);

  // A writer that read the row before the rewrite cannot overwrite it.
  const std::expected<AnalysisRecord, StorageError> stale = store.replace_analysis_result(saved.id, saved.revision, "{}");
  ASSERT_FALSE(stale.has_value());
  EXPECT_EQ(stale.error().kind, Kind::Conflict);
  EXPECT_EQ(store.latest_analysis(log, "v1").value()->result, R"({"a":2})");

  const std::expected<AnalysisRecord, StorageError> gone = store.replace_analysis_result(saved.id + 100, 1, "{}");
  ASSERT_FALSE(gone.has_value());
  EXPECT_EQ(gone.error().kind, Kind::NotFound);
}

TEST_P(AnalysisRewrite, ARewrittenOlderResultStaysOlder) {
  Store store = open_store();
  const std::int64_t log = add_log(store);
  const AnalysisRecord older = store.save_analysis(log, "v1", "a", R"({"a":1})").value();
  // created_at has milliseconds: the second result is strictly newer.
  std::this_thread::sleep_for(std::chrono::milliseconds(5));
  const AnalysisRecord newer = store.save_analysis(log, "v1", "b", R"({"b":1})").value();
  ASSERT_TRUE(store.replace_analysis_result(older.id, older.revision, R"({"a":2})").has_value());
  EXPECT_EQ(store.latest_analysis(log, "v1").value()->id, newer.id);
}

}  // namespace
}  // namespace swinglab::storage
