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

TEST_CASE("Morton keys interleave the bits of x, y and z") {
  CHECK(morton_key(0, 0, 0) == 0);
  CHECK(morton_key(1, 0, 0) == 1);
  CHECK(morton_key(0, 1, 0) == 2);
  CHECK(morton_key(0, 0, 1) == 4);
  CHECK(morton_key(3, 3, 3) == 63);
  CHECK(morton_key(2, 0, 0) == 8);  // bit 1 of x to bit 3
  CHECK(morton_key(0x1FFFFF, 0x1FFFFF, 0x1FFFFF) == 0x7FFFFFFFFFFFFFFFULL);  // all 63 bits
  // Independently: bit b of each coordinate, one by one.
  const std::uint32_t x = 0x15A3C, y = 0x0F0F1, z = 0x1ABCD;
  std::uint64_t expected = 0;
  for (unsigned b = 0; b < 21; ++b) {
    expected |= static_cast<std::uint64_t>((x >> b) & 1U) << (3 * b);
    expected |= static_cast<std::uint64_t>((y >> b) & 1U) << (3 * b + 1);
    expected |= static_cast<std::uint64_t>((z >> b) & 1U) << (3 * b + 2);
  }
  CHECK(morton_key(x, y, z) == expected);
}

TEST_CASE("Morton order: a permutation that visits a grid in Z-order and puts neighbours near each other") {
  // The 2 x 2 x 2 corners of a cube, given in reverse: Z-order is x fastest, then y, then z.
  std::vector<Vec3> corners;
  for (int k = 7; k >= 0; --k) {
    corners.emplace_back(k & 1, (k >> 1) & 1, (k >> 2) & 1);
  }
  const std::vector<std::size_t> order = morton_order(corners);
  for (std::size_t k = 0; k < 8; ++k) {
    CHECK(order[k] == 7 - k);
  }
  // Random points: the order is a permutation, and consecutive points in it lie far closer than in the
  // given (random) order.
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<Vec3> points(4000);
  for (Vec3& p : points) {
    p = Vec3(unit(rng), unit(rng), 0.05 * unit(rng));
  }
  const std::vector<std::size_t> sorted = morton_order(points);
  std::vector<std::size_t> check = sorted;
  std::sort(check.begin(), check.end());
  for (std::size_t k = 0; k < check.size(); ++k) {
    REQUIRE(check[k] == k);
  }
  double random_walk = 0.0, curve_walk = 0.0;
  for (std::size_t k = 1; k < points.size(); ++k) {
    random_walk += (points[k] - points[k - 1]).norm();
    curve_walk += (points[sorted[k]] - points[sorted[k - 1]]).norm();
  }
  MESSAGE("mean step between consecutive points: given order " << random_walk / 3999 << ", Morton order "
                                                               << curve_walk / 3999);
  // Random order: about 0.52 (the mean distance of two random points of the unit square). Z-order on
  // 4,000 points: a few times the spacing 1/sqrt(4000) = 0.016.
  CHECK(random_walk / 3999 > 0.45);
  CHECK(curve_walk / 3999 < 0.05);
  CHECK(morton_order(std::vector<Vec3>{}).empty());
  CHECK(morton_order(std::vector<Vec3>{Vec3(1, 2, 3)}) == std::vector<std::size_t>{0});
}
