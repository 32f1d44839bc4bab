#ifndef BRECCIA_DRAG_GIDASPOW_HPP
#define BRECCIA_DRAG_GIDASPOW_HPP

/// Gidaspow's drag (Gidaspow 1994; the study's eqs. 35-37, DESIGN.md sec. 4): Wen-Yu for alpha_l > 0.8,
/// Ergun for alpha_l <= 0.8. The switch makes the coefficient jump where a fracture opens the packing
/// past alpha_l = 0.8; `blend` replaces it by the smooth weight of Lathouwers & Bellan (2000), as MFIX's
/// "Gidaspow blend" does:
///
///   phi = 1/2 + atan(262.5 (alpha_l - 0.8)) / pi,   beta = (1 - phi) beta_Ergun + phi beta_WenYu.

#include "breccia/core/concepts.hpp"
#include "breccia/core/types.hpp"
#include "breccia/drag/ergun.hpp"
#include "breccia/drag/wen_yu.hpp"

#include <cmath>

namespace breccia::drag {

struct Gidaspow {
  static constexpr bool enabled = true;
  static constexpr double switch_fraction = 0.8;  ///< alpha_l at which the branches meet
  static constexpr double blend_slope = 150.0 * 1.75;

  bool blend = false;  ///< smooth weight instead of the sharp switch

  [[nodiscard]] double coefficient(const DragInput& in) const noexcept {
    if (!blend) {
      return in.fluid_fraction > switch_fraction ? WenYu{}.coefficient(in) : Ergun{}.coefficient(in);
    }
    const double phi = 0.5 + std::atan(blend_slope * (in.fluid_fraction - switch_fraction)) / pi;
    return (1.0 - phi) * Ergun{}.coefficient(in) + phi * WenYu{}.coefficient(in);
  }
};

static_assert(DragLaw<Gidaspow>);

}  // namespace breccia::drag

#endif  // BRECCIA_DRAG_GIDASPOW_HPP
