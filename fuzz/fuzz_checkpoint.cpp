// libFuzzer target for the checkpoint reader (Simulation::restore, core/archive.hpp). Each input is
// tried two ways:
//   - as a whole file, header and all (almost every input then fails the magic, version, length or
//     checksum check, which is what a damaged file meets first);
//   - as edits of a real checkpoint (a bonded, wall-loaded, fluid-coupled simulation a few steps on):
//     the input is read as (offset, byte) pairs XORed into the payload and a length to cut it to, and
//     the header's length and checksum are made to fit, so that the reader's own checks of sections,
//     lengths, flags and indices meet every edit.
// A restore must either succeed (and the simulation then step without fault) or throw CheckpointError.
// Anything else (a crash, a sanitizer report, another exception) is a finding.
#include <breccia/breccia.hpp>

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>

using namespace breccia;

namespace {

using Sim = Simulation<contact::HertzMindlin, bond::TimoshenkoBeam, drag::Gidaspow, integrate::SymplecticEuler, fluid::Grid>;

Sim make() {
  MaterialTable table;
  table.add({.name = "rock", .youngs_modulus = 1e9, .poisson_ratio = 0.28, .density = 2650});
  fluid::GridParameters g;
  g.lower = Vec3(-0.004, -0.004, 0);
  g.upper = Vec3(0.012, 0.004, 0.004);
  g.cells = {4, 2, 1};
  g.coupling_interval = 3;
  g.faces[1] = {fluid::FaceCondition::fixed_pressure, 0.0};
  fluid::Grid grid(g);
  grid.set_inlet({0}, [](double) { return 1e-7; });
  Sim sim(table, contact::HertzMindlin{},
          bond::TimoshenkoBeam({.youngs_modulus = 1e9, .tensile_strength = 1e5, .shear_strength = 1e5}), drag::Gidaspow{},
          integrate::SymplecticEuler{}, std::move(grid));
  for (int k = 0; k < 4; ++k) {
    sim.add_particle({.position = Vec3(0.00205 * k, 0, 0.0011), .radius = 1e-3});
  }
  sim.create_bonds();
  sim.add_wall(PlaneWall::fixed(Vec3::Zero(), Vec3::UnitZ(), 0));
  sim.add_wall(PlaneWall::servo(Vec3(0, 0, 0.0022), -Vec3::UnitZ(), 0, {.target_stress = 1e4, .area = 1e-5, .max_speed = 0.1}));
  sim.add_load({.id = 3, .force = Vec3(0.5, 0, 0)});
  sim.set_gravity(Vec3(0, 0, -9.81));
  sim.set_timestep(0.2 * sim.timestep_limits().critical());
  sim.run(10);
  return sim;
}

const Sim& base() {
  static const Sim sim = make();
  return sim;
}
const std::string& good() {
  static const std::string bytes = base().checkpoint();
  return bytes;
}

std::size_t payload_start(const std::string& file) {
  std::uint64_t tag_length = 0;
  std::memcpy(&tag_length, file.data() + archive::fixed_header_bytes, 8);
  return archive::fixed_header_bytes + 8 + static_cast<std::size_t>(tag_length);
}

void try_restore(const std::string& bytes) {
  Sim sim = base();
  try {
    sim.restore(bytes, "fuzz");
  } catch (const CheckpointError&) {
    return;
  }
  try {
    sim.run(2);  // a restored state must be safe to step; it may be unphysical and say so
  } catch (const InputError&) {
  } catch (const InstabilityError&) {
  } catch (const std::runtime_error&) {  // the fluid solver's singular or non-finite pressure
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try_restore(std::string(reinterpret_cast<const char*>(data), size));

  std::string edited = good();
  const std::size_t start = payload_start(edited);
  const std::size_t payload = edited.size() - start;
  std::size_t k = 0;
  if (size >= 4) {  // the first four bytes: where to cut the payload (beyond its length: no cut)
    std::uint32_t cut = 0;
    std::memcpy(&cut, data, 4);
    if (cut < payload) {
      edited.resize(start + cut);
    }
    k = 4;
  }
  for (; k + 3 <= size; k += 3) {  // then (offset: 2 bytes, value) triples
    const std::size_t at = start + (static_cast<std::size_t>(data[k]) | static_cast<std::size_t>(data[k + 1]) << 8) % payload;
    if (at < edited.size()) {
      edited[at] = static_cast<char>(edited[at] ^ data[k + 2]);
    }
  }
  const std::uint64_t length = edited.size() - start;
  const std::uint64_t sum = archive::fnv1a(std::string_view(edited).substr(start));
  std::memcpy(edited.data() + 16, &length, 8);
  std::memcpy(edited.data() + 24, &sum, 8);
  try_restore(edited);
  return 0;
}
