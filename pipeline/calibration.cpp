// Ellipsoid calibration of a stored log rendered in the format fleet tooling asks for.
#include "pipeline/calibration.hpp"

#include <nlohmann/json.hpp>

#include <array>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "analysis/calibration_export.hpp"
#include "analysis/ellipsoid_fit.hpp"
#include "pipeline/json_fields.hpp"

namespace swinglab::pipeline {
namespace {

using nlohmann::json;

using json_fields::Meta;
using json_fields::Object;

std::array<double, 3> vector3(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

std::array<std::array<double, 3>, 3> matrix3(const Eigen::Matrix3d& m) {
  std::array<std::array<double, 3>, 3> rows{};
  for (int r = 0; r < 3; ++r) rows[static_cast<std::size_t>(r)] = {m(r, 0), m(r, 1), m(r, 2)};
  return rows;
}

std::vector<std::string> model_names() {
  std::vector<std::string> out;
  for (analysis::EllipsoidModel model :
       {analysis::EllipsoidModel::Sphere, analysis::EllipsoidModel::Diagonal, analysis::EllipsoidModel::Full}) {
    out.emplace_back(analysis::model_name(model));
  }
  return out;
}

const Object<analysis::MagnitudeResidual>& residual_table() {
  static const auto t = [] {
    auto o = std::make_unique<Object<analysis::MagnitudeResidual>>(
        "MagnitudeResidual", "How far |corrected| strays from field_magnitude, in the log's unit");
    using R = analysis::MagnitudeResidual;
    o->field("mean", "Mean of |corrected| - field_magnitude (bias)", &R::mean)
        .field("std", "Standard deviation of |corrected|", &R::std)
        .field("rms", "RMS of |corrected| - field_magnitude", &R::rms)
        .field("max_abs", "Largest ||corrected| - field_magnitude|", &R::max_abs)
        .field("pct", "rms as % of field_magnitude", &R::pct);
    return o;
  }();
  return *t;
}

const Object<analysis::EllipsoidCalibration>& calibration_table() {
  static const auto t = [] {
    auto o = std::make_unique<Object<analysis::EllipsoidCalibration>>(
        "EllipsoidCalibration",
        "One fitted model: corrected = soft_iron (raw - hard_iron) lies on the sphere of radius field_magnitude");
    using C = analysis::EllipsoidCalibration;
    o->field("model", "sphere (hard iron only), diagonal or full soft iron",
             [](const C& c) { return analysis::model_name(c.model); }, Meta{.values = model_names()})
        .field("hard_iron", "Hard-iron offset [x, y, z], in the log's unit", [](const C& c) { return vector3(c.hard_iron); })
        .field("soft_iron", "Soft-iron matrix (symmetric, det 1), rows", [](const C& c) { return matrix3(c.soft_iron); })
        .field("field_magnitude", "Radius of the corrected sphere, in the log's unit", &C::field_magnitude)
        .field("semi_axes", "Semi-axes of the fitted ellipsoid, descending, in the log's unit",
               [](const C& c) { return vector3(c.semi_axes); })
        .field("parameter_count", "Parameters of the model", &C::parameter_count)
        .object("residual", "Magnitude residual", residual_table(), &C::residual);
    return o;
  }();
  return *t;
}

const Object<analysis::SphereCoverage>& sphere_coverage_table() {
  static const auto t = [] {
    auto o = std::make_unique<Object<analysis::SphereCoverage>>(
        "SphereCoverage",
        "Occupancy of an equal-area partition of the sphere seen from the fitted centre: cell = band * sectors + "
        "sector, equal-height z bands from z = -1, longitude sectors of atan2(y, x) + pi");
    using S = analysis::SphereCoverage;
    o->field("cell_count", "Cells", [](const S&) { return S::kCellCount; })
        .field("bands", "Latitude bands", [](const S&) { return S::kBands; })
        .field("sectors", "Longitude sectors", [](const S&) { return S::kSectors; })
        .field("occupied_cells", "Cells holding a sample", &S::occupied_cells)
        .field("occupied_fraction", "occupied_cells / cell_count", &S::occupied_fraction)
        .field("samples_per_cell", "Samples in each cell", &S::samples_per_cell)
        .field("missing_directions", "Sensor axis directions (+x, -z, ...) no sample came near: still to visit",
               &S::missing_directions);
    return o;
  }();
  return *t;
}

// What one calibration document is written from.
struct Document {
  std::int64_t log_id;
  const std::string& unit;
  const analysis::EllipsoidFit& fit;
};

const Object<Document>& document_table() {
  static const auto t = [] {
    auto o = std::make_unique<Object<Document>>(
        "CalibrationDocument", "Three-axis ellipsoid calibration of a log (GET /api/v1/logs/{id}/calibration?format=json)");
    o->field("log_id", "The log", &Document::log_id)
        .field("unit", "Field unit of the offsets and radii", [](const Document& d) -> const auto& { return d.unit; })
        .field("convention", "How to apply the calibration",
               [](const Document&) { return "corrected = soft_iron * (raw - hard_iron), on a sphere of radius field_magnitude"; })
        .field("chosen", "The model chosen", [](const Document& d) { return analysis::model_name(d.fit.chosen); },
               Meta{.values = model_names()})
        .field("choice_reason", "Which criterion chose it", [](const Document& d) -> const auto& { return d.fit.choice_reason; })
        .object("calibration", "The chosen model", calibration_table(),
                [](const Document& d) -> const auto& { return d.fit.calibration(); })
        .object("models", "Every fitted model of the ladder: sphere, then diagonal and full when they fit",
                calibration_table(), [](const Document& d) {
                  std::vector<analysis::EllipsoidCalibration> models = {d.fit.sphere};
                  if (d.fit.diagonal) models.push_back(*d.fit.diagonal);
                  if (d.fit.full) models.push_back(*d.fit.full);
                  return models;
                })
        .object("coverage", "Sphere coverage of the chosen calibration", sphere_coverage_table(),
                [](const Document& d) -> const auto& { return d.fit.coverage; })
        .field("point_count", "Samples fitted", [](const Document& d) { return d.fit.point_count; });
    return o;
  }();
  return *t;
}

std::string document_json(std::int64_t log_id, const std::string& unit, const analysis::EllipsoidFit& fit) {
  return document_table().write(Document{log_id, unit, fit}).dump(2);
}

}  // namespace

std::string_view to_string(CalibrationFormat format) {
  switch (format) {
    case CalibrationFormat::Json:
      return "json";
    case CalibrationFormat::ArduPilot:
      return "ardupilot";
    case CalibrationFormat::Px4:
      return "px4";
    case CalibrationFormat::CHeader:
      return "c-header";
  }
  return "json";
}

std::string calibration_format_list() {
  std::string out;
  for (CalibrationFormat format : kCalibrationFormats) {
    if (!out.empty()) out += ", ";
    out += to_string(format);
  }
  return out;
}

std::expected<CalibrationFormat, PipelineError> parse_calibration_format(std::string_view name) {
  for (CalibrationFormat format : kCalibrationFormats) {
    if (to_string(format) == name) return format;
  }
  return std::unexpected(PipelineError{PipelineError::Kind::UnknownFormat, "unknown calibration format \"" +
                                                                               std::string(name) + "\" (" +
                                                                               calibration_format_list() + ")"});
}

std::expected<CalibrationDocument, PipelineError> calibrate_log(storage::Store& store, std::int64_t log_id,
                                                                CalibrationFormat format) {
  storage::Result<storage::LogRecord> log = store.get_log(log_id);
  if (!log) return std::unexpected(from_storage(log.error()));
  storage::Result<SampleTable> samples = store.load_samples(log_id);
  if (!samples) return std::unexpected(from_storage(samples.error()));
  if (!samples->has(Channel::mz)) {
    return std::unexpected(PipelineError{
        PipelineError::Kind::NotThreeAxis,
        "log " + std::to_string(log_id) + " has no mz channel: a three-axis calibration needs mx, my and mz"});
  }
  const std::size_t count = samples->size();
  Eigen::Matrix3Xd points(3, static_cast<Eigen::Index>(count));
  for (std::size_t i = 0; i < count; ++i) {
    const Eigen::Index column = static_cast<Eigen::Index>(i);
    points(0, column) = (*samples)[Channel::mx][i];
    points(1, column) = (*samples)[Channel::my][i];
    points(2, column) = (*samples)[Channel::mz][i];
  }
  std::expected<analysis::EllipsoidFit, analysis::EllipsoidError> fit = analysis::fit_ellipsoid(points);
  if (!fit) return std::unexpected(PipelineError{PipelineError::Kind::Refused, fit.error().message});

  const std::string& unit = log->metadata.unit;
  const std::string stem = "log-" + std::to_string(log_id);
  std::expected<std::string, analysis::ExportError> text;
  std::string extension;
  switch (format) {
    case CalibrationFormat::Json:
      return CalibrationDocument{"application/json", stem + "-calibration.json", document_json(log_id, unit, *fit)};
    case CalibrationFormat::ArduPilot:
      text = analysis::export_ardupilot(fit->calibration(), unit);
      extension = "-ardupilot.param";
      break;
    case CalibrationFormat::Px4:
      text = analysis::export_px4(fit->calibration(), unit);
      extension = "-px4.txt";
      break;
    case CalibrationFormat::CHeader:
      text = analysis::export_c_header(fit->calibration(), unit);
      extension = "-calibration.h";
      break;
  }
  if (!text) return std::unexpected(PipelineError{PipelineError::Kind::Unit, text.error().message});
  return CalibrationDocument{"text/plain; charset=utf-8", stem + extension, std::move(*text)};
}

std::string calibration_schemas_text() {
  json components = json::object();
  document_table().collect(components);
  return components.dump();
}

}  // namespace swinglab::pipeline
