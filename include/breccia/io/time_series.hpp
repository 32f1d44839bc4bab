#ifndef BRECCIA_IO_TIME_SERIES_HPP
#define BRECCIA_IO_TIME_SERIES_HPP

/// The standard CSV time series of a run: time, step, the energies, the number of contacts, and for
/// every wall its force, its compressive normal stress (servo walls) and its displacement along its normal.
///
///   time_s, step, kinetic_translational_J, kinetic_rotational_J, gravitational_J, contact_elastic_J,
///   bond_strain_J, contacts, wall0_force_x_N, wall0_force_y_N, wall0_force_z_N, wall0_normal_stress_Pa,
///   wall0_displacement_m, wall1_...

#include "breccia/io/csv.hpp"

#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

namespace breccia::io {

class TimeSeries {
 public:
  /// Opens path and writes the header for the walls the simulation has now.
  template <class Simulation>
  TimeSeries(const std::filesystem::path& path, const Simulation& sim)
      : csv_(path, columns(sim.walls().size())), wall_count_(sim.walls().size()) {}

  /// Continues the series in path after its first keep_rows rows (a run resumed from a checkpoint;
  /// see CsvWriter).
  template <class Simulation>
  TimeSeries(const std::filesystem::path& path, const Simulation& sim, std::size_t keep_rows)
      : csv_(path, columns(sim.walls().size()), keep_rows), wall_count_(sim.walls().size()) {}

  /// Appends one row for the present state of sim (its energies are computed here).
  template <class Simulation>
  void write(const Simulation& sim) {
    if (sim.walls().size() != wall_count_) {
      throw std::invalid_argument("breccia: TimeSeries for " + csv_.path().string() + " was opened with " +
                                  std::to_string(wall_count_) + " walls, the simulation now has " +
                                  std::to_string(sim.walls().size()));
    }
    const auto e = sim.energies();
    row_.assign({sim.time(), static_cast<double>(sim.step_count()), e.kinetic_translational, e.kinetic_rotational,
                 e.gravitational, e.contact_elastic, e.bond_strain, static_cast<double>(sim.contact_count())});
    for (const auto& wall : sim.walls()) {
      row_.insert(row_.end(), {wall.force().x(), wall.force().y(), wall.force().z(), wall.normal_stress(),
                               wall.displacement().dot(wall.normal())});
    }
    csv_.write_row(row_);
  }

  [[nodiscard]] const std::filesystem::path& path() const noexcept { return csv_.path(); }
  /// The CSV writer (to flush it before a checkpoint, and count its rows).
  [[nodiscard]] CsvWriter& csv() noexcept { return csv_; }

  [[nodiscard]] static std::vector<std::string> columns(std::size_t walls) {
    std::vector<std::string> names{"time_s",          "step",          "kinetic_translational_J",
                                   "kinetic_rotational_J", "gravitational_J", "contact_elastic_J",
                                   "bond_strain_J",   "contacts"};
    for (std::size_t w = 0; w < walls; ++w) {
      const std::string prefix = "wall" + std::to_string(w) + "_";
      for (const char* name : {"force_x_N", "force_y_N", "force_z_N", "normal_stress_Pa", "displacement_m"}) {
        names.push_back(prefix + name);
      }
    }
    return names;
  }

 private:
  CsvWriter csv_;
  std::size_t wall_count_ = 0;
  std::vector<double> row_;
};

}  // namespace breccia::io

#endif  // BRECCIA_IO_TIME_SERIES_HPP
