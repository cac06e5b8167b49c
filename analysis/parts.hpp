// Passes over many samples split into parts of a fixed size that threads take
// in turn, each part's partial sums combined in part order, so that a result
// does not depend on how many threads ran (not part of the module's API).
#pragma once

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <system_error>
#include <thread>
#include <type_traits>
#include <utility>
#include <vector>

#include <Eigen/Core>

namespace swinglab::analysis::internal {

// Samples per part, the same for every thread count (so are the sums): a
// multiple of every pass's block (512, 1024), and ~20 us of arithmetic, beside
// which a part's partial sums (~30 doubles) and taking it cost nothing.
inline constexpr Eigen::Index kPartSamples = Eigen::Index{1} << 14;

// One thread per kMinSamplesPerThread samples at most: a pass reads a sample
// in 1-2 ns, so a smaller share (~100 us) would spend a good part of itself
// starting and joining its thread (tens of us). A 3,600-sample log runs on the
// calling thread alone.
inline constexpr Eigen::Index kMinSamplesPerThread = Eigen::Index{1} << 16;

// The passes are bound by memory bandwidth, which a few cores fill; the cap
// also bounds the per-thread tallies (115 KiB of coverage bins each).
inline constexpr std::size_t kMaxThreads = 32;

struct Part {
  Eigen::Index begin = 0, end = 0;
};

inline Eigen::Index part_count(Eigen::Index samples) {
  return std::max<Eigen::Index>((samples + kPartSamples - 1) / kPartSamples, 1);
}

inline Part part(Eigen::Index k, Eigen::Index samples) {
  return {k * kPartSamples, std::min((k + 1) * kPartSamples, samples)};
}

// The threads a pass over `samples` runs on: `requested` (0: one per hardware
// thread), at most one per kMinSamplesPerThread samples and kMaxThreads. The
// hardware is asked only when the samples are enough for two (glibc reads a
// file in /sys for it: microseconds, a tenth of a 720-sample fit).
inline std::size_t thread_count(Eigen::Index samples, std::size_t requested) {
  const auto by_size = static_cast<std::size_t>(std::max<Eigen::Index>(samples / kMinSamplesPerThread, 1));
  if (by_size == 1) return 1;
  const std::size_t wanted =
      requested > 0 ? requested : std::max<std::size_t>(std::thread::hardware_concurrency(), 1);
  return std::min({wanted, by_size, kMaxThreads});
}

// Joins the threads on every way out of a scope (std::jthread would, but
// libc++ 16, which the fuzz build uses, does not have it).
class JoinOnExit {
 public:
  explicit JoinOnExit(std::vector<std::thread>& threads) : threads_(threads) {}
  JoinOnExit(const JoinOnExit&) = delete;
  JoinOnExit& operator=(const JoinOnExit&) = delete;
  ~JoinOnExit() {
    for (std::thread& thread : threads_) thread.join();
  }

 private:
  std::vector<std::thread>& threads_;
};

// Calls work(worker, k) once for every part k < parts on up to `threads`
// threads, this one (worker 0) among them, each taking the next part when done
// (a thread slowed by other work on its core leaves more to the others).
// worker < threads names the thread, for tallies that are exact in any order
// (counts, minima). A thread that cannot be started leaves its parts to the
// others. work must not throw: it would end the program on a worker.
template <class Work>
void for_each_part(Eigen::Index parts, std::size_t threads, const Work& work) {
  static_assert(std::is_nothrow_invocable_v<const Work&, std::size_t, Eigen::Index>);
  std::atomic<Eigen::Index> next{0};
  const auto take = [&](std::size_t worker) noexcept {
    for (Eigen::Index k = next++; k < parts; k = next++) work(worker, k);
  };
  std::vector<std::thread> workers;
  workers.reserve(threads - 1);
  const JoinOnExit join(workers);
  for (std::size_t worker = 1; worker < threads; ++worker) {
    try {
      workers.emplace_back(take, worker);
    } catch (const std::system_error&) {
      break;  // fewer threads: this one takes more parts
    }
  }
  take(0);
}

// The partial of every part of `samples`, work(worker, part), combined in part
// order by combine(total, partial).
template <class Work, class Combine>
auto reduce_parts(Eigen::Index samples, std::size_t threads, const Work& work, const Combine& combine) {
  using Partial = std::invoke_result_t<const Work&, std::size_t, Part>;
  static_assert(std::is_nothrow_invocable_v<const Work&, std::size_t, Part> &&
                std::is_nothrow_move_assignable_v<Partial>);
  const Eigen::Index parts = part_count(samples);
  std::vector<Partial> partials(static_cast<std::size_t>(parts));
  for_each_part(parts, threads, [&](std::size_t worker, Eigen::Index k) noexcept {
    partials[static_cast<std::size_t>(k)] = work(worker, part(k, samples));
  });
  Partial total = std::move(partials[0]);
  for (std::size_t k = 1; k < partials.size(); ++k) combine(total, partials[k]);
  return total;
}

}  // namespace swinglab::analysis::internal
