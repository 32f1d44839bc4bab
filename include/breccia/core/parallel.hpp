#ifndef BRECCIA_CORE_PARALLEL_HPP
#define BRECCIA_CORE_PARALLEL_HPP

/// OpenMP, when the code is compiled with it (CMake links OpenMP::OpenMP_CXX to breccia::breccia when it
/// finds it; option BRECCIA_OPENMP). Without it the pragmas vanish and everything runs on one thread.
///
/// Determinism: a parallel loop only computes per-item results (one pair's or one bond's loads, one
/// particle's update) into its own slot; the sums onto particles are then made in the fixed key order:
/// for pairs by each thread over the particles of its own range of indices, and for bonds by each
/// particle over its own bonds (the same additions in the same order as one serial pass). A run's
/// result is therefore the same to the last bit for any number of threads.

#include <cstddef>

#ifdef _OPENMP
#include <omp.h>
#define BRECCIA_STRINGIFY(...) #__VA_ARGS__
/// BRECCIA_OMP(parallel for ...) expands to #pragma omp parallel for ... when OpenMP is on.
#define BRECCIA_OMP(...) _Pragma(BRECCIA_STRINGIFY(omp __VA_ARGS__))
#else
#define BRECCIA_OMP(...)
#endif

namespace breccia {

namespace detail {
inline std::size_t& threshold() noexcept {
  static std::size_t value = 4096;
  return value;
}
}  // namespace detail

/// Loops shorter than this run on the calling thread (a parallel region costs microseconds); default 4096.
[[nodiscard]] inline std::size_t parallel_threshold() noexcept { return detail::threshold(); }
inline void set_parallel_threshold(std::size_t items) noexcept { detail::threshold() = items; }
/// Bonds computed per parallel pass before their sums (bounds the scratch memory).
inline constexpr std::size_t parallel_chunk = 16384;
/// Pairs computed per parallel pass before their sums: 8192 pairs' results (0.9 MB) stay in a
/// core's L2 cache until the sums read them (16,384 pairs made the unbonded slab's step 30 % slower).
inline constexpr std::size_t pair_chunk = 8192;

/// Threads the loops use (1 without OpenMP).
[[nodiscard]] inline int thread_count() noexcept {
#ifdef _OPENMP
  return omp_get_max_threads();
#else
  return 1;
#endif
}

/// Inside a parallel region: how many threads run it, and which of them this one is (1 and 0 outside
/// one, or without OpenMP).
[[nodiscard]] inline std::size_t team_size() noexcept {
#ifdef _OPENMP
  return static_cast<std::size_t>(omp_get_num_threads());
#else
  return 1;
#endif
}
[[nodiscard]] inline std::size_t team_member() noexcept {
#ifdef _OPENMP
  return static_cast<std::size_t>(omp_get_thread_num());
#else
  return 0;
#endif
}

/// Sets the threads the loops use from now on (ignored without OpenMP). OMP_NUM_THREADS sets the start.
inline void set_thread_count(int threads) noexcept {
#ifdef _OPENMP
  omp_set_num_threads(threads < 1 ? 1 : threads);
#else
  (void)threads;
#endif
}

/// Whether this build has OpenMP.
[[nodiscard]] constexpr bool has_openmp() noexcept {
#ifdef _OPENMP
  return true;
#else
  return false;
#endif
}

}  // namespace breccia

#endif  // BRECCIA_CORE_PARALLEL_HPP
