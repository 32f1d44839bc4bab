// The integrators against exact solutions and their order of accuracy.
#include "breccia/breccia.hpp"
#include "support/threads.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>

using namespace breccia;

namespace {

MaterialTable elastic_table() {
  MaterialTable table;
  table.add({.name = "elastic", .youngs_modulus = 1e8, .poisson_ratio = 0.3, .density = 2500, .restitution = 1.0,
             .sliding_friction = 0.0, .rolling_friction = 0.0});
  return table;
}

// Very soft, so that the Rayleigh limit allows the large steps of the exact-solution checks.
MaterialTable soft_table() {
  MaterialTable table;
  table.add({.name = "soft", .youngs_modulus = 1e6, .poisson_ratio = 0.3, .density = 2500});
  return table;
}

// Largest relative energy error of a sphere oscillating in the Hertz well of a floor under gravity,
// released at 1.5 times its static overlap (it never leaves the floor), over five periods.
template <class Method>
double oscillation_energy_error(double steps_per_period) {
  const MaterialTable table = elastic_table();
  Simulation<contact::HertzMindlin, bond::None, drag::None, Method> sim(table);
  const double radius = 2e-3;
  const double g = 9.81;
  const double mass = 2500 * 4.0 / 3.0 * pi * radius * radius * radius;
  const double e_star = effective_youngs_modulus(table[0], table[0]);
  const double k = 4.0 / 3.0 * e_star * std::sqrt(radius);
  const double rest = std::pow(mass * g / k, 2.0 / 3.0);
  sim.add_particle({.position = Vec3(0, 0, radius - 1.5 * rest), .radius = radius});
  sim.add_wall(PlaneWall::fixed(Vec3::Zero(), Vec3::UnitZ(), 0));
  sim.set_gravity(Vec3(0, 0, -g));
  const double omega = std::sqrt(1.5 * k * std::sqrt(rest) / mass);  // linearised about the rest overlap
  const double period = 2 * pi / omega;
  sim.set_timestep(period / steps_per_period);
  const double initial = sim.energies().mechanical();
  const double scale = 0.4 * k * std::pow(1.5 * rest, 2.5);  // elastic energy at release
  double worst = 0.0;
  while (sim.time() < 5 * period) {
    sim.step();
    worst = std::max(worst, std::abs(sim.energies().mechanical() - initial) / scale);
    REQUIRE(sim.walls()[0].contact_count() == 1);
  }
  return worst;
}

}  // namespace

TEST_CASE("symplectic Euler is first order and velocity Verlet second order in the energy error") {
  const double se_coarse = oscillation_energy_error<integrate::SymplecticEuler>(60);
  const double se_fine = oscillation_energy_error<integrate::SymplecticEuler>(120);
  const double vv_coarse = oscillation_energy_error<integrate::VelocityVerlet>(60);
  const double vv_fine = oscillation_energy_error<integrate::VelocityVerlet>(120);
  MESSAGE("energy error, 60 and 120 steps per period: symplectic Euler " << se_coarse << ", " << se_fine << " (ratio "
                                                                       << se_coarse / se_fine << "); velocity Verlet "
                                                                       << vv_coarse << ", " << vv_fine << " (ratio "
                                                                       << vv_coarse / vv_fine << ")");
  CHECK(se_coarse / se_fine == doctest::Approx(2.0).epsilon(0.2));
  CHECK(vv_coarse / vv_fine == doctest::Approx(4.0).epsilon(0.2));
  CHECK(vv_fine < se_fine);
}

TEST_CASE("free fall: both integrators reproduce their exact discrete solutions") {
  const double g = 9.81;
  const double dt = 1e-4;
  const int n = 1000;
  // Symplectic Euler: z_n = -g dt^2 n (n + 1)/2. Velocity Verlet is exact for a constant force: z = -g t^2/2.
  Simulation<> euler(soft_table());
  euler.add_particle({.position = Vec3::Zero(), .radius = 1e-3});
  euler.set_gravity(Vec3(0, 0, -g));
  euler.set_timestep(dt);
  euler.run(n);
  CHECK(euler.particles().position()[0].z() == doctest::Approx(-g * dt * dt * n * (n + 1) / 2.0).epsilon(1e-12));
  CHECK(euler.particles().velocity()[0].z() == doctest::Approx(-g * dt * n).epsilon(1e-12));
  Simulation<contact::HertzMindlin, bond::None, drag::None, integrate::VelocityVerlet> verlet(soft_table());
  verlet.add_particle({.position = Vec3::Zero(), .radius = 1e-3});
  verlet.set_gravity(Vec3(0, 0, -g));
  verlet.set_timestep(dt);
  verlet.run(n);
  const double t = n * dt;
  CHECK(verlet.particles().position()[0].z() == doctest::Approx(-0.5 * g * t * t).epsilon(1e-12));
  CHECK(verlet.particles().velocity()[0].z() == doctest::Approx(-g * t).epsilon(1e-12));
}

TEST_CASE("orientation follows a constant spin exactly") {
  Simulation<> sim(soft_table());
  const Vec3 spin(10.0, 20.0, -5.0);
  sim.add_particle({.position = Vec3::Zero(), .radius = 1e-3, .angular_velocity = spin});
  sim.set_timestep(1e-4);
  sim.run(3000);
  const Quaternion expected(Eigen::AngleAxisd(spin.norm() * sim.time(), spin.normalized()));
  const Quaternion q = sim.particles().orientation()[0];
  CHECK(std::abs(std::abs(q.dot(expected)) - 1.0) < 1e-12);
  CHECK(q.norm() == doctest::Approx(1.0).epsilon(1e-14));
  CHECK((sim.particles().angular_velocity()[0] - spin).norm() == 0.0);
}

TEST_CASE("global (Cundall) damping reduces a constant force by the factor 1 - alpha") {
  // From rest: the first kick sees v = 0 (no damping), every later one (1 - alpha) g.
  const double g = 9.81;
  const double dt = 1e-4;
  const int n = 500;
  for (const double alpha : {0.1, 0.7}) {
    Simulation<> sim(soft_table(), contact::HertzMindlin{}, bond::None{}, drag::None{},
                     integrate::SymplecticEuler{alpha});
    sim.add_particle({.position = Vec3::Zero(), .radius = 1e-3});
    sim.set_gravity(Vec3(0, 0, -g));
    sim.set_timestep(dt);
    sim.run(n);
    CHECK(sim.particles().velocity()[0].z() == doctest::Approx(-g * dt * (1 + (n - 1) * (1 - alpha))).epsilon(1e-12));
  }
}

TEST_CASE("fixed particles stay put and prescribed ones keep their velocity, while both feel forces") {
  Simulation<> sim(elastic_table());
  const double r = 1e-3;
  sim.add_particle({.position = Vec3(0, 0, 0), .radius = r, .motion = Motion::fixed});
  sim.add_particle({.position = Vec3(-2.5 * r, 0, 0), .radius = r, .velocity = Vec3(0.2, 0, 0),
                    .angular_velocity = Vec3(0, 0, 3), .motion = Motion::prescribed});
  sim.set_gravity(Vec3(0, 0, -9.81));
  sim.set_expected_impact_speed(0.2);
  sim.set_timestep(sim.timestep_limits().recommended());
  double largest_push = 0.0;
  const int steps = static_cast<int>(0.6 * r / 0.2 / sim.timestep());
  for (int s = 0; s < steps; ++s) {
    sim.step();
    largest_push = std::max(largest_push, sim.particles().force()[0].x());
  }
  CHECK(sim.particles().position()[0] == Vec3(0, 0, 0));
  CHECK(sim.particles().velocity()[0] == Vec3(0, 0, 0));
  CHECK(sim.particles().velocity()[1] == Vec3(0.2, 0, 0));
  CHECK(sim.particles().position()[1].x() == doctest::Approx(-2.5 * r + 0.2 * sim.time()).epsilon(1e-12));
  CHECK(sim.particles().position()[1].z() == 0.0);  // gravity does not act on a prescribed particle
  CHECK(largest_push > 0.0);                        // but the fixed one felt the prescribed one push it
}

TEST_CASE("the orientation step exp(omega dt / 2) q equals the angle-axis rotation for turns from 1e-9 to 1 rad") {
  // The three branches (half-angle below 1e-5: two terms; below 0.01: the Taylor series; above: sine
  // and cosine) against Eigen's AngleAxis, which evaluates sin and cos of the half-angle: the same unit
  // quaternion to the rounding of a double.
  const Quaternion q = Quaternion(Eigen::AngleAxisd(0.7, Vec3(1, -2, 0.5).normalized()));
  const Vec3 axis = Vec3(0.3, 0.4, -0.8).normalized();
  double worst = 0.0;
  double worst_turn = 0.0;
  double worst_cosine = 0.0;
  for (double angle = 1e-9; angle < 1.0; angle *= 1.37) {
    const double dt = 1e-6;
    const Vec3 omega = axis * (angle / dt);
    const Quaternion step = integrate::detail::rotated(q, omega, dt);
    Quaternion expected = Quaternion(Eigen::AngleAxisd(angle, axis)) * q;
    expected.normalize();
    worst = std::max(worst, (step.coeffs() - expected.coeffs()).cwiseAbs().maxCoeff());
    // The turn alone, relative to its own size: a small turn's sin(h) axis is far below 1e-15, and
    // only this shows that its series are right to the last bits.
    const Quaternion turn = integrate::detail::rotated(Quaternion::Identity(), omega, dt);
    const double half = 0.5 * angle;
    worst_turn = std::max(worst_turn, (turn.vec() - axis * std::sin(half)).norm() / std::sin(half));
    worst_cosine = std::max(worst_cosine, std::abs(turn.w() - std::cos(half)));
  }
  MESSAGE("largest difference in a component: " << worst << "; in a turn's axis part, relative: " << worst_turn
                                                 << "; in its cosine: " << worst_cosine);
  CHECK(worst < 1e-15);
  CHECK(worst_turn < 1e-15);
  CHECK(worst_cosine < 3e-16);
  // No spin: unchanged.
  CHECK(integrate::detail::rotated(q, Vec3::Zero(), 1e-6).coeffs() == q.coeffs());
}

TEST_CASE("the orientation step brings a quaternion of any length back to unit length") {
  // Near unit length one Newton step (3 - |q|^2)/2 does it, leaving an error of order (|q|^2 - 1)^2;
  // a quaternion a caller set far from unit length is normalized exactly.
  const Vec3 omega(3.0, -1.0, 2.0);
  for (const double length : {1.0 + 1e-12, 1.0 - 3e-9, 2.0, 0.01}) {
    const Quaternion q(Quaternion(Eigen::AngleAxisd(0.4, Vec3(0, 1, 1).normalized())).coeffs() * length);
    const Quaternion step = integrate::detail::rotated(q, omega, 1e-4);
    CHECK(std::abs(step.norm() - 1.0) < 4e-16);
    // The turn is the same as for the unit quaternion.
    const Quaternion unit = integrate::detail::rotated(q.normalized(), omega, 1e-4);
    CHECK((step.coeffs() - unit.coeffs()).cwiseAbs().maxCoeff() < 1e-15);
  }
}

TEST_CASE("kick_drift, in its two passes, equals a kick and then a drift to the last bit on 1 and 2 threads") {
  // 300 particles of all four motions with random velocities, spins, loads and rolling resistances,
  // spins from 1e-3 to 1e6 rad/s, so that a step of 2e-7 s takes all three branches of the turn.
  MaterialTable table = soft_table();
  ParticleStore start;
  std::mt19937_64 random(7);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  const auto vector = [&](double scale) -> Vec3 { return Vec3(unit(random), unit(random), unit(random)) * scale; };
  for (int k = 0; k < 300; ++k) {
    const double spin = std::pow(10.0, 4.5 * (unit(random) + 1.0) - 3.0);
    start.add({.position = vector(1.0), .radius = 1e-3 * (1.5 + unit(random)), .velocity = vector(0.5),
               .angular_velocity = vector(1.0).normalized() * spin, .motion = static_cast<Motion>(k % 4)},
              table);
  }
  for (std::size_t a = 0; a < start.size(); ++a) {
    start.force()[a] = vector(1e-3);
    start.torque()[a] = vector(1e-6);
    start.rolling_resistance()[a] = a % 3 == 0 ? 0.0 : 1e-7 * (1.0 + unit(random));
    start.orientation()[a] = Quaternion(Eigen::AngleAxisd(3.0 * unit(random), vector(1.0).normalized()));
  }
  const auto same = [](const auto& left, const auto& right) {
    return left.size() == right.size() &&
           std::memcmp(left.data(), right.data(), left.size() * sizeof(*left.data())) == 0;
  };
  const double dt = 2e-7;
  for (const double damping : {0.0, 0.3}) {
    ParticleStore apart = start;
    integrate::kick(apart, 0.5 * dt, damping);
    integrate::drift(apart, dt);
    for (const int threads : {1, 2}) {
      const testing::ThreadSettings settings(16);
      set_thread_count(threads);
      ParticleStore together = start;
      integrate::kick_drift(together, 0.5 * dt, dt, damping);
      CHECK(same(together.position(), apart.position()));
      CHECK(same(together.velocity(), apart.velocity()));
      CHECK(same(together.angular_velocity(), apart.angular_velocity()));
      CHECK(same(together.orientation(), apart.orientation()));
    }
  }
  // The motions: fixed ones at rest and unturned, pinned ones turned in place, the others moved.
  ParticleStore moved = start;
  integrate::kick_drift(moved, dt, dt, 0.0);
  for (std::size_t a = 0; a < 4; ++a) {
    const bool fixed = a == 1;
    const bool pinned = a == 3;
    CAPTURE(a);
    CHECK((moved.position()[a] == start.position()[a]) == (fixed || pinned));
    CHECK((moved.orientation()[a].coeffs() == start.orientation()[a].coeffs()) == fixed);
  }
}
