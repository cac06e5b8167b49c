// Rotation-log simulator: attitude history -> field in the body frame -> sensor map.
#include "simulation/simulator.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <utility>

#include <Eigen/Geometry>
#include <Eigen/SVD>

namespace swinglab::simulation {
namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;

// A soft-iron matrix whose smallest singular value is below this share of its
// largest maps the field onto a line or a point: no compass could work, and the
// ellipse of the truth would be degenerate.
constexpr double kMinSoftIronConditioning = 1e-9;

double wrap_360(double deg) {
  double wrapped = std::fmod(deg, 360.0);
  if (wrapped < 0.0) wrapped += 360.0;
  if (wrapped >= 360.0) wrapped -= 360.0;  // fmod of -1e-17 etc.
  return wrapped;
}

std::expected<void, SimulationError> validate(const SwingSpec& spec) {
  auto invalid = [](std::string message) {
    return std::unexpected(SimulationError{SimulationErrorKind::InvalidSpec, std::move(message)});
  };
  if (spec.sample_count == 0) return invalid("sample_count must be at least 1");
  if (!(spec.sample_rate_hz > 0.0) || !std::isfinite(spec.sample_rate_hz))
    return invalid("sample_rate_hz must be positive and finite");
  if (!(spec.earth.horizontal > 0.0) || !std::isfinite(spec.earth.horizontal))
    return invalid("earth.horizontal must be positive and finite");
  if (!(std::abs(spec.earth.inclination_deg) < 90.0))
    return invalid("earth.inclination_deg must lie in (-90, 90)");
  if (!(std::abs(spec.rotation.rate_modulation) < 1.0))
    return invalid("rotation.rate_modulation must satisfy |amplitude| < 1 (monotonic rotation)");
  if (!std::isfinite(spec.rotation.turns)) return invalid("rotation.turns must be finite");
  if (!(spec.noise.sigma >= 0.0)) return invalid("noise.sigma must be >= 0");
  if (!(spec.noise.outlier_fraction >= 0.0 && spec.noise.outlier_fraction <= 1.0))
    return invalid("noise.outlier_fraction must lie in [0, 1]");
  if (!(spec.noise.outlier_size >= 0.0)) return invalid("noise.outlier_size must be >= 0");
  if (!(spec.reference.noise_deg >= 0.0)) return invalid("reference.noise_deg must be >= 0");
  const HandHeld& hand = spec.hand;
  if (!(hand.acceleration_g >= 0.0) || !(hand.accel_noise_g >= 0.0) || !(hand.attitude_noise_deg >= 0.0) ||
      !(hand.gyro_noise_dps >= 0.0))
    return invalid("hand: acceleration_g and the noise sigmas must be >= 0");
  if (!hand.gyro_bias_dps.allFinite() ||
      !std::all_of(hand.frequencies_hz.begin(), hand.frequencies_hz.end(), [](double f) { return std::isfinite(f); }))
    return invalid("hand: gyro_bias_dps and frequencies_hz must be finite");
  if (!spec.soft_iron.allFinite() || !spec.hard_iron.allFinite())
    return invalid("soft_iron and hard_iron must be finite");
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(spec.soft_iron);
  const Eigen::Vector3d singular = svd.singularValues();
  if (!(singular(2) > kMinSoftIronConditioning * singular(0)))
    return invalid("soft_iron is singular");
  return {};
}

// Heading after progress u in [0, 1): the integral of the modulated rate, scaled so
// that the whole log spans `turns` turns.
double heading_at(const Rotation& rotation, double u) {
  const double cycles = rotation.rate_modulation_cycles;
  double progress = u;
  if (rotation.rate_modulation != 0.0 && cycles != 0.0) {
    progress += rotation.rate_modulation / (2.0 * std::numbers::pi * cycles) *
                std::sin(2.0 * std::numbers::pi * cycles * u);
  }
  const double sign = rotation.clockwise ? 1.0 : -1.0;
  return rotation.start_heading_deg + sign * 360.0 * rotation.turns * progress;
}

// Rate of heading_at per unit of progress u, in degrees.
double heading_rate_per_progress(const Rotation& rotation, double u) {
  const double cycles = rotation.rate_modulation_cycles;
  double rate = 1.0;
  if (rotation.rate_modulation != 0.0 && cycles != 0.0) {
    rate += rotation.rate_modulation * std::cos(2.0 * std::numbers::pi * cycles * u);
  }
  const double sign = rotation.clockwise ? 1.0 : -1.0;
  return sign * 360.0 * rotation.turns * rate;
}

// The attitude of one sample and its Euler rates (degrees, deg/s).
struct Pose {
  double heading = 0.0, pitch = 0.0, roll = 0.0;
  Eigen::Vector3d rate_dps = Eigen::Vector3d::Zero();  // body rate
};

Pose pose_at(const SwingSpec& spec, std::size_t i) {
  const Attitude& att = spec.attitude;
  const double two_pi = 2.0 * std::numbers::pi;
  const double t = static_cast<double>(i) / spec.sample_rate_hz;
  const double u = static_cast<double>(i) / static_cast<double>(spec.sample_count);
  const double pitch_arg = two_pi * att.pitch_wobble_hz * t;
  const double roll_arg = two_pi * att.roll_wobble_hz * t + att.roll_wobble_phase_deg * kDegToRad;
  Pose pose;
  pose.heading = heading_at(spec.rotation, u);
  pose.pitch = att.pitch_deg + att.pitch_wobble_deg * std::sin(pitch_arg);
  pose.roll = att.roll_deg + att.roll_wobble_deg * std::sin(roll_arg);
  const double heading_rate =
      heading_rate_per_progress(spec.rotation, u) * spec.sample_rate_hz / static_cast<double>(spec.sample_count);
  const double pitch_rate = att.pitch_wobble_deg * two_pi * att.pitch_wobble_hz * std::cos(pitch_arg);
  const double roll_rate = att.roll_wobble_deg * two_pi * att.roll_wobble_hz * std::cos(roll_arg);
  pose.rate_dps = body_rate(pose.pitch, pose.roll, heading_rate, pitch_rate, roll_rate);
  return pose;
}

// The hand's linear acceleration (NED, g): per axis, sinusoids with phases
// drawn once per log.
struct HandAcceleration {
  const HandHeld& hand;
  std::vector<Eigen::Vector3d> phases;

  Eigen::Vector3d at(double t) const {
    Eigen::Vector3d a = Eigen::Vector3d::Zero();
    for (std::size_t k = 0; k < phases.size(); ++k) {
      const Eigen::Vector3d arg = Eigen::Vector3d::Constant(2.0 * std::numbers::pi * hand.frequencies_hz[k] * t) +
                                  phases[k];
      a += hand.acceleration_g * arg.array().sin().matrix();
    }
    return a;
  }
};

HandAcceleration hand_acceleration(const HandHeld& hand, std::mt19937_64& rng) {
  HandAcceleration out{hand, {}};
  if (hand.acceleration_g == 0.0) return out;
  std::uniform_real_distribution<double> phase(0.0, 2.0 * std::numbers::pi);
  for (std::size_t k = 0; k < hand.frequencies_hz.size(); ++k) {
    const double x = phase(rng);
    const double y = phase(rng);
    const double z = phase(rng);
    out.phases.emplace_back(x, y, z);
  }
  return out;
}

Eigen::Vector3d gaussian_vector(std::normal_distribution<double>& gauss, std::mt19937_64& rng, double sigma) {
  if (sigma == 0.0) return Eigen::Vector3d::Zero();
  const double x = gauss(rng);
  const double y = gauss(rng);
  const double z = gauss(rng);
  return sigma * Eigen::Vector3d(x, y, z);
}

// The accelerometer, pitch/roll, gyro and quaternion columns of one sample.
// Draws (accelerometer, attitude, gyro noise) only for the options that need them.
void write_imu(const SwingSpec& spec, const Pose& pose, const Eigen::Matrix3d& rotation, const Eigen::Vector3d& hand_g,
               std::normal_distribution<double>& gauss, std::mt19937_64& rng, SampleTable& table) {
  const HandHeld& hand = spec.hand;
  if (spec.accelerometer) {
    const Eigen::Vector3d specific_force =
        rotation * (hand_g + Eigen::Vector3d(0.0, 0.0, -1.0)) + gaussian_vector(gauss, rng, hand.accel_noise_g);
    double pitch = pose.pitch;
    double roll = pose.roll;
    if (hand.attitude_noise_deg > 0.0) {
      pitch += hand.attitude_noise_deg * gauss(rng);
      roll += hand.attitude_noise_deg * gauss(rng);
    }
    table[Channel::pitch].push_back(pitch);
    table[Channel::roll].push_back(roll);
    table[Channel::ax].push_back(specific_force(0));
    table[Channel::ay].push_back(specific_force(1));
    table[Channel::az].push_back(specific_force(2));
  }
  if (hand.gyro) {
    const Eigen::Vector3d rate = pose.rate_dps + hand.gyro_bias_dps + gaussian_vector(gauss, rng, hand.gyro_noise_dps);
    table[Channel::gx].push_back(rate(0));
    table[Channel::gy].push_back(rate(1));
    table[Channel::gz].push_back(rate(2));
  }
  if (hand.quaternion) {
    Eigen::Quaterniond q(rotation.transpose());
    if (q.w() < 0.0) q.coeffs() = -q.coeffs();
    table[Channel::qw].push_back(q.w());
    table[Channel::qx].push_back(q.x());
    table[Channel::qy].push_back(q.y());
    table[Channel::qz].push_back(q.z());
  }
}

SwingTruth make_truth(const SwingSpec& spec) {
  SwingTruth truth;
  truth.earth_ned = earth_field_ned(spec.earth);
  truth.soft_iron = spec.soft_iron;
  truth.hard_iron = spec.hard_iron;
  truth.field_magnitude = truth.earth_ned.norm();
  // Level sensor: body field = (H cos psi, -H sin psi, Z), so (mx, my) = S2 H (cos, -sin)
  // + S_{xy,z} Z + h_xy, an ellipse whose axes are the SVD of S2 H.
  const Eigen::Matrix2d map = spec.soft_iron.topLeftCorner<2, 2>() * spec.earth.horizontal;
  const Eigen::JacobiSVD<Eigen::Matrix2d> svd(map, Eigen::ComputeFullU);
  const Eigen::Vector2d center = spec.hard_iron.head<2>() + spec.soft_iron.block<2, 1>(0, 2) * truth.earth_ned(2);
  const Eigen::Vector2d major = svd.matrixU().col(0);
  truth.horizontal_ellipse = canonical_ellipse(center, svd.singularValues()(0), svd.singularValues()(1),
                                               std::atan2(major(1), major(0)));
  truth.radius = 0.5 * (truth.horizontal_ellipse.rx + truth.horizontal_ellipse.ry);
  return truth;
}

}  // namespace

Eigen::Matrix3d body_from_ned(double heading_deg, double pitch_deg, double roll_deg) {
  const Eigen::Matrix3d ned_from_body =
      (Eigen::AngleAxisd(heading_deg * kDegToRad, Eigen::Vector3d::UnitZ()) *
       Eigen::AngleAxisd(pitch_deg * kDegToRad, Eigen::Vector3d::UnitY()) *
       Eigen::AngleAxisd(roll_deg * kDegToRad, Eigen::Vector3d::UnitX()))
          .toRotationMatrix();
  return ned_from_body.transpose();
}

Eigen::Vector3d body_rate(double pitch_deg, double roll_deg, double heading_rate, double pitch_rate,
                          double roll_rate) {
  const double theta = pitch_deg * kDegToRad;
  const double gamma = roll_deg * kDegToRad;
  return {roll_rate - heading_rate * std::sin(theta),
          pitch_rate * std::cos(gamma) + heading_rate * std::sin(gamma) * std::cos(theta),
          -pitch_rate * std::sin(gamma) + heading_rate * std::cos(gamma) * std::cos(theta)};
}

Eigen::Vector3d earth_field_ned(const EarthField& earth) {
  return {earth.horizontal, 0.0, earth.horizontal * std::tan(earth.inclination_deg * kDegToRad)};
}

Eigen::Vector3d dipole_field_ned(const Dipole& dipole, const Eigen::Matrix3d& body_from_ned_matrix) {
  if (!dipole.enabled) return Eigen::Vector3d::Zero();
  const Eigen::Vector3d sensor_ned = body_from_ned_matrix.transpose() * dipole.sensor_offset_body;
  const Eigen::Vector3d r = sensor_ned - dipole.position_ned;
  const double distance = r.norm();
  if (distance == 0.0) return Eigen::Vector3d::Zero();  // a sensor inside the dipole is not physical
  const Eigen::Vector3d u = r / distance;
  const Eigen::Vector3d field = (3.0 * dipole.moment_ned.dot(u) * u - dipole.moment_ned) / (distance * distance * distance);
  return field;
}

analysis::Ellipse canonical_ellipse(const Eigen::Vector2d& center, double rx, double ry, double phi) {
  analysis::Ellipse e;
  e.center = center;
  e.rx = std::abs(rx);
  e.ry = std::abs(ry);
  if (e.rx < e.ry) {
    std::swap(e.rx, e.ry);
    phi += std::numbers::pi / 2.0;
  }
  // Axes are lines, so phi is defined modulo pi; bring it into (-pi/2, pi/2].
  phi = std::remainder(phi, std::numbers::pi);
  if (phi <= -std::numbers::pi / 2.0) phi += std::numbers::pi;
  e.phi = e.rx == e.ry ? 0.0 : phi;
  return e;
}

std::expected<SimulatedLog, SimulationError> simulate(const SwingSpec& spec, std::mt19937_64& rng) {
  if (auto valid = validate(spec); !valid) return std::unexpected(valid.error());

  SimulatedLog log;
  log.truth = make_truth(spec);
  SwingTruth& truth = log.truth;
  SampleTable& table = log.table;
  const std::size_t n = spec.sample_count;
  const double sigma = spec.noise.relative ? spec.noise.sigma * truth.radius : spec.noise.sigma;
  const double outlier_size = spec.noise.outlier_size * truth.radius;

  for (std::vector<double>& column : table.channels) column.reserve(n);
  truth.heading_deg.reserve(n);
  truth.pitch_deg.reserve(n);
  truth.roll_deg.reserve(n);
  truth.body_rate_dps.reserve(n);
  truth.outlier.assign(n, false);

  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  const HandAcceleration hand = hand_acceleration(spec.hand, rng);

  for (std::size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / spec.sample_rate_hz;
    const Pose pose = pose_at(spec, i);
    const double heading = pose.heading;
    const Eigen::Matrix3d rotation = body_from_ned(heading, pose.pitch, pose.roll);
    const Eigen::Vector3d field_ned = truth.earth_ned + dipole_field_ned(spec.dipole, rotation);
    Eigen::Vector3d m = spec.soft_iron * (rotation * field_ned) + spec.hard_iron;
    // Draw order is fixed per sample (noise, outlier, reference, then the IMU's)
    // so a seed fixes the table.
    if (sigma > 0.0) {
      const double nx = gauss(rng);
      const double ny = gauss(rng);
      const double nz = gauss(rng);
      m += sigma * Eigen::Vector3d(nx, ny, nz);
    }
    if (spec.noise.outlier_fraction > 0.0 && uniform(rng) < spec.noise.outlier_fraction) {
      Eigen::Vector3d direction(gauss(rng), gauss(rng), gauss(rng));
      if (direction.norm() == 0.0) direction = Eigen::Vector3d::UnitX();
      m += outlier_size * direction.normalized();
      truth.outlier[i] = true;
    }
    table[Channel::t].push_back(t);
    table[Channel::mx].push_back(m(0));
    table[Channel::my].push_back(m(1));
    table[Channel::mz].push_back(m(2));
    if (spec.reference.enabled) {
      double reading = heading + spec.reference.offset_deg;
      if (spec.reference.noise_deg > 0.0) reading += spec.reference.noise_deg * gauss(rng);
      table[Channel::heading_ref].push_back(wrap_360(reading));
    }
    write_imu(spec, pose, rotation, hand.at(t), gauss, rng, table);
    truth.heading_deg.push_back(wrap_360(heading));
    truth.pitch_deg.push_back(pose.pitch);
    truth.roll_deg.push_back(pose.roll);
    truth.body_rate_dps.push_back(pose.rate_dps);
  }
  return log;
}

std::expected<SimulatedLog, SimulationError> simulate(const SwingSpec& spec, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  return simulate(spec, rng);
}

}  // namespace swinglab::simulation
