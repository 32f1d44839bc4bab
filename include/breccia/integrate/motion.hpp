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
#include <span>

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
/// needs neither a square root nor a sine. Below h = 1e-5 (a particle of the study's slab spinning at
/// under 100 rad/s, the usual case) the series stop after h^2: the terms left out, h^4/4! and h^4/5!,
/// lie below 5e-22 as well (they can still tip the rounding of a last bit), and the longest chain of
/// dependent operations is three steps of Horner's rule shorter.
/// Always inlined: called, it returned its quaternion through memory, and the caller's next load of it
/// waited (a sixth of the integrator's time).
[[nodiscard]] BRECCIA_ALWAYS_INLINE Quaternion rotated(const Quaternion& q, const Vec3& omega, double dt) noexcept {
  const double h2 = 0.25 * dt * dt * omega.squaredNorm();
  if (h2 == 0.0) {
    return q;
  }
  double cosine = 0.0;
  double sinc = 0.0;  // sin(h) / h
  if (h2 < 1e-10) {
    cosine = 1.0 - 0.5 * h2;
    sinc = 1.0 - h2 * (1.0 / 6);
  } else if (h2 < 1e-4) {
    cosine = 1.0 - h2 * (1.0 / 2 - h2 * (1.0 / 24 - h2 * (1.0 / 720 - h2 * (1.0 / 40320))));
    sinc = 1.0 - h2 * (1.0 / 6 - h2 * (1.0 / 120 - h2 * (1.0 / 5040)));
  } else {
    const double h = std::sqrt(h2);
    cosine = std::cos(h);
    sinc = std::sin(h) / h;
  }
  const Vec3 axis = omega * (0.5 * dt * sinc);
  Quaternion out = Quaternion(cosine, axis.x(), axis.y(), axis.z()) * q;
  // The product of two unit quaternions is one to within a few roundings, |out|^2 = 1 + e with e near
  // 1e-16. One Newton step for 1/sqrt(s) at s = 1, out *= (3 - s) / 2, leaves an error of order e^2,
  // below the rounding of a double, with neither a square root nor a division (these two were a third
  // of the integrator's time). A quaternion the caller set far from unit length is normalized exactly.
  const double squared = out.squaredNorm();
  if (std::abs(squared - 1.0) < 1e-8) {
    out.coeffs() *= 0.5 * (3.0 - squared);
  } else {
    out.normalize();
  }
  return out;
}

}  // namespace detail

namespace detail {

/// The arrays a kick and a drift read and write, taken from the store once per pass.
struct MotionArrays {
  explicit MotionArrays(ParticleStore& particles)
      : motion(particles.motion()),
        mass(particles.mass()),
        inertia(particles.inertia()),
        force(particles.force()),
        torque(particles.torque()),
        rolling(particles.rolling_resistance()),
        velocity(particles.velocity()),
        spin(particles.angular_velocity()),
        position(particles.position()),
        orientation(particles.orientation()) {}
  std::span<const Motion> motion;
  std::span<const double> mass;
  std::span<const double> inertia;
  std::span<const Vec3> force;
  std::span<const Vec3> torque;
  std::span<const double> rolling;
  std::span<Vec3> velocity;
  std::span<Vec3> spin;
  std::span<Vec3> position;
  std::span<Quaternion> orientation;
};

/// The kick of one particle (see kick()).
BRECCIA_ALWAYS_INLINE void kick_one(const MotionArrays& p, std::size_t a, double dt, double global_damping) noexcept {
  if (p.motion[a] == Motion::fixed || p.motion[a] == Motion::prescribed) {
    if (p.motion[a] == Motion::fixed) {
      p.velocity[a].setZero();
      p.spin[a].setZero();
    }
    return;
  }
  Vec3 moment = p.torque[a];
  if (global_damping > 0.0) {
    moment = damped(moment, p.spin[a], global_damping);
  }
  if (p.motion[a] == Motion::pinned) {
    p.velocity[a].setZero();
  } else {
    const Vec3 load = global_damping > 0.0 ? damped(p.force[a], p.velocity[a], global_damping) : p.force[a];
    p.velocity[a] += load * (dt / p.mass[a]);
  }
  const Vec3 before = p.spin[a];
  p.spin[a] += moment * (dt / p.inertia[a]);
  if (p.rolling[a] > 0.0) {
    const double rate = before.norm();
    if (rate > 0.0) {
      const Vec3 axis = before / rate;
      const double along = p.spin[a].dot(axis);
      if (along > 0.0) {
        p.spin[a] -= std::min(p.rolling[a] * dt / p.inertia[a], along) * axis;
      }
    }
  }
}

/// The translation of one particle's drift (see drift()).
BRECCIA_ALWAYS_INLINE void translate_one(const MotionArrays& p, std::size_t a, double dt) noexcept {
  if (p.motion[a] != Motion::fixed && p.motion[a] != Motion::pinned) {
    p.position[a] += p.velocity[a] * dt;
  }
}

/// The turn of one particle's drift (see drift()).
BRECCIA_ALWAYS_INLINE void turn_one(const MotionArrays& p, std::size_t a, double dt) noexcept {
  if (p.motion[a] != Motion::fixed) {
    p.orientation[a] = rotated(p.orientation[a], p.spin[a], dt);
  }
}

}  // namespace detail

/// v += (F/m) dt and omega += (T/I) dt for free particles (pinned ones: only omega); fixed particles
/// are held at rest and prescribed ones keep the velocities the caller gave them. The rolling-resistance torque M (summed
/// magnitude, opposing the spin omega_old at the start of the kick) then takes at most M dt / I off the
/// spin component along omega_old, and never more than that component: it can stop a spin, not reverse it.
inline void kick(ParticleStore& particles, double dt, double global_damping) noexcept {
  const std::size_t n = particles.size();
  const detail::MotionArrays p(particles);
  BRECCIA_OMP(parallel for schedule(static) if (n > parallel_threshold()))
  for (std::size_t a = 0; a < n; ++a) {
    detail::kick_one(p, a, dt, global_damping);
  }
}

/// x += v dt (pinned particles stay put) and q advanced by omega dt for every particle that is not fixed.
inline void drift(ParticleStore& particles, double dt) noexcept {
  const std::size_t n = particles.size();
  const detail::MotionArrays p(particles);
  BRECCIA_OMP(parallel for schedule(static) if (n > parallel_threshold()))
  for (std::size_t a = 0; a < n; ++a) {
    detail::translate_one(p, a, dt);
    detail::turn_one(p, a, dt);
  }
}

/// kick(particles, kick_dt, global_damping) then drift(particles, drift_dt), the same to the last bit
/// (each particle's drift needs only its own new velocities), in two passes over the particles: the
/// kicks with the translations, then the turns. A particle's kick and turn are each a long chain of
/// dependent operations; in one loop the processor's out-of-order window holds the work of barely one
/// particle, while each of the two shorter loops lets it overlap several particles' chains, and the
/// second pass reads only the spins and orientations again. Measured on the settled unbonded slab of
/// the benchmarks, one thread: the two passes, with rotated() inlined and its short series, take 0.70-0.75
/// of the time of the one pass before.
inline void kick_drift(ParticleStore& particles, double kick_dt, double drift_dt, double global_damping) noexcept {
  const std::size_t n = particles.size();
  const detail::MotionArrays p(particles);
  BRECCIA_OMP(parallel if (n > parallel_threshold()))
  {
    // Both loops have the same static schedule in one region, so OpenMP gives each thread the same
    // particles in both: a thread turns the particles it kicked, and needs no barrier between them.
    BRECCIA_OMP(for schedule(static) nowait)
    for (std::size_t a = 0; a < n; ++a) {
      detail::kick_one(p, a, kick_dt, global_damping);
      detail::translate_one(p, a, drift_dt);
    }
    BRECCIA_OMP(for schedule(static))
    for (std::size_t a = 0; a < n; ++a) {
      detail::turn_one(p, a, drift_dt);
    }
  }
}

}  // namespace breccia::integrate

#endif  // BRECCIA_INTEGRATE_MOTION_HPP
