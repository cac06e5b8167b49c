// `swinglab analyze`: the whole analysis of one log file, offline, as a readable
// summary or (with --json) the same result document the server stores.
#include "cli/commands.hpp"

#include <CLI/CLI.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <limits>
#include <memory>
#include <numbers>
#include <optional>
#include <string>

#include "analysis/swing_analysis.hpp"
#include "cli/cli_support.hpp"
#include "ingest/parse.hpp"
#include "pipeline/analyze.hpp"
#include "pipeline/parameters.hpp"
#include "pipeline/result_document.hpp"

namespace swinglab::cli {
namespace {

struct AnalyzeOptions {
  std::string file;
  std::optional<std::string> baseline_file;
  std::optional<std::string> reference_column;
  std::string reference_mode = "auto";
  std::string axes = "x,y";
  std::string attitude = "auto";
  std::string format = "auto";
  bool json = false;
  ReadFlags read;
};

pipeline::LoadedLog load_log(const std::string& path, const AnalyzeOptions& options) {
  ReadFlags flags = options.read;
  flags.format = options.format;
  ingest::ParseOptions parse_options = parse_options_from(flags);
  if (options.reference_column) parse_options.column_mapping["heading_ref"] = *options.reference_column;
  // Offline there is no size limit: the file is read as the parser moves on
  // and never held whole (StreamedFile).
  parse_options.max_bytes = std::numeric_limits<std::size_t>::max();
  StreamedFile file(path);
  std::expected<pipeline::LoadedLog, pipeline::PipelineError> log = pipeline::load_log(file.source(), parse_options);
  if (!log) throw command_failed(log.error(), path + ": ");
  for (const std::string& warning : log->parse_warnings) std::cerr << path << ": warning: " << warning << '\n';
  return std::move(*log);
}

const analysis::SwingAnalysis& analysis_or_fail(const std::string& path, const pipeline::LogAnalysis& analysed) {
  if (!analysed.result) {
    throw CommandFailed(path + ": analysis refused (" + std::string(analysis::to_string(analysed.result.error().kind)) +
                        "): " + analysed.result.error().message);
  }
  return *analysed.result;
}

std::string format(const char* pattern, double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, pattern, value);
  return buffer;
}

void print_deviation(const char* title, const analysis::DeviationReport& report) {
  const analysis::DeviationStats& stats = report.stats;
  std::cout << title << ": zero offset " << format("%+.2f", stats.zero_offset_deg) << " deg, relative error max "
            << format("%.2f", stats.relative_max_deg) << " / RMS " << format("%.2f", stats.relative_rms_deg)
            << " deg, absolute max " << format("%.2f", stats.absolute_max_deg) << " / RMS "
            << format("%.2f", stats.absolute_rms_deg) << " deg\n";
  if (report.smith) {
    const analysis::SmithCoefficients& s = *report.smith;
    std::cout << "  A-E: A " << format("%+.2f", s.a) << "  B " << format("%+.2f", s.b) << "  C " << format("%+.2f", s.c)
              << "  D " << format("%+.2f", s.d) << "  E " << format("%+.2f", s.e) << " deg, residual RMS "
              << format("%.2f", s.residual_rms_deg) << " deg\n";
  }
}

void print_summary(const std::string& path, const pipeline::LoadedLog& log, const pipeline::PipelineInput& input,
                   const analysis::SwingAnalysis& result) {
  const analysis::EllipseFit& fit = result.fit;
  const analysis::Ellipse& e = fit.ellipse;
  const std::string unit = log.unit.empty() ? "" : " " + log.unit;
  std::cout << path << ": " << fit.point_count << " samples (" << ingest::to_string(log.format.value_or(ingest::LogFormat::Auto)) << ")\n";
  if (input.horizontal_source != "sensor_xy") {
    std::cout << "horizontal field: " << input.horizontal_source;
    if (!input.attitude_source.empty()) std::cout << " (attitude from " << input.attitude_source << ")";
    std::cout << '\n';
  }
  for (const std::string& warning : input.warnings) std::cout << "warning (input): " << warning << '\n';
  // Field figures to four significant digits of the radius, whatever the unit.
  const int decimals = std::clamp(3 - static_cast<int>(std::floor(std::log10(std::max(e.rx, 1e-300)))), 0, 12);
  const auto field = [decimals](double value) { return format(("%." + std::to_string(decimals) + "f").c_str(), value); };
  std::cout << "ellipse: centre (" << field(e.center.x()) << " +- " << field(fit.sigma.cx) << ", "
            << field(e.center.y()) << " +- " << field(fit.sigma.cy) << ")" << unit << ", rx " << field(e.rx)
            << " +- " << field(fit.sigma.rx) << ", ry " << field(e.ry) << " +- " << field(fit.sigma.ry) << ", phi "
            << format("%.3f", e.phi) << " rad (" << format("%.1f", e.phi * 180.0 / std::numbers::pi) << " deg +- "
            << format("%.1f", fit.sigma.phi * 180.0 / std::numbers::pi) << ")"
            << (fit.phi_determined ? "" : " undetermined") << '\n';
  std::cout << "fit: RMS residual " << format("%.3g", fit.rms_residual) << unit << " ("
            << format("%.3f", fit.rms_residual_pct) << " % of the radius), axis ratio " << format("%.4f", fit.axis_ratio)
            << ", coverage " << fit.coverage.occupied_sectors << "/" << analysis::Coverage::kSectorCount
            << " sectors, largest gap " << format("%.1f", fit.coverage.largest_gap_deg) << " deg\n";
  std::cout << "reference: " << analysis::to_string(result.reference.source)
            << (result.reference.baseline_zero_applied ? " with the baseline's zero" : "") << ", zero "
            << format("%.2f", result.reference.zero_deg) << " deg\n";
  print_deviation("before compensation", result.before);
  print_deviation("after compensation ", result.after);
  if (result.after.card) {
    std::cout << "deviation card (compensated heading -> add deg):\n";
    int column = 0;
    for (const analysis::DeviationCardRow& row : *result.after.card) {
      std::cout << "  " << format("%5.0f", row.compass_heading_deg) << ": " << format("%+6.2f", row.deviation_deg);
      if (++column % 6 == 0) std::cout << '\n';
    }
  }
  for (const analysis::Warning& warning : result.warnings) {
    std::cout << "warning (" << analysis::to_string(warning.code) << "): " << warning.message << '\n';
  }
}

pipeline::AnalysisParameters analysis_parameters(const AnalyzeOptions& options) {
  pipeline::AnalysisParameters parameters;
  std::expected<analysis::ReferenceMode, pipeline::ParametersError> mode = pipeline::parse_reference_mode(options.reference_mode);
  if (!mode) throw CommandFailed(mode.error().message, 2);
  parameters.reference_mode = *mode;
  std::expected<void, pipeline::ParametersError> axes = pipeline::set_axes(parameters, options.axes);
  if (!axes) throw CommandFailed(axes.error().message, 2);
  std::expected<pipeline::AttitudeSource, pipeline::ParametersError> attitude =
      pipeline::parse_attitude_source(options.attitude);
  if (!attitude) throw CommandFailed(attitude.error().message, 2);
  parameters.attitude = *attitude;
  return parameters;
}

void run_analyze(const AnalyzeOptions& options) {
  pipeline::AnalysisParameters parameters = analysis_parameters(options);
  if (options.baseline_file) {
    const pipeline::LogAnalysis baseline = pipeline::analyze_log(load_log(*options.baseline_file, options), parameters);
    parameters.baseline_zero_deg = analysis::baseline_zero_deg(analysis_or_fail(*options.baseline_file, baseline));
  }
  const pipeline::LoadedLog log = load_log(options.file, options);
  const pipeline::LogAnalysis analysed = pipeline::analyze_log(log, parameters);
  const analysis::SwingAnalysis& result = analysis_or_fail(options.file, analysed);
  if (options.json) {
    // As GET .../analysis serves it with include=series.
    std::expected<std::string, std::string> stamped = pipeline::stamped_result_text(
        analysed.document, pipeline::fresh_stamp(std::chrono::system_clock::now()), true);
    if (!stamped) throw CommandFailed("analyze: " + stamped.error(), 1);
    std::cout << *stamped << '\n';
    return;
  }
  print_summary(options.file, log, analysed.input, result);
  const pipeline::ResultContext& context = analysed.context;
  if (context.model_comparison) {
    std::cout << "models (heading error RMS about the zero offset):";
    for (const analysis::ModelScore& score : context.model_comparison->scores) {
      std::cout << "  " << analysis::heading_model_name(score.model) << " "
                << (score.available ? format("%.2f", score.rms_deg) + " deg" : std::string("n/a"));
    }
    std::cout << "\nrecommended: " << context.model_comparison->recommendation << '\n';
  }
}

}  // namespace

void add_analyze_command(CLI::App& app) {
  auto options = std::make_shared<AnalyzeOptions>();
  CLI::App* command = app.add_subcommand("analyze", "Analyse one rotation log: ellipse fit, compensation, deviation");
  // "-" reads the log from standard input (a pipe: gunzip -c log.csv.gz | swinglab analyze -).
  const CLI::Validator file_or_stdin = CLI::ExistingFile | CLI::IsMember({"-"});
  command->add_option("file", options->file, "Log file (CSV/TSV, JSON, HMR3000 NMEA, PX4 ULog, ArduPilot DataFlash), - for standard input")->required()->check(file_or_stdin);
  command->add_option("--baseline", options->baseline_file, "Baseline run whose compensated zero is the true zero")->check(file_or_stdin);
  command->add_option("--reference-column", options->reference_column, "Column holding the reference heading (degrees)");
  command->add_option("--reference", options->reference_mode, "auto, column or uniform_rotation")->capture_default_str();
  command->add_option("--axes", options->axes, "Sensor axes pointing FORWARD,RIGHT (e.g. x,y or y,-x), or FORWARD,RIGHT,DOWN over "
                      "the three axes for a sensor mounted on its side (e.g. x,-z,y)")->capture_default_str();
  std::string attitude_help = "Where pitch and roll come from:";
  for (pipeline::AttitudeSource source : pipeline::kAttitudeSources) {
    attitude_help += std::string(source == pipeline::AttitudeSource::Auto ? " " : ", ") +
                     std::string(pipeline::to_string(source));
  }
  command->add_option("--attitude", options->attitude, attitude_help + " (none: level)")
      ->capture_default_str();
  command->add_option("--format", options->format, "auto, csv, json, nmea, ulog or dataflash")->capture_default_str();
  add_read_flags(*command, options->read, true);
  command->add_flag("--json", options->json, "Print the full result as JSON");
  command->callback([options] {
    if (options->reference_column && options->reference_mode == "auto") options->reference_mode = "column";
    run_analyze(*options);
  });
}

}  // namespace swinglab::cli
