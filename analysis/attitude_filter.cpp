// Attitude from a quaternion, from gyro + accelerometer (forward-backward
// Mahony filter) and from the accelerometer alone (static samples, smoothed).
#include "analysis/attitude_filter.hpp"
#include "analysis/internal.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <tuple>
#include <utility>

#include <Eigen/Geometry>

namespace swinglab::analysis {
namespace {

using internal::fixed;
using internal::all_finite;

constexpr double kDegPerRad = 180.0 / std::numbers::pi;

// A quaternion column set whose norm departs from 1 by more than this share is
// not a unit attitude quaternion (loggers print 6+ digits, so |q| is 1 to 1e-5;
// a tenth is a wrong column or a scaled integer format).
constexpr double kUnitQuaternionTolerance = 0.1;

// Mahony proportional gain (1/s): the accelerometer pulls the attitude in with a
// 5 s time constant, so a hand's accelerations at 1 Hz and above are attenuated
// by 2π·1 Hz·5 s ≈ 30 while gyro noise and residual bias drift get no time to grow.
constexpr double kMahonyKp = 0.2;
// Mahony integral gain (1/s²): Kp²/4 makes the attitude-and-bias loop critically
// damped (natural period about 60 s), so the bias settles within a few tens of
// seconds of a log without ringing.
constexpr double kMahonyKi = kMahonyKp * kMahonyKp / 4.0;

// Leading samples whose rate stays below this are taken as static for the
// initial gyro bias: MEMS gyro biases are a few deg/s at most, a hand turning a
// sensor rotates it at tens of deg/s.
constexpr double kStaticRateDps = 3.0;
// A static lead-in shorter than this averages too little gyro noise to be a
// better bias start than zero (the integral term then finds it).
constexpr double kMinStaticLeadS = 0.5;

// The Gaussian smoothing window is cut at this many sigmas (weights below 1 %).
constexpr double kSmoothingCutSigmas = 3.0;

TiltError error(TiltErrorKind kind, std::string message) { return TiltError{kind, std::move(message)}; }

// Checks the time column against n samples: finite, never backwards, spanning time.
std::expected<void, TiltError> check_time(std::span<const double> time_s, std::size_t n) {
  if (time_s.size() != n) {
    return std::unexpected(error(TiltErrorKind::NoTime, "the attitude filter needs the time of every sample (t "
                                                        "column)"));
  }
  if (!all_finite(time_s)) return std::unexpected(error(TiltErrorKind::NoTime, "a time value is NaN or infinite"));
  if (std::adjacent_find(time_s.begin(), time_s.end(), [](double a, double b) { return b < a; }) != time_s.end()) {
    return std::unexpected(error(TiltErrorKind::NoTime, "time runs backwards in the log"));
  }
  if (!(time_s.back() > time_s.front())) {
    return std::unexpected(error(TiltErrorKind::NoTime, "every sample has the same time"));
  }
  return {};
}

std::expected<void, TiltError> check_vector(const VectorColumns& v, std::size_t n, const char* what) {
  if (v.x.size() != n || v.y.size() != n || v.z.size() != n) {
    return std::unexpected(error(TiltErrorKind::LengthMismatch, std::string(what) + " columns differ in length"));
  }
  if (!all_finite(v.x) || !all_finite(v.y) || !all_finite(v.z)) {
    return std::unexpected(error(TiltErrorKind::NonFinite, std::string("a ") + what + " sample is NaN or infinite"));
  }
  return {};
}

Eigen::Vector3d at(const VectorColumns& v, std::size_t i) { return {v.x[i], v.y[i], v.z[i]}; }

// Pitch and roll (degrees) of R_ned<-body.
std::pair<double, double> pitch_roll(const Eigen::Quaterniond& q) {
  const double pitch = std::asin(std::clamp(2.0 * (q.w() * q.y() - q.x() * q.z()), -1.0, 1.0));
  const double roll = std::atan2(2.0 * (q.w() * q.x() + q.y() * q.z()), 1.0 - 2.0 * (q.x() * q.x() + q.y() * q.y()));
  return {pitch * kDegPerRad, roll * kDegPerRad};
}

// Attitude (zero heading) whose specific force is the unit vector f; level for
// a zero reading (free fall or a dropped sample has no direction).
Eigen::Quaterniond from_specific_force(const Eigen::Vector3d& f) {
  if (f.isZero(0.0)) return Eigen::Quaterniond::Identity();
  const double pitch = std::asin(std::clamp(f(0), -1.0, 1.0));
  const double roll = std::atan2(-f(1), -f(2));
  return Eigen::Quaterniond(Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                            Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()));
}

// The accelerometer's specific force in g, with which samples are static and
// which are left out.
struct AccelDirections {
  std::vector<Eigen::Vector3d> force;  // g
  std::vector<bool> used;              // within kAccelRejectToleranceG of 1 g
  std::vector<bool> moving;            // beyond kStaticAccelToleranceG
  std::size_t accelerating = 0;        // beyond kStaticAccelToleranceG
  std::size_t rejected = 0;            // beyond kAccelRejectToleranceG
  double max_deviation_g = 0.0;
};

std::expected<AccelDirections, TiltError> accel_directions(const VectorColumns& accel) {
  const std::expected<AccelScale, TiltError> scale = accelerometer_scale(accel.x, accel.y, accel.z);
  if (!scale) return std::unexpected(scale.error());
  AccelDirections out;
  const std::size_t n = accel.x.size();
  out.force.resize(n);
  out.used.resize(n, false);
  out.moving.resize(n, false);
  for (std::size_t i = 0; i < n; ++i) {
    out.force[i] = at(accel, i) / scale->per_g;
    const double norm = out.force[i].norm();
    const double deviation = std::abs(norm - 1.0);
    out.max_deviation_g = std::max(out.max_deviation_g, deviation);
    out.used[i] = norm > 0.0 && deviation <= kAccelRejectToleranceG;
    out.moving[i] = deviation > kStaticAccelToleranceG;
    if (out.moving[i]) ++out.accelerating;
    if (!out.used[i]) ++out.rejected;
  }
  return out;
}

std::string accelerating_warning(const AccelDirections& directions, std::size_t n, const std::string& carried_by) {
  if (directions.accelerating == 0) return {};
  return std::to_string(directions.accelerating) + " of " + std::to_string(n) +
         " samples depart from 1 g by more than " + fixed(kStaticAccelToleranceG, 2) + " g (up to " +
         fixed(directions.max_deviation_g, 2) + " g): the sensor was accelerating; " +
         std::to_string(directions.rejected) + " beyond " + fixed(kAccelRejectToleranceG, 2) +
         " g were left out, " + carried_by;
}

// Initial gyro bias (deg/s): the mean rate over the leading samples that are
// static by both sensors, when they last kMinStaticLeadS; zero otherwise.
Eigen::Vector3d initial_bias(std::span<const double> time_s, const VectorColumns& gyro,
                             const AccelDirections& directions) {
  std::size_t end = 0;
  auto is_static = [&](std::size_t i) {
    return std::abs(directions.force[i].norm() - 1.0) <= kStaticAccelToleranceG && at(gyro, i).norm() < kStaticRateDps;
  };
  while (end < time_s.size() && is_static(end)) ++end;
  if (end == 0 || time_s[end - 1] - time_s[0] < kMinStaticLeadS) return Eigen::Vector3d::Zero();
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < end; ++i) sum += at(gyro, i);
  return sum / static_cast<double>(end);
}

// One Mahony pass over the samples in time order (+1) or reversed (−1).
struct FilterState {
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();  // R_ned<-body
  Eigen::Vector3d bias_dps = Eigen::Vector3d::Zero();
};

struct FilterInputs {
  std::span<const double> time_s;
  const VectorColumns& gyro_dps;
  const AccelDirections& accel;
};

// Mahony (2008) eq. 47 with the body rate of the gyro: the correction
// e = f × â turns the estimated specific force â = R_body<-ned·(0, 0, −1)
// toward the measured direction a; the integral of Ki·e absorbs the gyro bias.
// In reverse time the body rate changes sign while the correction does not.
// Writes each sample's attitude to out and returns the end state.
FilterState mahony_pass(const FilterInputs& in, FilterState state, int direction,
                        std::vector<Eigen::Quaterniond>& out) {
  const std::size_t n = in.time_s.size();
  Eigen::Vector3d integral = Eigen::Vector3d::Zero();  // rad/s
  const Eigen::Vector3d down_force(0.0, 0.0, -1.0);
  for (std::size_t step = 0; step < n; ++step) {
    const std::size_t i = direction > 0 ? step : n - 1 - step;
    if (step > 0) {
      const std::size_t prev = direction > 0 ? i - 1 : i + 1;
      const double dt = std::abs(in.time_s[i] - in.time_s[prev]);
      Eigen::Vector3d correction = Eigen::Vector3d::Zero();
      if (in.accel.used[prev]) {
        // The specific force as measured, not normalised: e is then linear in
        // the hand's horizontal acceleration, which averages out, where a / |a|
        // would multiply it by the vertical one and leave a steady tilt.
        const Eigen::Vector3d estimated = state.q.conjugate() * down_force;
        const Eigen::Vector3d e = in.accel.force[prev].cross(estimated);
        integral += kMahonyKi * e * dt;
        correction = kMahonyKp * e + integral;
      } else {
        correction = integral;
      }
      // Trapezoidal body rate over the step, bias removed, in rad/s.
      const Eigen::Vector3d rate = 0.5 * (at(in.gyro_dps, i) + at(in.gyro_dps, prev)) - state.bias_dps;
      const Eigen::Vector3d omega = static_cast<double>(direction) * rate / kDegPerRad + correction;
      const double angle = omega.norm() * dt;
      if (angle > 0.0) {
        state.q = (state.q * Eigen::Quaterniond(Eigen::AngleAxisd(angle, omega.normalized()))).normalized();
      }
    }
    out[i] = state.q;
  }
  // The integral term rotates the estimate as a bias of −integral would (deg/s,
  // in the pass's own time sense).
  state.bias_dps -= static_cast<double>(direction) * integral * kDegPerRad;
  return state;
}

}  // namespace

std::expected<AttitudeEstimate, TiltError> attitude_from_quaternion(const QuaternionColumns& q) {
  const std::size_t n = q.w.size();
  if (n == 0) return std::unexpected(error(TiltErrorKind::Empty, "no quaternion samples"));
  if (q.x.size() != n || q.y.size() != n || q.z.size() != n) {
    return std::unexpected(error(TiltErrorKind::LengthMismatch, "qw, qx, qy and qz differ in length"));
  }
  if (!all_finite(q.w) || !all_finite(q.x) || !all_finite(q.y) || !all_finite(q.z)) {
    return std::unexpected(error(TiltErrorKind::NonFinite, "a quaternion sample is NaN or infinite"));
  }
  AttitudeEstimate out;
  out.pitch_deg.resize(n);
  out.roll_deg.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    Eigen::Quaterniond sample(q.w[i], q.x[i], q.y[i], q.z[i]);
    const double norm = sample.norm();
    if (!(std::abs(norm - 1.0) <= kUnitQuaternionTolerance)) {
      return std::unexpected(error(TiltErrorKind::NotUnitQuaternion,
                                   "quaternion of sample " + std::to_string(i) + " has norm " + fixed(norm, 3) +
                                       ", not 1: the columns are not a unit attitude quaternion"));
    }
    std::tie(out.pitch_deg[i], out.roll_deg[i]) = pitch_roll(sample.normalized());
  }
  return out;
}

std::expected<AttitudeEstimate, TiltError> fuse_gyro_accelerometer(std::span<const double> time_s,
                                                                   const VectorColumns& gyro_dps,
                                                                   const VectorColumns& accel) {
  std::expected<AccelDirections, TiltError> directions = accel_directions(accel);
  if (!directions) return std::unexpected(directions.error());
  const std::size_t n = accel.x.size();
  if (auto valid = check_vector(gyro_dps, n, "gyro"); !valid) return std::unexpected(valid.error());
  if (auto valid = check_time(time_s, n); !valid) return std::unexpected(valid.error());

  const FilterInputs in{time_s, gyro_dps, *directions};
  FilterState start;
  start.bias_dps = initial_bias(time_s, gyro_dps, *directions);
  const auto first_used = std::find(directions->used.begin(), directions->used.end(), true);
  if (first_used != directions->used.end()) {
    start.q = from_specific_force(
        directions->force[static_cast<std::size_t>(first_used - directions->used.begin())].normalized());
  }
  std::vector<Eigen::Quaterniond> forward(n), backward(n);
  // Forward to converge, backward from its end state, forward again from the
  // backward pass's start: both kept passes begin converged.
  const FilterState converged = mahony_pass(in, start, +1, forward);
  const FilterState back_end = mahony_pass(in, converged, -1, backward);
  const FilterState end = mahony_pass(in, back_end, +1, forward);

  AttitudeEstimate out;
  out.pitch_deg.resize(n);
  out.roll_deg.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    // The forward pass lags the truth and the backward pass leads it: their mean
    // cancels the lag to first order.
    Eigen::Quaterniond b = backward[i];
    if (forward[i].dot(b) < 0.0) b.coeffs() = -b.coeffs();
    const Eigen::Quaterniond mean(Eigen::Vector4d(forward[i].coeffs() + b.coeffs()).normalized());
    std::tie(out.pitch_deg[i], out.roll_deg[i]) = pitch_roll(mean);
  }
  out.accelerating_samples = directions->accelerating;
  out.rejected_samples = directions->rejected;
  out.gyro_bias_dps = end.bias_dps;
  out.warning = accelerating_warning(*directions, n, "the gyro carried the attitude through them");
  return out;
}

std::expected<AttitudeEstimate, TiltError> smoothed_accelerometer_tilt(std::span<const double> time_s,
                                                                       const VectorColumns& accel) {
  std::expected<AccelDirections, TiltError> directions = accel_directions(accel);
  if (!directions) return std::unexpected(directions.error());
  const std::size_t n = accel.x.size();
  if (auto valid = check_time(time_s, n); !valid) return std::unexpected(valid.error());

  AttitudeEstimate out;
  out.pitch_deg.resize(n);
  out.roll_deg.resize(n);
  const double reach = kSmoothingCutSigmas * kAccelSmoothingSigmaS;
  std::size_t lo = 0;
  std::size_t hi = 0;
  for (std::size_t i = 0; i < n; ++i) {
    while (time_s[lo] < time_s[i] - reach) ++lo;
    while (hi < n && time_s[hi] <= time_s[i] + reach) ++hi;
    // Where no sample nearby was accelerating the sensor was static and its own
    // reading is the best tilt: averaging would only blur a fast tilt.
    const bool quiet = std::none_of(directions->moving.begin() + static_cast<std::ptrdiff_t>(lo),
                                    directions->moving.begin() + static_cast<std::ptrdiff_t>(hi),
                                    [](bool moving) { return moving; });
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (std::size_t j = lo; j < hi && !quiet; ++j) {
      if (!directions->used[j]) continue;
      const double u = (time_s[j] - time_s[i]) / kAccelSmoothingSigmaS;
      // The force as measured (see mahony_pass): its average is linear in the hand's acceleration.
      sum += std::exp(-0.5 * u * u) * directions->force[j];
    }
    const Eigen::Vector3d own = directions->force[i];
    const Eigen::Vector3d f = sum.norm() > 0.0 ? Eigen::Vector3d(sum.normalized())
                              : own.norm() > 0.0 ? Eigen::Vector3d(own.normalized())
                                                 : Eigen::Vector3d::Zero();
    const Eigen::Quaterniond q = from_specific_force(f);
    std::tie(out.pitch_deg[i], out.roll_deg[i]) = pitch_roll(q);
  }
  out.accelerating_samples = directions->accelerating;
  out.rejected_samples = directions->rejected;
  out.warning = accelerating_warning(*directions, n, "the samples around them carried the tilt");
  return out;
}

}  // namespace swinglab::analysis
