#ifndef BRECCIA_CORE_NEIGHBOR_LIST_HPP
#define BRECCIA_CORE_NEIGHBOR_LIST_HPP

/// Verlet neighbour list built with a cell list.
///
/// A pair (a, b) is listed when the gap between the two spheres is below the skin:
///     |x_a - x_b| < R_a + R_b + skin.
/// No pair that comes into contact can be missing as long as no particle has moved more than skin/2
/// since the build (two particles closing in on each other by at most skin/2 each): the owner rebuilds
/// when max_displacement() exceeds skin/2 (Verlet 1967; Allen & Tildesley, "Computer Simulation of
/// Liquids", sec. 5.3).
///
/// Pairs are oriented by id (i has the lower id) and sorted by pair_key, so their order, and any sum
/// taken over them in that order, depends only on ids and positions, not on the storage order nor on
/// the number of threads that build the list.

#include "breccia/core/error.hpp"
#include "breccia/core/parallel.hpp"
#include "breccia/core/particles.hpp"
#include "breccia/core/types.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace breccia {

/// Storage indices of a listed pair; i holds the lower id.
struct PairIndex {
  std::uint32_t i = 0;
  std::uint32_t j = 0;
  template <class Archive, class Self>
  static void fields(Archive& a, Self& s) {
    a(s.i, s.j);
  }
};

class VerletList {
 public:
  VerletList() = default;
  explicit VerletList(double skin) { set_skin(skin); }

  /// Sets the skin (m), > 0. Takes effect at the next build.
  void set_skin(double skin) {
    require_positive("neighbour list skin", skin);
    skin_ = skin;
  }
  [[nodiscard]] double skin() const noexcept { return skin_; }

  /// Lists every pair whose gap is below the skin, and records the positions used.
  void build(const ParticleStore& particles) {
    const std::size_t n = particles.size();
    const auto x = particles.position();
    const auto radius = particles.radius();
    const auto id = particles.id();
    reference_.assign(x.begin(), x.end());
    ++build_count_;
    if (n < 2) {
      runs_.assign(1, {});
      publish();
      return;
    }

    double max_radius = 0.0;
    Vec3 lo = x[0];
    Vec3 hi = x[0];
    for (std::size_t a = 0; a < n; ++a) {
      max_radius = std::max(max_radius, radius[a]);
      lo = lo.cwiseMin(x[a]);
      hi = hi.cwiseMax(x[a]);
    }
    // Cells at least as wide as the longest listed distance, so that every pair lies in adjacent cells.
    double cell = 2.0 * max_radius + skin_;
    const Vec3 extent = hi - lo;
    std::array<std::size_t, 3> dims{};
    const double max_cells = 8.0 * static_cast<double>(n) + 27.0;
    for (;;) {
      double total = 1.0;
      for (int k = 0; k < 3; ++k) {
        total *= std::max(1.0, std::floor(extent[k] / cell));  // in doubles: a huge cloud must not overflow
      }
      if (total <= max_cells) {
        break;
      }
      cell *= std::cbrt(total / max_cells) * 1.01;  // sparse cloud: fewer, larger cells
    }
    for (int k = 0; k < 3; ++k) {
      dims[k] = static_cast<std::size_t>(std::max(1.0, std::floor(extent[k] / cell)));
    }
    std::array<double, 3> inverse_width{};
    for (int k = 0; k < 3; ++k) {
      // dims[k] cells span the extent exactly; each is at least `cell` wide.
      inverse_width[k] = extent[k] > 0.0 ? static_cast<double>(dims[k]) / extent[k] : 0.0;
    }
    const std::size_t cell_count = dims[0] * dims[1] * dims[2];

    // Counting sort of the particles into cells.
    cell_of_.resize(n);
    cell_start_.assign(cell_count + 1, 0);
    for (std::size_t a = 0; a < n; ++a) {
      std::array<std::size_t, 3> c{};
      for (int k = 0; k < 3; ++k) {
        const double s = (x[a][k] - lo[k]) * inverse_width[k];
        c[k] = std::min(dims[k] - 1, static_cast<std::size_t>(std::max(0.0, s)));
      }
      cell_of_[a] = static_cast<std::uint32_t>((c[2] * dims[1] + c[1]) * dims[0] + c[0]);
      ++cell_start_[cell_of_[a] + 1];
    }
    for (std::size_t c = 0; c < cell_count; ++c) {
      cell_start_[c + 1] += cell_start_[c];
    }
    cell_members_.resize(n);
    fill_.assign(cell_start_.begin(), cell_start_.end() - 1);
    for (std::size_t a = 0; a < n; ++a) {
      cell_members_[fill_[cell_of_[a]]++] = static_cast<std::uint32_t>(a);
    }

    // Half stencil: the cell itself (pairs after a) and 13 of its 26 neighbours. The cells are shared
    // among the threads in consecutive runs; each thread sorts its run's pairs by key, and the runs
    // are merged. Every pair is found exactly once whatever the runs, and keys are unique, so the list
    // is the same for any number of threads.
    const std::size_t team = n > parallel_threshold() ? static_cast<std::size_t>(thread_count()) : 1;
    runs_.resize(team);
    // The runs are cut so that each has about the same number of candidate pairs, not of cells: in a
    // slab two or three cells thick, the bottom layer's cells see the layer above them and the top
    // layer's see nothing above, and runs of equal length would leave one thread with most of the work.
    run_start_.assign(team + 1, cell_count);
    run_start_[0] = 0;
    if (team > 1) {
      const auto members = [&](std::size_t c) { return static_cast<double>(cell_start_[c + 1] - cell_start_[c]); };
      const auto candidates = [&](std::size_t c) {
        const std::size_t cx = c % dims[0];
        const std::size_t cy = (c / dims[0]) % dims[1];
        const std::size_t cz = c / (dims[0] * dims[1]);
        double around = 0.5 * (members(c) - 1.0);
        for (const auto& offset : half_stencil) {
          const std::ptrdiff_t nx = static_cast<std::ptrdiff_t>(cx) + offset[0];
          const std::ptrdiff_t ny = static_cast<std::ptrdiff_t>(cy) + offset[1];
          const std::ptrdiff_t nz = static_cast<std::ptrdiff_t>(cz) + offset[2];
          if (nx >= 0 && ny >= 0 && nz >= 0 && nx < static_cast<std::ptrdiff_t>(dims[0]) &&
              ny < static_cast<std::ptrdiff_t>(dims[1]) && nz < static_cast<std::ptrdiff_t>(dims[2])) {
            around += members((static_cast<std::size_t>(nz) * dims[1] + static_cast<std::size_t>(ny)) * dims[0] +
                              static_cast<std::size_t>(nx));
          }
        }
        return members(c) * around;
      };
      std::vector<double> work(cell_count);
      double total = 0.0;
      for (std::size_t c = 0; c < cell_count; ++c) {
        work[c] = candidates(c);
        total += work[c];
      }
      double done = 0.0;
      std::size_t t = 1;
      for (std::size_t c = 0; c < cell_count && t < team; ++c) {
        done += work[c];
        while (t < team && done >= total * static_cast<double>(t) / static_cast<double>(team)) {
          run_start_[t++] = c + 1;
        }
      }
    }
    BRECCIA_OMP(parallel num_threads(static_cast<int>(team)) if (team > 1))
    {
      for (std::size_t t = team_member(); t < team; t += team_size()) {
        // A vector of this thread's own: the threads' vectors in runs_ share a cache line, and every
        // push_back writes its vector's end.
        std::vector<Entry> run;
        const auto examine = [&](std::uint32_t a, std::uint32_t b) {
          const double reach = radius[a] + radius[b] + skin_;
          if ((x[b] - x[a]).squaredNorm() < reach * reach) {
            const bool a_first = id[a] < id[b];
            run.push_back({pair_key(id[a], id[b]), a_first ? a : b, a_first ? b : a});
          }
        };
        for (std::size_t c = run_start_[t]; c < run_start_[t + 1]; ++c) {
          const std::size_t cx = c % dims[0];
          const std::size_t cy = (c / dims[0]) % dims[1];
          const std::size_t cz = c / (dims[0] * dims[1]);
          for (std::size_t p = cell_start_[c]; p < cell_start_[c + 1]; ++p) {
            const std::uint32_t a = cell_members_[p];
            for (std::size_t q = p + 1; q < cell_start_[c + 1]; ++q) {
              examine(a, cell_members_[q]);
            }
            for (const auto& offset : half_stencil) {
              const std::ptrdiff_t nx = static_cast<std::ptrdiff_t>(cx) + offset[0];
              const std::ptrdiff_t ny = static_cast<std::ptrdiff_t>(cy) + offset[1];
              const std::ptrdiff_t nz = static_cast<std::ptrdiff_t>(cz) + offset[2];
              if (nx < 0 || ny < 0 || nz < 0 || nx >= static_cast<std::ptrdiff_t>(dims[0]) ||
                  ny >= static_cast<std::ptrdiff_t>(dims[1]) || nz >= static_cast<std::ptrdiff_t>(dims[2])) {
                continue;
              }
              const std::size_t d =
                  (static_cast<std::size_t>(nz) * dims[1] + static_cast<std::size_t>(ny)) * dims[0] +
                  static_cast<std::size_t>(nx);
              for (std::size_t q = cell_start_[d]; q < cell_start_[d + 1]; ++q) {
                examine(a, cell_members_[q]);
              }
            }
          }
        }
        std::sort(run.begin(), run.end(), [](const Entry& l, const Entry& r) { return l.key < r.key; });
        runs_[t] = std::move(run);
      }
    }
    publish();
  }

  /// Largest displacement of any particle since the last build (m). The positions must be those of the
  /// same particles in the same storage order as at the build.
  [[nodiscard]] double max_displacement(std::span<const Vec3> positions) const noexcept {
    double largest = 0.0;
    const std::size_t n = std::min(positions.size(), reference_.size());
    for (std::size_t a = 0; a < n; ++a) {
      largest = std::max(largest, (positions[a] - reference_[a]).squaredNorm());
    }
    return std::sqrt(largest);
  }

  /// The positions the list was built from.
  [[nodiscard]] std::span<const Vec3> reference_positions() const noexcept { return reference_; }
  [[nodiscard]] std::span<const PairIndex> pairs() const noexcept { return pairs_; }
  [[nodiscard]] std::span<const std::uint64_t> keys() const noexcept { return keys_; }
  [[nodiscard]] std::size_t size() const noexcept { return pairs_.size(); }
  [[nodiscard]] std::uint64_t build_count() const noexcept { return build_count_; }

  /// What a later step depends on (the skin, the positions of the last build, its pairs), for
  /// checkpoints (core/archive.hpp); the cell arrays are scratch of a build.
  template <class Archive, class Self>
  static void fields(Archive& a, Self& s) {
    a(s.skin_, s.reference_, s.pairs_, s.keys_, s.build_count_);
  }

 private:
  struct Entry {
    std::uint64_t key;
    std::uint32_t i;
    std::uint32_t j;
  };

  static constexpr std::array<std::array<int, 3>, 13> half_stencil{{{1, 0, 0},
                                                                    {-1, 1, 0},
                                                                    {0, 1, 0},
                                                                    {1, 1, 0},
                                                                    {-1, -1, 1},
                                                                    {0, -1, 1},
                                                                    {1, -1, 1},
                                                                    {-1, 0, 1},
                                                                    {0, 0, 1},
                                                                    {1, 0, 1},
                                                                    {-1, 1, 1},
                                                                    {0, 1, 1},
                                                                    {1, 1, 1}}};

  /// The runs, each sorted by key, merged into pairs_ and keys_: all but the first merged into one
  /// run, which is then merged with the first straight into the list (one run: copied). The runs are
  /// then freed, as build scratch not held between builds.
  void publish() {
    const auto by_key = [](const Entry& l, const Entry& r) { return l.key < r.key; };
    std::vector<Entry> rest;
    for (std::size_t t = 1; t < runs_.size(); ++t) {
      if (rest.empty()) {
        rest.swap(runs_[t]);
      } else {
        std::vector<Entry> merged(rest.size() + runs_[t].size());
        std::merge(rest.begin(), rest.end(), runs_[t].begin(), runs_[t].end(), merged.begin(), by_key);
        rest.swap(merged);
      }
      std::vector<Entry>().swap(runs_[t]);
    }
    const std::vector<Entry>& first = runs_[0];  // build() leaves at least one run
    pairs_.resize(first.size() + rest.size());
    keys_.resize(pairs_.size());
    std::size_t a = 0;
    std::size_t b = 0;
    for (std::size_t p = 0; p < pairs_.size(); ++p) {
      const bool from_first = b == rest.size() || (a < first.size() && first[a].key < rest[b].key);
      const Entry& e = from_first ? first[a++] : rest[b++];
      pairs_[p] = {e.i, e.j};
      keys_[p] = e.key;
    }
    for (std::vector<Entry>& run : runs_) {
      std::vector<Entry>().swap(run);
    }
  }

  double skin_ = 1e-4;
  std::vector<Vec3> reference_;
  std::vector<PairIndex> pairs_;
  std::vector<std::uint64_t> keys_;
  std::vector<std::uint32_t> cell_of_;
  std::vector<std::size_t> cell_start_;
  std::vector<std::size_t> fill_;
  std::vector<std::uint32_t> cell_members_;
  std::vector<std::vector<Entry>> runs_;  // per thread: the pairs of its run of cells
  std::vector<std::size_t> run_start_;   // the first cell of each run, and cell_count
  std::uint64_t build_count_ = 0;
};

}  // namespace breccia

#endif  // BRECCIA_CORE_NEIGHBOR_LIST_HPP
