// Where the reference heading of a swing comes from: a log column, the assumption
// of uniform rotation (angle linear in time), or a baseline run's zero.
#pragma once

#include <cstddef>
#include <expected>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace swinglab::analysis {

enum class ReferenceSource {
  Column,           // a heading column in the log (turntable angle, GNSS heading)
  UniformRotation,  // angle linear in time, fitted to the compensated heading
};

// How the rate of a uniform rotation is found. Free: least squares of the unwrapped
// compensated heading against time (slope and intercept). WholeTurns: the free
// estimate's turn count rounded to a whole number, the slope fixed to that many
// turns over the log (the paper's one-turn procedure) and only the start fitted;
// this keeps the semicircular deviation from leaking into the rate. Auto: WholeTurns
// when the free estimate is within kWholeTurnTolerance of a whole number >= 1.
enum class RateMode { Auto, Free, WholeTurns };

// A free estimate within this many turns of a whole number is taken as that many
// whole turns: real rotations rarely stop exactly, a 10% over- or undershoot
// (36 deg) is still one intended turn, and a 0.5-turn log is clearly not.
inline constexpr double kWholeTurnTolerance = 0.1;

struct UniformRotationEstimate {
  double start_deg = 0.0;         // reference heading at time[0], in [0, 360)
  double rate_deg_per_s = 0.0;    // signed: positive = clockwise (heading increasing)
  double turns = 0.0;             // |rate| * duration / 360
  bool clockwise = true;
  bool whole_turns = false;       // the rate was constrained to whole turns
  double residual_rms_deg = 0.0;  // RMS of unwrapped heading - fitted line
};

enum class ReferenceErrorKind {
  TooFewSamples,   // fewer than 2 samples
  LengthMismatch,  // time and heading differ in length
  NonFinite,       // a NaN or infinite value
  NoProgress,      // time does not advance (all times equal)
};

struct ReferenceError {
  ReferenceErrorKind kind;
  std::string message;
};

// Fits heading = start + rate * (t - t0) to the unwrapped compensated heading.
// time may be empty, then the sample index stands in (rate per sample). The log
// duration is taken as (t_last - t0) * N / (N - 1), i.e. the samples are assumed to
// be evenly spread over [t0, t0 + duration) without repeating the start angle.
// Returns the estimate, or TooFewSamples, LengthMismatch, NonFinite, NoProgress.
std::expected<UniformRotationEstimate, ReferenceError> estimate_uniform_rotation(
    std::span<const double> compensated_heading_deg, std::span<const double> time_s, RateMode mode = RateMode::Auto);

// The reference headings of a uniform rotation: start + rate * (t - t0), in
// [0, 360). time may be empty (sample index), as for the estimate.
std::vector<double> uniform_reference(const UniformRotationEstimate& estimate, std::span<const double> time_s,
                                      std::size_t count);

// Adds zero_deg to every heading and wraps to [0, 360): a reference whose zero
// comes from a baseline run.
std::vector<double> shift_reference(std::span<const double> reference_deg, double zero_deg);

std::string_view to_string(ReferenceSource source);
std::string_view to_string(RateMode mode);

}  // namespace swinglab::analysis
