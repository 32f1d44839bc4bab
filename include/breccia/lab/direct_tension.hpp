#ifndef BRECCIA_LAB_DIRECT_TENSION_HPP
#define BRECCIA_LAB_DIRECT_TENSION_HPP

/// Direct (uniaxial) tension of a bonded prism: the rock's own tensile strength, which the Brazilian
/// test infers only indirectly.
///
/// The particles whose centres lie within `grip_length` of the prism's two ends normal to x are
/// gripped (Motion::prescribed) and pulled apart along x at LoadingParameters::closing_speed (each end
/// at half of it, ramped up over ramp_time as in the platen tests). The stress is the mean of the two
/// grips' forces along x over the prism's section (y extent times z extent), tension positive; the
/// strain is measured on the specimen, as a clip gauge does: the least-squares slope of u_x against x
/// over the particles of the middle half of the length. Young's modulus is the slope of stress
/// against that strain between 30 % and 70 % of the peak; Poisson's ratio that of the lateral (y)
/// contraction, from u_y against y over the same particles. A run stops once the stress has fallen
/// below stop_fraction of its peak after a bond broke, or at max_strain (grip separation over the
/// initial gauge length between the grips).
///
/// With the bonded-particle rocks of lab/rock.hpp the direct tensile strength is far above the
/// Brazilian disc's 2 P / (pi D t): the disc fails first under its plates (test_lab checks that most
/// of its breaks before the peak lie there), so the calibrated "T" is a property of the test, not of
/// the rock (docs/fluid.md, "The level").

#include "breccia/lab/platen_tests.hpp"
#include "breccia/specimen/shapes.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <limits>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace breccia::lab {

/// The grips' forces along x and what a test needs to know about them.
struct GripForces {
  double low = 0.0;   ///< sum of the x forces on the grip at the low-x end (N; pulled towards +x: > 0)
  double high = 0.0;  ///< at the high-x end (< 0 in tension)
  /// Tension carried through the prism (N): the mean of the two grips' pulls.
  [[nodiscard]] double tension() const noexcept { return 0.5 * (low - high); }
};

/// The two grips' forces along x at the last force evaluation (particles gripped: `gripped[id]` is
/// -1 at the low end, +1 at the high end, 0 elsewhere).
[[nodiscard]] inline GripForces grip_forces(const RockSimulation& sim, std::span<const signed char> gripped) {
  GripForces g;
  const auto f = sim.particles().force();
  const auto id = sim.particles().id();
  for (std::size_t a = 0; a < sim.particles().size(); ++a) {
    const signed char side = gripped[id[a]];
    if (side < 0) {
      g.low += f[a].x();
    } else if (side > 0) {
      g.high += f[a].x();
    }
  }
  return g;
}

/// Pulls a bonded prism (a packing of `box`) apart along x; see the file comment. `grip_length` (m)
/// must lie in (0, a quarter of the box's length along x). The simulation is made here; pass `keep`
/// to receive it after the test, and `grips` to receive the grips' forces at the peak.
inline TestResult direct_tension(std::span<const specimen::Sphere> spheres, const specimen::Box& box,
                                 const RockParameters& rock, const LoadingParameters& loading, double grip_length,
                                 const TestObserver& observe = {}, std::optional<RockSimulation>* keep = nullptr,
                                 GripForces* grips = nullptr) {
  detail::validate(loading);
  const Vec3 lower = box.lower(), upper = box.upper();
  const double length = upper.x() - lower.x();
  require_in_range("direct_tension grip_length", grip_length, 0.0, 0.25 * length, false, false);
  RockSimulation sim = make_rock_simulation(spheres, rock, loading.density_scale, loading.global_damping);
  const std::size_t n = sim.particles().size();
  std::vector<signed char> gripped(n, 0);
  std::vector<double> x0(n, 0.0), y0(n, 0.0);
  std::vector<char> middle(n, 0);
  double x_mean = 0.0, y_mean = 0.0, count = 0.0;
  double grip_low = -std::numeric_limits<double>::infinity(), grip_high = std::numeric_limits<double>::infinity();
  std::vector<ParticleId> held;
  {
    const auto x = sim.particles().position();
    const auto id = sim.particles().id();
    const double centre = 0.5 * (lower.x() + upper.x());
    for (std::size_t a = 0; a < n; ++a) {
      const std::size_t k = id[a];
      x0[k] = x[a].x();
      y0[k] = x[a].y();
      if (x[a].x() < lower.x() + grip_length) {
        gripped[k] = -1;
        grip_low = std::max(grip_low, x[a].x());
      } else if (x[a].x() > upper.x() - grip_length) {
        gripped[k] = 1;
        grip_high = std::min(grip_high, x[a].x());
      } else if (std::abs(x[a].x() - centre) < 0.25 * length) {
        middle[k] = 1;
        x_mean += x[a].x();
        y_mean += x[a].y();
        count += 1.0;
      }
      if (gripped[k] != 0) {
        held.push_back(id[a]);
      }
    }
  }
  if (count < 3.0 || !std::isfinite(grip_low) || !std::isfinite(grip_high)) {
    throw InputError("breccia: direct_tension: the packing of " + std::to_string(n) +
                     " particles leaves no particles in a grip or too few in the middle half; give a longer box or a "
                     "longer grip_length than " + breccia::detail::format_number(grip_length) + " m");
  }
  x_mean /= count;
  y_mean /= count;
  for (const ParticleId id : held) {
    sim.set_motion(id, Motion::prescribed);
  }
  const double gauge0 = grip_high - grip_low;  // between the inner particles of the grips
  const double section = (upper.y() - lower.y()) * (upper.z() - lower.z());
  sim.set_expected_impact_speed(loading.closing_speed);
  const double dt = loading.timestep_fraction * sim.timestep_limits().critical();
  sim.set_timestep(dt);
  const double wave_speed = std::sqrt(sim.bond_law().parameters().youngs_modulus / sim.materials()[rock_material].density);
  const double ramp = loading.ramp_time >= 0.0 ? loading.ramp_time : 4.0 * length / wave_speed;

  TestResult result;
  result.particles = n;
  result.bonds = sim.bonds().size();
  result.timestep = dt;
  const auto started = std::chrono::steady_clock::now();
  double closure = 0.0;  // grip separation gained (m)
  std::size_t peak_breaks = 0;
  GripForces at_peak;
  for (;;) {
    const double speed = 0.5 * loading.closing_speed * std::min(1.0, ramp > 0.0 ? sim.time() / ramp : 1.0);
    {
      auto v = sim.particles().velocity();
      const auto id = sim.particles().id();
      for (std::size_t a = 0; a < sim.particles().size(); ++a) {
        const signed char side = gripped[id[a]];
        if (side != 0) {
          v[a] = Vec3(side * speed, 0.0, 0.0);
        }
      }
    }
    sim.run(loading.sample_every);
    closure += 2.0 * speed * static_cast<double>(loading.sample_every) * dt;
    result.steps += loading.sample_every;
    const GripForces g = grip_forces(sim, gripped);
    LoadSample s;
    s.time = sim.time();
    s.closure = closure;
    s.strain = closure / gauge0;
    s.force = g.tension();
    s.stress = s.force / section;
    // the gauges: u_x = c + eps_x (x0 - mean), u_y = c' + eps_y (y0 - mean) over the middle half
    {
      const auto x = sim.particles().position();
      const auto id = sim.particles().id();
      double xx = 0.0, ux = 0.0, yy = 0.0, uy = 0.0;
      for (std::size_t a = 0; a < sim.particles().size(); ++a) {
        const std::size_t k = id[a];
        if (middle[k] != 0) {
          const double dx = x0[k] - x_mean, dy = y0[k] - y_mean;
          xx += dx * dx;
          ux += (x[a].x() - x0[k]) * dx;
          yy += dy * dy;
          uy += (x[a].y() - y0[k]) * dy;
        }
      }
      s.gauge_strain = xx > 0.0 ? ux / xx : 0.0;     // extension positive
      s.lateral_strain = yy > 0.0 ? -uy / yy : 0.0;  // contraction positive
    }
    s.broken = sim.breaks().size();
    result.curve.push_back(s);
    if (s.stress > result.peak_stress) {
      result.peak_stress = s.stress;
      result.peak_strain = s.strain;
      peak_breaks = s.broken;
      at_peak = g;
    }
    if (observe) {
      observe(sim, s);
    }
    if (result.peak_stress > 0.0 && s.stress < loading.stop_fraction * result.peak_stress && s.broken > 0) {
      result.stopped_because =
          "the load fell below " + breccia::detail::format_number(loading.stop_fraction) + " of its peak";
      break;
    }
    if (s.strain >= loading.max_strain) {
      result.stopped_because =
          "the strain reached LoadingParameters.max_strain = " + breccia::detail::format_number(loading.max_strain);
      break;
    }
  }
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  detail::finish(result, sim.breaks(), peak_breaks);
  if (grips != nullptr) {
    *grips = at_peak;
  }
  if (keep != nullptr) {
    keep->emplace(std::move(sim));
  }
  return result;
}

}  // namespace breccia::lab

#endif  // BRECCIA_LAB_DIRECT_TENSION_HPP
