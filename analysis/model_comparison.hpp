// Per-log comparison of heading models against the main result's reference:
// none, the 2-D ellipse map, 3-D ellipsoid + tilt, ellipse map + A-E deviation
// correction, with a recommendation that makes a more complex model earn its
// place. Every model is scored on the main result's horizontal field, samples
// and reference, so the comparison cannot contradict the result beside it.
#pragma once

#include <array>
#include <cstddef>
#include <expected>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "analysis/compensation.hpp"
#include "analysis/swing_analysis.hpp"

namespace swinglab::analysis {

// In the order the recommendation walks them (parameters fitted): 0, 5, 9,
// 5 + 5, and the A-E correction of the raw heading alone (5), which the result
// also reports (deviation.before.after_smith) and so is scored too.
enum class HeadingModel { None, EllipseMap, EllipsoidTilt, EllipseMapSmith, RawSmith };
inline constexpr std::size_t kHeadingModelCount = 5;

// Heading error (reference − model heading, wrapped) of one model over the log.
// rms and max are about the zero offset (the paper's relative error), so a
// constant misalignment of the reference does not decide the comparison.
struct ModelScore {
  HeadingModel model = HeadingModel::None;
  bool available = false;
  std::string reason;  // why the model is unavailable (fit refused, columns missing)
  double zero_offset_deg = 0.0;
  double rms_deg = 0.0;
  double max_abs_deg = 0.0;
};

struct ModelComparison {
  std::array<ModelScore, kHeadingModelCount> scores;  // indexed by HeadingModel
  HeadingModel recommended = HeadingModel::None;
  double expected_rms_deg = 0.0;  // the recommended model's rms: the residual to expect
  std::string recommendation;     // one sentence for the user
};

// A more complex model is recommended only when its rms is below this fraction
// of the currently recommended one's: a 15 % gain is outside the run-to-run
// scatter of a swing, and fewer parameters extrapolate better. The walk from the
// simplest model then never recommends one worse than 1 / 0.85 = 1.18 times the
// best score (every other score is at least 0.85 times the recommended one).
inline constexpr double kRequiredRmsRatio = 0.85;

// The 3-D model's heading per sample, or why it is not available; computed by
// the caller's chain (ellipsoid calibration, then levelling with its attitude).
struct EllipsoidTiltHeading {
  std::vector<double> heading_deg;  // empty: unavailable
  std::string reason;               // why, when unavailable
};

enum class ComparisonErrorKind {
  NoReference,  // the main result has no reference heading to score against
};

struct ComparisonError {
  ComparisonErrorKind kind;
  std::string message;
};

// Scores the models on the main result: none is its raw heading (before), the
// ellipse map its compensated heading (after), ellipse+A-E its compensated
// heading with its own A-E terms removed (after_smith, in-sample), all against
// its reference; ellipsoid+tilt is the given heading against the same
// reference. So the scores are the figures the result reports. Fails with
// NoReference when the result has no reference heading.
std::expected<ModelComparison, ComparisonError> compare_models(const SwingAnalysis& result,
                                                               const EllipsoidTiltHeading& ellipsoid_tilt);

// Fixed names: "none", "ellipse", "ellipsoid+tilt", "ellipse+A-E", "A-E".
std::string_view heading_model_name(HeadingModel model);

}  // namespace swinglab::analysis
