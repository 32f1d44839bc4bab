#ifndef BRECCIA_BOND_NONE_HPP
#define BRECCIA_BOND_NONE_HPP

/// The "off" bond law: no particle is ever bonded. A Simulation with it stores no bonds and runs no bond loop.

#include "breccia/core/concepts.hpp"

namespace breccia::bond {

struct None {
  static constexpr bool enabled = false;
  struct state_type {
    template <class Archive, class Self>
    static void fields(Archive& /*a*/, Self& /*s*/) {}
  };

  [[nodiscard]] bool creates(const BondCandidate& /*candidate*/) const noexcept { return false; }
  [[nodiscard]] state_type create(const BondCandidate& /*candidate*/) const noexcept { return {}; }
  [[nodiscard]] BondForces evaluate(const BondKinematics& /*k*/, state_type& /*state*/, double /*dt*/) const noexcept {
    return {};
  }
  [[nodiscard]] double strain_energy(const state_type& /*state*/) const noexcept { return 0.0; }
  [[nodiscard]] BondStiffness stiffness(const state_type& /*state*/) const noexcept { return {}; }
};

static_assert(BondLaw<None>);

}  // namespace breccia::bond

#endif  // BRECCIA_BOND_NONE_HPP
