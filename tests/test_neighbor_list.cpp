// The Verlet list against a brute-force search over all pairs.
#include "breccia/breccia.hpp"
#include "packing.hpp"

#include <doctest/doctest.h>

#include <random>
#include <set>

using namespace breccia;

namespace {

std::set<std::uint64_t> listed(const VerletList& list) {
  return {list.keys().begin(), list.keys().end()};
}

}  // namespace

TEST_CASE("neighbour list equals a brute-force search on random polydisperse sets") {
  MaterialTable table;
  table.add({.name = "rock", .youngs_modulus = 1e9, .poisson_ratio = 0.25, .density = 2600});
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int trial = 0; trial < 8; ++trial) {
    ParticleStore particles;
    const std::size_t n = 200 + 300 * static_cast<std::size_t>(trial);
    const Vec3 box(0.03 + 0.02 * unit(rng), 0.02, 0.01 + 0.05 * unit(rng));
    for (std::size_t a = 0; a < n; ++a) {  // overlapping allowed: any cloud must be listed correctly
      particles.add({.position = Vec3(box.x() * unit(rng), box.y() * unit(rng), box.z() * unit(rng)),
                     .radius = 0.5e-3 + 1.5e-3 * unit(rng)},
                    table);
    }
    const double skin = 0.2e-3 + 1e-3 * unit(rng);
    VerletList list(skin);
    list.build(particles);
    const auto expected = testing::brute_force_pairs(particles, skin);
    CHECK(listed(list) == expected);
    // Pairs are oriented (lower id first) and sorted by key.
    for (std::size_t p = 0; p < list.size(); ++p) {
      CHECK(particles.id()[list.pairs()[p].i] < particles.id()[list.pairs()[p].j]);
      if (p > 0) {
        CHECK(list.keys()[p - 1] < list.keys()[p]);
      }
    }
  }
}

TEST_CASE("neighbour list handles degenerate clouds: empty, single, coincident, flat and far-flung") {
  MaterialTable table;
  table.add({.name = "rock", .youngs_modulus = 1e9, .poisson_ratio = 0.25, .density = 2600});
  VerletList list(1e-4);
  ParticleStore empty;
  list.build(empty);
  CHECK(list.size() == 0);
  ParticleStore flat;  // all in one plane, two far outliers
  for (int a = 0; a < 50; ++a) {
    flat.add({.position = Vec3(1e-3 * a, 0.5e-3 * (a % 7), 0.0), .radius = 0.6e-3}, table);
  }
  flat.add({.position = Vec3(1e3, 0, 0), .radius = 1e-3}, table);
  flat.add({.position = Vec3(1e3, 1.5e-3, 0), .radius = 1e-3}, table);
  flat.add({.position = Vec3(0, 0, 0), .radius = 1e-3}, table);  // coincides with particle 0
  list.build(flat);
  CHECK(listed(list) == testing::brute_force_pairs(flat, 1e-4));
}

TEST_CASE("neighbour list stays complete across automatic rebuilds in a moving system") {
  // A dense, agitated gas: at every step every touching pair must be in the list, and after every
  // rebuild the list must equal the brute-force one.
  MaterialTable table;
  table.add({.name = "rock", .youngs_modulus = 1e8, .poisson_ratio = 0.25, .density = 2600, .restitution = 0.9,
             .sliding_friction = 0.3});
  Simulation<> sim(table);
  const Vec3 box(0.02, 0.02, 0.02);
  const auto spheres = testing::random_spheres(400, 0.5e-3, 2e-3, Vec3::Zero(), box, 5);
  std::mt19937_64 rng(9);
  std::normal_distribution<double> gauss(0.0, 0.5);
  for (const auto& s : spheres) {
    sim.add_particle({.position = s.centre, .radius = s.radius, .velocity = Vec3(gauss(rng), gauss(rng), gauss(rng))});
  }
  for (int k = 0; k < 3; ++k) {
    sim.add_wall(PlaneWall::fixed(Vec3::Zero(), Vec3::Unit(k), 0));
    sim.add_wall(PlaneWall::fixed(box, -Vec3::Unit(k), 0));
  }
  sim.set_neighbor_skin(0.25e-3);
  sim.set_expected_impact_speed(3.0);
  sim.set_timestep(sim.timestep_limits().recommended());
  std::uint64_t builds_checked = 0;
  std::uint64_t last_build = 0;
  bool all_touching_listed = true;
  bool all_builds_exact = true;
  for (int s = 0; s < 3000; ++s) {
    sim.step();
    const VerletList& list = sim.neighbor_list();
    if (list.build_count() != last_build) {
      last_build = list.build_count();
      ++builds_checked;
      const auto expected = testing::brute_force_pairs(list.reference_positions(), sim.particles().radius(),
                                                       sim.particles().id(), list.skin());
      all_builds_exact = all_builds_exact && listed(list) == expected;
    }
    const auto touching = testing::brute_force_pairs(sim.particles(), 0.0);
    const auto have = listed(list);
    for (const std::uint64_t key : touching) {
      all_touching_listed = all_touching_listed && have.count(key) == 1;
    }
  }
  CHECK(all_touching_listed);
  CHECK(all_builds_exact);
  CHECK(builds_checked > 10);
  MESSAGE(builds_checked << " rebuilds in 3000 steps");
  // And a fresh build at the end equals the brute-force list exactly.
  VerletList fresh(0.25e-3);
  fresh.build(sim.particles());
  CHECK(listed(fresh) == testing::brute_force_pairs(sim.particles(), 0.25e-3));
}
