// Bad input fails with a message that names the parameter, its value and the allowed range;
// an unstable run stops with a message that names the particle and the step.
#include "breccia/breccia.hpp"
#include "support/circulatory.hpp"
#include "support/threads.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <string>
#include <vector>

using namespace breccia;

namespace {

const double not_a_number = std::numeric_limits<double>::quiet_NaN();
const double inf = std::numeric_limits<double>::infinity();

Material good() {
  return {.name = "rock", .youngs_modulus = 4e10, .poisson_ratio = 0.28, .density = 2500, .restitution = 0.5,
          .sliding_friction = 0.5, .rolling_friction = 0.1};
}

// Runs f, expects an InputError whose message contains every fragment.
void expect_input_error(const std::function<void()>& f, const std::vector<std::string>& fragments) {
  try {
    f();
    FAIL("no exception; expected one mentioning " << fragments.front());
  } catch (const InputError& error) {
    const std::string message = error.what();
    for (const std::string& fragment : fragments) {
      INFO("message: " << message);
      CHECK(message.find(fragment) != std::string::npos);
    }
  }
}

void add_material(Material m) {
  MaterialTable table;
  table.add(std::move(m));
}

}  // namespace

TEST_CASE("materials out of range are rejected with parameter, value and range") {
  Material m = good();
  m.youngs_modulus = 0.0;
  expect_input_error([&] { add_material(m); }, {"youngs_modulus", "= 0", "(0, inf)"});
  m = good();
  m.youngs_modulus = -3e9;
  expect_input_error([&] { add_material(m); }, {"youngs_modulus", "-3e+09", "(0, inf)"});
  for (const double nu : {0.5, 0.7, -1.0, -2.0}) {
    m = good();
    m.poisson_ratio = nu;
    expect_input_error([&] { add_material(m); }, {"poisson_ratio", "(-1, 0.5)"});
  }
  for (const double e : {0.0, -0.1, 1.2}) {
    m = good();
    m.restitution = e;
    expect_input_error([&] { add_material(m); }, {"restitution", "(0, 1]"});
  }
  m = good();
  m.sliding_friction = -0.1;
  expect_input_error([&] { add_material(m); }, {"sliding_friction", "-0.1", "[0, inf)"});
  m = good();
  m.rolling_friction = -1e-3;
  expect_input_error([&] { add_material(m); }, {"rolling_friction", "-0.001", "[0, inf)"});
  m = good();
  m.density = 0.0;
  expect_input_error([&] { add_material(m); }, {"density", "(0, inf)"});
  // Names the material too.
  m = good();
  m.name = "sandstone";
  m.poisson_ratio = 0.6;
  expect_input_error([&] { add_material(m); }, {"'sandstone'", "poisson_ratio = 0.6"});
}

TEST_CASE("NaN and infinity are rejected everywhere") {
  for (const double bad : {not_a_number, inf, -inf}) {
    Material m = good();
    m.youngs_modulus = bad;
    expect_input_error([&] { add_material(m); }, {"youngs_modulus"});
    m = good();
    m.poisson_ratio = bad;
    expect_input_error([&] { add_material(m); }, {"poisson_ratio"});
    m = good();
    m.density = bad;
    expect_input_error([&] { add_material(m); }, {"density"});
    m = good();
    m.restitution = bad;
    expect_input_error([&] { add_material(m); }, {"restitution"});
    m = good();
    m.sliding_friction = bad;
    expect_input_error([&] { add_material(m); }, {"sliding_friction"});
    MaterialTable table;
    table.add(good());
    expect_input_error([&] { table.set_interaction(0, 0, {.restitution = 0.5, .sliding_friction = bad}); },
                       {"sliding_friction"});
    Simulation<> sim(table);
    expect_input_error([&] { sim.add_particle({.position = Vec3(0, bad, 0), .radius = 1e-3}); }, {"position[1]"});
    expect_input_error([&] { sim.add_particle({.radius = 1e-3, .velocity = Vec3(bad, 0, 0)}); }, {"velocity[0]"});
    expect_input_error([&] { sim.add_particle({.radius = 1e-3, .angular_velocity = Vec3(0, 0, bad)}); },
                       {"angular_velocity[2]"});
    expect_input_error([&] { sim.add_particle({.radius = bad}); }, {"radius", "(0, inf)"});
    expect_input_error([&] { sim.set_gravity(Vec3(0, 0, bad)); }, {"gravity[2]"});
    expect_input_error([&] { sim.set_timestep(bad); }, {"time step", "allowed range"});
    expect_input_error([&] { sim.add_wall(PlaneWall::fixed(Vec3(bad, 0, 0), Vec3::UnitZ(), 0)); }, {"point[0]"});
    expect_input_error([&] { sim.add_wall(PlaneWall::fixed(Vec3::Zero(), Vec3(0, 0, bad), 0)); }, {"normal[2]"});
    expect_input_error([&] { sim.set_neighbor_skin(bad); }, {"skin"});
    expect_input_error([&] { sim.set_expected_impact_speed(bad); }, {"impact speed"});
    expect_input_error([&] { integrate::SymplecticEuler{bad}; }, {"global_damping", "[0, 1)"});
  }
}

TEST_CASE("radius, material index, wall and servo parameters are checked") {
  MaterialTable table;
  table.add(good());
  Simulation<> sim(table);
  expect_input_error([&] { sim.add_particle({.radius = 0.0}); }, {"particle 0 radius", "= 0", "(0, inf)"});
  expect_input_error([&] { sim.add_particle({.radius = -1e-3}); }, {"radius = -0.001"});
  expect_input_error([&] { sim.add_particle({.radius = 1e-3, .material = 3}); }, {"material index = 3", "[0, 1)"});
  expect_input_error([&] { sim.add_wall(PlaneWall::fixed(Vec3::Zero(), Vec3::Zero(), 0)); }, {"normal length", "= 0"});
  expect_input_error([&] { sim.add_wall(PlaneWall::fixed(Vec3::Zero(), Vec3::UnitZ(), 2)); }, {"wall 0 material", "= 2"});
  expect_input_error(
      [&] { (void)PlaneWall::servo(Vec3::Zero(), Vec3::UnitZ(), 0, {.target_stress = -1, .area = 1, .max_speed = 1}); },
      {"target_stress = -1", "[0, inf)"});
  expect_input_error(
      [&] { (void)PlaneWall::servo(Vec3::Zero(), Vec3::UnitZ(), 0, {.target_stress = 1, .area = 0, .max_speed = 1}); },
      {"area = 0"});
  expect_input_error([&] {
    (void)PlaneWall::servo(Vec3::Zero(), Vec3::UnitZ(), 0,
                           {.target_stress = 1, .area = 1, .max_speed = 1, .relaxation = 1.5});
  }, {"relaxation = 1.5", "(0, 1]"});
  expect_input_error([&] { Simulation<> empty{MaterialTable{}}; }, {"material table is empty"});
}

TEST_CASE("a time step <= 0 or above the critical step is rejected") {
  MaterialTable table;
  table.add(good());
  Simulation<> sim(table);
  sim.add_particle({.position = Vec3(0, 0, 0), .radius = 0.5e-3});
  sim.add_particle({.position = Vec3(5e-3, 0, 0), .radius = 2e-3});
  const TimestepLimits limits = sim.timestep_limits();
  // Rayleigh time of the smallest particle, computed here from its definition.
  const double g_modulus = 4e10 / (2 * 1.28);
  const double t_r = pi * 0.5e-3 * std::sqrt(2500 / g_modulus) / (0.1631 * 0.28 + 0.8766);
  CHECK(limits.rayleigh == doctest::Approx(t_r).epsilon(1e-12));
  CHECK(limits.critical() == doctest::Approx(0.4 * t_r).epsilon(1e-12));
  expect_input_error([&] { sim.set_timestep(0.0); }, {"time step = 0", "allowed range (0,"});
  expect_input_error([&] { sim.set_timestep(-1e-7); }, {"time step = -1e-07"});
  expect_input_error([&] { sim.set_timestep(1.01 * limits.critical()); },
                     {"exceeds the critical step", "Rayleigh", "material 'rock'", "recommended step"});
  sim.set_timestep(limits.critical());  // the critical step itself is allowed
  // A fast impact shortens the contact time: the same step becomes too large.
  sim.set_expected_impact_speed(500.0);
  expect_input_error([&] { sim.step(); }, {"exceeds the critical step", "Hertz contact time", "500 m/s"});
  // Stepping before a time step is set is an error, too.
  Simulation<> unset(table);
  unset.add_particle({.radius = 1e-3});
  expect_input_error([&] { unset.step(); }, {"time step = 0", "set_timestep"});
}

namespace {

// Runs f, expects an InstabilityError whose message contains every fragment; returns it.
InstabilityError expect_instability(const std::function<void()>& f, const std::vector<std::string>& fragments) {
  try {
    f();
  } catch (const InstabilityError& error) {
    const std::string message = error.what();
    INFO("message: " << message);
    for (const std::string& fragment : fragments) {
      CHECK(message.find(fragment) != std::string::npos);
    }
    return error;
  }
  FAIL("no InstabilityError; expected one mentioning " << fragments.front());
  return InstabilityError("", 0, 0);
}

}  // namespace

TEST_CASE("an unstable run stops with the particle and the step") {
  MaterialTable table;
  table.add(good());
  SUBCASE("a non-finite state") {
    Simulation<> sim(table);
    sim.add_particle({.position = Vec3(0, 0, 0), .radius = 1e-3});
    sim.add_particle({.position = Vec3(1, 0, 0), .radius = 1e-3});
    sim.set_timestep(1e-8);
    sim.run(5);
    sim.particles().velocity()[1].x() = not_a_number;  // as if a force had blown up
    const InstabilityError error = expect_instability([&] { sim.run(5); }, {"particle 1", "non-finite", "step 5"});
    CHECK(error.particle_id() == 1);
    CHECK(error.step() == 5);
  }
  SUBCASE("an overlap larger than a radius (as left by a step that was far too large)") {
    Simulation<> sim(table);
    sim.add_particle({.position = Vec3(0, 0, 0), .radius = 1e-3});
    sim.add_particle({.position = Vec3(3e-3, 0, 0), .radius = 1e-3});
    sim.add_particle({.position = Vec3(3.7e-3, 0, 0), .radius = 1.5e-3});  // overlaps particle 1 by 1.8 mm
    sim.set_timestep(1e-8);
    const InstabilityError error = expect_instability(
        [&] { sim.step(); },
        {"particles 1 and 2 overlap by 0.0018", "more than the smaller radius 0.001", "at step 0"});
    CHECK(error.particle_id() == 1);
  }
  SUBCASE("a particle pushed through a wall") {
    Simulation<> sim(table);
    sim.add_particle({.position = Vec3(0, 0, -0.2e-3), .radius = 1e-3});
    sim.add_wall(PlaneWall::fixed(Vec3::Zero(), Vec3::UnitZ(), 0));
    sim.set_timestep(1e-8);
    expect_instability([&] { sim.step(); }, {"particle 0 overlaps wall 0", "at step 0"});
  }
  SUBCASE("of many particles through two walls, the first wall's first one in its list is named") {
    // 300 spheres in a row on the floor (wall 1), the wall loop's blocks of 64 five times over; three are
    // pushed through walls: id 250 through wall 0 (x = 0), ids 70 and 200 through wall 1, each by more
    // than its radius. The report names wall 0's, and without it the floor's lowest id, on any number
    // of threads (every wall's list is in id order).
    for (const bool through_wall_0 : {true, false}) {
      for (const int threads : {1, 2}) {
        const testing::ThreadSettings settings(16);
        set_thread_count(threads);
        Simulation<> sim(table);
        for (int k = 0; k < 300; ++k) {
          const double z = k == 70 || k == 200 ? -0.3e-3 : 0.9e-3;
          const double x = k == 250 && through_wall_0 ? -0.4e-3 : 3e-3 * (k + 1);
          sim.add_particle({.position = Vec3(x, 0, z), .radius = 1e-3});
        }
        sim.add_wall(PlaneWall::fixed(Vec3::Zero(), Vec3::UnitX(), 0));
        sim.add_wall(PlaneWall::fixed(Vec3::Zero(), Vec3::UnitZ(), 0));
        sim.set_timestep(1e-8);
        INFO("threads " << threads << ", through wall 0: " << through_wall_0);
        const InstabilityError error = expect_instability(
            [&] { sim.step(); }, {through_wall_0 ? "particle 250 overlaps wall 0" : "particle 70 overlaps wall 1",
                                  "at step 0"});
        CHECK(error.particle_id() == (through_wall_0 ? 250u : 70u));
      }
    }
  }
}

TEST_CASE("set_load, set_motion, the particle setters and bond_loads name an unknown id, index or load") {
  MaterialTable table;
  table.add(good());
  Simulation<contact::HertzMindlin, bond::TimoshenkoBeam> sim(
      table, {}, bond::TimoshenkoBeam({.youngs_modulus = 2e10, .poisson_ratio = 0.2}));
  sim.add_particle({.position = Vec3(0, 0, 0), .radius = 1e-3});
  sim.add_particle({.position = Vec3(2e-3, 0, 0), .radius = 1e-3});
  expect_input_error([&] { sim.set_load(0, Vec3::UnitX()); },
                     {"set_load: load index = 0", "[0, 0)", "not a particle id"});
  const std::size_t load = sim.add_load({.id = 1, .force = Vec3::UnitX()});
  expect_input_error([&] { sim.set_load(load + 1, Vec3::UnitX()); }, {"load index = 1", "[0, 1)"});
  expect_input_error([&] { sim.add_load({.id = 7}); }, {"load: particle id = 7", "ids are 0 to 1"});
  expect_input_error([&] { sim.add_load({.id = 0, .arm = Vec3(inf, 0, 0)}); }, {"load arm[0] = inf"});
  expect_input_error([&] { sim.set_motion(9, Motion::fixed); }, {"set_motion: particle id = 9", "ids are 0 to 1"});
  sim.set_motion(1, Motion::pinned);
  CHECK(sim.particles().motion()[1] == Motion::pinned);
  expect_input_error([&] { sim.particles().set_motion(2, Motion::fixed); },
                     {"ParticleStore::set_motion: storage index = 2", "[0, 2)"});
  expect_input_error([&] { sim.particles().set_mass(5, 1.0); }, {"set_mass: storage index = 5"});
  expect_input_error([&] { sim.particles().set_inertia(5, 1.0); }, {"set_inertia: storage index = 5"});
  expect_input_error([&] { sim.particles().set_radius(5, 1.0, table); }, {"set_radius: storage index = 5"});
  expect_input_error([&] { (void)sim.bond_loads(0); }, {"bond_loads: bond index = 0", "[0, 0)"});
  expect_input_error([&] { sim.create_bond(0, 3); }, {"create_bond: second particle: particle id = 3"});
  expect_input_error([&] { sim.create_bond(1, 1); }, {"both particles have id 1"});
  CHECK(sim.create_bond(1, 0) == 0);
  expect_input_error([&] { sim.create_bond(0, 1); }, {"particles 0 and 1 are bonded already (bond 0)"});
}

namespace {

// A cantilever of two 1 mm rock spheres (sphere 0 fixed) under a steady shear load on sphere 1, bonded
// by `Law`.
template <class Law>
Simulation<contact::HertzMindlin, Law> loaded_cantilever(const Law& law) {
  MaterialTable table;
  table.add(good());
  Simulation<contact::HertzMindlin, Law> sim(table, {}, law);
  sim.add_particle({.position = Vec3(0, 0, 0), .radius = 1e-3, .motion = Motion::fixed});
  sim.add_particle({.position = Vec3(2e-3, 0, 0), .radius = 1e-3});
  REQUIRE(sim.create_bonds() == 1);
  sim.add_load({.id = 1, .force = Vec3(0, 5.0, 0)});  // a tip deflection near 0.6 um
  sim.set_timestep(0.3 * sim.timestep_limits().critical());
  return sim;
}

bond::TimoshenkoBeam rock_bond() {
  return bond::TimoshenkoBeam({.youngs_modulus = 2.25e10, .poisson_ratio = 0.2});
}

}  // namespace

TEST_CASE("a run whose law creates energy stops when a particle outruns its material's P-wave speed") {
  // The circulatory law makes the loaded cantilever flutter: its tip's motion grows exponentially.
  auto sim = loaded_cantilever(testing::CirculatoryBeam{rock_bond(), 0.05});
  const Material rock = good();
  const double nu = rock.poisson_ratio;
  const double p_wave = std::sqrt(rock.youngs_modulus * (1 - nu) / (rock.density * (1 + nu) * (1 - 2 * nu)));
  const InstabilityError error =
      expect_instability([&] { sim.run(10000000); }, {"particle 1", "above the P-wave speed of its material 'rock'",
                                                      detail::format_number(p_wave) + " m/s", "at step"});
  CHECK(error.particle_id() == 1);
  MESSAGE("stopped at step " << error.step() << " (P-wave speed " << p_wave << " m/s): " << std::string(error.what()));
  const double speed =
      std::max(sim.particles().velocity()[1].norm(), sim.particles().angular_velocity()[1].norm() * 1e-3);
  CHECK(speed > p_wave);
  CHECK(speed < 2 * p_wave);  // caught as soon as it passed the bound, not at 1e150 m/s
  // The real law under the same load stays bounded for as long.
  auto sound = loaded_cantilever(rock_bond());
  sound.run(error.step() + 1000);
  CHECK(sound.particles().velocity()[1].norm() < 1.0);
}

TEST_CASE("the energy check stops an energy-creating law long before the speed bound, and passes a sound run") {
  auto fast = loaded_cantilever(testing::CirculatoryBeam{rock_bond(), 0.05});
  const std::uint64_t by_speed = expect_instability([&] { fast.run(10000000); }, {"P-wave speed"}).step();
  auto sim = loaded_cantilever(testing::CirculatoryBeam{rock_bond(), 0.05});
  sim.set_energy_check({.interval = 100, .factor = 2.0});
  const InstabilityError error = expect_instability(
      [&] { sim.run(10000000); }, {"kinetic and elastic energy", "exceeds what the run was given",
                                   "work by gravity, loads and walls", "most energetic particle is 1"});
  CHECK(error.particle_id() == 1);
  MESSAGE("energy check (factor 2) stopped it at step "
          << error.step() << " with the tip at " << sim.particles().velocity()[1].norm()
          << " m/s; the speed bound at step " << by_speed << ": " << std::string(error.what()));
  CHECK(error.step() < by_speed / 4);
  // The sound law, loaded, under gravity and against a moving wall, for 2e5 steps with a tight factor.
  auto sound = loaded_cantilever(rock_bond());
  sound.set_gravity(Vec3(0, 0, -9.81));
  sound.set_energy_check({.interval = 100, .factor = 1.001});
  sound.run(200000);
  CHECK(sound.step_count() == 200000);
  // Refused where the audit cannot book the work: a prescribed particle.
  sound.set_motion(1, Motion::prescribed);
  expect_input_error([&] { sound.run(100); }, {"energy check", "prescribed"});
}

TEST_CASE("set_speed_limit: a user's bound, off, and the default") {
  MaterialTable table;
  table.add(good());
  Simulation<> sim(table);
  sim.add_particle({.position = Vec3(0, 0, 0), .radius = 1e-3, .velocity = Vec3(12, 0, 0)});
  sim.set_timestep(1e-9);
  sim.set_speed_limit(10.0);
  const InstabilityError error =
      expect_instability([&] { sim.step(); }, {"particle 0 moves at 12 m/s", "the speed limit set, 10 m/s"});
  CHECK(error.step() == 0);
  sim.set_speed_limit(infinity);
  sim.particles().velocity()[0].x() = 1e5;  // faster than any wave in rock, but the check is off
  sim.run(4);
  sim.set_speed_limit(0.0);  // each particle's P-wave speed again, checked every fourth step
  const InstabilityError again =
      expect_instability([&] { sim.run(4); }, {"particle 0 moves at 100000 m/s", "P-wave speed"});
  CHECK(again.step() == 4);
  expect_input_error([&] { sim.set_speed_limit(-1.0); }, {"speed limit = -1", "[0, inf]"});
  expect_input_error([&] { sim.set_energy_check({.interval = 0}); }, {"energy check interval = 0"});
  expect_input_error([&] { sim.set_energy_check({.factor = 1.0}); }, {"energy check factor = 1", "(1, inf)"});
}
