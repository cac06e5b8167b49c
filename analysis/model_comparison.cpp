// Heading-model comparison: runs each model on one log and scores it against the reference.
#include "analysis/model_comparison.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>
#include <vector>

#include "analysis/compensation.hpp"
#include "analysis/deviation.hpp"
#include "analysis/ellipse_fit.hpp"
#include "analysis/ellipsoid_fit.hpp"

namespace swinglab::analysis {
namespace {

std::string fixed(double value, int decimals) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*f", decimals, value);
  return buffer;
}

bool finite(const std::vector<double>& values) {
  return std::all_of(values.begin(), values.end(), [](double v) { return std::isfinite(v); });
}

ModelScore score(HeadingModel model, const std::vector<double>& reference, const std::vector<double>& heading) {
  ModelScore out;
  out.model = model;
  const auto stats = deviation_stats(deviations_deg(reference, heading));
  if (!stats) {
    out.reason = stats.error().message;
    return out;
  }
  out.available = true;
  out.zero_offset_deg = stats->zero_offset_deg;
  out.rms_deg = stats->relative_rms_deg;
  out.max_abs_deg = stats->relative_max_deg;
  return out;
}

ModelScore unavailable(HeadingModel model, std::string reason) {
  ModelScore out;
  out.model = model;
  out.reason = std::move(reason);
  return out;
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
  }
  return "unknown";
}

std::expected<ModelComparison, ComparisonError> compare_models(const SampleTable& table,
                                                               const std::optional<TiltAngles>& attitude) {
  if (!table.has(Channel::mx) || !table.has(Channel::my) || !table.has(Channel::heading_ref)) {
    return std::unexpected(ComparisonError{ComparisonErrorKind::MissingColumns,
                                           "a model comparison needs mx, my and a heading_ref column"});
  }
  const std::vector<double>& reference = table[Channel::heading_ref];
  if (!finite(table[Channel::mx]) || !finite(table[Channel::my]) || !finite(reference)) {
    return std::unexpected(
        ComparisonError{ComparisonErrorKind::NonFinite, "mx, my or heading_ref holds a NaN or infinite value"});
  }
  const std::size_t n = table.size();
  Eigen::Matrix2Xd horizontal(2, static_cast<Eigen::Index>(n));
  for (std::size_t i = 0; i < n; ++i) {
    horizontal.col(static_cast<Eigen::Index>(i)) << table[Channel::mx][i], table[Channel::my][i];
  }

  ModelComparison out;
  out.scores[0] = score(HeadingModel::None, reference, headings_deg(horizontal));

  // (2) and (4): the 2-D ellipse map, then the A-E correction on top of it.
  const auto ellipse = fit_ellipse(horizontal);
  const auto map = ellipse ? make_compensation(ellipse->ellipse)
                           : std::expected<Compensation, CompensationError>(std::unexpected(
                                 CompensationError{CompensationErrorKind::DegenerateEllipse, ""}));
  if (!ellipse) {
    out.scores[1] = unavailable(HeadingModel::EllipseMap, "ellipse fit refused: " + ellipse.error().message);
    out.scores[3] = unavailable(HeadingModel::EllipseMapSmith, out.scores[1].reason);
  } else if (!map) {
    out.scores[1] = unavailable(HeadingModel::EllipseMap, "ellipse map refused: " + map.error().message);
    out.scores[3] = unavailable(HeadingModel::EllipseMapSmith, out.scores[1].reason);
  } else {
    const std::vector<double> mapped = headings_deg(compensate(*map, horizontal));
    out.scores[1] = score(HeadingModel::EllipseMap, reference, mapped);
    const auto smith = fit_smith(mapped, deviations_deg(reference, mapped));
    if (!smith) {
      out.scores[3] = unavailable(HeadingModel::EllipseMapSmith, "A-E fit refused: " + smith.error().message);
    } else {
      std::vector<double> corrected(mapped.size());
      for (std::size_t i = 0; i < mapped.size(); ++i) {
        corrected[i] = std::fmod(mapped[i] + smith_deviation(*smith, mapped[i]) + 360.0, 360.0);
      }
      out.scores[3] = score(HeadingModel::EllipseMapSmith, reference, corrected);
    }
  }

  // (3): the 3-D calibration, then tilt compensation.
  if (!table.has(Channel::mz)) {
    out.scores[2] = unavailable(HeadingModel::EllipsoidTilt, "the log has no mz column");
  } else if (!attitude) {
    out.scores[2] = unavailable(HeadingModel::EllipsoidTilt, "the log has no usable attitude (pitch/roll or accelerometer)");
  } else {
    Eigen::Matrix3Xd field(3, static_cast<Eigen::Index>(n));
    for (std::size_t i = 0; i < n; ++i) {
      field.col(static_cast<Eigen::Index>(i)) << table[Channel::mx][i], table[Channel::my][i], table[Channel::mz][i];
    }
    const auto fit = fit_ellipsoid(field);
    if (!fit) {
      out.scores[2] = unavailable(HeadingModel::EllipsoidTilt, "ellipsoid fit refused: " + fit.error().message);
    } else {
      const auto level =
          horizontal_components(apply_calibration(fit->calibration(), field), attitude->pitch_deg, attitude->roll_deg);
      out.scores[2] = level ? score(HeadingModel::EllipsoidTilt, reference, headings_deg(*level))
                            : unavailable(HeadingModel::EllipsoidTilt, level.error().message);
    }
  }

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
