// The whole analysis of one rotation log: ellipse fit, compensation, headings,
// reference, deviation before and after compensation, and warnings. Pure.
#pragma once

#include <cstddef>
#include <expected>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "analysis/compensation.hpp"
#include "analysis/deviation.hpp"
#include "analysis/ellipse_fit.hpp"
#include "analysis/reference.hpp"

namespace swinglab::analysis {

// Bump whenever the same input would give a different SwingAnalysis: stored
// results are keyed by it.
inline constexpr std::string_view kAnalysisVersion = "2";

enum class ReferenceMode {
  Auto,             // the column when one is given, else uniform rotation
  Column,           // the column; AnalysisError MissingReference without one
  UniformRotation,  // uniform rotation even when a column is given
};

struct SwingOptions {
  std::span<const double> time_s;         // empty: the sample index stands in
  std::span<const double> reference_deg;  // empty: no reference column
  ReferenceMode reference_mode = ReferenceMode::Auto;
  RateMode rate_mode = RateMode::Auto;
  AxisConvention convention;
  // The paper's procedure: the zero of a baseline run (baseline_zero_deg() of its
  // analysis) replaces this run's own zero. With a column the reference becomes
  // column + zero; with uniform rotation, zero + rate * (t - t0) (the run is taken
  // to start from the same turntable mark as the baseline).
  std::optional<double> baseline_zero_deg;
};

enum class WarningCode {
  PartialCoverage,         // the samples do not cover every 10-degree sector
  PhiUndetermined,         // near-circular: the ellipse rotation means nothing
  TimeMissing,             // uniform rotation reference on the sample index
  LargeFitResidual,        // the points scatter far from the ellipse
  LargeResidualAfterCompensation,  // heading error the ellipse map cannot explain
  SmithUndetermined,       // A-E could not be fitted (too little heading spread)
  NonUniformRotation,      // the uniform-rotation line leaves a large residual
  ReferenceFromCompensatedHeading,  // uniform reference: its zero is this run's own
};

struct Warning {
  WarningCode code;
  std::string message;  // with the figures that raised it
};

// Deviation of one heading series (raw or compensated) against the reference.
struct DeviationReport {
  DeviationStats stats;
  std::optional<SmithCoefficients> smith;  // absent when A-E is undetermined
  std::optional<DeviationCard> card;       // present with smith
  // Deviation left after subtracting the A-E model (the "corrected" heading),
  // present with smith.
  std::optional<DeviationStats> after_smith;
};

struct ReferenceInfo {
  ReferenceSource source = ReferenceSource::Column;
  bool baseline_zero_applied = false;
  // The offset added to the relative reference (column: 0, or the baseline zero;
  // uniform: the fitted start, or the baseline zero).
  double zero_deg = 0.0;
  std::optional<UniformRotationEstimate> uniform;  // present for UniformRotation
};

struct SwingAnalysis {
  EllipseFit fit;
  Compensation compensation;
  AxisConvention convention;
  ReferenceInfo reference;
  // Per sample, all in degrees: headings in [0, 360), deviations in (-180, 180].
  std::vector<double> raw_heading_deg;
  std::vector<double> compensated_heading_deg;
  std::vector<double> reference_heading_deg;
  std::vector<double> deviation_raw_deg;          // reference - raw heading
  std::vector<double> deviation_compensated_deg;  // reference - compensated heading
  DeviationReport before;  // raw heading
  DeviationReport after;   // compensated heading
  std::vector<Warning> warnings;
};

enum class AnalysisErrorKind {
  // The fit's kinds, one to one (FitErrorKind).
  TooFewPoints,
  NonFinite,
  DegenerateSpread,
  Collinear,
  NotAnEllipse,
  InsufficientCoverage,
  // The analysis' own.
  LengthMismatch,    // time or reference column length differs from the points
  InvalidOption,     // e.g. an axis convention that is not a signed permutation
  MissingReference,  // ReferenceMode::Column without a column
  BadReference,      // the reference or time column holds non-finite values or time stands still
  // Causes named by the pipeline when the fit refuses (analysis of the whole log).
  StaticSensor,                 // the field barely changes: the sensor did not turn
  ThreeDimensional,             // the field covers the sphere but no attitude levels it
  TiltCorruptedByAcceleration,  // accelerometer tilt taken in motion scatters the levelled field
  TurnAxisNotZ,                 // the field turns about the sensor's x or y axis: a sensor on its side
  AccelerometerAxesMismatch,    // the dip varies with attitude: the accelerometer is in other axes
};

struct AnalysisError {
  AnalysisErrorKind kind;
  std::string message;
};

// Analyses one log's horizontal field points (2xN: mx; my). Returns the full
// result (never NaN), or an AnalysisError: the fit's kinds when no ellipse is
// determined, LengthMismatch, InvalidOption, MissingReference or BadReference.
// Partial coverage, an undetermined phi or A-E, and large residuals are warnings.
std::expected<SwingAnalysis, AnalysisError> analyze_swing(Eigen::Ref<const Eigen::Matrix2Xd> points,
                                                          const SwingOptions& options = {});

// The zero this run defines for the others of its session: the offset that, added
// to its relative reference, makes its mean compensated deviation zero
// (reference.zero_deg - after.stats.zero_offset_deg, wrapped to (-180, 180]).
double baseline_zero_deg(const SwingAnalysis& baseline);

// Stable snake_case names for JSON and messages.
std::string_view to_string(WarningCode code);
std::string_view to_string(AnalysisErrorKind kind);
std::string_view to_string(ReferenceMode mode);

}  // namespace swinglab::analysis
