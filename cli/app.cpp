// Argument parsing and dispatch for the swinglab executable.
#include "cli/commands.hpp"

#include <CLI/CLI.hpp>

#include <exception>
#include <iostream>

namespace swinglab::cli {

int run(int argc, char** argv, std::span<const AddCommand> extra_commands) {
  CLI::App app{"swinglab: magnetic compass calibration from rotation logs (compass swings)"};
  app.require_subcommand(1);
  app.fallthrough();
  add_simulate_command(app);
  add_analyze_command(app);
  add_import_command(app);
  add_logs_command(app);
  add_export_command(app);
  add_migrate_archive_command(app);
  add_reprocess_command(app);
  add_calibration_command(app);
  for (AddCommand add : extra_commands) add(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& error) {
    return app.exit(error);
  } catch (const CommandFailed& failure) {
    std::cerr << "swinglab: " << failure.what() << '\n';
    return failure.exit_code();
  }
  return 0;
}

}  // namespace swinglab::cli
