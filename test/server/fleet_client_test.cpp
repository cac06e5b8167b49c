// examples/fleet_client.py against a real server: it uploads a folder, waits for
// the analyses, prints one row per file and exits non-zero on a refusal.
#include <sys/wait.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "ingest/parse.hpp"
#include "simulation/presets.hpp"
#include "simulation/simulator.hpp"
#include "test/hostile/hostile_corpus.hpp"
#include "test/server/server_process.hpp"

namespace swinglab::server {
namespace {

namespace fs = std::filesystem;
using testing::ServerProcess;

constexpr std::chrono::seconds kClientTimeout{120};

void write_file(const fs::path& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

std::string case_csv(std::string_view name, std::uint64_t seed) {
  simulation::SwingSpec spec = simulation::preset(name).value();
  spec.sample_count = 720;
  return ingest::write_csv(simulation::simulate(spec, seed).value().table, "counts");
}

class FleetClient : public testing::ServerTest {
 protected:
  hostile::ChildResult run_client(const ServerProcess& server, const fs::path& folder) {
    return hostile::run_child({"/usr/bin/env", "python3", std::string(SWINGLAB_SOURCE_DIR) + "/examples/fleet_client.py",
                               "--server", "http://127.0.0.1:" + std::to_string(server.port()), "--device",
                               "van-3", "--timeout", "100", folder.string()},
                              dir_, kClientTimeout);
  }
  // The table row of a file: the line that starts with its name.
  static std::string row_of(const std::string& table, const std::string& file) {
    const std::size_t at = table.find("\n" + file + " ");
    if (at == std::string::npos) return {};
    return table.substr(at + 1, table.find('\n', at + 1) - at - 1);
  }
};

TEST_F(FleetClient, AFolderOfGoodLogsEndsWithZeroAndOneRowEach) {
  ServerProcess server(db());
  const fs::path folder = dir_ / "good";
  fs::create_directories(folder);
  write_file(folder / "original.csv", case_csv("original", 3));
  write_file(folder / "hard1.csv", case_csv("hard1", 4));
  const hostile::ChildResult run = run_client(server, folder);
  ASSERT_FALSE(run.timed_out);
  ASSERT_TRUE(WIFEXITED(run.status)) << run.err;
  EXPECT_EQ(WEXITSTATUS(run.status), 0) << run.out << run.err;
  for (const char* file : {"original.csv", "hard1.csv"}) {
    const std::string row = row_of(run.out, file);
    EXPECT_NE(row.find("analysed"), std::string::npos) << run.out;
  }
  // The hard-iron case's centre as Table 1 prints it (480.8, 5734.0), to the row's precision.
  EXPECT_NE(row_of(run.out, "hard1.csv").find("480."), std::string::npos) << run.out;
  // Every figure is filled, the heading RMS before and after compensation included
  // (file, log, outcome, centre x and y, rx, ry, rms before, rms after, warnings).
  std::istringstream words(row_of(run.out, "hard1.csv"));
  std::size_t count = 0;
  for (std::string word; words >> word;) ++count;
  EXPECT_EQ(count, 10U) << run.out;
  // The logs are stored with the device the client was given.
  EXPECT_NE(server.get("/api/v1/logs?device=van-3").body.find("\"total\":2"), std::string::npos);
}

TEST_F(FleetClient, ARefusedFileEndsWithOneAndSaysWhere) {
  ServerProcess server(db());
  const fs::path folder = dir_ / "mixed";
  fs::create_directories(folder);
  write_file(folder / "good.csv", case_csv("original", 5));
  write_file(folder / "bad.csv", "t,mx,my\n0,1,2\n0.1,3,x4\n");
  const hostile::ChildResult run = run_client(server, folder);
  ASSERT_TRUE(WIFEXITED(run.status)) << run.err;
  EXPECT_EQ(WEXITSTATUS(run.status), 1) << run.out << run.err;
  EXPECT_NE(row_of(run.out, "good.csv").find("analysed"), std::string::npos) << run.out;
  const std::string bad = row_of(run.out, "bad.csv");
  EXPECT_NE(bad.find("refused on upload"), std::string::npos) << run.out;
  EXPECT_NE(bad.find("line 3"), std::string::npos) << run.out;
}

TEST_F(FleetClient, AnUnreachableServerEndsWithTwo) {
  const fs::path folder = dir_ / "one";
  fs::create_directories(folder);
  write_file(folder / "original.csv", case_csv("original", 6));
  const hostile::ChildResult run = hostile::run_child(
      {"/usr/bin/env", "python3", std::string(SWINGLAB_SOURCE_DIR) + "/examples/fleet_client.py", "--server",
       "http://127.0.0.1:1", folder.string()},
      dir_, kClientTimeout);
  ASSERT_TRUE(WIFEXITED(run.status));
  EXPECT_EQ(WEXITSTATUS(run.status), 2);
  EXPECT_NE(run.err.find("cannot reach"), std::string::npos) << run.err;
}

}  // namespace
}  // namespace swinglab::server
