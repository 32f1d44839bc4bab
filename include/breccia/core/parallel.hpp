#ifndef BRECCIA_CORE_PARALLEL_HPP
#define BRECCIA_CORE_PARALLEL_HPP

/// OpenMP, when the code is compiled with it (CMake links OpenMP::OpenMP_CXX to breccia::breccia when it
/// finds it; option BRECCIA_OPENMP). Without it the pragmas vanish and everything runs on one thread.
///
/// Determinism: every sum onto a particle receives its terms in one fixed order, the order of a single
/// pass over the list they come from (pairs and bonds, sorted by pair key; walls one after another), so
/// a run's result is the same to the last bit for any number of threads. The pair and bond loops do it
/// with KeyOrderedSplit and ordered_sums below: each thread owns a range of particle ids and walks the
/// list's entries whose lower id it owns, in key order, adding their loads to its own particles at once;
/// only the few entries whose other particle belongs to a later thread are computed first and added
/// where key order puts them.

#include "breccia/core/types.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <span>
#include <utility>
#include <vector>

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

/// A list of pair entries (bonds or contact pairs) sorted by pair key, cut into `team` consecutive
/// segments of about equal length (or weight, or given shares of the weight), each cut where the lower
/// id changes. Segment t owns the particles
/// with ids in [first_id(t), first_id(t + 1)): every entry of segment t has its lower-id particle
/// there, and its higher-id particle there or in a later segment (then the entry is "crossing").
/// In key order, a particle's terms from earlier segments (all crossing) come before those of its own
/// segment, which is what ordered_sums relies on.
class KeyOrderedSplit {
 public:
  /// key(p) for p in [0, size): the entries' pair keys, ascending. Segments of about equal length.
  template <class Key>
  void build(std::size_t size, std::size_t team, Key&& key) {
    build(size, team, key, [](std::size_t) { return 1.0; });
  }
  /// The same with segments of about equal total weight(p) >= 0, the expected cost of entry p (the
  /// pair loop weighs the pairs that touch as several that do not). The split decides only which
  /// thread computes what, never a result.
  template <class Key, class Weight>
  void build(std::size_t size, std::size_t team, Key&& key, Weight&& weight) {
    build(size, team, key, weight, {});
  }
  /// The same with segment t carrying about the fraction shares[t] / sum(shares) of the total weight
  /// (shares: `team` positive numbers, from WorkShares; empty: equal shares).
  template <class Key, class Weight>
  void build(std::size_t size, std::size_t team, Key&& key, Weight&& weight, std::span<const double> shares) {
    team = std::max<std::size_t>(team, 1);
    size_ = size;
    begin_.assign(team + 1, size);
    first_id_.assign(team + 1, no_id);
    walk_weight_.assign(team, 0.0);
    begin_[0] = 0;
    first_id_[0] = 0;
    const auto lower = [&key](std::size_t p) { return static_cast<ParticleId>(key(p) >> 32U); };
    const bool even = shares.size() != team;
    double total = 0.0;
    double share_sum = 0.0;
    if (team > 1) {
      for (std::size_t p = 0; p < size; ++p) {
        total += weight(p);
      }
      for (std::size_t t = 0; t < team; ++t) {
        share_sum += even ? 1.0 : shares[t];
      }
    }
    double done = 0.0;
    double target = 0.0;
    std::size_t p = 0;  // entries [0, p) weigh `done`
    for (std::size_t t = 1; t < team; ++t) {
      target += even ? 1.0 : shares[t - 1];
      const double share = total * target / share_sum;
      while (p < size) {
        const double w = weight(p);
        if (done + w > share) {
          break;
        }
        done += w;
        ++p;
      }
      std::size_t cut = std::max(begin_[t - 1], p);
      while (cut > 0 && cut < size && lower(cut) == lower(cut - 1)) {
        ++cut;
      }
      begin_[t] = cut;
      first_id_[t] = cut < size ? lower(cut) : no_id;
    }
    crossing_.assign(team, {});
    incoming_.assign(team, {});
    for (std::size_t t = 0; t < team; ++t) {
      for (std::size_t p = begin_[t]; p < begin_[t + 1]; ++p) {
        const auto higher = static_cast<ParticleId>(key(p) & 0xFFFFFFFFU);
        if (t + 1 < team && higher >= first_id_[t + 1]) {
          incoming_[owner(higher)].push_back({t, crossing_[t].size()});
          crossing_[t].push_back(p);
        } else if (team > 1) {
          walk_weight_[t] += weight(p);
        }
      }
    }
  }
  /// Whether the split was built for a list of this size on this many threads.
  [[nodiscard]] bool fits(std::size_t size, std::size_t team) const noexcept {
    return !begin_.empty() && size_ == size && this->team() == std::max<std::size_t>(team, 1);
  }
  void clear() noexcept {
    begin_.clear();
    size_ = 0;
  }
  [[nodiscard]] std::size_t team() const noexcept { return begin_.empty() ? 0 : begin_.size() - 1; }
  [[nodiscard]] std::size_t begin(std::size_t t) const noexcept { return begin_[t]; }
  [[nodiscard]] std::size_t end(std::size_t t) const noexcept { return begin_[t + 1]; }
  [[nodiscard]] ParticleId first_id(std::size_t t) const noexcept { return first_id_[t]; }
  /// The segment that owns particle `id`.
  [[nodiscard]] std::size_t owner(ParticleId id) const noexcept {
    return static_cast<std::size_t>(std::upper_bound(first_id_.begin(), first_id_.end() - 1, id) - first_id_.begin()) - 1;
  }
  /// Positions, ascending, of segment t's entries whose higher-id particle a later segment owns.
  [[nodiscard]] std::span<const std::size_t> crossing(std::size_t t) const noexcept { return crossing_[t]; }
  /// The crossing entries of earlier segments whose higher-id particle segment t owns, in key order:
  /// (segment, index into its crossing()).
  [[nodiscard]] std::span<const std::pair<std::size_t, std::size_t>> incoming(std::size_t t) const noexcept {
    return incoming_[t];
  }
  /// The weight of segment t's entries that are not crossing (those ordered_sums computes in its walk);
  /// 0 on one segment.
  [[nodiscard]] double walk_weight(std::size_t t) const noexcept { return walk_weight_[t]; }
  [[nodiscard]] std::size_t crossing_count() const noexcept {
    std::size_t n = 0;
    for (const auto& c : crossing_) {
      n += c.size();
    }
    return n;
  }

 private:
  static constexpr ParticleId no_id = ~ParticleId{0};
  std::size_t size_ = 0;
  std::vector<std::size_t> begin_;     // team + 1 positions
  std::vector<ParticleId> first_id_;   // team + 1 ids (the last: none)
  std::vector<double> walk_weight_;    // team weights
  std::vector<std::vector<std::size_t>> crossing_;
  std::vector<std::vector<std::pair<std::size_t, std::size_t>>> incoming_;
};

/// Entries per block of ordered_sums' walk: their results wait in a buffer small enough for L1.
inline constexpr std::size_t ordered_block = 64;
static_assert(ordered_block <= 256, "ordered_sums lists a block's positions in bytes");

/// A result type that says whether an entry adds anything: has_loads(result), found by argument-dependent
/// lookup (a pair that does not touch, say). ordered_sums passes such a result without loads to neither
/// adder, and lists the others of a block without a branch on it.
template <class Result>
concept SparseLoads = requires(const Result& result) {
  { has_loads(result) } -> std::convertible_to<bool>;
};

/// The positions k < count (below 256: a block's) for which keep(k) holds, in order, written to `out`,
/// which has room for `count`; returns how many. Without a branch on keep(k): whether a contact touches
/// is as good as random, and a branch on it was mispredicted about once per touching contact (callgrind's
/// branch simulation of the unbonded slab: 56,000 a step for 52,000 contacts in the pairs' adding loop).
template <class Keep>
[[nodiscard]] BRECCIA_ALWAYS_INLINE std::size_t list_where(std::size_t count, Keep&& keep, std::uint8_t* out) noexcept {
  std::size_t kept = 0;
  for (std::size_t k = 0; k < count; ++k) {
    out[kept] = static_cast<std::uint8_t>(k);
    kept += keep(k) ? 1 : 0;
  }
  return kept;
}

namespace detail {
template <class Result>
[[nodiscard]] constexpr bool adds_loads(const Result& result) noexcept {
  if constexpr (SparseLoads<Result>) {
    return has_loads(result);
  } else {
    return true;
  }
}
}  // namespace detail

/// Seconds on a monotonic clock (OpenMP's wall clock when there is one): for measuring how long each
/// thread took over its part of a loop.
[[nodiscard]] inline double wall_seconds() noexcept {
#ifdef _OPENMP
  return omp_get_wtime();
#else
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
#endif
}

/// Room for the results of every segment's crossing entries (see ordered_sums).
template <class Result>
void size_crossing(const KeyOrderedSplit& split, std::vector<std::vector<Result>>& crossing) {
  crossing.resize(split.team());
  for (std::size_t s = 0; s < split.team(); ++s) {
    crossing[s].resize(split.crossing(s).size());
  }
}

/// The loads of a key-sorted list summed onto its particles, each particle receiving its terms in key
/// order for any number of threads. Call it inside a parallel region (or outside one: one thread);
/// split.team() segments are shared among the region's threads.
///  - evaluate(slot, positions, count, results): computes the entries at `positions` (ascending) into
///    results[0, count); `slot` (below split.team()) is one no other thread passes at the same time,
///    for tallies kept per thread (their sums must not depend on which thread computed what);
///  - add_lower(p, result), add_higher(p, result): add entry p's loads to its lower-id or higher-id
///    particle (a result without loads adds nothing; of a SparseLoads type, see above, it is not passed
///    to them);
///  - crossing[segment]: room for the results of split.crossing(segment), made by size_crossing before
///    the parallel region;
///  - walk_time: empty, or split.team() numbers that receive the seconds each segment's walk took
///    (WorkShares balances the segments with them).
/// First all segments' crossing entries are computed, shared evenly among the threads; after a barrier
/// each segment adds to its particles the crossing terms of earlier segments (they come first in key
/// order) and then walks its own entries in key order, in blocks: computed, then added.
template <class Result, class Evaluate, class AddLower, class AddHigher>
void ordered_sums(const KeyOrderedSplit& split, std::vector<std::vector<Result>>& crossing, Evaluate&& evaluate,
                  AddLower&& add_lower, AddHigher&& add_higher, std::span<double> walk_time = {}) {
  const std::size_t stride = team_size();
  const std::size_t first = team_member();
  const std::size_t segments = split.team();
  // The crossing entries of all segments, one after another, cut into equal parts, one per thread.
  const std::size_t workers = std::min(stride, segments);
  if (first < workers) {
    const std::size_t total = split.crossing_count();
    const std::size_t from = total * first / workers;
    const std::size_t to = total * (first + 1) / workers;
    std::size_t offset = 0;  // of segment s's crossing entries in the sequence
    for (std::size_t s = 0; s < segments && offset < to; ++s) {
      const auto cross = split.crossing(s);
      const std::size_t lo = std::max(from, offset);
      const std::size_t hi = std::min(to, offset + cross.size());
      if (lo < hi) {
        evaluate(first, cross.data() + (lo - offset), hi - lo, crossing[s].data() + (lo - offset));
      }
      offset += cross.size();
    }
  }
  BRECCIA_OMP(barrier)
  std::array<std::size_t, ordered_block> positions;
  std::array<Result, ordered_block> results;
  [[maybe_unused]] std::array<std::uint8_t, ordered_block> loaded;  // SparseLoads: positions in `results`
  for (std::size_t s = first; s < segments; s += stride) {
    const double start = walk_time.empty() ? 0.0 : wall_seconds();
    for (const auto& [from, k] : split.incoming(s)) {
      if (detail::adds_loads(crossing[from][k])) {
        add_higher(split.crossing(from)[k], crossing[from][k]);
      }
    }
    const auto cross = split.crossing(s);
    const auto add_crossing = [&](std::size_t c) {  // the lower particle's part of crossing entry c
      if (detail::adds_loads(crossing[s][c])) {
        add_lower(cross[c], crossing[s][c]);
      }
    };
    std::size_t next = 0;  // the next crossing entry of segment s
    for (std::size_t block = split.begin(s); block < split.end(s); block += ordered_block) {
      const std::size_t last = std::min(split.end(s), block + ordered_block);
      std::size_t count = 0;
      std::size_t seen = next;
      for (std::size_t p = block; p < last; ++p) {
        if (seen < cross.size() && cross[seen] == p) {
          ++seen;
        } else {
          positions[count++] = p;
        }
      }
      if (count > 0) {
        evaluate(s, positions.data(), count, results.data());
      }
      if constexpr (SparseLoads<Result>) {
        // The results with loads (list_where), and the segment's crossing entries in the block, in key order.
        const std::size_t loaded_count =
            list_where(count, [&](std::size_t k) { return has_loads(results[k]); }, loaded.data());
        for (std::size_t r = 0; r < loaded_count; ++r) {
          const std::size_t k = loaded[r];
          const std::size_t p = positions[k];
          for (; next < cross.size() && cross[next] < p; ++next) {
            add_crossing(next);
          }
          add_lower(p, results[k]);
          add_higher(p, results[k]);
        }
        for (; next < cross.size() && cross[next] < last; ++next) {
          add_crossing(next);
        }
      } else {
        std::size_t k = 0;
        for (std::size_t p = block; p < last; ++p) {
          if (next < cross.size() && cross[next] == p) {
            add_crossing(next);
            ++next;
          } else {
            add_lower(p, results[k]);
            add_higher(p, results[k]);
            ++k;
          }
        }
      }
    }
    if (!walk_time.empty()) {
      walk_time[s] = wall_seconds() - start;
    }
  }
}

/// How a loop's work is shared among its threads, moved towards the share each thread gets through in
/// the same time. The cores of one machine need not run equally fast (a virtual machine's cores, say,
/// change speed for seconds at a time), and a split by expected cost then leaves the faster thread
/// waiting for the slower. After every `window` passes, each thread's speed is its segment's work over
/// the time it took; when shares proportional to these speeds would finish the pass at least `gain`
/// (a fraction) sooner than the present ones, they are taken, and the caller splits its list anew.
/// The shares decide only which thread computes what: ordered_sums' results do not depend on them.
class WorkShares {
 public:
  static constexpr std::size_t default_window = 16;
  static constexpr double default_gain = 0.03;

  /// `window` >= 1 passes between decisions; `gain` in [0, 1).
  explicit WorkShares(std::size_t window = default_window, double gain = default_gain)
      : window_(std::max<std::size_t>(window, 1)), gain_(gain) {}

  /// Equal shares for `team` threads, and nothing measured.
  void reset(std::size_t team) {
    team = std::max<std::size_t>(team, 1);
    shares_.assign(team, 1.0 / static_cast<double>(team));
    work_.assign(shares_.size(), 0.0);
    time_.assign(shares_.size(), 0.0);
    passes_ = 0;
  }
  [[nodiscard]] std::size_t team() const noexcept { return shares_.size(); }
  /// Fractions of the work, one per thread, summing to 1.
  [[nodiscard]] std::span<const double> shares() const noexcept { return shares_; }
  /// How many times the shares changed.
  [[nodiscard]] std::uint64_t changes() const noexcept { return changes_; }

  /// One pass: work[t] (as weighed by the split) took seconds[t]. Returns true when the shares changed.
  bool record(std::span<const double> work, std::span<const double> seconds) {
    return add_pass(work.size(), [&](std::size_t t) { return work[t]; }, seconds);
  }
  /// The same for one ordered_sums pass over `split`: segment t's walk, split.walk_weight(t), took
  /// seconds[t] (ordered_sums' walk_time).
  bool record(const KeyOrderedSplit& split, std::span<const double> seconds) {
    return add_pass(split.team(), [&](std::size_t t) { return split.walk_weight(t); }, seconds);
  }

 private:
  template <class WorkOf>
  bool add_pass(std::size_t team, WorkOf&& work_of, std::span<const double> seconds) {
    if (team != shares_.size() || seconds.size() != team || team < 2) {
      return false;
    }
    for (std::size_t t = 0; t < team; ++t) {
      work_[t] += work_of(t);
      time_[t] += seconds[t];
    }
    return decide();
  }

  bool decide() {
    if (++passes_ < window_) {
      return false;
    }
    passes_ = 0;
    double longest = 0.0;
    double speed_sum = 0.0;
    double work_sum = 0.0;
    bool measured = true;
    for (std::size_t t = 0; t < shares_.size(); ++t) {
      measured = measured && work_[t] > 0.0 && time_[t] > 0.0;
      longest = std::max(longest, time_[t]);
      work_sum += work_[t];
    }
    // The speeds replace the work in place (no allocation in the step); the sums restart from zero.
    std::span<double> speed(work_);
    for (std::size_t t = 0; t < shares_.size(); ++t) {
      speed[t] = measured ? work_[t] / time_[t] : 0.0;
      speed_sum += speed[t];
      time_[t] = 0.0;
    }
    // The same work shared in proportion to the speeds takes work_sum / speed_sum.
    const bool better = measured && work_sum / speed_sum < (1.0 - gain_) * longest;
    if (better) {
      // No share below a quarter of an equal one: a thread stalled for a moment keeps some work.
      const double floor = 0.25 / static_cast<double>(shares_.size());
      double sum = 0.0;
      for (std::size_t t = 0; t < shares_.size(); ++t) {
        shares_[t] = std::max(speed[t] / speed_sum, floor);
        sum += shares_[t];
      }
      for (double& share : shares_) {
        share /= sum;
      }
      ++changes_;
    }
    std::fill(work_.begin(), work_.end(), 0.0);
    return better;
  }

  std::size_t window_;
  double gain_;
  std::vector<double> shares_{1.0};
  std::vector<double> work_{0.0};
  std::vector<double> time_{0.0};
  std::size_t passes_ = 0;
  std::uint64_t changes_ = 0;
};

/// How a simulation shares its pair and bond loops among its threads (Simulation::set_load_balance).
/// The shares decide only which thread computes what; results are the same to the last bit either way.
struct LoadBalance {
  /// Move the shares towards the threads' measured speeds (WorkShares); false: shares by expected cost
  /// alone (a touching pair weighs four that do not, a bond one).
  bool adaptive = true;
  std::size_t window = WorkShares::default_window;  ///< passes between decisions, >= 1
  double gain = WorkShares::default_gain;           ///< least predicted saving, a fraction of a pass, [0, 1)
};

}  // namespace breccia

#endif  // BRECCIA_CORE_PARALLEL_HPP
