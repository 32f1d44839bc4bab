#ifndef BRECCIA_IO_CHECKPOINT_HPP
#define BRECCIA_IO_CHECKPOINT_HPP

/// Checkpoint files: Simulation::checkpoint() written under a temporary name and renamed into place
/// (so a run killed while writing leaves the previous checkpoint whole), and read back into a
/// simulation made the same way. The format is core/archive.hpp's.
///
///     io::save_checkpoint(sim, "out/run.ckpt");
///     ...                                         // later, in a new process:
///     Simulation<...> sim = make_the_same_way();  // same laws, same materials
///     io::load_checkpoint(sim, "out/run.ckpt");   // goes on as if it had not stopped

#include "breccia/core/archive.hpp"
#include "breccia/io/atomic_file.hpp"

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

namespace breccia::io {

/// Writes sim's checkpoint to path (through path + ".tmp").
template <class Sim>
void save_checkpoint(const Sim& sim, const std::filesystem::path& path) {
  const std::string bytes = sim.checkpoint();
  write_atomically(path, [&](std::ostream& out) { out.write(bytes.data(), static_cast<std::streamsize>(bytes.size())); });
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

/// Replaces sim's state by the checkpoint in path. Throws CheckpointError (sim unchanged) when the file
/// is missing, truncated, damaged, of another format version, or from another kind of simulation.
template <class Sim>
void load_checkpoint(Sim& sim, const std::filesystem::path& path) {
  sim.restore(read_checkpoint_file(path), path.string());
}

}  // namespace breccia::io

#endif  // BRECCIA_IO_CHECKPOINT_HPP
