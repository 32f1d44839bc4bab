// Rigid motion carries no load; loads turn with the bond; the physics does not depend on which end is i.
#include "bonded.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <string>
#include <utility>
#include <vector>

using namespace breccia;
using namespace breccia::testing;

namespace {

constexpr double r = 1e-3;

// The axial force of a 1 um stretch of a bond between two spheres of radius r at 2r.
double micron_force() {
  const bond::TimoshenkoBeam law(rock_bond());
  return law.coefficients(law.section(r, 2 * r)).a * 1e-6;
}

// Sets every particle to the rigid motion x(t) = c + V t + R(Omega t)(x0 - c): exact positions, the
// velocities V + Omega x (x - c(t)) and the spins Omega.
void prescribe_rigid(BondedSim& sim, const std::vector<Vec3>& start, const Vec3& centre, const Vec3& velocity,
                     const Vec3& omega, double t) {
  const double rate = omega.norm();
  const Vec3 c = centre + velocity * t;
  for (std::size_t a = 0; a < start.size(); ++a) {
    const Vec3 arm = rate > 0 ? rotate(start[a] - centre, omega, rate * t) : Vec3(start[a] - centre);
    sim.particles().position()[a] = c + arm;
    sim.particles().velocity()[a] = velocity + omega.cross(arm);
    sim.particles().angular_velocity()[a] = omega;
  }
}

BondedSim prescribed_assembly(const std::vector<Vec3>& positions) {
  BondedSim sim(rock_table(), {}, bond::TimoshenkoBeam(rock_bond()));
  for (const Vec3& x : positions) {
    sim.add_particle({.position = x, .radius = r, .motion = Motion::prescribed});
  }
  return sim;
}

// Largest force and torque (over particles) in the last evaluation.
std::pair<double, double> largest_load(const BondedSim& sim) {
  double f = 0.0;
  double m = 0.0;
  for (std::size_t a = 0; a < sim.particles().size(); ++a) {
    f = std::max(f, sim.particles().force()[a].norm());
    m = std::max(m, sim.particles().torque()[a].norm());
  }
  return {f, m};
}

// Runs one full turn of rigid rotation (plus a translation) in `steps` steps; returns the largest load.
std::pair<double, double> tumble(const std::vector<Vec3>& positions, const Vec3& axis, int steps) {
  BondedSim sim = prescribed_assembly(positions);
  REQUIRE(sim.create_bonds() >= positions.size() - 1);
  const double critical = sim.timestep_limits().critical();
  const Vec3 omega = axis.normalized() * (2 * pi / (steps * 0.5 * critical));
  sim.set_timestep(0.5 * critical);
  Vec3 centre = Vec3::Zero();
  for (const Vec3& x : positions) {
    centre += x / static_cast<double>(positions.size());
  }
  const Vec3 velocity(0.3, -0.2, 0.1);
  std::pair<double, double> worst{0.0, 0.0};
  for (int s = 0; s < steps; ++s) {
    prescribe_rigid(sim, positions, centre, velocity, omega, sim.time());
    sim.step();
    const auto [f, m] = largest_load(sim);
    worst = {std::max(worst.first, f), std::max(worst.second, m)};
  }
  return worst;
}

}  // namespace

TEST_CASE("a full rigid tumble of a bonded pair and of a bonded triangle carries no load") {
  const double reference = micron_force();
  const std::vector<Vec3> pair{Vec3(0, 0, 0), Vec3(2 * r, 0, 0)};
  const std::vector<Vec3> triangle{Vec3(0, 0, 0), Vec3(2 * r, 0, 0), Vec3(r, std::sqrt(3.0) * r, 0)};
  for (const Vec3& axis : {Vec3(0, 0, 1), Vec3(0, 1, 0), Vec3(1, 0, 0), Vec3(1, 2, 3)}) {
    for (const auto* shape : {&pair, &triangle}) {
      const auto [f, m] = tumble(*shape, axis, 4000);
      MESSAGE(std::string(shape == &pair ? "pair" : "triangle") << ", 360 deg about (" << axis.transpose()
                                                     << "): largest force / (force of a 1 um stretch) = " << f / reference
                                                     << ", largest torque / (that force x r) = " << m / (reference * r));
      CHECK(f < 1e-9 * reference);
      CHECK(m < 1e-9 * reference * r);
    }
  }
}

TEST_CASE("bonds along +-x, +-y, +-z and oblique behave alike: the same shear load, carried through a full tumble") {
  const double reference = micron_force();
  std::vector<double> loads;
  for (const Vec3& direction : {Vec3(1, 0, 0), Vec3(-1, 0, 0), Vec3(0, 1, 0), Vec3(0, -1, 0), Vec3(0, 0, 1),
                                Vec3(0, 0, -1), Vec3(1, 1, 1), Vec3(-0.3, 0.9, -0.2)}) {
    const Vec3 n = direction.normalized();
    BondedSim sim = prescribed_assembly({Vec3::Zero(), 2 * r * n});
    REQUIRE(sim.create_bonds() == 1);
    const double dt = 0.5 * sim.timestep_limits().critical();
    sim.set_timestep(dt);
    // Shear j sideways by 1 um in 100 steps (both ends kept from turning), then rest one step.
    const Vec3 side = n.unitOrthogonal();
    const int shear_steps = 100;
    for (int s = 0; s < shear_steps; ++s) {
      sim.particles().velocity()[1] = side * (1e-6 / (shear_steps * dt));
      sim.step();
    }
    sim.particles().velocity()[1].setZero();
    sim.step();
    const double sheared = sim.particles().force()[1].norm();
    const Vec3 body_force = sim.particles().force()[1];
    loads.push_back(sheared);
    // Now turn the deformed pair rigidly by 360 degrees about an oblique axis: the load turns with it.
    const std::vector<Vec3> start{sim.particles().position()[0], sim.particles().position()[1]};
    const Vec3 omega = Vec3(0.2, -0.5, 1.0).normalized() * (2 * pi / (4000 * dt));
    const double t0 = sim.time();
    double drift = 0.0;
    // The positions turned by the angle the particles' orientations have turned (the spin of each step
    // turns them in that step's drift).
    for (int s = 0; s < 4000; ++s) {
      const double angle = omega.norm() * (sim.time() - t0);
      prescribe_rigid(sim, start, start[0], Vec3::Zero(), omega, sim.time() - t0);
      sim.step();
      const Vec3 expected = rotate(body_force, omega, angle);
      drift = std::max(drift, (sim.particles().force()[1] - expected).norm() / sheared);
    }
    MESSAGE("bond along (" << n.transpose() << "): shear load of a 1 um offset " << sheared
                           << " N; largest deviation from the rigidly turned load over a full tumble, relative: " << drift);
    CHECK(drift < 1e-9);  // the loads are those of the configuration: exact to round-off
  }
  for (const double load : loads) {
    CHECK(load == Relative(loads.front()).epsilon(1e-9));
  }
  CHECK(loads.front() > 0.01 * reference);
}

TEST_CASE("a freely spinning bonded pair carries the centripetal force mu Omega^2 L") {
  BondedSim sim(rock_table(), {}, bond::TimoshenkoBeam(rock_bond()));
  sim.add_particle({.position = Vec3(0, 0, 0), .radius = r});
  sim.add_particle({.position = Vec3(2 * r, 0, 0), .radius = r});
  REQUIRE(sim.create_bonds() == 1);
  const double a = sim.bonds()[0].state.k.a;
  const double m = sim.particles().mass()[0];
  const double mu = 0.5 * m;
  const double omega = std::sqrt(1e-3 * a / mu);  // stretch of about 1e-3 L
  // Start on the steady state: stretch s with a s = mu Omega^2 (L + s), spinning rigidly about the centre.
  const double length = 2 * r;
  const double stretch = mu * omega * omega * length / (a - mu * omega * omega);
  const double spacing = length + stretch;
  const Vec3 spin(0, 0, omega);
  for (int k = 0; k < 2; ++k) {
    const Vec3 arm((k == 0 ? -0.5 : 0.5) * spacing, 0, 0);
    sim.particles().position()[k] = Vec3(r, 0, 0) + arm;
    sim.particles().velocity()[k] = spin.cross(arm);
    sim.particles().angular_velocity()[k] = spin;
  }
  sim.set_timestep(0.1 * sim.timestep_limits().critical());
  const double period = 2 * pi / omega;
  double sum_force = 0.0;
  double sum_theory = 0.0;
  double lowest = infinity;
  double highest = 0.0;
  while (sim.time() < 5 * period) {
    sim.step();
    const Vec3 d = sim.particles().position()[1] - sim.particles().position()[0];
    const double tension = sim.bonds()[0].state.force.x();
    sum_force += tension;
    const Vec3 w = sim.particles().velocity()[1] - sim.particles().velocity()[0];
    const double tangential = (w - w.dot(d.normalized()) * d.normalized()).norm();
    sum_theory += mu * tangential * tangential / d.norm();  // mu Omega^2 L with the present Omega and L
    lowest = std::min(lowest, d.norm());
    highest = std::max(highest, d.norm());
  }
  const double theory = mu * omega * omega * spacing;
  MESSAGE("spinning pair over 5 turns: mean bond tension " << sum_force / sim.step_count() << " N; mu Omega^2 L "
                                                          << theory << " N (with the present Omega and L: "
                                                          << sum_theory / sim.step_count() << " N); length within ["
                                                          << lowest << ", " << highest << "] m");
  CHECK(sum_force / sim.step_count() == Relative(theory).epsilon(0.01));
  CHECK(sum_force == Relative(sum_theory).epsilon(0.01));
  CHECK((highest - lowest) < 0.3 * stretch);  // stays on its orbit: no spurious stretch accumulates
  CHECK(sim.intact_bond_count() == 1);
}

TEST_CASE("swapping i and j in a bond gives identical trajectories") {
  // A bonded triangle with arbitrary velocities and spins, built once in one order and once in reverse
  // (so the bond ends, oriented by id, are exchanged).
  const std::vector<Vec3> x{Vec3(0, 0, 0), Vec3(2 * r, 0.1 * r, 0), Vec3(r, 1.7 * r, 0.2 * r)};
  const std::vector<Vec3> v{Vec3(0.01, -0.02, 0.005), Vec3(-0.01, 0.01, 0.0), Vec3(0.0, 0.02, -0.01)};
  const std::vector<Vec3> w{Vec3(5, -3, 8), Vec3(-2, 4, 1), Vec3(3, 3, -6)};
  const auto build = [&](bool reverse) {
    BondedSim sim(rock_table(), {}, bond::TimoshenkoBeam(rock_bond()));
    for (int k = 0; k < 3; ++k) {
      const int s = reverse ? 2 - k : k;
      sim.add_particle({.position = x[s], .radius = r, .velocity = v[s], .angular_velocity = w[s]});
    }
    REQUIRE(sim.create_bonds() == 3);
    sim.set_timestep(0.3 * sim.timestep_limits().critical());
    sim.run(5000);
    return sim;
  };
  const BondedSim forward = build(false);
  const BondedSim backward = build(true);
  double worst = 0.0;
  double worst_spin = 0.0;
  double moved = 0.0;
  for (int k = 0; k < 3; ++k) {
    const std::size_t other = static_cast<std::size_t>(2 - k);
    worst = std::max(worst, (forward.particles().position()[k] - backward.particles().position()[other]).norm());
    worst_spin = std::max(worst_spin, (forward.particles().angular_velocity()[k] -
                                       backward.particles().angular_velocity()[other]).norm() /
                                          forward.particles().angular_velocity()[k].norm());
    moved = std::max(moved, (forward.particles().position()[k] - x[k]).norm());
  }
  MESSAGE("after 5000 steps: particles moved up to " << moved << " m; the two orderings differ by " << worst
                                                     << " m in position and " << worst_spin << " (relative) in spin");
  // Identical to round-off: the ends' formulas are not symmetric in floating point, only in exact arithmetic.
  CHECK(moved > 1e-7);
  CHECK(worst < 1e-10 * 2 * r);
  CHECK(worst_spin < 1e-8);
}

TEST_CASE("a bond created between moving particles is stress-free until they move, and evaluations outside a step add nothing") {
  const auto check = [](auto sim) {
    sim.add_particle({.position = Vec3(0, 0, 0), .radius = r, .velocity = Vec3(0, -0.05, 0), .angular_velocity = Vec3(0, 0, 30)});
    sim.add_particle({.position = Vec3(2 * r, 0, 0), .radius = r, .velocity = Vec3(0, 0.05, 0.02)});
    REQUIRE(sim.create_bonds() == 1);
    sim.set_timestep(0.2 * sim.timestep_limits().critical());
    sim.evaluate_forces();
    CHECK(sim.particles().force()[1].norm() == 0.0);
    CHECK(sim.particles().torque()[0].norm() == 0.0);
    sim.step();
    sim.evaluate_forces();
    const Vec3 once = sim.particles().force()[1];
    sim.evaluate_forces();  // repeated: the same forces
    CHECK(sim.particles().force()[1] == once);
    CHECK(once.norm() > 0.0);
  };
  check(BondedSim(rock_table(), {}, bond::TimoshenkoBeam(rock_bond())));
  check(Simulation<contact::HertzMindlin, bond::TimoshenkoBeam, drag::None, integrate::VelocityVerlet>(
      rock_table(), {}, bond::TimoshenkoBeam(rock_bond())));
}

TEST_CASE(
    "create_bond bonds two named particles as create_bonds would, at any distance, and keeps the list in key order") {
  const std::vector<Vec3> x{Vec3(0, 0, 0), Vec3(2 * r, 0, 0), Vec3(0, 5 * r, 0), Vec3(2 * r, 5 * r, 0.1 * r)};
  const auto build = [&] {
    BondedSim sim(rock_table(), {}, bond::TimoshenkoBeam(rock_bond()));
    for (std::size_t k = 0; k < x.size(); ++k) {
      sim.add_particle({.position = x[k], .radius = r, .angular_velocity = Vec3(3.0 * k, -1.0, 2.0)});
    }
    sim.set_timestep(0.3 * sim.timestep_limits().critical());
    sim.run(50);  // the particles have turned: a bond made now holds their present orientations
    return sim;
  };
  BondedSim by_rule = build();
  BondedSim by_name = build();
  REQUIRE(by_rule.create_bonds() == 2);  // (0, 1) and (2, 3)
  CHECK(by_name.create_bond(3, 2) == 0);
  CHECK(by_name.create_bond(0, 1) == 0);  // inserted in front: bonds stay in key order
  CHECK(by_name.create_bond(1, 2) == 1);  // 5.4 radii apart: far beyond lambda_c, bonded all the same
  REQUIRE(by_name.bonds().size() == 3);
  CHECK(by_name.find_bond(2, 1) == 1);
  CHECK(by_name.find_bond(0, 3) == 3);
  for (const auto& [a, b] : {std::pair<ParticleId, ParticleId>{0, 1}, {2, 3}}) {
    const auto& named = by_name.bonds()[by_name.find_bond(a, b)].state;
    const auto& ruled = by_rule.bonds()[by_rule.find_bond(a, b)].state;
    CHECK(named.rest_i.coeffs() == ruled.rest_i.coeffs());
    CHECK(named.rest_j.coeffs() == ruled.rest_j.coeffs());
    CHECK(named.length == ruled.length);
    CHECK(named.k.a == ruled.k.a);
    CHECK(named.tensile_strength == ruled.tensile_strength);
  }
  // Stress-free where it was made (to the round-off of turning its frame into and out of the particles'
  // body frames): no loads until the particles move.
  const double reference = micron_force();
  CHECK(by_name.bond_loads(1).force_j.norm() < 1e-12 * reference);
  CHECK(by_name.bond_loads(1).torque_i.norm() < 1e-12 * reference * r);
}

TEST_CASE("bond_loads gives, in global components, the loads the next step applies") {
  // A pair sheared, stretched and twisted; the force evaluation of the particles alone (no contact) is
  // the bond's loads to the last bit.
  BondedSim sim(rock_table(), {}, bond::TimoshenkoBeam(rock_bond()));
  sim.add_particle({.position = Vec3(0, 0, 0), .radius = r});
  sim.add_particle({.position = Vec3(2 * r, 0, 0), .radius = r});
  REQUIRE(sim.create_bonds() == 1);
  sim.set_timestep(0.3 * sim.timestep_limits().critical());
  sim.particles().position()[1] += Vec3(1e-6, 2e-6, -1e-6);
  sim.particles().orientation()[1] = Quaternion(Eigen::AngleAxisd(1e-3, Vec3(1, 2, 3).normalized()));
  const BondLoads loads = sim.bond_loads(0);
  sim.evaluate_forces();
  CHECK(loads.force_i == sim.particles().force()[0]);
  CHECK(loads.force_j == sim.particles().force()[1]);
  CHECK(loads.torque_i == sim.particles().torque()[0]);
  CHECK(loads.torque_j == sim.particles().torque()[1]);
  CHECK(loads.force_j.norm() > 0.0);
  MESSAGE("force on j " << loads.force_j.transpose() << " N, torque on j " << loads.torque_j.transpose() << " N m");
}
