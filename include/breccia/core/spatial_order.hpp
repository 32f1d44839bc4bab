#ifndef BRECCIA_CORE_SPATIAL_ORDER_HPP
#define BRECCIA_CORE_SPATIAL_ORDER_HPP

/// An order of points along a space-filling curve (Morton's Z-order: the bits of the three quantised
/// coordinates interleaved), so that points near in space lie near in memory. Particles added in this
/// order get their ids and storage slots in it, and the bond and pair loops, which run in id order,
/// then reach their particles' data from nearby cache lines instead of anywhere in the arrays.

#include "breccia/core/types.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <numeric>
#include <span>
#include <utility>
#include <vector>

namespace breccia {

/// The 63-bit Morton key of cell (ix, iy, iz), each below 2^21: bit b of ix goes to bit 3b, of iy to
/// 3b + 1, of iz to 3b + 2.
[[nodiscard]] constexpr std::uint64_t morton_key(std::uint32_t ix, std::uint32_t iy, std::uint32_t iz) noexcept {
  const auto spread = [](std::uint64_t v) {  // 21 bits to every third bit
    v &= 0x1FFFFFULL;
    v = (v | (v << 32U)) & 0x1F00000000FFFFULL;
    v = (v | (v << 16U)) & 0x1F0000FF0000FFULL;
    v = (v | (v << 8U)) & 0x100F00F00F00F00FULL;
    v = (v | (v << 4U)) & 0x10C30C30C30C30C3ULL;
    v = (v | (v << 2U)) & 0x1249249249249249ULL;
    return v;
  };
  return spread(ix) | (spread(iy) << 1U) | (spread(iz) << 2U);
}

/// The permutation that lists the points in Morton order: order[k] is the index of the k-th point.
/// The bounding box is cut into 2^21 slices per axis; points of one cell keep their given order.
[[nodiscard]] inline std::vector<std::size_t> morton_order(std::span<const Vec3> points) {
  std::vector<std::size_t> order(points.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  if (points.size() < 2) {
    return order;
  }
  Vec3 lo = points[0], hi = points[0];
  for (const Vec3& p : points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  constexpr double cells = 2097151.0;  // 2^21 - 1
  const double span = std::max((hi - lo).maxCoeff(), 1e-300);
  const double scale = cells / span;  // one scale for all axes: cells stay cubes
  std::vector<std::uint64_t> key(points.size());
  for (std::size_t k = 0; k < points.size(); ++k) {
    const Vec3 q = (points[k] - lo) * scale;
    const auto cell = [&](int axis) { return static_cast<std::uint32_t>(std::clamp(std::floor(q[axis]), 0.0, cells)); };
    key[k] = morton_key(cell(0), cell(1), cell(2));
  }
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return key[a] < key[b]; });
  return order;
}

/// Reorders items (spheres, say) into the Morton order of position(item) -> Vec3.
template <class Item, class Position>
void sort_by_morton(std::vector<Item>& items, Position&& position) {
  std::vector<Vec3> points;
  points.reserve(items.size());
  for (const Item& item : items) {
    points.push_back(position(item));
  }
  std::vector<Item> sorted;
  sorted.reserve(items.size());
  for (const std::size_t k : morton_order(points)) {
    sorted.push_back(items[k]);
  }
  items = std::move(sorted);
}

}  // namespace breccia

#endif  // BRECCIA_CORE_SPATIAL_ORDER_HPP
