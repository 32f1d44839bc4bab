#ifndef BRECCIA_DRAG_ERGUN_HPP
#define BRECCIA_DRAG_ERGUN_HPP

/// Ergun's packed-bed drag (Ergun 1952), written as the momentum-exchange coefficient per unit particle
/// volume (Gidaspow 1994, dense branch):
///
///   beta = K_sl / alpha_s = 150 alpha_s mu_l / (alpha_l d_s^2) + 1.75 rho_l |v_s - u_l| / d_s
///
/// With U = alpha_l (u_l - v_s) (the superficial slip) the momentum balance -alpha_l grad p = K_sl (u_l - v_s)
/// of a fixed bed gives Ergun's pressure drop
///   -dp/dx = 150 mu (1 - eps)^2 U / (eps^3 d^2) + 1.75 rho (1 - eps) U^2 / (eps^3 d).

#include "breccia/core/concepts.hpp"

namespace breccia::drag {

struct Ergun {
  static constexpr bool enabled = true;

  [[nodiscard]] double coefficient(const DragInput& in) const noexcept {
    const double solid = 1.0 - in.fluid_fraction;
    return 150.0 * solid * in.fluid_viscosity / (in.fluid_fraction * in.diameter * in.diameter) +
           1.75 * in.fluid_density * in.slip_speed / in.diameter;
  }
};

static_assert(DragLaw<Ergun>);

}  // namespace breccia::drag

#endif  // BRECCIA_DRAG_ERGUN_HPP
