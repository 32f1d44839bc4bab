#ifndef BRECCIA_LAB_FRACTURING_HPP
#define BRECCIA_LAB_FRACTURING_HPP

/// Hydraulic fracturing of a bonded slab (the study's sections 3.2.2 and 4): the coupled simulation
/// type, its materials, the boreholes as an inlet of the fluid grid, and the Hubbert-Willis estimate.

#include "breccia/drag/gidaspow.hpp"
#include "breccia/fluid/grid.hpp"
#include "breccia/lab/rock.hpp"

#include <cmath>
#include <cstddef>
#include <span>
#include <vector>

namespace breccia::lab {

/// Hertz-Mindlin contacts, Timoshenko-beam bonds, Gidaspow drag, symplectic Euler and the fluid grid.
using FracturingSimulation =
    Simulation<contact::HertzMindlin, bond::TimoshenkoBeam, drag::Gidaspow, integrate::SymplecticEuler, fluid::Grid>;

/// Material of the frictionless walls that hold a slab's faces (material 0 is the rock, 1 the plates).
inline constexpr MaterialIndex smooth_wall_material = 2;

/// The spheres as bonded rock particles coupled to the grid, with a third material for walls without
/// friction (the plates' elastic constants; the particle-plate restitution; no sliding or rolling friction).
[[nodiscard]] inline FracturingSimulation make_fracturing_simulation(std::span<const specimen::Sphere> spheres,
                                                                     const RockParameters& rock, fluid::Grid grid) {
  MaterialTable materials = detail::rock_materials(rock, 1.0);
  Material smooth = rock.plate;
  smooth.name = "smooth wall";
  smooth.sliding_friction = 0.0;
  smooth.rolling_friction = 0.0;
  materials.add(smooth);
  materials.set_interaction(rock_material, smooth_wall_material,
                            Interaction{.restitution = rock.particle_plate.restitution, .sliding_friction = 0.0,
                                        .rolling_friction = 0.0});
  return detail::bonded<FracturingSimulation>(spheres, std::move(materials), rock, drag::Gidaspow{},
                                              integrate::SymplecticEuler{}, std::move(grid));
}

/// A borehole's part of the grid: the cells its section crosses and the fraction of the section in each.
struct BoreholeCells {
  std::vector<std::size_t> cells;
  std::vector<double> fractions;  ///< sum to one
  /// The borehole's pressure: the grid's pressures weighted by the fractions (Pa).
  [[nodiscard]] double pressure(const fluid::Grid& grid) const {
    double p = 0.0;
    for (std::size_t k = 0; k < cells.size(); ++k) {
      p += fractions[k] * grid.pressure()[cells[k]];
    }
    return p;
  }
};

/// The cells a vertical borehole (a circle in x, y through the grid's thickness) crosses, each with the
/// fraction of the circle's area that lies in it: the area is sampled on `samples` x `samples` points over
/// the circle's bounding square (the fractions' error falls as 1 / samples).
[[nodiscard]] inline BoreholeCells borehole_cells(const fluid::Grid& grid, const specimen::Hole& hole, int samples = 400) {
  require_positive("Hole.radius", hole.radius);
  require_in_range("borehole_cells samples", samples, 1, 100000, true, true);
  const double z = 0.5 * (grid.parameters().lower.z() + grid.parameters().upper.z());
  std::vector<double> count(grid.cell_count(), 0.0);
  double inside = 0.0;
  for (int i = 0; i < samples; ++i) {
    for (int j = 0; j < samples; ++j) {
      const double u = -1.0 + (2.0 * i + 1.0) / samples, v = -1.0 + (2.0 * j + 1.0) / samples;
      if (u * u + v * v > 1.0) {
        continue;
      }
      const std::size_t c = grid.cell_of(Vec3(hole.x + u * hole.radius, hole.y + v * hole.radius, z));
      if (c == fluid::Grid::none) {
        throw InputError("breccia: borehole_cells: the hole at (" + breccia::detail::format_number(hole.x) + ", " +
                         breccia::detail::format_number(hole.y) + ") m of radius " +
                         breccia::detail::format_number(hole.radius) + " m reaches outside the fluid grid");
      }
      count[c] += 1.0;
      inside += 1.0;
    }
  }
  BoreholeCells out;
  for (std::size_t c = 0; c < count.size(); ++c) {
    if (count[c] > 0.0) {
      out.cells.push_back(c);
      out.fractions.push_back(count[c] / inside);
    }
  }
  return out;
}

/// Feeds each borehole the rate v_in pi d t (v_in through its wall of diameter d, over the grid's
/// thickness t) from time `start` on, spread over its cells by the fraction of its section in each.
inline void inject_into_boreholes(fluid::Grid& grid, std::span<const BoreholeCells> boreholes,
                                  std::span<const specimen::Hole> holes, double velocity, double start) {
  require_non_negative("injection velocity", velocity);
  const double thickness = grid.parameters().upper.z() - grid.parameters().lower.z();
  std::vector<std::size_t> cells;
  std::vector<double> shares;
  double rate = 0.0;
  for (std::size_t h = 0; h < boreholes.size(); ++h) {
    const double q = velocity * pi * 2.0 * holes[h].radius * thickness;
    rate += q;
    for (std::size_t k = 0; k < boreholes[h].cells.size(); ++k) {
      cells.push_back(boreholes[h].cells[k]);
      shares.push_back(q * boreholes[h].fractions[k]);
    }
  }
  grid.set_inlet(std::move(cells), std::move(shares), [rate, start](double t) { return t > start ? rate : 0.0; });
}

/// Hubbert and Willis (1957): the breakdown pressure of a borehole in an elastic rock whose fluid does not
/// enter it, 3 sigma3 - sigma1 + T (compression positive, no pore pressure).
[[nodiscard]] constexpr double hubbert_willis(double sigma1, double sigma3, double tensile_strength) noexcept {
  return 3.0 * sigma3 - sigma1 + tensile_strength;
}

/// The breakdown pressure by the average-stress criterion (Whitney and Nuismer 1974, for holes in
/// laminates): the borehole breaks down when the hoop stress along sigma1's direction, Kirsch's plus
/// Lame's -p a^2 / r^2, averaged over a distance d from the wall of a hole of radius a, reaches -T.
/// With k = a / (a + d) and m = (a / 3d)(1 - k^3), the means of a^2 / r^2 and a^4 / r^4 over [a, a + d]:
///   p k = T + (sigma1 + sigma3) / 2 (1 + k) - (sigma1 - sigma3) / 2 (1 + 3 m)
/// (compression positive, no pore pressure). d = 0 is Hubbert-Willis; a d of one grain diameter gives a
/// granular rock's larger breakdown in a hole a few grains across (docs/fluid.md, "The level").
[[nodiscard]] inline double average_stress_breakdown(double sigma1, double sigma3, double tensile_strength,
                                                     double radius, double distance) {
  require_positive("average_stress_breakdown radius", radius);
  require_in_range("average_stress_breakdown distance", distance, 0.0, 1e6 * radius, true, true);
  if (distance == 0.0) {
    return hubbert_willis(sigma1, sigma3, tensile_strength);
  }
  const double k = radius / (radius + distance);
  const double m = radius / (3.0 * distance) * (1.0 - k * k * k);
  return (tensile_strength + 0.5 * (sigma1 + sigma3) * (1.0 + k) - 0.5 * (sigma1 - sigma3) * (1.0 + 3.0 * m)) / k;
}

}  // namespace breccia::lab

#endif  // BRECCIA_LAB_FRACTURING_HPP
