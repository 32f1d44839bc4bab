// The virtual laboratory: the calibration routine solves synthetic problems with known answers; small
// UCS and Brazilian specimens give finite, positive, reproducible figures; bonding is reported.
#include "breccia/lab/calibration.hpp"
#include "breccia/lab/platen_tests.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <cstdio>

using namespace breccia;
using namespace breccia::lab;

namespace {

// A synthetic rock whose macroscopic figures are power laws of the bond parameters, with a known
// exact answer: E = 0.45 E_b, T = 0.09 S_t^a S_s^(1-a), UCS = 0.6 S_t^b S_s^(1-b) (E_b^0.02 on the
// strengths, so the rows are not exactly those of the first Jacobian).
struct PowerLawRock {
  double a = 0.85;  // T's exponent on S_t
  double b = 0.35;  // UCS's exponent on S_t
  double tension_fraction_t = 0.85;
  double tension_fraction_u = 0.35;
  int runs = 0;
  Measurement operator()(const bond::TimoshenkoBeamParameters& p) {
    ++runs;
    const double stiff = std::pow(p.youngs_modulus / 2e10, 0.02);
    Measurement m;
    m.youngs = 0.45 * p.youngs_modulus;
    m.tensile = 0.09 * std::pow(p.tensile_strength, a) * std::pow(p.shear_strength, 1.0 - a) * stiff;
    m.ucs = 0.6 * std::pow(p.tensile_strength, b) * std::pow(p.shear_strength, 1.0 - b) * stiff;
    m.brazilian_tensile_fraction = tension_fraction_t;
    m.ucs_tensile_fraction = tension_fraction_u;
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
  // lt = a x + (1-a) y, lu = b x + (1-b) y with x = ln S_t, y = ln S_s
  const double det = rock.a * (1.0 - rock.b) - rock.b * (1.0 - rock.a);
  const double x = (lt * (1.0 - rock.b) - lu * (1.0 - rock.a)) / det;
  const double y = (rock.a * lu - rock.b * lt) / det;
  std::printf("  %zu runs, worst error %.2e; E_b %.4g (exact %.4g), S_t %.4g (%.4g), S_s %.4g (%.4g), S_c/S_s %.4g\n",
              r.runs.size(), r.worst_error(), r.bond.youngs_modulus, eb, r.bond.tensile_strength, std::exp(x),
              r.bond.shear_strength, std::exp(y), r.bond.compressive_strength / r.bond.shear_strength);
  CHECK(r.converged);
  CHECK(r.worst_error() < 0.01);
  CHECK(r.bond.youngs_modulus == doctest::Approx(eb).epsilon(0.01));
  CHECK(r.bond.tensile_strength == doctest::Approx(std::exp(x)).epsilon(0.03));
  CHECK(r.bond.shear_strength == doctest::Approx(std::exp(y)).epsilon(0.03));
  CHECK(r.bond.compressive_strength / r.bond.shear_strength == doctest::Approx(320.0 / 67.5).epsilon(1e-12));
}

// Small containers jam at a lower density than the study's specimens, hence the larger porosities.
specimen::Packing small_specimen(const specimen::Cylinder& shape, std::uint64_t seed, double porosity) {
  specimen::PackingParameters p;
  p.porosity = porosity;
  p.seed = seed;
  return specimen::pack(shape, p);
}

}  // namespace

TEST_CASE("calibration solves a synthetic power-law rock to 1 %") {
  PowerLawRock rock;
  const CalibrationTargets targets{.ucs = 45.24e6, .tensile = 5.12e6, .youngs = 15.64e9};
  CalibrationOptions options;
  options.tolerance = 0.01;
  const CalibrationResult r = calibrate(rock, start_bond(), targets, options);
  std::printf("synthetic rock, failure modes tell the split:\n");
  check_solution(r, targets, rock);
}

TEST_CASE("calibration with both tests failing in one mode probes the shear strength") {
  PowerLawRock rock;
  rock.tension_fraction_t = rock.tension_fraction_u = 1.0;  // says nothing about the split
  const CalibrationTargets targets{.ucs = 152e6, .tensile = 18.54e6, .youngs = 39.99e9};
  CalibrationOptions options;
  options.tolerance = 0.01;
  const CalibrationResult r = calibrate(rock, start_bond(), targets, options);
  std::printf("synthetic rock, a probing run:\n");
  REQUIRE(r.runs.size() >= 2);
  CHECK(r.runs[1].purpose == "probe S_s");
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

TEST_CASE("a small UCS specimen: finite, positive, reproducible figures; bonding reported") {
  const specimen::Cylinder shape(Vec3(0, 0, 0), 0.01, 0.04);
  const specimen::Packing pk = small_specimen(shape, 5, 0.42);
  const RockParameters rock = study_table2();
  {
    const RockSimulation sim = make_rock_simulation(pk.spheres, rock);
    const BondingReport b = bonding_report(sim);
    std::printf("small UCS specimen Phi 20 x 40 mm: %zu particles, %zu bonds, coordination %.2f (%zu unbonded, %zu to %zu "
                "bonds each)\n",
                b.particles, b.bonds, b.coordination, b.unbonded, b.min_bonds, b.max_bonds);
    CHECK(b.particles == pk.spheres.size());
    CHECK(b.unbonded == 0);  // floaters were removed
    CHECK(b.coordination == doctest::Approx(pk.report.coordination_bonding).epsilon(1e-12));
  }
  LoadingParameters loading;
  loading.density_scale = 25.0;  // keeps the CI run short; test_lab's slow case measures its effect
  const TestResult a = uniaxial_compression(pk.spheres, shape, rock, loading);
  const TestResult b = uniaxial_compression(pk.spheres, shape, rock, loading);
  std::printf("  UCS %.3f MPa at strain %.3e, E %.3f GPa, nu %.3f, %zu breaks at the peak (%zu tension), %zu steps, %.1f s\n",
              a.peak_stress / 1e6, a.peak_strain, a.youngs_modulus / 1e9, a.poisson_ratio, a.breaks_at_peak,
              a.tensile_breaks_at_peak, a.steps, a.seconds);
  CHECK(std::isfinite(a.peak_stress));
  CHECK(a.peak_stress > 1e6);
  CHECK(a.youngs_modulus > 1e9);
  CHECK(a.poisson_ratio > 0.0);
  CHECK(a.poisson_ratio < 0.5);
  CHECK(a.breaks_at_peak > 0);
  CHECK(a.curve.back().stress < loading.stop_fraction * a.peak_stress);  // it failed
  CHECK(a.peak_stress == b.peak_stress);
  CHECK(a.youngs_modulus == b.youngs_modulus);
  CHECK(a.steps == b.steps);
}

TEST_CASE("a small Brazilian disc: finite, positive, reproducible tensile strength") {
  const specimen::Cylinder shape(Vec3(0, 0, 0), 0.015, 0.015);
  const specimen::Packing pk = small_specimen(shape, 9, 0.44);
  LoadingParameters loading;
  loading.density_scale = 25.0;
  const TestResult a = brazilian(pk.spheres, shape, study_table2(), loading);
  const TestResult b = brazilian(pk.spheres, shape, study_table2(), loading);
  std::printf("small Brazilian disc Phi 30 x 15 mm: %zu particles, T %.3f MPa at strain %.3e, %zu breaks at the peak "
              "(%zu tension), %zu steps, %.1f s\n",
              a.particles, a.peak_stress / 1e6, a.peak_strain, a.breaks_at_peak, a.tensile_breaks_at_peak, a.steps,
              a.seconds);
  CHECK(std::isfinite(a.peak_stress));
  CHECK(a.peak_stress > 0.5e6);
  CHECK(a.breaks_at_peak > 0);
  CHECK(a.peak_stress == b.peak_stress);
  CHECK(a.curve.size() == b.curve.size());
}

TEST_CASE("bad loading input is named") {
  const specimen::Cylinder shape(Vec3(0, 0, 0), 0.01, 0.02);
  const std::vector<specimen::Sphere> none;
  LoadingParameters loading;
  loading.closing_speed = 0.0;
  CHECK_THROWS_WITH_AS((void)uniaxial_compression(none, shape, study_table2(), loading),
                       doctest::Contains("LoadingParameters.closing_speed = 0"), InputError);
  loading = LoadingParameters{};
  loading.stop_fraction = 1.5;
  CHECK_THROWS_WITH_AS((void)brazilian(none, shape, study_table2(), loading),
                       doctest::Contains("LoadingParameters.stop_fraction = 1.5"), InputError);
}
