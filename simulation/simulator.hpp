// Simulator of compass-swing rotation logs with known truth: earth field, body-fixed
// hard and soft iron, a lab-fixed dipole, attitude history, noise and outliers.
// Deterministic: every random draw comes from the generator the caller passes in.
#pragma once

#include <cstddef>
#include <cstdint>
#include <expected>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "analysis/ellipse.hpp"
#include "core/sample_table.hpp"

namespace swinglab::simulation {

// Frames and conventions used throughout (and by the analysis):
//  * lab frame NED: x north, y east, z down; the turntable axis is the lab z axis
//    through the origin;
//  * body (sensor) frame: x forward, y right, z down;
//  * attitude: ZYX Euler angles, heading psi clockwise from magnetic north, then
//    pitch theta (nose up positive), then roll gamma (right wing down positive);
//    R_ned<-body = Rz(psi) * Ry(theta) * Rx(gamma);
//  * measured field m = S * (R_body<-ned * (B_earth + B_dipole)) + h + noise.
//  * accelerometer: the specific force of a static sensor, in g, so a level sensor
//    reads a = (0, 0, -1) (gravity points down, +z; the support pushes up), and
//    pitch = asin(ax), roll = atan2(-ay, -az).

struct EarthField {
  double horizontal = 1.0;       // H, in the sensor's unit (before S)
  double inclination_deg = 60.0;  // dip angle, positive = field points down (northern hemisphere)
};

// How the heading advances over the log.
struct Rotation {
  double turns = 1.0;              // 1 = one full turn; 0.08 = a 28.8 deg arc; 3 = three turns
  double start_heading_deg = 0.0;  // true heading of sample 0
  bool clockwise = true;           // heading increases with time when true
  // Rate modulation: rate(u) = mean * (1 + amplitude * cos(2 pi cycles u)) over the
  // log's progress u in [0, 1); |amplitude| < 1 keeps the rotation monotonic.
  double rate_modulation = 0.0;
  double rate_modulation_cycles = 1.0;
};

// pitch(t) = pitch_deg + pitch_wobble_deg * sin(2 pi pitch_wobble_hz t), same for roll.
struct Attitude {
  double pitch_deg = 0.0;
  double roll_deg = 0.0;
  double pitch_wobble_deg = 0.0;
  double pitch_wobble_hz = 0.0;
  double roll_wobble_deg = 0.0;
  double roll_wobble_hz = 0.0;
  double roll_wobble_phase_deg = 90.0;  // so pitch and roll wobble are not in step
};

struct Noise {
  double sigma = 0.0;            // per-axis Gaussian sigma
  bool relative = false;         // true: sigma is a fraction of truth.radius
  double outlier_fraction = 0.0;  // share of samples replaced by outliers, in [0, 1]
  double outlier_size = 0.0;     // outlier offset magnitude as a fraction of truth.radius
};

// Lab-fixed magnetic dipole: it stays put while the turntable turns. The sensor sits
// at sensor_offset_body (body frame, from the turntable axis), so its distance and
// direction to the dipole change with heading: a disturbance that is not body-fixed.
// The field is (3 (m.u) u - m) / |r|^3 with the mu0/4pi factor folded into the
// moment, so moment is in field-unit * length^3 and positions in the same length.
struct Dipole {
  bool enabled = false;
  Eigen::Vector3d position_ned = Eigen::Vector3d(0.25, 0.0, 0.0);
  Eigen::Vector3d moment_ned = Eigen::Vector3d::Zero();
  Eigen::Vector3d sensor_offset_body = Eigen::Vector3d(0.1, 0.0, 0.0);
};

struct ReferenceColumn {
  bool enabled = true;
  double offset_deg = 0.0;  // constant added to the true heading (misaligned index)
  double noise_deg = 0.0;   // Gaussian sigma of the reading
};

// A hand holding the sensor, and the extra channels of an IMU. Everything is off
// by default, so a spec without it gives the same table as before.
struct HandHeld {
  // Linear acceleration of the sensor, in g, added to the specific force: on
  // each NED axis the sum of sinusoids of this amplitude at frequencies_hz, each
  // with a random phase. A hand moving a sensor by centimetres gives 0.05-0.2 g
  // at 1-3 Hz (0.1 g at 1 Hz is 2.5 cm of travel).
  double acceleration_g = 0.0;
  std::vector<double> frequencies_hz = {1.3, 2.1, 3.4};
  double accel_noise_g = 0.0;       // Gaussian sigma per accelerometer axis and sample
  double attitude_noise_deg = 0.0;  // Gaussian sigma of the pitch and roll columns (an AHRS's own error)
  // Gyro columns gx, gy, gz (deg/s): the true body rate of the attitude history
  // plus a constant bias and Gaussian noise per sample and axis.
  bool gyro = false;
  Eigen::Vector3d gyro_bias_dps = Eigen::Vector3d::Zero();
  double gyro_noise_dps = 0.0;
  // Quaternion columns qw, qx, qy, qz of the true attitude (R_ned<-body, w >= 0).
  bool quaternion = false;
};

struct SwingSpec {
  std::size_t sample_count = 3600;
  double sample_rate_hz = 10.0;
  EarthField earth;
  Rotation rotation;
  Attitude attitude;
  Eigen::Matrix3d soft_iron = Eigen::Matrix3d::Identity();  // S, body-fixed
  Eigen::Vector3d hard_iron = Eigen::Vector3d::Zero();      // h, body-fixed
  Dipole dipole;
  Noise noise;
  ReferenceColumn reference;
  bool accelerometer = true;  // fill ax, ay, az (and pitch, roll columns)
  HandHeld hand;
};

// What the log was made from, per sample and overall.
struct SwingTruth {
  std::vector<double> heading_deg;  // true heading in [0, 360)
  std::vector<double> pitch_deg;
  std::vector<double> roll_deg;
  std::vector<Eigen::Vector3d> body_rate_dps;  // true body rate, without gyro bias or noise
  std::vector<bool> outlier;        // sample replaced by an outlier
  Eigen::Vector3d earth_ned = Eigen::Vector3d::Zero();
  Eigen::Matrix3d soft_iron = Eigen::Matrix3d::Identity();
  Eigen::Vector3d hard_iron = Eigen::Vector3d::Zero();
  // The 3-D locus without noise or dipole: (m - h)^T (S S^T)^-1 (m - h) = |B|^2.
  double field_magnitude = 0.0;
  // The (mx, my) ellipse of a level sensor without dipole, canonical (rx >= ry).
  analysis::Ellipse horizontal_ellipse;
  double radius = 0.0;  // (rx + ry) / 2 of horizontal_ellipse: the unit of relative noise
};

struct SimulatedLog {
  SampleTable table;  // t, mx, my, mz, heading_ref (if enabled), pitch, roll, ax, ay, az, and gx..gz, qw..qz if asked
  SwingTruth truth;
};

enum class SimulationErrorKind { InvalidSpec };

struct SimulationError {
  SimulationErrorKind kind;
  std::string message;
};

// Simulates the swing, drawing noise, outliers and reference noise from rng.
// Returns the table and its truth, or InvalidSpec naming the offending option
// (zero samples, non-positive rate, |rate_modulation| >= 1, singular soft iron,
// fractions outside [0, 1], negative sigmas).
std::expected<SimulatedLog, SimulationError> simulate(const SwingSpec& spec, std::mt19937_64& rng);

// The same with a generator seeded from seed (same seed, same table).
std::expected<SimulatedLog, SimulationError> simulate(const SwingSpec& spec, std::uint64_t seed);

// R_body<-ned for ZYX Euler angles in degrees (see the frame notes above).
Eigen::Matrix3d body_from_ned(double heading_deg, double pitch_deg, double roll_deg);

// Body angular rate (p, q, r about the body x, y, z axes) of ZYX Euler angles
// and their rates: p = γ' − ψ' sinθ, q = θ' cosγ + ψ' sinγ cosθ,
// r = −θ' sinγ + ψ' cosγ cosθ. Angles in degrees, rates in any one unit.
Eigen::Vector3d body_rate(double pitch_deg, double roll_deg, double heading_rate, double pitch_rate,
                          double roll_rate);

// Earth field vector in NED: (H, 0, H tan(inclination)).
Eigen::Vector3d earth_field_ned(const EarthField& earth);

// Field of the lab-fixed dipole at the sensor for a given attitude, in NED.
Eigen::Vector3d dipole_field_ned(const Dipole& dipole, const Eigen::Matrix3d& body_from_ned);

// Canonical ellipse (rx >= ry, phi in (-pi/2, pi/2]) from any (c, rx, ry, phi).
analysis::Ellipse canonical_ellipse(const Eigen::Vector2d& center, double rx, double ry, double phi);

}  // namespace swinglab::simulation
