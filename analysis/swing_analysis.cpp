// One log's pipeline: fit -> compensate -> headings -> reference -> deviation.
#include "analysis/swing_analysis.hpp"
#include "analysis/internal.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <utility>

namespace swinglab::analysis {
namespace {

using internal::all_finite;

// Points further from the ellipse than this, as % of the radius (RMS), are more
// than sensor noise: Table 1's runs fit to well under 1%, so 2% means outliers,
// a moving platform or a disturbance the ellipse model does not describe.
constexpr double kLargeFitResidualPct = 2.0;

// The paper's body-fixed cases stay within +-1 deg after compensation; a variation
// three times that is taken as a disturbance the ellipse map cannot undo
// (lab-fixed or strong soft iron), which A-E may still correct.
constexpr double kLargeCompensatedResidualDeg = 3.0;

// A uniform-rotation line that misses the compensated heading by more than this
// (RMS) means the rotation was not uniform or the heading is badly distorted, so
// the reference it gives is doubtful.
constexpr double kNonUniformResidualDeg = 5.0;

// printf-style message text (libstdc++ 12 has no <format>).
template <typename... Args>
std::string text(const char* pattern, Args... args) {
  const int size = std::snprintf(nullptr, 0, pattern, args...);
  std::string out(static_cast<std::size_t>(std::max(size, 0)), '\0');
  std::snprintf(out.data(), out.size() + 1, pattern, args...);
  return out;
}

AnalysisError error(AnalysisErrorKind kind, std::string message) { return {kind, std::move(message)}; }

AnalysisErrorKind from_fit(FitErrorKind kind) {
  switch (kind) {
    case FitErrorKind::TooFewPoints: return AnalysisErrorKind::TooFewPoints;
    case FitErrorKind::NonFinite: return AnalysisErrorKind::NonFinite;
    case FitErrorKind::DegenerateSpread: return AnalysisErrorKind::DegenerateSpread;
    case FitErrorKind::Collinear: return AnalysisErrorKind::Collinear;
    case FitErrorKind::NotAnEllipse: return AnalysisErrorKind::NotAnEllipse;
    case FitErrorKind::InsufficientCoverage: return AnalysisErrorKind::InsufficientCoverage;
  }
  return AnalysisErrorKind::NotAnEllipse;
}

// `scratch` holds the A-E corrected deviation while its statistics are taken; one
// buffer of N serves the raw and the compensated report.
DeviationReport deviation_report(std::span<const double> heading_deg, std::span<const double> deviation_deg,
                                 std::vector<double>& scratch) {
  DeviationReport report;
  // The deviation vector is non-empty and finite here (checked inputs, wrapped differences).
  report.stats = deviation_stats(deviation_deg).value();
  scratch.resize(deviation_deg.size());
  auto smith = fit_smith_corrected(heading_deg, deviation_deg, scratch);
  if (!smith) return report;
  report.after_smith = deviation_stats(scratch).value();
  report.card = deviation_card(*smith);
  report.smith = *smith;
  return report;
}

}  // namespace

std::expected<SwingAnalysis, AnalysisError> analyze_swing(Eigen::Ref<const Eigen::Matrix2Xd> points,
                                                          const SwingOptions& options) {
  const std::size_t n = static_cast<std::size_t>(points.cols());
  if (!options.time_s.empty() && options.time_s.size() != n)
    return std::unexpected(error(AnalysisErrorKind::LengthMismatch,
                                 text("time has %zu values for %zu samples", options.time_s.size(), n)));
  if (!options.reference_deg.empty() && options.reference_deg.size() != n)
    return std::unexpected(error(AnalysisErrorKind::LengthMismatch,
                                 text("reference has %zu values for %zu samples", options.reference_deg.size(), n)));
  auto convention = validate(options.convention);
  if (!convention) return std::unexpected(error(AnalysisErrorKind::InvalidOption, convention.error().message));
  if (options.baseline_zero_deg && !std::isfinite(*options.baseline_zero_deg))
    return std::unexpected(error(AnalysisErrorKind::InvalidOption, "baseline zero must be finite"));

  auto fit = fit_ellipse(points);
  if (!fit) return std::unexpected(error(from_fit(fit.error().kind), fit.error().message));
  auto compensation = make_compensation(fit->ellipse);
  if (!compensation) return std::unexpected(error(AnalysisErrorKind::NotAnEllipse, compensation.error().message));

  SwingAnalysis out;
  out.fit = std::move(*fit);
  out.compensation = *compensation;
  out.convention = *convention;
  out.raw_heading_deg = headings_deg(points, out.convention);
  out.compensated_heading_deg = compensated_headings_deg(out.compensation, points, out.convention);

  const bool use_column = options.reference_mode == ReferenceMode::Column ||
                          (options.reference_mode == ReferenceMode::Auto && !options.reference_deg.empty());
  ReferenceInfo& ref = out.reference;
  if (use_column) {
    if (options.reference_deg.empty())
      return std::unexpected(error(AnalysisErrorKind::MissingReference, "reference mode 'column' but the log has no reference column"));
    if (!all_finite(options.reference_deg))
      return std::unexpected(error(AnalysisErrorKind::BadReference, "reference column holds a NaN or infinite value"));
    ref.source = ReferenceSource::Column;
    ref.zero_deg = options.baseline_zero_deg.value_or(0.0);
    out.reference_heading_deg = shift_reference(options.reference_deg, ref.zero_deg);
  } else {
    auto estimate = estimate_uniform_rotation(out.compensated_heading_deg, options.time_s, options.rate_mode);
    if (!estimate) return std::unexpected(error(AnalysisErrorKind::BadReference, estimate.error().message));
    ref.source = ReferenceSource::UniformRotation;
    UniformRotationEstimate line = *estimate;
    if (options.baseline_zero_deg) line.start_deg = *options.baseline_zero_deg;
    ref.zero_deg = line.start_deg;
    ref.uniform = *estimate;
    out.reference_heading_deg = uniform_reference(line, options.time_s, n);
    if (options.time_s.empty())
      out.warnings.push_back({WarningCode::TimeMissing,
                              "no time column: uniform rotation assumed over the sample index"});
    if (!options.baseline_zero_deg)
      out.warnings.push_back({WarningCode::ReferenceFromCompensatedHeading,
                              "uniform-rotation reference fitted to this run's compensated heading: its zero offset "
                              "is zero by construction; give a baseline zero for the paper's procedure"});
    if (estimate->residual_rms_deg > kNonUniformResidualDeg)
      out.warnings.push_back(
          {WarningCode::NonUniformRotation,
           text("calibration only: no reference. The uniform-rotation line misses the heading by %.2f deg RMS "
                "(> %.1f): the turn was not uniform, so no A-E or deviation card is drawn from this assumed "
                "reference; the calibration and its fit residual stand. Log a "
                "reference heading (turntable angle, GNSS or a gyro) for the deviation",
                estimate->residual_rms_deg, kNonUniformResidualDeg)});
  }
  const bool reference_assumed_wrong = ref.uniform && ref.uniform->residual_rms_deg > kNonUniformResidualDeg;
  ref.baseline_zero_applied = options.baseline_zero_deg.has_value();

  out.deviation_raw_deg = deviations_deg(out.reference_heading_deg, out.raw_heading_deg);
  out.deviation_compensated_deg = deviations_deg(out.reference_heading_deg, out.compensated_heading_deg);
  std::vector<double> scratch;
  out.before = deviation_report(out.raw_heading_deg, out.deviation_raw_deg, scratch);
  out.after = deviation_report(out.compensated_heading_deg, out.deviation_compensated_deg, scratch);
  if (reference_assumed_wrong) {
    // A-E fitted to a reference that is not the heading only describes how
    // the hand turned, not the compass: withheld rather than shown as deviation.
    for (DeviationReport* report : {&out.before, &out.after}) {
      report->smith.reset();
      report->card.reset();
      report->after_smith.reset();
    }
  }

  const Coverage& coverage = out.fit.coverage;
  if (!coverage.full_turn)
    out.warnings.push_back({WarningCode::PartialCoverage,
                            text("samples cover %d of %d 10-deg sectors, largest gap %.1f deg",
                                        coverage.occupied_sectors, Coverage::kSectorCount, coverage.largest_gap_deg)});
  if (!out.fit.phi_determined)
    out.warnings.push_back({WarningCode::PhiUndetermined,
                            text("near-circular fit (axis ratio %.4f): phi = %.3f rad +- %.3f is not determined",
                                        out.fit.axis_ratio, out.fit.ellipse.phi, out.fit.sigma.phi)});
  if (out.fit.rms_residual_pct > kLargeFitResidualPct)
    out.warnings.push_back({WarningCode::LargeFitResidual,
                            text("points scatter %.2f%% of the radius from the ellipse (> %.1f%%)",
                                        out.fit.rms_residual_pct, kLargeFitResidualPct)});
  if (out.after.stats.relative_max_deg > kLargeCompensatedResidualDeg && !reference_assumed_wrong)
    out.warnings.push_back(
        {WarningCode::LargeResidualAfterCompensation,
         text("compensated heading still varies by up to %.2f deg around its mean (> %.1f): a disturbance "
                     "that is not body-fixed or strong soft iron; see the A-E correction",
                     out.after.stats.relative_max_deg, kLargeCompensatedResidualDeg)});
  if (!out.after.smith && !reference_assumed_wrong)
    out.warnings.push_back({WarningCode::SmithUndetermined,
                            "headings cover too little of the turn to fit the A-E deviation model"});
  return out;
}

double baseline_zero_deg(const SwingAnalysis& baseline) {
  return wrap_180(baseline.reference.zero_deg - baseline.after.stats.zero_offset_deg);
}

std::string_view to_string(WarningCode code) {
  switch (code) {
    case WarningCode::PartialCoverage: return "partial_coverage";
    case WarningCode::PhiUndetermined: return "phi_undetermined";
    case WarningCode::TimeMissing: return "time_missing";
    case WarningCode::LargeFitResidual: return "large_fit_residual";
    case WarningCode::LargeResidualAfterCompensation: return "large_residual_after_compensation";
    case WarningCode::SmithUndetermined: return "smith_undetermined";
    case WarningCode::NonUniformRotation: return "non_uniform_rotation";
    case WarningCode::ReferenceFromCompensatedHeading: return "reference_from_compensated_heading";
  }
  return "unknown";
}

std::string_view to_string(AnalysisErrorKind kind) {
  switch (kind) {
    case AnalysisErrorKind::TooFewPoints: return "too_few_points";
    case AnalysisErrorKind::NonFinite: return "non_finite";
    case AnalysisErrorKind::DegenerateSpread: return "degenerate_spread";
    case AnalysisErrorKind::Collinear: return "collinear";
    case AnalysisErrorKind::NotAnEllipse: return "not_an_ellipse";
    case AnalysisErrorKind::InsufficientCoverage: return "insufficient_coverage";
    case AnalysisErrorKind::LengthMismatch: return "length_mismatch";
    case AnalysisErrorKind::InvalidOption: return "invalid_option";
    case AnalysisErrorKind::MissingReference: return "missing_reference";
    case AnalysisErrorKind::BadReference: return "bad_reference";
    case AnalysisErrorKind::StaticSensor: return "static_sensor";
    case AnalysisErrorKind::ThreeDimensional: return "three_dimensional";
    case AnalysisErrorKind::TiltCorruptedByAcceleration: return "tilt_corrupted_by_acceleration";
    case AnalysisErrorKind::TurnAxisNotZ: return "turn_axis_not_z";
    case AnalysisErrorKind::AccelerometerAxesMismatch: return "accelerometer_axes_mismatch";
  }
  return "unknown";
}

std::string_view to_string(ReferenceMode mode) {
  switch (mode) {
    case ReferenceMode::Auto: return "auto";
    case ReferenceMode::Column: return "column";
    case ReferenceMode::UniformRotation: return "uniform_rotation";
  }
  return "unknown";
}

}  // namespace swinglab::analysis
