#ifndef BRECCIA_IO_CHECKPOINT_HPP
#define BRECCIA_IO_CHECKPOINT_HPP

/// Checkpoint files: a simulation's checkpoint (Simulation::checkpoint()) and, optionally, the state
/// of the program that runs it (its output series, the samples it has gathered, its counters), in one
/// file written under a temporary name and renamed into place, so that a run killed while writing
/// keeps its previous checkpoint whole. Reading it back into a simulation made the same way continues
/// the run to the last bit. The format is core/archive.hpp's: sections 'SIMU' (the simulation's
/// checkpoint, itself checked) and 'PROG' (what the program wrote, empty if nothing).
///
///     io::save_checkpoint(sim, "out/run.brck", [&](archive::Writer& w) { w(samples, series); });
///     ...                                         // later, in a new process:
///     Simulation<...> sim = make_the_same_way();  // same laws, same materials
///     io::load_checkpoint(sim, "out/run.brck", [&](archive::Reader& r) { r(samples, series); });

#include "breccia/core/archive.hpp"
#include "breccia/io/atomic_file.hpp"

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <string_view>

namespace breccia::io {

/// The type tag of the file's outer archive.
inline constexpr const char* checkpoint_file_tag = "breccia checkpoint file (simulation + program)";

/// Writes an archive file (core/archive.hpp) with the given type tag and what body(archive::Writer&)
/// writes, to path through path + ".tmp". The checkpoints below are such files; a program may write its
/// own (pack_slab's packing stages).
template <class Body>
void save_archive_file(const std::filesystem::path& path, std::string_view type_tag, Body&& body) {
  archive::Writer w;
  body(w);
  const std::string bytes = w.file(type_tag);
  write_atomically(path, [&](std::ostream& out) { out.write(bytes.data(), static_cast<std::streamsize>(bytes.size())); });
}

/// Writes sim's checkpoint, and what program(archive::Writer&) adds, to path (through path + ".tmp").
template <class Sim, class Program>
void save_checkpoint(const Sim& sim, const std::filesystem::path& path, Program&& program) {
  save_archive_file(path, checkpoint_file_tag, [&](archive::Writer& w) {
    w.begin_section("SIMU");
    w(sim.checkpoint());
    w.end_section();
    w.begin_section("PROG");
    program(w);
    w.end_section();
  });
}

template <class Sim>
void save_checkpoint(const Sim& sim, const std::filesystem::path& path) {
  save_checkpoint(sim, path, [](archive::Writer&) {});
}

/// The bytes of a file; throws CheckpointError if it cannot be read.
[[nodiscard]] inline std::string read_checkpoint_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    throw CheckpointError("breccia: checkpoint " + path.string() + " cannot be opened for reading");
  }
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) {
    throw CheckpointError("breccia: checkpoint " + path.string() + " could not be read to its end");
  }
  return bytes;
}

/// Reads an archive file written by save_archive_file with this type tag: body(archive::Reader&) reads
/// its contents. Throws CheckpointError when the file is missing, truncated, damaged, of another format
/// version, of another type (named as `kind`), or has bytes left after what body read.
template <class Body>
void load_archive_file(const std::filesystem::path& path, std::string_view type_tag, std::string_view kind,
                       Body&& body) {
  const std::string file = read_checkpoint_file(path);
  archive::Reader r(file, path.string());
  if (r.type_tag() != type_tag) {
    r.fail("is not " + std::string(kind) + " (its type is '" + r.type_tag() + "')");
  }
  body(r);
  if (!r.at_end()) {
    r.fail("has bytes after its last section");
  }
}

/// Replaces sim's state by the checkpoint in path, and lets program(archive::Reader&) read what it
/// wrote. Throws CheckpointError when the file is missing, truncated, damaged, of another format
/// version, or from another kind of simulation; sim is then unchanged. (The simulation is restored
/// into a copy, which replaces sim only when the whole file has been read. The program's callback
/// runs before the file's last checks: one whose variables must stay as they were on a failure
/// reads into copies of them.)
template <class Sim, class Program>
void load_checkpoint(Sim& sim, const std::filesystem::path& path, Program&& program) {
  Sim restored = sim;
  load_archive_file(path, checkpoint_file_tag, "a checkpoint file of io::save_checkpoint", [&](archive::Reader& r) {
    std::string simulation;
    r.begin_section("SIMU");
    r(simulation);
    r.end_section();
    restored.restore(simulation, path.string());
    r.begin_section("PROG");
    program(r);
    r.end_section();
  });
  sim = std::move(restored);
}

template <class Sim>
void load_checkpoint(Sim& sim, const std::filesystem::path& path) {
  load_checkpoint(sim, path, [](archive::Reader& r) { r.skip_section(); });
}

}  // namespace breccia::io

#endif  // BRECCIA_IO_CHECKPOINT_HPP
