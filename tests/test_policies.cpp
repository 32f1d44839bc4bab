// The policy contracts: concepts reject what does not fit, the "off" policies cost nothing, and a user's
// own bond, drag and fluid policies plug into the simulation's loops.
#include "breccia/breccia.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <type_traits>

using namespace breccia;

namespace {

// A central linear spring between bonded centres, F = -k (L - L0) n: the smallest honest bond law.
struct LinearSpringBond {
  static constexpr bool enabled = true;
  struct state_type {
    double rest_length = 0.0;
  };
  double spring = 0.0;      // N/m
  double reach = 1.05;      // bond pairs closer than reach (R_i + R_j)
  double break_strain = 1;  // breaks beyond this strain

  [[nodiscard]] bool creates(const BondCandidate& c) const {
    return (c.position_j - c.position_i).norm() < reach * (c.radius_i + c.radius_j);
  }
  [[nodiscard]] state_type create(const BondCandidate& c) const { return {(c.position_j - c.position_i).norm()}; }
  [[nodiscard]] BondForces evaluate(const BondKinematics& k, state_type& s, double /*dt*/) const {
    const Vec3 d = k.position_j - k.position_i;
    const double length = d.norm();
    BondForces f;
    if (length > (1 + break_strain) * s.rest_length) {
      f.broken = true;
      return f;
    }
    f.force = -spring * (length - s.rest_length) * d / length;
    return f;
  }
  [[nodiscard]] double strain_energy(const state_type& /*s*/) const { return 0.0; }
  [[nodiscard]] BondStiffness stiffness(const state_type& /*s*/) const { return {.translational = spring}; }
};

// Stokes drag: F = 3 pi mu d (u - v) = V beta (u - v) with beta = 18 mu / d^2.
struct StokesDrag {
  static constexpr bool enabled = true;
  [[nodiscard]] double coefficient(const DragInput& in) const { return 18.0 * in.fluid_viscosity / (in.diameter * in.diameter); }
};

// A still, unbounded fluid: applies the drag law to every particle.
struct StillFluid {
  static constexpr bool enabled = true;
  double density = 1000.0;
  double viscosity = 1.0;
  template <class Drag>
  void couple(ParticleStore& particles, const Drag& drag, double /*time*/, double /*dt*/, bool /*advance*/) const {
    for (std::size_t a = 0; a < particles.size(); ++a) {
      const double d = 2 * particles.radius()[a];
      const Vec3 slip = particles.velocity()[a];
      const double beta = drag.coefficient({1.0, d, slip.norm(), density, viscosity});
      particles.force()[a] -= pi * d * d * d / 6.0 * beta * slip;
    }
  }
};

struct NotALaw {};

}  // namespace

static_assert(ContactLaw<contact::HertzMindlin> && ContactLaw<contact::None>);
static_assert(BondLaw<bond::None> && BondLaw<LinearSpringBond>);
static_assert(DragLaw<drag::None> && DragLaw<StokesDrag>);
static_assert(Integrator<integrate::SymplecticEuler> && Integrator<integrate::VelocityVerlet>);
static_assert(FluidModel<fluid::None> && FluidModel<StillFluid> && FluidModel<fluid::Grid>);
static_assert(DragLaw<drag::Gidaspow> && DragLaw<drag::Ergun> && DragLaw<drag::WenYu>);
static_assert(!ContactLaw<NotALaw> && !BondLaw<NotALaw> && !DragLaw<NotALaw> && !Integrator<NotALaw> &&
              !FluidModel<NotALaw>);
static_assert(!ContactLaw<StokesDrag> && !BondLaw<contact::HertzMindlin> && !Integrator<fluid::None>);
// The "off" policies are empty, and [[no_unique_address]] keeps them out of the simulation's layout.
static_assert(std::is_empty_v<bond::None> && std::is_empty_v<drag::None> && std::is_empty_v<fluid::None> &&
              std::is_empty_v<contact::None>);

TEST_CASE("a user's bond law plugs into the simulation's bond loop: a bonded dimer oscillates at sqrt(k/mu)") {
  MaterialTable table;
  table.add({.name = "rock", .youngs_modulus = 1e9, .poisson_ratio = 0.25, .density = 2500});
  const double k = 50.0;
  Simulation<contact::HertzMindlin, LinearSpringBond> sim(table, {}, LinearSpringBond{.spring = k});
  const double r = 1e-3;
  // Touching spheres: the bond must keep the contact law away from the pair.
  sim.add_particle({.position = Vec3(0, 0, 0), .radius = r, .velocity = Vec3(-0.01, 0, 0)});
  sim.add_particle({.position = Vec3(2 * r - 1e-6, 0, 0), .radius = r, .velocity = Vec3(0.01, 0, 0)});
  sim.add_particle({.position = Vec3(0, 5 * r, 0), .radius = r});  // too far: not bonded
  CHECK(sim.create_bonds(0.5 * r) == 1);
  CHECK(sim.create_bonds(0.5 * r) == 0);  // already bonded
  const double m = sim.particles().mass()[0];
  const double period = 2 * pi / std::sqrt(k / (0.5 * m));
  sim.set_timestep(std::min(period / 2000, sim.timestep_limits().recommended()));
  // Time the zero crossings of the stretch.
  double previous = 0.0;
  double first = -1.0;
  double last = -1.0;
  int crossings = 0;
  while (sim.time() < 5.2 * period) {
    sim.step();
    const double stretch = sim.particles().position()[1].x() - sim.particles().position()[0].x() - (2 * r - 1e-6);
    if (sim.step_count() > 1 && previous > 0.0 && stretch <= 0.0) {
      (first < 0 ? first : last) = sim.time();
      ++crossings;
    }
    previous = stretch;
  }
  const double measured = (last - first) / (crossings - 1);
  MESSAGE("dimer period " << measured << " s, theory 2 pi sqrt(mu/k) = " << period << " s");
  CHECK(measured == doctest::Approx(period).epsilon(1e-3));
  CHECK(sim.intact_bond_count() == 1);
  CHECK(sim.contact_count() == 0);  // the overlapping bonded pair is not a contact
}

TEST_CASE("a broken bond hands its pair to the contact law") {
  MaterialTable table;
  table.add({.name = "rock", .youngs_modulus = 1e8, .poisson_ratio = 0.25, .density = 2500, .restitution = 0.5});
  Simulation<contact::HertzMindlin, LinearSpringBond> sim(table, {},
                                                           LinearSpringBond{.spring = 1.0, .break_strain = 0.01});
  const double r = 1e-3;
  sim.add_particle({.position = Vec3(0, 0, 0), .radius = r, .velocity = Vec3(-0.05, 0, 0)});
  sim.add_particle({.position = Vec3(2 * r, 0, 0), .radius = r, .velocity = Vec3(0.05, 0, 0)});
  sim.add_wall(PlaneWall::fixed(Vec3(-1.5 * r, 0, 0), Vec3::UnitX(), 0));  // bounce them back together
  sim.add_wall(PlaneWall::fixed(Vec3(3.5 * r, 0, 0), -Vec3::UnitX(), 0));
  CHECK(sim.create_bonds(0.2 * r) == 1);
  sim.set_expected_impact_speed(0.2);
  sim.set_timestep(sim.timestep_limits().recommended());
  std::size_t most_contacts = 0;
  for (int s = 0; s < 200000 && sim.time() < 0.05; ++s) {
    sim.step();
    most_contacts = std::max(most_contacts, sim.contact_count());
  }
  CHECK(sim.intact_bond_count() == 0);
  CHECK(most_contacts == 1);  // after the break the two collide as ordinary particles
}

TEST_CASE("a user's drag law and fluid model plug in: terminal settling velocity of a Stokes sphere") {
  // m dv/dt = m g - 3 pi mu d v  =>  v_t = m g / (3 pi mu d) = rho_p g d^2 / (18 mu) (no buoyancy in this fluid).
  MaterialTable table;
  table.add({.name = "bead", .youngs_modulus = 1e9, .poisson_ratio = 0.25, .density = 2500});
  Simulation<contact::HertzMindlin, bond::None, StokesDrag, integrate::SymplecticEuler, StillFluid> sim(table);
  const double r = 0.5e-3;
  sim.add_particle({.position = Vec3::Zero(), .radius = r});
  sim.set_gravity(Vec3(0, 0, -9.81));
  const double tau = 2500 * 4 * r * r / (18 * 1.0);  // relaxation time m / (3 pi mu d)
  sim.set_timestep(tau / 200);
  sim.run(4000);  // 20 relaxation times
  const double terminal = 2500 * 9.81 * 4 * r * r / 18.0;
  CHECK(-sim.particles().velocity()[0].z() == doctest::Approx(terminal).epsilon(1e-3));
}

TEST_CASE("with contact::None particles pass through each other and through walls") {
  MaterialTable table;
  table.add({.name = "ghost", .youngs_modulus = 1e9, .poisson_ratio = 0.25, .density = 2500});
  Simulation<contact::None> sim(table);
  sim.add_particle({.position = Vec3(0, 0, 0), .radius = 1e-3, .velocity = Vec3(1, 0, 0)});
  sim.add_particle({.position = Vec3(3e-3, 0, 0), .radius = 1e-3, .velocity = Vec3(-1, 0, 0)});
  sim.add_wall(PlaneWall::fixed(Vec3(4e-3, 0, 0), -Vec3::UnitX(), 0));
  sim.set_timestep(1e-6);
  sim.run(3000);
  CHECK(sim.particles().velocity()[0].x() == 1.0);
  CHECK(sim.particles().position()[0].x() == doctest::Approx(3e-3).epsilon(1e-9));
  CHECK(sim.neighbor_list().build_count() == 0);  // no neighbour list is ever built
}
