// Model comparison on simulated swings whose best model is known by construction.
#include "analysis/model_comparison.hpp"

#include <gtest/gtest.h>

#include "simulation/presets.hpp"
#include "simulation/simulator.hpp"

namespace swinglab::analysis {
namespace {

const ModelScore& of(const ModelComparison& c, HeadingModel m) { return c.scores[static_cast<std::size_t>(m)]; }

SampleTable simulate_preset(std::string_view name, std::uint64_t seed) {
  auto spec = simulation::preset(name);
  EXPECT_TRUE(spec.has_value());
  auto log = simulation::simulate(*spec, seed);
  EXPECT_TRUE(log.has_value());
  return log->table;
}

// The simulator's pitch/roll columns, as the pipeline's attitude policy reads them.
std::optional<TiltAngles> columns_attitude(const SampleTable& table) {
  if (!table.has(Channel::pitch) || !table.has(Channel::roll)) return std::nullopt;
  return TiltAngles{table[Channel::pitch], table[Channel::roll]};
}

std::expected<ModelComparison, ComparisonError> compare_models(const SampleTable& table) {
  return analysis::compare_models(table, columns_attitude(table));
}

TEST(ModelComparison, HardIronLevelSwingRecommendsEllipseMap) {
  const auto comparison = compare_models(simulate_preset("hard1", 31));
  ASSERT_TRUE(comparison.has_value()) << comparison.error().message;
  EXPECT_EQ(comparison->recommended, HeadingModel::EllipseMap) << comparison->recommendation;
  // A hard-iron offset near the field's radius ruins the raw heading.
  EXPECT_GT(of(*comparison, HeadingModel::None).rms_deg, 10.0);
  EXPECT_LT(of(*comparison, HeadingModel::EllipseMap).rms_deg, 1.0);
  EXPECT_DOUBLE_EQ(comparison->expected_rms_deg, of(*comparison, HeadingModel::EllipseMap).rms_deg);
  // A level swing cannot determine a 3-D fit.
  EXPECT_FALSE(of(*comparison, HeadingModel::EllipsoidTilt).available);
  EXPECT_NE(of(*comparison, HeadingModel::EllipsoidTilt).reason.find("one axis"), std::string::npos)
      << of(*comparison, HeadingModel::EllipsoidTilt).reason;
}

TEST(ModelComparison, LabFixedDipoleRecommendsSmithCorrection) {
  const auto comparison = compare_models(simulate_preset("dipole", 32));
  ASSERT_TRUE(comparison.has_value()) << comparison.error().message;
  EXPECT_EQ(comparison->recommended, HeadingModel::EllipseMapSmith) << comparison->recommendation;
  EXPECT_LT(of(*comparison, HeadingModel::EllipseMapSmith).rms_deg,
            kRequiredRmsRatio * of(*comparison, HeadingModel::EllipseMap).rms_deg);
}

TEST(ModelComparison, TiltedSwingRecommendsEllipsoidWithTilt) {
  simulation::SwingSpec spec;
  spec.sample_count = 6000;
  spec.sample_rate_hz = 50.0;
  spec.earth.horizontal = 500.0;
  spec.earth.inclination_deg = 65.0;
  spec.rotation.turns = 3.0;
  spec.attitude.pitch_wobble_deg = 60.0;
  spec.attitude.pitch_wobble_hz = 0.37;
  spec.attitude.roll_wobble_deg = 80.0;
  spec.attitude.roll_wobble_hz = 0.23;
  spec.soft_iron << 1.08, 0.05, -0.03, 0.05, 0.94, 0.04, -0.03, 0.04, 1.02;
  spec.hard_iron = Eigen::Vector3d(250.0, -120.0, 60.0);
  spec.noise.sigma = 0.005;
  spec.noise.relative = true;
  const auto log = simulation::simulate(spec, 33);
  ASSERT_TRUE(log.has_value());
  const auto comparison = compare_models(log->table);
  ASSERT_TRUE(comparison.has_value()) << comparison.error().message;
  EXPECT_EQ(comparison->recommended, HeadingModel::EllipsoidTilt) << comparison->recommendation;
  EXPECT_LT(comparison->expected_rms_deg, 1.0);
  EXPECT_NE(comparison->recommendation.find("ellipsoid+tilt"), std::string::npos);
}

TEST(ModelComparison, RefusesLogWithoutReference) {
  SampleTable table = simulate_preset("original", 34);
  table[Channel::heading_ref].clear();
  const auto comparison = compare_models(table);
  ASSERT_FALSE(comparison.has_value());
  EXPECT_EQ(comparison.error().kind, ComparisonErrorKind::MissingColumns);
}

TEST(ModelComparison, RefusesNonFiniteField) {
  SampleTable table = simulate_preset("original", 35);
  table[Channel::mx][5] = std::nan("");
  const auto comparison = compare_models(table);
  ASSERT_FALSE(comparison.has_value());
  EXPECT_EQ(comparison.error().kind, ComparisonErrorKind::NonFinite);
}

}  // namespace
}  // namespace swinglab::analysis
