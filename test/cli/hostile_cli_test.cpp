// `swinglab analyze` (summary and --json) on every file of the hostile-input
// corpus (test/hostile) and on the big inputs built at run time: it must end
// with an exit code, never a signal or a hang, refuse what the corpus README
// marks refused, and name the line where the refusal has one.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "test/hostile/hostile_corpus.hpp"

namespace {

namespace fs = std::filesystem;
using swinglab::hostile::Entry;
using swinglab::hostile::Location;

// A whole analysis of a corpus file takes milliseconds; the big inputs a
// second or two. A hang fails the file instead of blocking ctest.
constexpr std::chrono::seconds kRunTimeout{20};
// The exit statuses a shell reports for SIGABRT and SIGSEGV.
constexpr int kAbortStatus = 134;
constexpr int kSegvStatus = 139;

// The --format the server would use for this content type.
std::string format_for(const std::string& content_type) {
  if (content_type == "application/json") return "json";
  if (content_type == "text/csv" || content_type == "text/tab-separated-values") return "csv";
  if (content_type == "application/x-nmea") return "nmea";
  return "auto";
}

// Failures of one run against its entry, empty when it is right.
std::vector<std::string> check_run(const Entry& entry, const swinglab::hostile::ChildResult& run, bool json_output) {
  std::vector<std::string> problems;
  if (run.timed_out) return {"no exit within " + std::to_string(kRunTimeout.count()) + " s"};
  if (WIFSIGNALED(run.status)) {
    return {"killed by signal " + std::to_string(WTERMSIG(run.status)) + ": " + run.err.substr(0, 300)};
  }
  if (!WIFEXITED(run.status)) return {"neither exited nor was killed"};
  const int code = WEXITSTATUS(run.status);
  if (code == kAbortStatus || code == kSegvStatus) problems.push_back("exit status " + std::to_string(code));
  const bool analysis_refused = run.err.find("analysis refused") != std::string::npos;
  if (code == 0) {
    if (entry.expect == "refuse") problems.push_back("exit 0 for a file that must be refused");
    if (json_output) {
      const nlohmann::json document = nlohmann::json::parse(run.out, nullptr, false);
      if (document.is_discarded() || !document.is_object()) problems.push_back("--json output is not a JSON object");
    }
    return problems;
  }
  if (entry.expect == "accept" && !analysis_refused) {
    problems.push_back("valid file refused (exit " + std::to_string(code) + "): " + run.err.substr(0, 300));
    return problems;
  }
  if (analysis_refused) {
    if (entry.expect == "refuse") problems.push_back("parsed, then refused by the analysis: " + run.err.substr(0, 300));
    return problems;
  }
  // A parse refusal: the message names the line where one applies.
  if (entry.line.kind == Location::Kind::Exact && !swinglab::hostile::names_line(run.err, entry.line.low)) {
    problems.push_back("message does not name line " + std::to_string(entry.line.low) + ": " + run.err.substr(0, 300));
  }
  if (entry.line.kind == Location::Kind::Any && !swinglab::hostile::names_any_line(run.err)) {
    problems.push_back("message names no line: " + run.err.substr(0, 300));
  }
  return problems;
}

class HostileCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("swinglab-hostile-cli-" + std::to_string(getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  void analyze_all(const std::vector<Entry>& entries) {
    std::size_t failed_files = 0;
    for (const Entry& entry : entries) {
      std::vector<std::string> problems;
      for (const bool json_output : {false, true}) {
        std::vector<std::string> argv = {SWINGLAB_EXECUTABLE, "analyze", "--format", format_for(entry.content_type)};
        if (json_output) argv.push_back("--json");
        argv.push_back(entry.path.string());
        const swinglab::hostile::ChildResult run = swinglab::hostile::run_child(argv, dir_, kRunTimeout);
        for (const std::string& problem : check_run(entry, run, json_output)) {
          problems.push_back(std::string(json_output ? "--json: " : "summary: ") + problem);
        }
      }
      if (!problems.empty()) {
        ++failed_files;
        std::string text;
        for (const std::string& problem : problems) text += "\n  " + problem;
        ADD_FAILURE() << entry.file << " [" << entry.family << ", expect " << entry.expect << "]:" << text;
      }
    }
    std::printf("hostile analyze: %zu of %zu files handled as the corpus README says\n",
                entries.size() - failed_files, entries.size());
  }

  fs::path dir_;
};

// The corpus is split into shards, each its own ctest test, so that under the
// sanitizers' slowdown (two runs per file, each a fresh instrumented process)
// no one test approaches the per-test timeout and ctest -j spreads the work.
constexpr std::size_t kCorpusShards = 8;

class HostileCliShard : public HostileCli, public ::testing::WithParamInterface<std::size_t> {};

TEST_P(HostileCliShard, AnalyzeEndsWithAnExitCodeOnEveryCorpusFile) {
  const std::vector<Entry> entries = swinglab::hostile::load_manifest();
  ASSERT_GE(entries.size(), 200U);
  std::vector<Entry> shard;
  for (std::size_t i = GetParam(); i < entries.size(); i += kCorpusShards) shard.push_back(entries[i]);
  ASSERT_FALSE(shard.empty());
  analyze_all(shard);
}

INSTANTIATE_TEST_SUITE_P(Corpus, HostileCliShard, ::testing::Range<std::size_t>(0, kCorpusShards));

TEST_F(HostileCli, AnalyzeEndsWithAnExitCodeOnTheBigInputs) {
  const std::vector<Entry> entries = swinglab::hostile::write_big_inputs(dir_);
  ASSERT_EQ(entries.size(), 5U);
  analyze_all(entries);
}

}  // namespace
