// Heading-model comparison: scores each model of one log against the main result's reference.
#include "analysis/model_comparison.hpp"
#include "analysis/internal.hpp"

#include <cstdio>

#include "analysis/deviation.hpp"

namespace swinglab::analysis {
namespace {

using internal::fixed;

ModelScore from_stats(HeadingModel model, const DeviationStats& stats) {
  ModelScore out;
  out.model = model;
  out.available = true;
  out.zero_offset_deg = stats.zero_offset_deg;
  out.rms_deg = stats.relative_rms_deg;
  out.max_abs_deg = stats.relative_max_deg;
  return out;
}

ModelScore unavailable(HeadingModel model, std::string reason) {
  ModelScore out;
  out.model = model;
  out.reason = std::move(reason);
  return out;
}

ModelScore ellipsoid_score(const SwingAnalysis& result, const EllipsoidTiltHeading& heading) {
  if (heading.heading_deg.empty()) return unavailable(HeadingModel::EllipsoidTilt, heading.reason);
  if (heading.heading_deg.size() != result.reference_heading_deg.size()) {
    return unavailable(HeadingModel::EllipsoidTilt, "ellipsoid+tilt heading does not cover the result's samples");
  }
  const auto stats = deviation_stats(deviations_deg(result.reference_heading_deg, heading.heading_deg));
  if (!stats) return unavailable(HeadingModel::EllipsoidTilt, stats.error().message);
  return from_stats(HeadingModel::EllipsoidTilt, *stats);
}

}  // namespace

std::string_view heading_model_name(HeadingModel model) {
  switch (model) {
    case HeadingModel::None:
      return "none";
    case HeadingModel::EllipseMap:
      return "ellipse";
    case HeadingModel::EllipsoidTilt:
      return "ellipsoid+tilt";
    case HeadingModel::EllipseMapSmith:
      return "ellipse+A-E";
    case HeadingModel::RawSmith:
      return "A-E";
  }
  return "unknown";
}

std::expected<ModelComparison, ComparisonError> compare_models(const SwingAnalysis& result,
                                                               const EllipsoidTiltHeading& ellipsoid_tilt) {
  if (result.reference_heading_deg.empty()) {
    return std::unexpected(
        ComparisonError{ComparisonErrorKind::NoReference, "the result has no reference heading to score the models against"});
  }
  ModelComparison out;
  out.scores[0] = from_stats(HeadingModel::None, result.before.stats);
  out.scores[1] = from_stats(HeadingModel::EllipseMap, result.after.stats);
  out.scores[2] = ellipsoid_score(result, ellipsoid_tilt);
  out.scores[3] = result.after.after_smith
                      ? from_stats(HeadingModel::EllipseMapSmith, *result.after.after_smith)
                      : unavailable(HeadingModel::EllipseMapSmith, "headings cover too little of the turn for A-E");
  out.scores[4] = result.before.after_smith
                      ? from_stats(HeadingModel::RawSmith, *result.before.after_smith)
                      : unavailable(HeadingModel::RawSmith, "headings cover too little of the turn for A-E");

  // Walk the models from simplest to most complex; each must earn its place.
  const ModelScore* best = &out.scores[0];
  for (const ModelScore& candidate : out.scores) {
    if (candidate.available && (!best->available || candidate.rms_deg < kRequiredRmsRatio * best->rms_deg)) {
      best = &candidate;
    }
  }
  out.recommended = best->model;
  out.expected_rms_deg = best->rms_deg;
  out.recommendation = "use " + std::string(heading_model_name(best->model)) + ": expect " +
                       fixed(best->rms_deg, 2) + " deg RMS (max " + fixed(best->max_abs_deg, 2) +
                       " deg) heading error about a zero offset of " + fixed(best->zero_offset_deg, 2) +
                       " deg; more complex models must cut the RMS by " +
                       fixed(100.0 * (1.0 - kRequiredRmsRatio), 0) + " %";
  return out;
}

}  // namespace swinglab::analysis
