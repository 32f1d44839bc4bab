// pack_slab: packs the study's rock slab (300 x 300 x 10 mm, radii uniform by number in [0.5, 2] mm),
// carves its injection hole, bonds it, and reports what the packing reached: particle count, porosity,
// largest overlap, coordination numbers, bond count and the wall time. Writes the slab as VTK.
//
//   pack_slab [--side L] [--porosity N] [--seed S] [--hole D] [--output DIR]

#include "common/cli.hpp"

#include <breccia/breccia.hpp>
#include <breccia/io/vtk_bonds.hpp>
#include <breccia/lab/rock.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

using namespace breccia;

int main(int argc, char** argv) try {
  double side = 0.3, porosity = 0.397, hole = 0.025;
  std::uint64_t seed = 1;
  std::filesystem::path output = "out/pack_slab";
  for (int k = 1; k < argc; ++k) {
    const std::string option = argv[k];
    if (option == "--help" || option == "-h") {
      std::cout << "usage: pack_slab [--side L] [--porosity N] [--seed S] [--hole D] [--output DIR]\n"
                   "  --side L      square side in m, in [0.05, 0.3]; default 0.3 (the study's slab, 10 mm thick)\n"
                   "  --porosity N  target porosity in [0.39, 0.6]; default 0.397\n"
                   "  --seed S      default 1\n"
                   "  --hole D      diameter of the central hole in m, in [0, side/2]; default 0.025 (the verification case)\n"
                   "  --output DIR  default out/pack_slab\n";
      return 0;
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
    } else {
      breccia::examples::unknown_option("pack_slab", option,
                                        {"--help", "--side", "--porosity", "--seed", "--hole", "--output"});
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
  specimen::Packing pk = specimen::pack(slab, p);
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
  std::filesystem::create_directories(output);
  io::PvdSeries series(output, "slab");
  series.write_frame(0.0, {{"particles", io::particle_grid(sim.particles())}, {"bonds", io::bond_grid(sim)}});
  std::printf("VTK: %s\n", series.collection_path().string().c_str());
  return 0;
} catch (const std::exception& error) {
  std::cerr << error.what() << '\n';
  return 1;
}
