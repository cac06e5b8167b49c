// `swinglab calibration`: a stored log's three-axis calibration for fleet tooling.
#include "cli/commands.hpp"

#include <CLI/CLI.hpp>

#include <cstdint>
#include <memory>
#include <string>

#include "cli/cli_support.hpp"
#include "pipeline/calibration.hpp"

namespace swinglab::cli {

void add_calibration_command(CLI::App& app) {
  struct CalibrationOptions {
    std::int64_t id = 0;
    std::string db = kDefaultDatabasePath;
    std::string format = "json";
    std::string output = "-";
  };
  auto options = std::make_shared<CalibrationOptions>();
  CLI::App* command = app.add_subcommand("calibration", "Export a stored log's ellipsoid calibration");
  command->add_option("id", options->id, "Log id")->required();
  command->add_option("--db", options->db, kDatabaseOptionHelp)->envname("SWINGLAB_DB");
  command->add_option("--format", options->format, std::string("Format: ") + pipeline::calibration_format_list())
      ->capture_default_str();
  command->add_option("-o,--output", options->output, "Output file (default: standard output)");
  command->callback([options] {
    std::expected<pipeline::CalibrationFormat, pipeline::PipelineError> format =
        pipeline::parse_calibration_format(options->format);
    if (!format) throw command_failed(format.error());
    storage::Store store = open_store(options->db);
    std::expected<pipeline::CalibrationDocument, pipeline::PipelineError> document =
        pipeline::calibrate_log(store, options->id, *format);
    if (!document) throw command_failed(document.error());
    write_file_bytes(options->output, document->body);
  });
}

}  // namespace swinglab::cli
