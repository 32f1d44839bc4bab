#ifndef BRECCIA_CONTACT_NONE_HPP
#define BRECCIA_CONTACT_NONE_HPP

/// The "off" contact law: particles pass through each other and through walls. A Simulation with it
/// builds no neighbour list and runs no contact loop.

#include "breccia/core/concepts.hpp"

namespace breccia::contact {

struct None {
  static constexpr bool enabled = false;
  struct state_type {
    template <class Archive, class Self>
    static void fields(Archive& /*a*/, Self& /*s*/) {}
  };
  struct pair_parameters {};

  void bind(const MaterialTable& /*materials*/) noexcept {}
  [[nodiscard]] const pair_parameters& parameters(MaterialIndex /*a*/, MaterialIndex /*b*/) const noexcept {
    static constexpr pair_parameters none{};
    return none;
  }
  [[nodiscard]] ContactForces evaluate(const ContactKinematics& /*k*/, const pair_parameters& /*p*/,
                                       state_type& /*state*/, double /*dt*/) const noexcept {
    return {};
  }
  [[nodiscard]] double elastic_energy(const ContactKinematics& /*k*/, const pair_parameters& /*p*/,
                                      const state_type& /*state*/) const noexcept {
    return 0.0;
  }
};

static_assert(ContactLaw<None>);

}  // namespace breccia::contact

#endif  // BRECCIA_CONTACT_NONE_HPP
