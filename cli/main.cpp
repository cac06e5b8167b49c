// The swinglab executable: the pipeline's subcommands from the cli library,
// plus `serve`, the one that needs the HTTP server.
#include <array>

#include "cli/commands.hpp"
#include "core/allocator.hpp"

int main(int argc, char** argv) {
  swinglab::tune_allocator();
  constexpr std::array<swinglab::cli::AddCommand, 1> kServerCommands{&swinglab::cli::add_serve_command};
  return swinglab::cli::run(argc, argv, kServerCommands);
}
