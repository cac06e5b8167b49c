// JSON documents of analysis results and errors (see the header for
// the field list). Field names here are the API: change them only with the docs.
#include "pipeline/result_document.hpp"
#include "pipeline/version.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <memory>
#include <numbers>
#include <stdexcept>
#include <utility>

#include <nlohmann/json.hpp>

#include "pipeline/enum_names.hpp"
#include "pipeline/json_fields.hpp"
#include "pipeline/parameters_table.hpp"
#include "pipeline/result_tables.hpp"
#include "storage/store.hpp"

namespace swinglab::pipeline {
namespace {

using json_fields::Meta;
using json_fields::Object;
using nlohmann::json;

constexpr double kDegPerRad = 180.0 / std::numbers::pi;

template <class T, class Build>
std::unique_ptr<const Object<T>> table(std::string name, std::string description, Build build, bool closed = true) {
  auto t = std::make_unique<Object<T>>(std::move(name), std::move(description), closed);
  build(*t);
  return t;
}

// Every name of an enum whose values run from 0 to count - 1.
template <class Enum, class Name>
std::vector<std::string> enum_names(std::size_t count, Name name) {
  std::vector<std::string> out;
  for (std::size_t i = 0; i < count; ++i) out.emplace_back(name(static_cast<Enum>(i)));
  return out;
}

// A document's warning: an analysis warning, or one about the document itself
// (unit_unknown).
struct DocumentWarning {
  std::string code;
  std::string message;
};

const Object<DocumentWarning>& warning_table() {
  // Open: a calibration_changed warning (pipeline/device_history) also carries
  // the figures of its comparison, the fields of a history item's "change".
  static const auto t = table<DocumentWarning>(
      "AnalysisWarning",
      "Something the figures do not show by themselves. A calibration_changed warning also carries the figures of "
      "the comparison with the device's reference swing (the fields of a device history item's change object)",
      [](Object<DocumentWarning>& o) {
        o.field("code", "Stable machine-readable code, e.g. partial_coverage, phi_undetermined, unit_unknown",
                &DocumentWarning::code)
            .field("message", "One sentence with the figures that raised it", &DocumentWarning::message);
      },
      false);
  return *t;
}

const Object<analysis::DeviationStats>& stats_table() { return deviation_stats_table(); }

const Object<analysis::SmithCoefficients>& smith_table() {
  static const auto t = table<analysis::SmithCoefficients>(
      "SmithCoefficients",
      "A-E of delta(psi) = A + B sin psi + C cos psi + D sin 2psi + E cos 2psi, degrees, psi the compass heading",
      [](auto& o) {
        using K = analysis::SmithCoefficients;
        smith_term_fields(o, SmithKeys::Lower);
        o.field("residual_rms_deg", "RMS of the error left after the A-E curve over the fitted samples",
                   &K::residual_rms_deg)
            .field("count", "Samples fitted", &K::count);
      });
  return *t;
}

const Object<analysis::DeviationCardRow>& card_row_table() {
  static const auto t = table<analysis::DeviationCardRow>(
      "DeviationCardRow", "One row of the deviation card (every 15 degrees)", [](auto& o) {
        o.field("heading_deg", "Compass heading", &analysis::DeviationCardRow::compass_heading_deg)
            .field("deviation_deg", "Add to the compass reading to get the reference heading",
                   &analysis::DeviationCardRow::deviation_deg);
      });
  return *t;
}

const Object<analysis::DeviationReport>& report_table() {
  static const auto t = table<analysis::DeviationReport>(
      "DeviationReport", "The heading error of one heading series against the reference", [](auto& o) {
        using R = analysis::DeviationReport;
        o.object("stats", "Error statistics", stats_table(), &R::stats)
            .object("coefficients", "A-E fitted to the error; null when the headings cover too little",
                    smith_table(), &R::smith)
            .object("card", "Deviation card from A-E (24 rows); null without A-E", card_row_table(), &R::card)
            .object("after_smith", "Statistics of the error left after subtracting the A-E curve; null without A-E",
                    stats_table(), &R::after_smith);
      });
  return *t;
}

const Object<analysis::SwingAnalysis>& deviation_table() {
  static const auto t = table<analysis::SwingAnalysis>(
      "Deviation", "Heading error before and after compensation", [](auto& o) {
        o.object("before", "Of the raw heading (before compensation)", report_table(), &analysis::SwingAnalysis::before)
            .object("after", "Of the compensated heading (after the ellipse map)", report_table(),
                    &analysis::SwingAnalysis::after);
      });
  return *t;
}

const Object<analysis::EllipseUncertainty>& sigma_table() {
  static const auto t = table<analysis::EllipseUncertainty>(
      "EllipseSigma", "1-sigma uncertainties of the ellipse parameters (field values in the document's unit)",
      [](auto& o) {
        using U = analysis::EllipseUncertainty;
        o.field("cx", "Of cx", &U::cx)
            .field("cy", "Of cy", &U::cy)
            .field("rx", "Of rx", &U::rx)
            .field("ry", "Of ry", &U::ry)
            .field("phi_rad", "Of phi, radians", &U::phi)
            .field("phi_deg", "Of phi, degrees", [](const U& s) { return s.phi * kDegPerRad; });
      });
  return *t;
}

const Object<analysis::EllipseFit>& fit_table() {
  static const auto t = table<analysis::EllipseFit>("FitQuality", "How well the ellipse fits", [](auto& o) {
    using F = analysis::EllipseFit;
    o.field("rms_residual", "RMS geometric distance of the inliers from the ellipse, in the document's unit",
            &F::rms_residual)
        .field("rms_residual_pct", "The same as % of the mean radius", &F::rms_residual_pct)
        .field("axis_ratio", "rx / ry (>= 1)", &F::axis_ratio)
        .field("phi_determined", "false when phi's uncertainty makes it meaningless (near-circular fit)",
               &F::phi_determined)
        .field("point_count", "Samples fitted", &F::point_count)
        .field("conic", "Conic coefficients a..f of a x^2 + b xy + c y^2 + d x + e y + f = 0 (4ac - b^2 = 1)",
               &F::conic)
        .field("predicted_heading_error_deg", "Heading error the fit's uncertainty predicts",
               &F::predicted_heading_error_deg)
        .field("outlier_count", "Samples the robust fit gave zero weight", [](const F& f) { return f.outliers.size(); })
        .field("outliers", "Their sample indices, ascending", &F::outliers);
  });
  return *t;
}

const Object<analysis::Coverage>& coverage_table() {
  static const auto t = table<analysis::Coverage>(
      "Coverage", "Which headings the samples cover, in sectors of the raw heading", [](auto& o) {
        using C = analysis::Coverage;
        o.field("sector_count", "Sectors of the turn", [](const C&) { return C::kSectorCount; })
            .field("sector_width_deg", "Width of a sector, degrees",
                   [](const C&) { return 360.0 / C::kSectorCount; })
            .field("samples_per_sector", "Samples in sector k, which spans [k w, (k + 1) w) degrees",
                   &C::samples_per_sector)
            .field("occupied_sectors", "Sectors with at least one sample", &C::occupied_sectors)
            .field("largest_gap_deg", "Widest empty arc between consecutive samples", &C::largest_gap_deg)
            .field("full_turn", "Every sector occupied", &C::full_turn);
      });
  return *t;
}

const Object<analysis::Compensation>& compensation_table() {
  static const auto t = table<analysis::Compensation>(
      "Compensation", "The map from raw to compensated field: compensated = matrix (raw - center)", [](auto& o) {
        using C = analysis::Compensation;
        o.field("center", "Hard-iron centre [x, y], in the document's unit",
                [](const C& c) { return std::array<double, 2>{c.center.x(), c.center.y()}; })
            .field("matrix", "Soft-iron matrix, rows [[m00, m01], [m10, m11]]",
                   [](const C& c) {
                     const Eigen::Matrix2d& m = c.matrix;
                     return std::array<std::array<double, 2>, 2>{
                         {std::array<double, 2>{m(0, 0), m(0, 1)}, std::array<double, 2>{m(1, 0), m(1, 1)}}};
                   })
            .field("radius", "Radius of the compensated circle, in the document's unit", &C::radius);
      });
  return *t;
}

const Object<analysis::UniformRotationEstimate>& uniform_table() {
  static const auto t = table<analysis::UniformRotationEstimate>(
      "UniformRotation", "The uniform rotation fitted as the reference heading", [](auto& o) {
        using U = analysis::UniformRotationEstimate;
        o.field("start_deg", "Reference heading at the first sample, [0, 360)", &U::start_deg)
            .field("rate_deg_per_s", "Signed rate: positive is clockwise", &U::rate_deg_per_s)
            .field("turns", "Turns over the log", &U::turns)
            .field("clockwise", "Direction", &U::clockwise)
            .field("whole_turns", "The rate was constrained to whole turns", &U::whole_turns)
            .field("residual_rms_deg", "RMS of the unwrapped heading about the fitted line", &U::residual_rms_deg);
      });
  return *t;
}

const Object<analysis::ReferenceInfo>& reference_table() {
  static const auto t = table<analysis::ReferenceInfo>(
      "Reference", "Where the reference heading came from", [](auto& o) {
        using R = analysis::ReferenceInfo;
        o.field("source", "column (a heading column in the log) or uniform_rotation (fitted in time)",
                [](const R& r) { return analysis::to_string(r.source); },
                Meta{.values = {std::string(analysis::to_string(analysis::ReferenceSource::Column)),
                                std::string(analysis::to_string(analysis::ReferenceSource::UniformRotation))}})
            .field("baseline_zero_applied", "The parameters' baseline_zero_deg was added", &R::baseline_zero_applied)
            .field("zero_deg", "Offset added to the relative reference, degrees", &R::zero_deg)
            .object("uniform", "The fitted rotation; null for a column reference", uniform_table(), &R::uniform);
      });
  return *t;
}

const Object<analysis::ModelScore>& model_score_table() {
  static const auto t = table<analysis::ModelScore>(
      "ModelScore", "Heading error of one heading model against the reference column", [](auto& o) {
        using S = analysis::ModelScore;
        o.field("model", "The heading model", [](const S& s) { return analysis::heading_model_name(s.model); },
                Meta{.values = enum_names<analysis::HeadingModel>(analysis::kHeadingModelCount,
                                                                  analysis::heading_model_name)})
            .field("available", "The model could be evaluated on this log", &S::available)
            .field("reason", "Why not, when unavailable (else empty)", &S::reason)
            .field("zero_offset_deg", "Circular mean of the error", &S::zero_offset_deg)
            .field("rms_deg", "RMS of the error after the zero offset", &S::rms_deg)
            .field("max_abs_deg", "Largest |error| after the zero offset", &S::max_abs_deg);
      });
  return *t;
}

const Object<ResultContext>& model_comparison_table() {
  static const auto t = table<ResultContext>(
      "ModelComparison",
      "Heading error of each model against the log's reference column, with the recommended one; "
      "available false (with reason) when the log has no reference column or the analysis refused it",
      [](auto& o) {
        using C = ResultContext;
        const auto scored = [](const C& c) { return c.model_comparison.has_value(); };
        o.field("available", "Models were scored", scored)
            .field("reason", "Why not (only when available is false)",
                   [](const C& c) {
                     return c.model_comparison ? std::nullopt : std::optional<std::string>(c.model_comparison_unavailable);
                   },
                   Meta{.optional = true})
            .field("recommended", "The recommended model (only when available)",
                   [](const C& c) {
                     return c.model_comparison ? std::optional<std::string>(std::string(
                                                     analysis::heading_model_name(c.model_comparison->recommended)))
                                               : std::nullopt;
                   },
                   Meta{.values = enum_names<analysis::HeadingModel>(analysis::kHeadingModelCount,
                                                                     analysis::heading_model_name),
                        .optional = true})
            .field("recommendation", "One sentence for the user (only when available)",
                   [](const C& c) {
                     return c.model_comparison ? std::optional<std::string>(c.model_comparison->recommendation)
                                               : std::nullopt;
                   },
                   Meta{.optional = true})
            .field("expected_rms_deg", "The recommended model's RMS: the residual to expect (only when available)",
                   [](const C& c) {
                     return c.model_comparison ? std::optional<double>(c.model_comparison->expected_rms_deg)
                                               : std::nullopt;
                   },
                   Meta{.optional = true})
            .object("scores", "One per model (only when available)", model_score_table(),
                    [](const C& c) {
                      return c.model_comparison ? std::optional<std::vector<analysis::ModelScore>>(std::in_place,
                                                      c.model_comparison->scores.begin(), c.model_comparison->scores.end())
                                                : std::nullopt;
                    },
                    Meta{.optional = true});
      });
  return *t;
}

const Object<ResultContext>& horizontal_table() {
  static const auto t = table<ResultContext>(
      "Horizontal", "Where the horizontal (mx, my) the analysis ran on came from", [](auto& o) {
        using C = ResultContext;
        o.field("source",
                "sensor_xy (a level log), tilt_compensated (projected with pitch and roll) or "
                "ellipsoid_tilt_compensated (ellipsoid calibration, then levelling)",
                &C::horizontal_source)
            .field("attitude", "Where pitch and roll came from (pitch_roll_columns, quaternion_columns, gyro_accelerometer, "
                   "accelerometer: the attitude parameter's values); null when unused",
                   [](const C& c) {
                     return c.attitude_source.empty() ? std::nullopt : std::optional<std::string>(c.attitude_source);
                   })
            .field("chain", "2d, or 3d (ellipsoid calibration, then levelling)", &C::chain,
                   Meta{.values = {"2d", "3d"}})
            .field("vertical_hard_iron",
                   "Offset in mz (field unit) estimated with the ellipse of a tilting level turn and removed before "
                   "levelling; null when not significant or when the 3-D chain ran",
                   [](const C& c) {
                     return c.vertical_hard_iron ? std::optional<double>(c.vertical_hard_iron->hz) : std::nullopt;
                   })
            .field("vertical_hard_iron_sigma", "1-sigma uncertainty of vertical_hard_iron",
                   [](const C& c) {
                     return c.vertical_hard_iron ? std::optional<double>(c.vertical_hard_iron->sigma) : std::nullopt;
                   })
            .field("warnings", "What the projection noticed", &C::input_warnings);
      });
  return *t;
}

// The fields every stored result starts with, refused or not.
const Object<ResultContext>& header_table() {
  static const auto t = table<ResultContext>("ResultHeader", "What produced a result", [](auto& o) {
    using C = ResultContext;
    o.field("analysis_version", "Version of the analysis that produced the result (changes when its figures or "
                                "field names change; see CHANGELOG.md)",
            [](const C&) { return analysis::kAnalysisVersion; }, Meta{.example = json(std::string(analysis::kAnalysisVersion))})
        .field("software_version", "swinglab version that produced the result", [](const C&) { return software_version(); })
        .object("parameters", "The analysis parameters the result was computed with", analysis_parameters_table(),
                &C::parameters)
        .field("parameters_key", "Canonical compact JSON of the parameters (the key the result is stored under)",
               [](const C& c) { return parameters_key(c.parameters); })
        .field("log_id", "The analysed log; null for a file analysed outside the archive", &C::log_id)
        .field("unit",
               "Field unit of every field value (centre, radii, residuals, series): T, mT, uT, nT, G, mG, counts; "
               "absent, with a unit_unknown warning, when the log names none",
               [](const C& c) { return c.unit.empty() ? std::nullopt : std::optional<std::string>(c.unit); },
               Meta{.optional = true, .example = json("uT")})
        .object("horizontal", "Where (mx, my) came from", horizontal_table(), [](const C& c) -> const C& { return c; });
  });
  return *t;
}

const Object<analysis::AnalysisError>& error_table() {
  static const auto t = table<analysis::AnalysisError>("AnalysisError", "Why the analysis refused the log",
                                                       [](auto& o) {
    o.field("kind", "Stable code, e.g. too_few_points, collinear, static_sensor",
            [](const analysis::AnalysisError& e) { return analysis::to_string(e.kind); })
        .field("message", "What is wrong, with the figures", &analysis::AnalysisError::message);
  });
  return *t;
}

// What one "ok" document is written from.
struct Document {
  const analysis::SwingAnalysis& result;
  Eigen::Ref<const Eigen::Matrix2Xd> points;
  std::span<const double> time_s;
  const ResultContext& context;
  std::size_t max_points;
  std::vector<std::size_t> indices;  // the decimated samples of the series
  Eigen::Matrix2Xd compensated;
};

// The series are written to the precision the data has, not to the 17 digits
// of a double (nearly half of a full document's bytes), each value rounded to a
// number of decimals, 10^decimals being the scale below:
// - angles to 1e-4 deg (0.36"), a hundredth of the finest heading resolution
//   a magnetometer compass reports (0.01 deg);
// - field values below a millionth of the series' own spread (the RMS distance
//   from its mean, about the radius of the turn): a magnetometer's noise is a
//   thousandth of it, so three more digits than the noise remain;
// - time to 1 ns, the finest clock of any log format.
constexpr double kAngleScale = 1e4;
constexpr double kTimeScale = 1e9;
constexpr double kFieldQuantumOfSpread = 1e-6;
// Powers of ten up to 10^22 are exact doubles; a series finer than 1e-15 of a
// unit is kept as it is.
constexpr int kMaxDecimals = 15;
// Beyond 2^53 a double is already an integer: nothing to round.
constexpr double kExactIntegerLimit = 9007199254740992.0;

// value rounded to the decimals of scale (10^decimals): the quotient of two
// exact integers, so it is the double nearest to that decimal and is written
// as it. Scale 0 keeps the value.
double rounded(double value, double scale) {
  const double scaled = value * scale;
  if (scale == 0.0 || !(std::abs(scaled) < kExactIntegerLimit)) return value;
  return std::round(scaled) / scale + 0.0;  // + 0.0: no "-0"
}

// The scale (10^decimals) for the field points (x, y), from their spread about
// their mean; 0 (keep as they are) for a constant series.
double field_scale(const std::vector<double>& x, const std::vector<double>& y) {
  if (x.empty()) return 0.0;
  const double n = static_cast<double>(x.size());
  double mx = 0.0, my = 0.0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    mx += x[i];
    my += y[i];
  }
  mx /= n;
  my /= n;
  double squares = 0.0;
  for (std::size_t i = 0; i < x.size(); ++i) squares += (x[i] - mx) * (x[i] - mx) + (y[i] - my) * (y[i] - my);
  const double spread = std::sqrt(squares / n);
  if (!(spread > 0.0) || !std::isfinite(spread)) return 0.0;
  const int decimals = static_cast<int>(std::ceil(-std::log10(spread * kFieldQuantumOfSpread)));
  return std::pow(10.0, std::clamp(decimals, 0, kMaxDecimals));
}

// The series picked at indices, rounded to scale; an empty series (absent
// channel) stays empty.
std::vector<double> pick(std::span<const double> values, const std::vector<std::size_t>& indices, double scale) {
  std::vector<double> out;
  if (values.empty()) return out;
  out.reserve(indices.size());
  for (std::size_t i : indices) out.push_back(rounded(values[i], scale));
  return out;
}

// Headings rounded to kAngleScale stay in [0, 360) and deviations in
// (-180, 180]: a value that rounds onto the open end wraps.
std::vector<double> pick_headings(std::span<const double> values, const std::vector<std::size_t>& indices) {
  std::vector<double> out = pick(values, indices, kAngleScale);
  for (double& v : out) v = v >= 360.0 ? v - 360.0 : v;
  return out;
}

std::vector<double> pick_deviations(std::span<const double> values, const std::vector<std::size_t>& indices) {
  std::vector<double> out = pick(values, indices, kAngleScale);
  for (double& v : out) v = v <= -180.0 ? v + 360.0 : v;
  return out;
}

struct Plane {
  std::vector<double> x, y;
};

// The points picked at indices, rounded to the decimals their spread calls for.
Plane plane_pick(const Eigen::Ref<const Eigen::Matrix2Xd>& points, const std::vector<std::size_t>& indices) {
  Plane plane;
  plane.x.reserve(indices.size());
  plane.y.reserve(indices.size());
  for (std::size_t i : indices) {
    plane.x.push_back(points(0, static_cast<Eigen::Index>(i)));
    plane.y.push_back(points(1, static_cast<Eigen::Index>(i)));
  }
  const double scale = field_scale(plane.x, plane.y);
  for (std::size_t k = 0; k < indices.size(); ++k) {
    plane.x[k] = rounded(plane.x[k], scale);
    plane.y[k] = rounded(plane.y[k], scale);
  }
  return plane;
}

const Object<Plane>& plane_table() {
  static const auto t = table<Plane>("SeriesPoints", "Field points, in the document's unit", [](auto& o) {
    o.field("x", "x of each picked sample", &Plane::x).field("y", "y of each picked sample", &Plane::y);
  });
  return *t;
}

const Object<Document>& series_table() {
  static const auto t = table<Document>(
      "AnalysisSeries",
      "Per-sample series, decimated evenly to at most max_points samples (first and last kept); every array "
      "has one value per picked sample (headings and deviations in degrees; an absent channel gives an empty array). "
      "Values are rounded to the precision the data has: angles to 1e-4 deg, field values to the decimal below a "
      "millionth of the series' spread about its mean, time to 1 ns",
      [](auto& o) {
        using D = Document;
        o.field("max_points", "Most samples picked", &D::max_points)
            .field("sample_count", "Samples in the log", [](const D& d) { return static_cast<std::size_t>(d.points.cols()); })
            .field("index", "Sample index of each picked sample", &D::indices)
            .field("t", "Time of each picked sample, seconds (to 1 ns); null when the log has no time column",
                   [](const D& d) {
                     return d.time_s.empty() ? std::nullopt
                                             : std::optional<std::vector<double>>(pick(d.time_s, d.indices, kTimeScale));
                   })
            .object("raw", "The (mx, my) the analysis ran on", plane_table(),
                    [](const D& d) { return plane_pick(d.points, d.indices); })
            .object("compensated", "After the compensation map", plane_table(),
                    [](const D& d) { return plane_pick(d.compensated, d.indices); })
            .field("raw_heading_deg", "Heading of the raw field, [0, 360)",
                   [](const D& d) { return pick_headings(d.result.raw_heading_deg, d.indices); })
            .field("compensated_heading_deg", "Heading of the compensated field, [0, 360)",
                   [](const D& d) { return pick_headings(d.result.compensated_heading_deg, d.indices); })
            .field("reference_heading_deg", "Reference heading, [0, 360)",
                   [](const D& d) { return pick_headings(d.result.reference_heading_deg, d.indices); })
            .field("deviation_raw_deg", "Reference - raw heading, (-180, 180]",
                   [](const D& d) { return pick_deviations(d.result.deviation_raw_deg, d.indices); })
            .field("deviation_compensated_deg", "Reference - compensated heading, (-180, 180]",
                   [](const D& d) { return pick_deviations(d.result.deviation_compensated_deg, d.indices); })
            .field("outlier", "Per picked sample: the fit gave it zero weight", [](const D& d) {
              std::vector<bool> out;
              for (std::size_t i : d.indices) {
                out.push_back(std::binary_search(d.result.fit.outliers.begin(), d.result.fit.outliers.end(), i));
              }
              return out;
            });
      });
  return *t;
}

std::vector<DocumentWarning> document_warnings(const Document& d) {
  std::vector<DocumentWarning> out;
  for (const analysis::Warning& warning : d.result.warnings) {
    out.push_back({std::string(analysis::to_string(warning.code)), warning.message});
  }
  if (d.context.unit.empty()) {
    out.push_back({"unit_unknown",
                   "the log names no field unit: field values (centre, radii, residuals, series) are in the log's own, "
                   "unknown units; set the log's unit and reprocess it"});
  }
  return out;
}

const Object<Document>& result_table() {
  static const auto t = table<Document>(
      "AnalysisResult",
      "The result document of an analysis (status ok). Angles carry their unit in the name (_deg, _rad); field "
      "values are in `unit`",
      [](auto& o) {
        using D = Document;
        o.field("status", "ok", [](const D&) { return std::string_view("ok"); }, Meta{.values = {"ok"}})
            .merge(header_table(), [](const D& d) -> const ResultContext& { return d.context; })
            .field("sample_count", "Samples analysed", [](const D& d) { return static_cast<std::size_t>(d.points.cols()); })
            .object("ellipse", "The fitted ellipse", ellipse_table(),
                    [](const D& d) { return FittedEllipse{d.result.fit.ellipse, d.result.fit.sigma}; })
            .object("fit", "Fit quality", fit_table(), [](const D& d) -> const auto& { return d.result.fit; })
            .object("coverage", "Heading coverage", coverage_table(),
                    [](const D& d) -> const auto& { return d.result.fit.coverage; })
            .object("compensation", "The compensation map", compensation_table(),
                    [](const D& d) -> const auto& { return d.result.compensation; })
            .field("axes",
                   "Axes the heading used: FORWARD,RIGHT of the sensor's x and y (e.g. x,y), or FORWARD,RIGHT,DOWN "
                   "of its three axes for a sensor on its side (e.g. x,-z,y)",
                   [](const D& d) { return axes_text(d.context.parameters); })
            .object("reference", "The reference heading", reference_table(),
                    [](const D& d) -> const auto& { return d.result.reference; })
            .object("deviation", "Heading error before and after compensation", deviation_table(),
                    [](const D& d) -> const auto& { return d.result; })
            .object("warnings", "What the figures do not show by themselves", warning_table(), document_warnings)
            .object("model_comparison", "Heading models scored against the reference column",
                    model_comparison_table(), [](const D& d) -> const ResultContext& { return d.context; })
            .object("series", "Per-sample series (served only with include=series)", series_table(),
                    [](const D& d) -> const D& { return d; }, Meta{.optional = true});
      });
  return *t;
}

struct Refusal {
  const analysis::AnalysisError& error;
  const ResultContext& context;
};

const Object<Refusal>& refused_table() {
  static const auto t = table<Refusal>(
      "RefusedResult", "The stored form of a refused analysis (bad data, not retried); served as a 422 problem",
      [](auto& o) {
        o.field("status", "refused", [](const Refusal&) { return std::string_view("refused"); },
                Meta{.values = {"refused"}})
            .merge(header_table(), [](const Refusal& r) -> const ResultContext& { return r.context; })
            .object("error", "Why", error_table(), [](const Refusal& r) -> const auto& { return r.error; });
      });
  return *t;
}

void require_length(std::size_t actual, std::size_t expected, const char* what) {
  if (actual != 0 && actual != expected) {
    throw std::invalid_argument(std::string("analysis_result_text: ") + what + " has " + std::to_string(actual) +
                                " values for " + std::to_string(expected) + " samples");
  }
}

}  // namespace

const json_fields::Object<analysis::DeviationStats>& deviation_stats_table() {
  static const auto t = table<analysis::DeviationStats>(
      "DeviationStats", "Heading error (reference - heading) statistics, in degrees", [](auto& o) {
        using S = analysis::DeviationStats;
        o.field("zero_offset_deg", "Circular mean of the error", &S::zero_offset_deg)
            .field("relative_max_deg", "Largest |error - zero offset|: the variation around the mean",
                   &S::relative_max_deg)
            .field("relative_rms_deg", "RMS of error - zero offset", &S::relative_rms_deg)
            .field("absolute_max_deg", "Largest |error|", &S::absolute_max_deg)
            .field("absolute_rms_deg", "RMS of the error", &S::absolute_rms_deg)
            .field("count", "Samples counted", &S::count);
      });
  return *t;
}

void smith_term_fields(Object<analysis::SmithCoefficients>& object, SmithKeys keys) {
  struct Term {
    char letter;
    std::string_view meaning;  // as a description starts: capitalised
    double analysis::SmithCoefficients::* member;
  };
  using K = analysis::SmithCoefficients;
  static constexpr Term kTerms[] = {
      {'A', "Constant (index) error", &K::a},
      {'B', "sin psi term (hard iron fore-aft)", &K::b},
      {'C', "cos psi term (hard iron athwartships)", &K::c},
      {'D', "sin 2psi term (soft iron)", &K::d},
      {'E', "cos 2psi term (soft iron)", &K::e},
  };
  const auto lower = [](char c) { return static_cast<char>(std::tolower(static_cast<unsigned char>(c))); };
  for (const Term& term : kTerms) {
    if (keys == SmithKeys::Upper) {
      object.field(std::string(1, term.letter), term.meaning, term.member);
      continue;
    }
    // "A: constant (index) error, deg": the meaning runs on after the letter.
    std::string meaning(term.meaning);
    meaning[0] = lower(meaning[0]);
    object.field(std::string(1, lower(term.letter)), std::string(1, term.letter) + ": " + meaning + ", deg",
                 term.member);
  }
}

std::vector<std::string> disturbance_names() {
  return names_of(analysis::kDisturbances, [](analysis::Disturbance d) { return analysis::to_string(d); });
}

const json_fields::Object<FittedEllipse>& ellipse_table() {
  static const auto t = table<FittedEllipse>(
      "Ellipse", "The ellipse fitted to (mx, my), field values in the document's unit", [](auto& o) {
        using F = FittedEllipse;
        o.field("cx", "Centre x (hard iron)", [](const F& f) { return f.ellipse.center.x(); })
            .field("cy", "Centre y (hard iron)", [](const F& f) { return f.ellipse.center.y(); })
            .field("rx", "Semi-major axis", [](const F& f) { return f.ellipse.rx; })
            .field("ry", "Semi-minor axis", [](const F& f) { return f.ellipse.ry; })
            .field("phi_rad", "Rotation of the major axis from x, radians (meaningless when phi_determined is false)",
                   [](const F& f) { return f.ellipse.phi; })
            .field("phi_deg", "The same rotation in degrees", [](const F& f) { return f.ellipse.phi * kDegPerRad; })
            .object("sigma", "1-sigma uncertainties", sigma_table(), [](const F& f) -> const auto& { return f.sigma; });
      });
  return *t;
}

std::vector<std::size_t> decimation_indices(std::size_t count, std::size_t max_points) {
  std::vector<std::size_t> out;
  if (count == 0 || max_points == 0) return out;
  if (count <= max_points) {
    out.resize(count);
    for (std::size_t i = 0; i < count; ++i) out[i] = i;
    return out;
  }
  if (max_points == 1) return {0};
  out.reserve(max_points);
  // Integer arithmetic: index k maps to round(k (count-1) / (max_points-1)), exact
  // at both ends and strictly increasing because count > max_points.
  const std::size_t span = count - 1;
  const std::size_t steps = max_points - 1;
  for (std::size_t k = 0; k < max_points; ++k) out.push_back((k * span + steps / 2) / steps);
  return out;
}

std::string analysis_result_text(const analysis::SwingAnalysis& result, Eigen::Ref<const Eigen::Matrix2Xd> points,
                                 std::span<const double> time_s, const ResultContext& context,
                                 std::size_t max_series_points) {
  const std::size_t n = static_cast<std::size_t>(points.cols());
  require_length(result.raw_heading_deg.size(), n, "raw_heading_deg");
  require_length(result.compensated_heading_deg.size(), n, "compensated_heading_deg");
  require_length(result.reference_heading_deg.size(), n, "reference_heading_deg");
  require_length(result.deviation_raw_deg.size(), n, "deviation_raw_deg");
  require_length(result.deviation_compensated_deg.size(), n, "deviation_compensated_deg");
  require_length(time_s.size(), n, "time_s");

  const Document document{result, points, time_s, context, max_series_points,
                          decimation_indices(n, max_series_points),
                          analysis::compensate(result.compensation, points)};
  return result_table().write(document).dump();
}

std::string analysis_error_text(const analysis::AnalysisError& error) { return error_table().write(error).dump(); }

std::string refused_result_text(const analysis::AnalysisError& error, const ResultContext& context) {
  return refused_table().write(Refusal{error, context}).dump();
}

namespace {

const Object<ResultStamp>& stamp_table() {
  static const auto t = table<ResultStamp>("ResultStamp", "What a served or printed result adds to a stored result",
                                           [](auto& o) {
    o.field("analysis_version", "Version of the analysis that produced the result", &ResultStamp::analysis_version)
        .field("analysed_at", "When the result was computed and saved (UTC)", &ResultStamp::analysed_at,
               Meta{.format = "date-time", .example = json("2026-12-01T08:30:00.000Z")})
        .field("stale", "true when an older analysis version produced the result (reprocess to update)",
               &ResultStamp::stale)
        .field("current_analysis_version", "The analysis version of the swinglab that serves or prints the result",
               [](const ResultStamp&) { return analysis::kAnalysisVersion; });
  });
  return *t;
}

}  // namespace

ResultStamp fresh_stamp(std::chrono::system_clock::time_point analysed_at) {
  return {std::string(analysis::kAnalysisVersion), storage::format_timestamp(analysed_at), false};
}

std::expected<std::string, std::string> stamped_result_text(std::string_view document, const ResultStamp& stamp,
                                                            bool series) {
  json doc = json::parse(document, nullptr, false);
  if (doc.is_discarded() || !doc.is_object()) return std::unexpected(std::string("result is not a JSON object"));
  if (!series) doc.erase("series");
  doc.update(stamp_table().write(stamp));
  return doc.dump(-1, ' ', false, json::error_handler_t::replace);
}

std::string result_stamp_schema_text() { return stamp_table().schema().dump(); }

std::string result_schemas_text() {
  json components = json::object();
  result_table().collect(components);
  // A request names only the parameters it changes: the same fields, none required.
  json request = components.at("AnalysisParameters");
  request.erase("required");
  request["description"] = "Analysis parameters of a request: every field optional (absent: the default)";
  components["AnalysisParametersRequest"] = std::move(request);
  return components.dump();
}

std::expected<ResultStatus, std::string> read_result_status(std::string_view result_text) {
  const json doc = json::parse(result_text, nullptr, false);
  if (doc.is_discarded() || !doc.is_object()) return std::unexpected(std::string("stored result is not a JSON object"));
  const auto status = doc.find("status");
  if (status == doc.end() || !status->is_string()) {
    return std::unexpected(std::string("stored result has no \"status\""));
  }
  ResultStatus out;
  if (*status == "ok") return out;
  if (*status != "refused") return std::unexpected("stored result has unknown status " + status->dump());
  const auto error = doc.find("error");
  if (error == doc.end() || !error->is_object() || !error->contains("kind") || !error->contains("message") ||
      !error->at("kind").is_string() || !error->at("message").is_string()) {
    return std::unexpected(std::string("refused result has no {kind, message} error"));
  }
  out.refused = true;
  out.error_kind = error->at("kind").get<std::string>();
  out.error_message = error->at("message").get<std::string>();
  return out;
}

}  // namespace swinglab::pipeline
