// End-to-end tests of the swinglab executable: simulate, analyze (JSON numbers
// against the simulated truth), import/export byte round trip, and refusals.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <sys/wait.h>

#include "simulation/presets.hpp"

namespace {

namespace fs = std::filesystem;

struct CommandResult {
  int exit_code = -1;
  std::string output;  // standard output and standard error together
};

// Runs the real executable through the shell; arguments are test-controlled paths.
CommandResult run_swinglab(const std::string& arguments) {
  std::string command = std::string("'") + SWINGLAB_EXECUTABLE + "' " + arguments + " 2>&1";
  CommandResult result;
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return result;
  std::array<char, 4096> buffer{};
  std::size_t read = 0;
  while ((read = std::fread(buffer.data(), 1, buffer.size(), pipe)) > 0) result.output.append(buffer.data(), read);
  int status = pclose(pipe);
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return result;
}

std::string read_bytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream bytes;
  bytes << in.rdbuf();
  return bytes.str();
}

class CliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    directory_ = fs::temp_directory_path() /
                 ("swinglab-cli-" + std::to_string(::getpid()) + "-" +
                  ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(directory_);
    fs::create_directories(directory_);
  }
  void TearDown() override { fs::remove_all(directory_); }
  std::string path(const std::string& name) const { return (directory_ / name).string(); }

  fs::path directory_;
};

TEST_F(CliTest, AnalyzeJsonRecoversSimulatedSoftIronEllipse) {
  ASSERT_EQ(run_swinglab("simulate --case soft2 --seed 3 --channels t,mx,my,heading_ref -o " + path("soft2.csv")).exit_code, 0);
  CommandResult analyzed = run_swinglab("analyze --json " + path("soft2.csv"));
  ASSERT_EQ(analyzed.exit_code, 0) << analyzed.output;
  nlohmann::json result = nlohmann::json::parse(analyzed.output);

  const swinglab::simulation::Table1Row& row = swinglab::simulation::kTable1[4];
  ASSERT_EQ(row.name, "soft2");
  swinglab::analysis::Ellipse truth = swinglab::simulation::canonical(row);
  const double radius = (truth.rx + truth.ry) / 2.0;
  const double tolerance = 0.002 * radius;  // issue 2: within 0.2% of the radius
  EXPECT_EQ(result.at("status"), "ok");
  EXPECT_NEAR(result.at("ellipse").at("cx").get<double>(), truth.center.x(), tolerance);
  EXPECT_NEAR(result.at("ellipse").at("cy").get<double>(), truth.center.y(), tolerance);
  EXPECT_NEAR(result.at("ellipse").at("rx").get<double>(), truth.rx, tolerance);
  EXPECT_NEAR(result.at("ellipse").at("ry").get<double>(), truth.ry, tolerance);
  EXPECT_NEAR(result.at("ellipse").at("phi_deg").get<double>(), truth.phi * 180.0 / M_PI, 1.0);
  EXPECT_TRUE(result.at("fit").at("phi_determined").get<bool>());
  EXPECT_EQ(result.at("reference").at("source"), "column");
  // Body-fixed soft iron is fully undone by the ellipse map (issue 2: < 0.5 deg RMS).
  EXPECT_LT(result.at("deviation").at("after").at("stats").at("absolute_rms_deg").get<double>(), 0.5);
  EXPECT_GT(result.at("deviation").at("before").at("stats").at("relative_max_deg").get<double>(), 1.0);
}

// The printed document has the fields of a served result (ServedAnalysis).
TEST_F(CliTest, AnalyzeJsonCarriesTheFieldsOfAServedResult) {
  ASSERT_EQ(run_swinglab("simulate --case original --seed 7 -o " + path("original.csv")).exit_code, 0);
  CommandResult analyzed = run_swinglab("analyze --json " + path("original.csv"));
  ASSERT_EQ(analyzed.exit_code, 0) << analyzed.output;
  const nlohmann::json result = nlohmann::json::parse(analyzed.output);
  const std::string at = result.at("analysed_at").get<std::string>();
  // UTC with milliseconds, as the server's rows: 2026-12-13T17:57:30.123Z.
  ASSERT_EQ(at.size(), 24u) << at;
  EXPECT_EQ(at[10], 'T');
  EXPECT_EQ(at.back(), 'Z');
  EXPECT_FALSE(result.at("software_version").get<std::string>().empty());
  EXPECT_EQ(result.at("analysis_version"), result.at("current_analysis_version"));
  EXPECT_EQ(result.at("stale"), false);
  EXPECT_TRUE(result.contains("series"));
}

TEST_F(CliTest, AnalyzeSummaryNamesTheFitAndTheReference) {
  ASSERT_EQ(run_swinglab("simulate --case hard1 --seed 5 -o " + path("hard1.csv")).exit_code, 0);
  CommandResult analyzed = run_swinglab("analyze " + path("hard1.csv"));
  ASSERT_EQ(analyzed.exit_code, 0) << analyzed.output;
  // Table 1, hard iron (1): Cx 480.8; within the Table-1 tolerance of 0.2 % of the radius.
  constexpr double kTruthCx = 480.8;
  constexpr double kToleranceCx = 0.002 * 6491.1;
  const std::string marker = "ellipse: centre (";
  const std::size_t at = analyzed.output.find(marker);
  ASSERT_NE(at, std::string::npos) << analyzed.output;
  EXPECT_NEAR(std::stod(analyzed.output.substr(at + marker.size())), kTruthCx, kToleranceCx) << analyzed.output;
  EXPECT_NE(analyzed.output.find("undetermined"), std::string::npos) << analyzed.output;
  EXPECT_NE(analyzed.output.find("reference: column"), std::string::npos) << analyzed.output;
}

TEST_F(CliTest, AnalyzeReadsAPipeAsAFile) {
  // The file is read as the parser moves on: a file, standard input ("-") and
  // a pipe give the same result.
  ASSERT_EQ(run_swinglab("simulate --case hard1 --seed 5 -o " + path("piped.csv")).exit_code, 0);
  CommandResult file = run_swinglab("analyze --json " + path("piped.csv"));
  CommandResult redirected = run_swinglab("analyze --json - < '" + path("piped.csv") + "'");
  CommandResult piped = run_swinglab("analyze --json /dev/stdin < '" + path("piped.csv") + "'");
  ASSERT_EQ(file.exit_code, 0) << file.output;
  ASSERT_EQ(redirected.exit_code, 0) << redirected.output;
  ASSERT_EQ(piped.exit_code, 0) << piped.output;
  const nlohmann::json a = nlohmann::json::parse(file.output);
  EXPECT_EQ(a.at("ellipse"), nlohmann::json::parse(redirected.output).at("ellipse"));
  EXPECT_EQ(a.at("ellipse"), nlohmann::json::parse(piped.output).at("ellipse"));
  EXPECT_EQ(a.at("sample_count"), 3600);
  // Through a real pipe (cat |): not a regular file, read chunk by chunk.
  const std::string command = "cat '" + path("piped.csv") + "' | '" + SWINGLAB_EXECUTABLE + "' analyze --json -";
  FILE* pipe = popen(command.c_str(), "r");
  ASSERT_NE(pipe, nullptr);
  std::string output;
  std::array<char, 4096> buffer{};
  std::size_t got = 0;
  while ((got = std::fread(buffer.data(), 1, buffer.size(), pipe)) > 0) output.append(buffer.data(), got);
  ASSERT_EQ(pclose(pipe), 0) << output;
  EXPECT_EQ(a.at("ellipse"), nlohmann::json::parse(output).at("ellipse"));
  // A bad line far into a piped file is refused with its line number.
  std::string bad = read_bytes(path("piped.csv"));
  const std::size_t at = bad.find('\n', bad.size() - 200) + 1;
  bad.insert(at, "359.75,x,2,0,0,0,0,0,0,0\n");
  const auto line = static_cast<std::size_t>(std::count(bad.begin(), bad.begin() + static_cast<std::ptrdiff_t>(at), '\n')) + 1;
  std::ofstream(path("bad.csv"), std::ios::binary) << bad;
  CommandResult refused = run_swinglab("analyze - < '" + path("bad.csv") + "'");
  EXPECT_EQ(refused.exit_code, 1);
  EXPECT_GT(line, 3000U);
  EXPECT_NE(refused.output.find("-: line " + std::to_string(line) + ", column \"mx\""), std::string::npos)
      << refused.output;
  EXPECT_NE(refused.output.find("\"x\" is not a number"), std::string::npos) << refused.output;
  CommandResult missing = run_swinglab("analyze " + path("no-such-file.csv"));
  EXPECT_NE(missing.exit_code, 0);
  EXPECT_NE(missing.output.find("no-such-file.csv"), std::string::npos) << missing.output;
}

TEST_F(CliTest, AnalyzeWithBaselineUsesTheBaselineZero) {
  ASSERT_EQ(run_swinglab("simulate --case original --seed 1 --channels t,mx,my -o " + path("original.csv")).exit_code, 0);
  ASSERT_EQ(run_swinglab("simulate --case soft1 --seed 2 --channels t,mx,my -o " + path("soft1.csv")).exit_code, 0);
  CommandResult analyzed = run_swinglab("analyze --json --baseline " + path("original.csv") + " " + path("soft1.csv"));
  ASSERT_EQ(analyzed.exit_code, 0) << analyzed.output;
  nlohmann::json result = nlohmann::json::parse(analyzed.output);
  EXPECT_EQ(result.at("reference").at("source"), "uniform_rotation");
  EXPECT_TRUE(result.at("reference").at("baseline_zero_applied").get<bool>());
}

TEST_F(CliTest, AnalyzeReadsASideMountedSensorWithThreeAxes) {
  // The turn of this recording shows in mx-mz: refused with the axes to give,
  // analysed in the vehicle's axes with them.
  const std::string file =
      std::string(SWINGLAB_REAL_LOGS_DIR) + "/sunsided-hmc5883l/set-1_rotate-360ccw-around-z-pointing-up/mag.csv";
  CommandResult refused = run_swinglab("analyze --attitude none " + file);
  EXPECT_NE(refused.exit_code, 0);
  EXPECT_NE(refused.output.find("turn_axis_not_z"), std::string::npos) << refused.output;
  EXPECT_NE(refused.output.find("axes=x,-z,y"), std::string::npos) << refused.output;
  CommandResult analyzed = run_swinglab("analyze --json --attitude none --axes x,-z,y " + file);
  ASSERT_EQ(analyzed.exit_code, 0) << analyzed.output;
  const nlohmann::json result = nlohmann::json::parse(analyzed.output.substr(analyzed.output.find('{')));
  EXPECT_EQ(result.at("axes"), "x,-z,y");
  EXPECT_EQ(result.at("horizontal").at("source"), "vehicle_axes");
  EXPECT_EQ(result.at("parameters").at("axes"), "x,-z,y");
  EXPECT_EQ(run_swinglab("analyze --axes x,-z,-z " + file).exit_code, 2);
}

TEST_F(CliTest, AnalyzeRefusesABadFileWithLineAndColumn) {
  std::ofstream(path("bad.csv")) << "t,mx,my\n0,1,2\n0.1,1.5,2.5\n0.2,1.2.3,2\n";
  CommandResult analyzed = run_swinglab("analyze " + path("bad.csv"));
  EXPECT_EQ(analyzed.exit_code, 1);
  EXPECT_NE(analyzed.output.find("line 4"), std::string::npos) << analyzed.output;
  EXPECT_NE(analyzed.output.find("\"1.2.3\" is not a number"), std::string::npos) << analyzed.output;
}

TEST_F(CliTest, ImportThenExportReturnsTheOriginalBytes) {
  ASSERT_EQ(run_swinglab("simulate --case combined --seed 9 -o " + path("combined.csv")).exit_code, 0);
  const std::string db = path("archive.db");
  CommandResult imported = run_swinglab("import --db " + db + " --case combined --session s1 --tag lab " + path("combined.csv"));
  ASSERT_EQ(imported.exit_code, 0) << imported.output;
  EXPECT_NE(imported.output.find("stored as log 1 (3600 samples"), std::string::npos) << imported.output;

  CommandResult again = run_swinglab("import --db " + db + " --case other " + path("combined.csv"));
  ASSERT_EQ(again.exit_code, 0) << again.output;
  EXPECT_NE(again.output.find("already stored as log 1"), std::string::npos) << again.output;
  EXPECT_NE(again.output.find("case_label"), std::string::npos) << again.output;

  ASSERT_EQ(run_swinglab("export 1 --db " + db + " -o " + path("copy.csv")).exit_code, 0);
  EXPECT_EQ(read_bytes(path("copy.csv")), read_bytes(path("combined.csv")));

  CommandResult listed = run_swinglab("logs --db " + db + " --session s1");
  ASSERT_EQ(listed.exit_code, 0) << listed.output;
  EXPECT_NE(listed.output.find("1 of 1 logs"), std::string::npos) << listed.output;
}

TEST_F(CliTest, ImportOfABadFileStoresNothing) {
  ASSERT_EQ(run_swinglab("simulate --case original --seed 1 -o " + path("good.csv")).exit_code, 0);
  std::ofstream(path("bad.csv")) << "t,mx\n0,1\n";
  const std::string db = path("archive.db");
  CommandResult imported = run_swinglab("import --db " + db + " " + path("good.csv") + " " + path("bad.csv"));
  EXPECT_EQ(imported.exit_code, 1);
  EXPECT_NE(imported.output.find("bad.csv: refused"), std::string::npos) << imported.output;
  CommandResult listed = run_swinglab("logs --db " + db);
  EXPECT_NE(listed.output.find("1 of 1 logs"), std::string::npos) << listed.output;
  EXPECT_NE(run_swinglab("export 2 --db " + db).exit_code, 0);
}

TEST_F(CliTest, ImportTakesItsSizeLimitFromMaxBytes) {
  ASSERT_EQ(run_swinglab("simulate --case original --seed 2 -o " + path("swing.csv")).exit_code, 0);
  const std::size_t size = read_bytes(path("swing.csv")).size();
  const std::string db = path("archive.db");
  CommandResult refused = run_swinglab("import --db " + db + " --max-bytes " + std::to_string(size - 1) + " " +
                                       path("swing.csv"));
  EXPECT_EQ(refused.exit_code, 1);
  EXPECT_NE(refused.output.find("more than the limit of " + std::to_string(size - 1)), std::string::npos)
      << refused.output;
  CommandResult imported =
      run_swinglab("import --db " + db + " --max-bytes " + std::to_string(size) + " " + path("swing.csv"));
  ASSERT_EQ(imported.exit_code, 0) << imported.output;
  ASSERT_EQ(run_swinglab("export 1 --db " + db + " -o " + path("copy.csv")).exit_code, 0);
  EXPECT_EQ(read_bytes(path("copy.csv")), read_bytes(path("swing.csv")));
  // Above what the archive can keep in one file is a usage error.
  CommandResult too_high = run_swinglab("import --db " + db + " --max-bytes 1000000001 " + path("swing.csv"));
  EXPECT_NE(too_high.exit_code, 0);
  EXPECT_NE(too_high.output.find("not in range"), std::string::npos) << too_high.output;
}

}  // namespace

namespace {

TEST_F(CliTest, TiltedThreeAxisLogIsProjectedOntoTheHorizontal) {
  ASSERT_EQ(run_swinglab("simulate --case hard2 --seed 4 --pitch 25 --roll -15 -o " + path("tilted.csv")).exit_code, 0);
  CommandResult analyzed = run_swinglab("analyze --json " + path("tilted.csv"));
  ASSERT_EQ(analyzed.exit_code, 0) << analyzed.output;
  nlohmann::json result = nlohmann::json::parse(analyzed.output);
  EXPECT_EQ(result.at("horizontal").at("source"), "tilt_compensated");
  EXPECT_EQ(result.at("horizontal").at("attitude"), "pitch_roll_columns");
  // Eq. 2-3 undo the tilt, the ellipse map the iron: the 0.5% noise alone remains.
  EXPECT_LT(result.at("deviation").at("after").at("stats").at("absolute_rms_deg").get<double>(), 0.5);

  // The same log without its attitude columns is analysed in the tilted sensor
  // plane: the ellipse map absorbs part of a constant tilt, but the vertical
  // field still leaks into the heading (about 3.4 deg RMS at this attitude).
  ASSERT_EQ(run_swinglab("simulate --case hard2 --seed 4 --pitch 25 --roll -15 --channels t,mx,my,heading_ref -o " +
                         path("flat.csv")).exit_code, 0);
  CommandResult flat = run_swinglab("analyze --json " + path("flat.csv"));
  ASSERT_EQ(flat.exit_code, 0) << flat.output;
  nlohmann::json flat_result = nlohmann::json::parse(flat.output);
  EXPECT_EQ(flat_result.at("horizontal").at("source"), "sensor_xy");
  EXPECT_GT(flat_result.at("deviation").at("after").at("stats").at("absolute_rms_deg").get<double>(), 2.0);
}

}  // namespace

namespace {

TEST_F(CliTest, LabFixedDipoleRecommendsTheDeviationCorrection) {
  ASSERT_EQ(run_swinglab("simulate --case dipole --seed 2 -o " + path("dipole.csv")).exit_code, 0);
  CommandResult analyzed = run_swinglab("analyze --json " + path("dipole.csv"));
  ASSERT_EQ(analyzed.exit_code, 0) << analyzed.output;
  nlohmann::json models = nlohmann::json::parse(analyzed.output).at("model_comparison");
  ASSERT_TRUE(models.at("available").get<bool>()) << models.dump();
  // No ellipse map undoes a lab-fixed dipole; the A-E card fitted on the reference does.
  const std::string recommended = models.at("recommended").get<std::string>();
  EXPECT_TRUE(recommended == "ellipse+A-E" || recommended == "A-E") << recommended;
  const nlohmann::json& scores = models.at("scores");
  ASSERT_EQ(scores.size(), 5U);
  EXPECT_EQ(scores.at(1).at("model"), "ellipse");
  EXPECT_GT(scores.at(1).at("rms_deg").get<double>(), 3.0);
  EXPECT_LT(scores.at(3).at("rms_deg").get<double>(), 0.5 * scores.at(1).at("rms_deg").get<double>());
}

TEST_F(CliTest, LogWithoutReferenceSaysWhyModelsAreNotCompared) {
  ASSERT_EQ(run_swinglab("simulate --case original --seed 2 --channels t,mx,my -o " + path("plain.csv")).exit_code, 0);
  CommandResult analyzed = run_swinglab("analyze --json " + path("plain.csv"));
  ASSERT_EQ(analyzed.exit_code, 0) << analyzed.output;
  nlohmann::json models = nlohmann::json::parse(analyzed.output).at("model_comparison");
  EXPECT_FALSE(models.at("available").get<bool>());
  EXPECT_NE(models.at("reason").get<std::string>().find("heading_ref"), std::string::npos);
}

TEST_F(CliTest, MapTimeUnitAndUnitFlagsReadAHeaderlessLog) {
  const std::string fixtures = std::string(SWINGLAB_SOURCE_DIR) + "/test/ingest/fixtures/";
  const std::string db = path("archive.db");
  CommandResult refused = run_swinglab("import --db " + db + " " + fixtures + "headerless.csv");
  EXPECT_EQ(refused.exit_code, 1) << refused.output;
  EXPECT_NE(refused.output.find("columns=mx:1,my:2"), std::string::npos) << refused.output;
  CommandResult imported = run_swinglab("import --db " + db + " --map t:1,mx:2,my:3,ref:4 --time-unit s --unit mGauss " +
                                        fixtures + "headerless.csv");
  ASSERT_EQ(imported.exit_code, 0) << imported.output;
  EXPECT_NE(imported.output.find("stored as log 1 (8 samples"), std::string::npos) << imported.output;
  CommandResult bad_map = run_swinglab("analyze --map mx:a,speed:b " + fixtures + "basic.csv");
  EXPECT_EQ(bad_map.exit_code, 2) << bad_map.output;
  EXPECT_NE(bad_map.output.find("--map: column mapping, character 6: unknown channel \"speed\""), std::string::npos)
      << bad_map.output;
  CommandResult bad_unit = run_swinglab("analyze --unit furlongs " + fixtures + "basic.csv");
  EXPECT_EQ(bad_unit.exit_code, 2) << bad_unit.output;
  EXPECT_NE(bad_unit.output.find("not one of T, mT, uT"), std::string::npos) << bad_unit.output;
}

TEST_F(CliTest, AnalyzeGivesTheDeviationOfACompassSwingTable) {
  // Reference and compass headings only, written with A=1, B=3, C=-2, D=0.5, E=0.
  CommandResult analyzed =
      run_swinglab("analyze " + std::string(SWINGLAB_SOURCE_DIR) + "/test/ingest/fixtures/swing_table.csv");
  ASSERT_EQ(analyzed.exit_code, 0) << analyzed.output;
  EXPECT_NE(analyzed.output.find("compass swing table"), std::string::npos) << analyzed.output;
  EXPECT_NE(analyzed.output.find("A-E: A +1.00  B +3.00  C -2.00  D +0.50  E -0.00 deg"), std::string::npos)
      << analyzed.output;
  EXPECT_NE(analyzed.output.find("zero offset +1.00 deg"), std::string::npos) << analyzed.output;
  EXPECT_NE(analyzed.output.find("deviation card"), std::string::npos) << analyzed.output;
}

TEST_F(CliTest, AnalyzeReadsThePx4ULog) {
  // The sample's yaw spans only 28 degrees: read, then refused by the analysis.
  CommandResult analyzed =
      run_swinglab("analyze " + std::string(SWINGLAB_REAL_LOGS_DIR) + "/px4-pyulog-sample/sample.ulg");
  EXPECT_EQ(analyzed.output.find("unknown_format"), std::string::npos) << analyzed.output;
  EXPECT_EQ(analyzed.output.find("binary content"), std::string::npos) << analyzed.output;
  EXPECT_NE(analyzed.output.find("sensor_combined"), std::string::npos) << analyzed.output;
}

}  // namespace

TEST_F(CliTest, MigrateArchiveCopiesEveryLogAndRefusesANonEmptyTarget) {
  ASSERT_EQ(run_swinglab("simulate --case hard1 --seed 2 -o " + path("hard1.csv")).exit_code, 0);
  ASSERT_EQ(run_swinglab("simulate --case soft1 --seed 3 -o " + path("soft1.csv")).exit_code, 0);
  const std::string source = path("source.db");
  const std::string target = path("target.db");
  ASSERT_EQ(run_swinglab("import --db " + source + " " + path("hard1.csv") + " " + path("soft1.csv") + " --tag lab").exit_code, 0);
  CommandResult reprocessed = run_swinglab("reprocess --db " + source);
  ASSERT_EQ(reprocessed.exit_code, 0) << reprocessed.output;

  CommandResult migrated = run_swinglab("migrate-archive --progress-every 1 --from " + source + " --to " + target);
  ASSERT_EQ(migrated.exit_code, 0) << migrated.output;
  EXPECT_NE(migrated.output.find("migrate-archive: 1 of 2 logs"), std::string::npos) << migrated.output;
  EXPECT_NE(migrated.output.find("migrated 2 logs, 2 analyses from " + source + " to " + target),
            std::string::npos)
      << migrated.output;
  ASSERT_EQ(run_swinglab("export 2 --db " + target + " -o " + path("copy.csv")).exit_code, 0);
  EXPECT_EQ(read_bytes(path("copy.csv")), read_bytes(path("soft1.csv")));
  EXPECT_NE(run_swinglab("logs --db " + target + " --tag lab").output.find("2 of 2 logs"), std::string::npos);

  CommandResult again = run_swinglab("migrate-archive --from " + source + " --to " + target);
  EXPECT_EQ(again.exit_code, 1);
  EXPECT_NE(again.output.find("already holds 2 logs"), std::string::npos) << again.output;
  CommandResult resumed = run_swinglab("migrate-archive --resume --from " + source + " --to " + target);
  EXPECT_EQ(resumed.exit_code, 0) << resumed.output;
  EXPECT_NE(resumed.output.find("migrated 0 logs, 0 analyses"), std::string::npos) << resumed.output;

  CommandResult missing = run_swinglab("migrate-archive --from " + path("missing.db") + " --to " + path("other.db"));
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.output.find("no database file"), std::string::npos) << missing.output;
  EXPECT_FALSE(fs::exists(path("missing.db")));
  EXPECT_EQ(run_swinglab("migrate-archive --from " + source + " --to " + source).exit_code, 2);
}
