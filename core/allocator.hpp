// The allocator settings of the swinglab executable, also used by the
// benchmarks so that they measure what the executable runs.
#pragma once

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace swinglab {

// glibc maps every block above 128 kB (a 3,600-sample channel, a stored
// result) with mmap and gives the top of the heap back to the kernel whenever
// 128 kB lie free there, so each analysis and each served result faulted its
// memory in anew: a third of analyze_swing's time (bench/README.md). Blocks up
// to 4 MiB now come from the heap, and up to 16 MiB of free heap per arena is
// kept for the next request; a 64 MiB upload is still mapped and unmapped.
inline constexpr int kMmapThresholdBytes = 4 * 1024 * 1024;
inline constexpr int kTrimThresholdBytes = 16 * 1024 * 1024;

// Sets the thresholds above; call once at the start of main.
inline void tune_allocator() {
#if defined(__GLIBC__)
  mallopt(M_MMAP_THRESHOLD, kMmapThresholdBytes);
  mallopt(M_TRIM_THRESHOLD, kTrimThresholdBytes);
#endif
}

}  // namespace swinglab
