#ifndef BRECCIA_CONTACT_RESTITUTION_HPP
#define BRECCIA_CONTACT_RESTITUTION_HPP

/// The damping of a Hertz contact that gives a wanted coefficient of restitution.
///
/// The normal force of the damped Hertz contact (Tsuji et al. 1992; EDEM's Hertz-Mindlin) is
///     F_n = 4/3 E* sqrt(R*) delta^{3/2} - 2 sqrt(5/6) zeta sqrt(S_n m*) v_n,   S_n = 2 E* sqrt(R* delta),
/// with zeta >= 0 (EDEM's beta = -zeta). In units where the elastic law is x^{3/2} and the impact speed is
/// 1, a head-on collision obeys
///     x'' = -(x^{3/2} + sqrt(5) zeta x^{1/4} x'),
/// so the restitution depends on zeta alone, not on speed, size or stiffness.
///  - Without a limit on F_n this model restitutes exactly e for zeta = -ln e / sqrt(ln^2 e + pi^2), the
///    closed form EDEM documents (checked here by integrating the equation above to 1e-6).
///  - With F_n clamped at 0 (no attraction at the end of a collision, as DESIGN sec. 1 asks), the contact
///    ends earlier and restitutes more: 0.25 instead of 0.1, 0.55 instead of 0.5, 0.902 instead of 0.9.
///    damping_for_restitution() then solves for the zeta that restitutes e exactly, by integrating the
///    equation above (RK4, 10^4 steps per unit time; error below 1e-5 in e) inside a bracketing secant search.

#include "breccia/core/error.hpp"

#include <algorithm>
#include <cmath>

namespace breccia::contact {

/// EDEM's closed form: zeta = -ln e / sqrt(ln^2 e + pi^2); exact for the contact without the clamp.
[[nodiscard]] inline double closed_form_damping(double restitution) {
  require_in_range("restitution", restitution, 0.0, 1.0, false, true);
  const double log_e = std::log(restitution);
  return -log_e / std::sqrt(log_e * log_e + 3.14159265358979323846 * 3.14159265358979323846);
}

/// Restitution of a head-on collision with damping zeta, with (clamp = true) or without the F_n >= 0 limit.
[[nodiscard]] inline double restitution_for_damping(double zeta, bool clamp) {
  require_non_negative("damping zeta", zeta);
  const double c = std::sqrt(5.0) * zeta;
  const auto accel = [c, clamp](double x, double v) {
    if (x <= 0.0) {
      return 0.0;
    }
    const double root = std::sqrt(x);
    double force = x * root + c * std::sqrt(root) * v;
    if (clamp) {
      force = std::max(force, 0.0);
    }
    return -force;
  };
  constexpr double h = 1e-4;
  constexpr double max_time = 200.0;  // about 60 undamped collision durations: only a creeping rebound lasts longer
  double x = 0.0;
  double v = 1.0;
  for (double t = 0.0; t < max_time; t += h) {
    const double k1x = v;
    const double k1v = accel(x, v);
    const double k2x = v + 0.5 * h * k1v;
    const double k2v = accel(x + 0.5 * h * k1x, v + 0.5 * h * k1v);
    const double k3x = v + 0.5 * h * k2v;
    const double k3v = accel(x + 0.5 * h * k2x, v + 0.5 * h * k2v);
    const double k4x = v + h * k3v;
    const double k4v = accel(x + h * k3x, v + h * k3v);
    const double x_next = x + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
    const double v_next = v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
    if (x_next < 0.0) {
      const double w = x / (x - x_next);  // separation between the two steps
      return -(v + w * (v_next - v));
    }
    if (clamp && v_next < 0.0 && accel(x_next, v_next) == 0.0) {
      return -v_next;  // the force has vanished on the way out: free flight from here
    }
    x = x_next;
    v = v_next;
  }
  return std::max(-v, 0.0);
}

/// The damping zeta whose collision restitutes `restitution`, with or without the F_n >= 0 limit.
/// Throws InputError if e is outside (0, 1] or needs more damping than zeta = 1000.
[[nodiscard]] inline double damping_for_restitution(double restitution, bool clamp) {
  require_in_range("restitution", restitution, 0.0, 1.0, false, true);
  if (restitution == 1.0) {
    return 0.0;
  }
  // Bracket [lo, hi] with e(lo) > target > e(hi); e decreases with zeta.
  double lo = 0.0;
  double e_lo = 1.0;
  double hi = closed_form_damping(restitution);
  double e_hi = restitution_for_damping(hi, clamp);
  while (e_hi > restitution) {
    lo = hi;
    e_lo = e_hi;
    hi *= 2.0;
    if (hi > 1000.0) {
      throw InputError("breccia: restitution = " + detail::format_number(restitution) +
                       " needs a damping zeta above 1000 when the normal force is kept >= 0; allowed range of "
                       "restitution with that limit: [" +
                       detail::format_number(restitution_for_damping(1000.0, clamp)) +
                       ", 1]; use DampingCalibration::closed_form or allow attraction for smaller values");
    }
    e_hi = restitution_for_damping(hi, clamp);
  }
  // Illinois variant of regula falsi: superlinear, and keeps the bracket.
  int side = 0;
  for (int iteration = 0; iteration < 100; ++iteration) {
    const double mid = hi - (e_hi - restitution) * (hi - lo) / (e_hi - e_lo);
    const double e_mid = restitution_for_damping(mid, clamp);
    if (std::abs(e_mid - restitution) <= 1e-10 * restitution || hi - lo <= 1e-12 * hi) {
      return mid;
    }
    if ((e_mid > restitution) == (e_lo > restitution)) {
      lo = mid;
      e_lo = e_mid;
      if (side == -1) {
        e_hi = restitution + 0.5 * (e_hi - restitution);
      }
      side = -1;
    } else {
      hi = mid;
      e_hi = e_mid;
      if (side == 1) {
        e_lo = restitution + 0.5 * (e_lo - restitution);
      }
      side = 1;
    }
  }
  return 0.5 * (lo + hi);
}

}  // namespace breccia::contact

#endif  // BRECCIA_CONTACT_RESTITUTION_HPP
