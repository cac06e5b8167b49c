// Ellipsoid calibration of a stored log rendered in the format fleet tooling asks for.
#include "pipeline/calibration.hpp"

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include <Eigen/Core>

#include "analysis/calibration_export.hpp"
#include "analysis/ellipsoid_fit.hpp"

namespace swinglab::pipeline {
namespace {

using nlohmann::json;

json vector_json(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }

json matrix_json(const Eigen::Matrix3d& m) {
  json rows = json::array();
  for (int r = 0; r < 3; ++r) rows.push_back(json::array({m(r, 0), m(r, 1), m(r, 2)}));
  return rows;
}

json calibration_json(const analysis::EllipsoidCalibration& c) {
  return json{{"model", analysis::model_name(c.model)},
              {"hard_iron", vector_json(c.hard_iron)},
              {"soft_iron", matrix_json(c.soft_iron)},
              {"field_magnitude", c.field_magnitude},
              {"semi_axes", vector_json(c.semi_axes)},
              {"parameter_count", c.parameter_count},
              {"residual",
               {{"mean", c.residual.mean},
                {"std", c.residual.std},
                {"rms", c.residual.rms},
                {"max_abs", c.residual.max_abs},
                {"pct", c.residual.pct}}}};
}

std::string document_json(std::int64_t log_id, const std::string& unit, const analysis::EllipsoidFit& fit) {
  json models = json::array({calibration_json(fit.sphere)});
  if (fit.diagonal) models.push_back(calibration_json(*fit.diagonal));
  if (fit.full) models.push_back(calibration_json(*fit.full));
  json document{{"log_id", log_id},
                {"unit", unit},
                {"convention", "corrected = soft_iron * (raw - hard_iron), on a sphere of radius field_magnitude"},
                {"chosen", analysis::model_name(fit.chosen)},
                {"choice_reason", fit.choice_reason},
                {"calibration", calibration_json(fit.calibration())},
                {"models", models},
                {"coverage",
                 {{"cell_count", analysis::SphereCoverage::kCellCount},
                  // cell = band * sectors + sector: equal-height z bands from z = -1,
                  // longitude sectors of atan2(y, x) + pi (analysis::sphere_coverage).
                  {"bands", analysis::SphereCoverage::kBands},
                  {"sectors", analysis::SphereCoverage::kSectors},
                  {"occupied_cells", fit.coverage.occupied_cells},
                  {"occupied_fraction", fit.coverage.occupied_fraction},
                  {"samples_per_cell", fit.coverage.samples_per_cell},
                  {"missing_directions", fit.coverage.missing_directions}}},
                {"point_count", fit.point_count}};
  return document.dump(2);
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

std::expected<CalibrationFormat, PipelineError> parse_calibration_format(std::string_view name) {
  for (CalibrationFormat format :
       {CalibrationFormat::Json, CalibrationFormat::ArduPilot, CalibrationFormat::Px4, CalibrationFormat::CHeader}) {
    if (to_string(format) == name) return format;
  }
  return std::unexpected(PipelineError{PipelineError::Kind::UnknownFormat,
                                       "unknown calibration format \"" + std::string(name) + "\" (" +
                                           std::string(kCalibrationFormats) + ")"});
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

}  // namespace swinglab::pipeline
