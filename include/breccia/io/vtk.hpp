#ifndef BRECCIA_IO_VTK_HPP
#define BRECCIA_IO_VTK_HPP

/// VTK XML output for ParaView: unstructured grids (.vtu) and image data (.vti, a structured grid of
/// equal cells) with appended raw binary data, and a .pvd collection that strings frames of both into
/// a time series.
///
/// Format: "VTK XML file formats" (Kitware, VTK User's Guide, ch. 19): UnstructuredGrid with Points,
/// Cells (connectivity, offsets, types) and PointData/CellData; ImageData with WholeExtent, Origin and
/// Spacing and CellData; header_type UInt64, little-endian, data appended raw after an underscore, each
/// array preceded by its byte count.

#include "breccia/core/particles.hpp"
#include "breccia/core/types.hpp"
#include "breccia/core/wall.hpp"
#include "breccia/io/atomic_file.hpp"

#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <iomanip>
#include <span>
#include <sstream>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <variant>
#include <vector>

namespace breccia::io {

static_assert(std::endian::native == std::endian::little, "breccia's VTK writer declares little-endian data");

/// VTK cell type codes used here.
enum class CellType : std::uint8_t { vertex = 1, line = 3, quad = 9 };

namespace detail {

/// Named data arrays and the appended raw section they are written to.
class AppendedData {
 public:
  struct Array {
    std::string name;
    std::string type;
    int components;
    std::vector<unsigned char> bytes;
  };

  template <class T>
  static void add(std::vector<Array>& to, const std::string& name, std::span<const T> values, int components) {
    Array a{name, type_name<T>(), components, std::vector<unsigned char>(values.size_bytes())};
    if (!values.empty()) {
      std::memcpy(a.bytes.data(), values.data(), values.size_bytes());
    }
    to.push_back(std::move(a));
  }
  static void add_vectors(std::vector<Array>& to, const std::string& name, std::span<const Vec3> values) {
    static_assert(sizeof(Vec3) == 3 * sizeof(double), "Vec3 must be three packed doubles");
    add(to, name, std::span<const double>(values.empty() ? nullptr : values.data()->data(), 3 * values.size()), 3);
  }

  /// The DataArray tag of a block of `bytes` bytes at `data`, which is queued for the appended section.
  std::string tag(const std::string& type, const std::string& name, int components, const void* data,
                  std::uint64_t bytes) {
    blocks_.push_back({data, bytes});
    std::ostringstream out;
    out << "<DataArray type=\"" << type << "\" Name=\"" << name << "\" NumberOfComponents=\"" << components
        << "\" format=\"appended\" offset=\"" << offset_ << "\"/>\n";
    offset_ += sizeof(std::uint64_t) + bytes;
    return out.str();
  }
  /// A <PointData> or <CellData> section of arrays.
  std::string section(const char* name, const std::vector<Array>& arrays) {
    std::string out = std::string("<") + name + ">\n";
    for (const Array& a : arrays) {
      out += tag(a.type, a.name, a.components, a.bytes.data(), a.bytes.size());
    }
    return out + "</" + name + ">\n";
  }
  /// Writes the XML head, then every queued block, then closes the file.
  void write(std::ostream& out, const std::string& xml) const {
    out << xml << "<AppendedData encoding=\"raw\">\n_";
    for (const Block& b : blocks_) {
      out.write(reinterpret_cast<const char*>(&b.bytes), sizeof(b.bytes));
      if (b.bytes > 0) {
        out.write(static_cast<const char*>(b.data), static_cast<std::streamsize>(b.bytes));
      }
    }
    out << "\n</AppendedData>\n</VTKFile>\n";
  }

 private:
  template <class T>
  static std::string type_name() {
    if constexpr (std::is_same_v<T, double>) {
      return "Float64";
    } else if constexpr (std::is_same_v<T, std::uint32_t>) {
      return "UInt32";
    } else {
      static_assert(std::is_same_v<T, std::uint8_t>);
      return "UInt8";
    }
  }
  struct Block {
    const void* data;
    std::uint64_t bytes;
  };
  std::vector<Block> blocks_;
  std::uint64_t offset_ = 0;
};

}  // namespace detail

/// An unstructured grid assembled in memory and written in one go.
class UnstructuredGrid {
 public:
  static constexpr const char* extension = ".vtu";

  void set_points(std::span<const Vec3> points) {
    points_.assign(points.begin(), points.end());
  }
  /// One VTK_VERTEX cell per point.
  void add_vertex_cells() {
    for (std::size_t p = 0; p < points_.size(); ++p) {
      add_cell(CellType::vertex, {static_cast<std::int64_t>(p)});
    }
  }
  void add_cell(CellType type, std::initializer_list<std::int64_t> point_ids) {
    for (const std::int64_t id : point_ids) {
      if (id < 0 || static_cast<std::size_t>(id) >= points_.size()) {
        throw std::out_of_range("breccia: VTK cell refers to point " + std::to_string(id) + " of " +
                                std::to_string(points_.size()));
      }
      connectivity_.push_back(id);
    }
    offsets_.push_back(static_cast<std::int64_t>(connectivity_.size()));
    types_.push_back(static_cast<std::uint8_t>(type));
  }

  void add_point_data(const std::string& name, std::span<const double> values) { Data::add(point_data_, name, values, 1); }
  void add_point_data(const std::string& name, std::span<const Vec3> values) { Data::add_vectors(point_data_, name, values); }
  void add_point_data(const std::string& name, std::span<const std::uint32_t> values) { Data::add(point_data_, name, values, 1); }
  void add_point_data(const std::string& name, std::span<const std::uint8_t> values) { Data::add(point_data_, name, values, 1); }
  void add_cell_data(const std::string& name, std::span<const double> values) { Data::add(cell_data_, name, values, 1); }
  void add_cell_data(const std::string& name, std::span<const Vec3> values) { Data::add_vectors(cell_data_, name, values); }
  void add_cell_data(const std::string& name, std::span<const std::uint32_t> values) { Data::add(cell_data_, name, values, 1); }
  void add_cell_data(const std::string& name, std::span<const std::uint8_t> values) { Data::add(cell_data_, name, values, 1); }

  [[nodiscard]] std::size_t point_count() const noexcept { return points_.size(); }
  [[nodiscard]] std::size_t cell_count() const noexcept { return types_.size(); }

  /// Writes the grid to path (atomically).
  void write(const std::filesystem::path& path) const {
    write_atomically(path, [this](std::ostream& out) { write(out); });
  }

  void write(std::ostream& out) const {
    Data data;
    std::ostringstream xml;
    xml << "<?xml version=\"1.0\"?>\n"
        << "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n"
        << "<UnstructuredGrid>\n"
        << "<Piece NumberOfPoints=\"" << points_.size() << "\" NumberOfCells=\"" << types_.size() << "\">\n";
    xml << data.section("PointData", point_data_) << data.section("CellData", cell_data_);
    xml << "<Points>\n"
        << data.tag("Float64", "Points", 3, points_.data(), points_.size() * sizeof(Vec3)) << "</Points>\n"
        << "<Cells>\n"
        << data.tag("Int64", "connectivity", 1, connectivity_.data(), connectivity_.size() * sizeof(std::int64_t))
        << data.tag("Int64", "offsets", 1, offsets_.data(), offsets_.size() * sizeof(std::int64_t))
        << data.tag("UInt8", "types", 1, types_.data(), types_.size()) << "</Cells>\n"
        << "</Piece>\n</UnstructuredGrid>\n";
    data.write(out, xml.str());
  }

 private:
  using Data = detail::AppendedData;
  std::vector<Vec3> points_;
  std::vector<std::int64_t> connectivity_;
  std::vector<std::int64_t> offsets_;
  std::vector<std::uint8_t> types_;
  std::vector<Data::Array> point_data_;
  std::vector<Data::Array> cell_data_;
};

/// A box of nx x ny x nz equal cells (VTK ImageData) with data per cell; cell (i, j, k) is value
/// i + nx (j + ny k), x fastest.
class ImageData {
 public:
  static constexpr const char* extension = ".vti";

  ImageData(const Vec3& origin, const Vec3& spacing, std::array<std::size_t, 3> cells)
      : origin_(origin), spacing_(spacing), cells_(cells) {}

  void add_cell_data(const std::string& name, std::span<const double> values) {
    check(name, values.size());
    Data::add(cell_data_, name, values, 1);
  }
  void add_cell_data(const std::string& name, std::span<const Vec3> values) {
    check(name, values.size());
    Data::add_vectors(cell_data_, name, values);
  }
  void add_cell_data(const std::string& name, std::span<const std::uint8_t> values) {
    check(name, values.size());
    Data::add(cell_data_, name, values, 1);
  }
  [[nodiscard]] std::size_t cell_count() const noexcept { return cells_[0] * cells_[1] * cells_[2]; }

  void write(const std::filesystem::path& path) const {
    write_atomically(path, [this](std::ostream& out) { write(out); });
  }
  void write(std::ostream& out) const {
    Data data;
    std::ostringstream xml;
    xml << std::setprecision(17);
    std::ostringstream extent;
    extent << "0 " << cells_[0] << " 0 " << cells_[1] << " 0 " << cells_[2];
    xml << "<?xml version=\"1.0\"?>\n"
        << "<VTKFile type=\"ImageData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n"
        << "<ImageData WholeExtent=\"" << extent.str() << "\" Origin=\"" << origin_.x() << " " << origin_.y() << " "
        << origin_.z() << "\" Spacing=\"" << spacing_.x() << " " << spacing_.y() << " " << spacing_.z() << "\">\n"
        << "<Piece Extent=\"" << extent.str() << "\">\n<PointData>\n</PointData>\n"
        << data.section("CellData", cell_data_) << "</Piece>\n</ImageData>\n";
    data.write(out, xml.str());
  }

 private:
  using Data = detail::AppendedData;
  void check(const std::string& name, std::size_t size) const {
    if (size != cell_count()) {
      throw std::invalid_argument("breccia: ImageData array " + name + " has " + std::to_string(size) +
                                  " values for " + std::to_string(cell_count()) + " cells");
    }
  }
  Vec3 origin_, spacing_;
  std::array<std::size_t, 3> cells_;
  std::vector<Data::Array> cell_data_;
};

/// What a frame of a PvdSeries is made of.
using DataSet = std::variant<UnstructuredGrid, ImageData>;

/// The particles as VTK vertices with id, radius, velocity, angular_velocity, force, torque, material
/// and motion. In ParaView: Glyph filter, sphere glyph, scale by "radius" (scale factor 2 for diameter).
[[nodiscard]] inline UnstructuredGrid particle_grid(const ParticleStore& particles) {
  UnstructuredGrid grid;
  grid.set_points(particles.position());
  grid.add_vertex_cells();
  grid.add_point_data("id", particles.id());
  grid.add_point_data("radius", particles.radius());
  grid.add_point_data("velocity", particles.velocity());
  grid.add_point_data("angular_velocity", particles.angular_velocity());
  grid.add_point_data("force", particles.force());
  grid.add_point_data("torque", particles.torque());
  grid.add_point_data("material", particles.material());
  std::vector<std::uint8_t> motion(particles.size());
  for (std::size_t a = 0; a < particles.size(); ++a) {
    motion[a] = static_cast<std::uint8_t>(particles.motion()[a]);
  }
  grid.add_point_data("motion", std::span<const std::uint8_t>(motion));
  return grid;
}

/// The walls as squares of side 2 half_size centred on each wall's point, with force and normal stress.
[[nodiscard]] inline UnstructuredGrid wall_grid(std::span<const PlaneWall> walls, double half_size) {
  std::vector<Vec3> corners;
  std::vector<Vec3> force;
  std::vector<double> stress;
  for (const PlaneWall& wall : walls) {
    const Vec3& n = wall.normal();
    const Vec3 helper = std::abs(n.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY();
    const Vec3 u = n.cross(helper).normalized() * half_size;
    const Vec3 v = n.cross(u);
    for (const Vec3& corner : {Vec3(-u - v), Vec3(u - v), Vec3(u + v), Vec3(-u + v)}) {
      corners.push_back(wall.point() + corner);
    }
    force.push_back(wall.force());
    stress.push_back(wall.normal_stress());
  }
  UnstructuredGrid grid;
  grid.set_points(corners);
  for (std::size_t w = 0; w < walls.size(); ++w) {
    const auto base = static_cast<std::int64_t>(4 * w);
    grid.add_cell(CellType::quad, {base, base + 1, base + 2, base + 3});
  }
  grid.add_cell_data("force", std::span<const Vec3>(force));
  grid.add_cell_data("normal_stress", std::span<const double>(stress));
  return grid;
}

/// A .pvd collection: frames of one or more parts (particles, walls, bonds ...) at given times. The
/// collection file is rewritten whole after every frame, so it always lists exactly the frames written.
class PvdSeries {
 public:
  /// The series lives in directory; the collection is directory/name.pvd and its frames
  /// directory/name_<part>_<frame>.vtu (or .vti for image data).
  PvdSeries(std::filesystem::path directory, std::string name) : directory_(std::move(directory)), name_(std::move(name)) {
    std::filesystem::create_directories(directory_);
  }

  /// Writes one frame: each (part name, grid) pair becomes a file, listed at `time` in the collection.
  void write_frame(double time, const std::vector<std::pair<std::string, DataSet>>& parts) {
    std::ostringstream index;
    index << std::setw(6) << std::setfill('0') << frames_;
    for (std::size_t p = 0; p < parts.size(); ++p) {
      const std::string file = std::visit(
          [&](const auto& set) {
            const std::string name = name_ + "_" + parts[p].first + "_" + index.str() + set.extension;
            set.write(directory_ / name);
            return name;
          },
          parts[p].second);
      entries_.push_back({time, static_cast<int>(p), file});
    }
    ++frames_;
    write_atomically(collection_path(), [this](std::ostream& out) {
      out << "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"1.0\" byte_order=\"LittleEndian\">\n"
          << "<Collection>\n";
      out << std::setprecision(17);
      for (const Entry& e : entries_) {
        out << "<DataSet timestep=\"" << e.time << "\" group=\"\" part=\"" << e.part << "\" file=\"" << e.file
            << "\"/>\n";
      }
      out << "</Collection>\n</VTKFile>\n";
    });
  }

  [[nodiscard]] std::filesystem::path collection_path() const { return directory_ / (name_ + ".pvd"); }
  [[nodiscard]] std::size_t frame_count() const noexcept { return frames_; }

  /// The frames listed so far, for checkpoints (core/archive.hpp): a program that resumes reads them
  /// into a series made with the same directory and name, and its next frame continues the numbering
  /// (overwriting, one file at a time and each whole, any frames a killed run wrote after its checkpoint).
  template <class Archive, class Self>
  static void fields(Archive& a, Self& s) {
    a(s.entries_, s.frames_);
  }

 private:
  struct Entry {
    double time;
    int part;
    std::string file;
    template <class Archive, class Self>
    static void fields(Archive& a, Self& s) {
      a(s.time, s.part, s.file);
    }
  };
  std::filesystem::path directory_;
  std::string name_;
  std::vector<Entry> entries_;
  std::size_t frames_ = 0;
};

}  // namespace breccia::io

#endif  // BRECCIA_IO_VTK_HPP
