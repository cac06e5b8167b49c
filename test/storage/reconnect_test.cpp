// A pooled PostgreSQL connection that the server drops (a restart, a network
// cut, an administrator's pg_terminate_backend) fails the one call that held
// it and is then replaced: the Store keeps serving without a restart.
#include "storage/store.hpp"

#include "test/storage/backends.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <string>

namespace swinglab::storage {
namespace {

using testing_backends::Backend;
using testing_backends::TestArchive;

TEST(PostgresReconnect, ADroppedConnectionFailsOneCallAndIsReplaced) {
  if (!testing_backends::postgres_test_url()) {
    if (testing_backends::postgres_required()) FAIL() << "SWINGLAB_TEST_POSTGRES_URL is not set";
    GTEST_SKIP() << "no PostgreSQL test database (SWINGLAB_TEST_POSTGRES_URL)";
  }
  TestArchive archive(Backend::Postgres);
  // A name of its own, so that only this test's connection is terminated.
  const std::string application = "swinglab_reconnect_" + std::to_string(::getpid());
  auto store = Store::open(archive.name() + "&application_name=" + application, OpenOptions{.pool_size = 1});
  ASSERT_TRUE(store.has_value()) << store.error().message;
  ASSERT_EQ(store->count_logs().value(), 0);

  testing_backends::run_admin(testing_backends::postgres_test_url().value(),
                              "SELECT pg_terminate_backend(pid) FROM pg_stat_activity WHERE application_name = '" +
                                  application + "'");
  const Result<std::int64_t> during = store->count_logs();
  ASSERT_FALSE(during.has_value());
  EXPECT_EQ(during.error().kind, StorageError::Kind::Io) << during.error().message;
  const Result<std::int64_t> after = store->count_logs();
  ASSERT_TRUE(after.has_value()) << after.error().message;
  EXPECT_EQ(*after, 0);
}

}  // namespace
}  // namespace swinglab::storage
