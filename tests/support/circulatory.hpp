// A bond law that is not conservative, for tests that must show they can fail: the Timoshenko beam plus
// a circulatory force on j, gamma times its lateral elastic force turned by 90 degrees about the axis
// (the force field then has a curl: it does work gamma k A round a loop of area A, and a cantilever
// under a steady shear load flutters).
#ifndef BRECCIA_TESTS_CIRCULATORY_HPP
#define BRECCIA_TESTS_CIRCULATORY_HPP

#include "breccia/breccia.hpp"

namespace breccia::testing {

struct CirculatoryBeam {
  static constexpr bool enabled = true;
  using state_type = bond::TimoshenkoBeam::state_type;
  bond::TimoshenkoBeam beam;
  double gamma = 0.0;
  [[nodiscard]] bool creates(const BondCandidate& c) const { return beam.creates(c); }
  [[nodiscard]] state_type create(const BondCandidate& c) const { return beam.create(c); }
  [[nodiscard]] BondForces evaluate(const BondKinematics& k, state_type& s, double dt) const {
    BondForces f = beam.evaluate(k, s, dt);
    const Vec3 n = (k.position_j - k.position_i).normalized();
    const Vec3 extra = gamma * n.cross(f.force - f.force.dot(n) * n);
    f.force += extra;
    f.torque_i -= (k.position_j - k.position_i).cross(extra);  // the moments still balance
    return f;
  }
  [[nodiscard]] double strain_energy(const state_type& s) const { return beam.strain_energy(s); }
  [[nodiscard]] BondStiffness stiffness(const state_type& s) const { return beam.stiffness(s); }
  [[nodiscard]] double search_gap(double max_radius) const { return beam.search_gap(max_radius); }
};
static_assert(BondLaw<CirculatoryBeam>);

}  // namespace breccia::testing

#endif  // BRECCIA_TESTS_CIRCULATORY_HPP
