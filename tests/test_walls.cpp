// Planar walls: fixed, moving at a prescribed velocity, and servo-controlled.
#include "breccia/breccia.hpp"
#include "packing.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <iomanip>

using namespace breccia;

namespace {

Material soft(double restitution, double friction) {
  return {.name = "soft", .youngs_modulus = 1e8, .poisson_ratio = 0.3, .density = 2500, .restitution = restitution,
          .sliding_friction = friction, .rolling_friction = 0.0};
}

}  // namespace

TEST_CASE("a fixed wall reports the weight of the sphere resting on it") {
  MaterialTable table;
  table.add(soft(0.3, 0.5));
  Simulation<> sim(table);
  const double radius = 2e-3;
  sim.add_particle({.position = Vec3(0, 0, radius * 1.2), .radius = radius});
  sim.add_wall(PlaneWall::fixed(Vec3::Zero(), Vec3::UnitZ(), 0));
  sim.set_gravity(Vec3(0, 0, -9.81));
  sim.set_expected_impact_speed(0.2);
  sim.set_timestep(sim.timestep_limits().recommended());
  sim.run(100000);
  const double weight = sim.particles().mass()[0] * 9.81;
  const PlaneWall& floor = sim.walls()[0];
  MESSAGE("weight " << weight << " N, wall normal force " << floor.normal_force() << " N");
  CHECK(floor.normal_force() == doctest::Approx(weight).epsilon(1e-9));
  CHECK(floor.force().z() == doctest::Approx(-weight).epsilon(1e-9));
  CHECK(floor.contact_count() == 1);
}

TEST_CASE("a wall moving at a prescribed velocity knocks a resting sphere away at (1 + e) v_wall") {
  // Impact of an infinitely heavy body: the sphere leaves at (1 + e) times the wall speed.
  for (const double e : {1.0, 0.5}) {
    MaterialTable table;
    table.add(soft(e, 0.0));
    Simulation<> sim(table);
    const double radius = 1e-3;
    const double speed = 0.3;
    sim.add_particle({.position = Vec3(0, 0, radius + 1e-4), .radius = radius});
    sim.add_wall(PlaneWall::moving(Vec3::Zero(), Vec3::UnitZ(), 0, Vec3(0, 0, speed)));
    sim.set_expected_impact_speed(speed);
    sim.set_timestep(sim.timestep_limits().recommended() / 10);
    bool started = false;
    while (!started || sim.walls()[0].contact_count() > 0) {
      sim.step();
      started = started || sim.walls()[0].contact_count() > 0;
      REQUIRE(sim.step_count() < 1000000);
    }
    const double v = sim.particles().velocity()[0].z();
    MESSAGE("e = " << e << ": sphere leaves at " << v << " m/s, theory " << (1 + e) * speed);
    CHECK(v == doctest::Approx((1 + e) * speed).epsilon(0.005));
    CHECK(sim.walls()[0].displacement().z() == doctest::Approx(speed * sim.time()).epsilon(1e-9));
  }
}

TEST_CASE("a servo-controlled wall compresses a packing to its target stress") {
  MaterialTable table;
  table.add(soft(0.5, 0.3));
  Simulation<> sim(table);
  const double side = 20e-3;
  const auto spheres = testing::random_spheres(400, 0.8e-3, 1.2e-3, Vec3::Zero(), Vec3(side, side, side), 11);
  for (const auto& s : spheres) {
    sim.add_particle({.position = s.centre, .radius = s.radius});
  }
  sim.add_wall(PlaneWall::fixed(Vec3::Zero(), Vec3::UnitZ(), 0));
  sim.add_wall(PlaneWall::fixed(Vec3::Zero(), Vec3::UnitX(), 0));
  sim.add_wall(PlaneWall::fixed(Vec3(side, 0, 0), -Vec3::UnitX(), 0));
  sim.add_wall(PlaneWall::fixed(Vec3::Zero(), Vec3::UnitY(), 0));
  sim.add_wall(PlaneWall::fixed(Vec3(0, side, 0), -Vec3::UnitY(), 0));
  const double target = 20e3;
  const std::size_t lid = sim.add_wall(PlaneWall::servo(
      Vec3(0, 0, side), -Vec3::UnitZ(), 0, {.target_stress = target, .area = side * side, .max_speed = 0.2}));
  sim.set_expected_impact_speed(0.4);
  sim.set_timestep(sim.timestep_limits().recommended());
  const double duration = 0.25;
  double stress_sum = 0.0;
  double samples = 0.0;
  while (sim.time() < duration) {
    sim.step();
    if (sim.time() > 0.8 * duration) {
      stress_sum += sim.walls()[lid].normal_stress();
      samples += 1.0;
    }
  }
  const double stress = stress_sum / samples;
  // At rest without gravity the walls hold the packing in equilibrium: the lid's load reaches the
  // floor and, through wall friction, the side walls.
  double vertical = 0.0;
  for (const PlaneWall& wall : sim.walls()) {
    vertical += wall.force().z();
  }
  MESSAGE(std::setprecision(8) << "servo stress " << stress << " Pa (target " << target << "), final " << sim.walls()[lid].normal_stress()
                          << " Pa, floor " << sim.walls()[0].normal_force() / (side * side) << " Pa, lid moved "
                          << sim.walls()[lid].displacement().z() << " m, vertical force balance " << vertical << " N");
  CHECK(stress == doctest::Approx(target).epsilon(0.01));
  CHECK(sim.walls()[lid].normal_stress() == doctest::Approx(target).epsilon(0.01));
  CHECK(std::abs(vertical) < 0.01 * target * side * side);
}
