// Uniform-rotation reference: a straight line through the unwrapped heading.
#include "analysis/reference.hpp"

#include <algorithm>
#include <cmath>

namespace swinglab::analysis {
namespace {

// deg wrapped to [0, 360). Within [360, 720) one subtraction, exact (Sterbenz)
// and so equal to the std::fmod used outside (-360, 720).
double wrap_360(double deg) {
  double wrapped = deg;
  if (!(deg > -360.0 && deg < 720.0)) wrapped = std::fmod(deg, 360.0);
  else if (deg >= 360.0) wrapped = deg - 360.0;
  if (wrapped < 0.0) wrapped += 360.0;
  if (wrapped >= 360.0) wrapped -= 360.0;
  return wrapped + 0.0;
}

// The step between consecutive headings as std::remainder(step, 360), in
// [-180, 180]: within (-540, 540) one exact subtraction (Sterbenz) does it.
double half_turn_step(double step) {
  if (!(step > -540.0 && step < 540.0)) return std::remainder(step, 360.0);
  if (step > 180.0) return step - 360.0;
  if (step < -180.0) return -(-step - 360.0);  // -0 at -360, as std::remainder
  return step;
}

ReferenceError error(ReferenceErrorKind kind, std::string message) { return {kind, std::move(message)}; }

double time_at(std::span<const double> time_s, std::size_t i) {
  return time_s.empty() ? static_cast<double>(i) : time_s[i] - time_s[0];
}

}  // namespace

std::expected<UniformRotationEstimate, ReferenceError> estimate_uniform_rotation(
    std::span<const double> heading_deg, std::span<const double> time_s, RateMode mode) {
  const std::size_t n = heading_deg.size();
  if (n < 2) return std::unexpected(error(ReferenceErrorKind::TooFewSamples, "uniform rotation needs >= 2 samples"));
  if (!time_s.empty() && time_s.size() != n)
    return std::unexpected(error(ReferenceErrorKind::LengthMismatch,
                                 "time (" + std::to_string(time_s.size()) + ") and heading (" + std::to_string(n) +
                                     ") differ in length"));
  const auto finite = [](double v) { return std::isfinite(v); };
  if (!std::all_of(heading_deg.begin(), heading_deg.end(), finite) || !std::all_of(time_s.begin(), time_s.end(), finite))
    return std::unexpected(error(ReferenceErrorKind::NonFinite, "heading or time holds a NaN or infinite value"));

  // Unwrap: consecutive samples of a swing are far less than half a turn apart.
  std::vector<double> unwrapped(n);
  unwrapped[0] = heading_deg[0];
  for (std::size_t i = 1; i < n; ++i) {
    unwrapped[i] = unwrapped[i - 1] + half_turn_step(heading_deg[i] - heading_deg[i - 1]);
  }
  double mean_t = 0.0;
  double mean_h = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    mean_t += time_at(time_s, i);
    mean_h += unwrapped[i];
  }
  mean_t /= static_cast<double>(n);
  mean_h /= static_cast<double>(n);
  double stt = 0.0;
  double sth = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double dt = time_at(time_s, i) - mean_t;
    stt += dt * dt;
    sth += dt * (unwrapped[i] - mean_h);
  }
  if (!(stt > 0.0)) return std::unexpected(error(ReferenceErrorKind::NoProgress, "time does not advance over the log"));

  const double span_t = time_at(time_s, n - 1);
  const double duration = span_t * static_cast<double>(n) / static_cast<double>(n - 1);
  double rate = sth / stt;
  const double free_turns = std::abs(rate) * duration / 360.0;
  const double whole = std::round(free_turns);
  const bool near_whole = whole >= 1.0 && std::abs(free_turns - whole) <= kWholeTurnTolerance;
  UniformRotationEstimate est;
  if (mode == RateMode::WholeTurns || (mode == RateMode::Auto && near_whole)) {
    const double turns = std::max(whole, 1.0);
    rate = std::copysign(turns * 360.0 / duration, rate);
    est.whole_turns = true;
  }
  const double intercept = mean_h - rate * mean_t;
  double sq = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double r = unwrapped[i] - (intercept + rate * time_at(time_s, i));
    sq += r * r;
  }
  est.start_deg = wrap_360(intercept);
  est.rate_deg_per_s = rate;
  est.turns = std::abs(rate) * duration / 360.0;
  est.clockwise = rate >= 0.0;
  est.residual_rms_deg = std::sqrt(sq / static_cast<double>(n));
  return est;
}

std::vector<double> uniform_reference(const UniformRotationEstimate& estimate, std::span<const double> time_s,
                                      std::size_t count) {
  std::vector<double> out(count);
  for (std::size_t i = 0; i < count; ++i) {
    const double t = (time_s.empty() || i >= time_s.size()) ? static_cast<double>(i) : time_s[i] - time_s[0];
    out[i] = wrap_360(estimate.start_deg + estimate.rate_deg_per_s * t);
  }
  return out;
}

std::vector<double> shift_reference(std::span<const double> reference_deg, double zero_deg) {
  std::vector<double> out(reference_deg.size());
  std::transform(reference_deg.begin(), reference_deg.end(), out.begin(),
                 [&](double r) { return wrap_360(r + zero_deg); });
  return out;
}

std::string_view to_string(ReferenceSource source) {
  switch (source) {
    case ReferenceSource::Column: return "column";
    case ReferenceSource::UniformRotation: return "uniform_rotation";
  }
  return "unknown";
}

std::string_view to_string(RateMode mode) {
  switch (mode) {
    case RateMode::Auto: return "auto";
    case RateMode::Free: return "free";
    case RateMode::WholeTurns: return "whole_turns";
  }
  return "unknown";
}

}  // namespace swinglab::analysis
