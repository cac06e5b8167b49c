// Simulator: determinism, the 3-D truth and the Table 1 presets' geometry.
#include "simulation/simulator.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "simulation/presets.hpp"

namespace swinglab::simulation {
namespace {

// Noise-free samples are exact up to rounding in a few dozen flops.
constexpr double kExact = 1e-9;

double heading_of(double mx, double my) {
  double deg = std::atan2(-my, mx) * 180.0 / std::numbers::pi;
  return deg < 0.0 ? deg + 360.0 : deg;
}

double angle_diff(double a, double b) { return std::remainder(a - b, 360.0); }

TEST(Simulator, SameSeedGivesIdenticalTable) {
  SwingSpec spec = preset("soft2").value();
  spec.noise.outlier_fraction = 0.01;
  spec.noise.outlier_size = 0.3;
  spec.reference.noise_deg = 0.2;
  const SimulatedLog a = simulate(spec, 42u).value();
  const SimulatedLog b = simulate(spec, 42u).value();
  const SimulatedLog c = simulate(spec, 43u).value();
  EXPECT_EQ(a.table, b.table);
  EXPECT_EQ(a.truth.outlier, b.truth.outlier);
  EXPECT_NE(a.table, c.table);
}

TEST(Simulator, LevelUndisturbedSensorReadsTrueHeading) {
  SwingSpec spec;
  spec.sample_count = 720;
  spec.rotation.start_heading_deg = 37.0;
  spec.rotation.turns = 2.0;
  spec.rotation.clockwise = false;
  spec.rotation.rate_modulation = 0.5;
  const SimulatedLog log = simulate(spec, 1u).value();
  ASSERT_EQ(log.table.size(), 720u);
  for (std::size_t i = 0; i < log.table.size(); ++i) {
    const double h = heading_of(log.table[Channel::mx][i], log.table[Channel::my][i]);
    ASSERT_NEAR(angle_diff(h, log.truth.heading_deg[i]), 0.0, kExact) << "sample " << i;
    ASSERT_NEAR(angle_diff(log.table[Channel::heading_ref][i], log.truth.heading_deg[i]), 0.0, kExact);
    ASSERT_NEAR(log.table[Channel::az][i], -1.0, kExact);
  }
  EXPECT_NEAR(log.truth.heading_deg[0], 37.0, kExact);
  // Counter-clockwise: the heading decreases at first.
  EXPECT_LT(angle_diff(log.truth.heading_deg[1], log.truth.heading_deg[0]), 0.0);
}

TEST(Simulator, TiltedSamplesLieOnTheTruthEllipsoid) {
  SwingSpec spec;
  spec.sample_count = 500;
  spec.earth.horizontal = 20.0;
  spec.earth.inclination_deg = 65.0;
  spec.attitude.pitch_deg = 5.0;
  spec.attitude.pitch_wobble_deg = 10.0;
  spec.attitude.pitch_wobble_hz = 0.3;
  spec.attitude.roll_wobble_deg = 15.0;
  spec.attitude.roll_wobble_hz = 0.17;
  spec.soft_iron << 1.1, 0.05, -0.02, 0.05, 0.9, 0.03, -0.02, 0.03, 1.05;
  spec.hard_iron = Eigen::Vector3d(3.0, -4.0, 7.0);
  const SimulatedLog log = simulate(spec, 7u).value();
  const Eigen::Matrix3d shape = (spec.soft_iron * spec.soft_iron.transpose()).inverse();
  const double b2 = log.truth.field_magnitude * log.truth.field_magnitude;
  for (std::size_t i = 0; i < log.table.size(); ++i) {
    const Eigen::Vector3d m(log.table[Channel::mx][i], log.table[Channel::my][i], log.table[Channel::mz][i]);
    const Eigen::Vector3d d = m - spec.hard_iron;
    ASSERT_NEAR(d.dot(shape * d) / b2, 1.0, kExact) << "sample " << i;
    // The accelerometer gives back the attitude (pitch = asin(ax), roll = atan2(-ay, -az)).
    const double ax = log.table[Channel::ax][i];
    const double ay = log.table[Channel::ay][i];
    const double az = log.table[Channel::az][i];
    ASSERT_NEAR(std::asin(ax) * 180.0 / std::numbers::pi, log.truth.pitch_deg[i], kExact);
    ASSERT_NEAR(std::atan2(-ay, -az) * 180.0 / std::numbers::pi, log.truth.roll_deg[i], kExact);
    ASSERT_NEAR(log.table[Channel::pitch][i], log.truth.pitch_deg[i], kExact);
  }
}

TEST(Simulator, TiltedUndisturbedSensorDerotatesToTrueHeading) {
  SwingSpec spec;
  spec.sample_count = 360;
  spec.attitude.pitch_deg = 12.0;
  spec.attitude.roll_deg = -8.0;
  const SimulatedLog log = simulate(spec, 3u).value();
  for (std::size_t i = 0; i < log.table.size(); ++i) {
    const Eigen::Vector3d m(log.table[Channel::mx][i], log.table[Channel::my][i], log.table[Channel::mz][i]);
    // Undo roll then pitch: the level-frame field gives the heading back.
    const Eigen::Matrix3d level_from_body = body_from_ned(0.0, log.truth.pitch_deg[i], log.truth.roll_deg[i]).transpose();
    const Eigen::Vector3d level = level_from_body * m;
    ASSERT_NEAR(angle_diff(heading_of(level(0), level(1)), log.truth.heading_deg[i]), 0.0, kExact);
  }
}

TEST(Simulator, NoiseFreePresetsLieOnTheirTable1Ellipse) {
  for (const Table1Row& row : kTable1) {
    SwingSpec spec = preset(row.name).value();
    spec.noise.sigma = 0.0;
    const SimulatedLog log = simulate(spec, 1u).value();
    const analysis::Ellipse truth = canonical(row);
    EXPECT_NEAR(log.truth.horizontal_ellipse.center.x(), row.cx, kExact) << row.name;
    EXPECT_NEAR(log.truth.horizontal_ellipse.rx, std::max(row.rx, row.ry), 1e-6) << row.name;
    EXPECT_NEAR(log.truth.horizontal_ellipse.ry, std::min(row.rx, row.ry), 1e-6) << row.name;
    EXPECT_NEAR(std::remainder(log.truth.horizontal_ellipse.phi - truth.phi, std::numbers::pi), 0.0, 1e-9) << row.name;
    const Eigen::Matrix2d rot = Eigen::Rotation2Dd(row.phi).toRotationMatrix();
    for (std::size_t i = 0; i < log.table.size(); i += 37) {
      const Eigen::Vector2d p(log.table[Channel::mx][i] - row.cx, log.table[Channel::my][i] - row.cy);
      const Eigen::Vector2d q = rot.transpose() * p;  // into the row's own axes
      const double level = (q.x() / row.rx) * (q.x() / row.rx) + (q.y() / row.ry) * (q.y() / row.ry);
      ASSERT_NEAR(level, 1.0, kExact) << row.name << " sample " << i;
    }
  }
}

TEST(Simulator, CombinedRowCanonicalisesToLongerAxis) {
  // Table 1 prints Rx < Ry for "combined": the canonical form swaps the axes and turns phi by 90 deg.
  const analysis::Ellipse e = canonical(kTable1[5]);
  EXPECT_DOUBLE_EQ(e.rx, 7246.8);
  EXPECT_DOUBLE_EQ(e.ry, 7196.0);
  EXPECT_NEAR(e.phi, 0.8 + std::numbers::pi / 2.0 - std::numbers::pi, 1e-12);
}

TEST(Simulator, RelativeNoiseHasRequestedSigma) {
  SwingSpec spec = preset("original").value();
  SwingSpec clean = spec;
  clean.noise.sigma = 0.0;
  const SimulatedLog noisy = simulate(spec, 5u).value();
  const SimulatedLog exact = simulate(clean, 5u).value();
  double sq = 0.0;
  for (std::size_t i = 0; i < noisy.table.size(); ++i) {
    const double d = noisy.table[Channel::mx][i] - exact.table[Channel::mx][i];
    sq += d * d;
  }
  const double sigma = std::sqrt(sq / static_cast<double>(noisy.table.size()));
  // 3600 draws: the sample sigma is within ~1.2% of the true one (1 sd); allow 5%.
  EXPECT_NEAR(sigma / (kPresetNoiseFraction * noisy.truth.radius), 1.0, 0.05);
}

TEST(Simulator, PartialArcCoversRequestedAngle) {
  SwingSpec spec;
  spec.sample_count = 100;
  spec.rotation.turns = 0.08;
  const SimulatedLog log = simulate(spec, 1u).value();
  EXPECT_NEAR(log.truth.heading_deg.back(), 0.08 * 360.0 * 99.0 / 100.0, kExact);
}

TEST(Simulator, OutliersAreMarkedAndDisplaced) {
  SwingSpec spec = preset("original").value();
  spec.noise.sigma = 0.0;
  spec.noise.outlier_fraction = 0.05;
  spec.noise.outlier_size = 0.5;
  const SimulatedLog log = simulate(spec, 11u).value();
  std::size_t marked = 0;
  for (bool o : log.truth.outlier) marked += o ? 1 : 0;
  // Binomial(3600, 0.05): mean 180, sd 13.
  EXPECT_GT(marked, 130u);
  EXPECT_LT(marked, 230u);
}

TEST(Simulator, RejectsInvalidSpec) {
  SwingSpec spec;
  spec.sample_count = 0;
  EXPECT_EQ(simulate(spec, 1u).error().kind, SimulationErrorKind::InvalidSpec);
  spec = SwingSpec{};
  spec.rotation.rate_modulation = 1.0;
  EXPECT_FALSE(simulate(spec, 1u).has_value());
  spec = SwingSpec{};
  spec.soft_iron(2, 2) = 0.0;
  spec.soft_iron(2, 0) = 0.0;
  spec.soft_iron.row(2).setZero();
  EXPECT_FALSE(simulate(spec, 1u).has_value());
  EXPECT_FALSE(preset("nonsense").has_value());
}


// A hand-held level turn with an IMU: wobble, hand accelerations, gyro, quaternion.
SwingSpec hand_held_spec() {
  SwingSpec spec;
  spec.sample_count = 2000;
  spec.sample_rate_hz = 50.0;
  spec.attitude.pitch_wobble_deg = 6.0;
  spec.attitude.pitch_wobble_hz = 0.13;
  spec.attitude.roll_wobble_deg = 4.0;
  spec.attitude.roll_wobble_hz = 0.21;
  spec.rotation.rate_modulation = 0.4;
  spec.hand.acceleration_g = 0.1;
  spec.hand.gyro = true;
  spec.hand.quaternion = true;
  return spec;
}

TEST(HandHeld, OffByDefaultAddsNoChannels) {
  const SimulatedLog log = simulate(SwingSpec{}, 5u).value();
  for (Channel channel : {Channel::gx, Channel::gy, Channel::gz, Channel::qw, Channel::qx, Channel::qy, Channel::qz}) {
    EXPECT_FALSE(log.table.has(channel)) << channel_name(channel);
  }
}

// R(q) is R_ned<-body: its transpose is body_from_ned of the true angles.
TEST(HandHeld, QuaternionIsTheTrueAttitude) {
  const SimulatedLog log = simulate(hand_held_spec(), 6u).value();
  const SampleTable& t = log.table;
  for (std::size_t i = 0; i < t.size(); i += 37) {
    const Eigen::Quaterniond q(t[Channel::qw][i], t[Channel::qx][i], t[Channel::qy][i], t[Channel::qz][i]);
    EXPECT_NEAR(q.norm(), 1.0, kExact);
    const Eigen::Matrix3d expected =
        body_from_ned(log.truth.heading_deg[i], log.truth.pitch_deg[i], log.truth.roll_deg[i]);
    EXPECT_LT((q.toRotationMatrix().transpose() - expected).norm(), kExact) << i;
  }
}

// Integrating the noise-free gyro from the first true attitude follows the
// truth: the body rate is the derivative of the Euler-angle history.
TEST(HandHeld, GyroIntegratesBackToTheAttitude) {
  const SimulatedLog log = simulate(hand_held_spec(), 7u).value();
  const SampleTable& t = log.table;
  const SwingTruth& truth = log.truth;
  Eigen::Quaterniond q(body_from_ned(truth.heading_deg[0], truth.pitch_deg[0], truth.roll_deg[0]).transpose());
  double worst_deg = 0.0;
  for (std::size_t i = 1; i < t.size(); ++i) {
    const double dt = t[Channel::t][i] - t[Channel::t][i - 1];
    const Eigen::Vector3d rate = 0.5 * (Eigen::Vector3d(t[Channel::gx][i], t[Channel::gy][i], t[Channel::gz][i]) +
                                        Eigen::Vector3d(t[Channel::gx][i - 1], t[Channel::gy][i - 1],
                                                        t[Channel::gz][i - 1])) *
                                 std::numbers::pi / 180.0;
    if (rate.norm() > 0.0) q = (q * Eigen::Quaterniond(Eigen::AngleAxisd(rate.norm() * dt, rate.normalized()))).normalized();
    const Eigen::Matrix3d truth_ned_from_body =
        body_from_ned(truth.heading_deg[i], truth.pitch_deg[i], truth.roll_deg[i]).transpose();
    const Eigen::AngleAxisd error(Eigen::Matrix3d(q.toRotationMatrix().transpose() * truth_ned_from_body));
    worst_deg = std::max(worst_deg, error.angle() * 180.0 / std::numbers::pi);
  }
  // Trapezoidal integration of rates of up to ~15 deg/s at 50 Hz: second-order
  // errors of about 1e-4 deg per step, 2000 steps.
  EXPECT_LT(worst_deg, 0.05);
}

// Bias and noise are added on top of the true rate; the hand's acceleration is
// added to the specific force with the amplitude asked for.
TEST(HandHeld, GyroBiasNoiseAndAccelerationAreAsSpecified) {
  SwingSpec spec = hand_held_spec();
  spec.hand.gyro_bias_dps = Eigen::Vector3d(0.5, -0.3, 0.8);
  spec.hand.gyro_noise_dps = 0.2;
  const SimulatedLog log = simulate(spec, 8u).value();
  const SampleTable& t = log.table;
  const std::size_t n = t.size();
  Eigen::Vector3d mean_error = Eigen::Vector3d::Zero();
  double accel_sq = 0.0;
  double accel_max = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    mean_error += Eigen::Vector3d(t[Channel::gx][i], t[Channel::gy][i], t[Channel::gz][i]) - log.truth.body_rate_dps[i];
    // The specific force back in NED, less gravity's: the hand's acceleration.
    const Eigen::Matrix3d ned_from_body =
        body_from_ned(log.truth.heading_deg[i], log.truth.pitch_deg[i], log.truth.roll_deg[i]).transpose();
    const Eigen::Vector3d hand =
        ned_from_body * Eigen::Vector3d(t[Channel::ax][i], t[Channel::ay][i], t[Channel::az][i]) -
        Eigen::Vector3d(0.0, 0.0, -1.0);
    accel_sq += hand.squaredNorm();
    accel_max = std::max(accel_max, hand.cwiseAbs().maxCoeff());
  }
  mean_error /= static_cast<double>(n);
  // The mean of 2000 draws of sigma 0.2 deg/s is within 4 sigma / sqrt(2000) = 0.018.
  EXPECT_LT((mean_error - spec.hand.gyro_bias_dps).cwiseAbs().maxCoeff(), 0.018);
  // Three sinusoids of 0.1 g per axis: RMS 0.1 sqrt(3/2) g per axis, at most 0.3 g.
  EXPECT_NEAR(std::sqrt(accel_sq / static_cast<double>(n) / 3.0), 0.1 * std::sqrt(1.5), 0.02);
  EXPECT_LE(accel_max, 0.3 + kExact);
}

TEST(HandHeld, NoisyAttitudeColumnsScatterAboutTheTruth) {
  SwingSpec spec = hand_held_spec();
  spec.hand.attitude_noise_deg = 0.5;
  const SimulatedLog log = simulate(spec, 9u).value();
  double sq = 0.0;
  for (std::size_t i = 0; i < log.table.size(); ++i) {
    const double d = log.table[Channel::pitch][i] - log.truth.pitch_deg[i];
    sq += d * d;
  }
  EXPECT_NEAR(std::sqrt(sq / static_cast<double>(log.table.size())), 0.5, 0.05);
}

TEST(HandHeld, NegativeSigmasAreInvalid) {
  SwingSpec spec = hand_held_spec();
  spec.hand.gyro_noise_dps = -1.0;
  EXPECT_EQ(simulate(spec, 1u).error().kind, SimulationErrorKind::InvalidSpec);
}

}  // namespace
}  // namespace swinglab::simulation
