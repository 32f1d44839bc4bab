// An undamped bonded lattice conserves kinetic + bond strain energy, and the bond time-step limit is safe.
#include "bonded.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <random>
#include <vector>

using namespace breccia;
using namespace breccia::testing;

namespace {

constexpr double r = 1e-3;

// A 4 x 4 x 4 simple cubic lattice of touching spheres (144 bonds), slightly jiggled, with random
// velocities and spins.
BondedSim lattice(unsigned seed) {
  BondedSim sim(rock_table(), {}, bond::TimoshenkoBeam(rock_bond()));
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) {
      for (int k = 0; k < 4; ++k) {
        sim.add_particle({.position = Vec3(2 * r * i, 2 * r * j, 2 * r * k) + 1e-2 * r * Vec3(u(rng), u(rng), u(rng)),
                          .radius = r,
                          .velocity = 1e-2 * Vec3(u(rng), u(rng), u(rng)),
                          .angular_velocity = 10.0 * Vec3(u(rng), u(rng), u(rng))});
      }
    }
  }
  REQUIRE(sim.create_bonds() == 144);
  return sim;
}

double bonded_energy(const BondedSim& sim) {
  const Energies e = sim.energies();
  return e.kinetic() + e.bond_strain;
}

}  // namespace

TEST_CASE("an undamped bonded lattice conserves kinetic + bond strain energy over 1e4 steps") {
  BondedSim sim = lattice(5);
  sim.set_timestep(0.3 * sim.timestep_limits().critical());
  CentredEnergy centred;
  centred.before(sim);
  sim.step();
  const double start = centred.after(sim);
  double lowest = start;
  double highest = start;
  double most_strain = 0.0;
  double naive_low = infinity;
  double naive_high = 0.0;
  for (int s = 0; s < 10000; ++s) {
    centred.before(sim);
    sim.step();
    const double e = centred.after(sim);
    lowest = std::min(lowest, e);
    highest = std::max(highest, e);
    most_strain = std::max(most_strain, sim.energies().bond_strain);
    naive_low = std::min(naive_low, bonded_energy(sim));
    naive_high = std::max(naive_high, bonded_energy(sim));
  }
  MESSAGE("lattice of 64 spheres, 144 bonds, 1e4 steps at 0.3 x critical: kinetic (time-centred) + strain varies by "
          << (highest - lowest) / start << " of the start; with the end-of-step velocities within ["
          << naive_low / start << ", " << naive_high / start << "]; strain energy reached " << most_strain / start
          << " of the total");
  CHECK(most_strain > 0.2 * start);  // energy really moves between motion and strain
  CHECK(lowest > 0.995 * start);
  CHECK(highest < 1.005 * start);
  CHECK(sim.contact_count() == 0);
}

TEST_CASE("the bond time-step limit is safe: at the critical step the lattice stays bounded, and a larger step is refused") {
  BondedSim stable = lattice(6);
  const double critical = stable.timestep_limits().critical();
  MESSAGE("critical step " << critical << " s, set by " << stable.timestep_limits().governing());
  CHECK(stable.timestep_limits().governing().find("bond") != std::string::npos);
  stable.set_timestep(critical);
  const double start = bonded_energy(stable);
  stable.run(20000);
  CHECK(bonded_energy(stable) < 1.1 * start);
  BondedSim refused = lattice(6);
  CHECK_THROWS_AS(refused.set_timestep(1.01 * critical), InputError);
}
