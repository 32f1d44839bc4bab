// The time-step limits that come from stability: damped contacts (the damped oscillator's bound), damped
// bonds, the explicit drag update; a contact law that is off sets no limit.
#include "approx.hpp"
#include "breccia/breccia.hpp"

#include <doctest/doctest.h>

#include <Eigen/Eigenvalues>

#include <cmath>
#include <functional>
#include <string>

using namespace breccia;
using breccia::testing::Relative;

namespace {

// The spectral radius of symplectic Euler's amplification matrix for x'' + 2 zeta omega x' + omega^2 x = 0
// at h = omega dt (v scaled by omega): v' = v - h x - 2 zeta h v, x' = x + h v'.
double amplification(double h, double zeta) {
  Eigen::Matrix2d a;
  a << 1 - h * h, h * (1 - 2 * zeta * h), -h, 1 - 2 * zeta * h;
  return a.eigenvalues().cwiseAbs().maxCoeff();
}

}  // namespace

TEST_CASE("an explicit damped oscillator is stable exactly up to omega dt = 2 (sqrt(1 + zeta^2) - zeta)") {
  for (const double zeta : {0.0, 0.1, 0.5, 1.0, 4.95, 16.0, 45.6}) {
    const double bound = 2.0 * damped_step_factor(zeta);
    const double inside = amplification(0.999 * bound, zeta);
    const double outside = amplification(1.001 * bound, zeta);
    MESSAGE("zeta " << zeta << ": bound omega dt = " << bound << "; spectral radius " << inside << " at 0.999 of it, "
                    << outside << " at 1.001");
    CHECK(inside <= 1.0 + 1e-12);
    CHECK(outside > 1.0);
  }
}

namespace {

Material glass(double restitution) {
  return {.name = "glass",
          .youngs_modulus = 7e10,
          .poisson_ratio = 0.25,
          .density = 2500,
          .restitution = restitution,
          .sliding_friction = 0.3,
          .rolling_friction = 0.0};
}

// A 1 mm sphere dropped on a fixed wall of its own material at 0.5 m/s, at the recommended step (the
// expected impact speed set): rebound speed over impact speed, and the energy out over the energy in.
struct Bounce {
  double restitution;
  double energy_ratio;
  double dt;
  std::string governing;
};
Bounce bounce(double e, const contact::HertzMindlinOptions& options = {}) {
  MaterialTable table;
  table.add(glass(e));
  Simulation<> sim(table, contact::HertzMindlin(options));
  const double v = 0.5;
  sim.add_particle({.position = Vec3(0, 0, 1e-3 + 1e-7), .radius = 1e-3, .velocity = Vec3(0, 0, -v)});
  sim.add_wall(PlaneWall::fixed(Vec3::Zero(), Vec3::UnitZ(), 0));
  sim.set_expected_impact_speed(v);
  sim.set_timestep(sim.timestep_limits().recommended());
  bool started = false;
  while (!started || sim.walls()[0].contact_count() > 0) {
    sim.step();
    started = started || sim.walls()[0].contact_count() > 0;
    REQUIRE(sim.step_count() < 10000000);
  }
  const double out = sim.particles().velocity()[0].z();
  const double energy_out =
      sim.particles().velocity()[0].squaredNorm() + 0.4 * 1e-6 * sim.particles().angular_velocity()[0].squaredNorm();
  return {out / v, energy_out / (v * v), sim.timestep(), sim.timestep_limits().governing()};
}

}  // namespace

TEST_CASE("restitution on a wall at the recommended step: within 2 % of e, or a refusal that names the limit") {
  // e = 0.5, 0.1 and 1e-2 are matched with the F_n >= 0 clamp by zeta = 0.255, 1.24 and 4.81 (damping
  // ratios 0.23, 1.13 and 4.39: the stable step shrinks to 0.79, 0.38 and 0.11 of the undamped one).
  for (const double e : {0.5, 0.1, 1e-2}) {
    const Bounce b = bounce(e);
    MESSAGE("e = " << e << ": rebound " << b.restitution << " (" << 100 * (b.restitution / e - 1)
                   << " %), energy out/in " << b.energy_ratio << ", dt " << b.dt << " s (the critical step set by "
                   << b.governing << ")");
    CHECK(b.restitution == Relative(e).epsilon(0.02));
    CHECK(b.energy_ratio <= 1.0);
  }
  // e = 1e-3 and 1e-4 need zeta = 15.7 and 50 (damping ratios 14.4 and 45.6): a step below 3.5 % and 1.1 %
  // of the undamped one. Refused when the materials are bound, with the alternatives named ...
  for (const double e : {1e-3, 1e-4}) {
    MaterialTable table;
    table.add(glass(e));
    try {
      const Simulation<> refused(table);
      FAIL("accepted");
    } catch (const InputError& error) {
      const std::string message = error.what();
      MESSAGE(message);
      CHECK(message.find("restitution = " + detail::format_number(e) + " of materials 'glass' and 'glass'") !=
            std::string::npos);
      CHECK(message.find("damping ratio") != std::string::npos);
      CHECK(message.find("DampingCalibration::closed_form") != std::string::npos);
      CHECK(message.find("allow_small_step") != std::string::npos);
    }
    // ... and, when accepted, resolved: the limits then follow the damping.
    const Bounce b = bounce(e, {.allow_small_step = true});
    MESSAGE("e = " << e << " accepted: rebound " << b.restitution << " (" << 100 * (b.restitution / e - 1)
                   << " %), energy out/in " << b.energy_ratio << ", dt " << b.dt << " s (the critical step set by "
                   << b.governing << ")");
    CHECK(b.restitution == Relative(e).epsilon(0.02));
    CHECK(b.energy_ratio <= 1.0);
    CHECK(b.governing.find("contact damping") != std::string::npos);
  }
  // The closed form (EDEM's zeta = 0.946 at e = 1e-4) keeps the step; with the clamp it restitutes 0.146.
  const double closed = contact::closed_form_damping(1e-4);
  const double expected = contact::restitution_for_damping(closed, true);
  const Bounce b = bounce(1e-4, {.damping = contact::DampingCalibration::closed_form});
  MESSAGE("e = 1e-4, closed form: rebound " << b.restitution << " against " << expected << " for zeta " << closed);
  CHECK(b.restitution == Relative(expected).epsilon(0.02));
}

TEST_CASE("a step above the contact damping's bound is refused, naming the materials, restitution and damping ratio") {
  MaterialTable table;
  const MaterialIndex ball = table.add(glass(0.5));
  const MaterialIndex plate =
      table.add({.name = "plate", .youngs_modulus = 2e11, .poisson_ratio = 0.3, .density = 7850});
  table.set_interaction(ball, plate, {.restitution = 0.01, .sliding_friction = 0.3, .rolling_friction = 0.0});
  Simulation<> sim(table);
  sim.add_particle({.position = Vec3(0, 0, 2e-3), .radius = 1e-3, .material = ball});
  sim.add_wall(PlaneWall::fixed(Vec3::Zero(), Vec3::UnitZ(), plate));
  sim.set_expected_impact_speed(1.0);
  const TimestepLimits limits = sim.timestep_limits();
  // The bound by hand: the impact's largest overlap, S_n there, omega = sqrt(S_n / m), factor of zeta.
  const double m = sim.particles().mass()[0];
  const double e_star = effective_youngs_modulus(table[ball], table[plate]);
  const double overlap = std::pow(15.0 * m * 1.0 / (16.0 * e_star * std::sqrt(1e-3)), 0.4);
  const double omega = std::sqrt(2.0 * e_star * std::sqrt(1e-3 * overlap) / m);
  const double ratio = std::sqrt(5.0 / 6.0) * contact::damping_for_restitution(0.01, true);
  const double bound = 2.0 * (std::sqrt(1.0 + ratio * ratio) - ratio) / omega;
  MESSAGE("contact damping bound " << limits.damping << " s (by hand " << bound << " s); Hertz " << limits.contact / 6
                                   << " s; critical " << limits.critical() << " s: " << limits.governing());
  CHECK(limits.damping == Relative(bound).epsilon(1e-12));
  CHECK(limits.critical() == limits.damping);
  try {
    sim.set_timestep(1.01 * limits.damping);
    FAIL("accepted");
  } catch (const InputError& error) {
    const std::string message = error.what();
    MESSAGE(message);
    CHECK(message.find("contact damping") != std::string::npos);
    CHECK(message.find("'glass' on a wall of 'plate'") != std::string::npos);
    CHECK(message.find("restitution 0.01") != std::string::npos);
    CHECK(message.find("damping ratio 4.38") != std::string::npos);
  }
  sim.set_timestep(limits.damping);
}

TEST_CASE("bond damping shortens the bond's step by the same factor") {
  MaterialTable table;
  table.add(glass(0.5));
  for (const double zeta : {0.0, 0.5, 2.0}) {
    Simulation<contact::HertzMindlin, bond::TimoshenkoBeam> sim(
        table, {}, bond::TimoshenkoBeam({.youngs_modulus = 2e10, .poisson_ratio = 0.2, .damping_ratio = zeta}));
    sim.add_particle({.position = Vec3(0, 0, 0), .radius = 1e-3, .motion = Motion::fixed});
    sim.add_particle({.position = Vec3(2e-3, 0, 0), .radius = 1e-3});
    REQUIRE(sim.create_bonds() == 1);
    const auto& k = sim.bonds()[0].state.k;
    const double m = sim.particles().mass()[1];
    const double inertia = sim.particles().inertia()[1];
    const double expected =
        0.8 * damped_step_factor(zeta) * std::min(std::sqrt(m / k.a), std::sqrt(inertia / std::max(k.d, k.t)));
    CHECK(sim.timestep_limits().bond == Relative(expected).epsilon(1e-12));
  }
}

TEST_CASE("a contact law that is off sets no limit: no Rayleigh or Hertz step without contacts") {
  MaterialTable table;
  table.add(glass(0.5));
  Simulation<contact::None> sim(table);
  sim.add_particle({.position = Vec3(0, 0, 0), .radius = 1e-6, .velocity = Vec3(1, 0, 0)});
  const TimestepLimits limits = sim.timestep_limits();
  CHECK(std::isinf(limits.critical()));
  CHECK(limits.governing().find("no limit") != std::string::npos);
  sim.set_timestep(1e-3);  // a micron sphere's Rayleigh time is 1e-9 s: not a limit here
  sim.run(10);
  CHECK(sim.particles().position()[0].x() == Relative(1e-2).epsilon(1e-12));
}

namespace {

using SettlingSim = Simulation<contact::None, bond::None, drag::Gidaspow, integrate::SymplecticEuler, fluid::Grid>;

// One 1 mm sphere (2500 kg/m^3) settling in a closed box of liquid of viscosity mu (1000 kg/m^3).
SettlingSim settling(double mu) {
  fluid::GridParameters g;
  g.lower = Vec3(0, 0, 0);
  g.upper = Vec3(0.12, 0.12, 0.4);
  g.cells = {3, 3, 10};
  g.fluid = {.density = 1000.0, .viscosity = mu, .bulk_modulus = 2.2e9};
  g.gravity = Vec3(0, 0, -9.81);
  g.coupling_interval = 10;
  MaterialTable table;
  table.add({.name = "grain", .youngs_modulus = 1e9, .poisson_ratio = 0.25, .density = 2500});
  SettlingSim sim(table, {}, {}, drag::Gidaspow{}, integrate::SymplecticEuler{}, fluid::Grid(g));
  sim.set_gravity(Vec3(0, 0, -9.81));
  sim.add_particle({.position = Vec3(0.06, 0.06, 0.35), .radius = 0.5e-3});
  return sim;
}

}  // namespace

TEST_CASE(
    "a sphere settling in a viscous liquid: the drag limit is known after the first coupling, and the recommended step "
    "reaches terminal velocity") {
  const double mu = 1.0;
  const double tau_stokes = 2500.0 * 1e-6 / (18.0 * mu);  // m / (3 pi mu d): 1.39e-4 s
  SettlingSim sim = settling(mu);
  CHECK(std::isinf(sim.timestep_limits().drag));  // not known before the fluid has coupled
  sim.set_timestep(1e-3 * tau_stokes);
  sim.evaluate_forces();  // the grid deposits the particle and evaluates its drag
  const TimestepLimits limits = sim.timestep_limits();
  MESSAGE("drag limit " << limits.drag << " s (2 tau_p; Stokes' tau " << tau_stokes << " s); recommended "
                        << limits.recommended() << " s: " << limits.governing());
  CHECK(limits.drag == Relative(2.0 * tau_stokes).epsilon(0.05));  // tau_p within the drag law's corrections
  CHECK(limits.governing().find("explicit drag") != std::string::npos);
  sim.set_timestep(limits.recommended());
  sim.run(static_cast<std::uint64_t>(40 * tau_stokes / sim.timestep()));
  const double at_recommended = -sim.particles().velocity()[0].z();
  // The reference: the same fall at a step a hundred times smaller.
  SettlingSim fine = settling(mu);
  fine.set_timestep(limits.recommended() / 100);
  fine.run(static_cast<std::uint64_t>(40 * tau_stokes / fine.timestep()));
  const double reference = -fine.particles().velocity()[0].z();
  const double stokes = 1500.0 * 9.81 * 1e-6 / (18.0 * mu);
  MESSAGE("terminal velocity at the recommended step " << at_recommended << " m/s; at 1/100 of it " << reference
                                                       << " m/s; Stokes " << stokes << " m/s");
  CHECK(at_recommended == Relative(reference).epsilon(0.01));
  CHECK(at_recommended == Relative(stokes).epsilon(0.03));
}

TEST_CASE("a step above twice the drag relaxation time stops the run at the first coupling, naming the particle") {
  const double mu = 1.0;
  const double tau_stokes = 2500.0 * 1e-6 / (18.0 * mu);
  SettlingSim sim = settling(mu);
  sim.set_timestep(2.3 * tau_stokes);  // accepted: the drag is not known yet
  try {
    sim.run(200);
    FAIL("ran on; the sphere's speed " << sim.particles().velocity()[0].norm() << " m/s");
  } catch (const InstabilityError& error) {
    const std::string message = error.what();
    MESSAGE(message);
    CHECK(error.particle_id() == 0);
    CHECK(error.step() <= 1);
    CHECK(message.find("stability bound of the explicit drag") != std::string::npos);
    CHECK(message.find("particle 0") != std::string::npos);
    CHECK(std::abs(sim.particles().velocity()[0].z()) < 1.0);  // stopped before it diverged
  }
}
