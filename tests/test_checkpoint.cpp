// Checkpoint and restart (io/checkpoint.hpp, core/archive.hpp): a bonded specimen pulled apart between a
// fixed wall and a servo-controlled one runs 2N steps straight, or N steps, a checkpoint file, a new
// process's simulation made the same way, a restart and N steps; the two end states are equal byte for
// byte, with bonds breaking before and after the checkpoint. Damaged, truncated, wrong-version and
// foreign checkpoints give a CheckpointError that says what is wrong, and leave the simulation as it was.
#include "breccia/breccia.hpp"
#include "breccia/io/checkpoint.hpp"
#include "breccia/lab/rock.hpp"
#include "breccia/specimen/packing.hpp"

#include <doctest/doctest.h>

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

using namespace breccia;

namespace {

const specimen::Packing& packing() {
  static const specimen::Packing p = [] {
    specimen::PackingParameters pp;
    pp.porosity = 0.45;  // a small, thin box jams early
    pp.seed = 9;
    return specimen::pack(specimen::Box(Vec3::Zero(), Vec3(0.03, 0.03, 0.01)), pp);
  }();
  return p;
}

// The specimen as a program would make it: bonded, its two ends pulled apart at 2 m/s each, resting
// under gravity on a fixed plate and pressed from above by a servo plate at 0.5 MPa.
lab::RockSimulation make(const lab::RockParameters& rock = lab::study_table2()) {
  lab::RockSimulation sim = lab::make_rock_simulation(packing().spheres, rock);
  double top = 0.0, bottom = 1.0;
  for (std::size_t a = 0; a < sim.particles().size(); ++a) {
    const Vec3 x = sim.particles().position()[a];
    const double r = sim.particles().radius()[a];
    top = std::max(top, x.z() + r);
    bottom = std::min(bottom, x.z() - r);
    if (x.x() < 0.004 || x.x() > 0.026) {
      sim.particles().set_motion(a, Motion::prescribed);
      sim.particles().velocity()[a] = Vec3(x.x() < 0.004 ? -2.0 : 2.0, 0.0, 0.0);
    }
  }
  sim.add_wall(PlaneWall::fixed(Vec3(0, 0, bottom), Vec3::UnitZ(), lab::plate_material));
  sim.add_wall(PlaneWall::servo(Vec3(0, 0, top), -Vec3::UnitZ(), lab::plate_material,
                                ServoControl{.target_stress = 0.5e6, .area = 9e-4, .max_speed = 0.5}));
  sim.set_gravity(Vec3(0, 0, -9.81));
  sim.set_timestep(0.3 * sim.timestep_limits().critical());
  return sim;
}

const std::filesystem::path& scratch() {
  static const std::filesystem::path dir = [] {
    std::filesystem::path d = std::filesystem::temp_directory_path() / "breccia_test_checkpoint";
    std::filesystem::create_directories(d);
    return d;
  }();
  return dir;
}

// The message of the CheckpointError that restoring `bytes` gives ("" if none was thrown).
std::string restore_error(lab::RockSimulation& sim, const std::string& bytes) {
  try {
    sim.restore(bytes, "test.ckpt");
  } catch (const CheckpointError& e) {
    return e.what();
  }
  return "";
}

bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

// The payload's first byte and a copy of the file with its checksum made to fit a changed payload.
std::size_t payload_start(const std::string& file) {
  std::uint64_t tag_length = 0;
  std::memcpy(&tag_length, file.data() + archive::fixed_header_bytes, 8);
  return archive::fixed_header_bytes + 8 + static_cast<std::size_t>(tag_length);
}
std::string with_checksum_fixed(std::string file) {
  const std::uint64_t sum = archive::fnv1a(std::string_view(file).substr(payload_start(file)));
  std::memcpy(file.data() + 24, &sum, 8);
  return file;
}

}  // namespace

TEST_CASE("2N steps straight equal N steps, a checkpoint file, a restart in a new simulation and N steps, byte for byte") {
  constexpr std::uint64_t half = 600;
  lab::RockSimulation straight = make();
  straight.run(half);
  const std::size_t broken_at_half = straight.breaks().size();
  straight.run(half);
  const std::string end_straight = straight.checkpoint();

  const std::filesystem::path file = scratch() / "pulled.ckpt";
  {
    lab::RockSimulation first = make();
    first.run(half);
    const std::vector<double> samples{1.5, -2.0, 1e-300};
    io::save_checkpoint(first, file, [&](archive::Writer& w) { w(samples, std::string("program state")); });
  }
  CHECK(!std::filesystem::exists(scratch() / "pulled.ckpt.tmp"));  // written under a temporary name, renamed
  lab::RockSimulation resumed = make();  // as a new process would: the same laws and materials, step 0
  std::vector<double> samples;
  std::string note;
  io::load_checkpoint(resumed, file, [&](archive::Reader& r) { r(samples, note); });
  CHECK(samples == std::vector<double>{1.5, -2.0, 1e-300});  // the program's own state comes back with it
  CHECK(note == "program state");
  CHECK(resumed.step_count() == half);
  CHECK(resumed.breaks().size() == broken_at_half);
  resumed.run(half);
  const std::string end_resumed = resumed.checkpoint();

  std::printf("checkpoint: %zu particles, %zu bonds, %zu broken by step %llu and %zu by step %llu, %zu contacts, "
              "%zu bytes\n",
              straight.particles().size(), straight.bonds().size(), broken_at_half,
              static_cast<unsigned long long>(half), straight.breaks().size(),
              static_cast<unsigned long long>(2 * half), straight.contact_count(), end_straight.size());
  CHECK(broken_at_half > 5);                            // bonds break before the checkpoint
  CHECK(straight.breaks().size() > broken_at_half + 5);  // and after it
  CHECK(straight.contact_count() > 0);
  CHECK(straight.walls()[1].velocity().norm() > 0.0);  // the servo plate moves
  CHECK(end_resumed.size() == end_straight.size());
  CHECK(end_resumed == end_straight);
  CHECK(resumed.time() == straight.time());
  CHECK(std::memcmp(resumed.particles().position().data(), straight.particles().position().data(),
                    3 * sizeof(double) * straight.particles().size()) == 0);
  // The test can tell states apart: one more step changes the bytes.
  resumed.run(1);
  CHECK(resumed.checkpoint() != end_straight);
}

TEST_CASE("a checkpoint that cannot be used gives a CheckpointError naming what is wrong, and changes nothing") {
  lab::RockSimulation sim = make();
  sim.run(50);
  const std::string good = sim.checkpoint();
  lab::RockSimulation target = make();
  target.run(10);
  const std::string before = target.checkpoint();

  CHECK(contains(restore_error(target, ""), "is too short to be a breccia checkpoint (0 bytes)"));
  CHECK(contains(restore_error(target, std::string(100, 'x')), "is not a breccia checkpoint"));
  CHECK(contains(restore_error(target, good.substr(0, 30)), "truncated"));
  CHECK(contains(restore_error(target, good.substr(0, good.size() / 2)), "is truncated: its payload has"));
  CHECK(contains(restore_error(target, good + "extra"), "bytes after its payload"));

  std::string flipped = good;
  flipped[good.size() / 2] = static_cast<char>(flipped[good.size() / 2] ^ 0x10);
  CHECK(contains(restore_error(target, flipped), "is corrupted: the checksum"));

  std::string version = good;
  version[8] = 1;  // an older format (1: before bonds held their frames in their particles' body frames)
  CHECK(contains(restore_error(target, version), "has format version 1; this breccia reads version 3 only"));

  // Two particles with one id, with a checksum that fits: the content is checked, not only the sum.
  std::string twin = good;
  const std::size_t ids = twin.find("PART") + 4 + 8 + 8;  // tag, section length, then the id array's length
  std::memcpy(twin.data() + ids + 4, twin.data() + ids, 4);
  CHECK(contains(restore_error(target, with_checksum_fixed(twin)), "is inconsistent: two particles have the id"));

  lab::RockParameters stiffer = lab::study_table2();
  stiffer.particle.youngs_modulus *= 2.0;
  lab::RockSimulation other_rock = make(stiffer);
  CHECK(contains(restore_error(other_rock, good), "was written with other materials: material 0 ('"));

  Simulation<contact::HertzMindlin, bond::TimoshenkoBeam, drag::None, integrate::VelocityVerlet> other_type(
      target.materials(), lab::laboratory_contact(target.materials()), target.bond_law());
  try {
    other_type.restore(good, "test.ckpt");
    FAIL("a checkpoint of another simulation type was accepted");
  } catch (const CheckpointError& e) {
    CHECK(contains(e.what(), "was written by another kind of simulation"));
  }

  CHECK_THROWS_AS(io::load_checkpoint(target, scratch() / "no_such_file.ckpt"), CheckpointError);
  CHECK(target.checkpoint() == before);  // every failed restore left it as it was

  CHECK(restore_error(target, good).empty());
  CHECK(target.checkpoint() == good);
}

TEST_CASE("every truncation and every changed byte of a small checkpoint is either read or refused, never a crash") {
  MaterialTable table;
  table.add({.name = "rock", .youngs_modulus = 40e9, .poisson_ratio = 0.28, .density = 2650});
  table.add({.name = "steel", .youngs_modulus = 200e9, .poisson_ratio = 0.3, .density = 7800});
  lab::RockSimulation sim(table, contact::HertzMindlin{},
                          bond::TimoshenkoBeam({.youngs_modulus = 10e9, .tensile_strength = 1e6, .shear_strength = 1e6}));
  sim.add_particle({.position = Vec3(0, 0, 0.0011), .radius = 1e-3});
  sim.add_particle({.position = Vec3(0.00205, 0, 0.0011), .radius = 1e-3});
  sim.add_particle({.position = Vec3(0.0041, 0, 0.0011), .radius = 1e-3});
  sim.create_bonds();
  sim.add_wall(PlaneWall::fixed(Vec3::Zero(), Vec3::UnitZ(), 1));
  sim.add_load({.id = 2, .force = Vec3(5, 0, 0)});
  sim.set_gravity(Vec3(0, 0, -9.81));
  sim.set_timestep(0.2 * sim.timestep_limits().critical());
  sim.run(20);
  const std::string good = sim.checkpoint();
  const std::size_t start = payload_start(good);
  std::size_t refused = 0, read = 0;
  for (std::size_t cut = 0; cut < good.size(); ++cut) {
    lab::RockSimulation target = sim;
    CHECK_THROWS_AS(target.restore(good.substr(0, cut), "cut.ckpt"), CheckpointError);
  }
  // Every byte of the payload changed, the checksum made to fit, so that the reader's own checks meet it.
  std::size_t stepped = 0, unchanged = 0;
  for (std::size_t k = start; k < good.size(); ++k) {
    std::string bad = good;
    bad[k] = static_cast<char>(bad[k] ^ 0xA5);
    lab::RockSimulation target = sim;
    try {
      target.restore(with_checksum_fixed(bad), "changed.ckpt");
      ++read;
    } catch (const CheckpointError&) {
      ++refused;
      unchanged += target.checkpoint() == good ? 1 : 0;  // a refusal changes nothing
      continue;
    }
    try {  // an accepted state must step without fault; it may be refused as unphysical or unstable
      target.run(3);
      ++stepped;
    } catch (const InputError&) {
    } catch (const InstabilityError&) {
    }
  }
  std::printf("checkpoint of %zu bytes: every truncation refused; of %zu changed payload bytes %zu refused, %zu read "
              "(%zu of them stepped on)\n",
              good.size(), good.size() - start, refused, read, stepped);
  CHECK(refused > 0);
  CHECK(unchanged == refused);
  CHECK(stepped > 0);
}

namespace {

using FluidSim = Simulation<contact::HertzMindlin, bond::TimoshenkoBeam, drag::Gidaspow, integrate::SymplecticEuler,
                            fluid::Grid>;

// The bonded box of the first test in a 5 x 5 x 1 grid of 6 mm cells: water injected into the middle
// cell at 2e-6 m^3/s, the outer ring of cells drained; a fluid solve every 10 steps.
FluidSim make_wet() {
  const lab::RockParameters rock = lab::study_table2();
  MaterialTable materials;
  materials.add(rock.particle);
  fluid::GridParameters g;
  g.lower = Vec3(0, 0, 0);
  g.upper = Vec3(0.03, 0.03, 0.01);
  g.cells = {5, 5, 1};
  g.coupling_interval = 10;
  fluid::Grid grid(g);
  grid.fix_pressure(grid.cells_where([](const Vec3& c) {
    return std::max(std::abs(c.x() - 0.015), std::abs(c.y() - 0.015)) > 0.01;
  }),
                    0.0);
  grid.set_inlet({grid.cell_of(Vec3(0.015, 0.015, 0.005))}, [](double) { return 2e-6; });
  FluidSim sim(std::move(materials), contact::HertzMindlin{}, bond::TimoshenkoBeam(rock.bond), drag::Gidaspow{},
               integrate::SymplecticEuler{}, std::move(grid));
  for (const specimen::Sphere& s : packing().spheres) {
    sim.add_particle(ParticleInit{.position = s.centre, .radius = s.radius});
  }
  sim.create_bonds();
  sim.set_timestep(0.3 * sim.timestep_limits().critical());
  return sim;
}

}  // namespace

TEST_CASE("with a fluid grid: a restart between two fluid solves goes on byte for byte") {
  constexpr std::uint64_t first = 255, second = 245;  // the checkpoint falls between two solves
  FluidSim straight = make_wet();
  straight.run(first + second);
  const std::string end_straight = straight.checkpoint();

  FluidSim before = make_wet();
  before.run(first);
  const std::string middle = before.checkpoint();
  FluidSim resumed = make_wet();
  resumed.restore(middle, "wet.ckpt");
  resumed.run(second);
  std::printf("checkpoint with a fluid grid: %zu solves, inlet pressure %.4g Pa at the end\n",
              straight.fluid().solves(), straight.fluid().history().back().inlet_pressure);
  CHECK(straight.fluid().solves() == 49);  // steps 11, 21, ..., 491 (the first step initialises)
  CHECK(straight.fluid().history().back().inlet_pressure > 0.0);
  CHECK(resumed.fluid().history().size() == straight.fluid().history().size());
  CHECK(resumed.checkpoint() == end_straight);
  CHECK(std::memcmp(resumed.fluid().pressure().data(), straight.fluid().pressure().data(),
                    sizeof(double) * straight.fluid().cell_count()) == 0);

  // A grid of other dimensions refuses the checkpoint.
  fluid::GridParameters g = straight.fluid().parameters();
  g.cells = {6, 5, 1};
  MaterialTable materials;
  materials.add(lab::study_table2().particle);
  FluidSim other(std::move(materials), contact::HertzMindlin{}, bond::TimoshenkoBeam(lab::study_table2().bond),
                 drag::Gidaspow{}, integrate::SymplecticEuler{}, fluid::Grid(g));
  try {
    other.restore(middle, "wet.ckpt");
    FAIL("a checkpoint of another grid was accepted");
  } catch (const CheckpointError& e) {
    CHECK(contains(e.what(), "was written with a fluid grid of 5 x 5 x 1 cells; this one has 6 x 5 x 1"));
  }
}
