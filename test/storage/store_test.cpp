// Logs and analyses in the Store: round trips of bytes and samples, duplicates,
// validation, filters/sort/pagination, metadata updates and cascading deletes.
#include "storage/store.hpp"

#include "ingest/parse.hpp"

#include "test/storage/backends.hpp"

#include <gtest/gtest.h>

#include <sys/mman.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>

namespace swinglab::storage {
namespace {

namespace fs = std::filesystem;
using Kind = StorageError::Kind;

class TempDir {
 public:
  TempDir() {
    std::string pattern = (fs::temp_directory_path() / "swinglab-store-XXXXXX").string();
    if (mkdtemp(pattern.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
    path_ = pattern;
  }
  ~TempDir() { fs::remove_all(path_); }
  std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  fs::path path_;
};

std::string read_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream out;
  out << in.rdbuf();
  return out.str();
}

// A small synthetic log whose bytes (and so hash) depend on seed.
NewLog make_log(int seed, std::size_t samples = 16) {
  NewLog log;
  log.bytes = "t,mx,my\n# seed " + std::to_string(seed) + "\n";
  for (std::size_t i = 0; i < samples; ++i) {
    const double angle = 2.0 * M_PI * static_cast<double>(i) / static_cast<double>(samples);
    log.samples[Channel::t].push_back(static_cast<double>(i));
    log.samples[Channel::mx].push_back(100.0 * std::cos(angle) + seed);
    log.samples[Channel::my].push_back(90.0 * std::sin(angle));
  }
  log.metadata.file_name = "swing-" + std::to_string(seed) + ".csv";
  log.metadata.source_format = "csv";
  log.metadata.unit = "counts";
  return log;
}

using testing_backends::OnEachBackend;

class Archive : public OnEachBackend {};
SWINGLAB_ON_EACH_BACKEND(Archive);

std::int64_t insert(Store& store, const NewLog& log) {
  auto outcome = store.insert_log(log);
  if (!outcome) throw std::runtime_error(outcome.error().message);
  return outcome->log.id;
}

TEST(Store, RealLogRoundTripsBytesAndSamples) {
  TempDir dir;
  auto store = Store::open(dir.file("swinglab.db"));
  ASSERT_TRUE(store.has_value()) << store.error().message;
  const fs::path file = fs::path(SWINGLAB_REAL_LOGS_DIR) / "xio-fusion" / "mag.csv";
  const std::string bytes = read_file(file);
  ASSERT_FALSE(bytes.empty()) << file;
  auto parsed = ingest::parse_log(bytes);
  ASSERT_TRUE(parsed.has_value()) << parsed.error().message;

  NewLog log;
  log.bytes = bytes;
  log.samples = parsed->samples;
  log.metadata.file_name = "mag.csv";
  log.metadata.source_format = std::string(ingest::to_string(parsed->format));
  auto outcome = store->insert_log(log);
  ASSERT_TRUE(outcome.has_value()) << outcome.error().message;
  EXPECT_FALSE(outcome->duplicate);
  EXPECT_EQ(outcome->log.sample_count, static_cast<std::int64_t>(parsed->samples.size()));
  EXPECT_EQ(outcome->log.byte_size, static_cast<std::int64_t>(bytes.size()));
  EXPECT_EQ(outcome->log.content_hash.size(), 64U);

  auto original = store->load_original(outcome->log.id);
  ASSERT_TRUE(original.has_value());
  EXPECT_EQ(*original, bytes);
  auto samples = store->load_samples(outcome->log.id);
  ASSERT_TRUE(samples.has_value()) << samples.error().message;
  EXPECT_EQ(*samples, parsed->samples);
  auto stored = store->get_log(outcome->log.id);
  ASSERT_TRUE(stored.has_value());
  EXPECT_EQ(*stored, outcome->log);
}

TEST_P(Archive, ContentHashIsSha256OfTheBytes) {
  Store store = open_store();
  NewLog log = make_log(1);
  log.bytes = "abc";  // FIPS 180-2 test vector
  auto outcome = store.insert_log(log);
  ASSERT_TRUE(outcome.has_value());
  EXPECT_EQ(outcome->log.content_hash, "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
}

TEST_P(Archive, BorrowedBytesAreStoredAsOwnedOnes) {
  Store store = open_store();
  NewLog log = make_log(3);
  const std::string original = "t,mx,my\n# borrowed\n";
  log.bytes = LogBytes::borrowed(original);
  auto outcome = store.insert_log(log);
  ASSERT_TRUE(outcome.has_value()) << outcome.error().message;
  EXPECT_EQ(outcome->log.byte_size, static_cast<std::int64_t>(original.size()));
  EXPECT_EQ(*store.load_original(outcome->log.id), original);
  // The same bytes owned are the same log.
  log.bytes = std::string(original);
  auto again = store.insert_log(log);
  ASSERT_TRUE(again.has_value());
  EXPECT_TRUE(again->duplicate);
}

TEST_P(Archive, AFileLargerThanTheArchiveKeepsIsRefusedBeforeAnyWrite) {
  Store store = open_store();
  // Address space only: the pages are never touched, the refusal comes first.
  const std::size_t size = kMaxStoredBytes + 1;
  void* pages = ::mmap(nullptr, size, PROT_READ, MAP_PRIVATE | MAP_ANONYMOUS | MAP_NORESERVE, -1, 0);
  ASSERT_NE(pages, MAP_FAILED);
  NewLog log = make_log(4);
  log.bytes = LogBytes::borrowed({static_cast<const char*>(pages), size});
  auto outcome = store.insert_log(log);
  ::munmap(pages, size);
  ASSERT_FALSE(outcome.has_value());
  EXPECT_EQ(outcome.error().kind, Kind::Invalid);
  EXPECT_NE(outcome.error().message.find("at most 1000000000 bytes"), std::string::npos) << outcome.error().message;
  auto listed = store.find_logs({}, {}, {});
  ASSERT_TRUE(listed.has_value());
  EXPECT_EQ(listed->total, 0);
}

TEST_P(Archive, SamplesAreBitIdentical) {
  Store store = open_store();
  NewLog log = make_log(2, 8);
  log.samples[Channel::mx] = {-0.0,
                              std::numeric_limits<double>::denorm_min(),
                              0.1 + 0.2,
                              std::nextafter(1.0, 2.0),
                              -std::numeric_limits<double>::max(),
                              std::numeric_limits<double>::quiet_NaN(),
                              std::numeric_limits<double>::infinity(),
                              6497.2};
  log.samples[Channel::heading_ref] = {0, 45, 90, 135, 180, 225, 270, 315};
  const std::int64_t id = insert(store, log);
  auto samples = store.load_samples(id);
  ASSERT_TRUE(samples.has_value()) << samples.error().message;
  for (std::size_t c = 0; c < kChannelCount; ++c) {
    const auto& expected = log.samples.channels[c];
    const auto& actual = samples->channels[c];
    ASSERT_EQ(actual.size(), expected.size()) << kChannelNames[c];
    for (std::size_t i = 0; i < expected.size(); ++i) {
      EXPECT_EQ(std::bit_cast<std::uint64_t>(actual[i]), std::bit_cast<std::uint64_t>(expected[i]))
          << kChannelNames[c] << "[" << i << "]";
    }
  }
  auto record = store.get_log(id);
  ASSERT_TRUE(record.has_value());
  EXPECT_EQ(record->channels,
            (std::vector<Channel>{Channel::t, Channel::mx, Channel::my, Channel::heading_ref}));
}

TEST_P(Archive, DuplicateReturnsSameLogAndListsMetadataDifferences) {
  Store store = open_store();
  NewLog first = make_log(3);
  first.metadata.device_id = "hmr-1";
  first.metadata.tags = {"lab"};
  first.enqueue_analysis = true;
  auto a = store.insert_log(first);
  ASSERT_TRUE(a.has_value());

  NewLog again = first;
  again.metadata.device_id = "hmr-2";
  again.metadata.notes = "second try";
  again.metadata.unit = "";  // not given: not a difference
  again.metadata.tags = {"lab", "ship"};
  auto b = store.insert_log(again);
  ASSERT_TRUE(b.has_value());
  EXPECT_TRUE(b->duplicate);
  EXPECT_EQ(b->log.id, a->log.id);
  EXPECT_EQ(b->log.metadata.device_id, "hmr-1");  // not merged
  EXPECT_FALSE(b->job.has_value());
  EXPECT_EQ(b->metadata_differences,
            (std::vector<std::string>{"device_id: stored \"hmr-1\", upload \"hmr-2\"",
                                      "notes: stored \"\", upload \"second try\"",
                                      "tags: stored [lab], upload [lab, ship]"}));
  EXPECT_EQ(store.count_logs().value(), 1);
  EXPECT_EQ(store.count_jobs_by_state().value().queued, 1);

  auto identical = store.insert_log(first);
  ASSERT_TRUE(identical.has_value());
  EXPECT_TRUE(identical->duplicate);
  EXPECT_TRUE(identical->metadata_differences.empty());
}

TEST_P(Archive, InsertWithAnalysisQueuesJobInSameTransaction) {
  Store store = open_store();
  NewLog log = make_log(4);
  log.enqueue_analysis = true;
  log.analysis_payload = R"({"parameters":"default"})";
  auto outcome = store.insert_log(log);
  ASSERT_TRUE(outcome.has_value());
  ASSERT_TRUE(outcome->job.has_value());
  EXPECT_EQ(outcome->job->kind, JobKind::Analyze);
  EXPECT_EQ(outcome->job->state, JobState::Queued);
  EXPECT_EQ(outcome->job->log_id, outcome->log.id);
  EXPECT_EQ(outcome->job->payload, log.analysis_payload);
  auto latest = store.latest_job_for_log(outcome->log.id);
  ASSERT_TRUE(latest.has_value());
  EXPECT_EQ(*latest, outcome->job);
}

TEST_P(Archive, RejectsBadInputAndStoresNothing) {
  Store store = open_store();
  auto expect_invalid = [&](const NewLog& log, const std::string& message) {
    auto outcome = store.insert_log(log);
    ASSERT_FALSE(outcome.has_value()) << message;
    EXPECT_EQ(outcome.error().kind, Kind::Invalid);
    EXPECT_EQ(outcome.error().message, message);
  };
  NewLog empty_samples = make_log(5);
  empty_samples.samples = SampleTable{};
  empty_samples.enqueue_analysis = true;
  expect_invalid(empty_samples, "a log needs the samples of both mx and my");
  NewLog no_my = make_log(6);
  no_my.samples[Channel::my].clear();
  expect_invalid(no_my, "a log needs the samples of both mx and my");
  NewLog ragged = make_log(7);
  ragged.samples[Channel::t].pop_back();
  expect_invalid(ragged, "channel t has 15 samples, mx has 16");
  NewLog no_bytes = make_log(8);
  no_bytes.bytes = LogBytes{};
  expect_invalid(no_bytes, "the uploaded file is empty");
  NewLog empty_tag = make_log(9);
  empty_tag.metadata.tags = {"ok", ""};
  expect_invalid(empty_tag, "a tag must not be empty");
  NewLog bad_time = make_log(10);
  bad_time.uploaded_at = "13/12/2026";
  expect_invalid(bad_time, "uploaded_at \"13/12/2026\" is not YYYY-MM-DDTHH:MM:SS[.mmm]Z");

  EXPECT_EQ(store.count_logs().value(), 0);
  EXPECT_EQ(store.count_jobs_by_state().value(), JobCounts{});
}

class StoreQueries : public OnEachBackend {
 protected:
  void SetUp() override {
    OnEachBackend::SetUp();
    if (IsSkipped() || HasFatalFailure()) return;
    holder.emplace(open_store());
    // Five logs, two devices, two sessions; uploaded a day apart.
    const char* devices[] = {"hmr-1", "hmr-1", "hmr-2", "hmr-2", "hmr-1"};
    const char* cases[] = {"original", "hard_iron", "soft_iron", "combined", "original"};
    const char* sessions[] = {"lab", "lab", "lab", "ship", "ship"};
    for (int i = 0; i < 5; ++i) {
      NewLog log = make_log(100 + i, static_cast<std::size_t>(10 + i));
      log.metadata.device_id = devices[i];
      log.metadata.case_label = cases[i];
      log.metadata.session_id = sessions[i];
      log.metadata.platform = i < 3 ? "turntable" : "vessel";
      log.metadata.tags = i % 2 == 0 ? std::vector<std::string>{"even", "paper"}
                                     : std::vector<std::string>{"odd"};
      log.uploaded_at = "2026-12-0" + std::to_string(i + 1) + "T10:00:00.000Z";
      ids.push_back(insert(store(), log));
    }
  }

  std::vector<std::int64_t> ids_of(const LogPage& page) {
    std::vector<std::int64_t> out;
    for (const LogRecord& log : page.rows) out.push_back(log.id);
    return out;
  }

  Store& store() { return *holder; }

  std::optional<Store> holder;
  std::vector<std::int64_t> ids;
};
SWINGLAB_ON_EACH_BACKEND(StoreQueries);

TEST_P(StoreQueries, FiltersCombineAndCount) {
  auto page = store().find_logs(LogFilter{.device = "hmr-1"});
  ASSERT_TRUE(page.has_value());
  EXPECT_EQ(page->total, 3);
  EXPECT_EQ(ids_of(*page), (std::vector<std::int64_t>{ids[4], ids[1], ids[0]}));  // newest first

  page = store().find_logs(LogFilter{.device = "hmr-1", .session = "ship"});
  EXPECT_EQ(ids_of(*page), (std::vector<std::int64_t>{ids[4]}));
  page = store().find_logs(LogFilter{.case_label = "soft_iron"});
  EXPECT_EQ(ids_of(*page), (std::vector<std::int64_t>{ids[2]}));
  page = store().find_logs(LogFilter{.platform = "vessel"});
  EXPECT_EQ(page->total, 2);
  page = store().find_logs(LogFilter{.tag = "paper"}, Sort{SortField::Id, false});
  EXPECT_EQ(ids_of(*page), (std::vector<std::int64_t>{ids[0], ids[2], ids[4]}));
  page = store().find_logs(LogFilter{.uploaded_from = "2026-12-02T10:00:00.000Z",
                                   .uploaded_to = "2026-12-04T10:00:00.000Z"},
                         Sort{SortField::UploadedAt, false});
  EXPECT_EQ(ids_of(*page), (std::vector<std::int64_t>{ids[1], ids[2]}));
  page = store().find_logs(LogFilter{.device = "nobody"});
  EXPECT_EQ(page->total, 0);
  EXPECT_TRUE(page->rows.empty());
  EXPECT_EQ(page->rows.size(), 0U);
  auto all = store().find_log_ids(LogFilter{.tag = "odd"});
  ASSERT_TRUE(all.has_value());
  EXPECT_EQ(*all, (std::vector<std::int64_t>{ids[1], ids[3]}));
}

TEST_P(StoreQueries, SortsAndPaginatesWithTotal) {
  auto page = store().find_logs({}, Sort{SortField::SampleCount, true}, Page{.limit = 2, .offset = 0});
  ASSERT_TRUE(page.has_value());
  EXPECT_EQ(page->total, 5);
  EXPECT_EQ(ids_of(*page), (std::vector<std::int64_t>{ids[4], ids[3]}));
  page = store().find_logs({}, Sort{SortField::SampleCount, true}, Page{.limit = 2, .offset = 4});
  EXPECT_EQ(page->total, 5);
  EXPECT_EQ(ids_of(*page), (std::vector<std::int64_t>{ids[0]}));
  page = store().find_logs({}, Sort{SortField::CaseLabel, false}, Page{.limit = 10, .offset = 0});
  // combined, hard_iron, original (ids 0 then 4), soft_iron.
  EXPECT_EQ(ids_of(*page), (std::vector<std::int64_t>{ids[3], ids[1], ids[0], ids[4], ids[2]}));
  EXPECT_EQ(page->rows[0].metadata.tags, (std::vector<std::string>{"odd"}));

  auto bad = store().find_logs({}, {}, Page{.limit = 0, .offset = 0});
  ASSERT_FALSE(bad.has_value());
  EXPECT_EQ(bad.error().kind, Kind::Invalid);
  bad = store().find_logs({}, {}, Page{.limit = 5, .offset = -1});
  EXPECT_EQ(bad.error().kind, Kind::Invalid);
  EXPECT_EQ(sort_field_from_string("sample_count"), SortField::SampleCount);
  EXPECT_EQ(sort_field_from_string("content_hash; DROP TABLE logs"), std::nullopt);
}

TEST_P(StoreQueries, TextSearchTreatsWildcardsLiterally) {
  ASSERT_TRUE(store().update_log_metadata(ids[1], LogPatch{.notes = "magnet at 50% power"}).has_value());
  ASSERT_TRUE(store().update_log_metadata(ids[2], LogPatch{.notes = "magnet at 505 mm"}).has_value());
  auto page = store().find_logs(LogFilter{.text = "50%"});
  ASSERT_TRUE(page.has_value());
  EXPECT_EQ(ids_of(*page), (std::vector<std::int64_t>{ids[1]}));
  page = store().find_logs(LogFilter{.text = "MAGNET"});
  EXPECT_EQ(page->total, 2);
  page = store().find_logs(LogFilter{.text = "swing-10_"});
  EXPECT_EQ(page->total, 0);
  page = store().find_logs(LogFilter{.text = "swing-103"});  // file name
  EXPECT_EQ(ids_of(*page), (std::vector<std::int64_t>{ids[3]}));
}

TEST_P(StoreQueries, LogsInSessionOldestFirst) {
  auto logs = store().logs_in_session("lab");
  ASSERT_TRUE(logs.has_value());
  ASSERT_EQ(logs->size(), 3U);
  EXPECT_EQ((*logs)[0].id, ids[0]);
  EXPECT_EQ((*logs)[2].id, ids[2]);
  EXPECT_TRUE(store().logs_in_session("none").value().empty());
}

TEST_P(StoreQueries, UpdateChangesOnlyGivenFields) {
  auto before = store().get_log(ids[0]).value();
  auto updated = store().update_log_metadata(ids[0], LogPatch{.case_label = "hard_iron",
                                                            .tags = std::vector<std::string>{"z", "a", "z"}});
  ASSERT_TRUE(updated.has_value()) << updated.error().message;
  EXPECT_EQ(updated->metadata.case_label, "hard_iron");
  EXPECT_EQ(updated->metadata.tags, (std::vector<std::string>{"a", "z"}));
  EXPECT_EQ(updated->metadata.device_id, before.metadata.device_id);
  EXPECT_EQ(updated->content_hash, before.content_hash);
  EXPECT_EQ(store().find_logs(LogFilter{.tag = "paper"})->total, 2);
  EXPECT_EQ(store().get_log(ids[0]).value(), *updated);

  auto missing = store().update_log_metadata(9999, LogPatch{.notes = "x"});
  ASSERT_FALSE(missing.has_value());
  EXPECT_EQ(missing.error().kind, Kind::NotFound);
  auto bad = store().update_log_metadata(ids[0], LogPatch{.tags = std::vector<std::string>{""}});
  EXPECT_EQ(bad.error().kind, Kind::Invalid);
}

TEST_P(StoreQueries, DeleteCascadesToBytesSamplesAnalysesAndJobs) {
  const std::int64_t id = ids[2];
  ASSERT_TRUE(store().save_analysis(id, "1", "default", "{}").has_value());
  auto job = store().create_job(JobKind::Analyze, id, "{}");
  ASSERT_TRUE(job.has_value());
  ASSERT_TRUE(store().delete_log(id).has_value());

  EXPECT_EQ(store().get_log(id).error().kind, Kind::NotFound);
  EXPECT_EQ(store().load_original(id).error().kind, Kind::NotFound);
  EXPECT_EQ(store().load_samples(id).error().kind, Kind::NotFound);
  EXPECT_EQ(store().find_analysis(id, "1", "default").error().kind, Kind::NotFound);
  EXPECT_EQ(store().get_job(job->id).error().kind, Kind::NotFound);
  EXPECT_EQ(store().find_logs(LogFilter{.tag = "paper"})->total, 2);
  EXPECT_EQ(store().count_logs().value(), 4);
  EXPECT_EQ(store().delete_log(id).error().kind, Kind::NotFound);
  // The same bytes can be uploaded again once deleted.
  auto again = store().insert_log(make_log(102, 12));
  ASSERT_TRUE(again.has_value());
  EXPECT_FALSE(again->duplicate);
}

TEST_P(Archive, AnalysisSaveIsIdempotentPerKey) {
  Store store = open_store();
  const std::int64_t id = insert(store, make_log(20));
  EXPECT_EQ(store.latest_analysis(id, "1").value(), std::nullopt);
  auto first = store.save_analysis(id, "1", "default", R"({"rx":1})");
  ASSERT_TRUE(first.has_value()) << first.error().message;
  auto replaced = store.save_analysis(id, "1", "default", R"({"rx":2})");
  ASSERT_TRUE(replaced.has_value());
  EXPECT_EQ(replaced->id, first->id);
  auto found = store.find_analysis(id, "1", "default");
  ASSERT_TRUE(found.has_value());
  ASSERT_TRUE(found->has_value());
  EXPECT_EQ((*found)->result, R"({"rx":2})");
  ASSERT_TRUE(store.save_analysis(id, "2", "default", R"({"rx":3})").has_value());
  auto other = store.save_analysis(id, "1", "tilt=on", R"({"rx":4})");
  ASSERT_TRUE(other.has_value());
  EXPECT_NE(other->id, first->id);
  EXPECT_EQ(store.latest_analysis(id, "1").value()->result, R"({"rx":4})");
  EXPECT_EQ(store.latest_analysis(id, "2").value()->result, R"({"rx":3})");
  EXPECT_EQ(store.find_analysis(id, "3", "default").value(), std::nullopt);
  EXPECT_EQ(store.save_analysis(777, "1", "default", "{}").error().kind, Kind::NotFound);
}

TEST_P(Archive, LatestAnalysisAndItsStampTellAMissingLogFromAMissingResult) {
  Store store = open_store();
  const std::int64_t id = insert(store, make_log(21));
  EXPECT_EQ(store.latest_analysis(id + 100, "1").error().kind, Kind::NotFound);
  EXPECT_EQ(store.latest_analysis_stamp(id + 100, "1").error().kind, Kind::NotFound);
  EXPECT_EQ(store.latest_analysis_stamp(id, "1").value(), std::nullopt);
  ASSERT_TRUE(store.save_analysis(id, "1", "default", R"({"rx":1})").has_value());
  auto latest = store.save_analysis(id, "1", "tilt=on", R"({"rx":2})");
  ASSERT_TRUE(latest.has_value());
  auto replaced = store.save_analysis(id, "1", "tilt=on", R"({"rx":3})");
  ASSERT_TRUE(replaced.has_value());
  ASSERT_TRUE(store.save_analysis(id, "2", "default", R"({"rx":4})").has_value());
  auto full = store.latest_analysis(id, "1").value();
  auto stamp = store.latest_analysis_stamp(id, "1").value();
  ASSERT_TRUE(full && stamp);
  EXPECT_EQ(full->id, latest->id);
  EXPECT_EQ(full->result, R"({"rx":3})");
  EXPECT_EQ(full->parameters_key, "tilt=on");
  EXPECT_EQ(stamp->id, full->id);
  EXPECT_EQ(stamp->log_id, id);
  EXPECT_EQ(stamp->revision, replaced->revision);
  EXPECT_EQ(stamp->created_at, full->created_at);
  EXPECT_EQ(stamp->result, "") << "the stamp never reads the result text";
  EXPECT_EQ(store.latest_analysis_stamp(id, "3").value(), std::nullopt);
}

TEST_P(Archive, AStampReadOnAnIdleConnectionOnlyIsTheSameStamp) {
  Store store = open_store();
  const std::int64_t id = insert(store, make_log(22));
  auto saved = store.save_analysis(id, "1", "default", R"({"rx":1})");
  ASSERT_TRUE(saved.has_value());
  // Every call has given its connection back, so one is idle.
  auto stamp = store.latest_analysis_stamp(id, "1", Store::Acquire::IdleOnly);
  ASSERT_TRUE(stamp.has_value()) << stamp.error().message;
  ASSERT_TRUE(stamp->has_value());
  EXPECT_EQ((*stamp)->id, saved->id);
  EXPECT_EQ((*stamp)->revision, saved->revision);
  EXPECT_EQ(store.latest_analysis_stamp(id + 100, "1", Store::Acquire::IdleOnly).error().kind, Kind::NotFound);
}

TEST(Store, ErrorKindsHaveStableNames) {
  EXPECT_EQ(to_string(Kind::NotFound), "not_found");
  EXPECT_EQ(to_string(Kind::SchemaTooNew), "schema_too_new");
  EXPECT_EQ(to_string(Kind::Busy), "busy");
  EXPECT_EQ(format_timestamp(std::chrono::sys_days{std::chrono::year{2026} / 12 / 13} +
                             std::chrono::hours{17} + std::chrono::minutes{57} +
                             std::chrono::milliseconds{30123}),
            "2026-12-13T17:57:30.123Z");
}

}  // namespace
}  // namespace swinglab::storage
