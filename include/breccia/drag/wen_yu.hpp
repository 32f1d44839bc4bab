#ifndef BRECCIA_DRAG_WEN_YU_HPP
#define BRECCIA_DRAG_WEN_YU_HPP

/// Wen and Yu's drag for dilute suspensions (Wen & Yu 1966; Gidaspow 1994, the dilute branch of his law),
/// as the momentum-exchange coefficient per unit particle volume:
///
///   beta = K_sl / alpha_s = 3/4 C_D alpha_l rho_l |v_s - u_l| / d_s * alpha_l^-2.65
///   C_D  = 24 / (alpha_l Re_s) [1 + 0.15 (alpha_l Re_s)^0.687]   for alpha_l Re_s < 1000, else 0.44
///   Re_s = rho_l d_s |v_s - u_l| / mu_l
///
/// (the Schiller-Naumann drag curve, with the Reynolds number taken on the interstitial slip as Fluent and
/// MFIX do). At alpha_l = 1 and small Re it is Stokes' drag, beta = 18 mu / d^2. The product C_D |v_s - u_l|
/// is formed without dividing by the slip, so zero slip gives the finite Stokes limit.

#include "breccia/core/concepts.hpp"

#include <cmath>

namespace breccia::drag {

struct WenYu {
  static constexpr bool enabled = true;
  static constexpr double newton_reynolds = 1000.0;  ///< alpha_l Re_s above which C_D = 0.44
  static constexpr double newton_drag = 0.44;

  [[nodiscard]] double coefficient(const DragInput& in) const noexcept {
    const double alpha = in.fluid_fraction;
    const double re = alpha * in.fluid_density * in.diameter * in.slip_speed / in.fluid_viscosity;  // alpha_l Re_s
    // C_D |v_s - u_l|
    const double drag_speed = re < newton_reynolds
                                  ? 24.0 * in.fluid_viscosity / (alpha * in.fluid_density * in.diameter) *
                                        (1.0 + 0.15 * std::pow(re, 0.687))
                                  : newton_drag * in.slip_speed;
    return 0.75 * drag_speed * alpha * in.fluid_density / in.diameter * std::pow(alpha, -2.65);
  }
};

static_assert(DragLaw<WenYu>);

}  // namespace breccia::drag

#endif  // BRECCIA_DRAG_WEN_YU_HPP
