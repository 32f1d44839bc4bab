// Shared set-up of the bond tests: the study's rock (Table 2 particles and bonds) and small bonded
// assemblies built particle by particle.
#ifndef BRECCIA_TESTS_BONDED_HPP
#define BRECCIA_TESTS_BONDED_HPP

#include "approx.hpp"
#include "breccia/breccia.hpp"

#include <cmath>
#include <cstddef>
#include <vector>

namespace breccia::testing {

/// The study's particle material (Table 2: E 40 GPa, nu 0.28) with a rock density of 2,650 kg/m^3.
inline MaterialTable rock_table() {
  MaterialTable table;
  table.add({.name = "rock", .youngs_modulus = 40e9, .poisson_ratio = 0.28, .density = 2650});
  return table;
}

/// The study's bond (Table 2: E_b 22.5 GPa, nu_b 0.2, lambda 1, lambda_c 1.1), unbreakable unless asked.
inline bond::TimoshenkoBeamParameters rock_bond() {
  return {.youngs_modulus = 22.5e9, .poisson_ratio = 0.2, .radius_multiplier = 1.0, .contact_radius_multiplier = 1.1};
}

using BondedSim = Simulation<contact::HertzMindlin, bond::TimoshenkoBeam>;

/// Symplectic Euler's velocities live at half steps: the energy it conserves (exactly for a linear
/// system) pairs the strain energy at x_n (what the bonds stored in the step) with the kinetic energy
/// 1/2 m v_{n-1/2}.v_{n+1/2}. before() before a step, after() after it.
struct CentredEnergy {
  std::vector<Vec3> v, w;
  template <class Sim>
  void before(const Sim& sim) {
    v.assign(sim.particles().velocity().begin(), sim.particles().velocity().end());
    w.assign(sim.particles().angular_velocity().begin(), sim.particles().angular_velocity().end());
  }
  template <class Sim>
  [[nodiscard]] double after(const Sim& sim) const {
    double e = 0.0;
    for (const auto& b : sim.bonds()) {
      e += b.intact ? sim.bond_law().strain_energy(b.state) : 0.0;
    }
    for (std::size_t a = 0; a < v.size(); ++a) {
      e += 0.5 * sim.particles().mass()[a] * v[a].dot(sim.particles().velocity()[a]) +
           0.5 * sim.particles().inertia()[a] * w[a].dot(sim.particles().angular_velocity()[a]);
    }
    return e;
  }
};

/// Rotation of v by angle about a unit axis.
inline Vec3 rotate(const Vec3& v, const Vec3& axis, double angle) {
  return Eigen::AngleAxisd(angle, axis.normalized()) * v;
}

}  // namespace breccia::testing

#endif  // BRECCIA_TESTS_BONDED_HPP
