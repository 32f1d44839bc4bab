// The calibration routine solves synthetic problems with known answers to 1 %, and checks its input.
#include "breccia/lab/calibration.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <cstdio>
#include <vector>

using namespace breccia;
using namespace breccia::lab;

namespace {

// A synthetic rock whose macroscopic figures are power laws of the bond parameters, with a known
// exact answer: E = 0.45 E_b, T = 0.09 S_t^a S_c^(1-a), UCS = 0.6 S_t^b S_c^(1-b) (and E_b^0.02 on the
// strengths, so that the rows are not exactly those of the first Jacobian). S_s must follow S_t.
struct PowerLawRock {
  double a = 0.9;   // T's exponent on S_t
  double b = 0.55;  // UCS's exponent on S_t
  double compression_fraction_t = 0.1;
  double compression_fraction_u = 0.45;
  bool shear = false;  // the second strength is S_s (S_c must then follow S_t) instead of S_c
  int runs = 0;
  Measurement operator()(const bond::TimoshenkoBeamParameters& p) {
    ++runs;
    const double fixed = shear ? p.compressive_strength : p.shear_strength;
    REQUIRE(fixed == doctest::Approx(p.tensile_strength * (shear ? 320.0 / 67.5 : 1.0)).epsilon(1e-12));
    const double second = shear ? p.shear_strength : p.compressive_strength;
    const double stiff = std::pow(p.youngs_modulus / 2e10, 0.02);
    Measurement m;
    m.youngs = 0.45 * p.youngs_modulus;
    m.tensile = 0.09 * std::pow(p.tensile_strength, a) * std::pow(second, 1.0 - a) * stiff;
    m.ucs = 0.6 * std::pow(p.tensile_strength, b) * std::pow(second, 1.0 - b) * stiff;
    (shear ? m.brazilian_shear_fraction : m.brazilian_compression_fraction) = compression_fraction_t;
    (shear ? m.ucs_shear_fraction : m.ucs_compression_fraction) = compression_fraction_u;
    return m;
  }
};

bond::TimoshenkoBeamParameters start_bond() {
  bond::TimoshenkoBeamParameters b;
  b.youngs_modulus = 22.5e9;
  b.tensile_strength = 67.5e6;
  b.shear_strength = 67.5e6;
  b.compressive_strength = 320e6;
  return b;
}

void check_solution(const CalibrationResult& r, const CalibrationTargets& t, PowerLawRock rock) {
  // The exact answer of the synthetic problem, solved in logarithms.
  const double eb = t.youngs / 0.45;
  const double stiff = std::pow(eb / 2e10, 0.02);
  const double lt = std::log(t.tensile / (0.09 * stiff)), lu = std::log(t.ucs / (0.6 * stiff));
  // lt = a x + (1-a) y, lu = b x + (1-b) y with x = ln S_t, y = ln S_c
  const double det = rock.a * (1.0 - rock.b) - rock.b * (1.0 - rock.a);
  const double x = (lt * (1.0 - rock.b) - lu * (1.0 - rock.a)) / det;
  const double y = (rock.a * lu - rock.b * lt) / det;
  const double second = rock.shear ? r.bond.shear_strength : r.bond.compressive_strength;
  std::printf("  %zu runs, worst error %.2e; E_b %.4g (exact %.4g), S_t %.4g (%.4g), %s %.4g (%.4g)\n", r.runs.size(),
              r.worst_error(), r.bond.youngs_modulus, eb, r.bond.tensile_strength, std::exp(x), rock.shear ? "S_s" : "S_c",
              second, std::exp(y));
  CHECK(r.converged);
  CHECK(r.worst_error() < 0.01);
  CHECK(r.bond.youngs_modulus == doctest::Approx(eb).epsilon(0.01));
  CHECK(r.bond.tensile_strength == doctest::Approx(std::exp(x)).epsilon(0.03));
  CHECK(second == doctest::Approx(std::exp(y)).epsilon(0.03));
}

}  // namespace

TEST_CASE("calibration solves a synthetic power-law rock to 1 %") {
  PowerLawRock rock;
  const CalibrationTargets targets{.ucs = 45.24e6, .tensile = 5.12e6, .youngs = 15.64e9};
  CalibrationOptions options;
  options.tolerance = 0.01;
  options.ratio = RatioStrength::compressive;
  const CalibrationResult r = calibrate(rock, start_bond(), targets, options);
  std::printf("synthetic rock, failure modes tell the split:\n");
  check_solution(r, targets, rock);
}

TEST_CASE("calibration without compression breaks probes the compressive strength") {
  PowerLawRock rock;
  rock.compression_fraction_t = rock.compression_fraction_u = 0.0;  // says nothing about S_c
  const CalibrationTargets targets{.ucs = 152e6, .tensile = 18.54e6, .youngs = 39.99e9};
  CalibrationOptions options;
  options.tolerance = 0.01;
  options.ratio = RatioStrength::compressive;
  const CalibrationResult r = calibrate(rock, start_bond(), targets, options);
  std::printf("synthetic rock, a probing run:\n");
  REQUIRE(r.runs.size() >= 2);
  CHECK(r.runs[1].purpose == "probe ratio");
  check_solution(r, targets, rock);
}

TEST_CASE("calibration with the shear strength as the ratio's lever") {
  PowerLawRock rock;
  rock.shear = true;
  rock.compression_fraction_t = 0.05;  // here: shear fractions
  rock.compression_fraction_u = 0.05;
  const CalibrationTargets targets{.ucs = 45.24e6, .tensile = 5.12e6, .youngs = 15.64e9};
  CalibrationOptions options;
  options.tolerance = 0.01;
  const CalibrationResult r = calibrate(rock, start_bond(), targets, options);
  std::printf("synthetic rock, shear strength as the lever:\n");
  check_solution(r, targets, rock);
}

TEST_CASE("calibration input is checked") {
  PowerLawRock rock;
  CHECK_THROWS_WITH_AS((void)calibrate(rock, start_bond(), CalibrationTargets{.ucs = -1.0, .tensile = 1.0, .youngs = 1.0}),
                       doctest::Contains("CalibrationTargets.ucs = -1"), InputError);
  CalibrationOptions options;
  options.max_runs = 1;
  CHECK_THROWS_WITH_AS(
      (void)calibrate(rock, start_bond(), CalibrationTargets{.ucs = 1.0, .tensile = 1.0, .youngs = 1.0}, options),
      doctest::Contains("CalibrationOptions.max_runs"), InputError);
}


TEST_CASE("calibration with the bond radius multiplier as the lever") {
  // E = 0.45 E_b lambda^2, T = 0.09 S_t lambda^0.5, UCS = 0.6 S_t lambda^1.2: UCS / T grows as lambda^0.7.
  int runs = 0;
  const auto rock = [&](const bond::TimoshenkoBeamParameters& p) {
    ++runs;
    REQUIRE(p.shear_strength == doctest::Approx(p.tensile_strength).epsilon(1e-12));
    REQUIRE(p.compressive_strength == doctest::Approx(p.tensile_strength * 320.0 / 67.5).epsilon(1e-12));
    const double l = p.radius_multiplier;
    return Measurement{.ucs = 0.6 * p.tensile_strength * std::pow(l, 1.2),
                       .tensile = 0.09 * p.tensile_strength * std::pow(l, 0.5),
                       .youngs = 0.45 * p.youngs_modulus * l * l};
  };
  const CalibrationTargets targets{.ucs = 45.24e6, .tensile = 5.12e6, .youngs = 15.64e9};
  CalibrationOptions options;
  options.tolerance = 0.01;
  options.ratio = RatioStrength::radius_multiplier;
  const CalibrationResult r = calibrate(rock, start_bond(), targets, options);
  // Exact: lambda^0.7 = (UCS / T) / (0.6 / 0.09); S_t = T / (0.09 lambda^0.5); E_b = E / (0.45 lambda^2).
  const double lambda = std::pow(targets.ucs / targets.tensile / (0.6 / 0.09), 1.0 / 0.7);
  std::printf("synthetic rock, lambda as the lever: %zu runs, worst error %.2e; lambda %.4f (exact %.4f), S_t %.4g (%.4g), "
              "E_b %.4g (%.4g)\n",
              r.runs.size(), r.worst_error(), r.bond.radius_multiplier, lambda, r.bond.tensile_strength,
              targets.tensile / (0.09 * std::sqrt(lambda)), r.bond.youngs_modulus, targets.youngs / (0.45 * lambda * lambda));
  CHECK(r.converged);
  CHECK(r.worst_error() < 0.01);
  CHECK(r.bond.radius_multiplier == doctest::Approx(lambda).epsilon(0.02));
  CHECK(r.bond.tensile_strength == doctest::Approx(targets.tensile / (0.09 * std::sqrt(lambda))).epsilon(0.02));
  CHECK(r.bond.youngs_modulus == doctest::Approx(targets.youngs / (0.45 * lambda * lambda)).epsilon(0.03));
}

TEST_CASE("calibration with the contact radius multiplier as the lever, with and without a known sensitivity") {
  // A synthetic rock whose moduli and strengths grow with the bonding reach lambda_c as measured
  // bonded packings do (more bonds per particle): E = 0.58 E_b (lambda_c / 1.1)^2.6,
  // T = 0.09 S_t (lambda_c / 1.1)^2.2, UCS = 0.49 S_t (lambda_c / 1.1)^3.2, so UCS / T = 5.44 (lambda_c / 1.1).
  int runs = 0;
  const auto rock = [&](const bond::TimoshenkoBeamParameters& p) {
    ++runs;
    REQUIRE(p.radius_multiplier == 1.0);
    REQUIRE(p.contact_radius_multiplier >= 1.0);
    REQUIRE(p.contact_radius_multiplier <= 2.0);
    const double g = p.contact_radius_multiplier / 1.1;
    return Measurement{.ucs = 0.49 * p.tensile_strength * std::pow(g, 3.2),
                       .tensile = 0.09 * p.tensile_strength * std::pow(g, 2.2),
                       .youngs = 0.58 * p.youngs_modulus * std::pow(g, 2.6)};
  };
  const CalibrationTargets targets{.ucs = 45.24e6, .tensile = 5.12e6, .youngs = 15.64e9};
  // Exact: lambda_c = 1.1 (UCS / T) / (0.49 / 0.09); S_t = T / (0.09 g^2.2); E_b = E / (0.58 g^2.6).
  const double g = targets.ucs / targets.tensile / (0.49 / 0.09);
  for (const bool known : {false, true}) {
    runs = 0;
    CalibrationOptions options;
    options.tolerance = 0.01;
    options.ratio = RatioStrength::contact_radius;
    if (known) {
      options.lever_sensitivity = Eigen::Vector3d(2.6, 2.2, 1.0);
      options.max_log_step = 2.0;  // E_b and S_t have to fall by more than a factor e here
    }
    const CalibrationResult r = calibrate(rock, start_bond(), targets, options);
    std::printf("synthetic rock, lambda_c as the lever (%s sensitivity): %zu runs, worst error %.2e; lambda_c %.4f "
                "(exact %.4f), S_t %.4g (%.4g), E_b %.4g (%.4g)\n",
                known ? "known" : "probed", r.runs.size(), r.worst_error(), r.bond.contact_radius_multiplier, 1.1 * g,
                r.bond.tensile_strength, targets.tensile / (0.09 * std::pow(g, 2.2)), r.bond.youngs_modulus,
                targets.youngs / (0.58 * std::pow(g, 2.6)));
    CHECK(r.converged);
    CHECK(r.worst_error() < 0.01);
    CHECK(r.bond.contact_radius_multiplier == doctest::Approx(1.1 * g).epsilon(0.01));
    CHECK(r.bond.tensile_strength == doctest::Approx(targets.tensile / (0.09 * std::pow(g, 2.2))).epsilon(0.03));
    CHECK(r.bond.youngs_modulus == doctest::Approx(targets.youngs / (0.58 * std::pow(g, 2.6))).epsilon(0.03));
    CHECK(r.runs.size() == static_cast<std::size_t>(runs));
    if (known) {
      // The exact Jacobian: one Newton step from the start solves a problem that is linear in logarithms.
      CHECK(r.runs.size() == 2);
      CHECK(r.runs[1].purpose == "Newton step");
    }
  }
  CalibrationOptions bad;
  bad.ratio = RatioStrength::contact_radius;
  bad.lever_sensitivity = Eigen::Vector3d(1.0, std::nan(""), 0.0);
  CHECK_THROWS_WITH_AS((void)calibrate(rock, start_bond(), targets, bad), doctest::Contains("lever_sensitivity"), InputError);
  bad.lever_sensitivity.reset();
  bad.contact_radius_max = 1.05;
  CHECK_THROWS_WITH_AS((void)calibrate(rock, start_bond(), targets, bad),
                       doctest::Contains("start.contact_radius_multiplier = 1.1"), InputError);
}

TEST_CASE("a start whose UCS / T is within reach: no probing run, the lever held, the errors centred") {
  // E = 0.6 E_b lambda^2, T = 0.1 S_t lambda^2.5, UCS = 0.87 S_t lambda^2.5: UCS / T = 8.7 whatever
  // lambda, 1.6 % below the target's 8.836. One step on E_b and S_t alone meets all three within 3 %,
  // UCS and T missing by the same factor sqrt(8.836 / 8.7) on either side.
  const auto rock = [](const bond::TimoshenkoBeamParameters& p) {
    const double l = p.radius_multiplier;
    return Measurement{.ucs = 0.87 * p.tensile_strength * std::pow(l, 2.5),
                       .tensile = 0.1 * p.tensile_strength * std::pow(l, 2.5),
                       .youngs = 0.6 * p.youngs_modulus * l * l};
  };
  const CalibrationTargets targets{.ucs = 45.24e6, .tensile = 5.12e6, .youngs = 15.64e9};
  CalibrationOptions options;
  options.ratio = RatioStrength::radius_multiplier;
  const CalibrationResult r = calibrate(rock, start_bond(), targets, options);
  const double half_gap = std::sqrt(targets.ucs / targets.tensile / 8.7);
  std::printf("ratio within reach: %zu runs (%s, %s), errors UCS %+.3f %%, T %+.3f %%, E %+.3f %% (expected %+.3f %%, "
              "%+.3f %%, 0)\n",
              r.runs.size(), r.runs[0].purpose.c_str(), r.runs.back().purpose.c_str(), 100 * r.runs.back().error_ucs,
              100 * r.runs.back().error_tensile, 100 * r.runs.back().error_youngs, 100 * (1.0 / half_gap - 1.0),
              100 * (half_gap - 1.0));
  REQUIRE(r.runs.size() == 2);
  CHECK(r.converged);
  CHECK(r.runs[1].purpose == "Newton step");
  CHECK(r.runs[1].bond.radius_multiplier == start_bond().radius_multiplier);  // the lever held
  CHECK(r.runs[1].error_tensile == doctest::Approx(half_gap - 1.0).epsilon(1e-9));
  CHECK(r.runs[1].error_ucs == doctest::Approx(1.0 / half_gap - 1.0).epsilon(1e-9));
  CHECK(std::abs(r.runs[1].error_youngs) < 1e-12);
}

TEST_CASE("a ratio UCS / T that falls with the bond modulus: the cross term given, one step meets and centres") {
  // E = 0.6 E_b lambda^2, T = 0.1 S_t lambda^2.5, UCS = 0.87 S_t lambda^2.5 (E_b / E*)^-0.18 with E* the E_b that
  // meets the target E: UCS / T = 8.934 at the start (E_b 22.5 GPa), 8.7 at E*. Told the -0.18, the one step
  // on E_b and S_t centres the errors on the ratio it will meet (8.7); without it, on the ratio it saw.
  const double e_star = 15.64e9 / 0.6;
  const auto rock = [&](const bond::TimoshenkoBeamParameters& p) {
    const double l = p.radius_multiplier;
    return Measurement{.ucs = 0.87 * p.tensile_strength * std::pow(l, 2.5) * std::pow(p.youngs_modulus / e_star, -0.18),
                       .tensile = 0.1 * p.tensile_strength * std::pow(l, 2.5),
                       .youngs = 0.6 * p.youngs_modulus * l * l};
  };
  const CalibrationTargets targets{.ucs = 45.24e6, .tensile = 5.12e6, .youngs = 15.64e9};
  const double half_gap = std::sqrt(targets.ucs / targets.tensile / 8.7);
  for (const bool told : {true, false}) {
    CalibrationOptions options;
    options.ratio = RatioStrength::radius_multiplier;
    options.max_runs = 2;
    if (told) {
      options.ratio_per_bond_youngs = -0.18;
    }
    const CalibrationResult r = calibrate(rock, start_bond(), targets, options);
    REQUIRE(r.runs.size() == 2);
    std::printf("ratio falling with E_b (%s): errors UCS %+.3f %%, T %+.3f %%, E %+.3f %% (centred: %+.3f %%, %+.3f %%)\n",
                told ? "told" : "not told", 100 * r.runs[1].error_ucs, 100 * r.runs[1].error_tensile,
                100 * r.runs[1].error_youngs, 100 * (1.0 / half_gap - 1.0), 100 * (half_gap - 1.0));
    CHECK(r.runs[1].bond.radius_multiplier == 1.0);  // the lever held: the ratio was within reach
    CHECK(std::abs(r.runs[1].error_youngs) < 1e-12);
    if (told) {
      CHECK(r.runs[1].error_tensile == doctest::Approx(half_gap - 1.0).epsilon(1e-9));
      CHECK(r.runs[1].error_ucs == doctest::Approx(1.0 / half_gap - 1.0).epsilon(1e-9));
    } else {  // centred on the start's 8.934, it misses by T -0.55 % and UCS -2.08 %
      CHECK(r.runs[1].error_tensile < half_gap - 1.0 - 0.005);
    }
  }
  CalibrationOptions bad;
  bad.ratio_per_bond_youngs = 2.5;
  CHECK_THROWS_WITH_AS((void)calibrate(rock, start_bond(), targets, bad),
                       doctest::Contains("CalibrationOptions.ratio_per_bond_youngs = 2.5"), InputError);
}

TEST_CASE("the contact radius as the lever with the ratio's E_b term known: one Newton step solves it") {
  // The synthetic rock of the lambda_c case above with UCS / T also falling as E_b^-0.18: with the whole
  // exact Jacobian (lever column and E_b term), one step solves a problem linear in logarithms; without
  // the E_b term Broyden updates need more runs.
  const auto rock = [](const bond::TimoshenkoBeamParameters& p) {
    const double g = p.contact_radius_multiplier / 1.1;
    return Measurement{.ucs = 0.49 * p.tensile_strength * std::pow(g, 3.2) * std::pow(p.youngs_modulus / 2e10, -0.18),
                       .tensile = 0.09 * p.tensile_strength * std::pow(g, 2.2),
                       .youngs = 0.58 * p.youngs_modulus * std::pow(g, 2.6)};
  };
  const CalibrationTargets targets{.ucs = 45.24e6, .tensile = 5.12e6, .youngs = 15.64e9};
  std::size_t runs_told = 0, runs_not = 0;
  for (const bool told : {true, false}) {
    CalibrationOptions options;
    options.tolerance = 0.01;
    options.ratio = RatioStrength::contact_radius;
    options.lever_sensitivity = Eigen::Vector3d(2.6, 2.2, 1.0);
    options.max_log_step = 2.0;
    options.ratio_per_bond_youngs = told ? -0.18 : 0.0;
    const CalibrationResult r = calibrate(rock, start_bond(), targets, options);
    // Exact: with x = ln g, E_b = E / (0.58 g^2.6) and UCS / T = 5.44 g (E_b / 2e10)^-0.18.
    const double lhs = std::log(targets.ucs / targets.tensile / (0.49 / 0.09)) +
                       0.18 * std::log(targets.youngs / 0.58 / 2e10);
    const double x = lhs / (1.0 + 0.18 * 2.6);
    std::printf("lambda_c lever, ratio's E_b term %s: %zu runs, worst error %.2e, lambda_c %.4f (exact %.4f)\n",
                told ? "told" : "not told", r.runs.size(), r.worst_error(), r.bond.contact_radius_multiplier,
                1.1 * std::exp(x));
    CHECK(r.converged);
    CHECK(r.bond.contact_radius_multiplier == doctest::Approx(1.1 * std::exp(x)).epsilon(0.01));
    (told ? runs_told : runs_not) = r.runs.size();
  }
  CHECK(runs_told == 2);
  CHECK(runs_not > runs_told);
}

TEST_CASE("the mean over specimens and its standard error") {
  const Measurement a{.ucs = 40e6, .tensile = 5e6, .youngs = 15e9, .ucs_compression_fraction = 0.1,
                      .brazilian_compression_fraction = 0.2, .ucs_shear_fraction = 0.0, .brazilian_shear_fraction = 0.3};
  const Measurement b{.ucs = 46e6, .tensile = 6e6, .youngs = 16e9, .ucs_compression_fraction = 0.3,
                      .brazilian_compression_fraction = 0.4, .ucs_shear_fraction = 0.2, .brazilian_shear_fraction = 0.1};
  const Measurement c{.ucs = 46e6, .tensile = 4e6, .youngs = 17e9};
  const std::vector<Measurement> three{a, b, c};
  const Measurement mean = mean_measurement(three);
  CHECK(mean.ucs == doctest::Approx(44e6));
  CHECK(mean.tensile == doctest::Approx(5e6));
  CHECK(mean.youngs == doctest::Approx(16e9));
  CHECK(mean.ucs_compression_fraction == doctest::Approx(0.4 / 3));
  CHECK(mean.brazilian_shear_fraction == doctest::Approx(0.4 / 3));
  // Sample variances (n - 1): UCS (16 + 4 + 4) / 2 = 12 (MPa^2), T 1, E 1 (GPa^2); over n = 3.
  const Measurement error = standard_error(three);
  CHECK(error.ucs == doctest::Approx(std::sqrt(12.0 / 3.0) * 1e6));
  CHECK(error.tensile == doctest::Approx(std::sqrt(1.0 / 3.0) * 1e6));
  CHECK(error.youngs == doctest::Approx(std::sqrt(1.0 / 3.0) * 1e9));
  const std::vector<Measurement> one{b};
  CHECK(standard_error(one).ucs == 0.0);
  CHECK(mean_measurement(one).tensile == 6e6);
  CHECK_THROWS_WITH_AS((void)mean_measurement(std::span<const Measurement>{}), doctest::Contains("at least one"),
                       InputError);
}
