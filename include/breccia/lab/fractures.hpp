#ifndef BRECCIA_LAB_FRACTURES_HPP
#define BRECCIA_LAB_FRACTURES_HPP

/// Main fractures from the broken bonds of a slab with holes, counted as the study counts them by eye
/// in its Figs. 9 and 11-13: each crack that runs out from a hole's wall is one fracture, so a straight
/// fracture through a hole along sigma1 is two (its two wings).
///
///  1. The broken bonds (their midpoints, in the slab's plane) are joined into cracks: two lie in one
///     crack when they are at most `link` apart (a crack's bonds lie about a particle diameter apart).
///  2. A crack with a bond within `link` of a hole's wall starts at that hole.
///  3. Around each hole, the bonds of the cracks that start there are taken outside a ring of width
///     `ring` round its wall (where a hole's wall crumbles, every crack meets every other), and only
///     those nearer to this hole's wall than to any other's (a crack between two holes is split at
///     the midline). Joined again with `link`, each piece that starts at the ring's edge is a branch.
///  4. A branch that reaches `min_length` beyond the wall is a main fracture. Its direction is the mean
///     of the unit vectors from the hole's centre to its bonds; its angle to sigma1 is the acute angle
///     between that direction and sigma1's axis, in [0, pi/2].

#include "breccia/core/error.hpp"
#include "breccia/core/types.hpp"
#include "breccia/specimen/packing.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <numbers>
#include <numeric>
#include <span>
#include <unordered_map>
#include <utility>
#include <vector>

namespace breccia::lab {

struct FractureParameters {
  double link = 5e-3;         ///< broken bonds at most this far apart lie in one crack (m), > 0
  double ring = 5e-3;         ///< width of the ring round a hole's wall left out when branches are split (m), >= 0
  double min_length = 10e-3;  ///< a branch reaching this far beyond the wall is a main fracture (m), > 0
};

struct Fracture {
  std::size_t hole = 0;           ///< the hole it runs from
  std::size_t bonds = 0;          ///< broken bonds in it
  double length = 0.0;            ///< distance of its farthest bond from the hole's wall (m)
  double tip_x = 0.0, tip_y = 0.0;  ///< that bond's midpoint (m)
  double azimuth = 0.0;           ///< its direction from the hole's centre, from +x towards +y (rad), (-pi, pi]
  double angle_to_sigma1 = 0.0;   ///< acute angle between its direction and sigma1's axis (rad), [0, pi/2]
};

struct FractureReport {
  std::vector<Fracture> fractures;  ///< main fractures, by hole, each hole's by decreasing length
  /// Indices of the broken bonds in cracks that start at a hole (the hydraulic fractures and their
  /// side cracks), ascending.
  std::vector<std::size_t> attached;
  /// The longest main fracture, or fractures.size() when there is none.
  [[nodiscard]] std::size_t longest() const noexcept {
    std::size_t best = fractures.size();
    for (std::size_t k = 0; k < fractures.size(); ++k) {
      if (best == fractures.size() || fractures[k].length > fractures[best].length) {
        best = k;
      }
    }
    return best;
  }
};

namespace detail {

/// Union-find over indices with path halving.
class DisjointSets {
 public:
  explicit DisjointSets(std::size_t n) : parent_(n) { std::iota(parent_.begin(), parent_.end(), std::size_t{0}); }
  std::size_t find(std::size_t a) {
    while (parent_[a] != a) {
      parent_[a] = parent_[parent_[a]];
      a = parent_[a];
    }
    return a;
  }
  void join(std::size_t a, std::size_t b) {
    a = find(a);
    b = find(b);
    if (a != b) {
      parent_[std::max(a, b)] = std::min(a, b);  // the smaller index is the root: the result is order-free
    }
  }

 private:
  std::vector<std::size_t> parent_;
};

/// Joins the chosen points (indices into points) lying at most `link` apart in x, y; returns each one's
/// root, the smallest position in `chosen` of its set.
[[nodiscard]] inline std::vector<std::size_t> join_points(std::span<const Vec3> points, std::span<const std::size_t> chosen,
                                                          double link) {
  DisjointSets sets(chosen.size());
  std::unordered_map<std::int64_t, std::vector<std::size_t>> cells;
  const auto key = [](std::int64_t i, std::int64_t j) { return i * 4'000'037 + j; };
  const auto cell = [link](double v) { return static_cast<std::int64_t>(std::floor(v / link)); };
  for (std::size_t k = 0; k < chosen.size(); ++k) {
    const Vec3& p = points[chosen[k]];
    cells[key(cell(p.x()), cell(p.y()))].push_back(k);
  }
  for (std::size_t k = 0; k < chosen.size(); ++k) {
    const Vec3& p = points[chosen[k]];
    const std::int64_t ci = cell(p.x()), cj = cell(p.y());
    for (std::int64_t di = -1; di <= 1; ++di) {
      for (std::int64_t dj = -1; dj <= 1; ++dj) {
        const auto found = cells.find(key(ci + di, cj + dj));
        if (found == cells.end()) {
          continue;
        }
        for (const std::size_t m : found->second) {
          const Vec3& q = points[chosen[m]];
          if (m > k && std::hypot(p.x() - q.x(), p.y() - q.y()) <= link) {
            sets.join(k, m);
          }
        }
      }
    }
  }
  std::vector<std::size_t> root(chosen.size());
  for (std::size_t k = 0; k < chosen.size(); ++k) {
    root[k] = sets.find(k);
  }
  return root;
}

}  // namespace detail

/// The main fractures among broken bonds at `points` (midpoints; z is ignored) of a slab with holes;
/// sigma1_azimuth is sigma1's direction in the slab's plane, from +x towards +y (rad).
[[nodiscard]] inline FractureReport find_fractures(std::span<const Vec3> points, std::span<const specimen::Hole> holes,
                                                   double sigma1_azimuth, const FractureParameters& p = {}) {
  require_positive("FractureParameters.link", p.link);
  require_non_negative("FractureParameters.ring", p.ring);
  require_positive("FractureParameters.min_length", p.min_length);
  require_finite("sigma1_azimuth", sigma1_azimuth);
  const auto wall_distance = [&](const Vec3& x, std::size_t h) {
    return std::hypot(x.x() - holes[h].x, x.y() - holes[h].y) - holes[h].radius;
  };
  FractureReport report;
  std::vector<std::size_t> all(points.size());
  std::iota(all.begin(), all.end(), std::size_t{0});
  const std::vector<std::size_t> crack = detail::join_points(points, all, p.link);
  // cracks that start at each hole (marked at their roots), and the bonds in any of them
  std::vector<std::vector<std::uint8_t>> starts(holes.size(), std::vector<std::uint8_t>(points.size(), 0));
  for (std::size_t k = 0; k < points.size(); ++k) {
    for (std::size_t h = 0; h < holes.size(); ++h) {
      if (wall_distance(points[k], h) <= p.link) {
        starts[h][crack[k]] = 1;
      }
    }
  }
  for (std::size_t k = 0; k < points.size(); ++k) {
    if (std::any_of(starts.begin(), starts.end(), [&](const std::vector<std::uint8_t>& s) { return s[crack[k]] != 0; })) {
      report.attached.push_back(k);
    }
  }
  for (std::size_t h = 0; h < holes.size(); ++h) {
    std::vector<std::size_t> near;  // this hole's bonds outside the ring
    for (std::size_t k = 0; k < points.size(); ++k) {
      const double d = wall_distance(points[k], h);
      if (starts[h][crack[k]] == 0 || d <= p.ring) {
        continue;
      }
      bool nearest = true;
      for (std::size_t o = 0; o < holes.size(); ++o) {
        nearest = nearest && (o == h || wall_distance(points[k], o) > d);
      }
      if (nearest) {
        near.push_back(k);
      }
    }
    const std::vector<std::size_t> branch = detail::join_points(points, near, p.link);
    // one pass over the bonds, each adding to its branch (indexed by the branch's root)
    std::vector<Fracture> branches(near.size());
    std::vector<double> inner(near.size(), std::numeric_limits<double>::infinity()), ux(near.size(), 0.0),
        uy(near.size(), 0.0);
    for (std::size_t m = 0; m < near.size(); ++m) {
      Fracture& f = branches[branch[m]];
      const Vec3& x = points[near[m]];
      const double d = wall_distance(x, h);
      inner[branch[m]] = std::min(inner[branch[m]], d);
      if (d > f.length) {
        f.length = d;
        f.tip_x = x.x();
        f.tip_y = x.y();
      }
      const double r = d + holes[h].radius;
      ux[branch[m]] += (x.x() - holes[h].x) / r;
      uy[branch[m]] += (x.y() - holes[h].y) / r;
      ++f.bonds;
    }
    std::vector<Fracture> found;
    for (std::size_t b = 0; b < near.size(); ++b) {
      Fracture& f = branches[b];
      if (f.bonds == 0 || inner[b] > p.ring + p.link || f.length < p.min_length) {
        continue;  // not a branch's root, not starting at the ring's edge, or too short
      }
      f.hole = h;
      f.azimuth = std::atan2(uy[b], ux[b]);
      const double a = std::fmod(std::abs(f.azimuth - sigma1_azimuth), pi);
      f.angle_to_sigma1 = std::min(a, pi - a);
      found.push_back(f);
    }
    std::stable_sort(found.begin(), found.end(), [](const Fracture& a, const Fracture& b) { return a.length > b.length; });
    report.fractures.insert(report.fractures.end(), found.begin(), found.end());
  }
  return report;
}

/// Where the rock first broke round its holes: the first `count` bonds (by time) broken at or after
/// `since` whose midpoints lie within `reach` of a hole's wall, each taken with the hole whose wall is
/// nearest. Their axis is the mean of their azimuths about that hole's centre on doubled angles (a
/// crack through a hole has two wings half a turn apart and one axis); the mean resultant length R of
/// the doubled angles says how closely they gather on it: 1 when all lie on one axis, cos 2 delta when
/// they lie delta either side of it, about 0 when they are spread round the wall.
struct FirstBreaks {
  std::size_t count = 0;                                      ///< breaks found (at most the number asked for)
  std::size_t hole = 0;                                       ///< the hole of the first of them
  double first_time = 0.0;                                    ///< s, the first one's time
  double last_time = 0.0;                                     ///< s, the last one's time
  double axis = 0.0;                                          ///< their axis, from +x towards +y (rad), (-pi/2, pi/2]
  double concentration = 0.0;                                 ///< R, in [0, 1]
  double depth_min = 0.0, depth_mean = 0.0, depth_max = 0.0;  ///< their distance behind the wall (m)
  std::vector<std::pair<std::uint8_t, std::size_t>> modes;    ///< each failure code and its count, by code
};

/// The first breaks (FirstBreaks) among `breaks`, records with `time` (s), `midpoint` (m; z is ignored)
/// and `mode` (a failure code), such as Simulation::breaks().
template <class Breaks>
[[nodiscard]] FirstBreaks first_breaks(const Breaks& breaks, std::span<const specimen::Hole> holes, double since,
                                       std::size_t count = 10, double reach = 10e-3) {
  if (holes.empty()) {
    throw InputError("breccia: first_breaks: holes is empty; give at least one hole");
  }
  require_finite("since", since);
  require_positive("reach", reach);
  if (count == 0) {
    breccia::detail::fail_range("count", 0.0, "[1, inf)");
  }
  struct Near {
    double time;
    std::size_t index, hole;
    double depth, azimuth;
    std::uint8_t mode;
  };
  std::vector<Near> near;
  std::size_t index = 0;
  for (const auto& b : breaks) {
    const double x = b.midpoint.x(), y = b.midpoint.y();
    std::size_t best = 0;
    double depth = std::numeric_limits<double>::infinity();
    for (std::size_t h = 0; h < holes.size(); ++h) {
      const double d = std::hypot(x - holes[h].x, y - holes[h].y) - holes[h].radius;
      if (d < depth) {
        depth = d;
        best = h;
      }
    }
    if (b.time >= since && depth <= reach) {
      near.push_back({b.time, index, best, std::max(depth, 0.0), std::atan2(y - holes[best].y, x - holes[best].x),
                      static_cast<std::uint8_t>(b.mode)});
    }
    ++index;
  }
  const std::size_t n = std::min(count, near.size());
  std::partial_sort(
      near.begin(), near.begin() + static_cast<std::ptrdiff_t>(n), near.end(),
      [](const Near& a, const Near& b) { return a.time < b.time || (a.time == b.time && a.index < b.index); });
  FirstBreaks r;
  r.count = n;
  if (n == 0) {
    return r;
  }
  double c = 0.0, s = 0.0, depth = 0.0;
  r.hole = near[0].hole;
  r.first_time = near[0].time;
  r.last_time = near[n - 1].time;
  r.depth_min = std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < n; ++k) {
    c += std::cos(2.0 * near[k].azimuth);
    s += std::sin(2.0 * near[k].azimuth);
    depth += near[k].depth;
    r.depth_min = std::min(r.depth_min, near[k].depth);
    r.depth_max = std::max(r.depth_max, near[k].depth);
    const auto m = std::find_if(r.modes.begin(), r.modes.end(), [&](const auto& e) { return e.first == near[k].mode; });
    if (m == r.modes.end()) {
      r.modes.emplace_back(near[k].mode, 1);
    } else {
      ++m->second;
    }
  }
  std::sort(r.modes.begin(), r.modes.end());
  c /= static_cast<double>(n);
  s /= static_cast<double>(n);
  r.depth_mean = depth / static_cast<double>(n);
  r.concentration = std::min(1.0, std::hypot(c, s));
  r.axis = 0.5 * std::atan2(s, c);
  if (r.axis <= -0.5 * std::numbers::pi) {
    r.axis += std::numbers::pi;
  }
  return r;
}

}  // namespace breccia::lab

#endif  // BRECCIA_LAB_FRACTURES_HPP
