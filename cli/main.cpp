// The swinglab executable: every subcommand lives in the cli library.
#include "cli/commands.hpp"

int main(int argc, char** argv) { return swinglab::cli::run(argc, argv); }
