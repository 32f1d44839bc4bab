// The order of particles in storage does not change a run.
#include "breccia/breccia.hpp"
#include "packing.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <numeric>
#include <random>
#include <utility>
#include <vector>

using namespace breccia;

namespace {

template <class Method = integrate::SymplecticEuler>
Simulation<contact::HertzMindlin, bond::None, drag::None, Method> make_box(std::uint64_t seed) {
  MaterialTable table;
  table.add({.name = "grain", .youngs_modulus = 5e7, .poisson_ratio = 0.3, .density = 2500, .restitution = 0.6,
             .sliding_friction = 0.4, .rolling_friction = 0.05});
  Simulation<contact::HertzMindlin, bond::None, drag::None, Method> sim(table);
  const Vec3 box(0.015, 0.015, 0.03);
  const auto spheres = testing::random_spheres(150, 0.5e-3, 2e-3, Vec3::Zero(), box, seed);
  std::mt19937_64 rng(seed + 1);
  std::normal_distribution<double> gauss(0.0, 0.3);
  for (const auto& s : spheres) {
    sim.add_particle({.position = s.centre, .radius = s.radius, .velocity = Vec3(gauss(rng), gauss(rng), gauss(rng)),
                      .angular_velocity = Vec3(gauss(rng), gauss(rng), gauss(rng)) * 100.0});
  }
  sim.add_wall(PlaneWall::fixed(Vec3::Zero(), Vec3::UnitZ(), 0));
  for (int k = 0; k < 2; ++k) {
    sim.add_wall(PlaneWall::fixed(Vec3::Zero(), Vec3::Unit(k), 0));
    sim.add_wall(PlaneWall::fixed(box, -Vec3::Unit(k), 0));
  }
  sim.set_gravity(Vec3(0, 0, -9.81));
  sim.set_expected_impact_speed(1.5);
  sim.set_timestep(sim.timestep_limits().recommended());
  return sim;
}

// Positions, velocities and spins by id.
std::vector<double> state_by_id(const ParticleStore& p) {
  std::vector<double> out(p.size() * 9);
  for (std::size_t a = 0; a < p.size(); ++a) {
    const std::size_t at = 9 * p.id()[a];
    for (int k = 0; k < 3; ++k) {
      out[at + k] = p.position()[a][k];
      out[at + 3 + k] = p.velocity()[a][k];
      out[at + 6 + k] = p.angular_velocity()[a][k];
    }
  }
  return out;
}

}  // namespace

TEST_CASE_TEMPLATE("swapping two particles in storage gives the same trajectories, to the last bit", Method,
                   integrate::SymplecticEuler, integrate::VelocityVerlet) {
  auto reference = make_box<Method>(31);
  auto swapped = make_box<Method>(31);
  std::vector<std::size_t> order(swapped.particles().size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::swap(order[3], order[97]);
  swapped.particles().permute(order);
  CHECK(swapped.particles().id()[3] == 97);
  for (int block = 0; block < 6; ++block) {
    reference.run(500);
    swapped.run(500);
    CHECK(state_by_id(reference.particles()) == state_by_id(swapped.particles()));
    if (block == 2) {  // reorder again mid-run, this time with a full shuffle
      std::mt19937_64 rng(5);
      std::shuffle(order.begin(), order.end(), rng);
      swapped.particles().permute(order);
    }
  }
  CHECK(reference.contact_count() > 0);
  CHECK(reference.energies().mechanical() == doctest::Approx(swapped.energies().mechanical()).epsilon(1e-12));
}

TEST_CASE_TEMPLATE("evaluating forces for output does not change a run", Method, integrate::SymplecticEuler,
                   integrate::VelocityVerlet) {
  auto reference = make_box<Method>(8);
  auto observed = make_box<Method>(8);
  for (int block = 0; block < 20; ++block) {
    reference.run(100);
    observed.run(100);
    observed.evaluate_forces();
    observed.evaluate_forces();
  }
  CHECK(state_by_id(reference.particles()) == state_by_id(observed.particles()));
  CHECK(reference.contact_count() > 0);
}
