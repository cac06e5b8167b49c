// An archive copied into another database (copy_archive): every field of every
// log kept, ids included, the id sequences moved past them, a non-empty target
// refused and an interrupted copy resumed. The source is a SQLite file; the
// target runs on each backend.
#include "storage/store.hpp"

#include "test/storage/backends.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

namespace swinglab::storage {
namespace {

namespace fs = std::filesystem;
using Kind = StorageError::Kind;
using testing_backends::Backend;
using testing_backends::OnEachBackend;
using testing_backends::TestArchive;

class ArchiveCopy : public OnEachBackend {};
SWINGLAB_ON_EACH_BACKEND(ArchiveCopy);

// Values whose bits a text round trip would lose: -0, a subnormal, infinity,
// a NaN with a payload, and the extremes of the range.
std::vector<double> awkward_values(int seed, std::size_t count) {
  std::vector<double> values;
  const double specials[] = {-0.0, std::numeric_limits<double>::denorm_min(), std::numeric_limits<double>::infinity(),
                             std::bit_cast<double>(std::uint64_t{0x7ff8'0000'dead'beef}),
                             std::numeric_limits<double>::max(), std::numeric_limits<double>::lowest()};
  for (std::size_t i = 0; i < count; ++i) {
    values.push_back(i < std::size(specials) ? specials[i] : 0.1 * static_cast<double>(i) + seed);
  }
  return values;
}

NewLog make_log(int seed) {
  NewLog log;
  log.bytes = "t,mx,my\n# seed " + std::to_string(seed) + "\n\x00\xff binary tail";
  constexpr std::size_t kSamples = 12;
  for (std::size_t i = 0; i < kSamples; ++i) log.samples[Channel::t].push_back(static_cast<double>(i));
  log.samples[Channel::mx] = awkward_values(seed, kSamples);
  log.samples[Channel::my] = awkward_values(seed + 1, kSamples);
  log.metadata.file_name = "swing-" + std::to_string(seed) + ".csv";
  log.metadata.source_format = "csv";
  log.metadata.unit = "counts";
  log.metadata.device_id = "hmr-" + std::to_string(seed);
  log.metadata.platform = seed % 2 ? "van" : "turntable";
  log.metadata.case_label = seed % 2 ? "hard_iron" : "original";
  log.metadata.session_id = "yard-" + std::to_string(seed % 2);
  log.metadata.tags = {"tag-" + std::to_string(seed), "shared"};
  log.metadata.notes = "notes of " + std::to_string(seed);
  log.uploaded_at = "2025-0" + std::to_string(seed) + "-02T03:04:05.678Z";
  return log;
}

std::int64_t insert(Store& store, NewLog log) {
  auto outcome = store.insert_log(log);
  if (!outcome) throw std::runtime_error(outcome.error().message);
  return outcome->log.id;
}

bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (std::bit_cast<std::uint64_t>(a[i]) != std::bit_cast<std::uint64_t>(b[i])) return false;
  }
  return true;
}

// A SQLite source of logs 1, 3 and 4 (2 was deleted, so the ids have a gap);
// log 1 has two analyses, one of them saved twice (revision 2); log 3 was read
// with a column mapping, a clock and an instance; a job is queued.
class Source {
 public:
  Source() : archive_(Backend::Sqlite), store_(archive_.open()) {
    insert(store_, make_log(1));
    const std::int64_t deleted = insert(store_, make_log(2));
    NewLog mapped = make_log(3);
    mapped.metadata.column_mapping = "mx:mag_x,my:mag_y";
    mapped.metadata.time_unit = "ms";
    mapped.metadata.instance = 2;
    insert(store_, mapped);
    insert(store_, make_log(4));
    if (!store_.delete_log(deleted)) throw std::runtime_error("delete_log");
    if (!store_.save_analysis(1, "v1", "p=a", R"({"first":1})")) throw std::runtime_error("save_analysis");
    if (!store_.save_analysis(1, "v2", "p=b", R"({"second":1})")) throw std::runtime_error("save_analysis");
    if (!store_.save_analysis(1, "v1", "p=a", R"({"first":2})")) throw std::runtime_error("save_analysis");
    if (!store_.create_job(JobKind::Analyze, 4, "{}")) throw std::runtime_error("create_job");
  }
  Store& store() { return store_; }
  const std::string& name() const { return archive_.name(); }
  static constexpr std::int64_t kIds[] = {1, 3, 4};

 private:
  TestArchive archive_;
  Store store_;
};

TEST_P(ArchiveCopy, KeepsEveryFieldOfEveryLog) {
  Source source;
  Store target = open_store();
  auto copied = copy_archive(source.store(), target);
  ASSERT_TRUE(copied) << copied.error().message;
  EXPECT_EQ(copied->total, 3);
  EXPECT_EQ(copied->copied, 3);
  EXPECT_EQ(copied->analyses, 2);
  EXPECT_EQ(copied->skipped, 0);
  EXPECT_EQ(target.count_logs().value(), 3);
  for (std::int64_t id : Source::kIds) {
    SCOPED_TRACE("log " + std::to_string(id));
    auto original = source.store().get_log(id);
    auto copy = target.get_log(id);
    ASSERT_TRUE(original && copy);
    EXPECT_EQ(*copy, *original);
    EXPECT_EQ(target.load_original(id).value(), source.store().load_original(id).value());
    SampleTable original_samples = source.store().load_samples(id).value();
    SampleTable copied_samples = target.load_samples(id).value();
    for (std::size_t c = 0; c < kChannelCount; ++c) {
      EXPECT_TRUE(same_bits(copied_samples.channels[c], original_samples.channels[c])) << kChannelNames[c];
    }
  }
  EXPECT_FALSE(target.get_log(2));
  EXPECT_EQ(target.get_log(3)->metadata.column_mapping, "mx:mag_x,my:mag_y");
  EXPECT_EQ(target.get_log(3)->metadata.instance, 2);
  EXPECT_EQ(target.get_log(4)->uploaded_at, "2025-04-02T03:04:05.678Z");
  EXPECT_EQ(target.get_log(4)->metadata.tags, (std::vector<std::string>{"shared", "tag-4"}));

  for (auto [version, parameters] : {std::pair{"v1", "p=a"}, std::pair{"v2", "p=b"}}) {
    auto original = source.store().find_analysis(1, version, parameters).value();
    auto copy = target.find_analysis(1, version, parameters).value();
    ASSERT_TRUE(original && copy);
    EXPECT_EQ(*copy, *original);  // id, result, created_at and revision
  }
  EXPECT_EQ(target.find_analysis(1, "v1", "p=a").value()->revision, 2);
  EXPECT_EQ(target.find_analysis(1, "v1", "p=a").value()->result, R"({"first":2})");
  EXPECT_EQ(target.find_analysis(1, "v2", "p=b").value()->revision, 1);
  EXPECT_EQ(target.latest_analysis_any_version(1).value(), source.store().latest_analysis_any_version(1).value());
  EXPECT_EQ(target.list_jobs(std::nullopt).value().total, 0);  // jobs are not copied
}

TEST_P(ArchiveCopy, NewRowsGetIdsAboveTheCopiedOnes) {
  Source source;
  Store target = open_store();
  ASSERT_TRUE(copy_archive(source.store(), target));
  const std::int64_t highest_analysis = target.find_analysis(1, "v2", "p=b").value()->id;
  const std::int64_t id = insert(target, make_log(5));
  EXPECT_EQ(id, 5);
  auto analysis = target.save_analysis(id, "v1", "p=a", "{}");
  ASSERT_TRUE(analysis) << analysis.error().message;
  EXPECT_GT(analysis->id, highest_analysis);
}

TEST_P(ArchiveCopy, RefusesATargetThatHoldsLogs) {
  Source source;
  Store target = open_store();
  insert(target, make_log(7));
  auto copied = copy_archive(source.store(), target);
  ASSERT_FALSE(copied);
  EXPECT_EQ(copied.error().kind, Kind::Conflict);
  EXPECT_NE(copied.error().message.find("already holds 1 log;"), std::string::npos) << copied.error().message;
  EXPECT_EQ(target.count_logs().value(), 1);
}

TEST_P(ArchiveCopy, ResumeSkipsTheLogsAlreadyCopied) {
  Source source;
  Store target = open_store();
  ASSERT_TRUE(copy_archive(source.store(), target));
  ASSERT_TRUE(target.delete_log(4));  // as if the copy had stopped before log 4
  ASSERT_FALSE(copy_archive(source.store(), target));

  ArchiveCopyOptions options;
  options.resume = true;
  auto resumed = copy_archive(source.store(), target, options);
  ASSERT_TRUE(resumed) << resumed.error().message;
  EXPECT_EQ(resumed->copied, 1);
  EXPECT_EQ(resumed->skipped, 2);
  EXPECT_EQ(resumed->analyses, 0);
  EXPECT_EQ(target.get_log(4).value(), source.store().get_log(4).value());
  EXPECT_EQ(target.find_analysis(1, "v1", "p=a").value()->revision, 2);  // kept, not copied again
}

TEST_P(ArchiveCopy, ResumeRefusesAnIdThatHoldsAnotherLog) {
  Source source;
  Store target = open_store();
  ASSERT_EQ(insert(target, make_log(9)), 1);  // id 1, other bytes
  ArchiveCopyOptions options;
  options.resume = true;
  auto resumed = copy_archive(source.store(), target, options);
  ASSERT_FALSE(resumed);
  EXPECT_EQ(resumed.error().kind, Kind::Conflict);
  EXPECT_NE(resumed.error().message.find("copying log 1 failed after 0 logs"), std::string::npos)
      << resumed.error().message;
  EXPECT_EQ(target.count_logs().value(), 1);
}

TEST_P(ArchiveCopy, RefusesARecordWhoseBytesDoNotMatchItsHash) {
  Source source;
  ArchivedLog archived = source.store().read_archived_log(3).value();
  archived.bytes[0] = 'T';
  Store target = open_store();
  auto written = target.write_archived_log(archived);
  ASSERT_FALSE(written);
  EXPECT_EQ(written.error().kind, Kind::Corrupt);
  EXPECT_EQ(target.count_logs().value(), 0);
}

TEST_P(ArchiveCopy, ReportsProgressEveryNLogs) {
  Source source;
  Store target = open_store();
  std::vector<std::int64_t> reported;
  ArchiveCopyOptions options;
  options.progress_every = 2;
  options.on_progress = [&](const ArchiveCopyProgress& progress) { reported.push_back(progress.done); };
  ASSERT_TRUE(copy_archive(source.store(), target, options));
  EXPECT_EQ(reported, (std::vector<std::int64_t>{2}));
}

TEST(ArchiveCopyNames, SameDatabaseByCanonicalPathOrUrl) {
  const fs::path folder = fs::temp_directory_path() / ("swinglab-same-" + std::to_string(::getpid()));
  fs::create_directories(folder / "sub");
  const std::string file = (folder / "a.db").string();
  EXPECT_TRUE(same_database(file, (folder / "sub" / ".." / "a.db").string()));
  EXPECT_FALSE(same_database(file, (folder / "b.db").string()));
  EXPECT_TRUE(same_database("postgresql://u@h/db", "postgresql://u@h/db"));
  EXPECT_FALSE(same_database("postgresql://u@h/db", "postgresql://u@h/other"));
  EXPECT_FALSE(same_database(":memory:", ":memory:"));
  fs::remove_all(folder);
}

TEST(ArchiveCopyNames, AMissingFileIsNotCreatedWhenCreateMissingIsOff) {
  const fs::path missing = fs::temp_directory_path() / ("swinglab-missing-" + std::to_string(::getpid()) + ".db");
  OpenOptions options;
  options.create_missing = false;
  auto store = Store::open(missing.string(), options);
  ASSERT_FALSE(store);
  EXPECT_EQ(store.error().kind, Kind::NotFound);
  EXPECT_FALSE(fs::exists(missing));
}

}  // namespace
}  // namespace swinglab::storage
