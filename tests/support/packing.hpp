#ifndef BRECCIA_TESTS_SUPPORT_PACKING_HPP
#define BRECCIA_TESTS_SUPPORT_PACKING_HPP

// Helpers shared by the tests and the benchmarks: random non-overlapping sphere sets and brute-force
// reference computations. (The library's own specimen generator is a later part of breccia.)

#include "breccia/core/particles.hpp"
#include "breccia/core/types.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <set>
#include <span>
#include <stdexcept>
#include <vector>

namespace breccia::testing {

struct Sphere {
  Vec3 centre;
  double radius;
};

/// Random sequential addition: spheres with radii uniform in [r_min, r_max] placed at random in the box
/// [lo, hi] (wholly inside it) without overlapping, until `count` are placed. Deterministic for a seed.
inline std::vector<Sphere> random_spheres(std::size_t count, double r_min, double r_max, const Vec3& lo, const Vec3& hi,
                                          std::uint64_t seed, double min_gap = 0.0) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<Sphere> placed;
  placed.reserve(count);
  const double cell = 2.0 * r_max + min_gap;
  const Vec3 extent = hi - lo;
  const auto dims = [&](int k) { return std::max<std::size_t>(1, static_cast<std::size_t>(extent[k] / cell)); };
  const std::size_t nx = dims(0), ny = dims(1), nz = dims(2);
  std::vector<std::vector<std::uint32_t>> grid(nx * ny * nz);
  const auto cell_of = [&](const Vec3& x, int k, std::size_t n) {
    return std::min(n - 1, static_cast<std::size_t>(std::max(0.0, (x[k] - lo[k]) / extent[k] * static_cast<double>(n))));
  };
  std::size_t attempts = 0;
  while (placed.size() < count) {
    if (++attempts > 2000 * count + 100000) {
      throw std::runtime_error("random_spheres: box too small for the requested number of spheres");
    }
    const double r = r_min + (r_max - r_min) * unit(rng);
    Vec3 x;
    for (int k = 0; k < 3; ++k) {
      x[k] = lo[k] + r + (extent[k] - 2.0 * r) * unit(rng);
    }
    const std::size_t cx = cell_of(x, 0, nx), cy = cell_of(x, 1, ny), cz = cell_of(x, 2, nz);
    bool free = true;
    for (std::size_t z = (cz > 0 ? cz - 1 : 0); free && z <= std::min(nz - 1, cz + 1); ++z) {
      for (std::size_t y = (cy > 0 ? cy - 1 : 0); free && y <= std::min(ny - 1, cy + 1); ++y) {
        for (std::size_t xx = (cx > 0 ? cx - 1 : 0); free && xx <= std::min(nx - 1, cx + 1); ++xx) {
          for (const std::uint32_t other : grid[(z * ny + y) * nx + xx]) {
            const double reach = r + placed[other].radius + min_gap;
            if ((placed[other].centre - x).squaredNorm() < reach * reach) {
              free = false;
              break;
            }
          }
        }
      }
    }
    if (free) {
      grid[(cz * ny + cy) * nx + cx].push_back(static_cast<std::uint32_t>(placed.size()));
      placed.push_back({x, r});
    }
  }
  return placed;
}

/// Every pair (by key) with |x_a - x_b| < R_a + R_b + gap, by checking all pairs.
inline std::set<std::uint64_t> brute_force_pairs(std::span<const Vec3> x, std::span<const double> r,
                                                 std::span<const ParticleId> id, double gap) {
  std::set<std::uint64_t> out;
  for (std::size_t a = 0; a < x.size(); ++a) {
    for (std::size_t b = a + 1; b < x.size(); ++b) {
      const double reach = r[a] + r[b] + gap;
      if ((x[a] - x[b]).squaredNorm() < reach * reach) {
        out.insert(pair_key(id[a], id[b]));
      }
    }
  }
  return out;
}

inline std::set<std::uint64_t> brute_force_pairs(const ParticleStore& particles, double gap) {
  return brute_force_pairs(particles.position(), particles.radius(), particles.id(), gap);
}

}  // namespace breccia::testing

#endif  // BRECCIA_TESTS_SUPPORT_PACKING_HPP
