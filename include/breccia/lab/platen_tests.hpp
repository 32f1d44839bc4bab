#ifndef BRECCIA_LAB_PLATEN_TESTS_HPP
#define BRECCIA_LAB_PLATEN_TESTS_HPP

/// The virtual laboratory's two tests, both a specimen squeezed between two rigid loading plates:
///
/// - uniaxial compression of an upright cylinder (the study: Phi 100 x 200 mm): plates normal to z;
///   stress = mean plate force / initial cross-section, axial strain = plate closure / initial height;
///   UCS = peak stress. The moduli use strains measured on the specimen, as strain gauges do (the plate
///   closure also holds the compliance of the particle-plate contacts, which does not scale with the
///   bonds): over the particles of the middle half of the height, the axial strain is the least-squares
///   slope of u_z against z and the lateral strain that of u_r against r. Young's modulus E = the
///   least-squares slope of stress against that axial strain over the rising branch between 30 % and
///   70 % of the peak (ISRM's "average modulus of the linear portion"); Poisson's ratio = the slope of
///   lateral extension against axial shortening over the same points.
/// - Brazilian test of a disc (the study: Phi 50 x 25 mm, axis z): plates normal to x press on two
///   opposite generators; tensile strength sigma_t = 2 P / (pi D t) at the peak force P (ISRM 1978).
///
/// The plates close at `closing_speed` (each moves at half of it, so the loading is symmetric); the
/// speed is ramped up over the first `ramp_time` so that the start sends no stress wave through
/// the specimen. A run stops when the load has fallen below `stop_fraction` of its peak, or at
/// `max_strain`.
///
/// Quasi-static loading is what the tests measure, and a run's cost grows with the number of time
/// steps. Two explicit, documented speed-ups are offered, both off by default:
///   density_scale f > 1  multiplies the particle density (mass scaling: the step grows by sqrt f);
///   the plates' speed, if raised, shortens the run in proportion.
/// Both make the specimen's inertia matter more; tests/test_lab.cpp measures what they change.

#include "breccia/io/checkpoint.hpp"
#include "breccia/lab/rock.hpp"
#include "breccia/specimen/shapes.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <filesystem>
#include <functional>
#include <limits>
#include <numbers>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace breccia::lab {

struct LoadingParameters {
  double closing_speed = 0.1;      ///< m/s, the study's loading rate; > 0
  double ramp_time = -1.0;         ///< s; < 0: four times the time a P wave takes to cross the specimen
  double density_scale = 1.0;      ///< mass scaling factor, >= 1
  double global_damping = 0.0;     ///< Cundall's damping alpha in [0, 1) (0: none, as in the study)
  double timestep_fraction = 0.2;  ///< of the critical step, in (0, 1]; see the file comment
  double stop_fraction = 0.7;      ///< stop once the load is below this fraction of its peak, in (0, 1)
  double max_strain = 0.02;        ///< stop at this plate closure / specimen size, > 0
  std::size_t sample_every = 20;   ///< steps between samples of the curve, >= 1
};

/// One point of a test's curve.
struct LoadSample {
  double time = 0.0;            ///< s
  double closure = 0.0;         ///< plate closure (m)
  double strain = 0.0;          ///< closure / initial plate separation
  double force = 0.0;           ///< mean of the two plates' normal forces (N)
  double stress = 0.0;          ///< UCS: force / area; Brazilian: 2 P / (pi D t) (Pa)
  double lateral_strain = 0.0;  ///< UCS: radial strain of the middle half (extension positive); else 0
  double gauge_strain = 0.0;    ///< UCS: axial strain of the middle half (shortening positive); else 0
  std::size_t broken = 0;       ///< bonds broken so far

  template <class Archive, class Self>
  static void fields(Archive& a, Self& s) {
    a(s.time, s.closure, s.strain, s.force, s.stress, s.lateral_strain, s.gauge_strain, s.broken);
  }
};

struct TestResult {
  std::vector<LoadSample> curve;
  double peak_stress = 0.0;          ///< UCS or tensile strength (Pa)
  double peak_strain = 0.0;
  double youngs_modulus = 0.0;       ///< UCS only (Pa); 0 when too few points lie in the window
  double poisson_ratio = 0.0;        ///< UCS only
  std::size_t particles = 0;
  std::size_t bonds = 0;
  std::size_t breaks_at_peak = 0;
  std::size_t tensile_breaks_at_peak = 0;  ///< of those, tension failures
  std::size_t shear_breaks_at_peak = 0;
  std::size_t compressive_breaks_at_peak = 0;
  std::size_t steps = 0;
  double timestep = 0.0;             ///< s
  double seconds = 0.0;              ///< wall time of the loading
  std::string stopped_because;

  template <class Archive, class Self>
  static void fields(Archive& a, Self& s) {
    a(s.curve, s.peak_stress, s.peak_strain, s.youngs_modulus, s.poisson_ratio, s.particles, s.bonds, s.breaks_at_peak,
      s.tensile_breaks_at_peak, s.shear_breaks_at_peak, s.compressive_breaks_at_peak, s.steps, s.timestep, s.seconds,
      s.stopped_because);
  }
  /// Fraction of shear failures among the breaks up to the peak (0 when there were none).
  [[nodiscard]] double shear_fraction_at_peak() const noexcept {
    return breaks_at_peak == 0 ? 0.0 : static_cast<double>(shear_breaks_at_peak) / static_cast<double>(breaks_at_peak);
  }
  /// Fraction of compression failures among the breaks up to the peak (0 when there were none).
  [[nodiscard]] double compression_fraction_at_peak() const noexcept {
    return breaks_at_peak == 0 ? 0.0
                               : static_cast<double>(compressive_breaks_at_peak) / static_cast<double>(breaks_at_peak);
  }
};

/// Called after each sample: observe(simulation, sample).
using TestObserver = std::function<void(const RockSimulation&, const LoadSample&)>;

/// Checkpoints of a long test (io/checkpoint.hpp): every `every_seconds` of wall time, and once more
/// when the test ends, the simulation, the curve so far and the caller's own state (its output series,
/// say) are written to `path`. With `resume`, a test whose checkpoint exists and was written for the
/// same test (the same `signature`: the caller's description of the specimen, rock and loading) goes
/// on from it, to the same result as a run that never stopped; a finished one is not run again. A
/// checkpoint of another signature, or one that cannot be read, is reported to `notice` and the test
/// starts afresh.
struct Checkpointing {
  std::filesystem::path path;                           ///< empty: no checkpoints
  double every_seconds = 600.0;                         ///< wall time between checkpoints, > 0
  bool resume = false;
  std::string signature;                                ///< what the checkpoint must have been written for
  std::function<void(archive::Writer&)> save_program;  ///< the caller's state (may be empty)
  std::function<void(archive::Reader&)> load_program;
  std::function<void(const std::string&)> notice;      ///< messages about skipped checkpoints (may be empty)
};

namespace detail {

inline void validate(const LoadingParameters& p) {
  require_positive("LoadingParameters.closing_speed", p.closing_speed);
  require_finite("LoadingParameters.ramp_time", p.ramp_time);
  require_in_range("LoadingParameters.density_scale", p.density_scale, 1.0, 1e12, true, true);
  require_in_range("LoadingParameters.global_damping", p.global_damping, 0.0, 1.0, true, false);
  require_in_range("LoadingParameters.timestep_fraction", p.timestep_fraction, 0.0, 1.0, false, true);
  require_in_range("LoadingParameters.stop_fraction", p.stop_fraction, 0.0, 1.0, false, false);
  require_positive("LoadingParameters.max_strain", p.max_strain);
  require_positive("LoadingParameters.sample_every", static_cast<double>(p.sample_every));
}

/// Least-squares slope of y against x.
[[nodiscard]] inline double slope(const std::vector<double>& x, const std::vector<double>& y) {
  const double n = static_cast<double>(x.size());
  double sx = 0.0, sy = 0.0, sxx = 0.0, sxy = 0.0;
  for (std::size_t k = 0; k < x.size(); ++k) {
    sx += x[k];
    sy += y[k];
    sxx += x[k] * x[k];
    sxy += x[k] * y[k];
  }
  const double d = n * sxx - sx * sx;
  return d > 0.0 ? (n * sxy - sx * sy) / d : 0.0;
}

/// What a test's curve and breaks give once it has ended: the failure modes of the first peak_breaks
/// breaks (those up to the peak), and E and nu, the least-squares slopes of stress and of lateral
/// strain against gauge strain over the rising branch between 30 % and 70 % of the peak.
template <class Breaks>
void finish(TestResult& result, const Breaks& breaks, std::size_t peak_breaks) {
  result.breaks_at_peak = peak_breaks;
  for (std::size_t k = 0; k < peak_breaks; ++k) {
    switch (static_cast<bond::BeamFailure>(breaks[k].mode)) {
      case bond::BeamFailure::tension: ++result.tensile_breaks_at_peak; break;
      case bond::BeamFailure::shear: ++result.shear_breaks_at_peak; break;
      case bond::BeamFailure::compression: ++result.compressive_breaks_at_peak; break;
      default: break;
    }
  }
  std::vector<double> strain, stress, lateral;
  for (const LoadSample& s : result.curve) {
    if (s.strain > result.peak_strain) {
      break;
    }
    if (s.stress >= 0.3 * result.peak_stress && s.stress <= 0.7 * result.peak_stress) {
      strain.push_back(s.gauge_strain);
      stress.push_back(s.stress);
      lateral.push_back(s.lateral_strain);
    }
  }
  if (strain.size() >= 3) {
    result.youngs_modulus = slope(strain, stress);
    result.poisson_ratio = slope(strain, lateral);
  }
}

/// Squeezes the specimen between two plates normal to axis `axis`; the reported stress is the mean
/// plate force times stress_per_newton; `gauges(sim)` gives the axial and lateral strains measured on
/// the specimen ({0, 0}: the moduli come out 0, not measured).
template <class Gauges>
TestResult platen_test(RockSimulation& sim, int axis, double stress_per_newton, const LoadingParameters& p,
                       Gauges&& gauges, const TestObserver& observe, const Checkpointing* checkpoints) {
  const auto x = sim.particles().position();
  const auto r = sim.particles().radius();
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (std::size_t a = 0; a < sim.particles().size(); ++a) {
    lo = std::min(lo, x[a][axis] - r[a]);
    hi = std::max(hi, x[a][axis] + r[a]);
  }
  const double gap0 = hi - lo;
  const Vec3 along = Vec3::Unit(axis);
  Vec3 p_lo = Vec3::Zero(), p_hi = Vec3::Zero();
  p_lo[axis] = lo;
  p_hi[axis] = hi;
  const std::size_t bottom = sim.add_wall(PlaneWall::moving(p_lo, along, plate_material, Vec3::Zero()));
  const std::size_t top = sim.add_wall(PlaneWall::moving(p_hi, -along, plate_material, Vec3::Zero()));
  sim.set_expected_impact_speed(p.closing_speed);
  const double dt = p.timestep_fraction * sim.timestep_limits().critical();
  sim.set_timestep(dt);

  // P-wave time across the specimen, for the default ramp: c = sqrt(E_b / rho) is an upper bound of
  // the bonded medium's wave speed.
  const Material& rock = sim.materials()[rock_material];
  const double wave_speed = std::sqrt(sim.bond_law().parameters().youngs_modulus / rock.density);
  const double ramp = p.ramp_time >= 0.0 ? p.ramp_time : 4.0 * gap0 / wave_speed;

  TestResult result;
  result.particles = sim.particles().size();
  result.bonds = sim.bonds().size();
  result.timestep = dt;
  auto started = std::chrono::steady_clock::now();
  double peak = 0.0;
  std::size_t peak_breaks = 0;
  bool finished = false;
  const bool checkpointing = checkpoints != nullptr && !checkpoints->path.empty();
  // The loop's state, beside the simulation's, in a checkpoint.
  const auto loop_state = [&](auto& archive, auto& r, auto& pk, auto& pb, auto& done) {
    archive(r, pk, pb, done);
  };
  const auto save = [&] {
    result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    io::save_checkpoint(sim, checkpoints->path, [&](archive::Writer& w) {
      w(checkpoints->signature);
      loop_state(w, std::as_const(result), std::as_const(peak), std::as_const(peak_breaks), std::as_const(finished));
      if (checkpoints->save_program) {
        checkpoints->save_program(w);
      }
    });
  };
  if (checkpointing && checkpoints->resume && std::filesystem::exists(checkpoints->path)) {
    const auto say = [&](const std::string& m) {
      if (checkpoints->notice) {
        checkpoints->notice(m);
      }
    };
    bool program_read = false;
    try {
      // load_checkpoint replaces sim only when all of the file was read; a checkpoint of another test
      // is refused from inside, so that it never does.
      TestResult r;
      double pk = 0.0;
      std::size_t pb = 0;
      bool done = false;
      io::load_checkpoint(sim, checkpoints->path, [&](archive::Reader& reader) {
        std::string signature;
        reader(signature);
        if (signature != checkpoints->signature) {
          reader.fail("was written for another test");
        }
        loop_state(reader, r, pk, pb, done);
        if (checkpoints->load_program) {
          program_read = true;
          checkpoints->load_program(reader);
        }
      });
      result = std::move(r);
      peak = pk;
      peak_breaks = pb;
      finished = done;
      started -= std::chrono::duration_cast<std::chrono::steady_clock::duration>(
          std::chrono::duration<double>(result.seconds));  // wall time accumulates over resumed runs
      say("resumed " + checkpoints->path.string() + (finished ? " (finished)" : "") + " at step " +
          std::to_string(sim.step_count()));
    } catch (const CheckpointError& e) {
      if (program_read) {
        throw;  // the caller's own state may be half read: going on from it would be wrong
      }
      say(std::string(e.what()) + "; the test starts afresh");
    }
  }
  auto last_checkpoint = std::chrono::steady_clock::now();
  while (!finished) {
    const double t = sim.time();
    const double speed = 0.5 * p.closing_speed * std::min(1.0, ramp > 0.0 ? t / ramp : 1.0);
    sim.walls()[bottom].set_velocity(speed * along);
    sim.walls()[top].set_velocity(-speed * along);
    sim.run(p.sample_every);
    result.steps += p.sample_every;
    LoadSample s;
    s.time = sim.time();
    s.closure = (sim.walls()[bottom].displacement() - sim.walls()[top].displacement()).dot(along);
    s.strain = s.closure / gap0;
    s.force = 0.5 * (sim.walls()[bottom].normal_force() + sim.walls()[top].normal_force());
    s.stress = s.force * stress_per_newton;
    const std::array<double, 2> strains = gauges(sim);
    s.gauge_strain = strains[0];
    s.lateral_strain = strains[1];
    s.broken = sim.breaks().size();
    result.curve.push_back(s);
    if (s.stress > peak) {
      peak = s.stress;
      result.peak_stress = s.stress;
      result.peak_strain = s.strain;
      peak_breaks = s.broken;
    }
    if (observe) {
      observe(sim, s);
    }
    if (peak > 0.0 && s.stress < p.stop_fraction * peak && s.broken > 0) {
      result.stopped_because = "the load fell below " + breccia::detail::format_number(p.stop_fraction) +
                               " of its peak";
      finished = true;
    } else if (s.strain >= p.max_strain) {
      result.stopped_because = "the strain reached LoadingParameters.max_strain = " +
                               breccia::detail::format_number(p.max_strain);
      finished = true;
    }
    if (checkpointing &&
        (finished || std::chrono::duration<double>(std::chrono::steady_clock::now() - last_checkpoint).count() >=
                         checkpoints->every_seconds)) {
      save();
      last_checkpoint = std::chrono::steady_clock::now();
    }
  }
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  finish(result, sim.breaks(), peak_breaks);
  return result;
}

}  // namespace detail

/// Uniaxial compression of a bonded cylinder (made from a packing of `shape`, axis z). The simulation
/// is made here; pass `keep` to receive it after the test (for pictures and output).
inline TestResult uniaxial_compression(std::span<const specimen::Sphere> spheres, const specimen::Cylinder& shape,
                                       const RockParameters& rock, const LoadingParameters& loading,
                                       const TestObserver& observe = {}, std::optional<RockSimulation>* keep = nullptr,
                                       const Checkpointing* checkpoints = nullptr) {
  detail::validate(loading);
  RockSimulation sim = make_rock_simulation(spheres, rock, loading.density_scale, loading.global_damping);
  const double area = std::numbers::pi * shape.radius() * shape.radius();
  // Initial radial position and height of each particle of the middle half, by id.
  const std::size_t n = sim.particles().size();
  std::vector<double> rho0(n, 0.0), z0(n, 0.0);
  std::vector<char> middle(n, 0);
  const Vec3 axis_point = shape.base_centre();
  double z_mean = 0.0, count = 0.0;
  {
    const auto x = sim.particles().position();
    const auto id = sim.particles().id();
    for (std::size_t a = 0; a < n; ++a) {
      const double h = (x[a].z() - axis_point.z()) / shape.height();
      rho0[id[a]] = std::hypot(x[a].x() - axis_point.x(), x[a].y() - axis_point.y());
      z0[id[a]] = x[a].z();
      middle[id[a]] = h > 0.25 && h < 0.75 ? 1 : 0;
      if (middle[id[a]] != 0) {
        z_mean += x[a].z();
        count += 1.0;
      }
    }
    z_mean = count > 0.0 ? z_mean / count : 0.0;
  }
  // Least squares over the middle half: u_z = c + eps_z (z0 - mean z0), u_r = eps_r r0.
  const auto gauges = [&](const RockSimulation& s) {
    const auto x = s.particles().position();
    const auto id = s.particles().id();
    double zz = 0.0, uz = 0.0, rr = 0.0, ur = 0.0;
    for (std::size_t a = 0; a < s.particles().size(); ++a) {
      const std::size_t k = id[a];
      if (middle[k] == 0) {
        continue;
      }
      const double dz = z0[k] - z_mean;
      zz += dz * dz;
      uz += (x[a].z() - z0[k]) * dz;
      const double rho = std::hypot(x[a].x() - axis_point.x(), x[a].y() - axis_point.y());
      rr += rho0[k] * rho0[k];
      ur += (rho - rho0[k]) * rho0[k];
    }
    return std::array<double, 2>{zz > 0.0 ? -uz / zz : 0.0, rr > 0.0 ? ur / rr : 0.0};
  };
  TestResult result = detail::platen_test(sim, 2, 1.0 / area, loading, gauges, observe, checkpoints);
  if (keep != nullptr) {
    keep->emplace(std::move(sim));
  }
  return result;
}

/// Brazilian test of a bonded disc (made from a packing of `shape`, axis z), plates normal to x. Flat
/// plates crush the particles they touch first: the load drops, then climbs again as the contacts
/// widen, until the disc splits. Use a low LoadingParameters::stop_fraction (0.3, say) so that the run
/// does not stop at the first drop; rock_laboratory does.
inline TestResult brazilian(std::span<const specimen::Sphere> spheres, const specimen::Cylinder& shape,
                            const RockParameters& rock, const LoadingParameters& loading,
                            const TestObserver& observe = {}, std::optional<RockSimulation>* keep = nullptr,
                            const Checkpointing* checkpoints = nullptr) {
  detail::validate(loading);
  RockSimulation sim = make_rock_simulation(spheres, rock, loading.density_scale, loading.global_damping);
  const double per_newton = 2.0 / (std::numbers::pi * 2.0 * shape.radius() * shape.height());
  TestResult result =
      detail::platen_test(sim, 0, per_newton, loading, [](const RockSimulation&) { return std::array<double, 2>{}; }, observe,
                          checkpoints);
  if (keep != nullptr) {
    keep->emplace(std::move(sim));
  }
  return result;
}

}  // namespace breccia::lab

#endif  // BRECCIA_LAB_PLATEN_TESTS_HPP
