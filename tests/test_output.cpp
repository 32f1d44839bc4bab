// Output files: VTK .vtu read back byte for byte, the .pvd series, CSV rows and the progress line.
#include "breccia/breccia.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <system_error>
#include <vector>

#include <unistd.h>

using namespace breccia;

namespace {

std::string slurp(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

// A minimal reader of breccia's appended-raw .vtu: array name -> bytes.
std::map<std::string, std::vector<unsigned char>> read_vtu(const std::string& file) {
  const std::size_t marker = file.find("<AppendedData encoding=\"raw\">");
  REQUIRE(marker != std::string::npos);
  const std::size_t data = file.find('_', marker) + 1;
  std::map<std::string, std::vector<unsigned char>> out;
  const std::string header = file.substr(0, marker);
  const auto attribute = [&](std::size_t from, const std::string& name) {
    const std::size_t at = header.find(name + "=\"", from) + name.size() + 2;
    return header.substr(at, header.find('"', at) - at);
  };
  for (std::size_t tag = header.find("<DataArray"); tag != std::string::npos; tag = header.find("<DataArray", tag + 1)) {
    REQUIRE(attribute(tag, "format") == "appended");
    const std::size_t at = data + std::stoull(attribute(tag, "offset"));
    std::uint64_t bytes = 0;
    std::memcpy(&bytes, file.data() + at, sizeof bytes);
    REQUIRE(at + sizeof bytes + bytes <= file.size());
    out[attribute(tag, "Name")] = std::vector<unsigned char>(
        file.begin() + static_cast<std::ptrdiff_t>(at + sizeof bytes),
        file.begin() + static_cast<std::ptrdiff_t>(at + sizeof bytes + bytes));
  }
  return out;
}

template <class T>
std::vector<T> as(const std::vector<unsigned char>& bytes) {
  std::vector<T> out(bytes.size() / sizeof(T));
  std::memcpy(out.data(), bytes.data(), out.size() * sizeof(T));
  return out;
}

// One directory per process: ctest runs each test case as its own process, several at once, and the
// cases clear their directory before they write.
const std::filesystem::path scratch =
    std::filesystem::temp_directory_path() / ("breccia_test_output_" + std::to_string(::getpid()));
struct RemoveScratch {
  RemoveScratch() = default;
  RemoveScratch(const RemoveScratch&) = delete;
  RemoveScratch& operator=(const RemoveScratch&) = delete;
  ~RemoveScratch() {
    std::error_code ignored;
    std::filesystem::remove_all(scratch, ignored);
  }
} remove_scratch;

}  // namespace

TEST_CASE("particles written to .vtu read back exactly") {
  std::filesystem::remove_all(scratch);
  MaterialTable table;
  table.add({.name = "rock", .youngs_modulus = 1e9, .poisson_ratio = 0.25, .density = 2500});
  table.add({.name = "steel", .youngs_modulus = 2e11, .poisson_ratio = 0.3, .density = 7850});
  ParticleStore particles;
  for (int a = 0; a < 7; ++a) {
    particles.add({.position = Vec3(0.1 * a, -0.2 * a, 1e-3 * a * a), .radius = 1e-3 * (1 + a),
                   .material = static_cast<MaterialIndex>(a % 2), .velocity = Vec3(a, 2 * a, 3 * a),
                   .angular_velocity = Vec3(-a, 0, a), .motion = a == 3 ? Motion::fixed : Motion::free},
                  table);
    particles.force()[static_cast<std::size_t>(a)] = Vec3(1.5 * a, 0, -a);
  }
  const std::filesystem::path path = scratch / "particles.vtu";
  io::particle_grid(particles).write(path);
  CHECK(!std::filesystem::exists(scratch / "particles.vtu.tmp"));
  const std::string file = slurp(path);
  CHECK(file.find("<Piece NumberOfPoints=\"7\" NumberOfCells=\"7\">") != std::string::npos);
  const auto arrays = read_vtu(file);
  const auto points = as<double>(arrays.at("Points"));
  const auto radius = as<double>(arrays.at("radius"));
  const auto velocity = as<double>(arrays.at("velocity"));
  const auto force = as<double>(arrays.at("force"));
  const auto id = as<std::uint32_t>(arrays.at("id"));
  const auto material = as<std::uint32_t>(arrays.at("material"));
  const auto motion = as<std::uint8_t>(arrays.at("motion"));
  const auto types = as<std::uint8_t>(arrays.at("types"));
  const auto offsets = as<std::int64_t>(arrays.at("offsets"));
  REQUIRE(points.size() == 21);
  for (std::size_t a = 0; a < 7; ++a) {
    for (int k = 0; k < 3; ++k) {
      CHECK(points[3 * a + k] == particles.position()[a][k]);
      CHECK(velocity[3 * a + k] == particles.velocity()[a][k]);
      CHECK(force[3 * a + k] == particles.force()[a][k]);
    }
    CHECK(radius[a] == particles.radius()[a]);
    CHECK(id[a] == a);
    CHECK(material[a] == a % 2);
    CHECK(motion[a] == (a == 3 ? 1 : 0));
    CHECK(types[a] == 1);  // VTK_VERTEX
    CHECK(offsets[a] == static_cast<std::int64_t>(a + 1));
  }
  CHECK(arrays.count("angular_velocity") == 1);
  CHECK(arrays.count("torque") == 1);
}

TEST_CASE("a .pvd series lists exactly the frames written, with their times and parts") {
  std::filesystem::remove_all(scratch);
  MaterialTable table;
  table.add({.name = "rock", .youngs_modulus = 1e9, .poisson_ratio = 0.25, .density = 2500});
  Simulation<> sim(table);
  sim.add_particle({.position = Vec3(0, 0, 1e-3), .radius = 1e-3});
  sim.add_wall(PlaneWall::fixed(Vec3::Zero(), Vec3::UnitZ(), 0));
  sim.set_timestep(1e-6);
  io::PvdSeries series(scratch / "run", "pile");
  for (int frame = 0; frame < 3; ++frame) {
    sim.run(10);
    series.write_frame(sim.time(), {{"particles", io::particle_grid(sim.particles())},
                                    {"walls", io::wall_grid(sim.walls(), 0.01)}});
  }
  const std::string pvd = slurp(series.collection_path());
  CHECK(series.frame_count() == 3);
  CHECK(pvd.find("<VTKFile type=\"Collection\"") != std::string::npos);
  for (const char* file : {"pile_particles_000000.vtu", "pile_walls_000000.vtu", "pile_particles_000002.vtu"}) {
    CHECK(pvd.find(std::string("file=\"") + file + "\"") != std::string::npos);
    CHECK(std::filesystem::exists(scratch / "run" / file));
  }
  CHECK(pvd.find("timestep=\"3.00000000000000") != std::string::npos);
  CHECK(pvd.find("part=\"1\" file=\"pile_walls_000002.vtu\"") != std::string::npos);
  const auto walls = read_vtu(slurp(scratch / "run" / "pile_walls_000000.vtu"));
  CHECK(as<std::uint8_t>(walls.at("types")) == std::vector<std::uint8_t>{9});  // one VTK_QUAD
  CHECK(as<double>(walls.at("Points")).size() == 12);
}

TEST_CASE("CSV rows are complete lines with one value per column, and the file is only ever written whole") {
  std::filesystem::remove_all(scratch);
  const std::filesystem::path path = scratch / "series.csv";
  io::CsvWriter csv(path, {"time_s", "kinetic_J", "wall_force_N"});
  CHECK(slurp(path) == "time_s,kinetic_J,wall_force_N\n");  // the header at once
  csv.set_flush_interval(0.0);                                 // every row written through
  csv.write_row({0.0, 1.5, -2.25e-7});
  csv.write_row({1e-3, 0.125, 3.0});
  CHECK(slurp(path) == "time_s,kinetic_J,wall_force_N\n0,1.5,-2.25e-07\n0.001,0.125,3\n");  // readable before close
  CHECK(!std::filesystem::exists(scratch / "series.csv.tmp"));  // written under a temporary name, renamed
  CHECK_THROWS_AS(csv.write_row({1.0}), std::invalid_argument);
  csv.set_flush_interval(3600.0);  // now only flush() and the destructor write
  csv.write_row({2e-3, 0.0625, 4.0});
  CHECK(slurp(path) == "time_s,kinetic_J,wall_force_N\n0,1.5,-2.25e-07\n0.001,0.125,3\n");
  CHECK(csv.rows() == 3);
  csv.flush();
  CHECK(slurp(path) == "time_s,kinetic_J,wall_force_N\n0,1.5,-2.25e-07\n0.001,0.125,3\n0.002,0.0625,4\n");
}

TEST_CASE("a CSV series resumed after a checkpoint keeps the rows before it and continues") {
  std::filesystem::remove_all(scratch);
  const std::filesystem::path path = scratch / "resumed.csv";
  {
    io::CsvWriter csv(path, {"t", "x"});
    for (int k = 0; k < 5; ++k) {
      csv.write_row({static_cast<double>(k), 10.0 * k});
    }
  }  // the destructor writes all five rows (a run that stopped after its checkpoint at 3 rows)
  {
    io::CsvWriter csv(path, {"t", "x"}, 3);
    CHECK(csv.rows() == 3);
    csv.write_row({3.5, 35.0});
  }
  CHECK(slurp(path) == "t,x\n0,0\n1,10\n2,20\n3.5,35\n");
  CHECK_THROWS_WITH_AS(io::CsvWriter(path, {"t", "x"}, 9), doctest::Contains("holds 4 rows, the checkpoint was taken after 9"),
                       std::runtime_error);
  CHECK_THROWS_WITH_AS(io::CsvWriter(path, {"t", "y"}, 1), doctest::Contains("its header is not the columns"),
                       std::runtime_error);
  CHECK_THROWS_WITH_AS(io::CsvWriter(scratch / "missing.csv", {"t"}, 1), doctest::Contains("cannot be read"),
                       std::runtime_error);
}

TEST_CASE("the run's time series holds the energies and every wall's force, stress and displacement") {
  std::filesystem::remove_all(scratch);
  MaterialTable table;
  table.add({.name = "rock", .youngs_modulus = 1e8, .poisson_ratio = 0.25, .density = 2500, .restitution = 0.5});
  Simulation<> sim(table);
  sim.add_particle({.position = Vec3(0, 0, 0.999e-3), .radius = 1e-3});
  sim.add_wall(PlaneWall::fixed(Vec3::Zero(), Vec3::UnitZ(), 0));
  sim.add_wall(PlaneWall::moving(Vec3(0, 0, 0.01), -Vec3::UnitZ(), 0, Vec3(0, 0, -1e-3)));
  sim.set_gravity(Vec3(0, 0, -9.81));
  sim.set_timestep(1e-6);
  io::TimeSeries series(scratch / "run.csv", sim);
  sim.run(10);
  series.write(sim);
  series.csv().flush();  // rows reach the file every 2 s, at flush() and at the end
  std::ifstream in(scratch / "run.csv");
  std::string header, row;
  std::getline(in, header);
  std::getline(in, row);
  CHECK(header.rfind("time_s,step,kinetic_translational_J,kinetic_rotational_J,gravitational_J,contact_elastic_J,"
                     "bond_strain_J,contacts,wall0_force_x_N,wall0_force_y_N,wall0_force_z_N,wall0_normal_stress_Pa,"
                     "wall0_displacement_m,wall1_force_x_N", 0) == 0);
  std::vector<double> values;
  std::stringstream cells(row);
  for (std::string cell; std::getline(cells, cell, ',');) {
    values.push_back(std::stod(cell));
  }
  REQUIRE(values.size() == 8 + 2 * 5);
  const Energies e = sim.energies();
  CHECK(values[0] == doctest::Approx(sim.time()).epsilon(1e-11));
  CHECK(values[1] == 10);
  CHECK(values[2] == doctest::Approx(e.kinetic_translational).epsilon(1e-11));
  CHECK(values[5] == doctest::Approx(e.contact_elastic).epsilon(1e-11));
  CHECK(values[5] > 0.0);
  CHECK(values[10] == doctest::Approx(sim.walls()[0].force().z()).epsilon(1e-11));
  CHECK(values[10] < 0.0);  // the particle presses the floor down
  CHECK(values[8 + 5 + 4] == doctest::Approx(1e-3 * sim.time()).epsilon(1e-9));  // the lid moved along its normal
  sim.add_wall(PlaneWall::fixed(Vec3::Zero(), Vec3::UnitX(), 0));
  CHECK_THROWS_AS(series.write(sim), std::invalid_argument);
}

TEST_CASE("the progress line gives step, simulated time, steps per second and time left") {
  io::ProgressLine progress(1000);
  const std::string line = progress.format(250, 2.5e-3, 5.0);
  CHECK(line == "step 250/1000 (25%)  t = 0.0025 s  50 steps/s  15 s left");
  CHECK(io::ProgressLine::duration(3725.0) == "1 h 02 min");
  CHECK(io::ProgressLine::duration(125.0) == "2 min 05 s");
}

TEST_CASE("bonds as line cells and breaks as points, in the same .pvd series as the particles") {
  MaterialTable table;
  table.add({.name = "rock", .youngs_modulus = 40e9, .poisson_ratio = 0.28, .density = 2650});
  const double r = 1e-3;
  bond::TimoshenkoBeamParameters p{.youngs_modulus = 22.5e9, .poisson_ratio = 0.2, .tensile_strength = 5e6};
  Simulation<contact::HertzMindlin, bond::TimoshenkoBeam> sim(table, {}, bond::TimoshenkoBeam(p));
  for (int k = 0; k < 3; ++k) {
    sim.add_particle({.position = Vec3(2 * r * k, 0, 0), .radius = r,
                      .motion = k == 0 ? Motion::fixed : (k == 2 ? Motion::prescribed : Motion::free)});
  }
  REQUIRE(sim.create_bonds() == 2);
  sim.set_timestep(0.3 * sim.timestep_limits().critical());
  // Pull particle 2 until a bond breaks.
  sim.particles().velocity()[2] = Vec3(0.05, 0, 0);
  std::filesystem::remove_all(scratch / "bonds");
  io::PvdSeries series(scratch / "bonds", "run");
  double utilisation = 0.0;
  for (int s = 0; s < 20000 && sim.breaks().empty(); ++s) {
    sim.step();
    utilisation = bond::TimoshenkoBeam::utilisation(sim.bonds()[0].state);
    if (s == 10) {
      series.write_frame(sim.time(), {{"particles", io::particle_grid(sim.particles())}, {"bonds", io::bond_grid(sim)},
                                      {"breaks", io::break_grid(sim)}});
    }
  }
  REQUIRE(sim.breaks().size() == 1);
  series.write_frame(sim.time(), {{"particles", io::particle_grid(sim.particles())}, {"bonds", io::bond_grid(sim)},
                                  {"breaks", io::break_grid(sim)}});
  const std::string pvd = slurp(series.collection_path());
  CHECK(pvd.find("run_bonds_000001.vtu") != std::string::npos);
  CHECK(pvd.find("run_breaks_000001.vtu") != std::string::npos);
  const std::string bonds_file = slurp(scratch / "bonds" / "run_bonds_000001.vtu");
  CHECK(bonds_file.find("NumberOfPoints=\"3\" NumberOfCells=\"2\"") != std::string::npos);
  const auto arrays = read_vtu(bonds_file);
  CHECK(as<std::int64_t>(arrays.at("connectivity")) == std::vector<std::int64_t>{0, 1, 1, 2});
  CHECK(as<std::uint8_t>(arrays.at("types")) == std::vector<std::uint8_t>{3, 3});
  const auto intact = as<std::uint8_t>(arrays.at("intact"));
  const auto util = as<double>(arrays.at("utilisation"));
  const auto axial = as<double>(arrays.at("axial_force"));
  REQUIRE(intact.size() == 2);
  const std::size_t broken = sim.bonds()[0].intact ? 1 : 0;
  CHECK(intact[broken] == 0);
  CHECK(intact[1 - broken] == 1);
  CHECK(util[broken] == 0.0);
  CHECK(util[1 - broken] == doctest::Approx(bond::TimoshenkoBeam::utilisation(sim.bonds()[1 - broken].state)));
  CHECK(axial[1 - broken] == doctest::Approx(sim.bonds()[1 - broken].state.force.x()));
  CHECK(utilisation >= 0.0);
  const std::string breaks_file = slurp(scratch / "bonds" / "run_breaks_000001.vtu");
  CHECK(breaks_file.find("NumberOfPoints=\"1\" NumberOfCells=\"1\"") != std::string::npos);
  const auto points = read_vtu(breaks_file);
  CHECK(as<std::uint8_t>(points.at("mode")) == std::vector<std::uint8_t>{1});
  CHECK(as<double>(points.at("time"))[0] == sim.breaks()[0].time);
  const auto at = as<double>(points.at("Points"));
  CHECK(at[0] == sim.breaks()[0].midpoint.x());
  // The earlier frame has no break yet: an empty, valid grid.
  CHECK(slurp(scratch / "bonds" / "run_breaks_000000.vtu").find("NumberOfPoints=\"0\" NumberOfCells=\"0\"") !=
        std::string::npos);
}

TEST_CASE("the fluid grid as .vti image data in the particles' .pvd series, and its history as CSV") {
  std::filesystem::remove_all(scratch);
  MaterialTable table;
  table.add({.name = "grain", .youngs_modulus = 1e9, .poisson_ratio = 0.25, .density = 2500});
  fluid::GridParameters g;
  g.lower = Vec3(-0.01, 0, 0);
  g.upper = Vec3(0.02, 0.02, 0.01);
  g.cells = {3, 2, 1};
  g.faces[static_cast<std::size_t>(fluid::Face::x_plus)] = {fluid::FaceCondition::fixed_pressure, 0.0};
  fluid::Grid grid(g);
  grid.set_inlet({0}, [](double) { return 1e-6; });
  ParticleStore store;
  store.add({.position = Vec3(0.004, 0.005, 0.005), .radius = 2e-3, .motion = Motion::fixed}, table);
  io::PvdSeries series(scratch / "flow", "run");
  io::FluidHistory history(scratch / "flow" / "fluid.csv");
  for (int frame = 0; frame < 2; ++frame) {
    grid.solve_now(store, drag::Gidaspow{}, 1e-3 * frame);
    history.write(grid);
    series.write_frame(1e-3 * frame, {{"particles", io::particle_grid(store)}, {"fluid", io::fluid_image(grid)}});
  }
  const std::string pvd = slurp(series.collection_path());
  CHECK(pvd.find("part=\"1\" file=\"run_fluid_000001.vti\"") != std::string::npos);
  const std::string vti = slurp(scratch / "flow" / "run_fluid_000001.vti");
  CHECK(vti.find("<ImageData WholeExtent=\"0 3 0 2 0 1\" Origin=\"-0.01 0 0\" Spacing=\"0.01 0.01 0.01\">") !=
        std::string::npos);
  const auto arrays = read_vtu(vti);
  CHECK(as<double>(arrays.at("pressure_Pa")) == std::vector<double>(grid.pressure().begin(), grid.pressure().end()));
  CHECK(as<double>(arrays.at("porosity")) ==
        std::vector<double>(grid.fluid_fraction().begin(), grid.fluid_fraction().end()));
  CHECK(as<double>(arrays.at("velocity_m_s")).size() == 18);
  CHECK(as<std::uint8_t>(arrays.at("inlet")) == std::vector<std::uint8_t>{1, 0, 0, 0, 0, 0});
  // the first call only initialises; the second solve is booked
  history.csv().flush();
  const std::string csv = slurp(history.path());
  CHECK(csv.rfind("time_s,interval_s,inlet_pressure_Pa,inflow_m3_s,outflow_m3_s,injected_m3,drained_m3,stored_m3,"
                  "imbalance_m3,picard_iterations,outflow_x_minus_m3_s,outflow_x_plus_m3_s,outflow_y_minus_m3_s,"
                  "outflow_y_plus_m3_s,outflow_z_minus_m3_s,outflow_z_plus_m3_s,outflow_fixed_cells_m3_s,"
                  "supplied_work_J\n0.001,0.001,",
                  0) == 0);
  // all the outflow leaves through x+, the one drained face
  CHECK(grid.history().back().face_outflow[static_cast<std::size_t>(fluid::Face::x_plus)] == grid.history().back().outflow);
  CHECK(as<double>(arrays.at("node")) == std::vector<double>(6, -1.0));
  CHECK(as<double>(arrays.at("matrix_permeability_m2")) == std::vector<double>(6, 0.0));
  CHECK(std::count(csv.begin(), csv.end(), '\n') == 2);
  CHECK(grid.history().back().injected == doctest::Approx(1e-9).epsilon(1e-12));
  // the inlet's work over the booked solve: its rate at its cell's pressure, dt_f Q p (outflow at 0 Pa)
  const double work = 1e-3 * 1e-6 * grid.pressure()[0];
  CHECK(grid.history().back().supplied_work == doctest::Approx(work).epsilon(1e-12));
  CHECK(work > 0.0);
  const std::string last_row = csv.substr(csv.rfind('\n', csv.size() - 2) + 1);
  CHECK(std::stod(last_row.substr(last_row.rfind(',') + 1)) == doctest::Approx(work).epsilon(1e-9));
}
