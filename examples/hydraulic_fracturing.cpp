// hydraulic_fracturing: the study's hydraulic-fracturing cases (its sections 3.2.2, 4.1 and 4.2). A
// slab of bonded rock (300 x 300 x 10 mm, radii uniform in [0.5, 2] mm) with one or two holes through
// its thickness is confined on its four edges to sigma_x, sigma_y (the case's confinement.edges:
// frictionless walls moved by a stress controller, or flat jacks that load the edges' particles), between
// two fixed frictionless walls on its faces; then water is injected into the
// holes at the inlet velocity through a fluid grid coupled to the particles, the slab's edges drained.
// The case's "flow" picks the liquid's model (docs/fluid.md): "rock" (the default) keeps the liquid out
// of intact rock (matrix permeability), makes each borehole one compressible node with the injection
// system's volume, gives broken bonds cubic-law cracks, and loads the walls' particles with the drop from
// the borehole into the rock; "packing" is the study's (Gidaspow drag through the particle packing, the
// pressure's gradient, the holes' whole pressure on their walls' particles). The run
// stops a tenth of its injection window after a fracture from a hole has reached the slab's edge, or
// after the highest pressure if that comes later (so that the pressure's fall is recorded), or at the
// case's max_time.
//
//   hydraulic_fracturing [--size small|full] [--output DIR] [--timestep-fraction F] [--table-only]
//                        [CASE.json ...]          (--help lists all)
//
// A case is a JSON file (examples/inputs/, read by examples/common/fracturing_case.hpp); without one the
// verification case runs in both flow models (verification.json, the rock model; verification_packing.json,
// the study's packing model), and their figures are printed side by side. --size full is the case as written; --size small (the default) keeps the
// physics and cuts the slab to 100 x 100 mm around its centre (the same thickness, radii, holes, cells,
// fluid, stresses and inlet velocity), with the case's times divided by 3 and a porosity of at least
// 0.405 (the smaller square jams below it).
//
// Outputs per case, in DIR/<size>/<case>/: pressure.csv and pressure.png (borehole pressure against
// time), damage.csv and damage.png (damage ratio D_r, globally and between the holes), fracture_<k>.png
// (the slab from above, particles coloured by damage, broken bonds marked, holes and sigma1 drawn),
// fracture_sequence.png, fluid.csv (every fluid solve), the VTK series slab.pvd (particles with their
// damage, breaks, the fluid grid) and summary.json. After every case, DIR/<size>/cases.md tables all
// cases found there beside the study's figures and the Hubbert-Willis estimate. A call that runs more
// than one case ends by printing their figures side by side.
//
// A case writes checkpoint.brck in its folder every --checkpoint-every seconds of wall time (default
// 600), and removes it when it finishes. Run again with --resume, a case goes on from its checkpoint
// and writes the same files as a run that never stopped; a case that finished with the same case file
// and options is left as it is. --stop-at T stops each case with a checkpoint at simulated time T, to
// split a long run into pieces.

#include "common/cli.hpp"
#include "common/fracturing_case.hpp"
#include "common/image.hpp"
#include "common/plot.hpp"
#include "common/render.hpp"

#include <breccia/breccia.hpp>
#include <breccia/io/checkpoint.hpp>
#include <breccia/io/fluid_output.hpp>
#include <breccia/io/progress.hpp>
#include <breccia/io/vtk_bonds.hpp>
#include <breccia/lab/borehole.hpp>
#include <breccia/lab/confinement.hpp>
#include <breccia/lab/calibration.hpp>
#include <breccia/lab/fractures.hpp>
#include <breccia/lab/fracturing.hpp>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <limits>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#ifndef BRECCIA_EXAMPLE_INPUTS
#define BRECCIA_EXAMPLE_INPUTS "examples/inputs"
#endif

using namespace breccia;
namespace ex = breccia::examples;
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr double small_side = 0.1;     // m: the square a small case keeps
constexpr double small_time_scale = 3;  // a small case's times are the case's divided by this
// The 100 mm square jams below this porosity (0.400 jams; the full slab packs to 0.397): a small case
// packs to the larger of this and the case's.
constexpr double small_min_porosity = 0.405;
// A breakdown is a peak of the borehole pressure followed by a fall of at least this fraction of it, with
// a main fracture from a hole (the pressure's plateau without fracture wanders by about 0.3 %; its first
// overshoot, before it settles, can fall by 4 % without a fracture).
constexpr double breakdown_drop = 0.02;

struct Options {
  std::string size = "small";
  fs::path output = "out/hydraulic_fracturing";
  double timestep_fraction = 0.5;
  double confinement_damping = 0.7;
  double servo_speed = 0.5;
  double sample_every = 2e-6;
  int pictures = 8;
  double checkpoint_every = 600.0;                          // s of wall time between checkpoints; 0: none
  bool resume = false;                                      // go on from each case's checkpoint
  double stop_at = std::numeric_limits<double>::infinity();  // s of simulated time: checkpoint and stop
  bool table_only = false;
  std::vector<fs::path> cases;
};

Options parse(int argc, char** argv) {
  Options o;
  const std::vector<std::string> known{"--help", "--size", "--output", "--timestep-fraction", "--confinement-damping",
                                       "--servo-speed", "--sample-every", "--pictures", "--table-only",
                                       "--checkpoint-every", "--resume", "--stop-at"};
  for (int k = 1; k < argc; ++k) {
    const std::string option = argv[k];
    if (option == "--help" || option == "-h") {
      std::cout
          << "usage: hydraulic_fracturing [options] [CASE.json ...]\n"
             "  CASE.json     a case file (examples/inputs/); default: the verification case in both flow models\n"
             "                (verification.json, verification_packing.json), printed side by side\n"
             "  --size S      small (default): the slab cut to 100 x 100 mm round its centre, the case's times / 3,\n"
             "                porosity at least 0.405;\n"
             "                full: the case as written (the study's 300 x 300 mm slab)\n"
             "  --output DIR  default out/hydraulic_fracturing (a case writes DIR/<size>/<name>/)\n"
             "  --timestep-fraction F   time step as a fraction of the critical one, in [0.01, 1]; default 0.5 (half\n"
             "                the bonds' limit, the recommended step)\n"
             "  --confinement-damping A Cundall's global damping while the walls confine the slab, in [0, 0.95];\n"
             "                default 0.7 (none while the fluid is injected)\n"
             "  --servo-speed V   fastest speed of a confining wall, m/s, in (0, 10]; default 0.5\n"
             "  --sample-every T  simulated seconds between rows of pressure.csv, in [1e-8, 1e-3]; default 2e-6\n"
             "  --pictures N  fracture pictures over the injection, in [1, 100]; default 8\n"
             "  --checkpoint-every S  a case writes checkpoint.brck in its folder every S s of wall time, in [0, 1e6];\n"
             "                default 600 (0: never); a finished case removes it\n"
             "  --resume      a case whose checkpoint was written with the same case file, --size and options goes on\n"
             "                from it (its outputs continue as if it had not stopped); a finished case with the\n"
             "                same ones is left as it is; any other case runs from the start\n"
             "  --stop-at T   write a checkpoint and stop once a case's simulated time (confinement included)\n"
             "                reaches T s, in (0, 1]; to split a long run into pieces, each continued with --resume\n"
             "  --table-only  only rewrite DIR/<size>/cases.md from the summaries there\n";
      std::exit(0);
    }
    if (option == "--table-only") {
      o.table_only = true;
      continue;
    }
    if (option == "--resume") {
      o.resume = true;
      continue;
    }
    if (option.rfind("--", 0) != 0) {
      o.cases.emplace_back(option);
      continue;
    }
    if (std::find(known.begin(), known.end(), option) == known.end()) {
      ex::unknown_option("hydraulic_fracturing", option, known);
    }
    if (k + 1 >= argc) {
      throw InputError("hydraulic_fracturing: option " + option + " needs a value (see --help)");
    }
    const std::string value = argv[++k];
    const auto number = [&](double lo, double hi, bool lo_open = false) {
      return ex::parse_number("hydraulic_fracturing", option, value, lo, hi, lo_open);
    };
    if (option == "--size") {
      if (value != "small" && value != "full") {
        throw InputError("hydraulic_fracturing: --size = '" + value + "' is not one of small, full");
      }
      o.size = value;
    } else if (option == "--output") {
      o.output = value;
    } else if (option == "--timestep-fraction") {
      o.timestep_fraction = number(0.01, 1.0);
    } else if (option == "--confinement-damping") {
      o.confinement_damping = number(0.0, 0.95);
    } else if (option == "--servo-speed") {
      o.servo_speed = number(0.0, 10.0, true);
    } else if (option == "--sample-every") {
      o.sample_every = number(1e-8, 1e-3);
    } else if (option == "--pictures") {
      o.pictures = static_cast<int>(number(1, 100));
    } else if (option == "--checkpoint-every") {
      o.checkpoint_every = number(0.0, 1e6);
    } else if (option == "--stop-at") {
      o.stop_at = number(0.0, 1.0, true);
    }
  }
  if (o.cases.empty() && !o.table_only) {
    o.cases.emplace_back(fs::path(BRECCIA_EXAMPLE_INPUTS) / "verification.json");
    o.cases.emplace_back(fs::path(BRECCIA_EXAMPLE_INPUTS) / "verification_packing.json");
  }
  return o;
}

lab::RockParameters rock_named(const std::string& name) {
  if (name == "table2") return lab::study_table2();
  if (name == "table4") return lab::study_table4();
  if (name == "calibrated_table2") return lab::calibrated_table2();
  return lab::calibrated_table4();
}

/// The laboratory's figures behind a rock (the study's Table 1, or the second rock's targets).
lab::CalibrationTargets laboratory(const std::string& rock) {
  return rock == "table2" || rock == "calibrated_table2" ? lab::table1_targets() : lab::second_rock_targets();
}

/// The study's colours of damage: blue (intact), green, red (every bond broken).
ex::Colour damage_colour(double d) {
  constexpr ex::Colour blue{40, 70, 200}, green{60, 190, 60}, red{220, 40, 30};
  return d < 0.5 ? ex::mix(blue, green, 2.0 * d) : ex::mix(green, red, 2.0 * d - 1.0);
}

/// Half-size copy (2 x 2 pixel means).
ex::Image halve(const ex::Image& in) {
  ex::Image out(in.width() / 2, in.height() / 2);
  for (int y = 0; y < out.height(); ++y) {
    for (int x = 0; x < out.width(); ++x) {
      int r = 0, g = 0, b = 0;
      for (int dy = 0; dy < 2; ++dy) {
        for (int dx = 0; dx < 2; ++dx) {
          const ex::Colour c = in.get(2 * x + dx, 2 * y + dy);
          r += c.r;
          g += c.g;
          b += c.b;
        }
      }
      out.set(x, y, {static_cast<std::uint8_t>(r / 4), static_cast<std::uint8_t>(g / 4), static_cast<std::uint8_t>(b / 4)});
    }
  }
  return out;
}

struct Sample {
  double time = 0.0, pressure = 0.0;  // s since the injection began; mean borehole pressure, Pa
  std::vector<double> hole_pressure;
  double sigma_x = 0.0, sigma_y = 0.0, injected = 0.0, damage = 0.0, damage_between = 0.0;
  std::size_t broken = 0, fractures = 0;
  template <class Archive, class Self>
  static void fields(Archive& a, Self& s) {  // for checkpoints
    a(s.time, s.pressure, s.hole_pressure, s.sigma_x, s.sigma_y, s.injected, s.damage, s.damage_between, s.broken,
      s.fractures);
  }
};

/// What a checkpoint or a finished summary must have been written for: the case file as read, the size
/// and every option that changes the results.
std::string run_signature(const json& case_file, const Options& o) {
  char numbers[200];
  std::snprintf(numbers, sizeof numbers, " timestep_fraction %.17g confinement_damping %.17g servo_speed %.17g "
                "sample_every %.17g pictures %d", o.timestep_fraction, o.confinement_damping, o.servo_speed,
                o.sample_every, o.pictures);
  return "case " + case_file.dump() + " size " + o.size + numbers;
}

std::string hex(std::uint64_t v) {
  char buffer[20];
  std::snprintf(buffer, sizeof buffer, "%016llx", static_cast<unsigned long long>(v));
  return buffer;
}

class CaseRun {
 public:
  CaseRun(ex::FracturingCase c, const Options& o, fs::path dir, std::string signature)
      : c_(std::move(c)), o_(o), dir_(std::move(dir)), signature_(std::move(signature)), series_(dir_, "slab") {}

  /// The program's state beside the simulation's, in the order a checkpoint holds it.
  template <class Archive, class Self>
  static void fields(Archive& a, Self& s) {
    a(s.phase_, s.confinement_done_, s.confinement_, s.walls_, s.sx_, s.sy_,
      s.broken_in_confinement_, s.injection_start_, s.samples_, s.series_, s.csv_rows_, s.fluid_rows_, s.next_picture_,
      s.frames_, s.reached_edge_, s.edge_time_, s.initiated_, s.initiation_time_, s.initiation_pressure_,
      s.cavitated_at_, s.wall_at_checkpoint_);
    if (s.rock_flow_) {
      a(*s.rock_flow_);
    }
  }

  json run() {
    const auto wall_start = std::chrono::steady_clock::now();
    fs::create_directories(dir_);
    const fs::path checkpoint = dir_ / "checkpoint.brck";
    const fs::path summary = dir_ / "summary.json";
    const std::string signature_hash = hex(archive::fnv1a(signature_));
    const bool resuming = o_.resume && fs::exists(checkpoint);
    if (o_.resume && !resuming) {
      if (fs::exists(summary)) {
        std::ifstream in(summary);
        json done = json::parse(in, nullptr, false);
        if (!done.is_discarded() && done.value("signature_fnv1a", "") == signature_hash) {
          std::printf("%s (%s): finished already, with the same case file and options: %s\n", c_.name.c_str(),
                      o_.size.c_str(), summary.string().c_str());
          return done;
        }
      }
      std::printf("%s (%s): --resume: no checkpoint %s; the case runs from the start\n", c_.name.c_str(),
                  o_.size.c_str(), checkpoint.string().c_str());
    }
    if (!resuming) {  // an earlier run's summary and checkpoint go (its pictures when this one's injection begins)
      fs::remove(summary);
      fs::remove(checkpoint);
    }
    const bool small = o_.size == "small";
    width_ = small ? std::min(c_.width, small_side) : c_.width;
    height_ = small ? std::min(c_.height, small_side) : c_.height;
    const double scale = small ? small_time_scale : 1.0;
    confinement_time_ = c_.confinement_time / scale;
    max_time_ = c_.max_time / scale;
    for (const ex::Hole& h : c_.holes) {
      holes_.push_back({h.x, h.y, 0.5 * h.diameter});
      if (std::abs(h.x) + 0.5 * h.diameter >= 0.5 * width_ - 2 * c_.radius_max ||
          std::abs(h.y) + 0.5 * h.diameter >= 0.5 * height_ - 2 * c_.radius_max) {
        throw InputError("hydraulic_fracturing: " + c_.name + ": a hole at (" + detail::format_number(h.x * 1e3) +
                         ", " + detail::format_number(h.y * 1e3) + ") mm does not fit the " +
                         detail::format_number(width_ * 1e3) + " mm slab of --size " + o_.size);
      }
    }
    sigma1_ = std::max(c_.sigma_x, c_.sigma_y);
    sigma3_ = std::min(c_.sigma_x, c_.sigma_y);
    sigma1_azimuth_ = c_.sigma_y >= c_.sigma_x ? 0.5 * pi : 0.0;

    // packing, holes, bonds
    const specimen::Box box(Vec3(-width_ / 2, -height_ / 2, 0.0), Vec3(width_ / 2, height_ / 2, c_.thickness));
    specimen::PackingParameters pp;
    pp.porosity = small ? std::max(c_.porosity, small_min_porosity) : c_.porosity;
    pp.seed = c_.seed;
    pp.min_radius = c_.radius_min;
    pp.max_radius = c_.radius_max;
    const lab::RockParameters rock = rock_named(c_.rock);
    pp.contact_radius_multiplier = rock.bond.contact_radius_multiplier;
    // slab.holes_packed: the holes are walls of the container, as the box's faces are, and their lining
    // touches them within the packer's overlap allowance: nothing to cut
    specimen::Packing pk;
    std::size_t carved = 0;
    if (c_.holes_packed) {
      pk = specimen::pack(specimen::BoxWithHoles(box.lower(), box.upper(), holes_), pp);
    } else {
      pk = specimen::pack(box, pp);
      carved = specimen::carve_holes(pk.spheres, holes_);
    }
    const std::size_t weak_lining = specimen::remove_weak_lining(pk.spheres, holes_, rock.bond.contact_radius_multiplier,
                                                            c_.lining_min_bonds, c_.lining_depth);
    const std::size_t floaters = specimen::remove_floaters(pk.spheres, rock.bond.contact_radius_multiplier);
    std::printf("%s (%s): slab %.0f x %.0f x %.0f mm, %zu particles at porosity %.4f (%zu removed by the holes",
                c_.name.c_str(), o_.size.c_str(), width_ * 1e3, height_ * 1e3, c_.thickness * 1e3, pk.spheres.size(),
                pk.report.porosity, carved + floaters);
    if (c_.lining_min_bonds > 0) {
      std::printf(", %zu of the lining with fewer than %d bonds", weak_lining, c_.lining_min_bonds);
    }
    std::printf("), packed in %.1f s\n", pk.report.seconds);
    std::fflush(stdout);

    fluid::GridParameters g;
    g.lower = box.lower();
    g.upper = box.upper();
    g.cells = {std::max(1, static_cast<int>(std::lround(width_ / c_.cell))),
               std::max(1, static_cast<int>(std::lround(height_ / c_.cell))), 1};
    g.fluid = {c_.fluid_density, c_.fluid_viscosity, c_.fluid_bulk_modulus};
    g.crack_storage = c_.flow == "rock" && c_.crack_storage;
    g.fracture_critical_reynolds = c_.fracture_critical_reynolds;
    for (const fluid::Face f : {fluid::Face::x_minus, fluid::Face::x_plus, fluid::Face::y_minus, fluid::Face::y_plus}) {
      g.faces[static_cast<std::size_t>(f)] = {fluid::FaceCondition::fixed_pressure, 0.0};
    }
    lab::FracturingSimulation sim = lab::make_fracturing_simulation(pk.spheres, rock, fluid::Grid(g));
    // the edge walls' controller: a time constant of four P-wave transits of the half-width; from the
    // injection on, an integral term (tau_i = 4 tau, critically damped) that removes the lag behind the
    // borehole's steady pressurisation
    modulus_ = laboratory(c_.rock).youngs;
    const double wave = std::sqrt(modulus_ / (rock.particle.density * (1.0 - pk.report.porosity)));
    const double transit = 0.5 * std::max(width_, height_) / wave;
    tau_ = 4.0 * transit;
    set_up_flow(sim, transit);
    const lab::BondingReport bonding = lab::bonding_report(sim);
    confinement_ = lab::EdgeConfinement<lab::FracturingSimulation>(
        sim,
        lab::ConfinementParameters{.sigma_x = c_.sigma_x, .sigma_y = c_.sigma_y, .width = width_, .height = height_,
                                   .thickness = c_.thickness, .youngs_modulus = modulus_, .time_constant = tau_,
                                   .max_speed = o_.servo_speed, .integral_time = 4.0 * tau_,
                                   .hold = c_.edges == "jacks" ? lab::EdgeHold::jacks : lab::EdgeHold::walls,
                                   .ramp_time = 0.5 * confinement_time_},
        lab::smooth_wall_material);
    sim.add_wall(PlaneWall::fixed(Vec3(0, 0, 0), Vec3::UnitZ(), lab::smooth_wall_material));
    sim.add_wall(PlaneWall::fixed(Vec3(0, 0, c_.thickness), -Vec3::UnitZ(), lab::smooth_wall_material));
    const double dt = o_.timestep_fraction * sim.timestep_limits().critical();
    sim.set_timestep(dt);
    // The energy audit: a run whose particles gain more than the edges, the hole's loads and the liquid
    // (its compression and the pump's work) gave them stops, naming the particle and the step. The speed
    // bound alone let a slab shattered by a drag no pressure drop paid for finish as a fracture.
    sim.set_energy_check({.interval = 1000, .factor = 1.5});
    // the controller's stress is averaged over a twentieth of its time constant
    confinement_.set_control_steps(std::max<std::uint64_t>(1, static_cast<std::uint64_t>(std::lround(tau_ / 20.0 / dt))));
    std::printf("  %zu bonds (%.2f per particle), %zu x %zu fluid cells, time step %.3g s\n", bonding.bonds,
                bonding.coordination, sim.fluid().dimensions()[0], sim.fluid().dimensions()[1], dt);

    const auto steps_for = [dt](double t) { return static_cast<std::uint64_t>(std::ceil(t / dt - 1e-9)); };
    const std::uint64_t sample_steps = std::max<std::uint64_t>(1, steps_for(o_.sample_every));
    if (resuming) {
      const std::string advice = "; give the same case file, --size and options as the run that wrote it, or run "
                                 "without --resume to start afresh (which removes it)";
      try {
        io::load_checkpoint(sim, checkpoint, [&](archive::Reader& r) {
          std::string written_for;
          r(written_for);
          if (written_for != signature_) {
            throw InputError("hydraulic_fracturing: --resume: " + checkpoint.string() +
                             " was written for another case file, --size or options" + advice);
          }
          r(*this);
        });
      } catch (const CheckpointError& e) {  // damaged, or of another rock or grid: the simulation refused it
        throw InputError("hydraulic_fracturing: --resume: " + checkpoint.string() + " cannot be resumed (" + e.what() +
                         ")" + advice);
      }
      wall_before_ = wall_at_checkpoint_;
      std::printf("  resumed from %s at step %llu, t = %.4f ms (%s)\n", checkpoint.string().c_str(),
                  static_cast<unsigned long long>(sim.step_count()), sim.time() * 1e3,
                  phase_ == confining ? "confining" : "injecting");
    }
    // a progress line on stderr every 30 s of wall time (the step count is the most a case may take)
    progress_.emplace(steps_for(max_time_), 30.0);
    progress_->set_first_step(sim.step_count());
    // What a checkpoint does: it saves the run, and says whether the run stops here (--stop-at).
    auto last_checkpoint = std::chrono::steady_clock::now();
    std::optional<io::CsvWriter> csv;  // the injection's series, opened when it begins
    std::optional<io::FluidHistory> fluid_history;
    const auto checkpoint_stops = [&] {
      const bool stop = sim.time() >= o_.stop_at - 0.5 * dt;
      const bool due = o_.checkpoint_every > 0.0 &&
                       std::chrono::duration<double>(std::chrono::steady_clock::now() - last_checkpoint).count() >=
                           o_.checkpoint_every;
      if (stop || due) {
        if (csv) {
          csv->flush();  // the series on disk hold at least the rows the checkpoint counts
          csv_rows_ = csv->rows();
        }
        if (fluid_history) {
          fluid_history->csv().flush();
          fluid_rows_ = fluid_history->csv().rows();
        }
        wall_at_checkpoint_ =
            wall_before_ + std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
        io::save_checkpoint(sim, checkpoint, [&](archive::Writer& w) {
          w(signature_);
          w(std::as_const(*this));
        });
        last_checkpoint = std::chrono::steady_clock::now();
      }
      if (stop) {
        std::printf("  stopped at t = %.4f ms (--stop-at), step %llu; checkpoint %s (go on with --resume)\n",
                    sim.time() * 1e3, static_cast<unsigned long long>(sim.step_count()), checkpoint.string().c_str());
      }
      return stop;
    };
    const json stopped_here = {{"name", c_.name}, {"stopped", "stop_at"}};

    // confinement, in pieces of a sample's steps (a checkpoint may fall between two)
    if (phase_ == confining) {
      sim.integrator().set_global_damping(o_.confinement_damping);
      const std::uint64_t confinement_steps = steps_for(confinement_time_);
      while (confinement_done_ < confinement_steps) {
        const std::uint64_t n = std::min(sample_steps, confinement_steps - confinement_done_);
        run_steps(sim, n);
        confinement_done_ += n;
        if (checkpoint_stops()) {
          return stopped_here;
        }
      }
      sx_ = confinement_.stress(0);
      sy_ = confinement_.stress(1);
      confinement_.watch();
      broken_in_confinement_ = sim.bonds().size() - sim.intact_bond_count();
      line_holes(sim);
      injection_start_ = sim.time();
      phase_ = injecting;
    }
    std::printf("  confined for %.3g ms: sigma_x %.3f MPa (target %.3f), sigma_y %.3f MPa (target %.3f); %zu bonds broken\n",
                confinement_time_ * 1e3, sx_ / 1e6, c_.sigma_x / 1e6, sy_ / 1e6, c_.sigma_y / 1e6, broken_in_confinement_);
    std::fflush(stdout);
    sim.integrator().set_global_damping(0.0);

    // injection
    const bool continuing = resuming && !samples_.empty();  // a checkpoint after the first sample
    if (!continuing) {
      for (const auto& entry : fs::directory_iterator(dir_)) {
        if (entry.path().filename().string().rfind("fracture_", 0) == 0) {
          fs::remove(entry.path());  // an earlier run's pictures
        }
      }
    }
    if (continuing) {
      fluid_history.emplace(dir_ / "fluid.csv", fluid_rows_);
    } else {
      fluid_history.emplace(dir_ / "fluid.csv");
    }
    std::vector<std::string> columns{"time_s", "borehole_pressure_Pa"};
    for (std::size_t h = 0; h < holes_.size(); ++h) {
      columns.push_back("hole" + std::to_string(h) + "_pressure_Pa");
    }
    for (const char* name : {"sigma_x_Pa", "sigma_y_Pa", "injected_m3", "damage_ratio", "damage_ratio_between_holes",
                             "broken_bonds", "main_fractures"}) {
      columns.emplace_back(name);
    }
    if (continuing) {
      csv.emplace(dir_ / "pressure.csv", columns, csv_rows_);
    } else {
      csv.emplace(dir_ / "pressure.csv", columns);
    }
    const double picture_every = (max_time_ - confinement_time_) / o_.pictures;
    // after a fracture has reached the edge the run goes on for a tenth of its injection window past the
    // later of that and the highest pressure so far, so that the pressure's fall after the breakdown is
    // recorded (in the rock model the pressure can still rise after the fracture has reached the edge)
    const double edge_tail = 0.1 * (max_time_ - confinement_time_);
    const auto peak_time = [this] {
      const auto peak = std::max_element(samples_.begin(), samples_.end(),
                                         [](const Sample& a, const Sample& b) { return a.pressure < b.pressure; });
      return peak == samples_.end() ? 0.0 : peak->time;
    };
    lab::FractureReport fractures;  // found again after a resume: it follows from the breaks
    std::string stopped = "max_time";
    std::size_t analysed_breaks = ~std::size_t{0};
    while (true) {
      const double t = sim.time() - injection_start_;
      if (sim.breaks().size() != analysed_breaks) {
        fractures = analyse(sim);
        analysed_breaks = sim.breaks().size();
        if (!reached_edge_ && reaches_edge(sim, fractures)) {
          reached_edge_ = true;
          edge_time_ = t;
        }
        if (!initiated_ && !fractures.fractures.empty()) {  // the first crack from a hole of 10 mm
          initiated_ = true;
          initiation_time_ = t;
          initiation_pressure_ = mean_hole_pressure(sim);
        }
      }
      record(sim, t, fractures, *csv);
      fluid_history->write(sim.fluid());
      if (cavitated_at_ < 0.0 && std::ranges::any_of(sim.fluid().nodes(), [](const fluid::Node& n) { return n.vapour > 0.0; })) {
        cavitated_at_ = t;  // a borehole's liquid first cavitated (its pressure held at the cavitation pressure)
      }
      const bool last = (c_.stop_at_edge && reached_edge_ && t >= std::max(edge_time_, peak_time()) + edge_tail - 0.5 * dt) ||
                        sim.time() >= max_time_ - 0.5 * dt;
      if (t >= next_picture_ - 0.5 * dt || last) {
        const std::vector<double> damage = lab::particle_damage(sim);
        const ex::Image image = picture(sim, damage, t, fractures);
        char name[64];
        std::snprintf(name, sizeof name, "fracture_%02zu.png", frames_.size());
        image.write_png(dir_ / name);
        frames_.push_back(halve(image));  // each picture at half size, for the sequence
        write_frame(sim, damage, series_, t);
        next_picture_ += picture_every;
      }
      if (last) {
        stopped = reached_edge_ && c_.stop_at_edge && sim.time() < max_time_ - 0.5 * dt ? "a fracture reached the slab's edge"
                                                                                          : "max_time";
        break;
      }
      try {  // a run that goes unstable stops here, and its outputs so far are written below
        run_steps(sim, sample_steps);
      } catch (const std::exception& e) {  // InstabilityError, or the fluid grid's pressure gone wrong
        stopped = std::string("unstable: ") + e.what();
        std::printf("  the run stopped: %s\n", e.what());
        break;
      }
      if (checkpoint_stops()) {
        return stopped_here;
      }
    }
    csv->flush();
    fluid_history->csv().flush();

    // pictures of the sequence
    write_sequence(frames_);
    write_plots();

    // breakdown: the peak of the borehole pressure, and how far it fell after it
    std::size_t peak = 0;
    for (std::size_t k = 0; k < samples_.size(); ++k) {
      if (samples_[k].pressure > samples_[peak].pressure) {
        peak = k;
      }
    }
    double after = samples_.empty() ? 0.0 : samples_[peak].pressure;
    std::size_t lowest = peak;
    for (std::size_t k = peak; k < samples_.size(); ++k) {
      if (samples_[k].pressure < after) {
        after = samples_[k].pressure;
        lowest = k;
      }
    }
    const double breakdown = samples_.empty() ? 0.0 : samples_[peak].pressure;
    const double drop = breakdown > 0.0 ? 1.0 - after / breakdown : 0.0;
    const double wall_seconds =
        wall_before_ + std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();

    json j;
    j["name"] = c_.name;
    j["size"] = o_.size;
    j["rock"] = c_.rock;
    j["slab_mm"] = {width_ * 1e3, height_ * 1e3, c_.thickness * 1e3};
    j["particles"] = sim.particles().size();
    j["porosity"] = pk.report.porosity;
    j["bonds"] = sim.bonds().size();
    j["fluid_cells"] = sim.fluid().cell_count();
    j["timestep_s"] = dt;
    j["steps"] = sim.step_count();
    j["holes"] = json::array();
    for (const specimen::Hole& h : holes_) {
      j["holes"].push_back({{"x_mm", h.x * 1e3}, {"y_mm", h.y * 1e3}, {"diameter_mm", 2e3 * h.radius}});
    }
    j["sigma_x_MPa"] = c_.sigma_x / 1e6;
    j["sigma_y_MPa"] = c_.sigma_y / 1e6;
    j["confined_sigma_x_MPa"] = sx_ / 1e6;
    j["confined_sigma_y_MPa"] = sy_ / 1e6;
    // the edge walls' largest departure from their targets while injecting: relative (walls with a target
    // above 0) and in MPa
    j["edge_stress_excursion"] = confinement_.excursion();
    j["edge_stress_departure_MPa"] = confinement_.departure() / 1e6;
    // the same up to the breakdown, and while the rock is intact (before the injection's first break: the
    // pressurisation, which the controller can follow; a rupture sends stress waves to the edges), from
    // the samples (each the last control interval's means)
    double before = 0.0, intact = 0.0;
    for (std::size_t k = 0; k <= peak && k < samples_.size(); ++k) {
      for (const auto& [sigma, target] : {std::pair{samples_[k].sigma_x, c_.sigma_x}, std::pair{samples_[k].sigma_y, c_.sigma_y}}) {
        if (target > 0.0) {
          before = std::max(before, std::abs(sigma - target) / target);
          if (samples_[k].broken <= broken_in_confinement_) {
            intact = std::max(intact, std::abs(sigma - target) / target);
          }
        }
      }
    }
    j["edge_stress_excursion_to_breakdown"] = before;
    j["edge_stress_excursion_intact"] = intact;
    j["bonds_broken_in_confinement"] = broken_in_confinement_;
    std::size_t lining = 0;
    for (const auto& wall : walls_) {
      lining += wall.lining().size();
    }
    j["hole_lining_particles"] = lining;
    j["weak_lining_removed"] = weak_lining;  // spheres removed by slab.lining_min_bonds before bonding
    j["edges"] = c_.edges;  // confinement.edges: walls under a controller, or flat jacks
    j["holes_packed"] = c_.holes_packed;  // slab.holes_packed: packed round the holes, or cut from the packing
    j["injection_velocity_m_s"] = c_.injection_velocity;
    j["flow"] = c_.flow;
    j["inlet"] = c_.inlet;
    if (rock_flow_) {
      j["matrix_permeability_m2"] = c_.matrix_permeability;
      j["matrix_porosity"] = c_.matrix_porosity;
      j["residual_aperture_um"] = c_.residual_aperture * 1e6;
      j["crack_storage"] = c_.crack_storage;
      j["fracture_critical_reynolds"] = c_.fracture_critical_reynolds;
      j["crack_area_per_bond_mm2"] = rock_flow_->isotropic_area_per_bond() * 1e6;
      j["system_volume_l"] = json::array();
      for (const double v : system_volume_) {
        j["system_volume_l"].push_back(v * 1e3);
      }
      j["pressurisation_time_ms"] = pressurisation_time_ * 1e3;
      const fluid::Node& node = sim.fluid().nodes().front();
      j["borehole_injected_m3"] = node.injected;
      j["borehole_stored_m3"] = node.stored;
      j["borehole_leaked_m3"] = node.leaked;
      j["borehole_vapour_m3"] = node.vapour;  // injected = stored + leaked - vapour
      j["borehole_cavitated_ms"] = cavitated_at_ >= 0.0 ? json(cavitated_at_ * 1e3) : json(nullptr);
    }
    j["injection_rate_m3_s"] = sim.fluid().history().empty() ? 0.0 : sim.fluid().history().back().inflow;
    j["breakdown_pressure_MPa"] = breakdown / 1e6;
    j["breakdown_time_ms"] = samples_.empty() ? 0.0 : samples_[peak].time * 1e3;
    j["pressure_drop_after_peak"] = drop;
    j["pressure_after_fall_MPa"] = after / 1e6;  // the lowest after the peak, and when
    j["fall_time_ms"] = samples_.empty() ? 0.0 : samples_[lowest].time * 1e3;
    j["initiation_pressure_MPa"] = initiated_ ? json(initiation_pressure_ / 1e6) : json(nullptr);
    j["initiation_time_ms"] = initiated_ ? json(initiation_time_ * 1e3) : json(nullptr);
    const bool detected = drop >= breakdown_drop && !fractures.fractures.empty();
    j["breakdown_detected"] = detected;
    j["hubbert_willis_MPa"] = lab::hubbert_willis(sigma1_, sigma3_, laboratory(c_.rock).tensile) / 1e6;
    j["laboratory_tensile_strength_MPa"] = laboratory(c_.rock).tensile / 1e6;
    if (std::isfinite(c_.study_breakdown_pressure)) {
      j["study_breakdown_pressure_MPa"] = c_.study_breakdown_pressure / 1e6;
    }
    if (std::isfinite(c_.laboratory_breakdown_pressure)) {
      j["laboratory_breakdown_pressure_MPa"] = c_.laboratory_breakdown_pressure / 1e6;
    }
    j["study_pattern"] = c_.study_pattern;
    j["damage_ratio"] = samples_.empty() ? 0.0 : samples_.back().damage;
    if (holes_.size() > 1) {
      j["damage_ratio_between_holes"] = samples_.empty() ? 0.0 : samples_.back().damage_between;
    }
    j["broken_bonds"] = sim.breaks().size();
    j["main_fractures"] = json::array();
    for (const lab::Fracture& f : fractures.fractures) {
      j["main_fractures"].push_back({{"hole", f.hole},
                                     {"length_mm", f.length * 1e3},
                                     {"azimuth_deg", f.azimuth * 180 / pi},
                                     {"angle_to_sigma1_deg", f.angle_to_sigma1 * 180 / pi},
                                     {"broken_bonds", f.bonds}});
    }
    double weighted = 0.0, total_length = 0.0;
    for (const lab::Fracture& f : fractures.fractures) {
      weighted += f.length * f.angle_to_sigma1;
      total_length += f.length;
    }
    j["mean_fracture_angle_to_sigma1_deg"] = total_length > 0.0 ? json(weighted / total_length * 180 / pi) : json(nullptr);
    j["longest_fracture_angle_to_sigma1_deg"] =
        fractures.longest() < fractures.fractures.size() ? json(fractures.fractures[fractures.longest()].angle_to_sigma1 * 180 / pi)
                                                        : json(nullptr);
    // where the rock first broke: the first ten bonds broken in the injection within 10 mm of a hole's wall
    constexpr std::size_t first_count = 10;
    constexpr double first_reach = 10e-3;
    const lab::FirstBreaks first = lab::first_breaks(sim.breaks(), holes_, injection_start_, first_count, first_reach);
    if (first.count > 0) {
      json modes = json::object();
      for (const auto& [code, n] : first.modes) {
        modes[code == lab::FracturingSimulation::cut_mode ? std::string("cut")
                                             : std::string(bond::to_string(static_cast<bond::BeamFailure>(code)))] = n;
      }
      const double off = std::abs(std::remainder(first.axis - sigma1_azimuth_, pi));  // acute angle between the axes
      j["first_breaks"] = {{"count", first.count},
                           {"hole", first.hole},
                           {"axis_azimuth_deg", first.axis * 180 / pi},
                           {"axis_angle_to_sigma1_deg", off * 180 / pi},
                           {"concentration", first.concentration},
                           {"depth_behind_wall_mm", {{"min", first.depth_min * 1e3}, {"mean", first.depth_mean * 1e3},
                                                     {"max", first.depth_max * 1e3}}},
                           {"modes", modes},
                           {"first_time_ms", (first.first_time - injection_start_) * 1e3},
                           {"first_pressure_MPa", pressure_at(first.first_time - injection_start_) / 1e6},
                           {"last_time_ms", (first.last_time - injection_start_) * 1e3},
                           {"last_pressure_MPa", pressure_at(first.last_time - injection_start_) / 1e6}};
    } else {
      j["first_breaks"] = nullptr;
    }
    j["reached_edge"] = reached_edge_;
    if (reached_edge_) {
      j["edge_reached_ms"] = edge_time_ * 1e3;
    }
    j["stopped"] = stopped;
    j["injection_time_ms"] = samples_.empty() ? 0.0 : samples_.back().time * 1e3;
    j["wall_time_s"] = wall_seconds;
    j["signature_fnv1a"] = signature_hash;  // of the case file as read, --size and the options (for --resume)
    io::write_atomically(summary, [&](std::ostream& out) { out << j.dump(2) << '\n'; });
    fs::remove(checkpoint);  // the outputs are whole
    std::string study =
        std::isfinite(c_.study_breakdown_pressure) ? detail::format_number(c_.study_breakdown_pressure / 1e6) + " MPa" : "-";
    if (std::isfinite(c_.laboratory_breakdown_pressure)) {
      study += ", the laboratory's " + detail::format_number(c_.laboratory_breakdown_pressure / 1e6) + " MPa";
    }
    std::printf("  %s %.2f MPa at %.3f ms of injection (then falling by %.0f %%); the study's breakdown pressure %s; "
                "Hubbert-Willis %.2f MPa\n",
                detected ? "breakdown pressure" : "no breakdown (no fall with a fracture from a hole): the borehole pressure peaked at",
                breakdown / 1e6, j["breakdown_time_ms"].get<double>(), 100 * drop, study.c_str(),
                j["hubbert_willis_MPa"].get<double>());
    if (initiated_) {
      std::printf("  initiation (the first main fracture from a hole, 10 mm): %.2f MPa at %.3f ms; the pressure's "
                  "lowest after the peak %.2f MPa at %.3f ms\n",
                  initiation_pressure_ / 1e6, initiation_time_ * 1e3, after / 1e6, j["fall_time_ms"].get<double>());
    }
    if (cavitated_at_ >= 0.0) {
      std::printf("  the borehole's liquid cavitated at %.3f ms of injection (its pressure held at %.2f MPa while the "
                  "fractures' volume outgrew the inflow)\n",
                  cavitated_at_ * 1e3, sim.fluid().parameters().cavitation_pressure / 1e6);
    }
    std::printf("  edge stresses within %.1f %% of their targets while the rock was intact, %.1f %% up to the "
                "breakdown, %.1f %% (%.2f MPa) through the whole injection (the largest departure of a control "
                "interval's mean)\n",
                100.0 * intact, 100.0 * before, 100.0 * confinement_.excursion(), confinement_.departure() / 1e6);
    if (first.count > 0) {
      const json& f = j["first_breaks"];
      std::printf("  first breaks: %zu within %.0f mm of a wall from %.2f to %.2f MPa, %.1f-%.1f mm behind it, on "
                  "the axis at %.0f deg (%.0f deg to sigma1, R %.2f)\n",
                  first.count, first_reach * 1e3, f["first_pressure_MPa"].get<double>(), f["last_pressure_MPa"].get<double>(),
                  first.depth_min * 1e3, first.depth_max * 1e3, first.axis * 180 / pi,
                  f["axis_angle_to_sigma1_deg"].get<double>(), first.concentration);
    }
    std::printf("  D_r %.4f, %zu main fractures", j["damage_ratio"].get<double>(), fractures.fractures.size());
    for (const lab::Fracture& f : fractures.fractures) {
      std::printf(" [%.0f mm at %.0f deg to sigma1]", f.length * 1e3, f.angle_to_sigma1 * 180 / pi);
    }
    std::printf("; stopped: %s after %.3f ms of injection; %llu steps, %.0f s\n", stopped.c_str(),
                j["injection_time_ms"].get<double>(), static_cast<unsigned long long>(sim.step_count()), wall_seconds);
    std::printf("  summary: %s\n  pictures: %s\n", (dir_ / "summary.json").string().c_str(),
                (dir_ / "fracture_sequence.png").string().c_str());
    return j;
  }

 private:
  /// The particles that line the holes (lab::BoreholeWall: the wall cut into patches of about 1 x 1 mm,
  /// each carried by the particle a ray from the hole's axis through it meets first, so that the loads add
  /// up to the pressure on the whole wall, p 2 pi R t).
  void line_holes(lab::FracturingSimulation& sim) {
    for (const specimen::Hole& h : holes_) {
      walls_.emplace_back(sim, h, 0.0, c_.thickness);
    }
    press_hole_walls(sim);
  }

  /// Sets the lining particles' loads from the boreholes' present pressures: in the rock model the drop
  /// from the borehole into the rock behind each, in the packing model the whole pressure.
  void press_hole_walls(lab::FracturingSimulation& sim) const {
    for (std::size_t h = 0; h < walls_.size(); ++h) {
      walls_[h].press(sim, hole_pressure(sim, h), rock_flow_.has_value());
    }
  }

  /// Borehole h's pressure: its node's (rock), or the mean over the cells its section crosses (packing).
  [[nodiscard]] double hole_pressure(const lab::FracturingSimulation& sim, std::size_t h) const {
    return rock_flow_ ? sim.fluid().nodes()[h].pressure : boreholes_[h].pressure(sim.fluid());
  }

  /// The borehole pressure t s into the injection, interpolated between the recorded samples.
  [[nodiscard]] double pressure_at(double t) const {
    const auto later = std::lower_bound(samples_.begin(), samples_.end(), t,
                                        [](const Sample& s, double time) { return s.time < time; });
    if (later == samples_.begin()) {
      return samples_.empty() ? 0.0 : later->pressure;
    }
    if (later == samples_.end()) {
      return samples_.back().pressure;
    }
    const Sample& before = *(later - 1);
    const double f = later->time > before.time ? (t - before.time) / (later->time - before.time) : 1.0;
    return before.pressure + f * (later->pressure - before.pressure);
  }

  /// The boreholes' mean pressure (Pa).
  [[nodiscard]] double mean_hole_pressure(const lab::FracturingSimulation& sim) const {
    double p = 0.0;
    for (std::size_t h = 0; h < holes_.size(); ++h) {
      p += hole_pressure(sim, h) / static_cast<double>(holes_.size());
    }
    return p;
  }

  /// The liquid's model: the inlet's rate per hole (v_in times the hole's section or wall) from the end of
  /// the confinement; in the rock model each borehole one node of the grid with the injection system's
  /// volume, and the cells' flows from the bonds; in the packing model the borehole's cells fed by the
  /// fraction of its section in each.
  void set_up_flow(lab::FracturingSimulation& sim, double transit) {
    fluid::Grid& grid = sim.fluid();
    std::vector<double> rates;
    for (const specimen::Hole& h : holes_) {
      rates.push_back(c_.injection_velocity * (c_.inlet == "section" ? pi * h.radius * h.radius : 2.0 * pi * h.radius * c_.thickness));
    }
    std::vector<std::size_t> cells;
    std::vector<double> shares;
    double total = 0.0;
    for (const double q : rates) {
      total += q;
    }
    if (c_.flow == "packing") {
      for (std::size_t h = 0; h < holes_.size(); ++h) {
        boreholes_.push_back(lab::borehole_cells(grid, holes_[h]));
        for (std::size_t k = 0; k < boreholes_[h].cells.size(); ++k) {
          cells.push_back(boreholes_[h].cells[k]);
          shares.push_back(rates[h] * boreholes_[h].fractions[k]);
        }
      }
    } else {
      // quasi-static pressurisation: Hubbert-Willis's pressure (at least T) in 10 times the longer of the
      // P-wave transit and the controller's time constant
      const double tensile = laboratory(c_.rock).tensile;
      const double target = std::max(lab::hubbert_willis(sigma1_, sigma3_, tensile), tensile);
      const double slow = 10.0 * std::max(transit, tau_);
      std::vector<std::size_t> all;
      for (std::size_t h = 0; h < holes_.size(); ++h) {
        const std::vector<std::size_t> node = lab::borehole_node_cells(grid, holes_[h]);
        const double liquid = pi * holes_[h].radius * holes_[h].radius * c_.thickness;
        const double extra = std::isfinite(c_.system_volume)
                                 ? c_.system_volume
                                 : lab::system_volume_for(slow, rates[h], target, c_.fluid_bulk_modulus, liquid);
        system_volume_.push_back(extra);
        grid.add_node(node, extra);
        pressurisation_time_ = std::max(pressurisation_time_, target * (liquid + extra) / (c_.fluid_bulk_modulus * rates[h]));
        for (const std::size_t c : node) {
          cells.push_back(c);
          shares.push_back(rates[h] / static_cast<double>(node.size()));
          all.push_back(c);
        }
      }
      lab::RockFlowParameters rp;
      rp.matrix_permeability = c_.matrix_permeability;
      rp.matrix_porosity = c_.matrix_porosity;
      rp.residual_aperture = c_.residual_aperture;
      rock_flow_.emplace(sim, rp, all);
      std::printf("  rock flow: k_m %.3g m^2, phi_m %.3g, crack area per broken bond %.3g mm^2; system volume %.3g l per "
                  "hole; the borehole reaches %.2f MPa (Hubbert-Willis, or T) in %.3f ms without leaking: %.1f times "
                  "the P-wave transit (%.1f us), %.1f times the edge controller's time constant (%.1f us)\n",
                  rp.matrix_permeability, rp.matrix_porosity, rock_flow_->isotropic_area_per_bond() * 1e6, system_volume_.front() * 1e3,
                  target / 1e6, pressurisation_time_ * 1e3, pressurisation_time_ / transit, transit * 1e6,
                  pressurisation_time_ / tau_, tau_ * 1e6);
    }
    const double start = confinement_time_;
    grid.set_inlet(std::move(cells), std::move(shares), [total, start](double t) { return t > start ? total : 0.0; });
    std::printf("  flow model %s; inlet v_in x the hole's %s: %.4g m^3/s\n", c_.flow.c_str(), c_.inlet.c_str(), total);
  }

  /// Steps the simulation; the edge walls' controller (lab::EdgeConfinement) corrects every
  /// control interval, and with it the rock's flow and the holes' walls are brought up to date.
  void run_steps(lab::FracturingSimulation& sim, std::uint64_t steps) {
    for (std::uint64_t k = 0; k < steps; ++k) {
      sim.step();
      progress_->update(sim.step_count(), sim.time());
      if (confinement_.after_step(sim)) {
        if (rock_flow_) {
          rock_flow_->update(sim);
        }
        press_hole_walls(sim);
      } else if (rock_flow_ && c_.crack_storage) {
        rock_flow_->track(sim);  // the cracks' liquid pays for their opening every step
      }
    }
  }

  [[nodiscard]] lab::FractureReport analyse(const lab::FracturingSimulation& sim) const {
    std::vector<Vec3> points;
    points.reserve(sim.breaks().size());
    for (const BondBreak& b : sim.breaks()) {
      points.push_back(b.midpoint);
    }
    lab::FractureParameters fp;
    fp.link = 2.5 * c_.radius_max;
    fp.ring = 2.5 * c_.radius_max;
    fp.min_length = 10e-3;
    return lab::find_fractures(points, holes_, sigma1_azimuth_, fp);
  }

  /// Whether a crack from a hole has come within one link (2.5 r_max) of the slab's edge.
  [[nodiscard]] bool reaches_edge(const lab::FracturingSimulation& sim, const lab::FractureReport& r) const {
    const double margin = 2.5 * c_.radius_max;
    for (const std::size_t k : r.attached) {
      const Vec3& x = sim.breaks()[k].midpoint;
      if (std::abs(x.x()) >= 0.5 * width_ - margin || std::abs(x.y()) >= 0.5 * height_ - margin) {
        return true;
      }
    }
    return false;
  }

  /// Inside the band between the two holes' centres, as wide as the holes.
  [[nodiscard]] bool between_holes(const Vec3& x) const {
    const specimen::Hole& a = holes_[0];
    const specimen::Hole& b = holes_[1];
    const double lx = b.x - a.x, ly = b.y - a.y, l = std::hypot(lx, ly);
    const double s = ((x.x() - a.x) * lx + (x.y() - a.y) * ly) / l;
    const double n = std::abs((x.x() - a.x) * ly - (x.y() - a.y) * lx) / l;
    return s >= 0.0 && s <= l && n <= std::min(a.radius, b.radius);
  }

  void record(const lab::FracturingSimulation& sim, double t, const lab::FractureReport& r, io::CsvWriter& csv) {
    Sample s;
    s.time = t;
    for (std::size_t h = 0; h < holes_.size(); ++h) {
      s.hole_pressure.push_back(hole_pressure(sim, h));
    }
    s.pressure = mean_hole_pressure(sim);
    s.sigma_x = confinement_.stress(0);
    s.sigma_y = confinement_.stress(1);
    s.injected = sim.fluid().history().empty() ? 0.0 : sim.fluid().history().back().injected;
    s.damage = sim.damage_ratio();
    s.damage_between = holes_.size() > 1 ? sim.damage_ratio([this](const Vec3& x) { return between_holes(x); }) : 0.0;
    s.broken = sim.breaks().size();
    s.fractures = r.fractures.size();
    std::vector<double> row{s.time, s.pressure};
    row.insert(row.end(), s.hole_pressure.begin(), s.hole_pressure.end());
    for (const double v : {s.sigma_x, s.sigma_y, s.injected, s.damage, s.damage_between, static_cast<double>(s.broken),
                           static_cast<double>(s.fractures)}) {
      row.push_back(v);
    }
    csv.write_row(row);
    samples_.push_back(std::move(s));
  }

  [[nodiscard]] ex::Image picture(const lab::FracturingSimulation& sim, const std::vector<double>& damage, double t,
                                  const lab::FractureReport& r) const {
    ex::View view;
    view.lo = Vec3(-width_ / 2, -height_ / 2, 0.0);
    view.hi = Vec3(width_ / 2, height_ / 2, c_.thickness);
    view.width = 900;
    view.from_top = true;
    char caption[200];
    std::snprintf(caption, sizeof caption, "%s  t = %.3f ms  p = %.2f MPa  D_r = %.4f  %zu main fractures", c_.name.c_str(),
                  t * 1e3, samples_.empty() ? 0.0 : samples_.back().pressure / 1e6, sim.damage_ratio(), r.fractures.size());
    view.caption = caption;
    ex::Image image = ex::render_front(sim.particles(), view, [&](std::size_t a) { return damage_colour(damage[a]); });
    const double scale = view.width / width_;
    const auto px = [&](double x) { return (x + width_ / 2) * scale; };
    const auto py = [&](double y) { return (height_ / 2 - y) * scale; };
    for (const BondBreak& b : sim.breaks()) {  // broken bonds: black dots at their midpoints
      image.fill_rectangle(px(b.midpoint.x()) - 1, py(b.midpoint.y()) - 1, px(b.midpoint.x()) + 1, py(b.midpoint.y()) + 1,
                           ex::black);
    }
    for (const specimen::Hole& h : holes_) {
      image.circle(px(h.x), py(h.y), h.radius * scale, ex::black, 2.0);
    }
    // sigma1's direction: a double arrow at the top right, in a box as wide as its label
    const std::string label = sigma1_ > sigma3_ ? "sigma1" : "sigma1 = sigma3";
    const double half = std::max(55.0, 0.5 * ex::Image::text_size(label, 1.5)[0] + 6.0);
    const double cx = view.width - 5 - half, cy = 70, len = 40;
    const double ux = std::cos(sigma1_azimuth_), uy = -std::sin(sigma1_azimuth_);
    image.fill_rectangle(cx - half, cy - 55, cx + half, cy + 55, ex::white);
    image.line(cx - len * ux, cy - len * uy, cx + len * ux, cy + len * uy, ex::black, 3.0);
    for (const double sgn : {-1.0, 1.0}) {
      const double tx = cx + sgn * len * ux, ty = cy + sgn * len * uy;
      image.line(tx, ty, tx - sgn * 12 * ux + 8 * uy, ty - sgn * 12 * uy - 8 * ux, ex::black, 3.0);
      image.line(tx, ty, tx - sgn * 12 * ux - 8 * uy, ty - sgn * 12 * uy + 8 * ux, ex::black, 3.0);
    }
    image.text(cx - half + 5, cy - 52, label, ex::black, 1.5);
    // damage legend
    for (int k = 0; k < 150; ++k) {
      image.fill_rectangle(10 + k, 10, 11 + k, 24, damage_colour(k / 149.0));
    }
    image.text(10, 28, "damage 0 - 1", ex::black, 1.5);
    return image;
  }

  void write_frame(const lab::FracturingSimulation& sim, const std::vector<double>& damage, io::PvdSeries& series,
                   double t) const {
    io::UnstructuredGrid particles = io::particle_grid(sim.particles());
    particles.add_point_data("damage", std::span<const double>(damage));
    io::add_particle_fluid(particles, sim.fluid(), sim.particles());
    std::vector<std::pair<std::string, io::DataSet>> parts{
        {"particles", particles}, {"breaks", io::break_grid(sim)}, {"fluid", io::fluid_image(sim.fluid())}};
    if (rock_flow_) {
      parts.emplace_back("cracks", rock_flow_->crack_grid(sim));
    }
    series.write_frame(t, parts);
  }

  void write_sequence(const std::vector<ex::Image>& frames) const {
    if (frames.empty()) {
      return;
    }
    // four panels: a quarter, half, three quarters of the run and its end
    std::vector<std::size_t> pick;
    for (const double f : {0.25, 0.5, 0.75, 1.0}) {
      const auto k = static_cast<std::size_t>(std::lround(f * static_cast<double>(frames.size() - 1)));
      if (pick.empty() || pick.back() != k) {
        pick.push_back(k);
      }
    }
    std::vector<ex::Image> small;
    for (const std::size_t k : pick) {
      small.push_back(frames[k]);
    }
    const int w = small[0].width(), h = small[0].height();
    ex::Image out(w * static_cast<int>(std::min<std::size_t>(2, small.size())), h * static_cast<int>((small.size() + 1) / 2));
    for (std::size_t k = 0; k < small.size(); ++k) {
      out.paste(small[k], w * static_cast<int>(k % 2), h * static_cast<int>(k / 2));
    }
    out.write_png(dir_ / "fracture_sequence.png");
  }

  void write_plots() const {
    ex::Series p, d, db;
    p.label = "borehole pressure";
    d.label = "D_r";
    db.label = "D_r between the holes";
    db.colour = {214, 39, 40};
    for (const Sample& s : samples_) {
      p.x.push_back(s.time * 1e3);
      p.y.push_back(s.pressure / 1e6);
      d.x.push_back(s.time * 1e3);
      d.y.push_back(s.damage);
      db.x.push_back(s.time * 1e3);
      db.y.push_back(s.damage_between);
    }
    ex::Plot plot(c_.name + ": borehole pressure (" + o_.size + " size)", "time of injection (ms)", "pressure (MPa)");
    plot.add(p);
    if (std::isfinite(c_.study_breakdown_pressure)) {
      plot.add_reference({c_.study_breakdown_pressure / 1e6, {44, 160, 44}, "study's breakdown pressure"});
    }
    plot.add_reference({lab::hubbert_willis(sigma1_, sigma3_, laboratory(c_.rock).tensile) / 1e6, {214, 39, 40},
                        "Hubbert-Willis 3 sigma3 - sigma1 + T"});
    plot.write_png(dir_ / "pressure.png");
    ex::Plot damage(c_.name + ": damage ratio (" + o_.size + " size)", "time of injection (ms)", "D_r");
    damage.add(d);
    if (holes_.size() > 1) {
      damage.add(db);
    }
    damage.write_png(dir_ / "damage.png");
  }

  ex::FracturingCase c_;
  const Options& o_;
  fs::path dir_;
  std::string signature_;
  // the run's state, in checkpoints (fields() above)
  enum Phase : std::uint8_t { confining = 0, injecting = 1 };
  std::uint8_t phase_ = confining;
  std::uint64_t confinement_done_ = 0;  // steps
  double sx_ = 0.0, sy_ = 0.0;          // the edges' stresses when the confinement ended, Pa
  std::size_t broken_in_confinement_ = 0;
  double injection_start_ = 0.0;  // s
  io::PvdSeries series_;
  std::size_t csv_rows_ = 0, fluid_rows_ = 0;
  double next_picture_ = 0.0;      // s of injection
  std::vector<ex::Image> frames_;  // the pictures so far, at half size
  bool reached_edge_ = false;
  double edge_time_ = 0.0;  // s of injection, when a fracture first reached the edge
  bool initiated_ = false;
  double initiation_time_ = 0.0, initiation_pressure_ = 0.0;
  double cavitated_at_ = -1.0;  // s of injection when a borehole first cavitated; -1: never  // when the first main fracture (10 mm) appeared
  double wall_at_checkpoint_ = 0.0, wall_before_ = 0.0;  // s of wall time before this process's piece
  std::optional<io::ProgressLine> progress_;
  double width_ = 0.0, height_ = 0.0, confinement_time_ = 0.0, max_time_ = 0.0;
  double sigma1_ = 0.0, sigma3_ = 0.0, sigma1_azimuth_ = 0.0;
  std::vector<specimen::Hole> holes_;
  std::vector<lab::BoreholeCells> boreholes_;
  std::vector<Sample> samples_;
  lab::EdgeConfinement<lab::FracturingSimulation> confinement_;
  std::vector<lab::BoreholeWall<lab::FracturingSimulation>> walls_;  // one per hole
  std::optional<lab::RockFlow<lab::FracturingSimulation>> rock_flow_;
  std::vector<double> system_volume_;
  double pressurisation_time_ = 0.0;
  double modulus_ = 0.0, tau_ = 0.0;
};

std::string fixed(double v, int digits) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*f", digits, v);
  return buffer;
}

/// DIR/<size>/cases.md: every case's summary found there, beside the study's figures.
void write_table(const fs::path& dir, const std::string& size) {
  std::map<std::string, json> summaries;
  if (fs::exists(dir)) {
    for (const auto& entry : fs::directory_iterator(dir)) {
      const fs::path file = entry.path() / "summary.json";
      if (entry.is_directory() && fs::exists(file)) {
        std::ifstream in(file);
        summaries[entry.path().filename().string()] = json::parse(in);
      }
    }
  }
  std::ostringstream md;
  md << "# Hydraulic fracturing, " << size << " size\n\n"
     << "Written by `hydraulic_fracturing --size " << size << "` from the summaries in this folder. Pressures in MPa;\n"
     << "Hubbert-Willis is 3 sigma3 - sigma1 + T with the laboratory's T (5.12 MPa for the Table 2 rock, 18.54 MPa\n"
     << "for the second). Fractures: main fractures from the holes (at least 10 mm long), each with its angle to sigma1.\n\n"
     << "| case | rock | slab (mm) | particles | sigma_x / sigma_y | breakdown | drop after it | study | Hubbert-Willis | "
        "main fractures (angle to sigma1) | study's pattern | D_r | D_r between holes | injected (ms) | stopped | wall time (s) |\n"
     << "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& [name, j] : summaries) {
    std::string angles;
    for (const json& f : j["main_fractures"]) {
      angles += (angles.empty() ? "" : ", ") + fixed(f["angle_to_sigma1_deg"].get<double>(), 0) + "°";
    }
    const auto slab = j["slab_mm"];
    md << "| " << name << " | " << j["rock"].get<std::string>() << " | " << fixed(slab[0].get<double>(), 0) << " x "
       << fixed(slab[1].get<double>(), 0) << " | " << j["particles"].get<std::size_t>() << " | "
       << fixed(j["sigma_x_MPa"].get<double>(), 0) << " / " << fixed(j["sigma_y_MPa"].get<double>(), 0) << " | "
       << fixed(j["breakdown_pressure_MPa"].get<double>(), 2) << " | "
       << fixed(100 * j["pressure_drop_after_peak"].get<double>(), 0) << " % | "
       << (j.contains("study_breakdown_pressure_MPa") ? fixed(j["study_breakdown_pressure_MPa"].get<double>(), 2) : "-")
       << " | " << fixed(j["hubbert_willis_MPa"].get<double>(), 2) << " | " << j["main_fractures"].size()
       << (angles.empty() ? "" : " (" + angles + ")") << " | " << j["study_pattern"].get<std::string>() << " | "
       << fixed(j["damage_ratio"].get<double>(), 4) << " | "
       << (j.contains("damage_ratio_between_holes") ? fixed(j["damage_ratio_between_holes"].get<double>(), 4) : "-")
       << " | " << fixed(j["injection_time_ms"].get<double>(), 3) << " | " << j["stopped"].get<std::string>() << " | "
       << fixed(j["wall_time_s"].get<double>(), 0) << " |\n";
  }
  fs::create_directories(dir);
  io::write_atomically(dir / "cases.md", [&](std::ostream& out) { out << md.str(); });
  std::printf("table of %zu cases: %s\n", summaries.size(), (dir / "cases.md").string().c_str());
}

}  // namespace

std::string megapascals(const json& j, const char* key) {
  return j.contains(key) && j[key].is_number() ? fixed(j[key].get<double>(), 2) : "-";
}

/// The figures of the cases a call ran, one line each, beside the study's, the laboratory's and
/// Hubbert-Willis's (with the laboratory's T). A case without a breakdown shows its highest pressure.
void print_side_by_side(const std::vector<json>& ran) {
  std::printf("\nthe cases side by side (MPa; fractures: main ones from the holes, angle to sigma1 in degrees):\n"
              "%-22s %-8s %-17s %5s %10s %7s %10s %12s  %-18s %s\n",
              "case", "flow", "breakdown", "fall", "initiation", "study", "laboratory", "H-W (lab T)", "fractures",
              "stopped");
  for (const json& j : ran) {
    std::string angles;
    for (const json& f : j["main_fractures"]) {
      angles += (angles.empty() ? "" : ", ") + fixed(f["angle_to_sigma1_deg"].get<double>(), 0);
    }
    const std::string fractures = std::to_string(j["main_fractures"].size()) + (angles.empty() ? "" : " (" + angles + ")");
    const std::string breakdown = j.value("breakdown_detected", false)
                                      ? megapascals(j, "breakdown_pressure_MPa")
                                      : "none (peak " + megapascals(j, "breakdown_pressure_MPa") + ")";
    const std::string hubbert = fixed(j["hubbert_willis_MPa"].get<double>(), 2) + " (" +
                                fixed(j["laboratory_tensile_strength_MPa"].get<double>(), 2) + ")";
    std::printf("%-22s %-8s %-17s %4s%% %10s %7s %10s %12s  %-18s %s\n", j["name"].get<std::string>().c_str(),
                j["flow"].get<std::string>().c_str(), breakdown.c_str(),
                fixed(100 * j["pressure_drop_after_peak"].get<double>(), 0).c_str(),
                megapascals(j, "initiation_pressure_MPa").c_str(), megapascals(j, "study_breakdown_pressure_MPa").c_str(),
                megapascals(j, "laboratory_breakdown_pressure_MPa").c_str(), hubbert.c_str(), fractures.c_str(),
                j["stopped"].get<std::string>().c_str());
  }
}

int main(int argc, char** argv) try {
  std::setvbuf(stdout, nullptr, _IOLBF, 0);  // progress lines as they come, also into a file
  const Options o = parse(argc, argv);
  const fs::path dir = o.output / o.size;
  int failed = 0;
  std::vector<json> ran;
  for (const fs::path& file : o.cases) {
    const json case_file = ex::read_json_file(file);
    const ex::FracturingCase c = ex::read_fracturing_case(case_file, file.string());
    CaseRun run(c, o, dir / c.name, run_signature(case_file, o));
    const json j = run.run();
    failed += j.value("stopped", "").rfind("unstable", 0) == 0 ? 1 : 0;
    write_table(dir, o.size);
    ran.push_back(j);
  }
  if (ran.size() > 1) {
    print_side_by_side(ran);
  }
  if (o.table_only) {
    write_table(dir, o.size);
  }
  return failed == 0 ? 0 : 1;
} catch (const std::exception& error) {
  std::cerr << error.what() << '\n';
  return 1;
}
