// The benchmarks' standard specimen: a bonded slab of the study's shape (10 mm thick, radii uniform in
// [0.5, 2] mm, bonded with lambda_c = 1.1 and the study's Table 2 bond). The argument is the particle
// count; the slab's side follows from it at solid fraction 0.52 (the densest the test packer reaches in
// a 10 mm slab; 42,162 particles fill the study's 300 mm square).
#ifndef BRECCIA_BENCH_SLAB_HPP
#define BRECCIA_BENCH_SLAB_HPP

#include "breccia/breccia.hpp"
#include "packing.hpp"

#include <cmath>
#include <malloc.h>
#include <map>
#include <random>
#include <utility>
#include <vector>

namespace bench {

using namespace breccia;

inline constexpr double thickness = 0.01;
inline constexpr double solid_fraction = 0.52;
inline constexpr double mean_volume = 11.1e-9;  // 4/3 pi E[R^3] for R uniform in [0.5, 2] mm

/// Bytes the heap holds now (glibc's mallinfo2): differences measure what a specimen costs. Small
/// blocks (uordblks) and blocks of their own mapping (hblkhd: glibc maps large arrays, above its mmap
/// threshold, outside the heap, and uordblks alone would miss them).
[[nodiscard]] inline std::size_t heap_bytes() {
  const struct mallinfo2 m = mallinfo2();
  return m.uordblks + m.hblkhd;
}

[[nodiscard]] inline double slab_side(std::size_t count) {
  return std::sqrt(static_cast<double>(count) * mean_volume / (solid_fraction * thickness));
}

[[nodiscard]] inline MaterialTable rock_table() {
  MaterialTable table;
  table.add({.name = "rock", .youngs_modulus = 40e9, .poisson_ratio = 0.28, .density = 2650, .restitution = 0.5,
             .sliding_friction = 0.5, .rolling_friction = 0.5});
  return table;
}

[[nodiscard]] inline bond::TimoshenkoBeam table2_bond() {
  return bond::TimoshenkoBeam({.youngs_modulus = 22.5e9, .poisson_ratio = 0.2, .radius_multiplier = 1.0,
                               .contact_radius_multiplier = 1.1, .tensile_strength = 67.5e6,
                               .compressive_strength = 320e6, .shear_strength = 67.5e6});
}

/// The slab's spheres (each size is packed once per run), in Morton order as specimen::pack lists its
/// spheres (core/spatial_order.hpp), or in the order the test packer placed them (random in space).
[[nodiscard]] inline const std::vector<testing::Sphere>& slab_spheres(std::size_t count, bool spatial_order = true) {
  static std::map<std::pair<std::size_t, bool>, std::vector<testing::Sphere>> made;
  const auto key = std::pair{count, spatial_order};
  if (made.count(key) == 0) {
    const double side = slab_side(count);
    std::vector<testing::Sphere> spheres = testing::dense_spheres(count, 0.5e-3, 2e-3, Vec3::Zero(),
                                                                  Vec3(side, side, thickness), solid_fraction, 42, 1e-2);
    if (spatial_order) {
      sort_by_morton(spheres, [](const testing::Sphere& s) { return s.centre; });
    }
    made[key] = std::move(spheres);
  }
  return made.at(key);
}

/// The slab bonded in a simulation of type Sim built from its policies (contact and bond defaulted to
/// Hertz-Mindlin and Table 2's bond), with small random velocities, 10 steps run.
template <class Sim, bool SpatialOrder = true, class... More>
[[nodiscard]] Sim bonded_slab(std::size_t count, More&&... more) {
  Sim sim(rock_table(), {}, table2_bond(), std::forward<More>(more)...);
  const auto& spheres = slab_spheres(count, SpatialOrder);
  std::mt19937_64 rng(1);
  std::normal_distribution<double> gauss(0.0, 1e-3);
  sim.reserve_particles(spheres.size());
  for (const auto& s : spheres) {
    sim.add_particle({.position = s.centre, .radius = s.radius, .velocity = Vec3(gauss(rng), gauss(rng), gauss(rng)),
                      .angular_velocity = Vec3(gauss(rng), gauss(rng), gauss(rng))});
  }
  sim.create_bonds();
  sim.set_timestep(sim.timestep_limits().recommended());
  sim.run(10);  // frames and stored loads away from their initial values
  return sim;
}

}  // namespace bench

#endif  // BRECCIA_BENCH_SLAB_HPP
