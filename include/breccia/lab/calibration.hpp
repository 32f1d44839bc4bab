#ifndef BRECCIA_LAB_CALIBRATION_HPP
#define BRECCIA_LAB_CALIBRATION_HPP

/// Calibration of the bond micro-parameters to macroscopic targets (UCS, tensile strength, Young's
/// modulus), by Newton steps in logarithms with Broyden updates.
///
/// Unknowns u = (ln E_b, ln S_t, ln rho) with rho the lever of UCS / T (CalibrationOptions::ratio): the
/// ratio S_s / S_t (default) or S_c / S_t, the other strength keeping its ratio to S_t; or the bond
/// radius multiplier lambda, or the contact radius multiplier lambda_c (the bonding reach, which sets
/// the bond coordination number; kept in [1, contact_radius_max]), both strength ratios kept.
/// Measurements y = (ln E, ln T, ln(UCS / T)). The first Jacobian comes from the known scalings of a bonded-particle
/// model (Potyondy & Cundall 2004; Brown 2013):
///   - E is proportional to E_b and independent of the strengths;
///   - T and UCS are homogeneous of degree one in the strengths and independent of E_b (before the
///     first break every stress scales with the strengths when all of them scale together), so
///     d ln T / d ln S_t = 1 at fixed rho, and the ratio UCS / T depends on rho alone;
///   - how T and UCS depend on rho is read off the failure modes up to the peak (the fraction of
///     breaks in the second strength's mode, shear or compression, is each test's exponent on it), or,
///     when the two tests have alike fractions (so they say nothing about the ratio), measured by one
///     extra run with rho lowered; or given (CalibrationOptions::lever_sensitivity) when earlier runs
///     have measured it.
/// Each later run corrects the Jacobian by Broyden's rank-one update; a step changes no logarithm by
/// more than max_log_step. The ratio's dependence on E_b (ratio_per_bond_youngs) may be given as well.
/// When UCS / T is already within reach of the tolerance (both errors can be
/// brought inside it by S_t alone, see ratio_band), the step holds the lever and moves only E_b and S_t,
/// so that the two strengths miss by equal factors on either side. The first run that meets every
/// target within the tolerance ends it.

#include "breccia/bond/timoshenko_beam.hpp"
#include "breccia/core/error.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace breccia::lab {

struct CalibrationTargets {
  double ucs = 0.0;      ///< Pa, > 0
  double tensile = 0.0;  ///< Pa, > 0
  double youngs = 0.0;   ///< Pa, > 0
};

/// The laboratory's figures for the study's first rock (its Table 1, behind Table 2's parameters).
[[nodiscard]] constexpr CalibrationTargets table1_targets() noexcept {
  return {.ucs = 45.24e6, .tensile = 5.12e6, .youngs = 15.64e9};
}
/// The second rock's (the study's section 4.1, after Cheng et al. 2020; behind Table 4's bonds).
[[nodiscard]] constexpr CalibrationTargets second_rock_targets() noexcept {
  return {.ucs = 152e6, .tensile = 18.54e6, .youngs = 39.99e9};
}

/// What one virtual-laboratory run of a parameter set gives.
struct Measurement {
  double ucs = 0.0;
  double tensile = 0.0;
  double youngs = 0.0;
  double ucs_compression_fraction = 0.0;        ///< compression breaks / breaks up to the UCS peak
  double brazilian_compression_fraction = 0.0;  ///< the same in the Brazilian test
  double ucs_shear_fraction = 0.0;              ///< shear breaks / breaks up to the UCS peak
  double brazilian_shear_fraction = 0.0;
};

/// What sets UCS / T: the ratio of S_s or of S_c to S_t, the bond radius multiplier lambda, or the
/// contact radius multiplier lambda_c (with both strength ratios kept).
enum class RatioStrength : std::uint8_t { shear, compressive, radius_multiplier, contact_radius };

struct CalibrationOptions {
  RatioStrength ratio = RatioStrength::shear;
  double tolerance = 0.03;     ///< largest relative error allowed on each target, in (0, 1)
  std::size_t max_runs = 8;    ///< model evaluations allowed, >= 2
  double max_log_step = 1.0;   ///< largest change of a logarithm in one step (1: a factor e)
  double probe = 0.5;          ///< factor on the strength ratio in the probing run, in (0, 1)
  double radius_probe = 1.25;  ///< factor on lambda or lambda_c in the probing run (radius levers), in [0.25, 4], not 1
  /// Fraction of the ratio band within which the lever is held and S_t centres the errors of UCS and T:
  /// a ratio UCS/T within a factor (1 + tolerance)^(2 ratio_band) of the target's; in [0, 1] (0: never).
  double ratio_band = 0.9;
  double contact_radius_max = 2.0;  ///< largest lambda_c a step may reach (RatioStrength::contact_radius), in (1, 10]
  /// d(ln E, ln T, ln UCS/T)/d ln(lever), when known (from earlier runs): the probing run is skipped.
  std::optional<Eigen::Vector3d> lever_sensitivity;
  /// d ln(UCS/T) / d ln E_b in the first Jacobian, in [-2, 2]. The scalings take 0: the ratio independent
  /// of the bond modulus. A bonded-particle rock departs from that where the contacts that act after
  /// the bonds break (Hertz-Mindlin, set by the particles' modulus) carry part of the peak: the stiffer
  /// the bonds against the particles, the smaller their share and the lower UCS / T (docs/laboratory.md).
  double ratio_per_bond_youngs = 0.0;
};

/// The mean of several specimens' measurements, field by field (a calibration on the mean over
/// seeds: a single specimen's peaks scatter by several per cent). At least one measurement.
[[nodiscard]] inline Measurement mean_measurement(std::span<const Measurement> specimens) {
  if (specimens.empty()) {
    throw InputError("breccia: mean_measurement: no measurement given (expected at least one specimen)");
  }
  Measurement sum;
  for (const Measurement& m : specimens) {
    sum.ucs += m.ucs;
    sum.tensile += m.tensile;
    sum.youngs += m.youngs;
    sum.ucs_compression_fraction += m.ucs_compression_fraction;
    sum.brazilian_compression_fraction += m.brazilian_compression_fraction;
    sum.ucs_shear_fraction += m.ucs_shear_fraction;
    sum.brazilian_shear_fraction += m.brazilian_shear_fraction;
  }
  const double n = static_cast<double>(specimens.size());
  return Measurement{.ucs = sum.ucs / n,
                     .tensile = sum.tensile / n,
                     .youngs = sum.youngs / n,
                     .ucs_compression_fraction = sum.ucs_compression_fraction / n,
                     .brazilian_compression_fraction = sum.brazilian_compression_fraction / n,
                     .ucs_shear_fraction = sum.ucs_shear_fraction / n,
                     .brazilian_shear_fraction = sum.brazilian_shear_fraction / n};
}

/// The standard error of that mean for UCS, T and E: the sample standard deviation (n - 1 in the
/// denominator) over sqrt(n); 0 for a single specimen. The failure-mode fractions are left 0.
[[nodiscard]] inline Measurement standard_error(std::span<const Measurement> specimens) {
  const Measurement mean = mean_measurement(specimens);
  Measurement error;
  const std::size_t n = specimens.size();
  if (n < 2) {
    return error;
  }
  for (const Measurement& m : specimens) {
    error.ucs += (m.ucs - mean.ucs) * (m.ucs - mean.ucs);
    error.tensile += (m.tensile - mean.tensile) * (m.tensile - mean.tensile);
    error.youngs += (m.youngs - mean.youngs) * (m.youngs - mean.youngs);
  }
  const double scale = 1.0 / (static_cast<double>(n - 1) * static_cast<double>(n));
  error.ucs = std::sqrt(error.ucs * scale);
  error.tensile = std::sqrt(error.tensile * scale);
  error.youngs = std::sqrt(error.youngs * scale);
  return error;
}

struct CalibrationRun {
  bond::TimoshenkoBeamParameters bond;
  Measurement measured;
  double error_ucs = 0.0;      ///< (measured - target) / target
  double error_tensile = 0.0;
  double error_youngs = 0.0;
  std::string purpose;         ///< "start", "probe ratio", "Newton step"
};

struct CalibrationResult {
  bond::TimoshenkoBeamParameters bond;  ///< the best run's parameters
  Measurement measured;                 ///< and what it gave
  std::vector<CalibrationRun> runs;
  bool converged = false;
  /// The best run's largest relative error over the three targets.
  [[nodiscard]] double worst_error() const noexcept { return best_error; }
  double best_error = std::numeric_limits<double>::infinity();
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
  require_in_range("CalibrationOptions.radius_probe", options.radius_probe, 0.25, 4.0, true, true);
  if (std::abs(options.radius_probe - 1.0) < 1e-3) {
    throw InputError("breccia: calibrate: CalibrationOptions.radius_probe = " +
                     breccia::detail::format_number(options.radius_probe) +
                     ": a probing run needs a factor away from 1 (allowed: [0.25, 4] without (0.999, 1.001))");
  }
  require_in_range("CalibrationOptions.ratio_band", options.ratio_band, 0.0, 1.0, true, true);
  require_in_range("CalibrationOptions.contact_radius_max", options.contact_radius_max, 1.0, 10.0, false, true);
  require_in_range("CalibrationOptions.ratio_per_bond_youngs", options.ratio_per_bond_youngs, -2.0, 2.0, true, true);
  if (options.lever_sensitivity && !options.lever_sensitivity->allFinite()) {
    throw InputError("breccia: calibrate: CalibrationOptions.lever_sensitivity is not finite; expected three finite "
                     "derivatives d(ln E, ln T, ln UCS/T)/d ln(lever)");
  }
  require_positive("start.youngs_modulus", start.youngs_modulus);
  require_positive("start.tensile_strength", start.tensile_strength);
  require_positive("start.shear_strength", start.shear_strength);
  require_positive("start.compressive_strength", start.compressive_strength);
  const bool by_shear = options.ratio == RatioStrength::shear;
  const bool by_contact = options.ratio == RatioStrength::contact_radius;
  const bool by_radius = options.ratio == RatioStrength::radius_multiplier || by_contact;
  if (by_contact) {
    require_in_range("start.contact_radius_multiplier", start.contact_radius_multiplier, 1.0,
                     options.contact_radius_max, true, true);
  }
  const double shear_per_tensile = start.shear_strength / start.tensile_strength;
  const double compressive_per_tensile = start.compressive_strength / start.tensile_strength;

  using Vec = Eigen::Vector3d;
  const auto unknowns = [&](const bond::TimoshenkoBeamParameters& b) {
    const double lever = by_contact  ? b.contact_radius_multiplier
                         : by_radius ? b.radius_multiplier
                         : by_shear ? b.shear_strength / b.tensile_strength
                                    : b.compressive_strength / b.tensile_strength;
    return Vec(std::log(b.youngs_modulus), std::log(b.tensile_strength), std::log(lever));
  };
  const auto parameters = [&](const Vec& u) {
    bond::TimoshenkoBeamParameters b = start;
    b.youngs_modulus = std::exp(u[0]);
    b.tensile_strength = std::exp(u[1]);
    b.shear_strength = (by_shear ? std::exp(u[2]) : shear_per_tensile) * b.tensile_strength;
    b.compressive_strength = (!by_shear && !by_radius ? std::exp(u[2]) : compressive_per_tensile) * b.tensile_strength;
    if (by_contact) {
      b.contact_radius_multiplier = std::exp(u[2]);
    } else if (by_radius) {
      b.radius_multiplier = std::exp(u[2]);
    }
    return b;
  };
  const Vec goal(std::log(targets.youngs), std::log(targets.tensile), std::log(targets.ucs / targets.tensile));

  CalibrationResult result;
  const auto evaluate = [&](const Vec& u, const std::string& purpose) {
    CalibrationRun run;
    // The start exactly as given: through logarithms its values would move by round-off, and a
    // failing specimen's peak answers even that (by a few per cent: see docs/laboratory.md).
    run.bond = result.runs.empty() ? start : parameters(u);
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
    if (worst < result.best_error) {
      result.best_error = worst;
      result.bond = run.bond;
      result.measured = m;
    }
    result.converged = result.converged || worst <= options.tolerance;
    result.runs.push_back(run);
    return Vec(std::log(m.youngs), std::log(m.tensile), std::log(m.ucs / m.tensile));
  };

  Vec u = unknowns(start);
  Vec y = evaluate(u, "start");
  if (result.converged) {
    return result;
  }
  // Rows (ln E, ln T, ln UCS/T), columns (ln E_b, ln S_t, ln rho); each test's exponent on the second
  // strength is the fraction of its breaks in that strength's mode.
  Eigen::Matrix3d jacobian = Eigen::Matrix3d::Identity();
  const Measurement& first = result.runs.back().measured;
  const double c_t = std::clamp(by_shear ? first.brazilian_shear_fraction : first.brazilian_compression_fraction, 0.0, 1.0);
  const double c_u = std::clamp(by_shear ? first.ucs_shear_fraction : first.ucs_compression_fraction, 0.0, 1.0);
  jacobian(1, 2) = c_t;
  jacobian(2, 2) = c_u - c_t;
  jacobian(2, 0) = options.ratio_per_bond_youngs;
  const double band = 2.0 * std::log1p(options.tolerance) * options.ratio_band;
  const bool ratio_within_reach = std::abs(goal[2] - y[2]) <= band;
  if (options.lever_sensitivity) {
    jacobian.col(2) = *options.lever_sensitivity;
  } else if (!ratio_within_reach && (by_radius || std::abs(c_u - c_t) < 0.05)) {
    // (When UCS / T is already within reach the first step holds the lever, and its column is not needed.)
    // The failure modes say nothing about the lever (lambda: they never do): measure its column.
    double factor = by_radius ? options.radius_probe : options.probe;
    if (by_contact && (std::exp(u[2]) * factor > options.contact_radius_max || std::exp(u[2]) * factor < 1.0)) {
      factor = 1.0 / factor;  // probe the other way from a reach near either end of the allowed range
    }
    Vec probe = u;
    probe[2] += std::log(factor);
    const Vec y_probe = evaluate(probe, "probe ratio");
    if (result.converged) {
      return result;
    }
    jacobian.col(2) = (y_probe - y) / std::log(factor);
    u = probe;
    y = y_probe;
  }
  while (!result.converged && result.runs.size() < options.max_runs) {
    // A weaker second strength lowers UCS more than T, and a thicker bond raises it more: keep that
    // entry positive, so that a lever the runs have not yet seen respond still moves (by at most
    // max_log_step per run). This holds even where the failure modes at the peaks say otherwise: at
    // lambda_c 1.571 the disc broke twice the cylinder's share of bonds in compression (10 % against
    // 4.6 %), yet halving S_c / S_t took UCS / T from 8.29 to 6.20, as the cylinder then failed in
    // compression (docs/laboratory.md).
    jacobian(2, 2) = std::max(jacobian(2, 2), 0.05);
    Vec step;
    const double ratio_gap = goal[2] - y[2];  // ln(target UCS/T / measured UCS/T)
    if (std::abs(ratio_gap) <= band) {
      // UCS / T is near enough: aim T at target x sqrt(measured ratio / target ratio)^-1, so that UCS and T
      // miss by the same factor on either side, and hold the lever. A lever whose effect is small
      // against the scatter of the peaks (lambda_c near 1.7, docs/laboratory.md) is then not asked to settle the last
      // per cent it cannot resolve.
      // What E_b and S_t themselves do to the ratio (ratio_per_bond_youngs, Broyden) is part of the gap
      // that T splits: T row + half the ratio row's change = the T target moved by half the gap.
      Eigen::Matrix2d a = jacobian.topLeftCorner<2, 2>();
      a.row(1) += 0.5 * jacobian.block<1, 2>(2, 0);
      const Eigen::Vector2d rhs(goal[0] - y[0], goal[1] + 0.5 * ratio_gap - y[1]);
      const Eigen::Vector2d s2 = a.fullPivLu().solve(rhs);
      step = Vec(s2[0], s2[1], 0.0);
    } else {
      step = jacobian.fullPivLu().solve(goal - y);
      if (!step.allFinite()) {
        step = jacobian.completeOrthogonalDecomposition().solve(goal - y);
      }
    }
    // Each logarithm moves by at most max_log_step (clamped one by one, so that a long step of the
    // ratio does not hold back the modulus, which the first run already knows well).
    step = step.cwiseMax(-options.max_log_step).cwiseMin(options.max_log_step);
    if (by_contact) {  // lambda_c stays in [1, contact_radius_max]: a smaller one would bond nothing new
      step[2] = std::clamp(u[2] + step[2], 0.0, std::log(options.contact_radius_max)) - u[2];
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
