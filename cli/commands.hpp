// Subcommands of the `swinglab` executable. Each add_*_command registers its
// flags on the given app and sets the callback that runs it; a command reports
// failure by throwing CommandFailed, which main turns into a message and exit code.
#pragma once

#include <span>
#include <stdexcept>
#include <string>

namespace CLI {
class App;
}

namespace swinglab::cli {

// A user-facing failure of a command (bad file, unknown id...): printed as
// "swinglab: <message>" and exits with `exit_code`.
class CommandFailed : public std::runtime_error {
 public:
  explicit CommandFailed(const std::string& message, int exit_code = 1)
      : std::runtime_error(message), exit_code_(exit_code) {}
  int exit_code() const { return exit_code_; }

 private:
  int exit_code_;
};

void add_simulate_command(CLI::App& app);
void add_analyze_command(CLI::App& app);
void add_import_command(CLI::App& app);
void add_logs_command(CLI::App& app);
void add_export_command(CLI::App& app);
void add_migrate_archive_command(CLI::App& app);
void add_reprocess_command(CLI::App& app);
void add_calibration_command(CLI::App& app);

// `serve` is registered by the executable (cli/serve_command.cpp), which alone
// links the HTTP server; the library's commands run through pipeline/.
void add_serve_command(CLI::App& app);

using AddCommand = void (*)(CLI::App& app);

// Parses argv and runs the chosen subcommand, with the library's commands and
// the extra ones the executable adds; returns the process exit code.
int run(int argc, char** argv, std::span<const AddCommand> extra_commands = {});

}  // namespace swinglab::cli
