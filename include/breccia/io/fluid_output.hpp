#ifndef BRECCIA_IO_FLUID_OUTPUT_HPP
#define BRECCIA_IO_FLUID_OUTPUT_HPP

/// Output of a fluid::Grid: the grid as VTK image data (a part of a PvdSeries frame beside the
/// particles), and its booking of every solve as CSV.
///
/// Image data, per cell: porosity (alpha_l), pressure_Pa, velocity_m_s (interstitial liquid velocity),
/// solid_velocity_m_s, drag_coefficient (K, kg m^-3 s^-1), pressure_gradient_Pa_m, fixed (1: held at a
/// fixed pressure), inlet (1: fed by the inlet), matrix_permeability_m2 (0: a packing),
/// fracture_permeability_m2 (along x, y, z), node (the cell's node, -1 for none).
/// Particles (add_particle_fluid, onto particle_grid's vertices): fluid_fraction, liquid_velocity_m_s,
/// slip_m_s (u_l - v_p), drag_N (the drag law's force), seepage_N (the pressure's force), fluid_force_N
/// (their sum), coupled (1: in the grid).
/// CSV columns: time_s, interval_s, inlet_pressure_Pa, inflow_m3_s, outflow_m3_s, injected_m3, drained_m3,
/// stored_m3, imbalance_m3 (injected - drained - stored), picard_iterations, then the outflow through
/// each face of the box (outflow_x_minus_m3_s ... outflow_z_plus_m3_s) and into fixed cells
/// (outflow_fixed_cells_m3_s), and the work the inlets and fixed pressures have done on the liquid
/// (supplied_work_J, cumulative).

#include "breccia/core/error.hpp"
#include "breccia/core/particles.hpp"
#include "breccia/fluid/grid.hpp"
#include "breccia/io/csv.hpp"
#include "breccia/io/vtk.hpp"

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

namespace breccia::io {

/// Adds each particle's fluid quantities (fluid::Grid::particle_fluid) to the particles' vertices of
/// particle_grid(particles).
inline void add_particle_fluid(UnstructuredGrid& vertices, const fluid::Grid& grid, const ParticleStore& particles) {
  if (vertices.point_count() != particles.size()) {
    throw InputError("breccia: add_particle_fluid: the grid of vertices has " + std::to_string(vertices.point_count()) +
                     " points for " + std::to_string(particles.size()) + " particles");
  }
  const std::vector<fluid::Grid::ParticleFluid> f = grid.particle_fluid(particles);
  std::vector<double> fraction(f.size());
  std::vector<Vec3> liquid(f.size()), slip(f.size()), drag(f.size()), seepage(f.size()), total(f.size());
  std::vector<std::uint8_t> coupled(f.size());
  for (std::size_t p = 0; p < f.size(); ++p) {
    fraction[p] = f[p].fluid_fraction;
    liquid[p] = f[p].liquid_velocity;
    slip[p] = f[p].slip;
    drag[p] = f[p].drag;
    seepage[p] = f[p].seepage;
    total[p] = f[p].force();
    coupled[p] = f[p].coupled ? 1 : 0;
  }
  vertices.add_point_data("fluid_fraction", std::span<const double>(fraction));
  vertices.add_point_data("liquid_velocity_m_s", std::span<const Vec3>(liquid));
  vertices.add_point_data("slip_m_s", std::span<const Vec3>(slip));
  vertices.add_point_data("drag_N", std::span<const Vec3>(drag));
  vertices.add_point_data("seepage_N", std::span<const Vec3>(seepage));
  vertices.add_point_data("fluid_force_N", std::span<const Vec3>(total));
  vertices.add_point_data("coupled", std::span<const std::uint8_t>(coupled));
}

[[nodiscard]] inline ImageData fluid_image(const fluid::Grid& grid) {
  ImageData image(grid.parameters().lower, grid.cell_size(), grid.dimensions());
  image.add_cell_data("porosity", grid.fluid_fraction());
  image.add_cell_data("pressure_Pa", grid.pressure());
  image.add_cell_data("velocity_m_s", grid.velocity());
  image.add_cell_data("solid_velocity_m_s", grid.solid_velocity());
  image.add_cell_data("drag_coefficient", grid.drag_coefficient());
  image.add_cell_data("pressure_gradient_Pa_m", grid.pressure_gradient());
  image.add_cell_data("fixed", grid.fixed_cells());
  std::vector<std::uint8_t> inlet(grid.cell_count(), 0);
  for (const std::size_t c : grid.inlet_cells()) {
    inlet[c] = 1;
  }
  image.add_cell_data("inlet", std::span<const std::uint8_t>(inlet));
  std::vector<double> matrix(grid.cell_count(), 0.0);
  std::vector<Vec3> fracture(grid.cell_count(), Vec3::Zero());
  std::vector<double> node(grid.cell_count(), -1.0);
  for (std::size_t c = 0; c < grid.cell_count(); ++c) {
    matrix[c] = grid.cell_flow()[c].matrix_permeability;
    fracture[c] = grid.cell_flow()[c].fracture_permeability;
    node[c] = grid.node_of()[c] == fluid::Grid::no_node ? -1.0 : static_cast<double>(grid.node_of()[c]);
  }
  image.add_cell_data("matrix_permeability_m2", std::span<const double>(matrix));
  image.add_cell_data("fracture_permeability_m2", std::span<const Vec3>(fracture));
  image.add_cell_data("node", std::span<const double>(node));
  return image;
}

/// Appends the solves booked since the last call to a CSV file (opened, with its header, on the first).
class FluidHistory {
 public:
  explicit FluidHistory(const std::filesystem::path& path) : csv_(path, columns()) {}
  /// Continues the series in path after its first keep_rows rows, one per solve (a run resumed from a
  /// checkpoint taken after keep_rows solves; see CsvWriter).
  FluidHistory(const std::filesystem::path& path, std::size_t keep_rows)
      : csv_(path, columns(), keep_rows), written_(keep_rows) {}

  void write(const fluid::Grid& grid) {
    const auto& history = grid.history();
    for (; written_ < history.size(); ++written_) {
      const fluid::CouplingRecord& r = history[written_];
      csv_.write_row({r.time, r.interval, r.inlet_pressure, r.inflow, r.outflow, r.injected, r.drained, r.stored,
                      r.injected - r.drained - r.stored, static_cast<double>(r.picard_iterations), r.face_outflow[0],
                      r.face_outflow[1], r.face_outflow[2], r.face_outflow[3], r.face_outflow[4], r.face_outflow[5],
                      r.fixed_cell_outflow, r.supplied_work});
    }
  }
  [[nodiscard]] const std::filesystem::path& path() const noexcept { return csv_.path(); }
  /// The CSV writer (to flush it before a checkpoint, and count its rows).
  [[nodiscard]] CsvWriter& csv() noexcept { return csv_; }
  [[nodiscard]] static std::vector<std::string> columns() {
    return {"time_s",        "interval_s",           "inlet_pressure_Pa",    "inflow_m3_s",          "outflow_m3_s",
            "injected_m3",   "drained_m3",           "stored_m3",            "imbalance_m3",         "picard_iterations",
            "outflow_x_minus_m3_s", "outflow_x_plus_m3_s", "outflow_y_minus_m3_s", "outflow_y_plus_m3_s",
            "outflow_z_minus_m3_s", "outflow_z_plus_m3_s", "outflow_fixed_cells_m3_s", "supplied_work_J"};
  }

 private:
  CsvWriter csv_;
  std::size_t written_ = 0;
};

}  // namespace breccia::io

#endif  // BRECCIA_IO_FLUID_OUTPUT_HPP
