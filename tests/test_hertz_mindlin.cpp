// The Hertz-Mindlin law evaluated on single pairs, against its closed forms.
#include "breccia/breccia.hpp"

#include <doctest/doctest.h>

#include <array>
#include <cmath>
#include <cstring>
#include <random>
#include <vector>

using namespace breccia;

namespace {

MaterialTable two_materials(double restitution = 0.5, double friction = 0.4) {
  MaterialTable table;
  table.add({.name = "granite", .youngs_modulus = 6e10, .poisson_ratio = 0.25, .density = 2700, .restitution = restitution,
             .sliding_friction = friction, .rolling_friction = 0.1});
  table.add({.name = "steel", .youngs_modulus = 2e11, .poisson_ratio = 0.3, .density = 7850, .restitution = restitution,
             .sliding_friction = friction, .rolling_friction = 0.1});
  return table;
}

ContactKinematics at_rest(const Vec3& normal, double overlap, double r_i, double r_j, double m_i, double m_j) {
  return {normal,  overlap,      r_i * r_j / (r_i + r_j), m_i * m_j / (m_i + m_j), r_i - overlap / 2, r_j - overlap / 2,
          Vec3::Zero(), Vec3::Zero(), Vec3::Zero(),          Vec3::Zero()};
}

}  // namespace

TEST_CASE("Hertz normal force at a given overlap equals 4/3 E* sqrt(R*) delta^{3/2}") {
  const MaterialTable table = two_materials();
  contact::HertzMindlin law;
  law.bind(table);
  // E* computed here independently from the definition 1/E* = (1 - nu_a^2)/E_a + (1 - nu_b^2)/E_b.
  const double e_star = 1.0 / ((1 - 0.25 * 0.25) / 6e10 + (1 - 0.3 * 0.3) / 2e11);
  double worst = 0.0;
  for (const double r_i : {0.5e-3, 1.2e-3, 2e-3}) {
    for (const double r_j : {0.7e-3, 2e-3}) {
      for (const double overlap : {1e-9, 1e-7, 3e-6, 2e-5}) {
        contact::HertzMindlin::state_type state;
        const Vec3 n = Vec3(1, -2, 0.5).normalized();
        const ContactForces f = law.evaluate(at_rest(n, overlap, r_i, r_j, 1e-5, 2e-5), law.parameters(0, 1), state, 1e-8);
        const double r_star = r_i * r_j / (r_i + r_j);
        const double expected = 4.0 / 3.0 * e_star * std::sqrt(r_star) * std::pow(overlap, 1.5);
        worst = std::max(worst, std::abs(f.force.dot(n) / expected - 1.0));
        CHECK((f.force - f.force.dot(n) * n).norm() == doctest::Approx(0.0));
      }
    }
  }
  MESSAGE("largest relative deviation from 4/3 E* sqrt(R*) delta^1.5: " << worst);
  CHECK(worst < 1e-12);
}

TEST_CASE("Mindlin stiffness ratio S_t/S_n = 2(1-nu)/(2-nu) for like materials") {
  for (const double nu : {0.0, 0.2, 0.28, 0.45}) {
    MaterialTable table;
    table.add({.name = "rock", .youngs_modulus = 4e10, .poisson_ratio = nu, .density = 2500});
    const Material& m = table[0];
    const double ratio = 8.0 * effective_shear_modulus(m, m) / (2.0 * effective_youngs_modulus(m, m));
    CHECK(ratio == doctest::Approx(2.0 * (1.0 - nu) / (2.0 - nu)).epsilon(1e-14));
  }
}

TEST_CASE("damping calibration: closed form is exact without the F_n >= 0 clamp, the solver is exact with it") {
  for (const double e : {0.1, 0.3, 0.5, 0.7, 0.9, 0.99}) {
    const double closed = contact::closed_form_damping(e);
    // Without the clamp, EDEM's closed form restitutes e (the dimensionless collision integrated to 1e-6).
    CHECK(contact::restitution_for_damping(closed, false) == doctest::Approx(e).epsilon(1e-5));
    CHECK(contact::damping_for_restitution(e, false) == doctest::Approx(closed).epsilon(1e-4));
    // With the clamp the closed form restitutes more; the solver's damping restitutes e.
    const double clamped = contact::damping_for_restitution(e, true);
    CHECK(contact::restitution_for_damping(clamped, true) == doctest::Approx(e).epsilon(1e-8));
    CHECK(contact::restitution_for_damping(closed, true) > e);
    CHECK(clamped > closed);
  }
  CHECK(contact::restitution_for_damping(contact::closed_form_damping(0.5), true) == doctest::Approx(0.550).epsilon(2e-3));
  CHECK(contact::damping_for_restitution(1.0, true) == 0.0);
}

TEST_CASE("tangential force never exceeds the Coulomb limit and the normal force is never attractive") {
  const MaterialTable table = two_materials(0.1, 0.35);
  contact::HertzMindlin law;
  law.bind(table);
  std::mt19937_64 rng(7);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  int slipping = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    const Vec3 n = Vec3(gauss(rng), gauss(rng), gauss(rng)).normalized();
    ContactKinematics k = at_rest(n, 1e-6 * (0.01 + unit(rng)), 1e-3, 1.5e-3, 1e-5, 3e-5);
    k.velocity_i = Vec3(gauss(rng), gauss(rng), gauss(rng));
    k.velocity_j = Vec3(gauss(rng), gauss(rng), gauss(rng));
    k.angular_velocity_i = 100.0 * Vec3(gauss(rng), gauss(rng), gauss(rng));
    k.angular_velocity_j = 100.0 * Vec3(gauss(rng), gauss(rng), gauss(rng));
    contact::HertzMindlin::state_type state{1e-7 * Vec3(gauss(rng), gauss(rng), gauss(rng))};
    const ContactForces f = law.evaluate(k, law.parameters(0, 0), state, 1e-7);
    const double normal = f.force.dot(n);
    const Vec3 tangential = f.force - normal * n;
    CHECK(normal >= 0.0);
    CHECK(normal == doctest::Approx(f.normal_force));
    CHECK(tangential.norm() <= 0.35 * normal * (1 + 1e-12) + 1e-300);
    CHECK(std::abs(state.tangential_displacement.dot(n)) <= 1e-12 * state.tangential_displacement.norm() + 1e-300);
    if (tangential.norm() > 0.35 * normal * (1 - 1e-9)) {
      ++slipping;
    }
  }
  CHECK(slipping > 1000);  // the sample exercised the sliding branch
}

TEST_CASE("stored tangential displacement is turned into the new tangent plane with its magnitude kept") {
  const MaterialTable table = two_materials(0.9, 10.0);  // large friction: the spring does not slide
  contact::HertzMindlin law;
  law.bind(table);
  contact::HertzMindlin::state_type state{Vec3(0, 2e-8, 0)};
  const double angle = 0.3;
  const Vec3 n(std::cos(angle), std::sin(angle), 0.0);
  const ContactForces f = law.evaluate(at_rest(n, 1e-6, 1e-3, 1e-3, 1e-5, 1e-5), law.parameters(0, 0), state, 1e-7);
  CHECK(state.tangential_displacement.norm() == doctest::Approx(2e-8).epsilon(1e-12));
  CHECK(std::abs(state.tangential_displacement.dot(n)) < 1e-22);
  // The spring force opposes the stored displacement: F_t = -S_t delta_t.
  const double s_t = 8.0 * effective_shear_modulus(table[0], table[0]) * std::sqrt(0.5e-3 * 1e-6);
  CHECK((f.force - f.force.dot(n) * n + s_t * state.tangential_displacement).norm() < 1e-12 * f.force.norm());
}

TEST_CASE("torques follow from the tangential force at the contact point, rolling resistance from mu_r F_n R") {
  const MaterialTable table = two_materials(0.5, 0.5);
  contact::HertzMindlin law;
  law.bind(table);
  ContactKinematics k = at_rest(Vec3::UnitX(), 2e-6, 1e-3, 2e-3, 1e-5, 8e-5);
  k.velocity_j = Vec3(0, 1e-3, 0);  // j slides along +y relative to i
  contact::HertzMindlin::state_type state;
  const ContactForces f = law.evaluate(k, law.parameters(0, 0), state, 1e-6);
  const Vec3 tangential = f.force - f.force.dot(k.normal) * k.normal;
  CHECK(tangential.y() < 0.0);  // friction on j opposes its sliding
  // Torque on j about its centre: r_cj x F with r_cj = -(R_j - delta/2) n; on i: r_ci x (-F).
  CHECK((f.torque_j - (-k.lever_j * k.normal).cross(f.force)).norm() < 1e-15);
  CHECK((f.torque_i - (k.lever_i * k.normal).cross(-f.force)).norm() < 1e-15);
  CHECK(f.rolling_i == doctest::Approx(0.1 * f.normal_force * k.lever_i).epsilon(1e-14));
  CHECK(f.rolling_j == doctest::Approx(0.1 * f.normal_force * k.lever_j).epsilon(1e-14));
}

namespace {

// Contact k of a sample that takes every branch of the law: fresh springs, springs out of the tangent
// plane, springs along the normal (nothing left in the plane), sliding contacts, sticking ones whose damping
// pushes them over the limit, and pairs separating fast enough that the normal force is clamped.
struct Sample {
  ContactKinematics kin;
  contact::HertzMindlin::state_type state;
};
std::vector<Sample> branch_sample(std::size_t count) {
  std::mt19937_64 rng(11);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const auto vec = [&] { return Vec3(gauss(rng), gauss(rng), gauss(rng)); };
  std::vector<Sample> out(count);
  for (std::size_t k = 0; k < count; ++k) {
    const Vec3 n = vec().normalized();
    Sample& s = out[k];
    s.kin = at_rest(n, 1e-6 * (0.01 + unit(rng)), 0.5e-3 + 1.5e-3 * unit(rng), 0.5e-3 + 1.5e-3 * unit(rng),
                    1e-5 * (0.5 + unit(rng)), 1e-5 * (0.5 + unit(rng)));
    const double speed = std::pow(10.0, -4.0 + 4.0 * unit(rng));  // 1e-4 to 1 m/s
    s.kin.velocity_i = speed * vec();
    s.kin.velocity_j = speed * vec();
    s.kin.angular_velocity_i = speed * 1e3 * vec();
    s.kin.angular_velocity_j = speed * 1e3 * vec();
    switch (k % 5) {
      case 0: break;                                                              // fresh
      case 1: s.state.tangential_displacement = 1e-9 * vec(); break;              // small: sticks
      case 2: s.state.tangential_displacement = 1e-6 * vec(); break;              // large: slides
      case 3: s.state.tangential_displacement = 1e-8 * unit(rng) * n; break;      // along n: none in the plane
      default: s.kin.velocity_j = s.kin.velocity_i + 10.0 * n; break;              // separating: clamped
    }
  }
  return out;
}

// Equal to the last bit where the compiler keeps every multiply and add apart (the default x86-64 target,
// and the wide paths always); where the build's own target fuses them, DoubleLanes and the scalar law may
// round differently.
bool same_bits(double a, double b) {
#ifdef __FMA__
  return a == doctest::Approx(b).epsilon(1e-9);
#else
  return std::memcmp(&a, &b, sizeof(double)) == 0;
#endif
}
bool same_bits(const Vec3& a, const Vec3& b) {
  return same_bits(a.x(), b.x()) && same_bits(a.y(), b.y()) && same_bits(a.z(), b.z());
}

}  // namespace

TEST_CASE("evaluate_batch gives evaluate's forces and springs to the last bit, lane by lane, on every lane path") {
  // The pair loop takes the batches where batched() holds: eight lanes with AVX-512, two registers of four
  // with AVX2 (lanes::LaneLimit(4) forces them on an AVX-512 machine). evaluate_batch on two lanes (SSE2,
  // LaneLimit(2)) is not used by the loop there, but it is the law all the same and is checked too.
  const MaterialTable table = two_materials(0.3, 0.4);
  using Law = contact::HertzMindlin;
  constexpr std::size_t batch = Law::batch;
  const std::vector<Sample> sample = branch_sample(batch * 500);
  for (const bool attraction : {false, true}) {
    Law law(contact::HertzMindlinOptions{.allow_attraction = attraction});
    law.bind(table);
    std::vector<ContactForces> expected(sample.size());
    std::vector<Law::state_type> expected_state(sample.size());
    std::size_t sliding = 0, clamped = 0, fresh = 0, capped = 0;
    for (std::size_t k = 0; k < sample.size(); ++k) {
      expected_state[k] = sample[k].state;
      const Law::pair_parameters& p = law.parameters(static_cast<MaterialIndex>(k % 2), 1);
      expected[k] = law.evaluate(sample[k].kin, p, expected_state[k], 1e-7);
      const Vec3 tangential = expected[k].force - expected[k].force.dot(sample[k].kin.normal) * sample[k].kin.normal;
      const double limit = p.sliding_friction * std::abs(expected[k].normal_force);
      const double spring = 8.0 * p.effective_shear * std::sqrt(sample[k].kin.effective_radius * sample[k].kin.overlap) *
                            expected_state[k].tangential_displacement.norm();
      sliding += spring > 0.0 && spring == doctest::Approx(limit).epsilon(1e-12) ? 1 : 0;
      capped += spring < limit * (1 - 1e-9) && tangential.norm() == doctest::Approx(limit).epsilon(1e-12) ? 1 : 0;
      clamped += expected[k].normal_force == 0.0 ? 1 : 0;
      fresh += sample[k].state.tangential_displacement.squaredNorm() == 0.0 ? 1 : 0;
    }
    MESSAGE("attraction " << attraction << ": " << sliding << " sliding, " << capped << " capped by damping, "
                          << clamped << " clamped, " << fresh << " fresh of " << sample.size());
    CHECK(sliding > 100);
    CHECK(capped > 10);
    CHECK(fresh > 100);
    CHECK((clamped > 100) == !attraction);
    for (const std::size_t limit : {8, 4, 2}) {
      const lanes::LaneLimit setting(limit);
      CAPTURE(limit);
      CAPTURE(attraction);
      std::size_t differing = 0;
      for (std::size_t first = 0; first < sample.size(); first += batch) {
        std::array<ContactKinematics, batch> kin;
        std::array<Law::state_type, batch> state;
        std::array<Law::state_type*, batch> state_of;
        std::array<const Law::pair_parameters*, batch> parameters;
        for (std::size_t l = 0; l < batch; ++l) {
          kin[l] = sample[first + l].kin;
          state[l] = sample[first + l].state;
          state_of[l] = &state[l];
          parameters[l] = &law.parameters(static_cast<MaterialIndex>((first + l) % 2), 1);
        }
        std::array<ContactForces, batch> out;
        law.evaluate_batch(kin.data(), parameters.data(), state_of.data(), 1e-7, out.data());
        for (std::size_t l = 0; l < batch; ++l) {
          const ContactForces& e = expected[first + l];
          const bool same = same_bits(out[l].force, e.force) && same_bits(out[l].torque_i, e.torque_i) &&
                            same_bits(out[l].torque_j, e.torque_j) && same_bits(out[l].rolling_i, e.rolling_i) &&
                            same_bits(out[l].rolling_j, e.rolling_j) &&
                            same_bits(out[l].normal_force, e.normal_force) &&
                            same_bits(out[l].normal_stiffness, e.normal_stiffness) &&
                            same_bits(state[l].tangential_displacement, expected_state[first + l].tangential_displacement);
#ifdef __FMA__
          // A spring along the normal leaves in the plane only what rounding leaves, scaled up to its length.
          const bool conditioned = (first + l) % 5 != 3;
#else
          const bool conditioned = true;
#endif
          differing += same || !conditioned ? 0 : 1;
        }
      }
      CHECK(differing == 0);
    }
  }
}
