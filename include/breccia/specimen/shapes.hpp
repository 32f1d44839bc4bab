#ifndef BRECCIA_SPECIMEN_SHAPES_HPP
#define BRECCIA_SPECIMEN_SHAPES_HPP

/// The containers a specimen is packed in: a box (the study's slab is a thin box), a box with upright
/// holes through it (a slab packed round its boreholes) and an upright cylinder (the UCS specimen; a
/// short one is the Brazilian disc). Each tells the packer its volume, its
/// bounding box, a uniform random point inside it, and by how much a sphere pokes through its walls.

#include "breccia/core/error.hpp"
#include "breccia/core/types.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <numbers>
#include <random>
#include <string>
#include <utility>
#include <vector>

namespace breccia::specimen {

/// The box lo <= x <= hi (m).
class Box {
 public:
  Box(const Vec3& lo, const Vec3& hi) : lo_(lo), hi_(hi) {
    for (int k = 0; k < 3; ++k) {
      require_finite("Box lo[" + std::to_string(k) + "]", lo[k]);
      require_positive("Box size along axis " + std::to_string(k) + " (hi - lo)", hi[k] - lo[k]);
    }
  }
  [[nodiscard]] double volume() const noexcept { return (hi_ - lo_).prod(); }
  [[nodiscard]] const Vec3& lower() const noexcept { return lo_; }
  [[nodiscard]] const Vec3& upper() const noexcept { return hi_; }
  /// The smallest extent: a sphere wider than this cannot fit.
  [[nodiscard]] double narrowest() const noexcept { return (hi_ - lo_).minCoeff(); }

  template <class Rng>
  [[nodiscard]] Vec3 sample(Rng& rng) const {
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    Vec3 x;
    for (int k = 0; k < 3; ++k) {
      x[k] = lo_[k] + (hi_[k] - lo_[k]) * unit(rng);
    }
    return x;
  }

  /// Calls touch(overlap, inward unit normal) for each face the sphere (x, r) pokes through.
  template <class Touch>
  void walls(const Vec3& x, double r, Touch&& touch) const {
    for (int k = 0; k < 3; ++k) {
      const double below = r - (x[k] - lo_[k]);
      if (below > 0.0) {
        touch(below, Vec3::Unit(k));
      }
      const double above = r - (hi_[k] - x[k]);
      if (above > 0.0) {
        touch(above, -Vec3::Unit(k));
      }
    }
  }

 private:
  Vec3 lo_;
  Vec3 hi_;
};

/// The upright cylinder with its axis along z through (centre.x, centre.y), radius `radius`, from
/// z = centre.z to centre.z + height (m).
class Cylinder {
 public:
  Cylinder(const Vec3& base_centre, double radius, double height)
      : base_(base_centre), radius_(radius), height_(height) {
    for (int k = 0; k < 3; ++k) {
      require_finite("Cylinder base_centre[" + std::to_string(k) + "]", base_centre[k]);
    }
    require_positive("Cylinder radius", radius);
    require_positive("Cylinder height", height);
  }
  [[nodiscard]] double volume() const noexcept { return std::numbers::pi * radius_ * radius_ * height_; }
  [[nodiscard]] Vec3 lower() const noexcept { return base_ - Vec3(radius_, radius_, 0.0); }
  [[nodiscard]] Vec3 upper() const noexcept { return base_ + Vec3(radius_, radius_, height_); }
  [[nodiscard]] double narrowest() const noexcept { return std::min(2.0 * radius_, height_); }
  [[nodiscard]] const Vec3& base_centre() const noexcept { return base_; }
  [[nodiscard]] double radius() const noexcept { return radius_; }
  [[nodiscard]] double height() const noexcept { return height_; }

  template <class Rng>
  [[nodiscard]] Vec3 sample(Rng& rng) const {
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    const double rho = radius_ * std::sqrt(unit(rng));
    const double phi = 2.0 * std::numbers::pi * unit(rng);
    return base_ + Vec3(rho * std::cos(phi), rho * std::sin(phi), height_ * unit(rng));
  }

  template <class Touch>
  void walls(const Vec3& x, double r, Touch&& touch) const {
    const double below = r - (x.z() - base_.z());
    if (below > 0.0) {
      touch(below, Vec3::UnitZ());
    }
    const double above = r - (base_.z() + height_ - x.z());
    if (above > 0.0) {
      touch(above, -Vec3::UnitZ());
    }
    const Vec3 radial(x.x() - base_.x(), x.y() - base_.y(), 0.0);
    const double rho = radial.norm();
    const double out = rho + r - radius_;
    if (out > 0.0) {
      touch(out, rho > 0.0 ? Vec3(-radial / rho) : Vec3(-Vec3::UnitX()));
    }
  }

 private:
  Vec3 base_;
  double radius_;
  double height_;
};

/// A circular hole through the thickness (along z), centre (x, y) (m) and radius (m).
struct Hole {
  double x = 0.0;
  double y = 0.0;
  double radius = 0.0;
};

/// A box with upright circular holes through it along z (the slab of a borehole test packed round its
/// holes, so that the holes' walls are walls of the packing as the box's faces are, rather than cut
/// through it afterwards). `holes` are (x, y, radius) in m; each must lie inside the box in x and y.
class BoxWithHoles {
 public:
  BoxWithHoles(const Vec3& lo, const Vec3& hi, std::vector<Hole> holes) : box_(lo, hi), holes_(std::move(holes)) {
    for (std::size_t h = 0; h < holes_.size(); ++h) {
      const Hole& c = holes_[h];
      const std::string name = "BoxWithHoles hole " + std::to_string(h);
      require_positive(name + " radius", c.radius);
      require_in_range(name + " x", c.x, lo.x() + c.radius, hi.x() - c.radius, false, false);
      require_in_range(name + " y", c.y, lo.y() + c.radius, hi.y() - c.radius, false, false);
    }
  }
  [[nodiscard]] double volume() const noexcept {
    double v = box_.volume();
    for (const Hole& c : holes_) {
      v -= std::numbers::pi * c.radius * c.radius * (box_.upper().z() - box_.lower().z());
    }
    return v;
  }
  [[nodiscard]] const Vec3& lower() const noexcept { return box_.lower(); }
  [[nodiscard]] const Vec3& upper() const noexcept { return box_.upper(); }
  /// The smallest extent: the box's, or the narrowest ligament between a hole and a face.
  [[nodiscard]] double narrowest() const noexcept {
    double n = box_.narrowest();
    for (const Hole& c : holes_) {
      n = std::min({n, c.x - c.radius - lower().x(), upper().x() - c.x - c.radius, c.y - c.radius - lower().y(),
                    upper().y() - c.y - c.radius});
    }
    return n;
  }
  [[nodiscard]] const std::vector<Hole>& holes() const noexcept { return holes_; }

  /// A uniform point of the box outside every hole (by rejection).
  template <class Rng>
  [[nodiscard]] Vec3 sample(Rng& rng) const {
    while (true) {
      const Vec3 x = box_.sample(rng);
      if (std::none_of(holes_.begin(), holes_.end(),
                       [&](const Hole& c) { return std::hypot(x.x() - c.x, x.y() - c.y) < c.radius; })) {
        return x;
      }
    }
  }

  /// The box's faces, and each hole's wall the sphere (x, r) pokes into (normal away from its axis).
  template <class Touch>
  void walls(const Vec3& x, double r, Touch&& touch) const {
    box_.walls(x, r, touch);
    for (const Hole& c : holes_) {
      const Vec3 radial(x.x() - c.x, x.y() - c.y, 0.0);
      const double rho = radial.norm();
      const double in = c.radius + r - rho;
      if (in > 0.0) {
        touch(in, rho > 0.0 ? Vec3(radial / rho) : Vec3(Vec3::UnitX()));
      }
    }
  }

 private:
  Box box_;
  std::vector<Hole> holes_;
};

}  // namespace breccia::specimen

#endif  // BRECCIA_SPECIMEN_SHAPES_HPP
