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
/// taken over them in that order, depends only on ids and positions, not on the storage order (nor on
/// the threads that build the list: each particle lists its higher-id partners from the 27 cells
/// around it, in id order, and consecutive runs of ids are joined in order; no sort of the whole list).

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
#include <utility>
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
      pairs_.clear();
      keys_.clear();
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

    // Each particle, in id order, lists its partners of higher id from its own cell and the 26 around
    // it, sorted by id: the list comes out sorted by pair_key without a sort of the whole. The
    // particles are shared among the threads in consecutive runs of ids, and the runs' lists are
    // joined in order, so the list is the same for any number of threads.
    by_id_.resize(n);
    for (std::size_t a = 0; a < n; ++a) {
      by_id_[a] = static_cast<std::uint32_t>(a);
    }
    if (!std::is_sorted(id.begin(), id.end())) {
      std::sort(by_id_.begin(), by_id_.end(), [&id](std::uint32_t l, std::uint32_t r) { return id[l] < id[r]; });
    }
    const std::size_t team = n > parallel_threshold() ? static_cast<std::size_t>(thread_count()) : 1;
    runs_.resize(team);
    BRECCIA_OMP(parallel num_threads(static_cast<int>(team)) if (team > 1))
    {
      const std::size_t stride = team_size();
      for (std::size_t t = team_member(); t < team; t += stride) {
        std::vector<Entry>& run = runs_[t];
        run.clear();
        std::vector<std::pair<ParticleId, std::uint32_t>> partners;
        for (std::size_t k = n * t / team; k < n * (t + 1) / team; ++k) {
          const std::uint32_t a = by_id_[k];
          const std::size_t c = cell_of_[a];
          const std::array<std::size_t, 3> at{c % dims[0], (c / dims[0]) % dims[1], c / (dims[0] * dims[1])};
          std::array<std::size_t, 3> from{}, to{};
          for (int d = 0; d < 3; ++d) {
            from[d] = at[d] > 0 ? at[d] - 1 : 0;
            to[d] = std::min(dims[d] - 1, at[d] + 1);
          }
          partners.clear();
          for (std::size_t cz = from[2]; cz <= to[2]; ++cz) {
            for (std::size_t cy = from[1]; cy <= to[1]; ++cy) {
              for (std::size_t cx = from[0]; cx <= to[0]; ++cx) {
                const std::size_t e = (cz * dims[1] + cy) * dims[0] + cx;
                for (std::size_t q = cell_start_[e]; q < cell_start_[e + 1]; ++q) {
                  const std::uint32_t b = cell_members_[q];
                  if (id[b] <= id[a]) {
                    continue;
                  }
                  const double reach = radius[a] + radius[b] + skin_;
                  if ((x[b] - x[a]).squaredNorm() < reach * reach) {
                    partners.push_back({id[b], b});
                  }
                }
              }
            }
          }
          std::sort(partners.begin(), partners.end());
          for (const auto& [partner, b] : partners) {
            run.push_back({pair_key(id[a], partner), a, b});
          }
        }
      }
    }
    std::size_t total = 0;
    for (const std::vector<Entry>& run : runs_) {
      total += run.size();
    }
    pairs_.resize(total);
    keys_.resize(total);
    std::size_t p = 0;
    for (std::vector<Entry>& run : runs_) {
      for (const Entry& e : run) {
        pairs_[p] = {e.i, e.j};
        keys_[p] = e.key;
        ++p;
      }
      std::vector<Entry>().swap(run);  // build scratch: 16 bytes a pair not held between builds
    }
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

  double skin_ = 1e-4;
  std::vector<Vec3> reference_;
  std::vector<PairIndex> pairs_;
  std::vector<std::uint64_t> keys_;
  std::vector<std::uint32_t> cell_of_;
  std::vector<std::size_t> cell_start_;
  std::vector<std::size_t> fill_;
  std::vector<std::uint32_t> cell_members_;
  std::vector<std::uint32_t> by_id_;      // storage indices in id order
  std::vector<std::vector<Entry>> runs_;  // per thread: the pairs of its run of ids
  std::uint64_t build_count_ = 0;
};

}  // namespace breccia

#endif  // BRECCIA_CORE_NEIGHBOR_LIST_HPP
