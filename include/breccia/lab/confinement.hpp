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
///
/// Flat jacks (hold = EdgeHold::jacks) prescribe the edges' stress instead of their position, as the
/// hydraulic flat jacks of a true-triaxial frame do: no walls; each edge face (its length times the
/// slab's thickness, from `bottom`) is cut into patches of about `patch` x `patch`, and the particle
/// first met by a ray through a patch's centre, coming in along the edge's inward normal, carries the
/// patch's area times the target stress along that normal (the patches whose rays pass through pores
/// are shared by all the edge's particles in proportion to their patches), so each edge's loads add up
/// to sigma_target times its area, exactly. The loads grow linearly from zero over `ramp_time` from
/// the controller's construction (set at each correction, every control_steps steps) and are then held; they follow the rock as it moves, so a stress wave
/// or a fracture that reaches an edge does not change what the edge carries (walls reflect it, and carry
/// several times their targets while a fracture runs). What the slab carries across any line follows
/// from equilibrium (tests/test_borehole.cpp reads it on the midlines). A jack lets go of a particle that
/// has lost all its bonds (a grain come off the slab), and its edge's other jacks take its area (let_go
/// below). stress() is then the jacks' own,
/// and excursion() their departure from the targets (zero once the ramp is over). The slab's rigid
/// motion is not restrained: the jacks balance each other while the load is symmetric.

#include "breccia/core/error.hpp"
#include "breccia/core/material.hpp"
#include "breccia/core/types.hpp"
#include "breccia/core/wall.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <map>
#include <string>
#include <vector>

namespace breccia::lab {

/// How EdgeConfinement holds the edges: moving walls under a stress controller, or flat jacks (loads).
enum class EdgeHold { walls, jacks };

struct ConfinementParameters {
  double sigma_x = 0.0;        ///< Pa, compression positive, >= 0
  double sigma_y = 0.0;        ///< Pa, compression positive, >= 0
  double width = 0.0;          ///< m, along x (the walls start at x = +-width / 2 round centre_x), > 0
  double height = 0.0;         ///< m, along y, > 0
  double thickness = 0.0;      ///< m, the slab's (a wall's area is its length times this), > 0
  double centre_x = 0.0;       ///< m
  double centre_y = 0.0;       ///< m
  double youngs_modulus = 0.0; ///< E of the rock (Pa), > 0 (walls)
  double time_constant = 0.0;  ///< tau (s), > 0 (walls)
  double max_speed = 0.5;      ///< m/s, > 0 (walls)
  double integral_time = 0.0;  ///< tau_i (s) of the integral term while watched, >= 0; 0: proportional only
  std::uint64_t control_steps = 1;  ///< steps between corrections, >= 1
  EdgeHold hold = EdgeHold::walls;  ///< walls (the controller above) or flat jacks (loads on the edges' particles)
  double ramp_time = 0.0;  ///< jacks: the loads grow from zero over this time (s), >= 0; 0: at once
  double bottom = 0.0;     ///< jacks: z of the slab's lower face (m); the faces span [bottom, bottom + thickness]
  double patch = 1e-3;     ///< jacks: the side of an edge face's patches (m), > 0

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
    if (hold == EdgeHold::walls) {  // the walls' controller; jacks need none of these
      require_positive("ConfinementParameters.youngs_modulus", youngs_modulus);
      require_positive("ConfinementParameters.time_constant", time_constant);
      require_positive("ConfinementParameters.max_speed", max_speed);
    }
    require_non_negative("ConfinementParameters.integral_time", integral_time);
    require_finite("ConfinementParameters.integral_time", integral_time);
    if (control_steps < 1) {
      throw InputError("breccia: ConfinementParameters.control_steps = 0 must be at least 1");
    }
    if (hold != EdgeHold::walls && hold != EdgeHold::jacks) {
      throw InputError("breccia: ConfinementParameters.hold = " + std::to_string(static_cast<int>(hold)) +
                       " is neither EdgeHold::walls nor EdgeHold::jacks");
    }
    require_non_negative("ConfinementParameters.ramp_time", ramp_time);
    require_finite("ConfinementParameters.ramp_time", ramp_time);
    require_finite("ConfinementParameters.bottom", bottom);
    require_positive("ConfinementParameters.patch", patch);
  }
};

template <class Sim>
class EdgeConfinement {
 public:
  EdgeConfinement() = default;
  /// Adds the four walls to sim, at the slab's edges, at rest; or, for jacks, the loads on the particles
  /// that line the edges (at zero; the ramp begins at sim's present time). Jacks throw InputError where
  /// an edge has no particle within three of the largest radii of it.
  EdgeConfinement(Sim& sim, const ConfinementParameters& p, MaterialIndex wall_material) : p_(p) {
    p_.validate();
    const double half[2] = {p_.width / 2, p_.height / 2};
    const double centre[2] = {p_.centre_x, p_.centre_y};
    ramp_start_ = sim.time();
    std::array<std::map<std::size_t, double>, 4> carried;  // jacks: each edge's area by particle (storage index)
    for (int axis = 0; axis < 2; ++axis) {
      for (const double side : {-1.0, 1.0}) {
        Edge e;
        Vec3 at = Vec3::Zero();
        at[axis] = centre[axis] + side * half[axis];
        e.inward = -side * Vec3::Unit(axis);
        if (p_.hold == EdgeHold::walls) {
          e.wall = sim.add_wall(PlaneWall::moving(at, e.inward, wall_material, Vec3::Zero()));
        }
        e.target = axis == 0 ? p_.sigma_x : p_.sigma_y;
        e.area = (axis == 0 ? p_.height : p_.width) * p_.thickness;
        e.half_width = half[axis];
        if (p_.hold == EdgeHold::jacks) {
          carried[static_cast<std::size_t>(2 * axis + (side > 0 ? 1 : 0))] =
              jack_areas(sim, axis, side, at[axis], centre[1 - axis], half[1 - axis]);
        }
        edges_[static_cast<std::size_t>(2 * axis + (side > 0 ? 1 : 0))] = e;
      }
    }
    ramping_ = p_.hold == EdgeHold::jacks && p_.ramp_time > 0.0;
    if (p_.hold == EdgeHold::jacks) {  // every edge found its particles: the loads go on
      const auto id = sim.particles().id();
      for (std::size_t k = 0; k < 4; ++k) {
        for (const auto& [a, area] : carried[k]) {
          edges_[k].jacks.push_back({sim.add_load({.id = id[a]}), area, area, false});
        }
      }
      if constexpr (requires { sim.breaks(); sim.bonds(); }) {
        std::map<ParticleId, bool> bonded = held_by_bonds(sim);
        for (Edge& e : edges_) {
          for (Jack& j : e.jacks) {
            j.bonded = bonded[sim.loads()[j.load].id];
          }
        }
        breaks_seen_ = sim.breaks().size();
      }
      press(sim);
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

  /// Call after every step: adds the walls' (or the jacks') stresses now to the interval's sums and, every
  /// control_steps calls, sets the walls' speeds from the interval's means (jacks: moves their ramp on).
  /// Returns whether it did.
  bool after_step(Sim& sim) {
    const bool jacks = p_.hold == EdgeHold::jacks;
    for (Edge& e : edges_) {
      e.sum += jacks ? applied(sim, e) : sim.walls()[e.wall].normal_force() / e.area;
    }
    if (++since_ < p_.control_steps) {
      return false;
    }
    const double interval = static_cast<double>(since_) * sim.timestep();
    const bool released = jacks && let_go(sim);  // also while the loads ramp up
    if (jacks && (ramping_ || released)) {  // in steps of one interval (a load changed makes the forces new)
      ramping_ = ramp(sim) < 1.0;
      press(sim);
    }
    const bool integrating = !jacks && watching_ && p_.integral_time > 0.0;
    for (Edge& e : edges_) {
      e.mean = e.sum / static_cast<double>(since_);
      e.sum = 0.0;
      if (!jacks) {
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
      }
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
  /// The simulation's index of wall k: 0, 1 normal to x (at -x, +x), 2, 3 normal to y. Jacks have no
  /// walls: InputError.
  [[nodiscard]] std::size_t wall(std::size_t k) const {
    if (p_.hold == EdgeHold::jacks) {
      throw InputError("breccia: EdgeConfinement::wall: the edges are held by jacks, which have no walls");
    }
    return edges_.at(k).wall;
  }
  /// Jacks: the loads of edge k (the simulation's load indices) and the area each carries (m^2); the areas
  /// of an edge add up to its length times the slab's thickness. Empty for walls.
  struct Jack {
    std::size_t load = 0;  ///< the simulation's load
    double area = 0.0;     ///< m^2 now (0 once its particle has lost all its bonds)
    double share = 0.0;    ///< m^2 at the start: its patches' area
    bool bonded = false;   ///< its particle had an intact bond when the jacks were made (only such let go)
    template <class Archive, class Self>
    static void fields(Archive& a, Self& s) {
      a(s.load, s.area, s.share, s.bonded);
    }
  };
  /// Jacks: how many have let go of their particles (each lost all its bonds), all edges together.
  [[nodiscard]] std::size_t released() const noexcept { return released_; }
  [[nodiscard]] const std::vector<Jack>& jacks(std::size_t k) const { return edges_.at(k).jacks; }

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
    a(s.edges_, s.since_, s.watching_, s.excursion_, s.departure_, s.ramp_start_, s.ramping_, s.breaks_seen_,
      s.released_);
  }

 private:
  struct Edge {
    std::size_t wall = 0;
    Vec3 inward = Vec3::Zero();  ///< the edge's inward normal
    double target = 0.0, area = 0.0, half_width = 0.0;
    double sum = 0.0, mean = 0.0;  ///< stress summed over this interval; mean over the last
    double integral = 0.0;         ///< of target - mean over time while integrating (Pa s)
    std::vector<Jack> jacks;       ///< jacks: the loads on the edge's particles
    template <class Archive, class Self>
    static void fields(Archive& a, Self& s) {
      a(s.wall, s.inward, s.target, s.area, s.half_width, s.sum, s.mean, s.integral, s.jacks);
    }
  };

  /// Whether jacks let go since the last call: a jack whose particle has lost all its bonds (a grain
  /// that has come off the slab: a jack cannot push it along) carries nothing from then on, and its
  /// edge's other jacks take its area in proportion to their own patches, so the edge still carries
  /// sigma_target times its area. Looked at only when bonds broke.
  bool let_go(const Sim& sim) {
    if constexpr (requires { sim.breaks(); sim.bonds(); }) {
      if (sim.breaks().size() == breaks_seen_) {
        return false;
      }
      breaks_seen_ = sim.breaks().size();
      std::map<ParticleId, bool> bonded = held_by_bonds(sim);
      bool changed = false;
      for (Edge& e : edges_) {
        double held = 0.0;
        for (Jack& j : e.jacks) {
          if (j.bonded && j.area > 0.0 && !bonded[sim.loads()[j.load].id]) {
            j.area = 0.0;
            ++released_;
            changed = true;
          }
          held += j.area > 0.0 ? j.share : 0.0;
        }
        if (held > 0.0) {
          for (Jack& j : e.jacks) {
            j.area = j.area > 0.0 ? j.share * e.area / held : 0.0;
          }
        }
      }
      return changed;
    } else {
      return false;
    }
  }

  /// The jacks' particles (by id): whether an intact bond holds each.
  [[nodiscard]] std::map<ParticleId, bool> held_by_bonds(const Sim& sim) const {
    std::map<ParticleId, bool> bonded;
    for (const Edge& e : edges_) {
      for (const Jack& j : e.jacks) {
        bonded[sim.loads()[j.load].id] = false;
      }
    }
    for (const auto& b : sim.bonds()) {
      if (b.intact) {
        for (const ParticleId id : {b.id_i, b.id_j}) {
          if (const auto it = bonded.find(id); it != bonded.end()) {
            it->second = true;
          }
        }
      }
    }
    return bonded;
  }

  /// The jacks' share of their targets now: the ramp's.
  [[nodiscard]] double ramp(const Sim& sim) const {
    return p_.ramp_time > 0.0 ? std::clamp((sim.time() - ramp_start_) / p_.ramp_time, 0.0, 1.0) : 1.0;
  }
  void press(Sim& sim) const {
    const double fraction = ramp(sim);
    for (const Edge& e : edges_) {
      for (const Jack& j : e.jacks) {
        sim.set_load(j.load, fraction * e.target * j.area * e.inward);
      }
    }
  }
  /// What edge e's jacks apply now (Pa): their loads along the inward normal over the edge's area.
  [[nodiscard]] static double applied(const Sim& sim, const Edge& e) {
    double force = 0.0;
    for (const Jack& j : e.jacks) {
      force += sim.loads()[j.load].force.dot(e.inward);
    }
    return force / e.area;
  }

  /// The particles (storage indices) that carry the edge normal to `axis` on `side` (at coordinate `at`),
  /// spanning centre +- half along the other axis, with their areas: the first particle each patch's ray
  /// meets, coming in from outside.
  std::map<std::size_t, double> jack_areas(const Sim& sim, int axis, double side, double at, double centre,
                                           double half) const {
    const auto x = sim.particles().position();
    const auto r = sim.particles().radius();
    const int across = 1 - axis;
    double largest = 0.0;
    for (std::size_t a = 0; a < sim.particles().size(); ++a) {
      largest = std::max(largest, r[a]);
    }
    std::vector<std::size_t> near;  // within three of the largest radii inside the edge
    for (std::size_t a = 0; a < sim.particles().size(); ++a) {
      if (side * (at - x[a][axis]) < 3.0 * largest) {
        near.push_back(a);
      }
    }
    const int along = std::max(1, static_cast<int>(std::ceil(2.0 * half / p_.patch)));
    const int up = std::max(1, static_cast<int>(std::ceil(p_.thickness / p_.patch)));
    const double du = 2.0 * half / along, dz = p_.thickness / up, area = du * dz;
    const auto patches = static_cast<std::size_t>(along) * static_cast<std::size_t>(up);
    std::vector<std::size_t> hit_of(patches, near.size());
    for (int i = 0; i < along; ++i) {
      const double u = centre - half + du * (i + 0.5);
      for (int k = 0; k < up; ++k) {
        const double z = p_.bottom + dz * (k + 0.5);
        double first = std::numeric_limits<double>::infinity();
        std::size_t& hit = hit_of[static_cast<std::size_t>(i) * static_cast<std::size_t>(up) + static_cast<std::size_t>(k)];
        for (std::size_t m = 0; m < near.size(); ++m) {
          const Vec3& c = x[near[m]];
          const double off2 = (c[across] - u) * (c[across] - u) + (c.z() - z) * (c.z() - z), rr = r[near[m]] * r[near[m]];
          if (off2 < rr) {
            const double entry = side * (at - c[axis]) - std::sqrt(rr - off2);
            if (entry < first) {
              first = entry;
              hit = m;
            }
          }
        }
      }
    }
    // A patch whose ray meets no particle (a pore open to the edge) is shared by all the edge's particles
    // in proportion to what they carry: their patches' areas are scaled by the edge's area over the
    // patches met, so no grain beside a pore takes a pore's load alone.
    std::map<std::size_t, double> area_of;  // by particle, in storage order
    double met = 0.0;
    for (const std::size_t m : hit_of) {
      if (m != near.size()) {
        area_of[near[m]] += area;
        met += area;
      }
    }
    if (area_of.empty()) {
      throw InputError("breccia: EdgeConfinement: jacks: no particle lies within " +
                       detail::format_number(3.0 * largest) + " m of the edge at " + (axis == 0 ? "x" : "y") +
                       " = " + detail::format_number(at) + " m");
    }
    const double scale = 2.0 * half * p_.thickness / met;
    for (auto& [a, patch_area] : area_of) {
      patch_area *= scale;
    }
    return area_of;
  }

  ConfinementParameters p_;
  std::array<Edge, 4> edges_{};
  std::uint64_t since_ = 0;
  bool watching_ = false;
  double excursion_ = 0.0, departure_ = 0.0;
  double ramp_start_ = 0.0;  ///< jacks: when the ramp began (s)
  bool ramping_ = true;      ///< jacks: the loads have not yet reached their targets
  std::size_t breaks_seen_ = 0;  ///< jacks: the simulation's breaks when they were last looked at
  std::size_t released_ = 0;     ///< jacks that let go
};

}  // namespace breccia::lab

#endif  // BRECCIA_LAB_CONFINEMENT_HPP
