// Energy conservation of an elastic, frictionless granular gas.
#include "breccia/breccia.hpp"
#include "packing.hpp"

#include <doctest/doctest.h>

#include <random>
#include <unordered_set>

using namespace breccia;

TEST_CASE("an elastic frictionless gas of 500 spheres conserves its energy over 10,000 collisions") {
  MaterialTable table;
  table.add({.name = "elastic", .youngs_modulus = 1e7, .poisson_ratio = 0.3, .density = 2500, .restitution = 1.0,
             .sliding_friction = 0.0, .rolling_friction = 0.0});
  Simulation<> sim(table);
  const Vec3 box(0.04, 0.04, 0.04);
  const auto spheres = testing::random_spheres(500, 0.5e-3, 2e-3, Vec3::Zero(), box, 21, 0.1e-3);
  std::mt19937_64 rng(4);
  std::normal_distribution<double> gauss(0.0, 0.5);
  for (const auto& s : spheres) {
    sim.add_particle({.position = s.centre,
                      .radius = s.radius,
                      .velocity = Vec3(gauss(rng), gauss(rng), gauss(rng)),
                      .angular_velocity = 50.0 * Vec3(gauss(rng), gauss(rng), gauss(rng))});
  }
  for (int k = 0; k < 3; ++k) {
    sim.add_wall(PlaneWall::fixed(Vec3::Zero(), Vec3::Unit(k), 0));
    sim.add_wall(PlaneWall::fixed(box, -Vec3::Unit(k), 0));
  }
  sim.set_expected_impact_speed(2.5);
  const double dt = sim.timestep_limits().contact / 30.0;  // 30 steps across the fastest expected contact
  sim.set_timestep(dt);
  const double initial = sim.energies().mechanical();
  std::unordered_set<std::uint64_t> touching;
  std::unordered_set<std::uint64_t> now;
  std::uint64_t collisions = 0;
  double worst = 0.0;
  while (collisions < 10000) {
    sim.step();
    now.clear();
    const auto x = sim.particles().position();
    const auto r = sim.particles().radius();
    const VerletList& list = sim.neighbor_list();
    for (std::size_t p = 0; p < list.size(); ++p) {
      const auto [i, j] = list.pairs()[p];
      const double reach = r[i] + r[j];
      if ((x[i] - x[j]).squaredNorm() < reach * reach) {
        now.insert(list.keys()[p]);
        collisions += touching.count(list.keys()[p]) == 0 ? 1 : 0;
      }
    }
    touching.swap(now);
    if (sim.step_count() % 500 == 0) {
      worst = std::max(worst, std::abs(sim.energies().mechanical() / initial - 1.0));
    }
    REQUIRE(sim.step_count() < 2000000);
  }
  const Energies final = sim.energies();
  const double drift = final.mechanical() / initial - 1.0;
  MESSAGE(collisions << " collisions in " << sim.step_count() << " steps (" << sim.time() << " s); energy "
                     << initial << " J -> " << final.mechanical() << " J (kinetic " << final.kinetic()
                     << " J, elastic " << final.contact_elastic << " J): relative change " << drift
                     << ", largest sampled " << worst);
  CHECK(std::abs(drift) < 1e-3);
  CHECK(worst < 1e-3);
  // Rotation is untouched without friction: spins keep their initial values.
  CHECK(final.kinetic_rotational > 0.0);
}
