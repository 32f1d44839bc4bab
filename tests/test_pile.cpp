// A polydisperse pile settling under gravity comes to rest.
#include "breccia/breccia.hpp"
#include "packing.hpp"

#include <doctest/doctest.h>

using namespace breccia;

TEST_CASE("a pile of 1000 polydisperse spheres settles under gravity to rest") {
  MaterialTable table;
  table.add({.name = "grain", .youngs_modulus = 5e7, .poisson_ratio = 0.3, .density = 2500, .restitution = 0.5,
             .sliding_friction = 0.5, .rolling_friction = 0.1});
  Simulation<> sim(table);
  const Vec3 box(0.03, 0.03, 0.09);
  const auto spheres = testing::random_spheres(1000, 0.5e-3, 2e-3, Vec3::Zero(), box, 17);
  for (const auto& s : spheres) {
    sim.add_particle({.position = s.centre, .radius = s.radius});
  }
  sim.add_wall(PlaneWall::fixed(Vec3::Zero(), Vec3::UnitZ(), 0));
  for (int k = 0; k < 2; ++k) {
    sim.add_wall(PlaneWall::fixed(Vec3::Zero(), Vec3::Unit(k), 0));
    sim.add_wall(PlaneWall::fixed(box, -Vec3::Unit(k), 0));
  }
  const double g = 9.81;
  sim.set_gravity(Vec3(0, 0, -g));
  sim.set_expected_impact_speed(std::sqrt(2 * g * box.z()));
  sim.set_timestep(sim.timestep_limits().recommended());
  const double start = sim.energies().gravitational;
  Energies e = sim.energies();
  double released = 0.0;
  double ratio = 1.0;
  while (sim.time() < 2.0) {
    sim.run(2000);
    e = sim.energies();
    released = start - e.gravitational;
    ratio = e.kinetic() / released;
    if (sim.time() > 0.3 && ratio < 1e-10) {
      break;
    }
  }
  double weight = 0.0;
  for (const double m : sim.particles().mass()) {
    weight += m * g;
  }
  double vertical = 0.0;  // floor normal force plus side-wall friction carry the weight
  for (const PlaneWall& wall : sim.walls()) {
    vertical += wall.force().z();
  }
  MESSAGE("after " << sim.time() << " s (" << sim.step_count() << " steps): kinetic " << e.kinetic()
                   << " J, potential released " << released << " J, ratio " << ratio << "; walls carry "
                   << -vertical << " N of the weight " << weight << " N; " << sim.contact_count()
                   << " contacts");
  CHECK(ratio < 1e-9);
  CHECK(-vertical == doctest::Approx(weight).epsilon(1e-4));  // the residual motion still accelerates a little
}
