// Bond failure: each criterion breaks a bond at its strength; breaks are recorded; the damage ratio
// counts them; a broken pair is handed to the contact law; the options (contact on bonded pairs, damping).
#include "bonded.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <functional>
#include <vector>

using namespace breccia;
using namespace breccia::testing;
using Beam = bond::TimoshenkoBeam;

namespace {

constexpr double r = 1e-3;

struct Loading {
  Vec3 velocity = Vec3::Zero();  // of particle 1 (particle 0 is fixed)
  Vec3 spin_0 = Vec3::Zero();    // prescribed spins
  Vec3 spin_1 = Vec3::Zero();
};

// Particle 0 held, particle 1 prescribed; drives the pair until the bond breaks. Returns the stress
// the given criterion measured in the last intact state and in the breaking state (from the loads
// the bond stored), and the recorded break.
struct Outcome {
  double before;
  double at_break;
  BondBreak record;
};

Outcome drive(const bond::TimoshenkoBeamParameters& p, const Loading& load, std::function<double(const Beam::Stresses&)> measure) {
  BondedSim sim(rock_table(), {}, Beam(p));
  sim.add_particle({.position = Vec3(0, 0, 0), .radius = r, .motion = Motion::prescribed});
  sim.add_particle({.position = Vec3(2 * r, 0, 0), .radius = r, .motion = Motion::prescribed});
  REQUIRE(sim.create_bonds() == 1);
  sim.set_timestep(0.5 * sim.timestep_limits().critical());
  Outcome out{0.0, 0.0, {}};
  for (int s = 0; s < 100000; ++s) {
    sim.particles().velocity()[0].setZero();
    sim.particles().angular_velocity()[0] = load.spin_0;
    sim.particles().velocity()[1] = load.velocity;
    sim.particles().angular_velocity()[1] = load.spin_1;
    const Beam::state_type before = sim.bonds()[0].state;
    // The configuration the step evaluates (symplectic Euler: before its drift).
    const BondKinematics k{sim.particles().position()[0],
                           sim.particles().position()[1],
                           sim.particles().orientation()[0],
                           sim.particles().orientation()[1],
                           Vec3::Zero(),
                           load.velocity,
                           load.spin_0,
                           load.spin_1};
    sim.step();
    if (!sim.bonds()[0].intact) {
      out.before = measure(Beam::stresses(before));
      // The breaking state: the law evaluated on a copy in the configuration of that step.
      Beam::state_type copy = before;
      (void)sim.bond_law().evaluate(k, copy, sim.timestep());
      out.at_break = measure(Beam::stresses(copy));
      REQUIRE(sim.breaks().size() == 1);
      out.record = sim.breaks()[0];
      return out;
    }
  }
  FAIL("the bond did not break");
  return out;
}

bond::TimoshenkoBeamParameters strong_except(double tensile, double compressive, double shear) {
  auto p = rock_bond();
  p.tensile_strength = tensile;
  p.compressive_strength = compressive;
  p.shear_strength = shear;
  return p;
}

}  // namespace

TEST_CASE("a pair pulled apart breaks when F/A reaches S_t") {
  const double st = 10e6;
  const Outcome o = drive(strong_except(st, infinity, infinity), {.velocity = Vec3(1e-3, 0, 0)},
                          [](const Beam::Stresses& s) { return s.tensile; });
  MESSAGE("tension: F/A " << o.before / 1e6 << " MPa in the last intact step, " << o.at_break / 1e6
                          << " MPa in the breaking one; S_t " << st / 1e6 << " MPa");
  CHECK(o.before < st);
  CHECK(o.at_break >= st);
  CHECK(o.at_break == Relative(st).epsilon(0.005));
  CHECK(o.record.mode == static_cast<std::uint8_t>(bond::BeamFailure::tension));
  CHECK(o.record.id_i == 0);
  CHECK(o.record.id_j == 1);
  CHECK(o.record.midpoint.x() == Relative(r).epsilon(0.01));
  CHECK(o.record.time > 0.0);
}

TEST_CASE("pure compression breaks at S_c, pure torsion at tau = S_s, pure bending by its bending term") {
  {
    const double sc = 30e6;
    const Outcome o = drive(strong_except(infinity, sc, infinity), {.velocity = Vec3(-1e-3, 0, 0)},
                            [](const Beam::Stresses& s) { return s.compressive; });
    MESSAGE("compression: -F/A " << o.before / 1e6 << " -> " << o.at_break / 1e6 << " MPa; S_c " << sc / 1e6);
    CHECK(o.before < sc);
    CHECK(o.at_break == Relative(sc).epsilon(0.005));
    CHECK(o.record.mode == static_cast<std::uint8_t>(bond::BeamFailure::compression));
  }
  {
    const double ss = 10e6;
    const Outcome o = drive(strong_except(infinity, infinity, ss), {.spin_1 = Vec3(2.0, 0, 0)},
                            [](const Beam::Stresses& s) { return s.shear; });
    MESSAGE("torsion: |M_x| r_b / J " << o.before / 1e6 << " -> " << o.at_break / 1e6 << " MPa; S_s " << ss / 1e6);
    CHECK(o.before < ss);
    CHECK(o.at_break == Relative(ss).epsilon(0.005));
    CHECK(o.record.mode == static_cast<std::uint8_t>(bond::BeamFailure::shear));
  }
  {
    // Equal and opposite end rotations about y: a uniform moment, no shear force; sigma_t = r_b M / I.
    const double st = 10e6;
    const Outcome o = drive(strong_except(st, infinity, infinity), {.spin_0 = Vec3(0, -1.0, 0), .spin_1 = Vec3(0, 1.0, 0)},
                            [](const Beam::Stresses& s) { return s.tensile; });
    MESSAGE("bending: r_b M_b / I " << o.before / 1e6 << " -> " << o.at_break / 1e6 << " MPa; S_t " << st / 1e6);
    CHECK(o.before < st);
    CHECK(o.at_break == Relative(st).epsilon(0.005));
    CHECK(o.record.mode == static_cast<std::uint8_t>(bond::BeamFailure::tension));
  }
}

TEST_CASE("the pure-load stresses are the beam-theory ones: F/A, 4 F_s/(3A) + |M_x| r/J, r M_b / I") {
  const Beam law(rock_bond());
  Beam::state_type s;
  s.radius = r;
  const double area = pi * r * r;
  const double inertia = pi * r * r * r * r / 4;
  s.force = Vec3(100.0, 0, 0);
  CHECK(Beam::stresses(s).tensile == Relative(100.0 / area));
  CHECK(Beam::stresses(s).compressive == Relative(-100.0 / area));
  s.force = Vec3(0, 30.0, 40.0);
  CHECK(Beam::stresses(s).shear == Relative(4 * 50.0 / (3 * area)));
  s.force.setZero();
  s.moment_i = Vec3(0.01, 0, 0);
  s.moment_j = Vec3(-0.01, 0.03, -0.04);
  CHECK(Beam::stresses(s).shear == Relative(0.01 * r / (2 * inertia)));
  CHECK(Beam::stresses(s).tensile == Relative(0.05 * r / inertia));
  CHECK(Beam::stresses(s).compressive == Relative(0.05 * r / inertia));
  s.tensile_strength = 1e300;
  s.compressive_strength = 1e300;
  s.shear_strength = Beam::stresses(s).shear / 0.5;
  CHECK(Beam::utilisation(s) == Relative(0.5));
}

TEST_CASE("the damage ratio (B0 - B)/B0 counts broken bonds globally and inside a region") {
  // A chain of 11 spheres pulled at its end: the weakest bond (strengths drawn with cv 0.2) breaks.
  auto p = strong_except(10e6, infinity, infinity);
  p.tensile_cv = 0.2;
  p.seed = 99;
  BondedSim sim(rock_table(), {}, Beam(p));
  for (int k = 0; k < 11; ++k) {
    sim.add_particle({.position = Vec3(2 * r * k, 0, 0), .radius = r, .motion = k == 0 ? Motion::fixed : Motion::free});
  }
  REQUIRE(sim.create_bonds() == 10);
  CHECK(sim.damage_ratio() == 0.0);
  std::size_t weakest = 0;
  for (std::size_t b = 0; b < sim.bonds().size(); ++b) {
    if (sim.bonds()[b].state.tensile_strength < sim.bonds()[weakest].state.tensile_strength) {
      weakest = b;
    }
  }
  const double area = pi * r * r;
  // A load 2% above the weakest bond's strength, applied in steps of 1% up to it.
  const std::size_t load = sim.add_load({.id = 10});
  sim.set_timestep(0.5 * sim.timestep_limits().critical());
  sim.integrator().set_global_damping(0.7);
  for (int k = 1; k <= 102 && sim.intact_bond_count() == 10; ++k) {
    sim.set_load(load, Vec3(0.01 * k * sim.bonds()[weakest].state.tensile_strength * area, 0, 0));
    sim.run(3000);
  }
  REQUIRE(sim.breaks().size() >= 1);
  const BondBreak first = sim.breaks()[0];
  CHECK(first.id_i == sim.bonds()[weakest].id_i);
  CHECK(first.id_j == sim.bonds()[weakest].id_j);
  CHECK(sim.damage_ratio() == Relative(static_cast<double>(sim.breaks().size()) / 10.0));
  // A region around the first break's midpoint at its time: only that bond; a region far off: none broken.
  const double xb = 2 * r * (static_cast<double>(first.id_i) + 0.5);
  const auto near = [xb](const Vec3& m) { return std::abs(m.x() - xb) < 0.5 * r; };
  const auto before_it = [xb](const Vec3& m) { return m.x() < xb - r; };
  MESSAGE("weakest bond " << weakest << " broke first; D_r global " << sim.damage_ratio() << ", near it "
                          << sim.damage_ratio(near) << ", before it " << sim.damage_ratio(before_it));
  CHECK(sim.damage_ratio(near) == 1.0);
  CHECK(sim.damage_ratio(before_it) == 0.0);
  CHECK(sim.damage_ratio([](const Vec3&) { return false; }) == 0.0);
  // The same after the particles are stored in another order (before any step remaps the bonds).
  std::vector<std::size_t> reverse(sim.particles().size());
  for (std::size_t k = 0; k < reverse.size(); ++k) {
    reverse[k] = reverse.size() - 1 - k;
  }
  sim.particles().permute(reverse);
  CHECK(sim.damage_ratio(near) == 1.0);
  CHECK(sim.damage_ratio(before_it) == 0.0);
}

TEST_CASE("a broken bond hands its pair to Hertz-Mindlin with a fresh history, and the option lets it act on bonded pairs") {
  for (const bool parallel : {false, true}) {
    auto p = strong_except(1e6, infinity, infinity);
    p.contact_on_bonded_pairs = parallel;
    BondedSim sim(rock_table(), {}, Beam(p));
    // Overlapping by 1 um: bonded at that distance (stress-free).
    sim.add_particle({.position = Vec3(0, 0, 0), .radius = r});
    sim.add_particle({.position = Vec3(2 * r - 1e-6, 0, 0), .radius = r});
    REQUIRE(sim.create_bonds() == 1);
    sim.set_timestep(0.2 * sim.timestep_limits().critical());
    sim.evaluate_forces();
    const double hertz = sim.contact_law().parameters(0, 0).effective_youngs * 4.0 / 3.0 * std::sqrt(0.5 * r) *
                         std::pow(1e-6, 1.5);
    // Only the contact pushes at rest: the bond is stress-free.
    CHECK(sim.particles().force()[1].x() ==
          Relative(parallel ? hertz : 0.0).epsilon(1e-9).scale(parallel ? 0.0 : 1e-6));
    CHECK(sim.contact_count() == (parallel ? 1U : 0U));
    // Pull the pair apart until the bond breaks, then let them fly together again.
    sim.particles().velocity()[0] = Vec3(-0.5, 0, 0);
    sim.particles().velocity()[1] = Vec3(0.5, 0, 0);
    for (int s = 0; s < 100000 && sim.intact_bond_count() == 1; ++s) {
      sim.step();
    }
    REQUIRE(sim.intact_bond_count() == 0);
    CHECK(sim.damage_ratio() == 1.0);
    sim.particles().velocity()[0] = Vec3(0.05, 0, 0);
    sim.particles().velocity()[1] = Vec3(-0.05, 0, 0);
    std::size_t touched = 0;
    for (int s = 0; s < 200000 && touched == 0; ++s) {
      sim.step();
      touched = std::max(touched, sim.contact_count());
    }
    CHECK(touched == 1);
  }
}

TEST_CASE("bond damping: an axially vibrating pair decays with the damping ratio asked for") {
  for (const double zeta : {0.02, 0.1}) {
    auto p = rock_bond();
    p.damping_ratio = zeta;
    BondedSim sim(rock_table(), {}, Beam(p));
    sim.add_particle({.position = Vec3(0, 0, 0), .radius = r, .velocity = Vec3(-1e-3, 0, 0)});
    sim.add_particle({.position = Vec3(2 * r, 0, 0), .radius = r, .velocity = Vec3(1e-3, 0, 0)});
    REQUIRE(sim.create_bonds() == 1);
    sim.set_timestep(0.02 * sim.timestep_limits().critical());
    std::vector<double> peaks;
    double previous = 0.0;
    double before = 0.0;
    while (peaks.size() < 6 && sim.step_count() < 2000000) {
      sim.step();
      const double stretch = sim.particles().position()[1].x() - sim.particles().position()[0].x() - 2 * r;
      if (sim.step_count() > 2 && previous > before && previous > stretch && previous > 0) {
        peaks.push_back(previous);
      }
      before = previous;
      previous = stretch;
    }
    REQUIRE(peaks.size() == 6);
    const double decrement = std::log(peaks.front() / peaks.back()) / 5.0;
    const double measured = decrement / std::sqrt(4 * pi * pi + decrement * decrement);
    MESSAGE("damping ratio asked " << zeta << ", measured from the logarithmic decrement " << measured);
    CHECK(measured == Relative(zeta).epsilon(0.02));
  }
}
