#ifndef BRECCIA_SPECIMEN_PACKING_HPP
#define BRECCIA_SPECIMEN_PACKING_HPP

/// Dense random packings of polydisperse spheres by frictionless radius expansion.
///
/// 1. Radii are drawn uniform by number in [r_min, r_max] until their volume reaches (1 - n) V of the
///    container (n the target porosity), so the count follows from the porosity.
/// 2. The centres are placed uniformly at random in the container, the radii scaled by s < 1 so that
///    the solid fraction starts low; overlaps are allowed.
/// 3. The radii grow in stages (s -> 1). After each growth the soft-sphere energy
///        U = 1/2 sum_pairs max(0, s(R_i + R_j) - |x_i - x_j|)^2 + 1/2 sum_walls max(0, s R_i - d_wall)^2
///    is relaxed with FIRE (Bitzek, Koskinen, Gaehler, Moseler & Gumbsch 2006, Phys. Rev. Lett. 97,
///    170201) until the largest overlap is below the stage's tolerance (a fraction of the smaller
///    radius). This is the frictionless compression-to-jamming protocol of O'Hern, Silbert, Liu &
///    Nagel (2003, Phys. Rev. E 68, 011306), stopped at the target density instead of at jamming; it
///    works while the target solid fraction is below the container's jamming fraction.
/// 4. Floaters (spheres with no neighbour within the bonding reach lambda_c (R_i + R_j), which would get
///    no bond) are removed by default, and the porosity is reported after removal.
/// 5. The spheres are listed in Morton order (core/spatial_order.hpp), so that a simulation that adds
///    them in this order has neighbours near each other in memory.
///
/// Everything is serial and driven by one seeded generator: the same parameters and seed give the
/// same packing, bit for bit. Between two growth stages the packer's whole state is a PackingStage
/// (PackingProgress::after_stage hands it out); a pack() resumed from one (PackingProgress::resume) ends
/// with the same spheres, bit for bit, as one that never stopped.

#include "breccia/core/error.hpp"
#include "breccia/core/spatial_order.hpp"
#include "breccia/core/types.hpp"
#include "breccia/specimen/shapes.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <limits>
#include <numbers>
#include <numeric>
#include <random>
#include <span>
#include <string>
#include <utility>
#include <vector>

namespace breccia::specimen {

struct Sphere {
  Vec3 centre = Vec3::Zero();
  double radius = 0.0;
};

enum class Floaters : std::uint8_t { remove, keep };

struct PackingParameters {
  double min_radius = 0.5e-3;   ///< r_min (m), > 0
  double max_radius = 2.0e-3;   ///< r_max (m), >= r_min
  double porosity = 0.38;       ///< target porosity n, in (0.3, 0.9)
  std::uint64_t seed = 1;       ///< generator seed
  /// Largest overlap allowed at the end, as a fraction of the smaller radius of the pair (of the
  /// sphere's radius for walls), in (0, 0.05].
  double overlap_tolerance = 0.01;
  /// Solid fraction at the start of the growth, in (0, target solid fraction).
  double initial_solid_fraction = 0.35;
  /// Relative growth of the solid fraction per stage, in (0, 0.2].
  double growth_per_stage = 0.02;
  /// Largest overlap allowed at the end of a growth stage (fraction of the smaller radius).
  double stage_tolerance = 0.02;
  /// FIRE iterations allowed in all. The packer fails with a message when they run out, or earlier when the
  /// largest overlap falls too slowly to reach the tolerance within them (a jammed container).
  std::size_t max_iterations = 400000;
  Floaters floaters = Floaters::remove;
  /// Bonding reach used to find floaters: pairs closer than this times (R_i + R_j) are neighbours.
  double contact_radius_multiplier = 1.1;
};

struct PackingReport {
  std::size_t count = 0;              ///< spheres in the packing (after floaters were removed)
  std::size_t drawn = 0;              ///< spheres drawn
  std::size_t floaters_removed = 0;
  double container_volume = 0.0;      ///< m^3
  double porosity = 0.0;              ///< 1 - sum V_i / V
  double max_overlap = 0.0;           ///< largest overlap / smaller radius (pairs and walls)
  double mean_contact_overlap = 0.0;  ///< mean overlap / smaller radius over overlapping pairs
  /// Mean number of neighbours per sphere with gap below `touch_gap` times the smaller radius.
  double coordination_touching = 0.0;
  double touch_gap = 0.01;
  /// Mean number of neighbours within the bonding reach lambda_c (R_i + R_j): the bond coordination.
  double coordination_bonding = 0.0;
  std::size_t iterations = 0;         ///< FIRE iterations
  std::size_t stages = 0;             ///< growth stages
  double seconds = 0.0;               ///< wall time
};

struct Packing {
  std::vector<Sphere> spheres;
  PackingReport report;
};

/// The packer between two growth stages: what it needs to go on to the same spheres, to the last bit.
/// The radii are the drawn ones (before the growth's scale); the Verlet list is kept as it was built,
/// in its order, with the centres and the scale it was built at, since the order of the pair sums
/// decides the last bits.
struct PackingStage {
  std::vector<Vec3> centres;
  std::vector<double> radii;
  std::vector<std::array<std::uint32_t, 2>> pairs;
  std::vector<Vec3> centres_built;
  double scale_built = 0.0;
  double fraction = 0.0;  ///< solid fraction of the next stage
  double scale = 0.0;     ///< radius scale of the next stage
  std::uint64_t iterations = 0;  ///< FIRE iterations so far
  std::uint64_t stages = 0;      ///< growth stages done
  double seconds = 0.0;          ///< wall time so far

  template <class Archive, class Self>
  static void fields(Archive& a, Self& s) {
    a(s.centres, s.radii, s.pairs, s.centres_built, s.scale_built, s.fraction, s.scale, s.iterations, s.stages,
      s.seconds);
  }
};

/// Hooks for long packings: after_stage is called after every growth stage but the last (a program
/// saves the stage there, archive::Writer can write it); resume, when set, is a stage of a packing of
/// the same container with the same parameters, from which pack() goes on.
struct PackingProgress {
  std::function<void(const PackingStage&)> after_stage;
  const PackingStage* resume = nullptr;
};

namespace detail {

/// Pairs within reach, from a uniform cell grid over the bounding box. reach(i, j) is the largest
/// centre distance that still counts.
template <class Reach>
void pairs_within(std::span<const Vec3> x, const Vec3& lo, const Vec3& hi, double cell, Reach&& reach,
                  std::vector<std::pair<std::uint32_t, std::uint32_t>>& out) {
  out.clear();
  const std::size_t n = x.size();
  std::array<std::size_t, 3> dims{};
  for (int k = 0; k < 3; ++k) {
    dims[static_cast<std::size_t>(k)] =
        std::max<std::size_t>(1, static_cast<std::size_t>(std::floor((hi[k] - lo[k]) / cell)));
  }
  const auto coordinate = [&](const Vec3& p, int k) {
    const double t = (p[k] - lo[k]) / (hi[k] - lo[k]) * static_cast<double>(dims[static_cast<std::size_t>(k)]);
    const auto c = static_cast<std::ptrdiff_t>(std::floor(t));
    return static_cast<std::size_t>(
        std::clamp<std::ptrdiff_t>(c, 0, static_cast<std::ptrdiff_t>(dims[static_cast<std::size_t>(k)]) - 1));
  };
  const std::size_t cells = dims[0] * dims[1] * dims[2];
  std::vector<std::uint32_t> start(cells + 1, 0), order(n), cell_of(n);
  for (std::size_t a = 0; a < n; ++a) {
    cell_of[a] = static_cast<std::uint32_t>((coordinate(x[a], 2) * dims[1] + coordinate(x[a], 1)) * dims[0] +
                                            coordinate(x[a], 0));
    ++start[cell_of[a] + 1];
  }
  std::partial_sum(start.begin(), start.end(), start.begin());
  std::vector<std::uint32_t> fill(start.begin(), start.end() - 1);
  for (std::size_t a = 0; a < n; ++a) {
    order[fill[cell_of[a]]++] = static_cast<std::uint32_t>(a);
  }
  for (std::size_t a = 0; a < n; ++a) {
    const std::size_t cx = coordinate(x[a], 0), cy = coordinate(x[a], 1), cz = coordinate(x[a], 2);
    for (std::size_t z = cz > 0 ? cz - 1 : 0; z <= std::min(dims[2] - 1, cz + 1); ++z) {
      for (std::size_t y = cy > 0 ? cy - 1 : 0; y <= std::min(dims[1] - 1, cy + 1); ++y) {
        for (std::size_t xx = cx > 0 ? cx - 1 : 0; xx <= std::min(dims[0] - 1, cx + 1); ++xx) {
          const std::size_t c = (z * dims[1] + y) * dims[0] + xx;
          for (std::uint32_t k = start[c]; k < start[c + 1]; ++k) {
            const std::uint32_t b = order[k];
            if (b <= a) {
              continue;
            }
            const double r = reach(a, b);
            if ((x[b] - x[a]).squaredNorm() < r * r) {
              out.emplace_back(static_cast<std::uint32_t>(a), b);
            }
          }
        }
      }
    }
  }
}

inline void validate(const PackingParameters& p) {
  require_positive("PackingParameters.min_radius", p.min_radius);
  require_in_range("PackingParameters.max_radius", p.max_radius, p.min_radius, 1e300, true, false);
  require_in_range("PackingParameters.porosity", p.porosity, 0.3, 0.9, false, false);
  require_in_range("PackingParameters.overlap_tolerance", p.overlap_tolerance, 0.0, 0.05, false, true);
  require_in_range("PackingParameters.initial_solid_fraction", p.initial_solid_fraction, 0.0, 1.0 - p.porosity,
                   false, false);
  require_in_range("PackingParameters.growth_per_stage", p.growth_per_stage, 0.0, 0.2, false, true);
  require_in_range("PackingParameters.stage_tolerance", p.stage_tolerance, p.overlap_tolerance, 0.5, true, true);
  require_positive("PackingParameters.max_iterations", static_cast<double>(p.max_iterations));
  require_in_range("PackingParameters.contact_radius_multiplier", p.contact_radius_multiplier, 1.0, 2.0, true, true);
}

inline double sphere_volume(double r) { return 4.0 / 3.0 * std::numbers::pi * r * r * r; }

}  // namespace detail

/// Counts of neighbours and overlaps of a finished set of spheres in a container (fills the geometric
/// fields of the report: count, porosity, overlaps, coordination numbers).
template <class Shape>
void measure(std::span<const Sphere> spheres, const Shape& shape, double contact_radius_multiplier,
             PackingReport& report) {
  std::vector<Vec3> x(spheres.size());
  double solid = 0.0, r_max = 0.0;
  for (std::size_t a = 0; a < spheres.size(); ++a) {
    x[a] = spheres[a].centre;
    solid += detail::sphere_volume(spheres[a].radius);
    r_max = std::max(r_max, spheres[a].radius);
  }
  report.count = spheres.size();
  report.container_volume = shape.volume();
  report.porosity = 1.0 - solid / shape.volume();
  std::vector<std::pair<std::uint32_t, std::uint32_t>> pairs;
  const double lambda = std::max(contact_radius_multiplier, 1.0 + report.touch_gap);
  detail::pairs_within(
      x, shape.lower() - Vec3::Constant(r_max), shape.upper() + Vec3::Constant(r_max), 2.0 * lambda * r_max,
      [&](std::size_t a, std::size_t b) { return lambda * (spheres[a].radius + spheres[b].radius); }, pairs);
  std::size_t touching = 0, bonding = 0, overlapping = 0;
  double max_overlap = 0.0, sum_overlap = 0.0;
  for (const auto& [a, b] : pairs) {
    const double ra = spheres[a].radius, rb = spheres[b].radius, small = std::min(ra, rb);
    const double distance = (x[b] - x[a]).norm();
    const double overlap = (ra + rb - distance) / small;
    if (distance < contact_radius_multiplier * (ra + rb)) {
      ++bonding;
    }
    if (-overlap < report.touch_gap) {
      ++touching;
    }
    if (overlap > 0.0) {
      ++overlapping;
      sum_overlap += overlap;
      max_overlap = std::max(max_overlap, overlap);
    }
  }
  for (const Sphere& s : spheres) {
    shape.walls(s.centre, s.radius, [&](double overlap, const Vec3&) { max_overlap = std::max(max_overlap, overlap / s.radius); });
  }
  const double n = std::max<double>(1.0, static_cast<double>(spheres.size()));
  report.max_overlap = max_overlap;
  report.mean_contact_overlap = overlapping > 0 ? sum_overlap / static_cast<double>(overlapping) : 0.0;
  report.coordination_touching = 2.0 * static_cast<double>(touching) / n;
  report.coordination_bonding = 2.0 * static_cast<double>(bonding) / n;
}

namespace detail {
/// For each sphere, the number of others within lambda_c (R_i + R_j) of it (the bonds it would get).
inline std::vector<int> bonding_neighbours(const std::vector<Sphere>& spheres, double lambda) {
  std::vector<int> neighbours(spheres.size(), 0);
  if (spheres.empty()) {
    return neighbours;
  }
  std::vector<Vec3> x(spheres.size());
  Vec3 lo = spheres[0].centre, hi = lo;
  double r_max = 0.0;
  for (std::size_t a = 0; a < spheres.size(); ++a) {
    x[a] = spheres[a].centre;
    lo = lo.cwiseMin(x[a]);
    hi = hi.cwiseMax(x[a]);
    r_max = std::max(r_max, spheres[a].radius);
  }
  std::vector<std::pair<std::uint32_t, std::uint32_t>> near;
  pairs_within(
      x, lo - Vec3::Constant(r_max), hi + Vec3::Constant(r_max), 2.0 * lambda * r_max,
      [&](std::size_t a, std::size_t b) { return lambda * (spheres[a].radius + spheres[b].radius); }, near);
  for (const auto& [a, b] : near) {
    ++neighbours[a];
    ++neighbours[b];
  }
  return neighbours;
}
}  // namespace detail

/// Removes the spheres that have no neighbour within lambda_c (R_i + R_j) (they would get no bond);
/// returns the number removed. pack() calls it; call it again after carving holes.
inline std::size_t remove_floaters(std::vector<Sphere>& spheres, double contact_radius_multiplier) {
  require_in_range("contact_radius_multiplier", contact_radius_multiplier, 1.0, 2.0, true, true);
  const std::vector<int> neighbours = detail::bonding_neighbours(spheres, contact_radius_multiplier);
  const std::size_t before = spheres.size();
  std::size_t kept = 0;
  for (std::size_t a = 0; a < before; ++a) {
    if (neighbours[a] > 0) {
      spheres[kept++] = spheres[a];
    }
  }
  spheres.resize(kept);
  return before - kept;
}

/// Lists the spheres in Morton order of their centres (core/spatial_order.hpp).
inline void sort_spatially(std::vector<Sphere>& spheres) {
  sort_by_morton(spheres, [](const Sphere& s) { return s.centre; });
}

/// Packs the container to the target porosity (see the file comment). Throws InputError for bad
/// parameters, or when the spheres cannot reach the target (a container jammed below the target density, or
/// a container narrower than the largest sphere).
template <class Shape>
[[nodiscard]] Packing pack(const Shape& shape, const PackingParameters& p, const PackingProgress& progress = {}) {
  detail::validate(p);
  if (2.0 * p.max_radius > shape.narrowest()) {
    throw InputError("breccia: pack: the largest sphere (diameter " + breccia::detail::format_number(2.0 * p.max_radius) +
                     " m) does not fit in the container (narrowest extent " +
                     breccia::detail::format_number(shape.narrowest()) + " m)");
  }
  const auto started = std::chrono::steady_clock::now();
  std::mt19937_64 rng(p.seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);

  // 1. radii
  std::vector<double> radius;
  const double target_solid = (1.0 - p.porosity) * shape.volume();
  double solid = 0.0;
  while (solid < target_solid) {
    const double r = p.min_radius + (p.max_radius - p.min_radius) * unit(rng);
    radius.push_back(r);
    solid += detail::sphere_volume(r);
  }
  const std::size_t n = radius.size();
  if (n > std::numeric_limits<std::uint32_t>::max() / 2) {
    throw InputError("breccia: pack: " + std::to_string(n) + " spheres are more than the packer handles");
  }

  // 2. centres
  std::vector<Vec3> x(n), v(n, Vec3::Zero()), f(n, Vec3::Zero());
  for (std::size_t a = 0; a < n; ++a) {
    x[a] = shape.sample(rng);
  }
  const double fraction_target = 1.0 - p.porosity;
  double fraction = p.initial_solid_fraction;
  double scale = std::cbrt(fraction / fraction_target);
  const PackingStage* resume = progress.resume;
  if (resume != nullptr) {
    // The radii follow from the seed and the parameters alone: a stage of another packing shows in them.
    const PackingStage& r = *resume;
    const bool same = r.radii == radius && r.centres.size() == n && r.centres_built.size() == n &&
                      std::all_of(r.pairs.begin(), r.pairs.end(), [n](const auto& q) { return q[0] < n && q[1] < n; }) &&
                      r.scale > 0.0 && r.scale <= 1.0 && r.fraction > 0.0 && r.fraction <= fraction_target;
    if (!same) {
      throw InputError("breccia: pack: PackingProgress.resume holds a stage of another packing (" +
                       std::to_string(r.radii.size()) + " spheres where this container and these parameters draw " +
                       std::to_string(n) + ", or radii, pairs or scale that differ); resume from a stage of the same "
                       "container, parameters and seed");
    }
    x = r.centres;
    fraction = r.fraction;
    scale = r.scale;
  }

  // Verlet list of pairs within s (R_i + R_j) + skin; rebuilt when the centres have moved, or the radii
  // grown, by more than the skin allows.
  const double skin = 0.4 * p.min_radius;
  std::vector<std::pair<std::uint32_t, std::uint32_t>> pairs;
  std::vector<Vec3> x_built;
  double scale_built = 0.0;
  const auto rebuild = [&] {
    detail::pairs_within(
        x, shape.lower() - Vec3::Constant(p.max_radius), shape.upper() + Vec3::Constant(p.max_radius),
        2.0 * scale * p.max_radius + skin,
        [&](std::size_t a, std::size_t b) { return scale * (radius[a] + radius[b]) + skin; }, pairs);
    x_built = x;
    scale_built = scale;
  };
  const auto stale = [&] {
    double moved = 0.0;
    for (std::size_t a = 0; a < n; ++a) {
      moved = std::max(moved, (x[a] - x_built[a]).squaredNorm());
    }
    return 2.0 * std::sqrt(moved) + 2.0 * (scale - scale_built) * p.max_radius > skin;
  };

  // Forces -grad U; returns the largest overlap relative to the smaller radius.
  const auto forces = [&] {
    double worst = 0.0;
    for (std::size_t a = 0; a < n; ++a) {
      f[a].setZero();
    }
    for (const auto& [a, b] : pairs) {
      const Vec3 d = x[b] - x[a];
      const double reach = scale * (radius[a] + radius[b]);
      const double d2 = d.squaredNorm();
      if (d2 >= reach * reach) {
        continue;
      }
      const double distance = std::sqrt(d2);
      const double overlap = reach - distance;
      const Vec3 push = distance > 0.0 ? Vec3(d * (overlap / distance)) : Vec3(overlap * Vec3::UnitX());
      f[a] -= push;
      f[b] += push;
      worst = std::max(worst, overlap / (scale * std::min(radius[a], radius[b])));
    }
    for (std::size_t a = 0; a < n; ++a) {
      const double r = scale * radius[a];
      shape.walls(x[a], r, [&](double overlap, const Vec3& normal) {
        f[a] += overlap * normal;
        worst = std::max(worst, overlap / r);
      });
    }
    return worst;
  };

  // FIRE with unit masses and unit stiffness (times are in units of the contact's natural period / 2 pi).
  constexpr double dt_start = 0.05, dt_max = 0.5, f_inc = 1.1, f_dec = 0.5, alpha_start = 0.1, f_alpha = 0.99;
  constexpr std::size_t n_min = 5;
  std::size_t iterations = 0, stages = 0;
  double seconds_before = 0.0;  // wall time of the run this one resumes
  const auto relax = [&](double tolerance) {
    double dt = dt_start, alpha = alpha_start;
    std::size_t positive = 0;
    for (auto& w : v) {
      w.setZero();
    }
    // A jammed container is found early: every `window` iterations the smallest overlap so far is
    // compared with that of a window before, and when at that rate the tolerance would not be reached
    // within the iterations left, two windows running, the packer stops (a jam levels off; waiting for
    // max_iterations cost minutes).
    constexpr std::size_t window = 10000;
    double best_window = std::numeric_limits<double>::infinity(), best_before = best_window;
    std::size_t in_window = 0, slow_windows = 0;
    while (true) {
      if (stale()) {
        rebuild();
      }
      const double worst = forces();
      if (worst < tolerance) {
        return;
      }
      best_window = std::min(best_window, worst);
      if (++in_window == window) {
        best_window = std::min(best_window, best_before);  // the smallest so far
        if (std::isfinite(best_before)) {
          const double left = static_cast<double>(p.max_iterations - std::min(p.max_iterations, iterations));
          const double gain = std::log(best_before / best_window);  // per window, >= 0
          const double needed = std::log(best_window / tolerance);
          slow_windows = gain * left / static_cast<double>(window) > needed ? 0 : slow_windows + 1;
          if (slow_windows >= 2) {
            throw InputError(
                "breccia: pack: no packing at porosity " + breccia::detail::format_number(p.porosity) + ": after " +
                std::to_string(iterations) + " FIRE iterations the largest overlap, " +
                breccia::detail::format_number(best_window) + " of the smaller radius at solid fraction " +
                breccia::detail::format_number(fraction) + ", fell by " +
                breccia::detail::format_number(100.0 * (1.0 - best_window / best_before)) + " % in the last " +
                std::to_string(window) + ", too slowly to reach " + breccia::detail::format_number(tolerance) +
                " within PackingParameters.max_iterations = " + std::to_string(p.max_iterations) +
                "; the container jams below that density: choose a larger porosity");
          }
        }
        best_before = best_window;
        in_window = 0;
      }
      if (++iterations > p.max_iterations) {
        throw InputError("breccia: pack: no packing at porosity " + breccia::detail::format_number(p.porosity) +
                         " within PackingParameters.max_iterations = " + std::to_string(p.max_iterations) +
                         " (the largest overlap is still " + breccia::detail::format_number(worst) +
                         " of the smaller radius at solid fraction " + breccia::detail::format_number(fraction) +
                         "); the container jams below that density: choose a larger porosity");
      }
      double power = 0.0, v2 = 0.0, f2 = 0.0;
      for (std::size_t a = 0; a < n; ++a) {
        power += f[a].dot(v[a]);
        v2 += v[a].squaredNorm();
        f2 += f[a].squaredNorm();
      }
      if (power > 0.0) {
        const double mix = f2 > 0.0 ? alpha * std::sqrt(v2 / f2) : 0.0;
        for (std::size_t a = 0; a < n; ++a) {
          v[a] = (1.0 - alpha) * v[a] + mix * f[a];
        }
        if (++positive > n_min) {
          dt = std::min(dt * f_inc, dt_max);
          alpha *= f_alpha;
        }
      } else {
        for (auto& w : v) {
          w.setZero();
        }
        dt *= f_dec;
        alpha = alpha_start;
        positive = 0;
      }
      for (std::size_t a = 0; a < n; ++a) {
        v[a] += dt * f[a];
        x[a] += dt * v[a];
      }
    }
  };

  if (resume != nullptr) {
    pairs.clear();
    pairs.reserve(resume->pairs.size());
    for (const auto& q : resume->pairs) {
      pairs.emplace_back(q[0], q[1]);
    }
    x_built = resume->centres_built;
    scale_built = resume->scale_built;
    iterations = static_cast<std::size_t>(resume->iterations);
    stages = static_cast<std::size_t>(resume->stages);
    seconds_before = resume->seconds;
  } else {
    rebuild();
  }
  // 3. growth
  while (true) {
    ++stages;
    const bool last = scale >= 1.0;
    relax(last ? p.overlap_tolerance : p.stage_tolerance);
    if (last) {
      break;
    }
    fraction = std::min(fraction_target, fraction * (1.0 + p.growth_per_stage));
    scale = fraction >= fraction_target ? 1.0 : std::cbrt(fraction / fraction_target);
    if (progress.after_stage) {
      PackingStage stage{.centres = x,
                         .radii = radius,
                         .pairs = {},
                         .centres_built = x_built,
                         .scale_built = scale_built,
                         .fraction = fraction,
                         .scale = scale,
                         .iterations = iterations,
                         .stages = stages,
                         .seconds = seconds_before + std::chrono::duration<double>(
                                                         std::chrono::steady_clock::now() - started).count()};
      stage.pairs.reserve(pairs.size());
      for (const auto& [a, b] : pairs) {
        stage.pairs.push_back({a, b});
      }
      progress.after_stage(stage);
    }
  }

  Packing out;
  out.spheres.reserve(n);
  for (std::size_t a = 0; a < n; ++a) {
    out.spheres.push_back({x[a], radius[a]});
  }
  out.report.drawn = n;

  // 4. floaters
  if (p.floaters == Floaters::remove) {
    out.report.floaters_removed = remove_floaters(out.spheres, p.contact_radius_multiplier);
  }
  // 5. spatial order
  sort_spatially(out.spheres);
  measure(out.spheres, shape, p.contact_radius_multiplier, out.report);
  out.report.iterations = iterations;
  out.report.stages = stages;
  out.report.seconds =
      seconds_before + std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  return out;
}

/// Removes every sphere that reaches into one of the holes (centre closer to the hole's axis than the
/// hole's radius plus its own), so each hole is clear of solid; returns the number removed.
inline std::size_t carve_holes(std::vector<Sphere>& spheres, std::span<const Hole> holes) {
  for (std::size_t h = 0; h < holes.size(); ++h) {
    require_positive("Hole[" + std::to_string(h) + "].radius", holes[h].radius);
    require_finite("Hole[" + std::to_string(h) + "].x", holes[h].x);
    require_finite("Hole[" + std::to_string(h) + "].y", holes[h].y);
  }
  const std::size_t before = spheres.size();
  std::erase_if(spheres, [&](const Sphere& s) {
    return std::any_of(holes.begin(), holes.end(), [&](const Hole& h) {
      const double dx = s.centre.x() - h.x, dy = s.centre.y() - h.y, reach = h.radius + s.radius;
      return dx * dx + dy * dy < reach * reach;
    });
  });
  return before - spheres.size();
}

/// Removes, again and again until none is left, the spheres whose centre lies within `depth` of a hole's
/// wall and that have fewer than `min_neighbours` neighbours within lambda_c (R_i + R_j) (the bonds they
/// would get); returns the number removed. Carving a hole through a packing leaves grains on its wall
/// held by two to five bonds: loaded by the hole's pressure as point loads they bend against their
/// neighbours and break at a pressure the far stress does not change (docs/fluid.md), where a drilled
/// wall's loose grains would be washed out. 0 or 1 removes nothing a bond holds.
inline std::size_t remove_weak_lining(std::vector<Sphere>& spheres, std::span<const Hole> holes,
                                      double contact_radius_multiplier, int min_neighbours, double depth) {
  require_in_range("contact_radius_multiplier", contact_radius_multiplier, 1.0, 2.0, true, true);
  require_in_range("remove_weak_lining min_neighbours", static_cast<double>(min_neighbours), 0.0, 64.0, true, true);
  require_non_negative("remove_weak_lining depth", depth);
  require_finite("remove_weak_lining depth", depth);
  const std::size_t before = spheres.size();
  if (min_neighbours <= 0 || holes.empty()) {
    return 0;
  }
  for (int pass = 0; pass < 100 && !spheres.empty(); ++pass) {
    const std::vector<int> neighbours = detail::bonding_neighbours(spheres, contact_radius_multiplier);
    const auto on_wall = [&](const Sphere& s) {
      return std::any_of(holes.begin(), holes.end(), [&](const Hole& h) {
        return std::hypot(s.centre.x() - h.x, s.centre.y() - h.y) - h.radius < depth;
      });
    };
    std::size_t kept = 0;
    const std::size_t n = spheres.size();
    for (std::size_t a = 0; a < n; ++a) {
      if (neighbours[a] >= min_neighbours || !on_wall(spheres[a])) {
        spheres[kept++] = spheres[a];
      }
    }
    if (kept == n) {
      break;
    }
    spheres.resize(kept);
  }
  return before - spheres.size();
}

}  // namespace breccia::specimen

#endif  // BRECCIA_SPECIMEN_PACKING_HPP
