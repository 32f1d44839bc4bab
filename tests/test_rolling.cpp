// Rolling friction (type A) against the rigid-body equations of a sphere rolling on a plane.
#include "breccia/breccia.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <vector>

using namespace breccia;

TEST_CASE("a sphere rolling on a plane with rolling friction decelerates at 5/7 mu_r g and stops without reversing") {
  // Rolling without slip, I = 2/5 m R^2, resisting torque mu_r N R with N = m g:
  //   m dv/dt = F,  I domega/dt = -R F - mu_r m g R,  v = omega R   =>   dv/dt = -mu_r g / (1 + I/(m R^2)) = -5/7 mu_r g.
  const double g = 9.81;
  const double radius = 5e-3;
  for (const double mu_r : {0.02, 0.1}) {
    MaterialTable table;
    const MaterialIndex ball = table.add({.name = "ball", .youngs_modulus = 1e8, .poisson_ratio = 0.3, .density = 2500});
    const MaterialIndex floor = table.add({.name = "floor", .youngs_modulus = 1e8, .poisson_ratio = 0.3, .density = 2500});
    table.set_interaction(ball, floor, {.restitution = 0.5, .sliding_friction = 0.8, .rolling_friction = mu_r});
    Simulation<> sim(table);
    // Start at the static overlap, so the sphere does not bounce: m g = 4/3 E* sqrt(R) delta^{3/2}.
    const double mass = 2500 * 4.0 / 3.0 * pi * radius * radius * radius;
    const double e_star = effective_youngs_modulus(table[ball], table[floor]);
    const double overlap = std::pow(mass * g / (4.0 / 3.0 * e_star * std::sqrt(radius)), 2.0 / 3.0);
    const double v0 = 0.1;
    sim.add_particle({.position = Vec3(0, 0, radius - overlap), .radius = radius, .material = ball,
                      .velocity = Vec3(v0, 0, 0), .angular_velocity = Vec3(0, v0 / radius, 0)});
    sim.add_wall(PlaneWall::fixed(Vec3::Zero(), Vec3::UnitZ(), floor));
    sim.set_gravity(Vec3(0, 0, -g));
    sim.set_timestep(sim.timestep_limits().recommended());
    const double deceleration = 5.0 / 7.0 * mu_r * g;
    const double stop_time = v0 / deceleration;
    // Fit v(t) = v0 - a t by least squares over the middle of the roll.
    double st = 0, sv = 0, stt = 0, stv = 0, count = 0;
    double slowest = v0;
    double farthest = 0.0;
    double largest_slip = 0.0;
    while (sim.time() < 1.5 * stop_time) {
      sim.step();
      const double t = sim.time();
      const double v = sim.particles().velocity()[0].x();
      if (t > 0.1 * stop_time && t < 0.8 * stop_time) {
        st += t;
        sv += v;
        stt += t * t;
        stv += t * v;
        count += 1;
        largest_slip = std::max(largest_slip, std::abs(v - sim.particles().angular_velocity()[0].y() * radius));
      }
      slowest = std::min(slowest, v);
      farthest = std::max(farthest, sim.particles().position()[0].x());
    }
    const double slope = (count * stv - st * sv) / (count * stt - st * st);
    // When the spin stops, the tangential contact spring, stretched by the braking force
    // F = 2/7 m a ... m a, gives back its stretch s = F/S_t as a small elastic recoil: that is the only
    // backward motion allowed, and it must stay within 2 s.
    const double stopping_distance = v0 * v0 / (2 * deceleration);
    const double braking_force = mass * deceleration;
    const double s_t = 8.0 * effective_shear_modulus(table[ball], table[floor]) * std::sqrt(radius * overlap);
    const double rolled_back = farthest - sim.particles().position()[0].x();
    MESSAGE("mu_r = " << mu_r << ": deceleration " << -slope << " m/s^2, theory " << deceleration
                      << "; stopped after " << farthest << " m (theory " << stopping_distance << " m), rolled back "
                      << rolled_back << " m (elastic recoil bound " << 2 * braking_force / s_t
                      << " m); slowest velocity " << slowest << " m/s");
    CHECK(-slope == doctest::Approx(deceleration).epsilon(0.02));
    CHECK(farthest == doctest::Approx(stopping_distance).epsilon(0.02));
    CHECK(largest_slip < 1e-3 * v0);                                 // it rolls, it does not slide
    CHECK(rolled_back <= 2 * braking_force / s_t);                   // it does not roll back
    CHECK(std::abs(sim.particles().velocity()[0].x()) < 1e-3 * v0);  // and it has stopped
    CHECK(std::abs(sim.particles().angular_velocity()[0].y()) * radius < 1e-3 * v0);
  }
}

TEST_CASE("rolling resistance stops a spinning sphere on a plane but never reverses its spin") {
  // A sphere spinning about the vertical axis on a floor: the type-A torque mu_r N R brakes it at
  // domega/dt = -mu_r m g R / I until it stops.
  const double g = 9.81;
  const double radius = 4e-3;
  const double mu_r = 0.05;
  MaterialTable table;
  table.add({.name = "ball", .youngs_modulus = 1e8, .poisson_ratio = 0.3, .density = 2500, .restitution = 0.5,
             .sliding_friction = 0.5, .rolling_friction = mu_r});
  Simulation<> sim(table);
  const double mass = 2500 * 4.0 / 3.0 * pi * radius * radius * radius;
  const double e_star = effective_youngs_modulus(table[0], table[0]);
  const double overlap = std::pow(mass * g / (4.0 / 3.0 * e_star * std::sqrt(radius)), 2.0 / 3.0);
  const double w0 = 20.0;
  sim.add_particle({.position = Vec3(0, 0, radius - overlap), .radius = radius, .angular_velocity = Vec3(0, 0, w0)});
  sim.add_wall(PlaneWall::fixed(Vec3::Zero(), Vec3::UnitZ(), 0));
  sim.set_gravity(Vec3(0, 0, -g));
  sim.set_timestep(sim.timestep_limits().recommended());
  const double rate = mu_r * mass * g * (radius - overlap / 2) / (0.4 * mass * radius * radius);
  const double stop = w0 / rate;
  double at_half = 0.0;
  double lowest = w0;
  while (sim.time() < 2.0 * stop) {
    sim.step();
    if (at_half == 0.0 && sim.time() >= 0.5 * stop) {
      at_half = sim.particles().angular_velocity()[0].z();
    }
    lowest = std::min(lowest, sim.particles().angular_velocity()[0].z());
  }
  CHECK(at_half == doctest::Approx(0.5 * w0).epsilon(0.01));
  CHECK(lowest >= 0.0);
  CHECK(sim.particles().angular_velocity()[0].z() == 0.0);
}
