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

/// Rotation of v by angle about a unit axis.
inline Vec3 rotate(const Vec3& v, const Vec3& axis, double angle) {
  return Eigen::AngleAxisd(angle, axis.normalized()) * v;
}

}  // namespace breccia::testing

#endif  // BRECCIA_TESTS_BONDED_HPP
