// `swinglab calibration`: a stored log's three-axis calibration for fleet tooling.
#include "cli/commands.hpp"

#include <CLI/CLI.hpp>

#include <cstdint>
#include <memory>
#include <string>

#include "cli/cli_support.hpp"
#include "server/calibration_export.hpp"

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
  command->add_option("--db", options->db, "SQLite database file")->envname("SWINGLAB_DB");
  command->add_option("--format", options->format, std::string("Format: ") + std::string(server::kCalibrationFormats))
      ->capture_default_str();
  command->add_option("-o,--output", options->output, "Output file (default: standard output)");
  command->callback([options] {
    storage::Store store = open_store(options->db);
    auto document = server::export_calibration(store, options->id, options->format);
    if (!document) throw CommandFailed(document.error().message);
    write_file_bytes(options->output, document->body);
  });
}

}  // namespace swinglab::cli
