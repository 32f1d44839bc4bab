// Whole collisions integrated in time, against impact theory.
#include "breccia/breccia.hpp"

#include <doctest/doctest.h>

#include <cmath>

using namespace breccia;

namespace {

Material glass(double restitution, double friction) {
  return {.name = "glass", .youngs_modulus = 7e10, .poisson_ratio = 0.25, .density = 2500, .restitution = restitution,
          .sliding_friction = friction, .rolling_friction = 0.0};
}

struct Collision {
  double restitution;  // separation speed / approach speed
  double duration;     // time in contact (s)
  double hertz_time;   // 2.87 (m*^2 / (R* E*^2 v))^{1/5}
};

// Two spheres of radii r1, r2 meet head-on at relative speed v; dt = T_H / steps_per_contact.
Collision head_on(double e, double v, double r1, double r2, double steps_per_contact = 1000) {
  MaterialTable table;
  table.add(glass(e, 0.3));
  Simulation<> sim(table);
  sim.add_particle({.position = Vec3(0, 0, 0), .radius = r1, .velocity = Vec3(0.5 * v, 0, 0)});
  sim.add_particle({.position = Vec3(r1 + r2 + 1e-6, 0, 0), .radius = r2, .velocity = Vec3(-0.5 * v, 0, 0)});
  const auto& p = sim.particles();
  const double m1 = p.mass()[0];
  const double m2 = p.mass()[1];
  const double m_star = m1 * m2 / (m1 + m2);
  const double r_star = r1 * r2 / (r1 + r2);
  const double e_star = effective_youngs_modulus(table[0], table[0]);
  const double t_h = 2.87 * std::pow(m_star * m_star / (r_star * e_star * e_star * v), 0.2);
  sim.set_expected_impact_speed(v);
  sim.set_timestep(t_h / steps_per_contact);
  std::uint64_t in_contact = 0;
  bool started = false;
  while (!started || sim.contact_count() > 0) {
    sim.step();
    if (sim.contact_count() > 0) {
      started = true;
      ++in_contact;
    }
    REQUIRE(sim.step_count() < 100 * static_cast<std::uint64_t>(steps_per_contact) + 10000);
  }
  const double separation = p.velocity()[1].x() - p.velocity()[0].x();
  return {separation / v, static_cast<double>(in_contact) * sim.timestep(), t_h};
}

}  // namespace

TEST_CASE("head-on Hertz collision restitutes e (F_n >= 0 clamp on)") {
  for (const double e : {0.1, 0.5, 0.9}) {
    for (const double v : {0.05, 1.0}) {
      const Collision c = head_on(e, v, 1e-3, 1.6e-3);
      MESSAGE("e = " << e << ", v = " << v << " m/s: measured restitution " << c.restitution);
      CHECK(c.restitution == doctest::Approx(e).epsilon(0.01));
    }
  }
}

TEST_CASE("contact duration of an elastic collision equals Hertz's T_H") {
  for (const double v : {0.1, 2.0}) {
    const Collision c = head_on(1.0, v, 1.3e-3, 1.3e-3);
    MESSAGE("v = " << v << " m/s: duration " << c.duration << " s, T_H " << c.hertz_time << " s, ratio "
                   << c.duration / c.hertz_time);
    CHECK(c.duration == doctest::Approx(c.hertz_time).epsilon(0.02));
    CHECK(c.restitution == doctest::Approx(1.0).epsilon(1e-4));
  }
}

TEST_CASE("oblique impact on a wall in the sliding regime follows Coulomb impact theory") {
  // Sphere without spin hits a fixed plane with normal speed vn and tangential speed vt, with
  // vt/vn > 7/2 mu (1 + e): it slides throughout, so the tangential impulse is mu (1 + e) m vn:
  //   vt' = vt - mu (1 + e) vn,  omega' = 5/2 mu (1 + e) vn / R,
  //   contact-point tangential restitution beta_t = (vt' - omega' R)/vt = 1 - 7/2 mu (1 + e) vn/vt.
  const double e = 0.5;
  const double mu = 0.3;
  const double radius = 2e-3;
  for (const double ratio : {3.0, 6.0}) {
    MaterialTable table;
    const MaterialIndex ball = table.add(glass(e, mu));
    const MaterialIndex plate = table.add({.name = "plate", .youngs_modulus = 2e11, .poisson_ratio = 0.3, .density = 7850});
    table.set_interaction(ball, plate, {.restitution = e, .sliding_friction = mu, .rolling_friction = 0.0});
    Simulation<> sim(table);
    const double vn = 0.5;
    const double vt = ratio * vn;
    sim.add_particle({.position = Vec3(0, 0, radius + 1e-6), .radius = radius, .material = ball,
                      .velocity = Vec3(vt, 0, -vn)});
    sim.add_wall(PlaneWall::fixed(Vec3::Zero(), Vec3::UnitZ(), plate));
    sim.set_expected_impact_speed(std::hypot(vn, vt));
    sim.set_timestep(sim.timestep_limits().recommended() / 20);
    bool started = false;
    while (!started || sim.walls()[0].contact_count() > 0) {
      sim.step();
      started = started || sim.walls()[0].contact_count() > 0;
      REQUIRE(sim.step_count() < 1000000);
    }
    const Vec3 v = sim.particles().velocity()[0];
    const Vec3 w = sim.particles().angular_velocity()[0];
    const double impulse = mu * (1 + e) * vn;
    const double beta_t = (v.x() - w.y() * radius) / vt;
    MESSAGE("vt/vn = " << ratio << ": vt' " << v.x() << " (theory " << vt - impulse << "), omega' " << w.y()
                       << " (theory " << 2.5 * impulse / radius << "), beta_t " << beta_t << " (theory "
                       << 1 - 3.5 * impulse / vt << "), vn' " << v.z() << " (theory " << e * vn << ")");
    CHECK(v.x() == doctest::Approx(vt - impulse).epsilon(0.02));
    CHECK(w.y() == doctest::Approx(2.5 * impulse / radius).epsilon(0.02));
    CHECK(beta_t == doctest::Approx(1 - 3.5 * impulse / vt).epsilon(0.02));
    CHECK(v.z() == doctest::Approx(e * vn).epsilon(0.01));
  }
}

TEST_CASE("oblique sphere-sphere impact in the sliding regime conserves momentum and follows Coulomb theory") {
  // Equal spheres, one at rest; relative normal speed vn, tangential vt, no spin. Sliding throughout
  // (vt/vn > 7/2 mu (1 + e), here 2.9 times that): normal impulse J = m* (1 + e) vn, tangential
  // impulse mu J (m* = m/2). Impact theory takes the normal as fixed during the impact; in the
  // simulation the line of centres turns by vt T_H / (2R), which is kept below 2e-4 rad here by a slow
  // impact (at vn = 0.4 m/s and vt = 2 m/s it turns by 0.008 rad and shifts the x-velocities by 8 %).
  const double e = 0.5;
  const double mu = 0.2;
  const double radius = 1.5e-3;
  MaterialTable table;
  table.add(glass(e, mu));
  Simulation<> sim(table);
  const double vn = 0.01;
  const double vt = 0.03;
  sim.add_particle({.position = Vec3(0, 0, 0), .radius = radius, .velocity = Vec3(vn, vt, 0)});
  sim.add_particle({.position = Vec3(2 * radius + 1e-7, 0, 0), .radius = radius});
  sim.set_expected_impact_speed(std::hypot(vn, vt));
  sim.set_timestep(sim.timestep_limits().recommended() / 20);
  bool started = false;
  while (!started || sim.contact_count() > 0) {
    sim.step();
    started = started || sim.contact_count() > 0;
    REQUIRE(sim.step_count() < 1000000);
  }
  const auto v = sim.particles().velocity();
  const auto w = sim.particles().angular_velocity();
  const double m = sim.particles().mass()[0];
  const double normal_impulse = 0.5 * m * (1 + e) * vn;
  MESSAGE("sphere-sphere: normal separation " << v[1].x() - v[0].x() << " (theory " << e * vn << "), struck sphere vt' "
                                              << v[1].y() << " (theory " << mu * normal_impulse / m << "), spin "
                                              << w[0].z() << " (theory "
                                              << -radius * mu * normal_impulse / (0.4 * m * radius * radius) << ")");
  CHECK(v[1].x() - v[0].x() == doctest::Approx(e * vn).epsilon(0.01));
  CHECK(v[1].y() == doctest::Approx(mu * normal_impulse / m).epsilon(0.02));
  CHECK(v[0].y() == doctest::Approx(vt - mu * normal_impulse / m).epsilon(0.02));
  CHECK((m * (v[0] + v[1]) - m * Vec3(vn, vt, 0)).norm() < 1e-12 * m * vt);
  // Each sphere spins up by (R mu J)/I about z, in the same sense.
  CHECK(w[0].z() == doctest::Approx(-radius * mu * normal_impulse / (0.4 * m * radius * radius)).epsilon(0.02));
  CHECK(w[1].z() == doctest::Approx(w[0].z()).epsilon(1e-9));
}
