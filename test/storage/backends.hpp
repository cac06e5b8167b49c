// The storage backends the shared Store tests run on: every TEST_P of a
// fixture derived from OnEachBackend runs once on a SQLite file and once on
// PostgreSQL. scripts/test.sh starts a throw-away PostgreSQL cluster and names
// its database in SWINGLAB_TEST_POSTGRES_URL; without it the PostgreSQL runs
// are skipped, unless SWINGLAB_REQUIRE_POSTGRES=1 makes them fail.
#pragma once

#include "storage/store.hpp"

#include <gtest/gtest.h>
#include <libpq-fe.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>

namespace swinglab::storage::testing_backends {

enum class Backend { Sqlite, Postgres };

inline std::string backend_name(const ::testing::TestParamInfo<Backend>& info) {
  return info.param == Backend::Sqlite ? "sqlite" : "postgres";
}

inline std::optional<std::string> postgres_test_url() {
  const char* url = std::getenv("SWINGLAB_TEST_POSTGRES_URL");
  if (url == nullptr || *url == '\0') return std::nullopt;
  return std::string(url);
}

inline bool postgres_required() {
  const char* required = std::getenv("SWINGLAB_REQUIRE_POSTGRES");
  return required != nullptr && std::string(required) == "1";
}

// Runs one administrative statement on the test database (a schema made or
// dropped); throws, because a test database that cannot be set up is broken
// infrastructure, not a result.
inline void run_admin(const std::string& url, const std::string& statement) {
  PGconn* conn = PQconnectdb(url.c_str());
  PQsetNoticeProcessor(conn, [](void*, const char*) {}, nullptr);  // DROP … CASCADE lists what it drops
  std::string failure;
  if (PQstatus(conn) != CONNECTION_OK) {
    failure = PQerrorMessage(conn);
  } else {
    PGresult* result = PQexec(conn, statement.c_str());
    const ExecStatusType status = PQresultStatus(result);
    if (status != PGRES_COMMAND_OK && status != PGRES_TUPLES_OK) failure = PQresultErrorMessage(result);
    PQclear(result);
  }
  PQfinish(conn);
  if (!failure.empty()) throw std::runtime_error(statement + ": " + failure);
}

// A fresh, empty archive: a SQLite file in a temporary folder, or a schema of
// its own in the PostgreSQL test database (tests run in parallel on one
// database), dropped at the end.
class TestArchive {
 public:
  explicit TestArchive(Backend backend) : backend_(backend) {
    static std::atomic<int> counter{0};
    const std::string unique = std::to_string(::getpid()) + "_" + std::to_string(++counter);
    if (backend == Backend::Sqlite) {
      folder_ = std::filesystem::temp_directory_path() / ("swinglab-archive-" + unique);
      std::filesystem::create_directories(folder_);
      name_ = (folder_ / "swinglab.db").string();
      return;
    }
    base_url_ = postgres_test_url().value_or("");
    schema_ = "test_" + unique;
    run_admin(base_url_, "CREATE SCHEMA " + schema_);
    // search_path through the connection's options: -c search_path=<schema>.
    name_ = base_url_ + (base_url_.find('?') == std::string::npos ? "?" : "&") +
            "options=-csearch_path%3D" + schema_;
  }
  TestArchive(const TestArchive&) = delete;
  TestArchive& operator=(const TestArchive&) = delete;
  ~TestArchive() {
    if (backend_ == Backend::Sqlite) {
      std::error_code ignored;
      std::filesystem::remove_all(folder_, ignored);
      return;
    }
    try {
      run_admin(base_url_, "DROP SCHEMA " + schema_ + " CASCADE");
    } catch (const std::exception&) {
      // Left for the cluster's removal at the end of the run.
    }
  }

  // The database name Store::open takes: a file path or a libpq URL.
  const std::string& name() const { return name_; }

  Store open(const OpenOptions& options = {}) const {
    auto store = Store::open(name_, options);
    if (!store) throw std::runtime_error("opening the test archive: " + store.error().message);
    return std::move(*store);
  }

 private:
  Backend backend_;
  std::filesystem::path folder_;
  std::string base_url_;
  std::string schema_;
  std::string name_;
};

// A fixture whose tests run on each backend: archive() is new for each test.
class OnEachBackend : public ::testing::TestWithParam<Backend> {
 protected:
  void SetUp() override {
    if (GetParam() == Backend::Postgres && !postgres_test_url()) {
      if (postgres_required()) FAIL() << "SWINGLAB_REQUIRE_POSTGRES=1 but SWINGLAB_TEST_POSTGRES_URL is not set";
      GTEST_SKIP() << "no PostgreSQL test database (SWINGLAB_TEST_POSTGRES_URL); scripts/test.sh starts one";
    }
    archive_.emplace(GetParam());
  }
  const TestArchive& archive() const { return *archive_; }
  Store open_store(const OpenOptions& options = {}) const { return archive_->open(options); }

 private:
  std::optional<TestArchive> archive_;
};

}  // namespace swinglab::storage::testing_backends

// Runs every TEST_P of `fixture` on SQLite and on PostgreSQL.
#define SWINGLAB_ON_EACH_BACKEND(fixture)                                                          \
  INSTANTIATE_TEST_SUITE_P(Backends, fixture,                                                      \
                           ::testing::Values(::swinglab::storage::testing_backends::Backend::Sqlite, \
                                             ::swinglab::storage::testing_backends::Backend::Postgres), \
                           ::swinglab::storage::testing_backends::backend_name)
