// pack_slab: packs the study's rock slab (300 x 300 x 10 mm, radii uniform by number in [0.5, 2] mm),
// carves its injection hole, bonds it, and reports what the packing reached: particle count, porosity,
// largest overlap, coordination numbers, bond count and the wall time. Writes the slab as VTK.
//
//   pack_slab [--side L] [--porosity N] [--seed S] [--hole D] [--output DIR]
//             [--checkpoint-every S] [--resume] [--max-stages K]
//
// Between two growth stages the packer's state goes to DIR/packing.brck, at most every --checkpoint-every
// seconds of wall time (written whole under a temporary name and renamed). With --resume a packing of
// the same slab, porosity and seed goes on from it, to the same spheres, bit for bit, as a run that never
// stopped; a checkpoint of another packing, or one that cannot be read, is named and the packing starts
// afresh.

#include "common/cli.hpp"

#include <breccia/breccia.hpp>
#include <breccia/core/archive.hpp>
#include <breccia/io/checkpoint.hpp>
#include <breccia/io/vtk_bonds.hpp>
#include <breccia/lab/rock.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

using namespace breccia;

namespace {

constexpr const char* checkpoint_tag = "breccia pack_slab checkpoint (packing stage)";

// The packing stage in a checkpoint written for this signature, or nothing (with the reason printed).
std::optional<specimen::PackingStage> read_stage(const std::filesystem::path& path, const std::string& signature) {
  if (!std::filesystem::exists(path)) {
    std::printf("no checkpoint %s: the packing starts afresh\n", path.string().c_str());
    return std::nullopt;
  }
  try {
    std::optional<specimen::PackingStage> stage;
    io::load_archive_file(path, checkpoint_tag, "a pack_slab checkpoint", [&](archive::Reader& r) {
      std::string written_for;
      r.begin_section("SIGN");
      r(written_for);
      r.end_section();
      if (written_for != signature) {
        std::printf("checkpoint %s was written for another packing (%s, not %s): the packing starts afresh\n",
                    path.string().c_str(), written_for.c_str(), signature.c_str());
        r.begin_section("STAG");  // not read: another packing's stage
        r.skip_section();
        r.end_section();
        return;
      }
      stage.emplace();
      r.begin_section("STAG");
      r(*stage);
      r.end_section();
    });
    return stage;
  } catch (const CheckpointError& e) {
    std::printf("%s; the packing starts afresh\n", e.what());
    return std::nullopt;
  }
}

void write_stage(const std::filesystem::path& path, const std::string& signature, const specimen::PackingStage& stage) {
  io::save_archive_file(path, checkpoint_tag, [&](archive::Writer& w) {
    w.begin_section("SIGN");
    w(signature);
    w.end_section();
    w.begin_section("STAG");
    w(stage);
    w.end_section();
  });
}

// Thrown out of the packer after --max-stages stages (their checkpoint written).
struct StopAfterStages {
  std::uint64_t stages;
};

}  // namespace

int main(int argc, char** argv) try {
  double side = 0.3, porosity = 0.397, hole = 0.025, checkpoint_every = 60.0;
  std::uint64_t seed = 1, max_stages = 0;
  bool resume = false;
  std::filesystem::path output = "out/pack_slab";
  for (int k = 1; k < argc; ++k) {
    const std::string option = argv[k];
    if (option == "--help" || option == "-h") {
      std::cout << "usage: pack_slab [--side L] [--porosity N] [--seed S] [--hole D] [--output DIR]\n"
                   "                 [--checkpoint-every S] [--resume] [--max-stages K]\n"
                   "  --side L      square side in m, in [0.05, 0.3]; default 0.3 (the study's slab, 10 mm thick)\n"
                   "  --porosity N  target porosity in [0.39, 0.6]; default 0.397\n"
                   "  --seed S      default 1\n"
                   "  --hole D      diameter of the central hole in m, in [0, side/2]; default 0.025 (the verification case)\n"
                   "  --output DIR  default out/pack_slab\n"
                   "  --checkpoint-every S   the packer's state goes to DIR/packing.brck after a growth stage once S s of\n"
                   "                wall time have passed since the last, in [0, 1e6] (0: after every stage); default 60\n"
                   "  --resume      go on from DIR/packing.brck when it was written for the same slab, porosity and seed\n"
                   "                (to the same spheres, bit for bit); otherwise start afresh\n"
                   "  --max-stages K   stop after K growth stages in all, their checkpoint written, in [1, 1e6] (to run a\n"
                   "                packing in pieces); default: no limit\n";
      return 0;
    }
    if (option == "--resume") {
      resume = true;
      continue;
    }
    if (k + 1 >= argc) {
      throw InputError("pack_slab: option " + option + " needs a value (see --help)");
    }
    const std::string text = argv[++k];
    const auto check = [&](double lo, double hi) { return examples::parse_number("pack_slab", option, text, lo, hi); };
    if (option == "--side") {
      side = check(0.05, 0.3);
    } else if (option == "--porosity") {
      porosity = check(0.39, 0.6);
    } else if (option == "--seed") {
      seed = static_cast<std::uint64_t>(check(0, 1e18));
    } else if (option == "--hole") {
      hole = check(0.0, 0.15);
    } else if (option == "--output") {
      output = text;
    } else if (option == "--checkpoint-every") {
      checkpoint_every = check(0.0, 1e6);
    } else if (option == "--max-stages") {
      max_stages = static_cast<std::uint64_t>(check(1.0, 1e6));
    } else {
      breccia::examples::unknown_option("pack_slab", option,
                                        {"--help", "--side", "--porosity", "--seed", "--hole", "--output",
                                         "--checkpoint-every", "--resume", "--max-stages"});
    }
  }
  if (hole > side / 2) {
    throw InputError("pack_slab: --hole = " + detail::format_number(hole) + " m exceeds half the side (" +
                     detail::format_number(side / 2) + " m)");
  }
  const specimen::Box slab(Vec3(-side / 2, -side / 2, 0.0), Vec3(side / 2, side / 2, 0.01));
  specimen::PackingParameters p;
  p.porosity = porosity;
  p.seed = seed;
  std::filesystem::create_directories(output);
  const std::filesystem::path checkpoint = output / "packing.brck";
  const std::string signature = "slab side " + detail::format_number(side) + " m, porosity " +
                                detail::format_number(porosity) + ", seed " + std::to_string(seed);
  std::optional<specimen::PackingStage> from;
  if (resume) {
    from = read_stage(checkpoint, signature);
    if (from) {
      std::printf("resumed from %s after %llu growth stages (%llu FIRE iterations)\n", checkpoint.string().c_str(),
                  static_cast<unsigned long long>(from->stages), static_cast<unsigned long long>(from->iterations));
    }
  }
  auto last_written = std::chrono::steady_clock::now();
  specimen::PackingProgress progress;
  progress.resume = from ? &*from : nullptr;
  progress.after_stage = [&](const specimen::PackingStage& stage) {
    const bool stop = max_stages > 0 && stage.stages >= max_stages;
    const auto now = std::chrono::steady_clock::now();
    if (stop || std::chrono::duration<double>(now - last_written).count() >= checkpoint_every) {
      write_stage(checkpoint, signature, stage);
      last_written = now;
    }
    if (stop) {
      throw StopAfterStages{stage.stages};
    }
  };
  specimen::Packing pk;
  try {
    pk = specimen::pack(slab, p, progress);
  } catch (const StopAfterStages& s) {
    std::printf("stopped after %llu growth stages (--max-stages); checkpoint %s: go on with --resume\n",
                static_cast<unsigned long long>(s.stages), checkpoint.string().c_str());
    return 0;
  }
  const specimen::PackingReport& r = pk.report;
  std::printf("slab %.0f x %.0f x 10 mm: %zu spheres (%zu drawn, %zu floaters removed), porosity %.4f, largest overlap "
              "%.3f %% of the smaller radius (mean over overlapping pairs %.4f %%), coordination %.2f touching (gap < 1 %% "
              "of the smaller radius), %.2f within the bonding reach; %zu FIRE iterations in %zu growth stages, %.1f s\n",
              side * 1e3, side * 1e3, r.count, r.drawn, r.floaters_removed, r.porosity, 100 * r.max_overlap,
              100 * r.mean_contact_overlap, r.coordination_touching, r.coordination_bonding, r.iterations, r.stages,
              r.seconds);
  std::size_t carved = 0;
  if (hole > 0.0) {
    const std::vector<specimen::Hole> holes{{0.0, 0.0, hole / 2}};
    carved = specimen::carve_holes(pk.spheres, holes);
    carved += specimen::remove_floaters(pk.spheres, p.contact_radius_multiplier);  // those the hole cut loose
  }
  const auto started = std::chrono::steady_clock::now();
  const lab::RockSimulation sim = lab::make_rock_simulation(pk.spheres, lab::study_table4());
  const lab::BondingReport b = lab::bonding_report(sim);
  std::printf("hole %.0f mm: %zu spheres removed (with those it left floating); bonded (lambda_c 1.1): %zu bonds, coordination %.2f, %zu particles "
              "without a bond, %zu to %zu bonds per particle, %.1f s\n",
              hole * 1e3, carved, b.bonds, b.coordination, b.unbonded, b.min_bonds, b.max_bonds,
              std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count());
  io::PvdSeries series(output, "slab");
  series.write_frame(0.0, {{"particles", io::particle_grid(sim.particles())}, {"bonds", io::bond_grid(sim)}});
  std::printf("VTK: %s\n", series.collection_path().string().c_str());
  return 0;
} catch (const std::exception& error) {
  std::cerr << error.what() << '\n';
  return 1;
}
