#ifndef BRECCIA_FLUID_NONE_HPP
#define BRECCIA_FLUID_NONE_HPP

/// The "off" fluid model for dry runs: no grid, no coupling, no cost.

#include "breccia/core/concepts.hpp"

namespace breccia::fluid {

struct None {
  static constexpr bool enabled = false;
  template <class Drag>
  void couple(ParticleStore& /*particles*/, const Drag& /*drag*/, double /*time*/, double /*dt*/,
              bool /*advance*/) noexcept {}
};

static_assert(FluidModel<None>);

}  // namespace breccia::fluid

#endif  // BRECCIA_FLUID_NONE_HPP
