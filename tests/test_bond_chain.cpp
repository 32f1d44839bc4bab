// A chain of bonded spheres is a Timoshenko beam: statics against beam theory, and the first bending
// frequency against an eigen-analysis of the assembled stiffness and lumped mass and against continuum theory.
#include "bonded.hpp"

#include <doctest/doctest.h>

#include <Eigen/Dense>

#include <cmath>
#include <vector>

using namespace breccia;
using namespace breccia::testing;
using Beam = bond::TimoshenkoBeam;

namespace {

constexpr double r = 1e-3;

struct Chain {
  BondedSim sim;
  int count;
  double length;   // centre of the first to centre of the last sphere
  double ei, ea, gj, shear_area_g;  // E I, E A, G J, G A / f_s of the bond section
};

// `count` touching spheres along x, sphere 0 with the given motion, the rest free.
Chain make_chain(int count, double damping, Motion first = Motion::fixed, Motion last = Motion::free) {
  const Beam law(rock_bond());
  BondedSim sim(rock_table(), {}, law, {}, integrate::SymplecticEuler(damping));
  for (int k = 0; k < count; ++k) {
    sim.add_particle({.position = Vec3(2 * r * k, 0, 0), .radius = r,
                      .motion = k == 0 ? first : (k == count - 1 ? last : Motion::free)});
  }
  REQUIRE(sim.create_bonds() == static_cast<std::size_t>(count - 1));
  sim.set_timestep(0.5 * sim.timestep_limits().critical());
  const Beam::Section s = law.section(r, 2 * r);
  const double e = law.parameters().youngs_modulus;
  const double g = law.shear_modulus();
  return {std::move(sim), count, 2 * r * (count - 1), e * s.inertia, e * s.area, g * s.polar, g * s.area / (10.0 / 9.0)};
}

// Runs until every free particle is at rest: its residual force below 1e-5 of the load scale
// `force`, its residual torque below 1e-5 of force x r (round-off sets a floor near 1e-7).
void settle(BondedSim& sim, double force, int max_steps = 2000000) {
  double residual = 0.0;
  for (int step = 0; step < max_steps; ++step) {
    sim.step();
    if (step % 1000 != 0 || step < 10000) {
      continue;
    }
    residual = 0.0;
    for (std::size_t a = 0; a < sim.particles().size(); ++a) {
      const Motion motion = sim.particles().motion()[a];
      if (motion == Motion::free) {
        residual = std::max(residual, sim.particles().force()[a].norm() / force);
      }
      if (motion == Motion::free || motion == Motion::pinned) {  // a pin carries a reaction force, not a moment
        residual = std::max(residual, sim.particles().torque()[a].norm() / (force * r));
      }
    }
    if (residual < 1e-5) {
      return;
    }
  }
  FAIL("the chain did not come to rest in " << max_steps << " steps: residual " << residual);
}

}  // namespace

TEST_CASE("chain cantilever: tip deflection P L^3/(3EI) + P L f_s/(G A)") {
  Chain c = make_chain(11, 0.7);
  const double p = 1e-4 * c.ei / (c.length * c.length);  // deflection about 3e-5 L: linear
  c.sim.add_load({.id = 10, .force = Vec3(0, p, 0)});
  settle(c.sim, p);
  const double measured = c.sim.particles().position()[10].y();
  const double theory = p * c.length * c.length * c.length / (3 * c.ei) + p * c.length / c.shear_area_g;
  MESSAGE("11-sphere cantilever: tip deflection " << measured << " m, Timoshenko " << theory << " m (bending alone "
                                                  << p * std::pow(c.length, 3) / (3 * c.ei) << " m); relative deviation " << measured / theory - 1);
  CHECK(measured == Relative(theory).epsilon(0.01));
}

TEST_CASE("chain simply supported: central deflection P L^3/(48EI) + P L f_s/(4 G A)") {
  Chain c = make_chain(11, 0.7, Motion::pinned, Motion::pinned);
  const double p = 1e-4 * c.ei / (c.length * c.length);
  c.sim.add_load({.id = 5, .force = Vec3(0, -p, 0)});
  settle(c.sim, p);
  const double measured = -c.sim.particles().position()[5].y();
  const double theory = p * std::pow(c.length, 3) / (48 * c.ei) + p * c.length / (4 * c.shear_area_g);
  MESSAGE("11-sphere simply supported chain: central deflection " << measured << " m, Timoshenko " << theory
                                                                 << " m; relative deviation " << measured / theory - 1);
  CHECK(measured == Relative(theory).epsilon(0.01));
}

TEST_CASE("chain in tension and in torsion: delta = P L/(EA), phi = T L/(GJ)") {
  {
    Chain c = make_chain(11, 0.7);
    const double p = 1e-5 * c.ea;
    c.sim.add_load({.id = 10, .force = Vec3(p, 0, 0)});
    settle(c.sim, p);
    const double measured = c.sim.particles().position()[10].x() - c.length;
    const double theory = p * c.length / c.ea;
    MESSAGE("axial: elongation " << measured << " m, P L/(EA) " << theory << " m; relative deviation " << measured / theory - 1);
    CHECK(measured == Relative(theory).epsilon(0.005));
  }
  {
    Chain c = make_chain(11, 0.7);
    const double t = 1e-5 * c.gj / c.length;
    c.sim.add_load({.id = 10, .torque = Vec3(t, 0, 0)});
    settle(c.sim, t / r);
    const Quaternion q = c.sim.particles().orientation()[10];
    const double measured = 2 * std::atan2(q.x(), q.w());
    const double theory = t * c.length / c.gj;
    MESSAGE("torsion: twist " << measured << " rad, T L/(GJ) " << theory << " rad; relative deviation " << measured / theory - 1);
    CHECK(measured == Relative(theory).epsilon(0.005));
  }
}

TEST_CASE("chain's first bending frequency: free vibration against the assembled eigenproblem and continuum theory") {
  const int count = 41;
  Chain c = make_chain(count, 0.7);
  const double p = 1e-4 * c.ei / (c.length * c.length);
  c.sim.add_load({.id = static_cast<ParticleId>(count - 1), .force = Vec3(0, p, 0)});
  settle(c.sim, p);
  // Release: undamped free vibration; time the upward zero crossings of the tip deflection.
  c.sim.set_load(0, Vec3::Zero());
  c.sim.integrator().set_global_damping(0.0);
  std::vector<double> crossings;
  double previous = c.sim.particles().position()[count - 1].y();
  while (crossings.size() < 6) {
    c.sim.step();
    const double y = c.sim.particles().position()[count - 1].y();
    if (previous < 0.0 && y >= 0.0) {
      crossings.push_back(c.sim.time() - c.sim.timestep() * y / (y - previous));
    }
    previous = y;
    if (c.sim.time() > 1.0) {
      FAIL("no vibration: " << crossings.size() << " zero crossings in 1 s");
    }
  }
  const double measured = 2 * pi * (crossings.size() - 1) / (crossings.back() - crossings.front());

  // Independent: the assembled stiffness of the 40 elements (frames along x: local = global) with
  // lumped masses and sphere inertias, sphere 0 clamped; lowest eigenvalue of K phi = omega^2 M phi.
  const Beam law(rock_bond());
  const Eigen::Matrix<double, 12, 12> ke = Beam::stiffness_matrix(law.coefficients(law.section(r, 2 * r)));
  const int dofs = 6 * (count - 1);
  Eigen::MatrixXd K = Eigen::MatrixXd::Zero(dofs, dofs);
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(dofs, dofs);
  for (int e = 0; e < count - 1; ++e) {
    for (int a = 0; a < 12; ++a) {
      for (int b = 0; b < 12; ++b) {
        const int ga = 6 * e + a - 6;  // node e's dofs start at 6 (e - 1); node 0 is clamped
        const int gb = 6 * e + b - 6;
        if (ga >= 0 && gb >= 0) {
          K(ga, gb) += ke(a, b);
        }
      }
    }
  }
  const double m = c.sim.particles().mass()[1];
  const double inertia = c.sim.particles().inertia()[1];
  for (int d = 0; d < dofs; ++d) {
    M(d, d) = d % 6 < 3 ? m : inertia;
  }
  const Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> eig(K, M);
  const double discrete = std::sqrt(eig.eigenvalues()(0));
  // Continuum Euler-Bernoulli cantilever: omega_1 = 1.87510^2 sqrt(EI / (rho_lin L^4)), rho_lin = m / (2r).
  const double beta = 1.8751040687;
  const double continuum = beta * beta * std::sqrt(c.ei / (m / (2 * r) * std::pow(c.length, 4)));
  MESSAGE(count << "-sphere cantilever: first bending frequency " << measured << " rad/s; eigen-analysis " << discrete
                << " rad/s (deviation " << measured / discrete - 1 << "); continuum beam " << continuum
                << " rad/s (deviation " << measured / continuum - 1 << ")");
  CHECK(measured == Relative(discrete).epsilon(0.01));
  CHECK(measured == Relative(continuum).epsilon(0.05));
}
