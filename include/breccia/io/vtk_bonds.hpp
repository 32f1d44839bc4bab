#ifndef BRECCIA_IO_VTK_BONDS_HPP
#define BRECCIA_IO_VTK_BONDS_HPP

/// Bonds and bond failures as VTK grids, for the same .pvd series as the particles (parts "bonds" and
/// "breaks", say).
///  - bond_grid: every bond created, as a line cell between the two particle centres (points are the
///    particles, in storage order). Cell data: intact (1/0), id_i, id_j, and, for intact bonds, what the
///    law reports (axial_force N tension > 0, shear_force N, torsion N m, bending_moment N m,
///    utilisation = load over strength, 1 at failure); zero for broken bonds.
///  - break_grid: one vertex per failure at the midpoint of the two centres when it broke, with time,
///    step, mode (the law's failure code; TimoshenkoBeam: 1 tension, 2 compression, 3 shear), id_i, id_j.
/// In ParaView: colour "bonds" by utilisation and threshold on intact; show "breaks" as points
/// coloured by mode or time.

#include "breccia/core/concepts.hpp"
#include "breccia/core/simulation.hpp"
#include "breccia/io/vtk.hpp"

#include <concepts>
#include <cstdint>
#include <span>
#include <vector>

namespace breccia::io {

template <class Sim>
[[nodiscard]] UnstructuredGrid bond_grid(const Sim& sim) {
  const ParticleStore& particles = sim.particles();
  UnstructuredGrid grid;
  grid.set_points(particles.position());
  const std::vector<std::uint32_t> index_of = particles.index_by_id();  // bond indices may predate a reorder
  const auto bonds = sim.bonds();
  std::vector<std::uint8_t> intact;
  std::vector<std::uint32_t> id_i;
  std::vector<std::uint32_t> id_j;
  std::vector<double> axial, shear, torsion, bending, utilisation;
  for (const auto& b : bonds) {
    grid.add_cell(CellType::line, {static_cast<std::int64_t>(index_of.at(b.id_i)), static_cast<std::int64_t>(index_of.at(b.id_j))});
    intact.push_back(b.intact ? 1 : 0);
    id_i.push_back(b.id_i);
    id_j.push_back(b.id_j);
    BondReport report;
    if constexpr (requires { { sim.bond_law().report(b.state) } -> std::convertible_to<BondReport>; }) {
      if (b.intact) {
        report = sim.bond_law().report(b.state);
      }
    }
    axial.push_back(report.axial_force);
    shear.push_back(report.shear_force);
    torsion.push_back(report.torsion);
    bending.push_back(report.bending_moment);
    utilisation.push_back(report.utilisation);
  }
  grid.add_cell_data("intact", std::span<const std::uint8_t>(intact));
  grid.add_cell_data("id_i", std::span<const std::uint32_t>(id_i));
  grid.add_cell_data("id_j", std::span<const std::uint32_t>(id_j));
  grid.add_cell_data("axial_force", std::span<const double>(axial));
  grid.add_cell_data("shear_force", std::span<const double>(shear));
  grid.add_cell_data("torsion", std::span<const double>(torsion));
  grid.add_cell_data("bending_moment", std::span<const double>(bending));
  grid.add_cell_data("utilisation", std::span<const double>(utilisation));
  return grid;
}

template <class Sim>
[[nodiscard]] UnstructuredGrid break_grid(const Sim& sim) {
  const auto breaks = sim.breaks();
  std::vector<Vec3> points;
  std::vector<double> time;
  std::vector<double> step;
  std::vector<std::uint8_t> mode;
  std::vector<std::uint32_t> id_i;
  std::vector<std::uint32_t> id_j;
  for (const BondBreak& b : breaks) {
    points.push_back(b.midpoint);
    time.push_back(b.time);
    step.push_back(static_cast<double>(b.step));
    mode.push_back(b.mode);
    id_i.push_back(b.id_i);
    id_j.push_back(b.id_j);
  }
  UnstructuredGrid grid;
  grid.set_points(points);
  grid.add_vertex_cells();
  grid.add_point_data("time", std::span<const double>(time));
  grid.add_point_data("step", std::span<const double>(step));
  grid.add_point_data("mode", std::span<const std::uint8_t>(mode));
  grid.add_point_data("id_i", std::span<const std::uint32_t>(id_i));
  grid.add_point_data("id_j", std::span<const std::uint32_t>(id_j));
  return grid;
}

}  // namespace breccia::io

#endif  // BRECCIA_IO_VTK_BONDS_HPP
