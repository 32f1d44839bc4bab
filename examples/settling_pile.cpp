// settling_pile: polydisperse spheres poured into a box settle under gravity to a dense random packing.
//
// What it shows: Hertz-Mindlin contacts with friction and rolling friction, fixed walls, gravity, the
// automatic neighbour list, and the outputs (VTK series, CSV energies and wall forces, PNG pictures).
// What it checks and prints: the system comes to rest (kinetic energy against the potential energy
// released), the walls carry the whole weight, the solid fraction and coordination number of the bed,
// and the largest overlap.
//
//   settling_pile [--particles N] [--output DIR] [--seed S] [--max-time T] [--youngs-modulus E]
//                 [--checkpoint-every S] [--resume]
//
// Every --checkpoint-every seconds of wall time it writes DIR/checkpoint.brck (the simulation and the
// program's own state: samples, pictures, output series); --resume continues a run from there, to the
// same result as a run that never stopped (--max-time may be changed on resuming). Every output file is written whole under a temporary name
// and renamed, so a killed run leaves no half-written file.

#include "common/cli.hpp"
#include "common/image.hpp"
#include "common/plot.hpp"
#include "common/render.hpp"

#include <breccia/breccia.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <optional>
#include <random>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

using namespace breccia;
namespace ex = breccia::examples;

namespace {

struct Options {
  std::size_t particles = 1500;
  std::filesystem::path output = "out/settling_pile";
  std::uint64_t seed = 1;
  double max_time = 2.0;        // s of simulated time
  double youngs_modulus = 2e7;  // Pa
  double checkpoint_every = 300.0;  // s of wall time; 0: never
  bool resume = false;

  /// What a resumed run must share with the run that wrote the checkpoint.
  template <class Archive, class Self>
  static void fields(Archive& a, Self& s) {
    a(s.particles, s.seed, s.max_time, s.youngs_modulus);
  }
};

void usage() {
  std::cout << "usage: settling_pile [--particles N] [--output DIR] [--seed S] [--max-time T] [--youngs-modulus E]\n"
               "                     [--checkpoint-every S] [--resume]\n"
               "  --particles N       number of spheres, radii uniform in [0.5, 2] mm (default 1500, range [10, 200000])\n"
               "  --output DIR        where the pictures, CSV and VTK files go (default out/settling_pile)\n"
               "  --seed S            random seed of the pour (default 1)\n"
               "  --max-time T        longest simulated time in s (default 2, range (0, 100])\n"
               "  --youngs-modulus E  particle Young's modulus in Pa (default 2e7, range [1e5, 1e11])\n"
               "  --checkpoint-every S  write DIR/checkpoint.brck every S s of wall time (default 300, range [0, 1e6];\n"
               "                      0: never)\n"
               "  --resume            continue the run from DIR/checkpoint.brck (the other options as when it was written)\n";
}

double parse_number(const std::string& option, const std::string& text, double lo, double hi, bool lo_open) {
  return ex::parse_number("settling_pile", option, text, lo, hi, lo_open);
}

Options parse(int argc, char** argv) {
  Options options;
  for (int k = 1; k < argc; ++k) {
    const std::string option = argv[k];
    if (option == "--help" || option == "-h") {
      usage();
      std::exit(0);
    }
    if (option == "--resume") {
      options.resume = true;
      continue;
    }
    if (k + 1 >= argc) {
      throw InputError("settling_pile: option " + option + " needs a value (see --help)");
    }
    const std::string value = argv[++k];
    if (option == "--particles") {
      options.particles = static_cast<std::size_t>(parse_number(option, value, 10, 200000, false));
    } else if (option == "--output") {
      options.output = value;
    } else if (option == "--seed") {
      options.seed = static_cast<std::uint64_t>(parse_number(option, value, 0, 1e18, false));
    } else if (option == "--max-time") {
      options.max_time = parse_number(option, value, 0, 100, true);
    } else if (option == "--youngs-modulus") {
      options.youngs_modulus = parse_number(option, value, 1e5, 1e11, false);
    } else if (option == "--checkpoint-every") {
      options.checkpoint_every = parse_number(option, value, 0, 1e6, false);
    } else {
      ex::unknown_option("settling_pile", option,
                         {"--help", "--resume", "--particles", "--output", "--seed", "--max-time", "--youngs-modulus",
                          "--checkpoint-every"});
    }
  }
  return options;
}

// Volume fraction of solid in a box, by sampling points on a regular grid.
double solid_fraction(const ParticleStore& particles, const Vec3& lo, const Vec3& hi, int samples_per_side) {
  const double r_max = *std::max_element(particles.radius().begin(), particles.radius().end());
  const double cell = 2 * r_max;
  const Vec3 extent = hi - lo;
  const int nx = std::max(1, static_cast<int>(extent.x() / cell) + 2);
  const int ny = std::max(1, static_cast<int>(extent.y() / cell) + 2);
  const int nz = std::max(1, static_cast<int>(extent.z() / cell) + 2);
  std::vector<std::vector<std::size_t>> grid(static_cast<std::size_t>(nx * ny * nz));
  const auto index = [&](const Vec3& x, int& cx, int& cy, int& cz) {
    cx = static_cast<int>(std::floor((x.x() - lo.x()) / cell)) + 1;
    cy = static_cast<int>(std::floor((x.y() - lo.y()) / cell)) + 1;
    cz = static_cast<int>(std::floor((x.z() - lo.z()) / cell)) + 1;
    return cx >= 0 && cy >= 0 && cz >= 0 && cx < nx && cy < ny && cz < nz;
  };
  for (std::size_t a = 0; a < particles.size(); ++a) {
    int cx = 0, cy = 0, cz = 0;
    if (index(particles.position()[a], cx, cy, cz)) {
      grid[static_cast<std::size_t>((cz * ny + cy) * nx + cx)].push_back(a);
    }
  }
  std::size_t inside = 0;
  std::size_t total = 0;
  for (int i = 0; i < samples_per_side; ++i) {
    for (int j = 0; j < samples_per_side; ++j) {
      for (int k = 0; k < samples_per_side; ++k) {
        const Vec3 p = lo + Vec3((i + 0.5) / samples_per_side * extent.x(), (j + 0.5) / samples_per_side * extent.y(),
                                 (k + 0.5) / samples_per_side * extent.z());
        int cx = 0, cy = 0, cz = 0;
        index(p, cx, cy, cz);
        bool hit = false;
        for (int dz = -1; dz <= 1 && !hit; ++dz) {
          for (int dy = -1; dy <= 1 && !hit; ++dy) {
            for (int dx = -1; dx <= 1 && !hit; ++dx) {
              const int gx = cx + dx, gy = cy + dy, gz = cz + dz;
              if (gx < 0 || gy < 0 || gz < 0 || gx >= nx || gy >= ny || gz >= nz) {
                continue;
              }
              for (const std::size_t a : grid[static_cast<std::size_t>((gz * ny + gy) * nx + gx)]) {
                const double r = particles.radius()[a];
                if ((particles.position()[a] - p).squaredNorm() < r * r) {
                  hit = true;
                  break;
                }
              }
            }
          }
        }
        inside += hit ? 1 : 0;
        ++total;
      }
    }
  }
  return static_cast<double>(inside) / static_cast<double>(total);
}

}  // namespace

int main(int argc, char** argv) try {
  const Options options = parse(argc, argv);
  const auto wall_clock = std::chrono::steady_clock::now();

  // ------------------------------------------------------------------ inputs
  const double r_min = 0.5e-3, r_max = 2e-3;  // m, radii uniform by number (as in the study's rock)
  const double side = 40e-3;                  // square box, m
  const double g = 9.81;
  const double frame_interval = 0.05;         // s between VTK frames
  const double rest_ratio = 1e-8;             // "at rest": kinetic energy below this fraction of the energy released

  // ------------------------------------------------------------------ materials
  MaterialTable materials;
  const MaterialIndex beads = materials.add({.name = "beads", .youngs_modulus = options.youngs_modulus,
                                             .poisson_ratio = 0.25, .density = 2500, .restitution = 0.5,
                                             .sliding_friction = 0.5, .rolling_friction = 0.05});
  const MaterialIndex box = materials.add({.name = "box", .youngs_modulus = options.youngs_modulus,
                                           .poisson_ratio = 0.3, .density = 1200});
  materials.set_interaction(beads, box, {.restitution = 0.5, .sliding_friction = 0.3, .rolling_friction = 0.05});

  Simulation<> sim(materials);

  // ------------------------------------------------------------------ discretisation: a loose, jittered pour
  std::mt19937_64 rng(options.seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const double spacing = 2.2 * r_max;
  const auto per_row = static_cast<std::size_t>(side / spacing);
  std::size_t placed = 0;
  for (std::size_t layer = 0; placed < options.particles; ++layer) {
    for (std::size_t i = 0; i < per_row && placed < options.particles; ++i) {
      for (std::size_t j = 0; j < per_row && placed < options.particles; ++j) {
        const double jitter = 0.05 * r_max;
        const Vec3 centre((i + 0.5) * spacing + jitter * (2 * unit(rng) - 1), (j + 0.5) * spacing + jitter * (2 * unit(rng) - 1),
                          r_max + 0.2e-3 + layer * spacing);
        sim.add_particle({.position = centre, .radius = r_min + (r_max - r_min) * unit(rng), .material = beads,
                          .velocity = 0.05 * Vec3(2 * unit(rng) - 1, 2 * unit(rng) - 1, 2 * unit(rng) - 1)});
        ++placed;
      }
    }
  }
  double top = 0;
  for (const Vec3& x : sim.particles().position()) {
    top = std::max(top, x.z() + r_max);
  }

  // ------------------------------------------------------------------ boundary conditions
  sim.add_wall(PlaneWall::fixed(Vec3::Zero(), Vec3::UnitZ(), box));  // floor: wall 0
  sim.add_wall(PlaneWall::fixed(Vec3::Zero(), Vec3::UnitX(), box));
  sim.add_wall(PlaneWall::fixed(Vec3(side, 0, 0), -Vec3::UnitX(), box));
  sim.add_wall(PlaneWall::fixed(Vec3::Zero(), Vec3::UnitY(), box));
  sim.add_wall(PlaneWall::fixed(Vec3(0, side, 0), -Vec3::UnitY(), box));
  sim.set_gravity(Vec3(0, 0, -g));
  sim.set_expected_impact_speed(std::sqrt(2 * g * top));
  const TimestepLimits limits = sim.timestep_limits();
  sim.set_timestep(limits.recommended());

  std::filesystem::create_directories(options.output);
  std::cout << "settling_pile: " << sim.particles().size() << " spheres, radii " << r_min * 1e3 << "-" << r_max * 1e3
            << " mm, E = " << options.youngs_modulus << " Pa, in a " << side * 1e3 << " mm square box, poured from "
            << top * 1e3 << " mm\n"
            << "  time step " << sim.timestep() << " s (critical " << limits.critical() << " s: " << limits.governing()
            << ")\n  output in " << options.output.string() << "\n";

  // ------------------------------------------------------------------ run
  io::PvdSeries series(options.output, "pile");
  const auto write_frame = [&] {
    series.write_frame(sim.time(), {{"particles", io::particle_grid(sim.particles())},
                                    {"walls", io::wall_grid(sim.walls(), 0.5 * side)}});
  };
  double start = sim.energies().gravitational;
  double weight = 0;
  for (const double m : sim.particles().mass()) {
    weight += m * g;
  }
  std::vector<double> times, kinetic;
  // Front views (looking along +y) coloured by radius; three of them make the sequence picture.
  const auto picture = [&](double height, int width, const std::string& caption) {
    return ex::render_front(sim.particles(), {.lo = Vec3(0, 0, 0), .hi = Vec3(side, side, height), .width = width,
                                              .caption = caption},
                            [&](std::size_t a) {
                              return ex::colour_map((sim.particles().radius()[a] - r_min) / (r_max - r_min));
                            });
  };
  const int panel = 300;
  std::vector<ex::Image> panels;
  double next_frame = frame_interval;
  bool falling_picture = false;
  double ratio = 1.0;
  double released = 0.0;
  // The program's state beside the simulation's, in the order a checkpoint holds it.
  std::size_t csv_rows = 0;
  const auto program_state = [&](auto& archive, auto& self) {
    archive(self.options, self.series, self.csv_rows, self.start, self.times, self.kinetic, self.panels,
            self.next_frame, self.falling_picture, self.ratio, self.released);
  };
  struct State {
    Options& options;
    io::PvdSeries& series;
    std::size_t& csv_rows;
    double& start;
    std::vector<double>& times;
    std::vector<double>& kinetic;
    std::vector<ex::Image>& panels;
    double& next_frame;
    bool& falling_picture;
    double& ratio;
    double& released;
  };
  Options saved = options;
  State state{saved, series, csv_rows, start, times, kinetic, panels, next_frame, falling_picture, ratio, released};
  const std::filesystem::path checkpoint_path = options.output / "checkpoint.brck";
  std::optional<io::TimeSeries> csv;  // energies and the five walls' forces
  if (options.resume) {
    io::load_checkpoint(sim, checkpoint_path, [&](archive::Reader& r) { program_state(r, state); });
    // --max-time may differ: a resumed run may go on longer (or shorter) than the first one meant to.
    if (saved.particles != options.particles || saved.seed != options.seed ||
        saved.youngs_modulus != options.youngs_modulus) {
      throw InputError("settling_pile: --resume: " + checkpoint_path.string() + " was written by a run with --particles " +
                       std::to_string(saved.particles) + " --seed " + std::to_string(saved.seed) + " --youngs-modulus " +
                       detail::format_number(saved.youngs_modulus) + "; give the same options to resume it");
    }
    csv.emplace(options.output / "energies.csv", sim, csv_rows);
    std::cout << "  resumed from " << checkpoint_path.string() << " at step " << sim.step_count() << ", t = "
              << sim.time() << " s\n";
  } else {
    csv.emplace(options.output / "energies.csv", sim);
    write_frame();
    panels.push_back(picture(top, panel, "t = 0 s: poured"));
  }
  const auto save = [&] {
    csv->csv().flush();  // the series on disk holds at least the rows the checkpoint counts
    csv_rows = csv->csv().rows();
    io::save_checkpoint(sim, checkpoint_path, [&](archive::Writer& w) { program_state(w, std::as_const(state)); });
  };
  io::ProgressLine progress(static_cast<std::uint64_t>(options.max_time / sim.timestep()));
  progress.set_first_step(sim.step_count());
  auto last_checkpoint = std::chrono::steady_clock::now();
  while (sim.time() < options.max_time) {
    sim.run(200);
    const Energies e = sim.energies();
    released = start - e.gravitational;
    ratio = released > 0 ? e.kinetic() / released : 1.0;
    csv->write(sim);
    times.push_back(sim.time());
    kinetic.push_back(e.kinetic());
    progress.update(sim.step_count(), sim.time());
    if (sim.time() >= next_frame) {
      write_frame();
      next_frame += frame_interval;
    }
    if (!falling_picture && sim.time() >= 0.1) {
      panels.push_back(picture(top, panel, "t = " + detail::format_number(std::round(sim.time() * 1e3) / 1e3) + " s: landing"));
      falling_picture = true;
    }
    if (sim.time() > 0.2 && ratio < rest_ratio) {
      break;
    }
    if (options.checkpoint_every > 0 &&
        std::chrono::duration<double>(std::chrono::steady_clock::now() - last_checkpoint).count() >= options.checkpoint_every) {
      save();
      last_checkpoint = std::chrono::steady_clock::now();
    }
  }
  write_frame();

  // ------------------------------------------------------------------ results
  const ParticleStore& p = sim.particles();
  std::vector<double> tops;
  for (std::size_t a = 0; a < p.size(); ++a) {
    tops.push_back(p.position()[a].z() + p.radius()[a]);
  }
  std::sort(tops.begin(), tops.end());
  const double bed = tops[static_cast<std::size_t>(0.95 * static_cast<double>(tops.size() - 1))];
  const double margin = 2 * 2 * r_max;
  const double fraction = solid_fraction(p, Vec3(margin, margin, margin), Vec3(side - margin, side - margin, 0.7 * bed), 80);
  double largest_overlap = 0;  // relative to the smaller radius
  {
    VerletList touching(1e-12);
    touching.build(p);
    for (const PairIndex& pair : touching.pairs()) {
      const double d = (p.position()[pair.j] - p.position()[pair.i]).norm();
      const double overlap = p.radius()[pair.i] + p.radius()[pair.j] - d;
      largest_overlap = std::max(largest_overlap, overlap / std::min(p.radius()[pair.i], p.radius()[pair.j]));
    }
  }
  double carried = 0;
  for (const PlaneWall& wall : sim.walls()) {
    carried -= wall.force().z();
  }
  const std::string final_caption = "t = " + detail::format_number(std::round(sim.time() * 1e3) / 1e3) + " s: at rest";
  panels.push_back(picture(top, panel, final_caption));
  ex::Image sequence(panel * static_cast<int>(panels.size()) + 10 * static_cast<int>(panels.size() - 1),
                     panels.front().height() + 40);
  for (std::size_t k = 0; k < panels.size(); ++k) {
    sequence.paste(panels[k], static_cast<int>(k) * (panel + 10), 40);
  }
  ex::colour_bar(sequence, r_min * 1e3, r_max * 1e3, "particle radius (mm)");
  sequence.write_png(options.output / "pile_sequence.png");
  ex::Image final_view = picture(1.15 * tops.back(), 800, final_caption + ", solid fraction " +
                                                             detail::format_number(std::round(fraction * 1000) / 1000));
  ex::colour_bar(final_view, r_min * 1e3, r_max * 1e3, "particle radius (mm)");
  final_view.write_png(options.output / "pile_final.png");
  ex::Plot plot("Settling pile: kinetic energy", "time (s)", "kinetic energy (J)");
  plot.set_log_y(true);
  plot.add({.x = times, .y = kinetic, .label = "translational + rotational"});
  plot.add_reference({rest_ratio * released, ex::Colour{214, 39, 40}, "rest criterion: 1e-8 of energy released"});
  plot.write_png(options.output / "kinetic_energy.png");

  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_clock).count();
  std::printf("\nsettled after %.3f s of simulated time, %llu steps, %.1f s wall time (%.3g particle-steps/s)\n",
              sim.time(), static_cast<unsigned long long>(sim.step_count()), seconds,
              static_cast<double>(sim.step_count()) * static_cast<double>(p.size()) / seconds);
  std::printf("  at rest:            kinetic energy / potential energy released = %.3g (%s %.0e)\n", ratio,
              ratio < rest_ratio ? "below" : "NOT below", rest_ratio);
  std::printf("  force balance:      walls carry %.6f N of the weight %.6f N (%.2e relative)\n", carried, weight,
              carried / weight - 1);
  std::printf("  floor / side walls: %.1f %% / %.1f %% of the weight (the side walls by friction)\n",
              100 * sim.walls()[0].normal_force() / weight, 100 * (1 - sim.walls()[0].normal_force() / weight));
  std::printf("  solid fraction:     %.3f in the core of the bed (bed height %.1f mm)\n", fraction, bed * 1e3);
  std::printf("  coordination:       %.2f contacts per particle (%zu particle contacts)\n",
              2.0 * static_cast<double>(sim.contact_count()) / static_cast<double>(p.size()), sim.contact_count());
  std::printf("  largest overlap:    %.2f %% of the smaller radius\n", 100 * largest_overlap);
  std::printf("  pictures:           %s/pile_sequence.png, pile_final.png, kinetic_energy.png\n",
              options.output.string().c_str());
  std::printf("  data:               %s/energies.csv, %s (open in ParaView)\n", options.output.string().c_str(),
              series.collection_path().string().c_str());
  return ratio < rest_ratio ? 0 : 2;
} catch (const std::exception& error) {
  std::cerr << error.what() << '\n';
  return 1;
}
