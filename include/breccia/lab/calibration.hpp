#ifndef BRECCIA_LAB_CALIBRATION_HPP
#define BRECCIA_LAB_CALIBRATION_HPP

/// Calibration of the bond micro-parameters to macroscopic targets (UCS, tensile strength, Young's
/// modulus), by Newton steps in logarithms with Broyden updates.
///
/// Unknowns u = (ln E_b, ln S_t, ln S_s), the mean compressive strength S_c moving with S_s (their ratio
/// is kept); measurements y = (ln E, ln T, ln UCS). The first Jacobian comes from the known scalings
/// of a bonded-particle model (Potyondy & Cundall 2004; Brown 2013):
///   - E is proportional to E_b and independent of the strengths;
///   - T and UCS are homogeneous of degree one in the strengths and independent of E_b (before the
///     first break every stress scales with the strengths when all of them scale together), so each
///     row's two strength entries add up to one. How the one splits between S_t and S_s is read off the
///     failure modes up to the peak (the fraction of tension breaks), or, when both tests fail in the same
///     mode (so the two rows are nearly alike and the split says nothing), measured by one extra run
///     with S_s lowered.
/// Each later run corrects the Jacobian by Broyden's rank-one update. The run that meets every target
/// within the tolerance ends the calibration.

#include "breccia/bond/timoshenko_beam.hpp"
#include "breccia/core/error.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <string>
#include <vector>

namespace breccia::lab {

struct CalibrationTargets {
  double ucs = 0.0;      ///< Pa, > 0
  double tensile = 0.0;  ///< Pa, > 0
  double youngs = 0.0;   ///< Pa, > 0
};

/// What one virtual-laboratory run of a parameter set gives.
struct Measurement {
  double ucs = 0.0;
  double tensile = 0.0;
  double youngs = 0.0;
  double ucs_tensile_fraction = 0.5;        ///< tension breaks / breaks up to the UCS peak
  double brazilian_tensile_fraction = 0.5;  ///< the same in the Brazilian test
};

struct CalibrationOptions {
  double tolerance = 0.03;     ///< largest relative error allowed on each target, in (0, 1)
  std::size_t max_runs = 8;    ///< model evaluations allowed, >= 2
  double max_log_step = 1.0;   ///< largest change of a logarithm in one step (1: a factor e)
  double probe = 0.7;          ///< factor on S_s of the probing run, in (0, 1)
};

struct CalibrationRun {
  bond::TimoshenkoBeamParameters bond;
  Measurement measured;
  double error_ucs = 0.0;      ///< (measured - target) / target
  double error_tensile = 0.0;
  double error_youngs = 0.0;
  std::string purpose;         ///< "start", "probe S_s", "Newton step"
};

struct CalibrationResult {
  bond::TimoshenkoBeamParameters bond;  ///< the best run's parameters
  Measurement measured;                 ///< and what it gave
  std::vector<CalibrationRun> runs;
  bool converged = false;
  [[nodiscard]] double worst_error() const {
    double worst = 0.0;
    for (const CalibrationRun& r : runs) {
      if (r.bond.youngs_modulus == bond.youngs_modulus && r.bond.tensile_strength == bond.tensile_strength &&
          r.bond.shear_strength == bond.shear_strength) {
        worst = std::max({std::abs(r.error_ucs), std::abs(r.error_tensile), std::abs(r.error_youngs)});
      }
    }
    return worst;
  }
};

/// measure(const bond::TimoshenkoBeamParameters&) -> Measurement runs the virtual laboratory.
template <class Measure>
[[nodiscard]] CalibrationResult calibrate(Measure&& measure, const bond::TimoshenkoBeamParameters& start,
                                          const CalibrationTargets& targets, const CalibrationOptions& options = {}) {
  require_positive("CalibrationTargets.ucs", targets.ucs);
  require_positive("CalibrationTargets.tensile", targets.tensile);
  require_positive("CalibrationTargets.youngs", targets.youngs);
  require_in_range("CalibrationOptions.tolerance", options.tolerance, 0.0, 1.0, false, false);
  require_in_range("CalibrationOptions.max_runs", static_cast<double>(options.max_runs), 2.0, 1e6, true, true);
  require_positive("CalibrationOptions.max_log_step", options.max_log_step);
  require_in_range("CalibrationOptions.probe", options.probe, 0.0, 1.0, false, false);
  require_positive("start.youngs_modulus", start.youngs_modulus);
  require_positive("start.tensile_strength", start.tensile_strength);
  require_positive("start.shear_strength", start.shear_strength);
  require_positive("start.compressive_strength", start.compressive_strength);
  const double compressive_per_shear = start.compressive_strength / start.shear_strength;

  using Vec = Eigen::Vector3d;
  const auto unknowns = [](const bond::TimoshenkoBeamParameters& b) {
    return Vec(std::log(b.youngs_modulus), std::log(b.tensile_strength), std::log(b.shear_strength));
  };
  const auto parameters = [&](const Vec& u) {
    bond::TimoshenkoBeamParameters b = start;
    b.youngs_modulus = std::exp(u[0]);
    b.tensile_strength = std::exp(u[1]);
    b.shear_strength = std::exp(u[2]);
    b.compressive_strength = compressive_per_shear * b.shear_strength;
    return b;
  };
  const Vec goal(std::log(targets.youngs), std::log(targets.tensile), std::log(targets.ucs));

  CalibrationResult result;
  double best = std::numeric_limits<double>::infinity();
  const auto evaluate = [&](const Vec& u, const std::string& purpose) {
    CalibrationRun run;
    run.bond = parameters(u);
    run.measured = measure(run.bond);
    const Measurement& m = run.measured;
    if (!(m.ucs > 0.0) || !(m.tensile > 0.0) || !(m.youngs > 0.0) || !std::isfinite(m.ucs) ||
        !std::isfinite(m.tensile) || !std::isfinite(m.youngs)) {
      throw InputError("breccia: calibrate: a laboratory run gave a non-positive figure (UCS " +
                       breccia::detail::format_number(m.ucs) + " Pa, T " + breccia::detail::format_number(m.tensile) +
                       " Pa, E " + breccia::detail::format_number(m.youngs) + " Pa)");
    }
    run.error_ucs = m.ucs / targets.ucs - 1.0;
    run.error_tensile = m.tensile / targets.tensile - 1.0;
    run.error_youngs = m.youngs / targets.youngs - 1.0;
    run.purpose = purpose;
    const double worst = std::max({std::abs(run.error_ucs), std::abs(run.error_tensile), std::abs(run.error_youngs)});
    if (worst < best) {
      best = worst;
      result.bond = run.bond;
      result.measured = m;
    }
    result.converged = result.converged || worst <= options.tolerance;
    result.runs.push_back(run);
    return Vec(std::log(m.youngs), std::log(m.tensile), std::log(m.ucs));
  };

  Vec u = unknowns(start);
  Vec y = evaluate(u, "start");
  if (result.converged) {
    return result;
  }
  Eigen::Matrix3d jacobian = Eigen::Matrix3d::Zero();
  jacobian(0, 0) = 1.0;
  const double w_t = std::clamp(result.runs.back().measured.brazilian_tensile_fraction, 0.0, 1.0);
  const double w_u = std::clamp(result.runs.back().measured.ucs_tensile_fraction, 0.0, 1.0);
  jacobian(1, 1) = w_t;
  jacobian(1, 2) = 1.0 - w_t;
  jacobian(2, 1) = w_u;
  jacobian(2, 2) = 1.0 - w_u;
  if (std::abs(w_t - w_u) < 0.2) {
    // Both tests fail in the same mode: measure the shear strength's column.
    Vec probe = u;
    probe[2] += std::log(options.probe);
    const Vec y_probe = evaluate(probe, "probe S_s");
    if (result.converged) {
      return result;
    }
    const Vec column = (y_probe - y) / std::log(options.probe);
    jacobian(1, 2) = column[1];
    jacobian(2, 2) = column[2];
    jacobian(1, 1) = 1.0 - column[1];
    jacobian(2, 1) = 1.0 - column[2];
    jacobian(0, 2) = column[0];
    u = probe;
    y = y_probe;
  }
  while (!result.converged && result.runs.size() < options.max_runs) {
    Vec step = jacobian.fullPivLu().solve(goal - y);
    if (!step.allFinite()) {
      step = jacobian.completeOrthogonalDecomposition().solve(goal - y);
    }
    const double largest = step.cwiseAbs().maxCoeff();
    if (largest > options.max_log_step) {
      step *= options.max_log_step / largest;
    }
    const Vec u_next = u + step;
    const Vec y_next = evaluate(u_next, "Newton step");
    const Vec dy = y_next - y;
    const double norm2 = step.squaredNorm();
    if (norm2 > 0.0) {
      jacobian += (dy - jacobian * step) * step.transpose() / norm2;
    }
    u = u_next;
    y = y_next;
  }
  return result;
}

}  // namespace breccia::lab

#endif  // BRECCIA_LAB_CALIBRATION_HPP
