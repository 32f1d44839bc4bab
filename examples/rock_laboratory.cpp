// rock_laboratory: the study's virtual laboratory (its section 3.2.1). A cylinder (Phi 100 x 200 mm) is
// crushed between two plates (uniaxial compression) and a disc (Phi 50 x 25 mm) is split between two
// plates (Brazilian test), both packed from radii uniform in [0.5, 2] mm and bonded with the EBPM.
// It prints UCS, tensile strength, Young's modulus and Poisson's ratio beside the study's Table 1
// (or the second rock's targets), and with --calibrate adjusts the bond modulus and strengths until
// they meet the targets.
//
//   rock_laboratory [--rock table2|table4] [--size full|small|S] [--calibrate] [--tolerance F]
//                   [--output DIR] [--seed S] [--specimens N] [--jobs J] [--porosity N] [--density-scale F]
//                   [--speed V] ... (--help lists all)
//
// With --specimens N each parameter set is tested on N specimens (seeds S ... S + N - 1) and their mean
// is reported and calibrated; the tests run at once on --jobs threads.
//
// Outputs per test (in DIR/<rock>/<ucs|brazilian>[_run<k>][_seed<s>]): curve.csv, curve.png (stress-strain),
// failed.png (a central section coloured by damage), a VTK series specimen.pvd (particles, bonds,
// breaks and plates, a frame each time another 2 % of the bonds have broken), summary.json; and DIR/<rock>/summary.json over both tests (and the calibration history).
//
// Each test writes checkpoint.brck in its directory every --checkpoint-every seconds of wall time and
// when it ends. With --resume, a test whose checkpoint was written for the same specimen, bonds and
// loading goes on from it (a finished one is not run again), to the same figures as a run that never
// stopped: a killed calibration, run again with --resume, replays its finished runs from their
// checkpoints and continues the one it was in. Every output file is written whole under a temporary
// name and renamed.

#include "common/cli.hpp"
#include "common/image.hpp"
#include "common/plot.hpp"
#include "common/render.hpp"

#include <breccia/breccia.hpp>
#include <breccia/io/checkpoint.hpp>
#include <breccia/io/vtk_bonds.hpp>
#include <breccia/lab/calibration.hpp>
#include <breccia/lab/platen_tests.hpp>

#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <exception>
#include <mutex>
#include <thread>
#include <atomic>
#include <string>
#include <utility>
#include <vector>

using namespace breccia;
namespace ex = breccia::examples;
using nlohmann::json;

namespace {

struct Options {
  std::string rock = "table2";
  std::string size = "full";
  double scale = 1.0;  // specimen size / the study's
  double disc_scale = 1.0;  // Brazilian disc size / the study's
  bool run_ucs = true, run_brazilian = true;  // --tests
  bool calibrate = false;
  bool contact_on_bonds = false;
  bool calibrated = false;  // --bonds calibrated
  bool probe = false;       // --probe
  double probe_factor = 1.25;  // --probe-factor
  std::optional<Eigen::Vector3d> sensitivity;  // --sensitivity
  lab::RatioStrength lever = lab::RatioStrength::shear;
  double tolerance = 0.03;
  std::filesystem::path output = "out/rock_laboratory";
  std::uint64_t seed = 1;
  std::size_t specimens = 1;  // --specimens: seeds seed, seed + 1, ... per parameter set, their mean used
  std::size_t discs = 0;      // --brazilian-specimens: how many of them also get a Brazilian test (0: all)
  std::size_t jobs = 1;       // --jobs: tests run at once
  std::optional<double> ratio_per_youngs;  // --ratio-per-youngs
  double porosity = 0.397;
  double ucs_porosity = 0.0;  // the UCS cylinder's; 0: by size (see usage)
  double density_scale = 1.0;
  double speed = 0.1;
  double timestep_fraction = 0.2;
  double checkpoint_every = 600.0;  // --checkpoint-every, s of wall time (0: no checkpoints)
  bool resume = false;              // --resume
  // Bond parameters replacing the rock's (0: keep the table's).
  double bond_youngs = 0.0, tensile = 0.0, shear = 0.0, compressive = 0.0, lambda = 0.0, lambda_c = 0.0;
  double strength_cv = -1.0;  // --strength-cv (< 0: keep the table's)
  double particle_youngs = 0.0;  // --particle-youngs (0: keep the table's)
  double sliding_friction = -1.0, rolling_friction = -1.0;  // --sliding-friction, --rolling-friction (< 0: the table's)
};

void usage() {
  std::cout
      << "usage: rock_laboratory [options]\n"
         "  --rock table2|table4  the study's Table 2 rock (targets Table 1: UCS 45.24 MPa, T 5.12 MPa, E 15.64 GPa)\n"
         "                        or its second rock, Table 4 bonds (UCS 152 MPa, T 18.54 MPa, E 39.99 GPa); default table2\n"
         "  --bonds study|calibrated   the table's bonds (default), or breccia's set calibrated to the targets\n"
         "                        (lab::calibrated_table2/4: lambda_c 1.571, lambda 1.8, particle friction 0.37;\n"
         "                        table4's particles 102.41 GPa)\n"
         "  --size full|small|S   size of the UCS cylinder: full (Phi 100 x 200 mm, the study's), small (0.3 of it,\n"
         "                        Phi 30 x 60 mm), or a factor S in [0.3, 1]; default full. The Brazilian disc is\n"
         "                        always the study's Phi 50 x 25 mm\n"
         "  --disc-size S         size of the Brazilian disc as a factor S in [0.4, 1] of the study's Phi 50 x 25 mm;\n"
         "                        default 1 (for quick studies of a speed-up: the calibration is meant at 1)\n"
         "  --tests both|ucs|brazilian   which tests to run; default both (--calibrate needs both)\n"
         "  --calibrate           adjust bond E, S_t and S_s / S_t (S_c keeps its ratio to S_t) until the targets\n"
         "                        are met\n"
         "  --lever shear|compressive|radius|contact-radius   what the calibration moves to set UCS / T: S_s / S_t\n"
         "                        (default), S_c / S_t, the bond radius multiplier lambda, or the contact radius\n"
         "                        multiplier lambda_c (the bonding reach; the only lever that moves UCS / T far:\n"
         "                        docs/laboratory.md)\n"
         "  --probe               with --lever contact-radius, measure the lever's effect by a probing run instead\n"
         "                        of starting from the measured d(ln E, ln T, ln UCS/T)/d ln lambda_c = (4.06, 3.50,\n"
         "                        0.5) (Table 2 bonds, small size, lambda_c 1.5 to 1.8)\n"
         "  --probe-factor F      factor on lambda or lambda_c in the probing run of the radius levers, in [0.5, 2]\n"
         "                        and not 1; default 1.25 (below 1 probes towards a lower UCS / T)\n"
         "  --sensitivity a,b,c   d(ln E, ln T, ln UCS/T)/d ln(lever) when known (from earlier runs, another rock's\n"
         "                        probe say): the probing run is skipped and Broyden updates correct it\n"
         "  --tolerance F         calibration tolerance on each target, in (0, 0.5]; default 0.03\n"
         "  --output DIR          default out/rock_laboratory\n"
         "  --seed S              packing seed; default 1\n"
         "  --specimens N         specimens per parameter set, packed with seeds S, S + 1, ..., S + N - 1, in [1, 16];\n"
         "                        UCS, T and E are their means (and the calibration meets the targets on the means:\n"
         "                        one specimen's peaks scatter by several per cent); default 1\n"
         "  --brazilian-specimens M   how many of those specimens (the first M) also get the Brazilian test, in\n"
         "                        [1, N]; default N. A disc costs three to five cylinders, and T scatters more from\n"
         "                        seed to seed than the UCS (about 14 % against 6 %, docs/laboratory.md): the mean T is the\n"
         "                        least certain figure of an evaluation\n"
         "  --jobs J              tests run at once on threads (each on one OpenMP thread when J > 1), in [1, 64];\n"
         "                        default the smaller of 2 N and the hardware's threads\n"
         "  --ratio-per-youngs X  d ln(UCS/T) / d ln E_b for the calibration's first Jacobian, in [-2, 2]; default 0\n"
         "                        (the scalings), -0.18 with --lever contact-radius (Table 2 against Table 4's bonds)\n"
         "  --porosity N          specimen porosity in [0.39, 0.5]; default 0.397 (that of the fracturing slab)\n"
         "  --ucs-porosity N      the UCS cylinder's porosity in [0.39, 0.5]; default --porosity at full size and 0.41\n"
         "                        at --size small: packed against its walls, a cylinder's wall layers are looser than\n"
         "                        its core, so at one overall porosity a small cylinder's core is denser than the\n"
         "                        full one's (stiffer by 15 %); at 0.41 the small cylinder's E is within 3.1 % of\n"
         "                        the full-size one (docs/laboratory.md)\n"
         "  --density-scale F     mass scaling factor in [1, 100]; default 1 (none)\n"
         "  --speed V             plate closing speed in m/s, in (0, 1]; default 0.1 (the study's)\n"
         "  --bond-youngs E, --tensile S, --shear S, --compressive S   bond Young's modulus and mean strengths\n"
         "                        in Pa, in [1e6, 1e12], replacing the table's (a calibrated set, say)\n"
         "  --bond-radius L       bond radius multiplier lambda in [0.3, 2]; default the table's (1)\n"
         "  --particle-youngs E   the particles' Young's modulus in Pa, in [1e6, 1e12], replacing the table's (40\n"
         "                        GPa); it sets the Hertz-Mindlin contacts of unbonded and broken pairs. With --calibrate it\n"
         "                        keeps its ratio to the bond modulus: with every modulus scaled together each force\n"
         "                        at a given strain scales, so E follows E_b (test_lab's similarity test, docs/laboratory.md)\n"
         "  --sliding-friction M, --rolling-friction M   the particle-particle coefficients of sliding friction, in\n"
         "                        [0, 2], and of rolling friction (type A), in [0, 1], replacing the table's (0.5 and\n"
         "                        0.5); they act only where a bond has broken or never was (particle-plate ones stay)\n"
         "  --contact-radius L    contact radius multiplier lambda_c in [1, 2]: pairs closer than lambda_c (R_i + R_j)\n"
         "                        are bonded; default the table's (1.1)\n"
         "  --strength-cv X       coefficient of variation of each bond's strengths, in [0, 0.9]: S = S_mean (1 + X n),\n"
         "                        n one standard normal deviate per bond (truncated so that S >= 0); default the\n"
         "                        table's (0: every bond as strong as the mean, as in the study)\n"
         "  --contact-on-bonds    let Hertz-Mindlin act on bonded pairs as well (EDEM's bonding adds bond loads to\n"
         "                        its base contact model; the EBPM and breccia's default keep one model per pair)\n"
         "  --timestep-fraction F time step as a fraction of the critical one, in [0.01, 1]; default 0.2\n"
         "  --checkpoint-every S  each test writes checkpoint.brck in its directory every S s of wall time and when\n"
         "                        it ends, in [0, 1e6] (0: never); default 600\n"
         "  --resume              tests whose checkpoint was written for the same specimen, bonds and loading go on\n"
         "                        from it (finished ones are not run again); the others start afresh\n";
}

double number(const std::string& option, const std::string& text, double lo, double hi) {
  return ex::parse_number("rock_laboratory", option, text, lo, hi);
}

Options parse(int argc, char** argv) {
  Options o;
  bool jobs_given = false;
  for (int k = 1; k < argc; ++k) {
    const std::string option = argv[k];
    if (option == "--help" || option == "-h") {
      usage();
      std::exit(0);
    }
    if (option == "--calibrate") {
      o.calibrate = true;
      continue;
    }
    if (option == "--probe") {
      o.probe = true;
      continue;
    }
    if (option == "--contact-on-bonds") {
      o.contact_on_bonds = true;
      continue;
    }
    if (option == "--resume") {
      o.resume = true;
      continue;
    }
    if (k + 1 >= argc) {
      throw InputError("rock_laboratory: option " + option + " needs a value (see --help)");
    }
    const std::string value = argv[++k];
    if (option == "--rock") {
      if (value != "table2" && value != "table4") {
        throw InputError("rock_laboratory: --rock = '" + value + "': expected table2 or table4");
      }
      o.rock = value;
    } else if (option == "--bonds") {
      if (value != "study" && value != "calibrated") {
        throw InputError("rock_laboratory: --bonds = '" + value + "': expected study or calibrated");
      }
      o.calibrated = value == "calibrated";
    } else if (option == "--size") {
      o.size = value;
      o.scale = value == "full" ? 1.0 : value == "small" ? 0.3 : number(option, value, 0.3, 1.0);
    } else if (option == "--disc-size") {
      o.disc_scale = number(option, value, 0.4, 1.0);
    } else if (option == "--tests") {
      if (value != "both" && value != "ucs" && value != "brazilian") {
        throw InputError("rock_laboratory: --tests = '" + value + "': expected both, ucs or brazilian");
      }
      o.run_ucs = value != "brazilian";
      o.run_brazilian = value != "ucs";
    } else if (option == "--lever") {
      if (value != "shear" && value != "compressive" && value != "radius" && value != "contact-radius") {
        throw InputError("rock_laboratory: --lever = '" + value +
                         "': expected shear, compressive, radius or contact-radius");
      }
      o.lever = value == "shear"         ? lab::RatioStrength::shear
                : value == "compressive" ? lab::RatioStrength::compressive
                : value == "radius"      ? lab::RatioStrength::radius_multiplier
                                         : lab::RatioStrength::contact_radius;
    } else if (option == "--probe-factor") {
      o.probe_factor = number(option, value, 0.5, 2.0);
    } else if (option == "--sensitivity") {
      Eigen::Vector3d v;
      std::size_t start = 0;
      for (int c = 0; c < 3; ++c) {
        const std::size_t comma = c < 2 ? value.find(',', start) : value.size();
        if (comma == std::string::npos) {
          throw InputError("rock_laboratory: --sensitivity = '" + value + "': expected three numbers a,b,c");
        }
        v[c] = number(option, value.substr(start, comma - start), -100.0, 100.0);
        start = comma + 1;
      }
      o.sensitivity = v;
    } else if (option == "--tolerance") {
      o.tolerance = number(option, value, 1e-4, 0.5);
    } else if (option == "--output") {
      o.output = value;
    } else if (option == "--seed") {
      o.seed = static_cast<std::uint64_t>(number(option, value, 0, 1e18));
    } else if (option == "--specimens") {
      o.specimens = static_cast<std::size_t>(number(option, value, 1, 16));
    } else if (option == "--brazilian-specimens") {
      o.discs = static_cast<std::size_t>(number(option, value, 1, 16));
    } else if (option == "--jobs") {
      o.jobs = static_cast<std::size_t>(number(option, value, 1, 64));
      jobs_given = true;
    } else if (option == "--ratio-per-youngs") {
      o.ratio_per_youngs = number(option, value, -2.0, 2.0);
    } else if (option == "--porosity") {
      o.porosity = number(option, value, 0.39, 0.5);
    } else if (option == "--ucs-porosity") {
      o.ucs_porosity = number(option, value, 0.39, 0.5);
    } else if (option == "--density-scale") {
      o.density_scale = number(option, value, 1.0, 100.0);
    } else if (option == "--bond-youngs") {
      o.bond_youngs = number(option, value, 1e6, 1e12);
    } else if (option == "--tensile") {
      o.tensile = number(option, value, 1e6, 1e12);
    } else if (option == "--shear") {
      o.shear = number(option, value, 1e6, 1e12);
    } else if (option == "--compressive") {
      o.compressive = number(option, value, 1e6, 1e12);
    } else if (option == "--bond-radius") {
      o.lambda = number(option, value, 0.3, 2.0);
    } else if (option == "--strength-cv") {
      o.strength_cv = number(option, value, 0.0, 0.9);
    } else if (option == "--particle-youngs") {
      o.particle_youngs = number(option, value, 1e6, 1e12);
    } else if (option == "--sliding-friction") {
      o.sliding_friction = number(option, value, 0.0, 2.0);
    } else if (option == "--rolling-friction") {
      o.rolling_friction = number(option, value, 0.0, 1.0);
    } else if (option == "--contact-radius") {
      o.lambda_c = number(option, value, 1.0, 2.0);
    } else if (option == "--timestep-fraction") {
      o.timestep_fraction = number(option, value, 0.01, 1.0);
    } else if (option == "--speed") {
      o.speed = number(option, value, 1e-4, 1.0);
    } else if (option == "--checkpoint-every") {
      o.checkpoint_every = number(option, value, 0.0, 1e6);
    } else {
      ex::unknown_option("rock_laboratory", option,
                         {"--help",
                          "--calibrate",
                          "--probe",
                          "--contact-on-bonds",
                          "--resume",
                          "--rock",
                          "--bonds",
                          "--size",
                          "--disc-size",
                          "--tests",
                          "--lever",
                          "--probe-factor",
                          "--sensitivity",
                          "--tolerance",
                          "--output",
                          "--seed",
                          "--specimens",
                          "--brazilian-specimens",
                          "--jobs",
                          "--ratio-per-youngs",
                          "--porosity",
                          "--ucs-porosity",
                          "--density-scale",
                          "--bond-youngs",
                          "--tensile",
                          "--shear",
                          "--compressive",
                          "--bond-radius",
                          "--contact-radius",
                          "--particle-youngs",
                          "--sliding-friction",
                          "--rolling-friction",
                          "--strength-cv",
                          "--timestep-fraction",
                          "--speed",
                          "--checkpoint-every"});
    }
  }
  if (o.discs == 0) {
    o.discs = o.specimens;
  } else if (o.discs > o.specimens) {
    throw InputError("rock_laboratory: --brazilian-specimens = " + std::to_string(o.discs) +
                     " is outside the allowed range [1, --specimens = " + std::to_string(o.specimens) + "]");
  }
  if (!jobs_given) {
    const std::size_t tests = (o.run_ucs ? o.specimens : 0) + (o.run_brazilian ? o.discs : 0);
    o.jobs = std::max<std::size_t>(1, std::min<std::size_t>(tests, std::thread::hardware_concurrency()));
  }
  if (o.calibrate && !(o.run_ucs && o.run_brazilian)) {
    throw InputError("rock_laboratory: --calibrate needs both tests (it matches UCS, T and E); drop --tests");
  }
  return o;
}

json bond_json(const bond::TimoshenkoBeamParameters& b) {
  return {{"youngs_GPa", b.youngs_modulus / 1e9},          {"poisson", b.poisson_ratio},
          {"tensile_strength_MPa", b.tensile_strength / 1e6}, {"shear_strength_MPa", b.shear_strength / 1e6},
          {"compressive_strength_MPa", b.compressive_strength / 1e6}, {"radius_multiplier", b.radius_multiplier},
          {"contact_radius_multiplier", b.contact_radius_multiplier}, {"strength_cv", b.tensile_cv}};
}

void write_frame(io::PvdSeries& series, const lab::RockSimulation& sim, double size) {
  series.write_frame(sim.time(), {{"particles", io::particle_grid(sim.particles())},
                                  {"bonds", io::bond_grid(sim)},
                                  {"breaks", io::break_grid(sim)},
                                  {"plates", io::wall_grid(sim.walls(), 1.2 * size)}});
}

// VTK frames while a test runs: the first sample, then each time another 2 % of the bonds (at least
// 20) have broken, at most 25 frames; write_test adds the last.
struct Frames {
  io::PvdSeries series;
  std::size_t written = 0, broken_at_last = 0;
  double size;
  Frames(const std::filesystem::path& dir, double specimen_size) : series(dir, "specimen"), size(specimen_size) {
    std::filesystem::create_directories(dir);
  }
  template <class Archive, class Self>
  static void fields(Archive& a, Self& s) {  // for the test's checkpoints
    a(s.series, s.written, s.broken_at_last);
  }
  lab::TestObserver observer() {
    return [this](const lab::RockSimulation& sim, const lab::LoadSample& s) {
      const std::size_t step = std::max<std::size_t>(20, sim.bonds().size() / 50);
      if (written < 25 && (written == 0 || s.broken >= broken_at_last + step)) {
        write_frame(series, sim, size);
        broken_at_last = s.broken;
        ++written;
      }
    };
  }
};

// Writes one test's files; returns its summary.
json write_test(const std::filesystem::path& dir, io::PvdSeries& series, const std::string& name, const lab::TestResult& r,
                const lab::RockSimulation& sim, const specimen::Cylinder& shape, const specimen::PackingReport& packing,
                bool ucs, std::uint64_t seed) {
  std::filesystem::create_directories(dir);
  {
    io::CsvWriter csv(dir / "curve.csv", {"time_s", "closure_m", "strain", "force_N", "stress_Pa", "gauge_axial_strain",
                                          "gauge_lateral_strain", "broken_bonds"});
    for (const lab::LoadSample& s : r.curve) {
      const double row[] = {s.time, s.closure, s.strain, s.force, s.stress, s.gauge_strain, s.lateral_strain,
                            static_cast<double>(s.broken)};
      csv.write_row(row);
    }
  }
  std::vector<double> strain, stress;
  for (const lab::LoadSample& s : r.curve) {
    strain.push_back(s.strain * 1e3);
    stress.push_back(s.stress / 1e6);
  }
  ex::Plot plot(ucs ? "Uniaxial compression" : "Brazilian test", ucs ? "axial strain (1e-3)" : "plate closure / D (1e-3)",
                ucs ? "axial stress (MPa)" : "2P / (pi D t) (MPa)");
  plot.add({.x = strain, .y = stress, .label = name});
  plot.add_reference({r.peak_stress / 1e6, ex::Colour{214, 39, 40},
                      (ucs ? "UCS " : "T ") + detail::format_number(std::round(r.peak_stress / 1e4) / 100) + " MPa"});
  plot.write_png(dir / "curve.png");

  // A central section (|y| < 6 mm around the axis for the cylinder, seen from the front; the disc from
  // above), coloured by the fraction of each particle's bonds that broke.
  const std::vector<double> damage = lab::particle_damage(sim);
  const Vec3 c = shape.base_centre();
  const double R = shape.radius(), H = shape.height();
  const ex::View view{.lo = ucs ? Vec3(c.x() - R, c.y() - R, c.z()) : Vec3(c.x() - R, c.y() - R, c.z()),
                      .hi = ucs ? Vec3(c.x() + R, c.y() + R, c.z() + H) : Vec3(c.x() + R, c.y() + R, c.z() + H),
                      .width = ucs ? 400 : 600,
                      .caption = name + ": broken-bond fraction",
                      .from_top = !ucs};
  const auto x = sim.particles().position();
  ex::Image picture = ex::render_front(
      sim.particles(), view, [&](std::size_t a) { return ex::colour_map(std::min(1.0, 2.0 * damage[a])); },
      [&](std::size_t a) { return ucs ? std::abs(x[a].y() - c.y()) < 6e-3 : true; });
  ex::colour_bar(picture, 0.0, 0.5, "damage");
  picture.write_png(dir / "failed.png");

  write_frame(series, sim, R);

  json j = {{"test", ucs ? "uniaxial compression" : "Brazilian"},
            {"specimen", {{"diameter_mm", 2e3 * R}, {"height_mm", 1e3 * H}}},
            {"particles", r.particles},
            {"bonds", r.bonds},
            {"porosity", packing.porosity},
            {"seed", seed},
            {"steps", r.steps},
            {"timestep_s", r.timestep},
            {"wall_time_s", r.seconds},
            {"peak_strain", r.peak_strain},
            {"breaks_at_peak", r.breaks_at_peak},
            {"tension_breaks_at_peak", r.tensile_breaks_at_peak},
            {"shear_breaks_at_peak", r.shear_breaks_at_peak},
            {"compression_breaks_at_peak", r.compressive_breaks_at_peak},
            {"stopped_because", r.stopped_because}};
  if (ucs) {
    j["ucs_MPa"] = r.peak_stress / 1e6;
    j["youngs_GPa"] = r.youngs_modulus / 1e9;
    j["youngs_definition"] =
        "least-squares slope of stress against the axial strain of the middle half of the specimen, between 30% and "
        "70% of the peak";
    j["poisson"] = r.poisson_ratio;
  } else {
    j["tensile_MPa"] = r.peak_stress / 1e6;
    // Where the disc broke before it split: flat plates crush the rim they press on first (docs/laboratory.md).
    constexpr double near = 0.6;  // of the radius, from the centre along the loading axis (x)
    const auto breaks = sim.breaks();
    std::size_t near_plates = 0;
    for (std::size_t k = 0; k < std::min(r.breaks_at_peak, breaks.size()); ++k) {
      near_plates += std::abs(breaks[k].midpoint.x() - c.x()) > near * R ? 1 : 0;
    }
    j["breaks_at_peak_near_plates"] = near_plates;
    j["near_plates_definition"] = "breaks up to the peak more than " + detail::format_number(near) +
                                  " of the radius from the centre along the loading axis";
  }
  io::write_atomically(dir / "summary.json", [&](std::ostream& out) { out << j.dump(2) << '\n'; });
  return j;
}

}  // namespace

int main(int argc, char** argv) try {
  std::setvbuf(stdout, nullptr, _IOLBF, 0);  // a line per run shows while a long calibration goes on
  const Options o = parse(argc, argv);
  const auto started = std::chrono::steady_clock::now();
  lab::RockParameters rock = o.rock == "table2" ? (o.calibrated ? lab::calibrated_table2() : lab::study_table2())
                                               : (o.calibrated ? lab::calibrated_table4() : lab::study_table4());
  if (o.strength_cv >= 0.0) {
    rock.bond.tensile_cv = rock.bond.shear_cv = rock.bond.compressive_cv = o.strength_cv;
  }
  for (auto [value, field] : {std::pair{o.bond_youngs, &rock.bond.youngs_modulus}, std::pair{o.tensile, &rock.bond.tensile_strength},
                              std::pair{o.shear, &rock.bond.shear_strength}, std::pair{o.compressive, &rock.bond.compressive_strength},
                              std::pair{o.lambda, &rock.bond.radius_multiplier},
                              std::pair{o.lambda_c, &rock.bond.contact_radius_multiplier}}) {
    if (value > 0.0) {
      *field = value;
    }
  }
  if (o.contact_on_bonds) {
    rock.bond.contact_on_bonded_pairs = true;
  }
  if (o.particle_youngs > 0.0) {
    rock.particle.youngs_modulus = o.particle_youngs;
  }
  if (o.sliding_friction >= 0.0) {
    rock.particle.sliding_friction = o.sliding_friction;
  }
  if (o.rolling_friction >= 0.0) {
    rock.particle.rolling_friction = o.rolling_friction;
  }
  const lab::CalibrationTargets targets = o.rock == "table2" ? lab::table1_targets() : lab::second_rock_targets();
  const std::filesystem::path out = o.output / o.rock;
  std::filesystem::create_directories(out);

  const specimen::Cylinder cylinder(Vec3::Zero(), 0.05 * o.scale, 0.2 * o.scale);
  const specimen::Cylinder disc(Vec3::Zero(), 0.025 * o.disc_scale, 0.025 * o.disc_scale);
  // One packing pair per specimen (seeds seed, seed + 1, ...).
  struct Specimen {
    std::uint64_t seed;
    specimen::Packing cylinder, disc;
  };
  std::vector<Specimen> specimens;
  for (std::size_t k = 0; k < o.specimens; ++k) {
    specimen::PackingParameters pp;
    pp.porosity = o.porosity;
    pp.seed = o.seed + k;
    specimen::PackingParameters ucs_pp = pp;
    ucs_pp.porosity = o.ucs_porosity > 0.0 ? o.ucs_porosity : o.size == "small" ? 0.41 : o.porosity;
    Specimen sp{.seed = pp.seed,
                .cylinder = o.run_ucs ? specimen::pack(cylinder, ucs_pp) : specimen::Packing{},
                .disc = o.run_brazilian && k < o.discs ? specimen::pack(disc, pp) : specimen::Packing{}};
    for (const auto& [name, pk] : {std::pair{"cylinder", &sp.cylinder}, std::pair{"disc", &sp.disc}}) {
      if (pk->spheres.empty()) {
        continue;
      }
      std::printf("packed the %s (seed %llu): %zu spheres, porosity %.4f, largest overlap %.2f %% of the smaller "
                  "radius, coordination %.2f (bonding reach), %zu floaters removed, %.1f s\n",
                  name, static_cast<unsigned long long>(sp.seed), pk->report.count, pk->report.porosity,
                  100 * pk->report.max_overlap, pk->report.coordination_bonding, pk->report.floaters_removed,
                  pk->report.seconds);
    }
    specimens.push_back(std::move(sp));
  }
  lab::LoadingParameters loading;
  loading.closing_speed = o.speed;
  loading.density_scale = o.density_scale;
  loading.timestep_fraction = o.timestep_fraction;

  int run = 0;
  json runs = json::array();
  const std::size_t n = specimens.size();
  const std::size_t n_discs = o.run_brazilian ? o.discs : 0;
  const std::size_t n_cylinders = o.run_ucs ? n : 0;
  // The particles' modulus for bonds b: a given one (--particle-youngs) keeps its ratio to the bond modulus,
  // since with every modulus scaled by one factor every force at a given strain scales by it (test_lab's
  // similarity test) and E follows E_b; the table's stays as it is.
  const auto particle_youngs = [&](const bond::TimoshenkoBeamParameters& b) {
    return o.particle_youngs > 0.0 ? rock.particle.youngs_modulus * (b.youngs_modulus / rock.bond.youngs_modulus)
                                   : rock.particle.youngs_modulus;
  };
  const auto measure = [&](const bond::TimoshenkoBeamParameters& b) {
    lab::RockParameters r = rock;
    r.bond = b;
    r.particle.youngs_modulus = particle_youngs(b);
    const std::string tag = o.calibrate ? "_run" + std::to_string(++run) : "";
    std::vector<lab::TestResult> u(n), t(n);
    std::vector<json> ju(n), jt(n);
    // The tests of all specimens are independent: the Brazilian ones (the longer) first, on o.jobs
    // threads, each simulation on one OpenMP thread when more than one runs at once.
    std::vector<std::pair<std::size_t, bool>> tasks;  // (specimen, is UCS)
    for (std::size_t k = 0; k < n_discs; ++k) {
      tasks.emplace_back(k, false);
    }
    for (std::size_t k = 0; k < n_cylinders; ++k) {
      tasks.emplace_back(k, true);
    }
    const auto dir = [&](bool ucs, std::size_t k) {
      return out / ((ucs ? "ucs" : "brazilian") + tag + (n > 1 ? "_seed" + std::to_string(specimens[k].seed) : ""));
    };
    // A test's checkpoints, and what they must have been written for (every input of the test).
    const auto checkpointing = [&](bool ucs, std::size_t k, const lab::LoadingParameters& lp, Frames& frames) {
      lab::Checkpointing c;
      if (o.checkpoint_every > 0.0) {
        c.path = dir(ucs, k) / "checkpoint.brck";
        c.every_seconds = o.checkpoint_every;
      }
      c.resume = o.resume;
      c.signature = json{{"test", ucs ? "ucs" : "brazilian"},
                         {"seed", specimens[k].seed},
                         {"rock", o.rock},
                         {"bond",
                          {r.bond.youngs_modulus, r.bond.poisson_ratio, r.bond.radius_multiplier,
                           r.bond.contact_radius_multiplier, r.bond.tensile_strength, r.bond.compressive_strength,
                           r.bond.shear_strength, r.bond.tensile_cv, r.bond.compressive_cv, r.bond.shear_cv,
                           r.bond.seed, r.bond.damping_ratio}},
                         {"contact_on_bonds", r.bond.contact_on_bonded_pairs},
                         {"particle_youngs", r.particle.youngs_modulus},
                         {"particle_friction", {r.particle.sliding_friction, r.particle.rolling_friction}},
                         {"size", ucs ? o.scale : o.disc_scale},
                         {"porosity", ucs ? (o.ucs_porosity > 0.0 ? o.ucs_porosity : o.size == "small" ? 0.41 : o.porosity)
                                          : o.porosity},
                         {"loading",
                          {lp.closing_speed, lp.ramp_time, lp.density_scale, lp.global_damping, lp.timestep_fraction,
                           lp.stop_fraction, lp.max_strain, lp.sample_every}}}
                        .dump();
      c.save_program = [&frames](archive::Writer& w) { w(std::as_const(frames)); };
      c.load_program = [&frames](archive::Reader& rd) {
        Frames read = frames;  // whole or not at all
        rd(read);
        frames = std::move(read);
      };
      c.notice = [](const std::string& m) { std::printf("    %s\n", m.c_str()); };
      return c;
    };
    const auto run_task = [&](std::size_t k, bool ucs) {
      std::optional<lab::RockSimulation> kept;
      const Specimen& sp = specimens[k];
      if (ucs) {
        Frames frames(dir(true, k), cylinder.radius());
        const lab::Checkpointing c = checkpointing(true, k, loading, frames);
        u[k] = lab::uniaxial_compression(sp.cylinder.spheres, cylinder, r, loading, frames.observer(), &kept, &c);
        ju[k] = write_test(dir(true, k), frames.series, "UCS " + o.rock, u[k], *kept, cylinder, sp.cylinder.report,
                           true, sp.seed);
      } else {
        Frames frames(dir(false, k), disc.radius());
        lab::LoadingParameters split = loading;
        split.stop_fraction = 0.3;  // past the drops of the first crushing at the plates, to the split
        split.max_strain = 0.04;
        const lab::Checkpointing c = checkpointing(false, k, split, frames);
        t[k] = lab::brazilian(sp.disc.spheres, disc, r, split, frames.observer(), &kept, &c);
        jt[k] = write_test(dir(false, k), frames.series, "Brazilian " + o.rock, t[k], *kept, disc, sp.disc.report,
                           false, sp.seed);
      }
    };
    const std::size_t workers = std::min(o.jobs, tasks.size());
    if (workers <= 1) {
      for (const auto& [k, ucs] : tasks) {
        run_task(k, ucs);
      }
    } else {
      std::atomic<std::size_t> next{0};
      std::mutex failure_lock;
      std::exception_ptr failure;
      std::vector<std::thread> pool;
      for (std::size_t w = 0; w < workers; ++w) {
        pool.emplace_back([&] {
          set_thread_count(1);
          for (std::size_t i = next++; i < tasks.size(); i = next++) {
            try {
              run_task(tasks[i].first, tasks[i].second);
            } catch (...) {
              const std::lock_guard<std::mutex> guard(failure_lock);
              if (!failure) {
                failure = std::current_exception();
              }
              next = tasks.size();  // start no further test
            }
          }
        });
      }
      for (std::thread& th : pool) {
        th.join();
      }
      if (failure) {
        std::rethrow_exception(failure);
      }
    }
    // The means of each test over its own specimens (UCS, E and the UCS fractions over the cylinders,
    // T and the Brazilian fractions over the discs).
    std::vector<lab::Measurement> cylinders(std::max<std::size_t>(n_cylinders, 1)), discs(std::max<std::size_t>(n_discs, 1));
    json specimen_runs = json::array();
    for (std::size_t k = 0; k < n; ++k) {
      if (k < n_cylinders) {
        cylinders[k] = lab::Measurement{.ucs = u[k].peak_stress,
                                        .youngs = u[k].youngs_modulus,
                                        .ucs_compression_fraction = u[k].compression_fraction_at_peak(),
                                        .ucs_shear_fraction = u[k].shear_fraction_at_peak()};
      }
      if (k < n_discs) {
        discs[k] = lab::Measurement{.tensile = t[k].peak_stress,
                                    .brazilian_compression_fraction = t[k].compression_fraction_at_peak(),
                                    .brazilian_shear_fraction = t[k].shear_fraction_at_peak()};
      }
      if (n > 1) {
        // Only the tests this specimen ran (the first M of N are split, and --tests may leave one out).
        char ucs_part[128] = "", disc_part[64] = "";
        if (k < n_cylinders) {
          std::snprintf(ucs_part, sizeof ucs_part, " UCS %.2f MPa, E %.2f GPa, nu %.3f (%.0f s)", u[k].peak_stress / 1e6,
                        u[k].youngs_modulus / 1e9, u[k].poisson_ratio, u[k].seconds);
        }
        if (k < n_discs) {
          std::snprintf(disc_part, sizeof disc_part, "%s T %.2f MPa (%.0f s)", k < n_cylinders ? ";" : "",
                        t[k].peak_stress / 1e6, t[k].seconds);
        }
        std::printf("    seed %llu:%s%s\n", static_cast<unsigned long long>(specimens[k].seed), ucs_part, disc_part);
      }
      specimen_runs.push_back({{"seed", specimens[k].seed}, {"ucs", ju[k]}, {"brazilian", jt[k]}});
    }
    const lab::Measurement mean_u = lab::mean_measurement(cylinders), se_u = lab::standard_error(cylinders);
    const lab::Measurement mean_t = lab::mean_measurement(discs), se_t = lab::standard_error(discs);
    lab::Measurement mean = mean_u;
    mean.tensile = mean_t.tensile;
    mean.brazilian_compression_fraction = mean_t.brazilian_compression_fraction;
    mean.brazilian_shear_fraction = mean_t.brazilian_shear_fraction;
    lab::Measurement se = se_u;
    se.tensile = se_t.tensile;
    double seconds_ucs = 0.0, seconds_brazilian = 0.0, nu = 0.0;
    for (std::size_t k = 0; k < n; ++k) {
      seconds_ucs += u[k].seconds;
      seconds_brazilian += t[k].seconds;
      nu += u[k].poisson_ratio / static_cast<double>(std::max<std::size_t>(n_cylinders, 1));
    }
    std::printf("  bond E %.4g GPa, particle E %.4g GPa, lambda %.3g, lambda_c %.4g, S_t %.4g MPa, S_s %.4g MPa, "
                "S_c %.4g MPa -> %sUCS %.2f MPa, T %.2f MPa, E %.2f GPa, nu %.3f (UCS %.0f s, Brazilian %.0f s%s)\n",
                b.youngs_modulus / 1e9, r.particle.youngs_modulus / 1e9, b.radius_multiplier, b.contact_radius_multiplier,
                b.tensile_strength / 1e6, b.shear_strength / 1e6, b.compressive_strength / 1e6, n > 1 ? "mean " : "",
                mean.ucs / 1e6,
                mean.tensile / 1e6, mean.youngs / 1e9, nu, seconds_ucs, seconds_brazilian,
                n > 1 ? ", summed over the specimens" : "");
    if (n_cylinders > 1) {
      std::printf("    standard error of the mean over %zu cylinders: UCS %.2f MPa (%.1f %%), E %.2f GPa (%.1f %%)\n",
                  n_cylinders, se.ucs / 1e6, 100 * se.ucs / mean.ucs, se.youngs / 1e9, 100 * se.youngs / mean.youngs);
    }
    if (n_discs > 1) {
      std::printf("    standard error of the mean over %zu discs: T %.2f MPa (%.1f %%)\n", n_discs, se.tensile / 1e6,
                  100 * se.tensile / mean.tensile);
    }
    runs.push_back({{"bond", bond_json(b)},
                    {"particle_youngs_GPa", r.particle.youngs_modulus / 1e9},
                    {"ucs_MPa", mean.ucs / 1e6},
                    {"tensile_MPa", mean.tensile / 1e6},
                    {"youngs_GPa", mean.youngs / 1e9},
                    {"standard_error", {{"ucs_MPa", se.ucs / 1e6}, {"tensile_MPa", se.tensile / 1e6}, {"youngs_GPa", se.youngs / 1e9}}},
                    {"specimens", specimen_runs}});
    return mean;
  };

  std::printf("rock %s, UCS cylinder at %.2f of the study's size, plates closing at %g m/s, density scale %g\n",
              o.rock.c_str(), o.scale, o.speed, o.density_scale);
  lab::Measurement m;
  bond::TimoshenkoBeamParameters final_bond = rock.bond;
  bool converged = false;
  std::size_t runs_done = 1;
  if (o.calibrate) {
    lab::CalibrationOptions co;
    co.tolerance = o.tolerance;
    co.ratio = o.lever;
    co.radius_probe = o.probe_factor;
    if (o.sensitivity) {
      co.lever_sensitivity = o.sensitivity;
    }
    if (o.lever == lab::RatioStrength::contact_radius && !o.probe && !o.sensitivity) {
      // The secant from lambda_c 1.5 to 1.795 (UCS cylinder Phi 30 x 60 mm at porosity 0.397, density scale
      // 25): E / E_b 1.292 -> 2.68, T / S_t 0.221 -> 0.414, UCS / T 7.88 -> 8.02 (8.41 at 1.7: UCS / T is
      // near its largest there, and within the scatter of the peaks). Broyden updates correct it.
      co.lever_sensitivity = Eigen::Vector3d(4.06, 3.50, 0.5);
    }
    // UCS / T fell from 8.79 (Table 2's calibrated bonds, E_b 6.55 GPa) to 7.37 (Table 4's, 16.63 GPa)
    // at one geometry (lambda_c 1.4, lambda 1.5): about E_b^-0.18, bonds stiffer against the particles'
    // 40 GPa leaving the contacts a smaller share of the peak. Broyden updates correct it.
    co.ratio_per_bond_youngs =
        o.ratio_per_youngs ? *o.ratio_per_youngs : o.lever == lab::RatioStrength::contact_radius ? -0.18 : 0.0;
    const lab::CalibrationResult c = lab::calibrate(measure, rock.bond, targets, co);
    m = c.measured;
    final_bond = c.bond;
    converged = c.converged;
    runs_done = c.runs.size();
  } else {
    m = measure(rock.bond);
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  const auto err = [](double a, double b) { return 100.0 * (a / b - 1.0); };
  std::printf("\n%s            target     breccia    error\n", o.rock.c_str());
  const auto row = [&](const char* name, double target, double value, bool measured) {
    if (measured) {
      std::printf("%-18s %8.2f   %8.2f   %+6.2f %%\n", name, target, value, err(value, target));
    } else {
      std::printf("%-18s %8.2f   (test not run)\n", name, target);
    }
  };
  row("UCS (MPa)", targets.ucs / 1e6, m.ucs / 1e6, o.run_ucs);
  row("tensile (MPa)", targets.tensile / 1e6, m.tensile / 1e6, o.run_brazilian);
  row("Young's (GPa)", targets.youngs / 1e9, m.youngs / 1e9, o.run_ucs);
  if (o.rock == "table2") {
    std::printf("(the study's own EDEM figures for Table 2: 45.67 MPa, 5.06 MPa, 15.86 GPa)\n");
  }
  if (o.calibrate) {
    std::printf("calibration %s after %zu runs: bond E %.4g GPa, particle E %.4g GPa, lambda %.3g, lambda_c %.4g, S_t "
                "%.4g MPa, S_s %.4g MPa, S_c %.4g MPa\n",
                converged ? "converged" : "did NOT converge", runs_done, final_bond.youngs_modulus / 1e9,
                particle_youngs(final_bond) / 1e9, final_bond.radius_multiplier, final_bond.contact_radius_multiplier,
                final_bond.tensile_strength / 1e6, final_bond.shear_strength / 1e6, final_bond.compressive_strength / 1e6);
  }
  std::printf("wall time %.0f s; outputs in %s\n", seconds, out.string().c_str());
  json summary = {{"rock", o.rock},
                  {"size_factor", o.scale},
                  {"targets", {{"ucs_MPa", targets.ucs / 1e6}, {"tensile_MPa", targets.tensile / 1e6}, {"youngs_GPa", targets.youngs / 1e9}}},
                  {"ucs_MPa", o.run_ucs ? json(m.ucs / 1e6) : json(nullptr)},
                  {"tensile_MPa", o.run_brazilian ? json(m.tensile / 1e6) : json(nullptr)},
                  {"youngs_GPa", o.run_ucs ? json(m.youngs / 1e9) : json(nullptr)},
                  {"disc_size_factor", o.disc_scale},
                  {"bond", bond_json(final_bond)},
                  {"particle_youngs_GPa", particle_youngs(final_bond) / 1e9},
                  {"sliding_friction", rock.particle.sliding_friction},
                  {"rolling_friction", rock.particle.rolling_friction},
                  {"calibrated", o.calibrate},
                  {"converged", converged},
                  {"runs", runs},
                  {"seed", o.seed},
                  {"specimens", o.specimens},
                  {"brazilian_specimens", o.discs},
                  {"closing_speed_m_per_s", o.speed},
                  {"density_scale", o.density_scale},
                  {"wall_time_s", seconds}};
  io::write_atomically(out / "summary.json", [&](std::ostream& out_file) { out_file << summary.dump(2) << '\n'; });
  return !o.calibrate || converged ? 0 : 2;
} catch (const std::exception& error) {
  std::cerr << error.what() << '\n';
  return 1;
}
