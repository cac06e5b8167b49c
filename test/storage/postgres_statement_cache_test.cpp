// The prepared statements of a PostgreSQL connection: bounded, and a statement
// still held by a cursor is never deallocated to make room.
#include "storage/postgres_db.hpp"

#include "test/storage/backends.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

namespace swinglab::storage::sql {
namespace {

// More distinct texts than the connection keeps prepared (kMaxPrepared).
constexpr int kTexts = 400;

TEST(PostgresStatementCache, AHeldStatementSurvivesTheCacheFillingUp) {
  const std::optional<std::string> url = testing_backends::postgres_test_url();
  if (!url) {
    if (testing_backends::postgres_required()) FAIL() << "SWINGLAB_TEST_POSTGRES_URL is not set";
    GTEST_SKIP() << "no PostgreSQL test database (SWINGLAB_TEST_POSTGRES_URL)";
  }
  auto opened = PostgresConnection::open(*url, std::chrono::milliseconds(1000));
  ASSERT_TRUE(opened) << opened.error().message;
  PostgresConnection& db = **opened;

  auto held = db.prepare("SELECT CAST(?1 AS BIGINT) * 2");
  ASSERT_TRUE(held) << held.error().message;
  for (int k = 0; k < kTexts; ++k) {
    auto statement = db.prepare("SELECT CAST(?1 AS BIGINT) + " + std::to_string(k));
    ASSERT_TRUE(statement) << statement.error().message;
    statement->bind(1, std::int64_t{1000});
    auto row = statement->step();
    ASSERT_TRUE(row && *row) << (row ? "no row" : row.error().message);
    EXPECT_EQ(statement->int64_at(0), 1000 + k);
  }
  held->bind(1, std::int64_t{21});
  auto row = held->step();
  ASSERT_TRUE(row && *row) << (row ? "no row" : row.error().message);
  EXPECT_EQ(held->int64_at(0), 42);
}

TEST(PostgresParameters, QuestionMarksBecomeNumberedOutsideQuotes) {
  EXPECT_EQ(to_postgres_parameters("SELECT ?1, ?2 WHERE a = ?1"), "SELECT $1, $2 WHERE a = $1");
  EXPECT_EQ(to_postgres_parameters("a = ? AND b = ? LIMIT ?3"), "a = $1 AND b = $2 LIMIT $3");
  EXPECT_EQ(to_postgres_parameters("x LIKE '?%' AND \"odd?\" = ?"), "x LIKE '?%' AND \"odd?\" = $1");
  EXPECT_EQ(to_postgres_parameters("'it''s ?' || ?2"), "'it''s ?' || $2");
}

}  // namespace
}  // namespace swinglab::storage::sql
