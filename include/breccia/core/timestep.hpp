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
/// recommends 0.2 T_R and T_H/10. Three more limits follow from stability:
///  - damping: an oscillator x'' + 2 zeta omega x' + omega^2 x = 0 stepped by symplectic Euler (velocity
///    Verlet is the same leapfrog) is stable only for omega dt <= 2 (sqrt(1 + zeta^2) - zeta)
///    (Belytschko & Hughes 1983, sec. 2.4; the amplification matrix has trace 2 - h^2 - 2 zeta h and
///    determinant 1 - 2 zeta h, h = omega dt). The contact law's damping enters through each pair of
///    materials' normal mode at the largest overlap of an impact at the expected speed;
///  - bond laws add their own limit (bond), with their damping;
///  - drag: the explicit drag update v += dt (u - v)/tau_p is stable only for dt < 2 tau_p, tau_p the
///    particle's drag relaxation time m/(V beta); the fluid model reports its smallest (drag).
/// Those three are stability bounds themselves: the recommended step is half of each, and for a damped
/// contact also a twentieth of its dashpot's relaxation time m* / c = 1 / (2 zeta omega), which keeps the
/// restitution of a collision within 2 % for damping ratios up to 45 (tests/test_timestep.cpp; at half
/// the stability bound a damping ratio of 4.4 restitutes 9 % too little).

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

/// sqrt(1 + zeta^2) - zeta: the factor by which damping ratio zeta shortens an explicit scheme's stable
/// step (omega dt <= 2 times it); 1 without damping, about 1/(2 zeta) for strong damping.
[[nodiscard]] inline double damped_step_factor(double damping_ratio) noexcept {
  return std::sqrt(1.0 + damping_ratio * damping_ratio) - damping_ratio;
}

/// Largest overlap of an undamped head-on Hertz impact at speed v (Johnson, "Contact Mechanics", sec. 11.4):
///     delta_max = (15 m* v^2 / (16 E* sqrt(R*)))^{2/5}.
[[nodiscard]] inline double hertz_impact_overlap(double effective_mass, double effective_radius,
                                                 double effective_youngs, double impact_speed) {
  return std::pow(15.0 * effective_mass * impact_speed * impact_speed /
                      (16.0 * effective_youngs * std::sqrt(effective_radius)),
                  0.4);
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
  double damping = infinity;   ///< stability bound of the most damped contact at the expected impact speed (s)
  std::string damping_source;
  double damping_accuracy = infinity;  ///< a twentieth of the shortest dashpot relaxation time of a contact (s)
  double drag = infinity;      ///< 2 tau_p of the particle with the smallest drag relaxation time (s)
  std::string drag_source;

  [[nodiscard]] double critical() const noexcept {
    return std::min({rayleigh_fraction_critical * rayleigh, contact / contact_steps_critical, bond, damping, drag});
  }
  [[nodiscard]] double recommended() const noexcept {
    return std::min({rayleigh_fraction_recommended * rayleigh, contact / contact_steps_recommended, 0.5 * bond,
                     0.5 * damping, damping_accuracy, 0.5 * drag});
  }
  /// Which limit sets critical(), in words.
  [[nodiscard]] std::string governing() const {
    const double by_rayleigh = rayleigh_fraction_critical * rayleigh;
    const double by_contact = contact / contact_steps_critical;
    const double smallest = critical();
    if (!std::isfinite(smallest)) {
      return "no limit (no contact law, bonds or drag acting)";
    }
    if (bond == smallest) {
      return "the bond limit (" + bond_source + ")";
    }
    if (damping == smallest) {
      return "the stability bound of contact damping (" + damping_source + ")";
    }
    if (drag == smallest) {
      return "the stability bound of the explicit drag (" + drag_source + ")";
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
