#ifndef BRECCIA_LAB_CONFINEMENT_HPP
#define BRECCIA_LAB_CONFINEMENT_HPP

/// A slab's edges held at target normal stresses (sigma_x on the two walls normal to x, sigma_y on those
/// normal to y; compression positive): four frictionless moving walls, each driven along its normal by a
/// first-order controller on the stress it carries. Every `control_steps` steps each wall takes the mean
/// of its stress over them, sigma, and moves at
///   v = (sigma_target - sigma) L / (E tau),  |v| <= max_speed,
/// L the slab's half-width across the wall, E the rock's Young's modulus: a slab of modulus E whose
/// edges move at v strains at v / L, so its stress approaches the target as exp(-t / tau). tau should
/// exceed a few P-wave transits of the half-width (the stress must reach the far edge within one
/// correction); the hydraulic-fracturing example takes four.
///
/// With an integral time tau_i (integral_time > 0) the controller is proportional-integral while
/// watched (from watch() on):
///   v = (e + I / tau_i) L / (E tau),  e = sigma_target - sigma,  I = integral of e over time,
/// which removes the proportional controller's lag behind a load that grows at a steady rate (the
/// borehole's pressurisation pushes the edges out: a proportional controller stays behind by that rate
/// times tau). For the slab's first-order response the closed loop is I'' + I' / tau + I / (tau tau_i) =
/// -dsigma_load/dt, critically damped at tau_i = 4 tau (the hydraulic-fracturing example's choice): a
/// load growing at rate r from t = 0 departs by r t exp(-t / 2 tau), at most 0.74 r tau at t = 2 tau,
/// and then returns to the target. The integral is held while a wall's speed is at max_speed (no wind-up).
///
/// A thin slab's PlaneWall::servo (a wall's own gain on its contact stiffness) corrects on every step
/// from the stress of its first particle layer, faster than the stress can cross the slab, and rings;
/// this controller acts on the whole slab's response instead.
///
/// excursion() is the largest relative departure of a wall's interval mean from its target since
/// watch() (the confinement's hold: within 5 % under a quasi-static load), departure() the same in Pa.

#include "breccia/core/error.hpp"
#include "breccia/core/material.hpp"
#include "breccia/core/types.hpp"
#include "breccia/core/wall.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>

namespace breccia::lab {

struct ConfinementParameters {
  double sigma_x = 0.0;        ///< Pa, compression positive, >= 0
  double sigma_y = 0.0;        ///< Pa, compression positive, >= 0
  double width = 0.0;          ///< m, along x (the walls start at x = +-width / 2 round centre_x), > 0
  double height = 0.0;         ///< m, along y, > 0
  double thickness = 0.0;      ///< m, the slab's (a wall's area is its length times this), > 0
  double centre_x = 0.0;       ///< m
  double centre_y = 0.0;       ///< m
  double youngs_modulus = 0.0; ///< E of the rock (Pa), > 0
  double time_constant = 0.0;  ///< tau (s), > 0
  double max_speed = 0.5;      ///< m/s, > 0
  double integral_time = 0.0;  ///< tau_i (s) of the integral term while watched, >= 0; 0: proportional only
  std::uint64_t control_steps = 1;  ///< steps between corrections, >= 1

  void validate() const {
    require_non_negative("ConfinementParameters.sigma_x", sigma_x);
    require_non_negative("ConfinementParameters.sigma_y", sigma_y);
    require_finite("ConfinementParameters.sigma_x", sigma_x);
    require_finite("ConfinementParameters.sigma_y", sigma_y);
    require_positive("ConfinementParameters.width", width);
    require_positive("ConfinementParameters.height", height);
    require_positive("ConfinementParameters.thickness", thickness);
    require_finite("ConfinementParameters.centre_x", centre_x);
    require_finite("ConfinementParameters.centre_y", centre_y);
    require_positive("ConfinementParameters.youngs_modulus", youngs_modulus);
    require_positive("ConfinementParameters.time_constant", time_constant);
    require_positive("ConfinementParameters.max_speed", max_speed);
    require_non_negative("ConfinementParameters.integral_time", integral_time);
    require_finite("ConfinementParameters.integral_time", integral_time);
    if (control_steps < 1) {
      throw InputError("breccia: ConfinementParameters.control_steps = 0 must be at least 1");
    }
  }
};

template <class Sim>
class EdgeConfinement {
 public:
  EdgeConfinement() = default;
  /// Adds the four walls to sim, at the slab's edges, at rest.
  EdgeConfinement(Sim& sim, const ConfinementParameters& p, MaterialIndex wall_material) : p_(p) {
    p_.validate();
    const double half[2] = {p_.width / 2, p_.height / 2};
    const double centre[2] = {p_.centre_x, p_.centre_y};
    for (int axis = 0; axis < 2; ++axis) {
      for (const double side : {-1.0, 1.0}) {
        Edge e;
        Vec3 at = Vec3::Zero();
        at[axis] = centre[axis] + side * half[axis];
        e.wall = sim.add_wall(PlaneWall::moving(at, -side * Vec3::Unit(axis), wall_material, Vec3::Zero()));
        e.target = axis == 0 ? p_.sigma_x : p_.sigma_y;
        e.area = (axis == 0 ? p_.height : p_.width) * p_.thickness;
        e.half_width = half[axis];
        edges_[static_cast<std::size_t>(2 * axis + (side > 0 ? 1 : 0))] = e;
      }
    }
  }

  [[nodiscard]] const ConfinementParameters& parameters() const noexcept { return p_; }
  /// Steps between corrections (for a controller made before the time step was chosen), >= 1.
  void set_control_steps(std::uint64_t steps) {
    if (steps < 1) {
      throw InputError("breccia: EdgeConfinement::set_control_steps: steps = 0 must be at least 1");
    }
    p_.control_steps = steps;
  }

  /// Call after every step: adds the walls' stresses now to the interval's sums and, every
  /// control_steps calls, sets the walls' speeds from the interval's means. Returns whether it did.
  bool after_step(Sim& sim) {
    for (Edge& e : edges_) {
      e.sum += sim.walls()[e.wall].normal_force() / e.area;
    }
    if (++since_ < p_.control_steps) {
      return false;
    }
    const double interval = static_cast<double>(since_) * sim.timestep();
    const bool integrating = watching_ && p_.integral_time > 0.0;
    for (Edge& e : edges_) {
      e.mean = e.sum / static_cast<double>(since_);
      e.sum = 0.0;
      const double error = e.target - e.mean;
      const double gain = e.half_width / (p_.youngs_modulus * p_.time_constant);
      double command = error;
      if (integrating) {
        const double integral = e.integral + error * interval;
        if (std::abs((error + integral / p_.integral_time) * gain) < p_.max_speed) {
          e.integral = integral;  // held while the wall runs at its limit
        }
        command += e.integral / p_.integral_time;
      }
      const double speed = std::clamp(command * gain, -p_.max_speed, p_.max_speed);
      PlaneWall& w = sim.walls()[e.wall];
      w.set_velocity(speed * w.normal());
      if (watching_) {
        departure_ = std::max(departure_, std::abs(e.mean - e.target));
        if (e.target > 0.0) {
          excursion_ = std::max(excursion_, std::abs(e.mean - e.target) / e.target);
        }
      }
    }
    since_ = 0;
    return true;
  }

  /// tau_i of the integral term (s, >= 0; 0: proportional only), for a controller made before it was chosen.
  void set_integral_time(double integral_time) {
    require_non_negative("EdgeConfinement::set_integral_time: integral_time", integral_time);
    require_finite("EdgeConfinement::set_integral_time: integral_time", integral_time);
    p_.integral_time = integral_time;
  }

  /// The mean stress of the two walls normal to axis (0: x, 1: y) over the last interval (Pa).
  [[nodiscard]] double stress(int axis) const {
    if (axis != 0 && axis != 1) {
      throw InputError("breccia: EdgeConfinement::stress: axis = " + std::to_string(axis) + " must be 0 (x) or 1 (y)");
    }
    return 0.5 * (edges_[static_cast<std::size_t>(2 * axis)].mean + edges_[static_cast<std::size_t>(2 * axis + 1)].mean);
  }
  /// The simulation's index of wall k: 0, 1 normal to x (at -x, +x), 2, 3 normal to y.
  [[nodiscard]] std::size_t wall(std::size_t k) const { return edges_.at(k).wall; }

  /// From now on excursion() and departure() record the walls' largest departure from their targets, and
  /// the integral term (integral_time > 0) acts, from zero.
  void watch() noexcept {
    watching_ = true;
    excursion_ = 0.0;
    departure_ = 0.0;
    for (Edge& e : edges_) {
      e.integral = 0.0;
    }
  }
  /// The largest |sigma - target| / target of a wall with a target above 0, since watch().
  [[nodiscard]] double excursion() const noexcept { return excursion_; }
  /// The largest |sigma - target| of any wall since watch() (Pa).
  [[nodiscard]] double departure() const noexcept { return departure_; }

  template <class Archive, class Self>
  static void fields(Archive& a, Self& s) {
    a(s.edges_, s.since_, s.watching_, s.excursion_, s.departure_);
  }

 private:
  struct Edge {
    std::size_t wall = 0;
    double target = 0.0, area = 0.0, half_width = 0.0;
    double sum = 0.0, mean = 0.0;  ///< stress summed over this interval; mean over the last
    double integral = 0.0;         ///< of target - mean over time while integrating (Pa s)
    template <class Archive, class Self>
    static void fields(Archive& a, Self& s) {
      a(s.wall, s.target, s.area, s.half_width, s.sum, s.mean, s.integral);
    }
  };
  ConfinementParameters p_;
  std::array<Edge, 4> edges_{};
  std::uint64_t since_ = 0;
  bool watching_ = false;
  double excursion_ = 0.0, departure_ = 0.0;
};

}  // namespace breccia::lab

#endif  // BRECCIA_LAB_CONFINEMENT_HPP
