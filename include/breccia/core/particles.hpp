#ifndef BRECCIA_CORE_PARTICLES_HPP
#define BRECCIA_CORE_PARTICLES_HPP

/// Structure-of-arrays storage of spherical particles with six degrees of freedom.
///
/// Each field is its own contiguous array, so a kernel reads only what it needs. Mass and moment of
/// inertia follow from radius and material density (m = 4/3 pi rho R^3, I = 2/5 m R^2) unless set
/// explicitly (mass scaling). Structural changes (adding particles, changing radii, reordering) bump
/// structure_version() so that a Simulation knows to rebuild what depends on them; shape_version()
/// counts only the changes that alter forces (particles added, radii or masses changed), not reorders.

#include "breccia/core/error.hpp"
#include "breccia/core/material.hpp"
#include "breccia/core/types.hpp"

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace breccia {

/// How a particle moves.
enum class Motion : std::uint8_t {
  free = 0,        ///< integrated from forces and torques
  fixed = 1,       ///< never moves; its velocities stay zero, forces on it are still summed (reactions)
  prescribed = 2,  ///< moves with the velocity and angular velocity the caller sets; forces do not act on it
  pinned = 3,      ///< its centre never moves, it turns freely under the torques (a pin support)
};

/// What a new particle needs. Positions in m, velocities in m/s, angular velocities in rad/s.
struct ParticleInit {
  Vec3 position = Vec3::Zero();
  double radius = 0.0;
  MaterialIndex material = 0;
  Vec3 velocity = Vec3::Zero();
  Vec3 angular_velocity = Vec3::Zero();
  Motion motion = Motion::free;
};

class ParticleStore {
 public:
  ParticleStore() = default;

  [[nodiscard]] std::size_t size() const noexcept { return id_.size(); }
  [[nodiscard]] bool empty() const noexcept { return id_.empty(); }

  /// Makes room for `count` particles in all, so that adding them one by one does not leave the arrays
  /// with up to twice the memory they need (growth by doubling).
  void reserve(std::size_t count) {
    id_.reserve(count);
    position_.reserve(count);
    velocity_.reserve(count);
    angular_velocity_.reserve(count);
    orientation_.reserve(count);
    force_.reserve(count);
    torque_.reserve(count);
    rolling_resistance_.reserve(count);
    radius_.reserve(count);
    mass_.reserve(count);
    inertia_.reserve(count);
    material_.reserve(count);
    motion_.reserve(count);
  }

  /// Adds a particle of the given material and returns its storage index. Throws InputError for a
  /// non-positive or non-finite radius, non-finite kinematics or an unknown material.
  std::size_t add(const ParticleInit& init, const MaterialTable& materials) {
    const std::string who = "particle " + std::to_string(next_id_);
    require_positive(who + " radius", init.radius);
    for (int k = 0; k < 3; ++k) {
      require_finite(who + " position[" + std::to_string(k) + "]", init.position[k]);
      require_finite(who + " velocity[" + std::to_string(k) + "]", init.velocity[k]);
      require_finite(who + " angular_velocity[" + std::to_string(k) + "]", init.angular_velocity[k]);
    }
    materials.check_index(who + " material", init.material);
    const double mass = materials[init.material].density * 4.0 / 3.0 * pi * init.radius * init.radius * init.radius;
    id_.push_back(next_id_++);
    position_.push_back(init.position);
    velocity_.push_back(init.velocity);
    angular_velocity_.push_back(init.angular_velocity);
    orientation_.push_back(Quaternion::Identity());
    force_.push_back(Vec3::Zero());
    torque_.push_back(Vec3::Zero());
    rolling_resistance_.push_back(0.0);
    radius_.push_back(init.radius);
    mass_.push_back(mass);
    inertia_.push_back(0.4 * mass * init.radius * init.radius);
    material_.push_back(init.material);
    motion_.push_back(init.motion);
    ++structure_version_;
    ++shape_version_;
    return size() - 1;
  }

  /// Changes a radius and rescales mass and inertia with the material's density.
  void set_radius(std::size_t index, double radius, const MaterialTable& materials) {
    check_index("set_radius", index);
    require_positive("particle " + std::to_string(id_[index]) + " radius", radius);
    radius_[index] = radius;
    const double mass = materials[material_[index]].density * 4.0 / 3.0 * pi * radius * radius * radius;
    mass_[index] = mass;
    inertia_[index] = 0.4 * mass * radius * radius;
    ++structure_version_;
    ++shape_version_;
  }

  /// Overrides the mass (mass scaling). The moment of inertia is not changed.
  void set_mass(std::size_t index, double mass) {
    check_index("set_mass", index);
    require_positive("particle " + std::to_string(id_[index]) + " mass", mass);
    mass_[index] = mass;
    ++shape_version_;
  }
  /// Overrides the moment of inertia about the centre (a sphere's is 2/5 m R^2).
  void set_inertia(std::size_t index, double inertia) {
    check_index("set_inertia", index);
    require_positive("particle " + std::to_string(id_[index]) + " moment of inertia", inertia);
    inertia_[index] = inertia;
    ++shape_version_;
  }
  /// How the particle at storage index `index` moves (Simulation::set_motion takes an id).
  void set_motion(std::size_t index, Motion motion) {
    check_index("set_motion", index);
    motion_[index] = motion;
  }

  /// Reorders storage so that new index k holds the particle that was at order[k]. order must be a
  /// permutation of 0..size()-1. Ids travel with their particles.
  void permute(std::span<const std::size_t> order) {
    if (order.size() != size()) {
      throw InputError("breccia: ParticleStore::permute: order has " + std::to_string(order.size()) +
                       " entries, expected " + std::to_string(size()));
    }
    std::vector<char> seen(size(), 0);
    for (const std::size_t k : order) {
      if (k >= size() || seen[k] != 0) {
        throw InputError("breccia: ParticleStore::permute: order is not a permutation of 0.." +
                         std::to_string(size() - 1));
      }
      seen[k] = 1;
    }
    apply_order(id_, order);
    apply_order(position_, order);
    apply_order(velocity_, order);
    apply_order(angular_velocity_, order);
    apply_order(orientation_, order);
    apply_order(force_, order);
    apply_order(torque_, order);
    apply_order(rolling_resistance_, order);
    apply_order(radius_, order);
    apply_order(mass_, order);
    apply_order(inertia_, order);
    apply_order(material_, order);
    apply_order(motion_, order);
    ++structure_version_;
  }

  // State the caller may change between steps.
  [[nodiscard]] std::span<Vec3> position() noexcept { return position_; }
  [[nodiscard]] std::span<Vec3> velocity() noexcept { return velocity_; }
  [[nodiscard]] std::span<Vec3> angular_velocity() noexcept { return angular_velocity_; }
  [[nodiscard]] std::span<Quaternion> orientation() noexcept { return orientation_; }
  /// Force and torque summed in the last force evaluation (N, N m).
  [[nodiscard]] std::span<Vec3> force() noexcept { return force_; }
  [[nodiscard]] std::span<Vec3> torque() noexcept { return torque_; }
  /// Magnitude of the rolling-resistance torque opposing each particle's spin (N m); the integrator
  /// applies it with a limiter so that it can stop a spin but never reverse it.
  [[nodiscard]] std::span<double> rolling_resistance() noexcept { return rolling_resistance_; }

  [[nodiscard]] std::span<const Vec3> position() const noexcept { return position_; }
  [[nodiscard]] std::span<const Vec3> velocity() const noexcept { return velocity_; }
  [[nodiscard]] std::span<const Vec3> angular_velocity() const noexcept { return angular_velocity_; }
  [[nodiscard]] std::span<const Quaternion> orientation() const noexcept { return orientation_; }
  [[nodiscard]] std::span<const Vec3> force() const noexcept { return force_; }
  [[nodiscard]] std::span<const Vec3> torque() const noexcept { return torque_; }
  [[nodiscard]] std::span<const double> rolling_resistance() const noexcept { return rolling_resistance_; }

  // Properties changed only through the setters above.
  [[nodiscard]] std::span<const ParticleId> id() const noexcept { return id_; }
  [[nodiscard]] std::span<const double> radius() const noexcept { return radius_; }
  [[nodiscard]] std::span<const double> mass() const noexcept { return mass_; }
  [[nodiscard]] std::span<const double> inertia() const noexcept { return inertia_; }
  [[nodiscard]] std::span<const MaterialIndex> material() const noexcept { return material_; }
  [[nodiscard]] std::span<const Motion> motion() const noexcept { return motion_; }

  /// Storage index of the particle with this id, or size() if there is none. O(n).
  [[nodiscard]] std::size_t find(ParticleId id) const noexcept {
    for (std::size_t k = 0; k < id_.size(); ++k) {
      if (id_[k] == id) {
        return k;
      }
    }
    return size();
  }

  /// Storage index of every id, as a table indexed by id (ids not present map to ~0). O(n).
  [[nodiscard]] std::vector<std::uint32_t> index_by_id() const {
    ParticleId largest = 0;
    for (const ParticleId value : id_) {
      largest = std::max(largest, value);
    }
    std::vector<std::uint32_t> index_of(id_.empty() ? 0 : static_cast<std::size_t>(largest) + 1, ~std::uint32_t{0});
    for (std::size_t a = 0; a < id_.size(); ++a) {
      index_of[id_[a]] = static_cast<std::uint32_t>(a);
    }
    return index_of;
  }

  /// The id the next particle added will get (ids are 0, 1, 2 ... in the order particles are added).
  [[nodiscard]] ParticleId next_id() const noexcept { return next_id_; }

  /// Incremented by every change of particle count, radius, mass or order.
  [[nodiscard]] std::uint64_t structure_version() const noexcept { return structure_version_; }
  /// Incremented by changes of particle count, radius, mass or inertia (not by reordering).
  [[nodiscard]] std::uint64_t shape_version() const noexcept { return shape_version_; }

  /// Every array and counter, for checkpoints (core/archive.hpp).
  template <class Archive, class Self>
  static void fields(Archive& a, Self& s) {
    a(s.id_, s.position_, s.velocity_, s.angular_velocity_, s.orientation_, s.force_, s.torque_, s.rolling_resistance_,
      s.radius_, s.mass_, s.inertia_, s.material_, s.motion_, s.next_id_, s.structure_version_, s.shape_version_);
  }

 private:
  /// Throws InputError unless index is a storage index of this store.
  void check_index(std::string_view what, std::size_t index) const {
    if (index >= size()) {
      throw InputError("breccia: ParticleStore::" + std::string(what) + ": storage index = " + std::to_string(index) +
                       " is outside the allowed range [0, " + std::to_string(size()) +
                       ") (find(id) gives an id's index)");
    }
  }

  template <class T>
  static void apply_order(std::vector<T>& values, std::span<const std::size_t> order) {
    std::vector<T> reordered;
    reordered.reserve(values.size());
    for (const std::size_t k : order) {
      reordered.push_back(values[k]);
    }
    values = std::move(reordered);
  }

  std::vector<ParticleId> id_;
  std::vector<Vec3> position_;
  std::vector<Vec3> velocity_;
  std::vector<Vec3> angular_velocity_;
  std::vector<Quaternion> orientation_;
  std::vector<Vec3> force_;
  std::vector<Vec3> torque_;
  std::vector<double> rolling_resistance_;
  std::vector<double> radius_;
  std::vector<double> mass_;
  std::vector<double> inertia_;
  std::vector<MaterialIndex> material_;
  std::vector<Motion> motion_;
  ParticleId next_id_ = 0;
  std::uint64_t structure_version_ = 0;
  std::uint64_t shape_version_ = 0;
};

}  // namespace breccia

#endif  // BRECCIA_CORE_PARTICLES_HPP
