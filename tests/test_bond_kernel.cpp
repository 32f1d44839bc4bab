// The Timoshenko-beam bond's stiffness and law (DESIGN.md sec. 2): the law's Jacobian at rest against
// the 12 x 12 matrix, the matrix's symmetry, zero modes and moment balance, the law's exact balance of
// forces and moments, the clamped element against beam theory, the strain energy against 1/2 u^T K u,
// and the strength draws.
#include "bonded.hpp"

#include <doctest/doctest.h>

#include <Eigen/Dense>

#include <array>
#include <cmath>
#include <random>
#include <string>
#include <utility>
#include <vector>

using namespace breccia;
using namespace breccia::testing;
using Beam = bond::TimoshenkoBeam;
using Vec12 = Eigen::Matrix<double, 12, 1>;

namespace {

// The Table 2 bond between spheres of 1 and 1.5 mm at 2.4 mm (Phi is then not small: shear matters):
// its coefficients and its 12 x 12 stiffness.
struct Sample {
  Beam law{rock_bond()};
  double phi = law.section(1e-3, 2.4e-3).phi;
  Beam::Coefficients k = law.coefficients(law.section(1e-3, 2.4e-3));
  Eigen::Matrix<double, 12, 12> K = Beam::stiffness_matrix(k);
};

Quaternion turn(const Vec3& rotation_vector) {
  const double angle = rotation_vector.norm();
  return angle > 0.0 ? Quaternion(Eigen::AngleAxisd(angle, rotation_vector / angle)) : Quaternion::Identity();
}

// A bond of that sample along an oblique axis between particles of arbitrary orientations, and its
// configurations displaced from rest by du (the 12 dofs in the bond's frame: translations in metres,
// rotations in radians, applied as turns exp(T th) q in front of each particle's orientation).
struct Oblique {
  Sample sample;
  Vec3 xi = Vec3(0.3e-3, -0.2e-3, 0.1e-3);
  Vec3 axis = Vec3(0.6, -0.3, 0.74).normalized();
  Quaternion qi = Quaternion(Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()));
  Quaternion qj = Quaternion(Eigen::AngleAxisd(-2.1, Vec3(-0.2, 1, 0.4).normalized()));
  Eigen::Matrix3d frame = Quaternion::FromTwoVectors(Vec3::UnitX(), axis).toRotationMatrix();
  Beam::state_type state = sample.law.create({xi, xi + 2.4e-3 * axis, qi, qj, 1e-3, 1.5e-3, 1e-5, 3.4e-5, 0, 0, 0, 1});

  [[nodiscard]] BondKinematics at(const Vec12& du) const {
    return {xi + frame * du.segment<3>(0),
            xi + 2.4e-3 * axis + frame * du.segment<3>(6),
            turn(frame * du.segment<3>(3)) * qi,
            turn(frame * du.segment<3>(9)) * qj,
            Vec3::Zero(),
            Vec3::Zero(),
            Vec3::Zero(),
            Vec3::Zero()};
  }
  // The generalised loads the law applies to the particles at du, in the bond's frame:
  // [F_i, T_i, F_j, T_j], and the state it leaves.
  [[nodiscard]] std::pair<Vec12, Beam::state_type> loads(const Vec12& du) const {
    Beam::state_type s = state;
    const BondForces f = sample.law.evaluate<false>(at(du), s, 1e-7);
    Vec12 out;
    out << frame.transpose() * -f.force, frame.transpose() * f.torque_i, frame.transpose() * f.force,
        frame.transpose() * f.torque_j;
    return {out, s};
  }
};

// A random deformation: metres for translations, radians for rotations.
Vec12 random_du(std::mt19937_64& rng, double translation = 1e-6, double rotation = 1e-3) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Vec12 du;
  for (int c = 0; c < 12; ++c) {
    du(c) = u(rng) * (c % 6 < 3 ? translation : rotation);
  }
  return du;
}

// Two touching 1 mm spheres along x with these ids, unturned.
BondCandidate touching_pair(ParticleId a, ParticleId b) {
  return {Vec3::Zero(), Vec3(2e-3, 0, 0), Quaternion::Identity(), Quaternion::Identity(), 1e-3, 1e-3, 1e-5, 1e-5, 0, 0, a, b};
}

}  // namespace

TEST_CASE("the law's Jacobian at rest is the 12 x 12 K, for an oblique bond between turned particles") {
  // K u is the load on the nodes (the particles receive its opposite): K = -d(loads on particles)/d(du),
  // by central differences of the law itself.
  const Oblique bond;
  Eigen::Matrix<double, 12, 12> jacobian;
  for (int c = 0; c < 12; ++c) {
    const double h = c % 6 < 3 ? 1e-10 : 1e-8;
    Vec12 step = Vec12::Zero();
    step(c) = h;
    jacobian.col(c) = -(bond.loads(step).first - bond.loads(-step).first) / (2.0 * h);
  }
  // Scale rotations by L so that all entries are of one size.
  Eigen::Matrix<double, 12, 12> scale = Eigen::Matrix<double, 12, 12>::Identity();
  for (int c : {3, 4, 5, 9, 10, 11}) {
    scale(c, c) = 1.0 / 2.4e-3;
  }
  const Eigen::Matrix<double, 12, 12>& K = bond.sample.K;
  const double deviation = (scale * (jacobian - K) * scale).norm() / (scale * K * scale).norm();
  MESSAGE("law's Jacobian at rest against K: relative deviation " << deviation << " (Phi = " << bond.sample.phi << ")");
  CHECK(deviation < 1e-7);  // the central differences' own error
  // At rest the law applies nothing.
  CHECK(bond.loads(Vec12::Zero()).first.norm() < 1e-9);
}

TEST_CASE("K is symmetric with exactly six zero modes, the rigid motions") {
  const Sample sample;
  const Beam::Coefficients& k = sample.k;
  const Eigen::Matrix<double, 12, 12>& K = sample.K;
  CHECK((K - K.transpose()).norm() == 0.0);
  // Scale rotations by L so that all entries are of one size before judging "zero".
  const double length = 2.4e-3;
  Eigen::Matrix<double, 12, 12> scale = Eigen::Matrix<double, 12, 12>::Identity();
  for (int c : {3, 4, 5, 9, 10, 11}) {
    scale(c, c) = 1.0 / length;
  }
  const Eigen::Matrix<double, 12, 12> scaled = scale * K * scale;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 12, 12>> eig(scaled);
  const double largest = eig.eigenvalues().cwiseAbs().maxCoeff();
  int zeros = 0;
  for (int c = 0; c < 12; ++c) {
    if (std::abs(eig.eigenvalues()(c)) < 1e-12 * largest) {
      ++zeros;
    }
  }
  const double smallest_nonzero = eig.eigenvalues()(6) / largest;
  MESSAGE("zero eigenvalues: " << zeros << "; smallest non-zero / largest = " << smallest_nonzero);
  CHECK(zeros == 6);
  CHECK(eig.eigenvalues().minCoeff() > -1e-12 * largest);  // positive semi-definite
  CHECK(smallest_nonzero > 1e-6);
  // The six rigid motions (translations; rotations about the centre of i, j at L e_x) are in the null space.
  for (int axis = 0; axis < 3; ++axis) {
    Vec12 translation = Vec12::Zero();
    translation(axis) = translation(6 + axis) = 1.0;
    CHECK((K * translation).norm() < 1e-12 * K.norm());
    Vec12 rotation = Vec12::Zero();
    Vec3 omega = Vec3::Zero();
    omega(axis) = 1.0;
    rotation.segment<3>(3) = omega;
    rotation.segment<3>(9) = omega;
    rotation.segment<3>(6) = omega.cross(Vec3(length, 0, 0));
    CHECK((K * rotation).norm() < 1e-12 * K.norm() * length);
  }
  // The misprinted K(7,5) = +c breaks force balance: the column sums of forces no longer vanish.
  Eigen::Matrix<double, 12, 12> misprint = K;
  misprint(7, 5) = misprint(5, 7) = k.c;
  Vec12 bend = Vec12::Zero();
  bend(5) = 1e-3;
  CHECK(std::abs((K * bend)(1) + (K * bend)(7)) < 1e-12 * k.c * 1e-3);
  CHECK(std::abs((misprint * bend)(1) + (misprint * bend)(7)) > 1.0 * k.c * 1e-3);
}

TEST_CASE("moment balance M_zi + M_zj + L F_yj = 0 and force balance for any du") {
  const Sample sample;
  const double length = 2.4e-3;
  std::mt19937_64 rng(11);
  double worst = 0.0;
  for (int trial = 0; trial < 1000; ++trial) {
    const Vec12 du = random_du(rng);
    const Vec12 f = sample.K * du;
    const double scale = f.segment<3>(9).norm() + length * f.segment<3>(6).norm();
    worst = std::max({worst, std::abs(f(5) + f(11) + length * f(7)) / scale,
                      std::abs(f(4) + f(10) - length * f(8)) / scale, std::abs(f(3) + f(9)) / scale,
                      (f.segment<3>(0) + f.segment<3>(6)).norm() / scale * length});
  }
  MESSAGE("largest moment/force imbalance of K du, relative: " << worst);
  CHECK(worst < 1e-13);
}

TEST_CASE("the law's forces and moments balance exactly in any deformed configuration") {
  // The particles receive opposite forces (BondForces holds one); their moments about the origin sum to
  // zero, as the energy does not change when the pair turns rigidly. Deformations up to 1 % strain and 0.1 rad.
  const Oblique bond;
  std::mt19937_64 rng(13);
  double worst_moment = 0.0;
  for (int trial = 0; trial < 1000; ++trial) {
    const Vec12 du = random_du(rng, 2.4e-5, 0.1);
    Beam::state_type s = bond.state;
    const BondKinematics k = bond.at(du);
    const BondForces f = bond.sample.law.evaluate<false>(k, s, 1e-7);
    const double scale = f.force.norm() * 2.4e-3 + f.torque_i.norm() + f.torque_j.norm();
    const Vec3 moment = k.position_i.cross(-f.force) + k.position_j.cross(f.force) + f.torque_i + f.torque_j;
    worst_moment = std::max(worst_moment, moment.norm() / scale);
  }
  MESSAGE("largest moment imbalance about the origin, relative to the loads: " << worst_moment);
  CHECK(worst_moment < 1e-13);
}

TEST_CASE("one element clamped at i with a tip load P: delta = P L^3/(3EI)(1 + Phi/4), theta = P L^2/(2EI)") {
  // Closed form: the flexibility of the element is the inverse of its j-block.
  const Beam law(rock_bond());
  const double r = 1e-3;
  const double length = 2.0 * r;
  const Beam::Section s = law.section(r, length);
  const Beam::Coefficients k = law.coefficients(s);
  const double ei = 22.5e9 * s.inertia;
  const Eigen::Matrix<double, 12, 12> K = Beam::stiffness_matrix(k);
  const Eigen::Matrix2d jj = (Eigen::Matrix2d() << K(7, 7), K(7, 11), K(11, 7), K(11, 11)).finished();
  const double load = 1.0;
  const Eigen::Vector2d tip = jj.inverse() * Eigen::Vector2d(load, 0.0);
  const double delta = load * length * length * length / (3.0 * ei) * (1.0 + s.phi / 4.0);
  const double theta = load * length * length / (2.0 * ei);
  CHECK(tip(0) == Relative(delta).epsilon(1e-12));
  CHECK(tip(1) == Relative(theta).epsilon(1e-12));

  // The same element in a simulation: i fixed, j loaded, brought to rest by global damping.
  MaterialTable table = rock_table();
  Simulation<contact::HertzMindlin, bond::TimoshenkoBeam> sim(table, {}, bond::TimoshenkoBeam(rock_bond()),
                                                               {}, integrate::SymplecticEuler(0.3));
  sim.add_particle({.position = Vec3(0, 0, 0), .radius = r, .motion = Motion::fixed});
  sim.add_particle({.position = Vec3(length, 0, 0), .radius = r});
  REQUIRE(sim.create_bonds() == 1);
  const double p = 1e-2 * ei / (length * length);  // theta = 0.005 rad: linear
  sim.add_load({.id = 1, .force = Vec3(0, p, 0)});
  sim.set_timestep(0.5 * sim.timestep_limits().critical());
  for (int step = 0; step < 200000; ++step) {
    sim.step();
    if (step > 1000 && sim.particles().velocity()[1].norm() < 1e-14 && sim.particles().angular_velocity()[1].norm() < 1e-11) {
      break;
    }
  }
  const Vec3 x = sim.particles().position()[1];
  const double rotation = 2.0 * std::atan2(sim.particles().orientation()[1].z(), sim.particles().orientation()[1].w());
  const double d_theory = p * length * length * length / (3.0 * ei) * (1.0 + s.phi / 4.0);
  const double t_theory = p * length * length / (2.0 * ei);
  MESSAGE("clamped element, simulated: delta " << x.y() << " m (theory " << d_theory << "), theta " << rotation
                                               << " rad (theory " << t_theory << "), Phi " << s.phi);
  CHECK(x.y() == Relative(d_theory).epsilon(1e-3));
  CHECK(rotation == Relative(t_theory).epsilon(1e-3));
}

TEST_CASE("a bond stores four of the six coefficients: c = b L / 2 and e = c L - d restore the others") {
  const Sample sample;
  const Beam::Coefficients k = Beam::unpack(Beam::pack(sample.k), 2.4e-3);
  CHECK(k.a == sample.k.a);
  CHECK(k.t == sample.k.t);
  CHECK(k.b == sample.k.b);
  CHECK(k.d == sample.k.d);
  CHECK(k.c == Relative(sample.k.c).epsilon(1e-14));
  CHECK(k.e == Relative(sample.k.e).epsilon(1e-13));
  CHECK(sample.phi > 0.5);  // a short, thick element: e = (2 - Phi) EI / (L (1 + Phi)) is far from d
}

TEST_CASE("strain energy from the stored loads equals 1/2 du^T K du of a small deformation from rest") {
  // Second order in du: 1e-6 strains leave a third-order remainder near 1e-6 relative.
  const Oblique bond;
  std::mt19937_64 rng(3);
  double worst = 0.0;
  for (int trial = 0; trial < 20; ++trial) {
    const Vec12 du = random_du(rng, 2.4e-9, 1e-6);
    const Beam::state_type s = bond.loads(du).second;
    const double quadratic = 0.5 * du.dot(bond.sample.K * du);
    worst = std::max(worst, std::abs(bond.sample.law.strain_energy(s) / quadratic - 1.0));
  }
  MESSAGE("strain energy against 1/2 du^T K du, largest relative deviation: " << worst);
  CHECK(worst < 1e-5);
}

TEST_CASE("strengths S(1 + cv N): 1e5 draws have the mean and coefficient of variation asked for, and same seed, same draws") {
  const double cv = 0.2;
  auto parameters = rock_bond();
  parameters.tensile_strength = 67.5e6;
  parameters.tensile_cv = cv;
  parameters.seed = 2024;
  const Beam law(parameters);
  const int n = 100000;
  double sum = 0.0;
  double sum2 = 0.0;
  double low = infinity;
  double high = 0.0;
  for (int b = 0; b < n; ++b) {
    const BondCandidate c = touching_pair(static_cast<ParticleId>(b), static_cast<ParticleId>(b + 1));
    const double strength = law.create(c).tensile_strength;
    sum += strength;
    sum2 += strength * strength;
    low = std::min(low, strength);
    high = std::max(high, strength);
    if (b < 100) {
      CHECK(strength == law.create(c).tensile_strength);  // a pure function of seed and ids
    }
  }
  const double mean = sum / n;
  const double sd = std::sqrt(sum2 / n - mean * mean);
  MESSAGE("1e5 strengths: mean " << mean / 1e6 << " MPa (67.5), cv " << sd / mean << " (" << cv << "), range ["
                                 << low / 1e6 << ", " << high / 1e6 << "] MPa");
  CHECK(mean == Relative(67.5e6).epsilon(0.01));
  CHECK(sd / mean == Relative(cv).epsilon(0.01));
  CHECK(low >= 0.0);
  CHECK(high <= 2 * 67.5e6);
  // A different seed gives different strengths; truncation at |N| <= 1/cv keeps [0, 2S] with a large cv.
  parameters.seed = 2025;
  const Beam other(parameters);
  const BondCandidate c = touching_pair(3, 4);
  CHECK(other.create(c).tensile_strength != law.create(c).tensile_strength);
  parameters.tensile_cv = 0.9;
  const Beam wide(parameters);
  for (ParticleId b = 0; b < 2000; ++b) {
    const double s = wide.create(touching_pair(b, b + 1)).tensile_strength;
    CHECK((s >= 0.0 && s <= 2 * 67.5e6));
  }
}

TEST_CASE("bad bond parameters are refused with the parameter's name, value and range") {
  auto bad = [](auto change, const char* expected) {
    auto p = rock_bond();
    change(p);
    try {
      const Beam law(p);
      FAIL("accepted");
    } catch (const InputError& e) {
      CHECK(std::string(e.what()).find(expected) != std::string::npos);
      MESSAGE(std::string(e.what()));
    }
  };
  bad([](auto& p) { p.youngs_modulus = -1; }, "bond youngs_modulus = -1 is outside the allowed range (0, inf)");
  bad([](auto& p) { p.poisson_ratio = 0.7; }, "bond poisson_ratio = 0.7 is outside the allowed range (-1, 0.5]");
  bad([](auto& p) { p.radius_multiplier = 0; }, "bond radius_multiplier = 0");
  bad([](auto& p) { p.contact_radius_multiplier = 0.9; }, "bond contact_radius_multiplier = 0.9 is outside the allowed range [1, 10]");
  bad([](auto& p) { p.tensile_strength = 0; }, "bond tensile_strength = 0 is outside the allowed range (0, inf]");
  bad([](auto& p) { p.shear_cv = 1.0; }, "bond shear_cv = 1 is outside the allowed range [0, 1)");
  bad([](auto& p) { p.damping_ratio = -0.1; }, "bond damping_ratio = -0.1");
  bad([](auto& p) { p.shear_coefficient = 0; }, "bond shear_coefficient = 0 is outside the allowed range (0, 1]");
  bad([](auto& p) { p.shear_coefficient = 1.2; }, "bond shear_coefficient = 1.2 is outside the allowed range (0, 1]");
}

TEST_CASE("the shear coefficient: 0.9 by default, Cowper's 6(1 + nu)/(7 + 6 nu) on request, and what it changes") {
  // Timoshenko's cantilever: delta = P L^3/(3EI) + P L/(kappa G A) = P L^3/(3EI) (1 + Phi/4),
  // Phi = 12 EI/(kappa G A L^2); the element's flexibility (its j-block inverted) gives it exactly.
  CHECK(bond::cowper_shear_coefficient(0.25) == Relative(7.5 / 8.5).epsilon(1e-15));
  CHECK(bond::cowper_shear_coefficient(0.2) == Relative(7.2 / 8.2).epsilon(1e-15));
  const double r = 1e-3, length = 2e-3;  // r_b / L = 0.5
  const auto deflection = [&](double kappa) {
    auto p = rock_bond();
    p.poisson_ratio = 0.25;
    p.shear_coefficient = kappa;
    const Beam law(p);
    const Beam::Section s = law.section(r, length);
    const Eigen::Matrix<double, 12, 12> K = Beam::stiffness_matrix(law.coefficients(s));
    const Eigen::Matrix2d jj = (Eigen::Matrix2d() << K(7, 7), K(7, 11), K(11, 7), K(11, 11)).finished();
    const double tip = (jj.inverse() * Eigen::Vector2d(1.0, 0.0))(0);
    const double ei = p.youngs_modulus * s.inertia;
    const double ga = law.shear_modulus() * s.area;
    CHECK(tip == Relative(length * length * length / (3 * ei) + length / (kappa * ga)).epsilon(1e-12));
    return tip;
  };
  CHECK(Beam(rock_bond()).parameters().shear_coefficient == 0.9);
  const double ebpm = deflection(0.9);
  const double cowper = deflection(bond::cowper_shear_coefficient(0.25));
  MESSAGE("r_b/L = 0.5, nu = 0.25: Cowper's kappa " << bond::cowper_shear_coefficient(0.25)
                                                    << " deflects the cantilever " << 100 * (cowper / ebpm - 1)
                                                    << " % more than kappa = 0.9");
  CHECK(cowper / ebpm - 1 == Relative(0.0069).epsilon(0.02));
}

namespace {

// Random bonds of the Table 2 law (strengths 67.5 / 320 / 67.5 MPa, 10 % damping on two thirds of them)
// between turned particles, in random configurations and motions: one in five stretched beyond its
// tensile strength, one in seven with its particles swapped (its axis reversed).
struct RandomBonds {
  Beam law;
  std::vector<BondKinematics> kinematics;
  std::vector<Beam::state_type> states;
  RandomBonds(std::size_t count, std::uint64_t seed) : law(damped_rock_bond()) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> g(0.0, 1.0);
    const auto random = [&](double scale) -> Vec3 { const double a = g(rng), b = g(rng), c = g(rng); return Vec3(a, b, c) * scale; };
    for (std::size_t k = 0; k < count; ++k) {
      const Vec3 xj = Vec3(2.2e-3, 0.0, 0.0) + random(3e-4);
      const Quaternion qi = turn(random(1.0)), qj = turn(random(1.0));
      const BondCandidate c{Vec3::Zero(), xj,     qi, qj, 1e-3, 1.2e-3,
                            1e-5,         1.7e-5, 0,  0,  0,    static_cast<ParticleId>(k + 1)};
      Beam::state_type s = law.create(c);
      if (k % 3 == 0) {
        s.damping_time = 0.0;
      }
      states.push_back(s);
      const double stretch = k % 5 == 0 ? 3e-5 : 0.0;  // 1.4 % strain: 300 MPa against S_t = 67.5 MPa
      BondKinematics m{c.position_i + random(2e-7),
                       xj * (1.0 + stretch / xj.norm()) + random(2e-7),
                       turn(random(1e-4)) * qi,
                       turn(random(1e-4)) * qj,
                       random(1.0),
                       random(1.0),
                       random(1e3),
                       random(1e3)};
      if (k % 7 == 3) {
        std::swap(m.position_i, m.position_j);
      }
      kinematics.push_back(m);
    }
  }
  static bond::TimoshenkoBeamParameters damped_rock_bond() {
    auto p = rock_bond();
    p.tensile_strength = 67.5e6;
    p.compressive_strength = 320e6;
    p.shear_strength = 67.5e6;
    p.damping_ratio = 0.1;
    return p;
  }
};

// Equal to the last bit where the compiler keeps every multiply and add apart (the default x86-64
// target); with fused multiply-adds the two paths may round differently.
void check_same(double batch, double scalar) {
#ifdef __FMA__
  CHECK(batch == Relative(scalar).epsilon(1e-9));
#else
  CHECK(batch == scalar);
#endif
}
void check_same(const Vec3& batch, const Vec3& scalar) {
  for (int c = 0; c < 3; ++c) {
    check_same(batch[c], scalar[c]);
  }
}

}  // namespace

// The paths of evaluate_batch: eight bonds on one AVX-512 register where the processor has it
// (lanes::wide_lanes()), two registers of four with AVX2 (lanes::avx2_lanes()), and DoubleLanes at a
// time (two with SSE2); lanes::LaneLimit(4) and (2) force the narrower ones on the same machine.
namespace {
std::string lane_path() {
  return lanes::wide_lanes() ? "AVX-512, 8 lanes" : lanes::avx2_lanes() ? "AVX2, 4 lanes" : "DoubleLanes";
}
}  // namespace

TEST_CASE("evaluate_batch gives evaluate's loads, stored loads and breaks lane by lane, on every lane path") {
  for (const std::size_t limit : {8, 4, 2}) {
    const lanes::LaneLimit setting(limit);
    CAPTURE(limit);
    MESSAGE("lane limit " << limit << ": " << lane_path());
    RandomBonds bonds(64 * Beam::batch, 7);
    std::vector<Beam::state_type> scalar = bonds.states;
    std::vector<Beam::state_type> batched = bonds.states;
    std::size_t broken = 0;
    for (std::size_t b = 0; b < bonds.states.size(); b += Beam::batch) {
      std::array<Beam::state_type*, Beam::batch> pointers{};
      for (std::size_t l = 0; l < Beam::batch; ++l) {
        pointers[l] = &batched[b + l];
      }
      std::array<BondForces, Beam::batch> out;
      bonds.law.evaluate_batch(&bonds.kinematics[b], pointers.data(), 1e-7, out.data());
      for (std::size_t l = 0; l < Beam::batch; ++l) {
        const BondForces one = bonds.law.evaluate(bonds.kinematics[b + l], scalar[b + l], 1e-7);
        CHECK(out[l].broken == one.broken);
        CHECK(out[l].failure_mode == one.failure_mode);
        broken += one.broken ? 1 : 0;
        check_same(out[l].force, one.force);
        check_same(out[l].torque_i, one.torque_i);
        check_same(out[l].torque_j, one.torque_j);
        check_same(batched[b + l].force, scalar[b + l].force);
        check_same(batched[b + l].moment_i, scalar[b + l].moment_i);
        check_same(batched[b + l].moment_j, scalar[b + l].moment_j);
      }
    }
    MESSAGE(Beam::batch << " lanes; " << broken << " of " << bonds.states.size() << " bonds broke");
    CHECK(broken > 0);                     // the failure lanes were exercised
    CHECK(broken < bonds.states.size());  // and the load lanes
  }
}

TEST_CASE("the kernel's division-free failure criteria agree with the bond stresses") {
  // failure() tests S A r_b against the stresses times A r_b; away from the boundary (1e-12 relative)
  // it must name the criterion stresses() names, in the order tension, compression, shear.
  RandomBonds bonds(20000, 5);
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  std::normal_distribution<double> g(0.0, 1.0);
  const auto random = [&](double scale) -> Vec3 {
    const double a = g(rng), b = g(rng), c = g(rng);
    return Vec3(a, b, c) * scale;
  };
  std::size_t by_mode[4] = {0, 0, 0, 0};
  std::size_t count = 0;
  for (Beam::state_type s : bonds.states) {
    s.force = random(count++ % 5 == 0 ? 1e3 : 10.0);  // one in five beyond its strengths
    s.moment_i = random(1e-2);
    s.moment_j = random(1e-2);
    s.force *= std::pow(10.0, u(rng));  // loads over four decades either side of the strengths
    s.force.x() *= std::pow(10.0, u(rng));
    const double moments = std::pow(10.0, u(rng));
    s.moment_i *= moments;
    s.moment_j *= moments;
    const Beam::Stresses st = Beam::stresses(s);
    const auto exceeds = [](double stress, double strength) { return stress >= strength * (1.0 + 1e-12); };
    const auto clear = [](double stress, double strength) { return stress < strength * (1.0 - 1e-12); };
    bond::BeamFailure expected = bond::BeamFailure::none;
    bool decided = true;
    if (exceeds(st.tensile, s.tensile_strength)) {
      expected = bond::BeamFailure::tension;
    } else if (!clear(st.tensile, s.tensile_strength)) {
      decided = false;
    } else if (exceeds(st.compressive, s.compressive_strength)) {
      expected = bond::BeamFailure::compression;
    } else if (!clear(st.compressive, s.compressive_strength)) {
      decided = false;
    } else if (exceeds(st.shear, s.shear_strength)) {
      expected = bond::BeamFailure::shear;
    } else if (!clear(st.shear, s.shear_strength)) {
      decided = false;
    }
    if (decided) {
      CHECK(Beam::failure(s) == expected);
      ++by_mode[static_cast<int>(expected)];
    }
  }
  MESSAGE("none " << by_mode[0] << ", tension " << by_mode[1] << ", compression " << by_mode[2] << ", shear "
                  << by_mode[3]);
  for (const std::size_t n : by_mode) {
    CHECK(n > 100);  // every criterion was met, and missed, many times
  }
}
