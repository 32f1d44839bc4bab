#ifndef BRECCIA_TESTS_SUPPORT_PACKING_HPP
#define BRECCIA_TESTS_SUPPORT_PACKING_HPP

// Helpers shared by the tests and the benchmarks: random non-overlapping sphere sets and brute-force
// reference computations. (The library's own specimen generator is a later part of breccia.)

#include "breccia/core/material.hpp"
#include "breccia/core/neighbor_list.hpp"
#include "breccia/core/particles.hpp"
#include "breccia/core/types.hpp"

#include <algorithm>
#include <numbers>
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

/// A dense packing: random sequential addition to a low solid fraction, then radii grown in small
/// stages, each followed by sweeps that push overlapping pairs apart (and spheres back inside the box),
/// until the solid fraction reaches `fraction` and no overlap exceeds `tolerance` times the smaller radius.
/// A geometric method: no dynamics, no friction.
inline std::vector<Sphere> dense_spheres(std::size_t count, double r_min, double r_max, const Vec3& lo, const Vec3& hi,
                                         double fraction, std::uint64_t seed, double tolerance = 1e-3) {
  const Vec3 extent = hi - lo;
  const double box = extent.x() * extent.y() * extent.z();
  const double mean_volume = 4.0 / 3.0 * pi * (std::pow(r_max, 4) - std::pow(r_min, 4)) / (4.0 * (r_max - r_min));
  const double start = std::min(0.3, fraction);
  const double shrink = std::cbrt(start * box / (static_cast<double>(count) * mean_volume));
  std::vector<Sphere> spheres = random_spheres(count, shrink * r_min, shrink * r_max, lo, hi, seed);
  MaterialTable table;
  table.add({.name = "packing", .youngs_modulus = 1.0, .poisson_ratio = 0.0, .density = 1.0});
  double solid = 0.0;
  for (const Sphere& s : spheres) {
    solid += 4.0 / 3.0 * pi * s.radius * s.radius * s.radius;
  }
  const auto relax = [&](int sweeps) {
    ParticleStore store;
    for (const Sphere& s : spheres) {
      store.add({.position = s.centre, .radius = s.radius}, table);
    }
    VerletList list(0.2 * r_min);
    list.build(store);
    std::vector<Vec3> shift(spheres.size());
    double worst = 0.0;
    for (int sweep = 0; sweep < sweeps; ++sweep) {
      {
        const auto positions = store.position();
        for (std::size_t k = 0; k < spheres.size(); ++k) {
          positions[k] = spheres[k].centre;
        }
        if (list.max_displacement(positions) > 0.5 * list.skin()) {
          list.build(store);
        }
      }
      std::fill(shift.begin(), shift.end(), Vec3::Zero());
      worst = 0.0;
      for (const PairIndex& pair : list.pairs()) {
        Sphere& a = spheres[pair.i];
        Sphere& b = spheres[pair.j];
        const Vec3 d = b.centre - a.centre;
        const double distance = d.norm();
        const double overlap = a.radius + b.radius - distance;
        if (overlap <= 0.0 || distance == 0.0) {
          continue;
        }
        worst = std::max(worst, overlap / std::min(a.radius, b.radius));
        const double wa = b.radius * b.radius * b.radius / (a.radius * a.radius * a.radius + b.radius * b.radius * b.radius);
        shift[pair.i] -= 0.6 * overlap * wa * d / distance;
        shift[pair.j] += 0.6 * overlap * (1.0 - wa) * d / distance;
      }
      for (std::size_t k = 0; k < spheres.size(); ++k) {
        Sphere& s = spheres[k];
        s.centre += shift[k];
        for (int c = 0; c < 3; ++c) {
          s.centre[c] = std::clamp(s.centre[c], lo[c] + s.radius, hi[c] - s.radius);
        }
      }
      if (worst <= tolerance) {
        break;
      }
    }
    return worst;
  };
  for (int stage = 0; stage < 400 && solid < box * fraction; ++stage) {
    const double grow = std::min(1.01, std::cbrt(box * fraction / solid));
    for (Sphere& s : spheres) {
      s.radius *= grow;
    }
    solid *= grow * grow * grow;
    relax(25);
  }
  if (relax(2000) > tolerance) {
    throw std::runtime_error("dense_spheres: overlaps did not relax below the tolerance; ask for a lower fraction");
  }
  return spheres;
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
