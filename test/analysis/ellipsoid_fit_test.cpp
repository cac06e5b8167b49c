// Ellipsoid calibration: recovery of known hard and soft iron from simulated
// tumbling swings, the model ladder's choice, coverage, and every refusal.
#include "analysis/ellipsoid_fit.hpp"

#include <cmath>
#include <numbers>
#include <random>

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <gtest/gtest.h>

#include "core/sample_table.hpp"
#include "simulation/simulator.hpp"

namespace swinglab::analysis {
namespace {

// A hand tumbling the sensor: three turns of heading while pitch swings ±70°
// and roll ±150°, at unrelated rates, so the field visits the whole sphere.
simulation::SwingSpec tumbling_spec() {
  simulation::SwingSpec spec;
  spec.sample_count = 6000;
  spec.sample_rate_hz = 50.0;
  spec.earth.horizontal = 500.0;
  spec.earth.inclination_deg = 60.0;  // |B| = 1000
  spec.rotation.turns = 3.0;
  spec.attitude.pitch_wobble_deg = 70.0;
  spec.attitude.pitch_wobble_hz = 0.37;
  spec.attitude.roll_wobble_deg = 150.0;
  spec.attitude.roll_wobble_hz = 0.23;
  return spec;
}

Eigen::Matrix3d symmetric_soft_iron() {
  Eigen::Matrix3d s;
  s << 1.10, 0.06, -0.04, 0.06, 0.92, 0.05, -0.04, 0.05, 1.03;
  return s;
}

Eigen::Matrix3Xd field_of(const SampleTable& table) {
  Eigen::Matrix3Xd m(3, static_cast<Eigen::Index>(table.size()));
  for (std::size_t i = 0; i < table.size(); ++i) {
    m.col(static_cast<Eigen::Index>(i)) << table[Channel::mx][i], table[Channel::my][i], table[Channel::mz][i];
  }
  return m;
}

// The correction that truth implies: S⁻¹ scaled to det 1 (symmetric S, so the
// symmetric correction undoes it exactly), and the radius that goes with it.
Eigen::Matrix3d expected_correction(const Eigen::Matrix3d& s) {
  const Eigen::Matrix3d inverse = s.ldlt().solve(Eigen::Matrix3d::Identity());
  return inverse / std::cbrt(inverse.determinant());
}

simulation::SimulatedLog simulate_or_die(const simulation::SwingSpec& spec, std::uint64_t seed) {
  auto log = simulation::simulate(spec, seed);
  EXPECT_TRUE(log.has_value()) << log.error().message;
  return std::move(*log);
}

TEST(EllipsoidFit, RecoversNoiseFreeHardAndSoftIronExactly) {
  simulation::SwingSpec spec = tumbling_spec();
  spec.soft_iron = symmetric_soft_iron();
  spec.hard_iron = Eigen::Vector3d(300.0, -150.0, 80.0);
  const simulation::SimulatedLog log = simulate_or_die(spec, 1);
  const auto fit = fit_ellipsoid(field_of(log.table));
  ASSERT_TRUE(fit.has_value()) << fit.error().message;
  ASSERT_TRUE(fit->full.has_value());
  EXPECT_EQ(fit->chosen, EllipsoidModel::Full);
  const EllipsoidCalibration& cal = fit->calibration();
  EXPECT_LT((cal.hard_iron - spec.hard_iron).norm(), 1e-6);
  EXPECT_LT((cal.soft_iron - expected_correction(spec.soft_iron)).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_NEAR(cal.field_magnitude, 1000.0 * std::cbrt(spec.soft_iron.determinant()), 1e-6);
  EXPECT_NEAR(cal.soft_iron.determinant(), 1.0, 1e-12);
  EXPECT_LT(cal.residual.rms, 1e-6);
  EXPECT_EQ(cal.parameter_count, 9);
}

TEST(EllipsoidFit, RecoversHardAndSoftIronAtHalfPercentNoise) {
  simulation::SwingSpec spec = tumbling_spec();
  spec.soft_iron = symmetric_soft_iron();
  spec.hard_iron = Eigen::Vector3d(300.0, -150.0, 80.0);
  spec.noise.sigma = 0.005;
  spec.noise.relative = true;  // 0.005 of the horizontal radius ≈ 2.5 units per axis
  const simulation::SimulatedLog log = simulate_or_die(spec, 2);
  const auto fit = fit_ellipsoid(field_of(log.table));
  ASSERT_TRUE(fit.has_value()) << fit.error().message;
  EXPECT_EQ(fit->chosen, EllipsoidModel::Full) << fit->choice_reason;
  const EllipsoidCalibration& cal = fit->calibration();
  // Tolerances: the centre within 0.5 % of |B| (5 units, about twice the
  // per-axis noise), matrix entries within 0.01, radius within 0.5 %.
  EXPECT_LT((cal.hard_iron - spec.hard_iron).norm(), 5.0);
  EXPECT_LT((cal.soft_iron - expected_correction(spec.soft_iron)).cwiseAbs().maxCoeff(), 0.01);
  const double radius = 1000.0 * std::cbrt(spec.soft_iron.determinant());
  EXPECT_NEAR(cal.field_magnitude, radius, 0.005 * radius);
  // Residual of |corrected| near the per-axis noise sigma (radial component).
  const double sigma = 0.005 * log.truth.radius;
  EXPECT_GT(cal.residual.rms, 0.5 * sigma);
  EXPECT_LT(cal.residual.rms, 1.5 * sigma);
  EXPECT_EQ(fit->coverage.occupied_cells, SphereCoverage::kCellCount);
  EXPECT_TRUE(fit->coverage.missing_directions.empty());
}

TEST(EllipsoidFit, OffsetFarFromOriginStillFits) {
  simulation::SwingSpec spec = tumbling_spec();
  spec.soft_iron = symmetric_soft_iron();
  spec.hard_iron = Eigen::Vector3d(1e6, -2e6, 5e5);
  const simulation::SimulatedLog log = simulate_or_die(spec, 3);
  const auto fit = fit_ellipsoid(field_of(log.table));
  ASSERT_TRUE(fit.has_value()) << fit.error().message;
  const EllipsoidCalibration& cal = fit->calibration();
  // Relative to the 2e6 offset, double precision leaves ~1e-10 of it.
  EXPECT_LT((cal.hard_iron - spec.hard_iron).norm(), 1e-3);
  EXPECT_LT((cal.soft_iron - expected_correction(spec.soft_iron)).cwiseAbs().maxCoeff(), 1e-6);
}

TEST(EllipsoidFit, LadderStaysWithSphereWithoutSoftIron) {
  simulation::SwingSpec spec = tumbling_spec();
  spec.hard_iron = Eigen::Vector3d(-40.0, 25.0, 120.0);
  spec.noise.sigma = 0.005;
  spec.noise.relative = true;
  const simulation::SimulatedLog log = simulate_or_die(spec, 4);
  const auto fit = fit_ellipsoid(field_of(log.table));
  ASSERT_TRUE(fit.has_value()) << fit.error().message;
  EXPECT_EQ(fit->chosen, EllipsoidModel::Sphere) << fit->choice_reason;
  EXPECT_EQ(fit->sphere.parameter_count, 4);
  EXPECT_TRUE(fit->sphere.soft_iron.isIdentity());
  EXPECT_LT((fit->sphere.hard_iron - spec.hard_iron).norm(), 5.0);
  EXPECT_NEAR(fit->sphere.field_magnitude, 1000.0, 5.0);
  // All three models are reported, with the richer ones no better than noise.
  ASSERT_TRUE(fit->diagonal.has_value());
  ASSERT_TRUE(fit->full.has_value());
  EXPECT_GT(fit->full->residual.rms, kLadderRequiredRmsRatio * fit->sphere.residual.rms);
}

TEST(EllipsoidFit, LadderPicksDiagonalForPerAxisGain) {
  simulation::SwingSpec spec = tumbling_spec();
  spec.soft_iron = Eigen::Vector3d(1.15, 0.9, 1.0).asDiagonal();
  spec.hard_iron = Eigen::Vector3d(10.0, 20.0, -30.0);
  spec.noise.sigma = 0.005;
  spec.noise.relative = true;
  const simulation::SimulatedLog log = simulate_or_die(spec, 5);
  const auto fit = fit_ellipsoid(field_of(log.table));
  ASSERT_TRUE(fit.has_value()) << fit.error().message;
  EXPECT_EQ(fit->chosen, EllipsoidModel::Diagonal) << fit->choice_reason;
  const EllipsoidCalibration& cal = fit->calibration();
  EXPECT_EQ(cal.parameter_count, 6);
  EXPECT_LT((cal.soft_iron - expected_correction(spec.soft_iron)).cwiseAbs().maxCoeff(), 0.01);
  EXPECT_EQ(cal.soft_iron(0, 1), 0.0);
  EXPECT_NEAR(cal.semi_axes(0), 1000.0 * 1.15, 0.005 * 1150.0);
  EXPECT_NEAR(cal.semi_axes(2), 1000.0 * 0.9, 0.005 * 900.0);
}

TEST(EllipsoidFit, UniformSphereOccupiesEveryCell) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> normal;
  Eigen::Matrix3Xd points(3, 4000);
  for (Eigen::Index i = 0; i < points.cols(); ++i) {
    const Eigen::Vector3d u(normal(rng), normal(rng), normal(rng));
    points.col(i) = Eigen::Vector3d(5.0, 6.0, 7.0) + 2.0 * u.normalized();
  }
  EllipsoidCalibration cal;
  cal.hard_iron = Eigen::Vector3d(5.0, 6.0, 7.0);
  cal.field_magnitude = 2.0;
  const SphereCoverage coverage = sphere_coverage(cal, points);
  EXPECT_EQ(coverage.occupied_cells, SphereCoverage::kCellCount);
  EXPECT_DOUBLE_EQ(coverage.occupied_fraction, 1.0);
  // Equal-area cells: each holds about 4000/64 = 62.5 samples; 5 sigma of a
  // Poisson count is ±40.
  for (std::size_t count : coverage.samples_per_cell) {
    EXPECT_GT(count, 22U);
    EXPECT_LT(count, 103U);
  }
}

TEST(EllipsoidFit, RefusesTooFewPoints) {
  Eigen::Matrix3Xd points = Eigen::Matrix3Xd::Random(3, 9);
  const auto fit = fit_ellipsoid(points);
  ASSERT_FALSE(fit.has_value());
  EXPECT_EQ(fit.error().kind, EllipsoidErrorKind::TooFewPoints);
  EXPECT_NE(fit.error().message.find("9 given"), std::string::npos);
}

TEST(EllipsoidFit, RefusesNonFinite) {
  simulation::SwingSpec spec = tumbling_spec();
  Eigen::Matrix3Xd points = field_of(simulate_or_die(spec, 8).table);
  points(1, 17) = std::nan("");
  const auto fit = fit_ellipsoid(points);
  ASSERT_FALSE(fit.has_value());
  EXPECT_EQ(fit.error().kind, EllipsoidErrorKind::NonFinite);
}

TEST(EllipsoidFit, RefusesStaticSensor) {
  std::mt19937_64 rng(9);
  std::normal_distribution<double> noise(0.0, 0.5);
  Eigen::Matrix3Xd points(3, 500);
  for (Eigen::Index i = 0; i < points.cols(); ++i) {
    points.col(i) = Eigen::Vector3d(400.0, -100.0, 800.0) + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
  }
  const auto fit = fit_ellipsoid(points);
  ASSERT_FALSE(fit.has_value());
  EXPECT_EQ(fit.error().kind, EllipsoidErrorKind::DegenerateSpread);
}

TEST(EllipsoidFit, RefusesLevelSwingAsPlanar) {
  simulation::SwingSpec spec;  // level, one turn
  spec.earth.horizontal = 500.0;
  spec.hard_iron = Eigen::Vector3d(30.0, -20.0, 10.0);
  spec.noise.sigma = 0.005;
  spec.noise.relative = true;
  const auto fit = fit_ellipsoid(field_of(simulate_or_die(spec, 10).table));
  ASSERT_FALSE(fit.has_value());
  EXPECT_EQ(fit.error().kind, EllipsoidErrorKind::Planar);
  EXPECT_NE(fit.error().message.find("rotation about one axis only: tilt/roll the sensor through other orientations"),
            std::string::npos)
      << fit.error().message;
}

TEST(EllipsoidFit, RefusesCapAndNamesMissingDirections) {
  // Field directions within 40° of +x only: a sensor that was waved, not turned over.
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  const double cap_cos = std::cos(40.0 * std::numbers::pi / 180.0);
  Eigen::Matrix3Xd points(3, 2000);
  for (Eigen::Index i = 0; i < points.cols(); ++i) {
    const double x = 1.0 - uniform(rng) * (1.0 - cap_cos);  // uniform on the cap
    const double azimuth = 2.0 * std::numbers::pi * uniform(rng);
    const double r = std::sqrt(1.0 - x * x);
    points.col(i) = 500.0 * Eigen::Vector3d(x, r * std::cos(azimuth), r * std::sin(azimuth));
  }
  const auto fit = fit_ellipsoid(points);
  ASSERT_FALSE(fit.has_value());
  EXPECT_EQ(fit.error().kind, EllipsoidErrorKind::ThinCoverage) << fit.error().message;
  EXPECT_NE(fit.error().message.find("-x, +y, -y, +z, -z"), std::string::npos) << fit.error().message;
}

}  // namespace
}  // namespace swinglab::analysis
