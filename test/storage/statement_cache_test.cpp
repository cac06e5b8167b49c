// The compiled-statement cache of sql::SqliteConnection: a statement taken back from
// the cache reads fresh bindings, two live statements of one text stay apart,
// a schema change between uses is seen, and a released statement holds no read.
#include "storage/sqlite_db.hpp"

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>

namespace swinglab::storage::sql {
namespace {

class StatementCache : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = std::filesystem::path(::testing::TempDir()) /
            ("statement_cache_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + ".db");
    std::filesystem::remove(path_);
    auto opened = SqliteConnection::open(path_.string(), std::chrono::milliseconds(1000));
    ASSERT_TRUE(opened) << opened.error().message;
    db_ = std::move(*opened);
    ASSERT_TRUE(db_->exec("CREATE TABLE t (k INTEGER PRIMARY KEY, v TEXT NOT NULL)"));
    for (int k = 1; k <= 3; ++k) insert(k, "v" + std::to_string(k));
  }
  void TearDown() override {
    db_.reset();
    std::filesystem::remove(path_);
    std::filesystem::remove(path_.string() + "-wal");
    std::filesystem::remove(path_.string() + "-shm");
  }

  void insert(std::int64_t key, const std::string& value) {
    auto statement = db_->prepare("INSERT INTO t (k, v) VALUES (?1, ?2)");
    ASSERT_TRUE(statement);
    statement->bind(1, key);
    statement->bind(2, std::string_view(value));
    ASSERT_TRUE(statement->run());
  }

  std::string value_of(std::int64_t key) {
    auto statement = db_->prepare("SELECT v FROM t WHERE k = ?1");
    EXPECT_TRUE(statement);
    if (!statement) return {};
    statement->bind(1, key);
    auto row = statement->step();
    return row && *row ? statement->text_at(0) : std::string("(none)");
  }

  // Statements of the connection that are in the middle of a run (hold a read).
  int busy_statements() const {
    int busy = 0;
    for (sqlite3_stmt* s = sqlite3_next_stmt(db_->handle(), nullptr); s != nullptr;
         s = sqlite3_next_stmt(db_->handle(), s)) {
      busy += sqlite3_stmt_busy(s) != 0 ? 1 : 0;
    }
    return busy;
  }

  int compiled_statements() const {
    int count = 0;
    for (sqlite3_stmt* s = sqlite3_next_stmt(db_->handle(), nullptr); s != nullptr;
         s = sqlite3_next_stmt(db_->handle(), s)) {
      ++count;
    }
    return count;
  }

  std::filesystem::path path_;
  std::unique_ptr<SqliteConnection> db_;
};

TEST_F(StatementCache, AReusedStatementReadsItsNewBindingsAndIsCompiledOnce) {
  EXPECT_EQ(value_of(2), "v2");
  const int compiled = compiled_statements();
  EXPECT_GE(compiled, 2) << "the INSERT and the SELECT stay compiled after use";
  EXPECT_EQ(value_of(3), "v3");
  EXPECT_EQ(value_of(1), "v1");
  EXPECT_EQ(value_of(9), "(none)");
  EXPECT_EQ(compiled_statements(), compiled) << "the SELECT must come back from the cache, not be compiled again";
}

TEST_F(StatementCache, TwoLiveStatementsOfOneTextKeepTheirOwnCursor) {
  auto first = db_->prepare("SELECT k FROM t ORDER BY k");
  auto second = db_->prepare("SELECT k FROM t ORDER BY k");
  ASSERT_TRUE(first && second);
  ASSERT_TRUE(*first->step());
  ASSERT_TRUE(*first->step());
  EXPECT_EQ(first->int64_at(0), 2);
  ASSERT_TRUE(*second->step());
  EXPECT_EQ(second->int64_at(0), 1);
  ASSERT_TRUE(*first->step());
  EXPECT_EQ(first->int64_at(0), 3);
}

TEST_F(StatementCache, AReleasedStatementHoldsNoReadAndNoBinding) {
  {
    auto statement = db_->prepare("SELECT k FROM t WHERE k >= ?1 ORDER BY k");
    ASSERT_TRUE(statement);
    statement->bind(1, std::int64_t{1});
    ASSERT_TRUE(*statement->step());  // left in the middle of its rows
    EXPECT_EQ(busy_statements(), 1);
  }
  EXPECT_EQ(busy_statements(), 0);
  auto again = db_->prepare("SELECT k FROM t WHERE k >= ?1 ORDER BY k");
  ASSERT_TRUE(again);
  // Unbound: k >= NULL matches nothing, so the old binding is gone.
  EXPECT_FALSE(*again->step());
}

TEST_F(StatementCache, ASchemaChangeBetweenUsesIsSeen) {
  {
    auto statement = db_->prepare("SELECT * FROM t WHERE k = 1");
    ASSERT_TRUE(statement && *statement->step());
    EXPECT_EQ(statement->text_at(1), "v1");
  }
  ASSERT_TRUE(db_->exec("ALTER TABLE t ADD COLUMN w TEXT NOT NULL DEFAULT 'added'"));
  auto statement = db_->prepare("SELECT * FROM t WHERE k = 1");
  ASSERT_TRUE(statement && *statement->step());
  EXPECT_EQ(statement->text_at(2), "added");
}

TEST_F(StatementCache, MoreDistinctTextsThanTheCacheKeepsAreAllAnsweredRight) {
  for (int i = 0; i < 400; ++i) {
    auto statement = db_->prepare("SELECT " + std::to_string(i) + " + count(*) FROM t");
    ASSERT_TRUE(statement);
    ASSERT_TRUE(*statement->step());
    EXPECT_EQ(statement->int64_at(0), i + 3);
  }
  EXPECT_LT(compiled_statements(), 400) << "the cache is bounded";
}

TEST_F(StatementCache, ATransactionRollsBackThroughCachedStatements) {
  for (int round = 0; round < 3; ++round) {
    auto transaction = Transaction::begin(*db_, Transaction::Mode::Immediate);
    ASSERT_TRUE(transaction);
    insert(10 + round, "rolled back");
  }
  EXPECT_EQ(value_of(10), "(none)");
  {
    auto transaction = Transaction::begin(*db_, Transaction::Mode::Immediate);
    ASSERT_TRUE(transaction);
    insert(20, "kept");
    ASSERT_TRUE(transaction->commit());
  }
  EXPECT_EQ(value_of(20), "kept");
  EXPECT_EQ(busy_statements(), 0);
}

}  // namespace
}  // namespace swinglab::storage::sql
