// Change detection over a device's swings, on simulated histories with known
// steps: a hard-iron shift of 2 % of the field after the fourth swing, a
// soft-iron change, a uniform scale, and 100 swings of noise alone.
#include "analysis/calibration_history.hpp"

#include <cmath>
#include <cstdint>
#include <functional>
#include <numbers>
#include <vector>

#include <gtest/gtest.h>

#include "analysis/swing_analysis.hpp"
#include "simulation/presets.hpp"
#include "simulation/simulator.hpp"

namespace swinglab::analysis {
namespace {

// A short swing keeps 100 of them quick; 720 samples still fill every sector.
constexpr std::size_t kSamples = 720;

// The Table 1 "original" vehicle; `change` alters it for one swing.
simulation::SwingSpec vehicle() {
  simulation::SwingSpec spec = simulation::preset("original").value();
  spec.sample_count = kSamples;
  return spec;
}

SwingFigures figures_of(const simulation::SwingSpec& spec, std::uint64_t seed) {
  const simulation::SimulatedLog log = simulation::simulate(spec, seed).value();
  Eigen::Matrix2Xd points(2, static_cast<Eigen::Index>(log.table.size()));
  for (std::size_t i = 0; i < log.table.size(); ++i) {
    points(0, static_cast<Eigen::Index>(i)) = log.table[Channel::mx][i];
    points(1, static_cast<Eigen::Index>(i)) = log.table[Channel::my][i];
  }
  SwingOptions options;
  options.time_s = log.table[Channel::t];
  options.reference_deg = log.table[Channel::heading_ref];
  const SwingAnalysis a = analyze_swing(points, options).value();
  return {a.fit.ellipse, a.fit.sigma, a.fit.phi_determined, a.before.smith};
}

// `count` swings of the vehicle, swing i altered by step(i, spec).
std::vector<SwingFigures> history(std::size_t count, const std::function<void(std::size_t, simulation::SwingSpec&)>& step) {
  std::vector<SwingFigures> out;
  for (std::size_t i = 0; i < count; ++i) {
    simulation::SwingSpec spec = vehicle();
    // Each swing starts from another turntable position, as a real re-swing does.
    spec.rotation.start_heading_deg = 37.0 * static_cast<double>(i);
    step(i, spec);
    out.push_back(figures_of(spec, 1000 + i));
  }
  return out;
}

// The measured field magnitude of the vehicle: the mean radius of its Table 1 row.
double field_radius() {
  const simulation::Table1Row& row = simulation::kTable1[0];
  return 0.5 * (row.rx + row.ry);
}

constexpr double kRadToDeg = 180.0 / std::numbers::pi;

std::vector<std::size_t> flagged(const std::vector<std::optional<CalibrationChange>>& changes) {
  std::vector<std::size_t> out;
  for (std::size_t i = 0; i < changes.size(); ++i)
    if (changes[i] && changes[i]->changed()) out.push_back(i);
  return out;
}

TEST(CalibrationHistory, HardIronShiftAfterTheFourthSwingIsFlaggedOnTheFifth) {
  const double shift = 0.02 * field_radius();
  const std::vector<SwingFigures> swings = history(10, [&](std::size_t i, simulation::SwingSpec& spec) {
    if (i >= 4) spec.hard_iron += Eigen::Vector3d(0.6 * shift, 0.8 * shift, 0.0);
  });
  const std::vector<std::optional<CalibrationChange>> changes = detect_changes(swings);
  ASSERT_FALSE(changes[0].has_value());
  EXPECT_EQ(flagged(changes), std::vector<std::size_t>{4});
  const CalibrationChange& step = *changes[4];
  EXPECT_EQ(step.reference_index, 3U);
  EXPECT_EQ(step.disturbance, Disturbance::HardIron);
  EXPECT_TRUE(step.center_changed);
  EXPECT_FALSE(step.anisotropy_changed);
  // The hard iron adds to the measured field: the centre moves by the shift itself.
  EXPECT_NEAR(step.center_shift, shift, 0.05 * shift);
  EXPECT_NEAR(step.center_heading_deg, std::atan(0.02) * kRadToDeg, 0.1);
  EXPECT_NE(step.reason.find("centre moved 2.0"), std::string::npos) << step.reason;
}

TEST(CalibrationHistory, SoftIronChangeIsFlaggedAsSoftIron) {
  const std::vector<SwingFigures> swings = history(8, [](std::size_t i, simulation::SwingSpec& spec) {
    if (i >= 6) spec.soft_iron = spec.soft_iron * Eigen::Vector3d(1.03, 0.99, 1.0).asDiagonal();
  });
  const std::vector<std::optional<CalibrationChange>> changes = detect_changes(swings);
  EXPECT_EQ(flagged(changes), std::vector<std::size_t>{6});
  const CalibrationChange& step = *changes[6];
  EXPECT_EQ(step.disturbance, Disturbance::SoftIron);
  EXPECT_FALSE(step.center_changed);
  // e = (1.03 - 0.99) / 2.02 on a nearly circular vehicle: ~1.1 deg of quadrantal error.
  EXPECT_NEAR(step.anisotropy_heading_deg, std::asin(0.04 / 2.02) * kRadToDeg, 0.25);
}

TEST(CalibrationHistory, NoiseAloneOverOneHundredSwingsRaisesNothing) {
  const std::vector<SwingFigures> swings = history(100, [](std::size_t, simulation::SwingSpec&) {});
  const std::vector<std::optional<CalibrationChange>> changes = detect_changes(swings);
  EXPECT_TRUE(flagged(changes).empty());
  double worst = 0.0;
  for (const std::optional<CalibrationChange>& c : changes)
    if (c) worst = std::max({worst, c->center_heading_deg, c->anisotropy_heading_deg});
  // The fits' scatter alone is far below the floor.
  EXPECT_LT(worst, 0.5 * kHistoryHeadingFloorDeg);
}

TEST(CalibrationHistory, UniformScaleIsReportedButIsNoHeadingChange) {
  const std::vector<SwingFigures> swings = history(3, [](std::size_t i, simulation::SwingSpec& spec) {
    if (i == 2) spec.soft_iron *= 1.05;
  });
  const std::vector<std::optional<CalibrationChange>> changes = detect_changes(swings);
  ASSERT_TRUE(changes[2].has_value());
  EXPECT_FALSE(changes[2]->changed()) << changes[2]->reason;
  EXPECT_TRUE(changes[2]->field_magnitude_changed);
  EXPECT_NEAR(changes[2]->field_change_fraction, 0.05, 0.005);
}

TEST(CalibrationHistory, LaterSwingsAreComparedWithTheMarkedBaseline) {
  const double shift = 0.02 * field_radius();
  const std::vector<SwingFigures> swings = history(8, [&](std::size_t i, simulation::SwingSpec& spec) {
    if (i >= 4) spec.hard_iron += Eigen::Vector3d(shift, 0.0, 0.0);
  });
  // The swing after the repair (index 5) is accepted as the new baseline.
  const std::vector<std::optional<CalibrationChange>> changes = detect_changes(swings, 5);
  EXPECT_EQ(flagged(changes), std::vector<std::size_t>{4});
  EXPECT_FALSE(changes[5].has_value());
  for (std::size_t i = 6; i < 8; ++i) EXPECT_EQ(changes[i]->reference_index, 5U);
  // Compared with the old baseline instead, every swing after the step is flagged.
  const std::vector<std::optional<CalibrationChange>> against_first = detect_changes(swings, 0);
  EXPECT_EQ(flagged(against_first), (std::vector<std::size_t>{4, 5, 6, 7}));
}

TEST(CalibrationHistory, AloneAShiftOfAIsAMountingChange) {
  SwingFigures before;
  before.ellipse = Ellipse{Eigen::Vector2d(10.0, -5.0), 100.0, 99.0, 0.3};
  before.sigma = EllipseUncertainty{0.1, 0.1, 0.1, 0.1, 0.01};
  before.smith = SmithCoefficients{0.2, 1.0, -0.5, 0.1, 0.0, 0.05, 720};
  SwingFigures after = before;
  after.smith->a += 2.0;
  const CalibrationChange change = compare_swings(before, after);
  EXPECT_TRUE(change.smith_changed);
  EXPECT_TRUE(change.changed());
  EXPECT_EQ(change.disturbance, Disturbance::Unchanged);
  EXPECT_NEAR(*change.smith_heading_deg, 2.0, 1e-12);
  EXPECT_NE(change.reason.find("mounting"), std::string::npos) << change.reason;
  // Below the heading floor the same shift is no change, however many sigmas.
  after.smith->a = before.smith->a + 0.4;
  EXPECT_FALSE(compare_swings(before, after).changed());
}

TEST(CalibrationHistory, WithoutAReferenceHeadingOnlyTheEllipseDecides) {
  SwingFigures before;
  before.ellipse = Ellipse{Eigen::Vector2d(0.0, 0.0), 100.0, 99.0, 0.3};
  before.sigma = EllipseUncertainty{0.1, 0.1, 0.1, 0.1, 0.01};
  SwingFigures after = before;
  after.ellipse.center.x() += 3.0;  // 3 % of the field: 1.7 deg
  const CalibrationChange change = compare_swings(before, after);
  EXPECT_FALSE(change.smith_heading_deg.has_value());
  EXPECT_TRUE(change.center_changed);
  EXPECT_EQ(change.disturbance, Disturbance::HardIron);
  EXPECT_NEAR(change.center_shift_sigma, std::sqrt(0.02), 1e-12);
}

}  // namespace
}  // namespace swinglab::analysis
