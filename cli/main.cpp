// The swinglab executable: the pipeline's subcommands from the cli library,
// plus `serve`, the one that needs the HTTP server.
#include <array>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include "cli/commands.hpp"

namespace {

// glibc maps every block above 128 kB (a 3,600-sample channel, a stored
// result) with mmap and gives the top of the heap back to the kernel whenever
// 128 kB lie free there, so each analysis and each served result faulted its
// memory in anew: a third of analyze_swing's time (bench/README.md). Blocks up
// to 4 MiB now come from the heap, and up to 16 MiB of free heap per arena is
// kept for the next request; a 64 MiB upload is still mapped and unmapped.
constexpr int kMmapThresholdBytes = 4 * 1024 * 1024;
constexpr int kTrimThresholdBytes = 16 * 1024 * 1024;

void tune_allocator() {
#if defined(__GLIBC__)
  mallopt(M_MMAP_THRESHOLD, kMmapThresholdBytes);
  mallopt(M_TRIM_THRESHOLD, kTrimThresholdBytes);
#endif
}

}  // namespace

int main(int argc, char** argv) {
  tune_allocator();
  constexpr std::array<swinglab::cli::AddCommand, 1> kServerCommands{&swinglab::cli::add_serve_command};
  return swinglab::cli::run(argc, argv, kServerCommands);
}
