#ifndef BRECCIA_INTEGRATE_VELOCITY_VERLET_HPP
#define BRECCIA_INTEGRATE_VELOCITY_VERLET_HPP

/// Velocity Verlet (Swope et al. 1982), second order for forces that depend on positions only:
///     v(t+dt/2) = v(t) + (F(t)/m) dt/2,  x(t+dt) = x(t) + v(t+dt/2) dt,
///     F(t+dt) evaluated,                 v(t+dt) = v(t+dt/2) + (F(t+dt)/m) dt/2,
/// and the same for the spin and orientation. Velocity-dependent forces (damping, friction) are
/// evaluated with the half-step velocities, which keeps the scheme explicit.

#include "breccia/core/concepts.hpp"
#include "breccia/integrate/motion.hpp"

namespace breccia::integrate {

class VelocityVerlet {
 public:
  static constexpr DriftPhase drift_phase = DriftPhase::before_forces;
  static constexpr bool needs_initial_forces = true;

  VelocityVerlet() = default;
  explicit VelocityVerlet(double global_damping) : global_damping_(global_damping) {
    check_global_damping(global_damping);
  }

  [[nodiscard]] double global_damping() const noexcept { return global_damping_; }
  void set_global_damping(double alpha) {
    check_global_damping(alpha);
    global_damping_ = alpha;
  }

  void before_forces(ParticleStore& particles, double dt) const noexcept {
    kick_drift(particles, 0.5 * dt, dt, global_damping_);
  }
  void after_forces(ParticleStore& particles, double dt) const noexcept { kick(particles, 0.5 * dt, global_damping_); }

 private:
  double global_damping_ = 0.0;
};

static_assert(Integrator<VelocityVerlet>);

}  // namespace breccia::integrate

#endif  // BRECCIA_INTEGRATE_VELOCITY_VERLET_HPP
