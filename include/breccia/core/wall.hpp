#ifndef BRECCIA_CORE_WALL_HPP
#define BRECCIA_CORE_WALL_HPP

/// Planar rigid walls: fixed, moved at a prescribed velocity, or servo-controlled to a target normal stress.
///
/// A wall is the infinite plane through point() with unit normal() pointing to the side where the
/// particles are. A particle at x with radius R touches it when its signed distance d = (x - p).n is
/// below R; the overlap is R - d. Each wall sums the force the particles exert on it in every step.
///
/// Servo control (the PFC servo mechanism, Itasca; Potyondy & Cundall 2004 sec. 3): after each force
/// evaluation the wall's normal speed is set to
///     v = clamp( alpha A (sigma_target - sigma) / (k dt), -v_max, v_max ),
/// with sigma = -F.n / A the compressive stress on the wall, k the summed normal stiffness of its
/// contacts and alpha in (0, 1] the relaxation factor: in a quasi-static packing one step closes the
/// fraction alpha of the stress error. Without contacts the wall approaches at v_max. The default
/// alpha = 0.1 settles a lively packing (restitution 0.5, no global damping) within 1 % in a few
/// thousand steps; alpha = 0.5, common with PFC's heavy local damping, makes such a wall chatter
/// between +v_max and -v_max from one step to the next, because the particles at the wall answer
/// faster than the packing behind them.

#include "breccia/core/error.hpp"
#include "breccia/core/types.hpp"

#include <algorithm>
#include <cstdint>
#include <string>

namespace breccia {

enum class WallMode : std::uint8_t { fixed, velocity, servo };

struct ServoControl {
  double target_stress = 0.0;  ///< Pa, compression positive, >= 0
  double area = 0.0;           ///< m^2 over which the wall's normal force is averaged, > 0
  double max_speed = 0.0;      ///< m/s, > 0
  double relaxation = 0.1;     ///< alpha in (0, 1]

  template <class Archive, class Self>
  static void fields(Archive& a, Self& s) {
    a(s.target_stress, s.area, s.max_speed, s.relaxation);
  }
};

class PlaneWall {
 public:
  /// A wall that never moves.
  static PlaneWall fixed(const Vec3& point, const Vec3& normal, MaterialIndex material) {
    return PlaneWall(point, normal, material, WallMode::fixed);
  }
  /// A wall translating with a constant velocity (any direction) until set_velocity changes it.
  static PlaneWall moving(const Vec3& point, const Vec3& normal, MaterialIndex material, const Vec3& velocity) {
    PlaneWall wall(point, normal, material, WallMode::velocity);
    wall.set_velocity(velocity);
    return wall;
  }
  /// A wall moving along its normal so that its compressive normal stress approaches control.target_stress.
  static PlaneWall servo(const Vec3& point, const Vec3& normal, MaterialIndex material, const ServoControl& control) {
    PlaneWall wall(point, normal, material, WallMode::servo);
    require_non_negative("ServoControl.target_stress", control.target_stress);
    require_positive("ServoControl.area", control.area);
    require_positive("ServoControl.max_speed", control.max_speed);
    require_in_range("ServoControl.relaxation", control.relaxation, 0.0, 1.0, false, true);
    wall.servo_ = control;
    return wall;
  }

  [[nodiscard]] WallMode mode() const noexcept { return mode_; }
  [[nodiscard]] const Vec3& point() const noexcept { return point_; }
  [[nodiscard]] const Vec3& normal() const noexcept { return normal_; }
  [[nodiscard]] const Vec3& velocity() const noexcept { return velocity_; }
  [[nodiscard]] MaterialIndex material() const noexcept { return material_; }
  [[nodiscard]] const ServoControl& servo_control() const noexcept { return servo_; }
  /// Displacement since the wall was made (m).
  [[nodiscard]] Vec3 displacement() const { return point_ - initial_point_; }

  /// Total force the particles exerted on the wall in the last force evaluation (N).
  [[nodiscard]] const Vec3& force() const noexcept { return force_; }
  /// The compressive part of that force along the normal (N): -force().normal().
  [[nodiscard]] double normal_force() const noexcept { return -force_.dot(normal_); }
  /// normal_force() / area for a servo wall (Pa); 0 for other walls, which have no area.
  [[nodiscard]] double normal_stress() const noexcept {
    return mode_ == WallMode::servo ? normal_force() / servo_.area : 0.0;
  }
  /// Number of particles touching the wall in the last force evaluation.
  [[nodiscard]] std::uint32_t contact_count() const noexcept { return contact_count_; }

  /// Signed distance of a point from the plane, positive on the particles' side.
  [[nodiscard]] double distance(const Vec3& x) const noexcept { return (x - point_).dot(normal_); }

  /// Sets the velocity of a fixed or velocity-controlled wall (a fixed wall becomes a moving one).
  void set_velocity(const Vec3& velocity) {
    for (int k = 0; k < 3; ++k) {
      require_finite("PlaneWall velocity[" + std::to_string(k) + "]", velocity[k]);
    }
    if (mode_ == WallMode::servo) {
      throw InputError("breccia: PlaneWall::set_velocity on a servo-controlled wall: its velocity is set by the servo");
    }
    mode_ = velocity.isZero(0.0) && mode_ == WallMode::fixed ? WallMode::fixed : WallMode::velocity;
    velocity_ = velocity;
  }
  void set_target_stress(double stress) {
    if (mode_ != WallMode::servo) {
      throw InputError("breccia: PlaneWall::set_target_stress on a wall that is not servo-controlled");
    }
    require_non_negative("ServoControl.target_stress", stress);
    servo_.target_stress = stress;
  }

  // Called by the Simulation in every step.
  void begin_force_sum() noexcept {
    force_.setZero();
    stiffness_ = 0.0;
    contact_count_ = 0;
  }
  /// Adds `count` contacts' forces on the wall and normal stiffnesses, summed by the caller.
  void add_contacts(const Vec3& force_on_wall, double normal_stiffness, std::size_t count) noexcept {
    force_ += force_on_wall;
    stiffness_ += normal_stiffness;
    contact_count_ += count;
  }
  /// Sets a servo wall's velocity from the forces just summed.
  void update_servo(double dt) noexcept {
    if (mode_ != WallMode::servo) {
      return;
    }
    const double error = servo_.target_stress - normal_stress();
    double speed = 0.0;
    if (stiffness_ > 0.0) {
      speed = servo_.relaxation * servo_.area * error / (stiffness_ * dt);
    } else if (error > 0.0) {
      speed = servo_.max_speed;
    }
    speed = std::clamp(speed, -servo_.max_speed, servo_.max_speed);
    velocity_ = speed * normal_;
  }
  void advance(double dt) noexcept { point_ += velocity_ * dt; }

  /// Every field, for checkpoints (core/archive.hpp).
  template <class Archive, class Self>
  static void fields(Archive& a, Self& s) {
    a(s.point_, s.initial_point_, s.normal_, s.velocity_, s.material_, s.mode_, s.servo_, s.force_, s.stiffness_,
      s.contact_count_);
  }
  /// A wall to read a checkpoint into.
  PlaneWall() = default;

 private:
  PlaneWall(const Vec3& point, const Vec3& normal, MaterialIndex material, WallMode mode)
      : point_(point), initial_point_(point), material_(material), mode_(mode) {
    for (int k = 0; k < 3; ++k) {
      require_finite("PlaneWall point[" + std::to_string(k) + "]", point[k]);
      require_finite("PlaneWall normal[" + std::to_string(k) + "]", normal[k]);
    }
    const double length = normal.norm();
    require_positive("PlaneWall normal length", length);
    normal_ = normal / length;
  }

  Vec3 point_;
  Vec3 initial_point_;
  Vec3 normal_ = Vec3::UnitZ();
  Vec3 velocity_ = Vec3::Zero();
  MaterialIndex material_ = 0;
  WallMode mode_ = WallMode::fixed;
  ServoControl servo_{};
  Vec3 force_ = Vec3::Zero();
  double stiffness_ = 0.0;
  std::uint32_t contact_count_ = 0;
};

}  // namespace breccia

#endif  // BRECCIA_CORE_WALL_HPP
