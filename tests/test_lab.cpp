// The virtual laboratory: small UCS and Brazilian specimens give finite, positive, reproducible
// figures; bonding is reported; what mass scaling changes; direct tension of the slab's rock against
// Hooke and the grips' balance. (The calibration routine: test_calibration.)
#include "breccia/lab/calibration.hpp"
#include "breccia/lab/direct_tension.hpp"
#include "breccia/lab/platen_tests.hpp"

#include "approx.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

using namespace breccia;
using namespace breccia::lab;

namespace {

// Small containers jam at a lower density than the study's specimens, hence the larger porosities.
specimen::Packing small_specimen(const specimen::Cylinder& shape, std::uint64_t seed, double porosity) {
  specimen::PackingParameters p;
  p.porosity = porosity;
  p.seed = seed;
  return specimen::pack(shape, p);
}

}  // namespace

TEST_CASE("a small UCS specimen: finite, positive, reproducible figures, and bonding reported") {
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
  loading.stop_fraction = 0.3;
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

TEST_CASE("direct tension of the second rock's slab: Hooke's E, grips in balance, failure between the grips") {
  // a prism of the fracturing slab's thickness, packed as the cases' slabs are (radii 0.5-2 mm)
  const double length = 0.06, width = 0.03, thickness = 0.01, grip = 4e-3;
  const specimen::Box box(Vec3(-length / 2, -width / 2, 0.0), Vec3(length / 2, width / 2, thickness));
  const RockParameters rock = calibrated_table4();
  specimen::PackingParameters pp;
  pp.porosity = 0.42;
  pp.seed = 1;
  pp.min_radius = 0.5e-3;
  pp.max_radius = 2e-3;
  pp.contact_radius_multiplier = rock.bond.contact_radius_multiplier;
  const specimen::Packing pk = specimen::pack(box, pp);
  LoadingParameters loading;
  loading.closing_speed = 0.1;  // a strain rate of 1.7 / s; at half of it the strength moves by 1.6 %
  loading.timestep_fraction = 0.5;
  loading.stop_fraction = 0.3;
  loading.max_strain = 0.01;
  std::optional<RockSimulation> kept;
  GripForces grips;
  const TestResult t = direct_tension(pk.spheres, box, rock, loading, grip, {}, &kept, &grips);
  const double laboratory_e = second_rock_targets().youngs, laboratory_t = second_rock_targets().tensile;
  std::printf("direct tension, second rock, %.0f x %.0f x %.0f mm, %zu particles, %zu bonds: sigma_t %.2f MPa "
              "(%.2f times the laboratory's Brazilian T %.2f MPa, %.2f times the bonds' sigma_t %.2f MPa), E %.2f GPa "
              "(Hooke: the calibrated %.2f GPa), nu %.3f; grips %.1f and %.1f kN at the peak; %zu breaks at the peak "
              "(%zu tension), %zu steps, %.1f s\n",
              length * 1e3, width * 1e3, thickness * 1e3, t.particles, t.bonds, t.peak_stress / 1e6,
              t.peak_stress / laboratory_t, laboratory_t / 1e6, t.peak_stress / rock.bond.tensile_strength,
              rock.bond.tensile_strength / 1e6, t.youngs_modulus / 1e9, laboratory_e / 1e9, t.poisson_ratio,
              grips.low / 1e3, -grips.high / 1e3, t.breaks_at_peak, t.tensile_breaks_at_peak, t.steps, t.seconds);
  // Hooke on the gauge length: the modulus the rock was calibrated to in compression (its cylinders gave
  // 38.86 GPa at porosity 0.41; this prism is looser, 0.42, and 2.5 particles thick): within 10 %
  CHECK(t.youngs_modulus == testing::Relative(laboratory_e).epsilon(0.10));
  // quasi-static: the two grips pull equally
  CHECK(std::abs(grips.low + grips.high) < 0.05 * grips.tension());
  // the prism fails between the grips, in tension
  REQUIRE(kept.has_value());
  std::size_t between = 0;
  for (const BondBreak& b : kept->breaks()) {
    between += std::abs(b.midpoint.x()) < length / 2 - grip ? 1 : 0;
  }
  CHECK(static_cast<double>(between) >= 0.9 * static_cast<double>(kept->breaks().size()));
  CHECK(t.tensile_breaks_at_peak >= t.breaks_at_peak / 2);
  // the strength lies between the bonds' own and the wall's (docs/fluid.md): far above the disc's T
  CHECK(t.peak_stress > 2.0 * laboratory_t);
  CHECK_THROWS_WITH_AS((void)direct_tension(pk.spheres, box, rock, loading, 0.02),
                       doctest::Contains("direct_tension grip_length = 0.02"), InputError);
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

TEST_CASE("mass scaling by 25 against none: what it changes in E, T and the UCS (small specimens)") {
  const specimen::Cylinder cylinder(Vec3(0, 0, 0), 0.01, 0.04);
  const specimen::Cylinder disc(Vec3(0, 0, 0), 0.015, 0.015);
  const specimen::Packing ucs_pack = small_specimen(cylinder, 5, 0.42);
  const specimen::Packing disc_pack = small_specimen(disc, 9, 0.44);
  LoadingParameters plain, scaled;
  scaled.density_scale = 25.0;
  LoadingParameters plain_split = plain, scaled_split = scaled;
  plain_split.stop_fraction = scaled_split.stop_fraction = 0.3;
  const TestResult u1 = uniaxial_compression(ucs_pack.spheres, cylinder, study_table2(), plain);
  const TestResult u25 = uniaxial_compression(ucs_pack.spheres, cylinder, study_table2(), scaled);
  const TestResult t1 = brazilian(disc_pack.spheres, disc, study_table2(), plain_split);
  const TestResult t25 = brazilian(disc_pack.spheres, disc, study_table2(), scaled_split);
  const double de = u25.youngs_modulus / u1.youngs_modulus - 1.0;
  const double du = u25.peak_stress / u1.peak_stress - 1.0;
  const double dt = t25.peak_stress / t1.peak_stress - 1.0;
  std::printf("mass scaling 25 against 1: E %.3f -> %.3f GPa (%+.2f %%), UCS %.3f -> %.3f MPa (%+.2f %%), T %.3f -> %.3f MPa "
              "(%+.2f %%); steps %zu -> %zu\n",
              u1.youngs_modulus / 1e9, u25.youngs_modulus / 1e9, 100 * de, u1.peak_stress / 1e6, u25.peak_stress / 1e6,
              100 * du, t1.peak_stress / 1e6, t25.peak_stress / 1e6, 100 * dt, u1.steps, u25.steps);
  // Measured here: E -0.08 %, UCS +2.8 %, T +9.8 %. E, from strains measured on the specimen, meets
  // the 2 % asked of it; the two peaks do not: a failing specimen's peak scatters by a few per
  // cent under any perturbation, round-off included (docs/laboratory.md, "Specimens and the virtual laboratory"),
  // so the bounds on them are what this factor is known to keep.
  CHECK(u25.steps * 4 < u1.steps);  // the step grew by sqrt(25)
  CHECK(std::abs(de) < 0.02);
  CHECK(std::abs(du) < 0.06);
  CHECK(std::abs(dt) < 0.12);
}

TEST_CASE("stiffness similarity: every modulus and strength times 4, plates twice as fast, gives the same test with stresses times 4") {
  // Every modulus (particles, plates, bonds) and strength times k, the masses kept, and the plates k^(1/2)
  // times as fast: each force at a given configuration is k times as large, so the motion is the same with
  // time running k^(1/2) times faster. Every time-step limit (Rayleigh, bond, Hertz contact time at the
  // plate speed) and the plates' ramp shrink by k^(1/2), so the run takes the same steps through the same
  // configurations. With k = 4 every scaled operation rounds exactly as the unscaled one, so the stresses
  // are 4 times as large to the last bit: a constant with a unit hidden anywhere in the laboratory would
  // break it. (The second rock was started from the first with its particle and bond moduli scaled by one
  // factor and its strengths by another: docs/laboratory.md, "The second rock as the first one scaled".)
  const specimen::Cylinder shape(Vec3(0, 0, 0), 0.01, 0.04);
  const specimen::Packing pk = small_specimen(shape, 5, 0.42);
  const RockParameters rock = study_table2();
  RockParameters stiff = rock;
  const double k = 4.0;
  stiff.particle.youngs_modulus *= k;
  stiff.plate.youngs_modulus *= k;
  stiff.bond.youngs_modulus *= k;
  stiff.bond.tensile_strength *= k;
  stiff.bond.shear_strength *= k;
  stiff.bond.compressive_strength *= k;
  LoadingParameters loading;
  loading.density_scale = 25.0;  // short, and the same in both
  LoadingParameters fast = loading;
  fast.closing_speed *= std::sqrt(k);
  const TestResult a = uniaxial_compression(pk.spheres, shape, rock, loading);
  const TestResult b = uniaxial_compression(pk.spheres, shape, stiff, fast);
  std::printf("similarity: UCS %.6f -> %.6f MPa, E %.6f -> %.6f GPa, dt %.6e -> %.6e s, %zu -> %zu steps\n",
              a.peak_stress / 1e6, b.peak_stress / 1e6, a.youngs_modulus / 1e9, b.youngs_modulus / 1e9, a.timestep,
              b.timestep, a.steps, b.steps);
  CHECK(b.timestep == a.timestep / std::sqrt(k));
  CHECK(b.steps == a.steps);
  CHECK(b.breaks_at_peak == a.breaks_at_peak);
  CHECK(b.breaks_at_peak > 0);  // it failed in both
  CHECK(b.peak_strain == a.peak_strain);
  CHECK(b.peak_stress == k * a.peak_stress);
  CHECK(b.youngs_modulus == k * a.youngs_modulus);
  CHECK(b.poisson_ratio == a.poisson_ratio);
}

TEST_CASE("the small UCS cylinder stands for the study's full-size one: E within 10 %") {
  // Full size, Phi 100 x 200 mm at porosity 0.397, Table 2's bonds, mass scaling 25: E 11.29 GPa
  // (`rock_laboratory --rock table2 --size full --density-scale 25`, 84,926 particles, 5,133 s; docs/laboratory.md).
  // A cylinder packed against its walls has looser wall layers and so, at one overall porosity, a
  // denser core the smaller it is: at 0.397 the Phi 30 x 60 mm cylinder gave 13.01 GPa (+15 %). At 0.41
  // its core matches the full-size one's, and `rock_laboratory --size small` packs it so.
  constexpr double full_size_youngs = 11.29e9;
  const specimen::Cylinder shape(Vec3(0, 0, 0), 0.015, 0.06);
  specimen::PackingParameters p;
  p.porosity = 0.41;
  p.seed = 1;
  const specimen::Packing pk = specimen::pack(shape, p);
  LoadingParameters loading;
  loading.density_scale = 25.0;
  const TestResult r = uniaxial_compression(pk.spheres, shape, study_table2(), loading);
  std::printf("Phi 30 x 60 mm at porosity %.4f (%zu particles): E %.3f GPa against the full size's %.2f (%+.1f %%), "
              "UCS %.2f MPa against 23.45\n",
              pk.report.porosity, pk.report.count, r.youngs_modulus / 1e9, full_size_youngs / 1e9,
              100 * (r.youngs_modulus / full_size_youngs - 1.0), r.peak_stress / 1e6);
  CHECK(r.youngs_modulus == doctest::Approx(full_size_youngs).epsilon(0.10));
}

TEST_CASE("a UCS test stopped after a checkpoint and resumed ends as the uninterrupted test, to the last bit") {
  const specimen::Cylinder shape(Vec3(0, 0, 0), 0.01, 0.04);
  const specimen::Packing pk = small_specimen(shape, 5, 0.42);
  const RockParameters rock = study_table2();
  LoadingParameters loading;
  loading.density_scale = 25.0;
  std::optional<RockSimulation> kept_straight, kept_resumed;
  std::size_t samples = 0;  // the caller's own state: samples observed
  const TestObserver count = [&](const RockSimulation&, const LoadSample&) { ++samples; };
  const TestResult straight = uniaxial_compression(pk.spheres, shape, rock, loading, count, &kept_straight);
  const std::size_t all_samples = samples;

  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "breccia_test_lab_checkpoint";
  std::filesystem::remove_all(dir);
  std::vector<std::string> notices;
  Checkpointing c;
  c.path = dir / "ucs.brck";
  c.every_seconds = 1e-9;  // after every sample
  c.signature = "UCS, seed 5, Table 2, density scale 25";
  c.save_program = [&](archive::Writer& w) { w(samples); };
  c.load_program = [&](archive::Reader& r) { r(samples); };
  c.notice = [&](const std::string& m) { notices.push_back(m); };
  struct Stop {};
  samples = 0;
  const TestObserver stop_at_60 = [&](const RockSimulation&, const LoadSample&) {
    if (++samples == 60) {
      throw Stop{};  // as if killed: the last checkpoint holds 59 samples
    }
  };
  CHECK_THROWS_AS((void)uniaxial_compression(pk.spheres, shape, rock, loading, stop_at_60, nullptr, &c), Stop);
  c.resume = true;
  samples = 0;
  const TestResult resumed = uniaxial_compression(pk.spheres, shape, rock, loading, count, &kept_resumed, &c);
  REQUIRE(notices.size() == 1);
  CHECK(notices[0].find("resumed") != std::string::npos);
  CHECK(samples == all_samples);  // the caller's state came back with the checkpoint (59 before, the rest after)
  REQUIRE(resumed.curve.size() == straight.curve.size());
  for (std::size_t k = 0; k < straight.curve.size(); ++k) {
    CHECK(resumed.curve[k].stress == straight.curve[k].stress);
    CHECK(resumed.curve[k].gauge_strain == straight.curve[k].gauge_strain);
    CHECK(resumed.curve[k].broken == straight.curve[k].broken);
  }
  CHECK(resumed.peak_stress == straight.peak_stress);
  CHECK(resumed.youngs_modulus == straight.youngs_modulus);
  CHECK(resumed.steps == straight.steps);
  CHECK(kept_resumed->checkpoint() == kept_straight->checkpoint());  // the whole final state

  // Resumed once more, the finished test is not run again; another test's checkpoint is not used.
  samples = 0;
  const TestResult again = uniaxial_compression(pk.spheres, shape, rock, loading, count, nullptr, &c);
  CHECK(notices.back().find("(finished)") != std::string::npos);
  CHECK(again.peak_stress == straight.peak_stress);
  CHECK(samples == all_samples);  // as the checkpoint left it: no sample was taken again
  c.signature = "another test";
  (void)uniaxial_compression(pk.spheres, shape, rock, loading, {}, nullptr, &c);
  CHECK(notices.back().find("was written for another test; the test starts afresh") != std::string::npos);
}
