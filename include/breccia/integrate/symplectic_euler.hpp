#ifndef BRECCIA_INTEGRATE_SYMPLECTIC_EULER_HPP
#define BRECCIA_INTEGRATE_SYMPLECTIC_EULER_HPP

/// Symplectic (semi-implicit) Euler, the study's eqs. 38-40 with the new velocity in the position update:
///     v(t+dt) = v(t) + (F(t)/m) dt,        x(t+dt) = x(t) + v(t+dt) dt,
///     omega(t+dt) = omega(t) + (T(t)/I) dt, q(t+dt) = exp(omega(t+dt) dt / 2) q(t).
/// (Eq. 39 as printed uses v(t) in the position update, which is forward Euler and gains energy in every
/// oscillation; the sequential form is first-order, symplectic and what EDEM calls Euler.)

#include "breccia/core/concepts.hpp"
#include "breccia/integrate/motion.hpp"

namespace breccia::integrate {

class SymplecticEuler {
 public:
  static constexpr DriftPhase drift_phase = DriftPhase::after_forces;
  static constexpr bool needs_initial_forces = false;

  SymplecticEuler() = default;
  /// global_damping: Cundall's non-viscous damping coefficient alpha in [0, 1) (0: off).
  explicit SymplecticEuler(double global_damping) : global_damping_(global_damping) {
    check_global_damping(global_damping);
  }

  [[nodiscard]] double global_damping() const noexcept { return global_damping_; }
  void set_global_damping(double alpha) {
    check_global_damping(alpha);
    global_damping_ = alpha;
  }

  void before_forces(ParticleStore& /*particles*/, double /*dt*/) const noexcept {}
  void after_forces(ParticleStore& particles, double dt) const noexcept {
    kick_drift(particles, dt, dt, global_damping_);
  }

 private:
  double global_damping_ = 0.0;
};

static_assert(Integrator<SymplecticEuler>);

}  // namespace breccia::integrate

#endif  // BRECCIA_INTEGRATE_SYMPLECTIC_EULER_HPP
