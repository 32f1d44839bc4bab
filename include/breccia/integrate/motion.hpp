#ifndef BRECCIA_INTEGRATE_MOTION_HPP
#define BRECCIA_INTEGRATE_MOTION_HPP

/// The two halves every integrator is made of: a kick (velocities from forces) and a drift (positions
/// and orientations from velocities), with the optional global damping and the rolling-friction limiter.

#include "breccia/core/error.hpp"
#include "breccia/core/parallel.hpp"
#include "breccia/core/particles.hpp"
#include "breccia/core/types.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>

namespace breccia::integrate {

/// Cundall's non-viscous ("local" in PFC, "global" in YADE) damping: each component of the force and
/// torque is reduced by alpha |F_k| in the direction that opposes the velocity component,
///     F_k <- F_k - alpha |F_k| sign(v_k)     (Cundall 1987; Potyondy & Cundall 2004, eq. 5).
/// It removes kinetic energy in quasi-static stages without a viscosity scale. alpha in [0, 1).
inline void check_global_damping(double alpha) { require_in_range("global_damping", alpha, 0.0, 1.0, true, false); }

namespace detail {

[[nodiscard]] inline Vec3 damped(const Vec3& load, const Vec3& rate, double alpha) noexcept {
  Vec3 out = load;
  for (int k = 0; k < 3; ++k) {
    if (rate[k] > 0.0) {
      out[k] -= alpha * std::abs(load[k]);
    } else if (rate[k] < 0.0) {
      out[k] += alpha * std::abs(load[k]);
    }
  }
  return out;
}

/// q advanced by a rotation of omega dt about the global axis omega: q <- exp(omega dt / 2) q, the turn
/// being (cos h, sin(h)/h omega dt/2) with h = |omega| dt / 2. Below h = 0.01 (a turn of 1.1 degrees in a
/// step, far more than a stable step allows) cos h and sin(h)/h are their Taylor series to h^8 and h^6:
/// the next terms, h^10/10! and h^8/9!, lie below 3e-22, under the rounding of a double, and the step
/// needs neither a square root nor a sine.
[[nodiscard]] inline Quaternion rotated(const Quaternion& q, const Vec3& omega, double dt) noexcept {
  const double h2 = 0.25 * dt * dt * omega.squaredNorm();
  if (h2 == 0.0) {
    return q;
  }
  double cosine = 0.0;
  double sinc = 0.0;  // sin(h) / h
  if (h2 < 1e-4) {
    cosine = 1.0 - h2 * (1.0 / 2 - h2 * (1.0 / 24 - h2 * (1.0 / 720 - h2 * (1.0 / 40320))));
    sinc = 1.0 - h2 * (1.0 / 6 - h2 * (1.0 / 120 - h2 * (1.0 / 5040)));
  } else {
    const double h = std::sqrt(h2);
    cosine = std::cos(h);
    sinc = std::sin(h) / h;
  }
  const Vec3 axis = omega * (0.5 * dt * sinc);
  Quaternion out = Quaternion(cosine, axis.x(), axis.y(), axis.z()) * q;
  out.normalize();
  return out;
}

}  // namespace detail

/// v += (F/m) dt and omega += (T/I) dt for free particles (pinned ones: only omega); fixed particles
/// are held at rest and prescribed ones keep the velocities the caller gave them. The rolling-resistance torque M (summed
/// magnitude, opposing the spin omega_old at the start of the kick) then takes at most M dt / I off the
/// spin component along omega_old, and never more than that component: it can stop a spin, not reverse it.
inline void kick(ParticleStore& particles, double dt, double global_damping) noexcept {
  const std::size_t n = particles.size();
  const auto motion = particles.motion();
  const auto mass = particles.mass();
  const auto inertia = particles.inertia();
  const auto force = particles.force();
  const auto torque = particles.torque();
  const auto rolling = particles.rolling_resistance();
  auto velocity = particles.velocity();
  auto spin = particles.angular_velocity();
  BRECCIA_OMP(parallel for schedule(static) if (n > parallel_threshold()))
  for (std::size_t a = 0; a < n; ++a) {
    if (motion[a] == Motion::fixed || motion[a] == Motion::prescribed) {
      if (motion[a] == Motion::fixed) {
        velocity[a].setZero();
        spin[a].setZero();
      }
      continue;
    }
    Vec3 moment = torque[a];
    if (global_damping > 0.0) {
      moment = detail::damped(moment, spin[a], global_damping);
    }
    if (motion[a] == Motion::pinned) {
      velocity[a].setZero();
    } else {
      const Vec3 load = global_damping > 0.0 ? detail::damped(force[a], velocity[a], global_damping) : force[a];
      velocity[a] += load * (dt / mass[a]);
    }
    const Vec3 before = spin[a];
    spin[a] += moment * (dt / inertia[a]);
    if (rolling[a] > 0.0) {
      const double rate = before.norm();
      if (rate > 0.0) {
        const Vec3 axis = before / rate;
        const double along = spin[a].dot(axis);
        if (along > 0.0) {
          spin[a] -= std::min(rolling[a] * dt / inertia[a], along) * axis;
        }
      }
    }
  }
}

/// x += v dt and q advanced by omega dt for every particle that is not fixed.
inline void drift(ParticleStore& particles, double dt) noexcept {
  const std::size_t n = particles.size();
  const auto motion = particles.motion();
  const auto velocity = particles.velocity();
  const auto spin = particles.angular_velocity();
  auto position = particles.position();
  auto orientation = particles.orientation();
  BRECCIA_OMP(parallel for schedule(static) if (n > parallel_threshold()))
  for (std::size_t a = 0; a < n; ++a) {
    if (motion[a] == Motion::fixed) {
      continue;
    }
    if (motion[a] != Motion::pinned) {
      position[a] += velocity[a] * dt;
    }
    orientation[a] = detail::rotated(orientation[a], spin[a], dt);
  }
}

}  // namespace breccia::integrate

#endif  // BRECCIA_INTEGRATE_MOTION_HPP
