// Per-log comparison of heading models against the reference heading: none,
// 2-D ellipse map, 3-D ellipsoid + tilt, ellipse map + A-E deviation correction,
// with a recommendation that makes a more complex model earn its place.
#pragma once

#include <array>
#include <cstddef>
#include <expected>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "analysis/tilt.hpp"
#include "core/sample_table.hpp"

namespace swinglab::analysis {

// In order of complexity (parameters fitted): 0, 5, 9, 5 + 5.
enum class HeadingModel { None, EllipseMap, EllipsoidTilt, EllipseMapSmith };
inline constexpr std::size_t kHeadingModelCount = 4;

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
// of the currently recommended one's: a 20 % gain is well outside the
// run-to-run scatter of a swing, and fewer parameters extrapolate better.
inline constexpr double kRequiredRmsRatio = 0.8;

enum class ComparisonErrorKind {
  MissingColumns,  // no mx/my or no heading_ref
  NonFinite,       // a NaN or infinite value in a used column
};

struct ComparisonError {
  ComparisonErrorKind kind;
  std::string message;
};

// Per-sample pitch and roll in degrees, as the caller's attitude policy chose
// them (the analysis does not choose where an attitude comes from).
struct TiltAngles {
  std::vector<double> pitch_deg;
  std::vector<double> roll_deg;
};

// Scores the four models on the log (the reference is a clockwise heading in
// degrees, column heading_ref). Models 1, 2 and 4 use (mx, my) as the 2-D
// pipeline does; model 3 needs mz and the attitude. The A-E terms are fitted
// and scored on the same samples (in-sample). Unavailable models carry their
// reason. Returns MissingColumns or NonFinite when no comparison is possible.
std::expected<ModelComparison, ComparisonError> compare_models(const SampleTable& table,
                                                               const std::optional<TiltAngles>& attitude);

// Fixed names: "none", "ellipse", "ellipsoid+tilt", "ellipse+A-E".
std::string_view heading_model_name(HeadingModel model);

}  // namespace swinglab::analysis
