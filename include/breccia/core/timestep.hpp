#ifndef BRECCIA_CORE_TIMESTEP_HPP
#define BRECCIA_CORE_TIMESTEP_HPP

/// Time-step limits of an explicit DEM run.
///
///  - Rayleigh time, the time a Rayleigh wave needs to cross the smallest particle (Ning 1995; EDEM's
///    time-step guide; LIGGGHTS fix check/timestep/gran):
///        T_R = pi R sqrt(rho/G) / (0.1631 nu + 0.8766).
///    EDEM's normal range is 10-40 % of T_R and its automatic choice 20 %.
///  - Hertz contact time of a head-on impact at speed v (Johnson, "Contact Mechanics", sec. 11.4):
///        T_H = 2.87 (m*^2 / (R* E*^2 v))^{1/5};
///    EDEM asks for at least 6, better 10, steps per contact.
/// breccia calls a step critical when it exceeds 0.4 T_R or T_H/6 (the edge of that guidance) and
/// recommends 0.2 T_R and T_H/10. Bond laws add their own limit (bond()).

#include "breccia/core/error.hpp"
#include "breccia/core/types.hpp"

#include <algorithm>
#include <cmath>
#include <string>

namespace breccia {

/// T_R = pi R sqrt(rho/G) / (0.1631 nu + 0.8766) (s).
[[nodiscard]] inline double rayleigh_time(double radius, double density, double shear_modulus, double poisson_ratio) {
  return pi * radius * std::sqrt(density / shear_modulus) / (0.1631 * poisson_ratio + 0.8766);
}

/// T_H = 2.87 (m*^2 / (R* E*^2 v))^{1/5} (s); infinite for v = 0.
[[nodiscard]] inline double hertz_contact_time(double effective_mass, double effective_radius, double effective_youngs,
                                               double impact_speed) {
  if (!(impact_speed > 0.0)) {
    return infinity;
  }
  return 2.87 * std::pow(effective_mass * effective_mass /
                             (effective_radius * effective_youngs * effective_youngs * impact_speed),
                         0.2);
}

/// The limits that apply to one simulation, each with what sets it.
struct TimestepLimits {
  static constexpr double rayleigh_fraction_critical = 0.4;
  static constexpr double rayleigh_fraction_recommended = 0.2;
  static constexpr double contact_steps_critical = 6.0;
  static constexpr double contact_steps_recommended = 10.0;

  double rayleigh = infinity;  ///< smallest Rayleigh time (s)
  std::string rayleigh_source; ///< which material and radius set it
  double contact = infinity;   ///< shortest Hertz contact time at the expected impact speed (s)
  std::string contact_source;
  double bond = infinity;      ///< critical step of the bond law (s), already with its safety factor
  std::string bond_source;

  [[nodiscard]] double critical() const noexcept {
    return std::min({rayleigh_fraction_critical * rayleigh, contact / contact_steps_critical, bond});
  }
  [[nodiscard]] double recommended() const noexcept {
    return std::min({rayleigh_fraction_recommended * rayleigh, contact / contact_steps_recommended, 0.5 * bond});
  }
  /// Which limit sets critical(), in words.
  [[nodiscard]] std::string governing() const {
    const double by_rayleigh = rayleigh_fraction_critical * rayleigh;
    const double by_contact = contact / contact_steps_critical;
    if (bond <= by_rayleigh && bond <= by_contact) {
      return "the bond limit (" + bond_source + ")";
    }
    if (by_contact < by_rayleigh) {
      return "1/6 of the Hertz contact time " + detail::format_number(contact) + " s (" + contact_source + ")";
    }
    return "0.4 x the Rayleigh time " + detail::format_number(rayleigh) + " s (" + rayleigh_source + ")";
  }
};

/// Throws InputError unless 0 < dt <= limits.critical().
inline void check_timestep(double dt, const TimestepLimits& limits) {
  const double critical = limits.critical();
  if (!std::isfinite(dt) || !(dt > 0.0) || dt > critical) {
    std::string message = "breccia: time step = " + detail::format_number(dt) +
                          " s is outside the allowed range (0, " + detail::format_number(critical) + "] s";
    if (std::isfinite(critical) && dt > critical) {
      message += ": it exceeds the critical step, " + limits.governing() + "; recommended step " +
                 detail::format_number(limits.recommended()) + " s";
    }
    throw InputError(message);
  }
}

}  // namespace breccia

#endif  // BRECCIA_CORE_TIMESTEP_HPP
