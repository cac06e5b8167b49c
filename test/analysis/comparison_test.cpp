// Case comparison of the six simulated Table 1 runs against the original field.
#include "analysis/comparison.hpp"

#include <cmath>
#include <map>
#include <string>

#include <gtest/gtest.h>

#include "simulation/presets.hpp"
#include "simulation/simulator.hpp"

namespace swinglab::analysis {
namespace {

SwingAnalysis analyse(std::string_view name, std::uint64_t seed) {
  const simulation::SimulatedLog log = simulation::simulate(simulation::preset(name).value(), seed).value();
  Eigen::Matrix2Xd points(2, static_cast<Eigen::Index>(log.table.size()));
  for (std::size_t i = 0; i < log.table.size(); ++i) {
    points(0, static_cast<Eigen::Index>(i)) = log.table[Channel::mx][i];
    points(1, static_cast<Eigen::Index>(i)) = log.table[Channel::my][i];
  }
  SwingOptions options;
  options.time_s = log.table[Channel::t];
  options.reference_deg = log.table[Channel::heading_ref];
  return analyze_swing(points, options).value();
}

class Table1Comparison : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    std::uint64_t seed = 100;
    for (const simulation::Table1Row& row : simulation::kTable1) analyses_[std::string(row.name)] = analyse(row.name, seed++);
  }
  static ComparisonTable compare() {
    std::vector<NamedAnalysis> cases;
    for (const simulation::Table1Row& row : simulation::kTable1)
      if (row.name != "original") cases.push_back({row.name, &analyses_.at(std::string(row.name))});
    return compare_cases({"original", &analyses_.at("original")}, cases);
  }
  static inline std::map<std::string, SwingAnalysis> analyses_;
};

TEST_F(Table1Comparison, ClassifiesHardSoftAndCombined) {
  const ComparisonTable table = compare();
  ASSERT_EQ(table.cases.size(), 5u);
  const std::map<std::string, Disturbance> expected = {{"hard1", Disturbance::HardIron},
                                                       {"hard2", Disturbance::HardIron},
                                                       {"soft1", Disturbance::SoftIron},
                                                       {"soft2", Disturbance::SoftIron},
                                                       {"combined", Disturbance::Combined}};
  for (const CaseComparison& c : table.cases)
    EXPECT_EQ(c.disturbance, expected.at(c.row.name)) << c.row.name << ": " << c.reason;
}

TEST_F(Table1Comparison, ReportsTable1ShiftsAsFigures) {
  const ComparisonTable table = compare();
  // hard1: centre (480.8, 5734.0) vs (-287.8, -310.8): 6093 units = 94.3% of the 6462.5 radius.
  const CaseComparison& hard1 = table.cases[0];
  ASSERT_EQ(hard1.row.name, "hard1");
  EXPECT_NEAR(hard1.change.center_shift, std::hypot(480.8 + 287.8, 5734.0 + 310.8), 0.002 * 6462.45 * 2.0);
  EXPECT_NEAR(hard1.change.center_shift_pct, 94.3, 0.5);
  EXPECT_FALSE(hard1.change.radii_changed) << hard1.reason;
  // soft1: both semi-axes grow by ~650 units, the centre moves only 3.7%.
  const CaseComparison& soft1 = table.cases[2];
  ASSERT_EQ(soft1.row.name, "soft1");
  EXPECT_NEAR(soft1.change.drx, 7140.4 - 6497.2, 0.004 * 6462.45);
  EXPECT_NEAR(soft1.change.center_shift_pct, 3.7, 0.5);
}

TEST_F(Table1Comparison, ZeroOffsetAgainstBaselineIsSmallForBodyFixedIron) {
  // With a turntable column of the same zero, every body-fixed case has the
  // baseline's zero within the noise (the baseline itself defines it).
  const ComparisonTable table = compare();
  EXPECT_NEAR(table.baseline_deviation.zero_offset_deg, 0.0, 1e-9);
  for (const CaseComparison& c : table.cases) {
    EXPECT_NEAR(c.against_baseline.zero_offset_deg, 0.0, 0.1) << c.row.name;
    EXPECT_LT(c.against_baseline.relative_rms_deg, 0.5) << c.row.name;
  }
}

TEST(Comparison, UnchangedRunOfTheSameCase) {
  const SwingAnalysis a = analyse("original", 1);
  const SwingAnalysis b = analyse("original", 2);
  const ComparisonTable table = compare_cases({"a", &a}, {{"b", &b}});
  EXPECT_EQ(table.cases[0].disturbance, Disturbance::Unchanged) << table.cases[0].reason;
}

TEST(Comparison, DipoleShowsZeroOffsetAgainstBaseline) {
  // The lab-fixed dipole bends the field: a large zero offset relative to the
  // baseline, as the paper reports for soft iron.
  const SwingAnalysis base = analyse("original", 1);
  const SwingAnalysis dip = analyse("dipole", 2);
  const ComparisonTable table = compare_cases({"original", &base}, {{"dipole", &dip}});
  EXPECT_GT(std::abs(table.cases[0].against_baseline.zero_offset_deg), 5.0);
  EXPECT_GT(table.cases[0].against_baseline.relative_max_deg, 10.0);
}

}  // namespace
}  // namespace swinglab::analysis
