// The bond's elastic part is conservative for every motion: no net work round closed paths of its
// ends, bounded motion under combined conservative loads for 1e6 steps with the energy kept, free
// spins that carry no spurious load; the same bits on two threads. A fixed-direction torque is not a
// conservative load: under one the cantilever flutters at the rate its linearised equations give.
#include "bonded.hpp"
#include "circulatory.hpp"
#include "threads.hpp"

#include <doctest/doctest.h>

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstring>
#include <string>
#include <vector>

using namespace breccia;
using namespace breccia::testing;
using Beam = bond::TimoshenkoBeam;

namespace {

constexpr double r = 1e-3;
constexpr double length = 2 * r;

// Particle 0 fixed at the origin, particle 1 at L e_x, bonded.
template <class Sim, class Law>
Sim cantilever(const Law& law, Motion tip = Motion::free) {
  Sim sim(rock_table(), {}, law);
  sim.add_particle({.position = Vec3::Zero(), .radius = r, .motion = Motion::fixed});
  sim.add_particle({.position = Vec3(length, 0, 0), .radius = r, .motion = tip});
  REQUIRE(sim.create_bonds() == 1);
  return sim;
}

// The rotation vector of a unit quaternion (angle times axis).
Vec3 rotation_vector(const Quaternion& q) {
  const Eigen::AngleAxisd a(q);
  return a.angle() * a.axis();
}

// One leg of a path: particle 1 moves by `shift` and turns by `turn` (global, rad) at a constant rate.
struct Leg {
  Vec3 shift = Vec3::Zero();
  Vec3 turn = Vec3::Zero();
};

struct LoopResult {
  double work = 0.0;         // done on the bond by the particles over the whole loop (J)
  double peak_energy = 0.0;  // the largest strain energy on the way (J)
  double end_force = 0.0;    // |force| and |torque| on particle 1 back at the start
  double end_torque = 0.0;
  double peak_force = 0.0;
  double peak_torque = 0.0;
};

// Drives particle 1 along the legs, `steps` steps each, then straight back to where it started (the
// last leg closes the path exactly, whatever the order of the turns). The work is summed by the
// trapezoidal rule over the steps: exact for loads linear along a leg, so what is left is the loads'
// curvature along the legs (third order in the step) and round-off, for a conservative law.
template <class Law>
LoopResult drive_loop(const Law& law, std::vector<Leg> legs, int steps) {
  auto sim = cantilever<Simulation<contact::HertzMindlin, Law>>(law, Motion::prescribed);
  const double dt = 0.3 * sim.timestep_limits().critical();
  sim.set_timestep(dt);
  const Vec3 x0 = sim.particles().position()[1];
  const Quaternion q0 = sim.particles().orientation()[1];
  LoopResult out;
  BondLoads before = sim.bond_loads(0);
  const auto run_leg = [&](const Leg& leg) {
    const Vec3 v = leg.shift / (steps * dt);
    const Vec3 w = leg.turn / (steps * dt);
    for (int s = 0; s < steps; ++s) {
      sim.particles().velocity()[1] = v;
      sim.particles().angular_velocity()[1] = w;
      sim.step();
      const BondLoads after = sim.bond_loads(0);
      // The bond does work F.dx + T.dphi on particle 1; the particle does the opposite on the bond.
      out.work -=
          0.5 * (before.force_j + after.force_j).dot(v * dt) + 0.5 * (before.torque_j + after.torque_j).dot(w * dt);
      out.peak_energy = std::max(out.peak_energy, sim.bond_law().strain_energy(sim.bonds()[0].state));
      out.peak_force = std::max(out.peak_force, after.force_j.norm());
      out.peak_torque = std::max(out.peak_torque, after.torque_j.norm());
      before = after;
    }
  };
  for (const Leg& leg : legs) {
    run_leg(leg);
  }
  // Home: the shift and the turn that bring the particle back to x0, q0.
  run_leg({x0 - sim.particles().position()[1], rotation_vector(q0 * sim.particles().orientation()[1].conjugate())});
  const BondLoads end = sim.bond_loads(0);
  out.end_force = end.force_j.norm();
  out.end_torque = end.torque_j.norm();
  return out;
}

}  // namespace

TEST_CASE("closed loops of stretch, shear, bend and twist leave no load and no net work, in any order") {
  const Beam law(rock_bond());
  // About 0.1 % strain and 1e-3 rad in each mode.
  const Leg stretch{Vec3(2e-6, 0, 0), Vec3::Zero()};
  const Leg shear{Vec3(0, 1.5e-6, -1e-6), Vec3::Zero()};
  const Leg bend_y{Vec3::Zero(), Vec3(0, 1e-3, 0)};
  const Leg bend_z{Vec3::Zero(), Vec3(0, 0, -1.2e-3)};
  const Leg twist{Vec3::Zero(), Vec3(1.5e-3, 0, 0)};
  const auto back = [](Leg l) {
    l.shift = -l.shift;
    l.turn = -l.turn;
    return l;
  };
  // Loops that retrace their steps, and loops that enclose an area (the bend about y is undone before
  // the twist, the shear undone last, ...): a non-conservative law does work round the second kind.
  const std::vector<std::pair<std::string, std::vector<Leg>>> loops{
      {"stretch, shear, bend, twist, then back in reverse", {stretch, shear, bend_y, twist}},
      {"twist, bend y, bend z, shear; undo bend y, undo twist",
       {twist, bend_y, bend_z, shear, back(bend_y), back(twist)}},
      {"shear, bend z, stretch; undo shear, twist, undo bend z",
       {shear, bend_z, stretch, back(shear), twist, back(bend_z)}},
      {"bend y, bend z, undo bend y (a cone of the axis), stretch, shear",
       {bend_y, bend_z, back(bend_y), stretch, shear}},
  };
  for (const auto& [name, legs] : loops) {
    const LoopResult ok = drive_loop(law, legs, 2000);
    MESSAGE(name << ": net work " << ok.work / ok.peak_energy << " of the peak strain energy " << ok.peak_energy
                 << " J; load left " << ok.end_force / ok.peak_force << " (force), " << ok.end_torque / ok.peak_torque
                 << " (torque) of the peak");
    CHECK(ok.peak_energy > 0.0);
    CHECK(std::abs(ok.work) < 1e-9 * ok.peak_energy);
    CHECK(ok.end_force < 1e-9 * ok.peak_force);
    CHECK(ok.end_torque < 1e-9 * ok.peak_torque);
  }
  // The same loops with a circulatory force of 1 % of the lateral stiffness: work round the loops that
  // enclose a lateral area.
  const CirculatoryBeam circulatory{law, 0.01};
  const LoopResult bad = drive_loop(circulatory, loops[2].second, 2000);
  MESSAGE("the same third loop with a circulatory law: net work " << bad.work / bad.peak_energy
                                                                  << " of the peak strain energy");
  CHECK(std::abs(bad.work) > 1e-4 * bad.peak_energy);
}

namespace {

// Loads on particle 1 of a cantilever, kept constant: a shear force, and a twisting and a bending moment,
// either as conservative couples (two opposite forces at opposite arms, PointLoad::arm) or as
// fixed-direction torques.
struct TipLoads {
  Vec3 force;
  Vec3 moment;
  std::vector<PointLoad> couples(double arm) const {
    // moment = 2 arm e_a x f e_b for (a, b) = (y, z) about x, (z, x) about y, (x, y) about z.
    return {PointLoad{.id = 1, .force = force},
            PointLoad{.id = 1, .force = Vec3(0, 0, moment.x() / (2 * arm)), .arm = Vec3(0, arm, 0)},
            PointLoad{.id = 1, .force = Vec3(0, 0, -moment.x() / (2 * arm)), .arm = Vec3(0, -arm, 0)},
            PointLoad{.id = 1, .force = Vec3(moment.y() / (2 * arm), 0, 0), .arm = Vec3(0, 0, arm)},
            PointLoad{.id = 1, .force = Vec3(-moment.y() / (2 * arm), 0, 0), .arm = Vec3(0, 0, -arm)},
            PointLoad{.id = 1, .force = Vec3(0, moment.z() / (2 * arm), 0), .arm = Vec3(arm, 0, 0)},
            PointLoad{.id = 1, .force = Vec3(0, -moment.z() / (2 * arm), 0), .arm = Vec3(-arm, 0, 0)}};
  }
};

// Shear 1e-4 EI/L^2 (a tip rotation near 5e-5), twist 1e-4 rad of torsion, bending 1e-4 rad of d.
TipLoads combined_loads(double scale) {
  const Beam law(rock_bond());
  const Beam::Coefficients k = law.coefficients(law.section(r, length));
  const double ei = rock_bond().youngs_modulus * law.section(r, length).inertia;
  return {Vec3(0, scale * 1e-4 * ei / (length * length), 0), Vec3(scale * 1e-4 * k.t, scale * 1e-4 * k.d, 0)};
}

// The natural periods of the cantilever's tip (6 dofs, i clamped): from the stiffness matrix's j-block
// and the sphere's mass and inertia.
std::vector<double> tip_periods(double mass, double inertia) {
  const Beam law(rock_bond());
  const Eigen::Matrix<double, 12, 12> K = Beam::stiffness_matrix(law.coefficients(law.section(r, length)));
  const Eigen::Matrix<double, 6, 6> kjj = K.block<6, 6>(6, 6);
  Eigen::Matrix<double, 6, 6> m = Eigen::Matrix<double, 6, 6>::Zero();
  for (int c = 0; c < 6; ++c) {
    m(c, c) = c < 3 ? mass : inertia;
  }
  const Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eig(kjj, m);
  std::vector<double> periods;
  for (int c = 0; c < 6; ++c) {
    periods.push_back(2 * pi / std::sqrt(eig.eigenvalues()(c)));
  }
  return periods;
}

// Energy of the run that its integrator keeps exactly for a linear system, at the configuration the
// last step evaluated: for symplectic Euler the kinetic energy 1/2 m v_{n-1/2}.v_{n+1/2}, for velocity
// Verlet 1/2 m v^2 - dt^2 |F|^2 / (8 m) (both are 1/2 m v_{n-1/2}.v_{n+1/2} of the leapfrog beneath),
// plus the bond's strain energy and the loads' potential -sum F.(x + q arm).
template <class Sim>
struct TipEnergy {
  Vec3 v_before, w_before, x_before;
  Quaternion q_before;
  void before(const Sim& sim) {
    v_before = sim.particles().velocity()[1];
    w_before = sim.particles().angular_velocity()[1];
    x_before = sim.particles().position()[1];
    q_before = sim.particles().orientation()[1];
  }
  [[nodiscard]] double after(const Sim& sim) const {
    const double m = sim.particles().mass()[1];
    const double inertia = sim.particles().inertia()[1];
    const Vec3& v = sim.particles().velocity()[1];
    const Vec3& w = sim.particles().angular_velocity()[1];
    double kinetic = 0.0;
    Vec3 x = sim.particles().position()[1];
    Quaternion q = sim.particles().orientation()[1];
    if constexpr (std::is_same_v<typename Sim::integrator_type, integrate::SymplecticEuler>) {
      kinetic = 0.5 * m * v_before.dot(v) + 0.5 * inertia * w_before.dot(w);
      x = x_before;  // the configuration the step evaluated
      q = q_before;
    } else {
      const double dt = sim.timestep();
      const Vec3& f = sim.particles().force()[1];
      const Vec3& t = sim.particles().torque()[1];
      kinetic = 0.5 * m * v.squaredNorm() - dt * dt * f.squaredNorm() / (8 * m) + 0.5 * inertia * w.squaredNorm() -
                dt * dt * t.squaredNorm() / (8 * inertia);
    }
    double potential = 0.0;
    for (const PointLoad& load : sim.loads()) {
      potential -= load.force.dot(x + q * load.arm - (Vec3(length, 0, 0) + load.arm));
    }
    return kinetic + sim.bond_law().strain_energy(sim.bonds()[0].state) + potential;
  }
};

struct CombinedRun {
  double first_amplitude = 0.0;   // largest tip displacement in the first window
  double last_amplitude = 0.0;    // and in the last
  double energy_deviation = 0.0;  // largest |E - E_0| over the run, relative to the peak strain energy
  double energy_drift = 0.0;      // mean E over the last window minus over the first, relative
  double peak_strain = 0.0;
  std::vector<Vec3> end_state;  // position and spin of the tip at the end, for the thread comparison
};

template <class Sim>
CombinedRun combined_run(const TipLoads& loads, bool couples, long steps, double fraction) {
  Sim sim = cantilever<Sim>(Beam(rock_bond()));
  if (couples) {
    for (const PointLoad& l : loads.couples(r)) {
      sim.add_load(l);
    }
  } else {
    sim.add_load({.id = 1, .force = loads.force, .torque = loads.moment});
  }
  const double dt = fraction * sim.timestep_limits().critical();
  sim.set_timestep(dt);
  const std::vector<double> periods = tip_periods(sim.particles().mass()[1], sim.particles().inertia()[1]);
  const double slowest = *std::max_element(periods.begin(), periods.end()) / dt;  // in steps
  REQUIRE(steps > 1000 * slowest);  // a tenth of the run holds 100 periods of the slowest mode
  TipEnergy<Sim> energy;
  CombinedRun out;
  // The tip's motion is several modes at once: its amplitude is measured as the root mean square of
  // the tip's excursion from its mean over a tenth of the run (thousands of periods), first and last.
  const long tenth = steps / 10;
  double e0 = 0.0, first_sum = 0.0, last_sum = 0.0;
  Vec3 first_mean = Vec3::Zero(), last_mean = Vec3::Zero();
  double first_square = 0.0, last_square = 0.0;
  for (long s = 0; s < steps; ++s) {
    energy.before(sim);
    sim.step();
    const double e = energy.after(sim);
    if (s == 0) {
      e0 = e;
    }
    out.energy_deviation = std::max(out.energy_deviation, std::abs(e - e0));
    out.peak_strain = std::max(out.peak_strain, sim.bond_law().strain_energy(sim.bonds()[0].state));
    const Vec3 excursion = sim.particles().position()[1] - Vec3(length, 0, 0);
    if (s < tenth) {
      first_mean += excursion, first_square += excursion.squaredNorm(), first_sum += e;
    }
    if (s >= steps - tenth) {
      last_mean += excursion, last_square += excursion.squaredNorm(), last_sum += e;
    }
  }
  const double n = static_cast<double>(tenth);
  out.first_amplitude = std::sqrt(first_square / n - (first_mean / n).squaredNorm());
  out.last_amplitude = std::sqrt(last_square / n - (last_mean / n).squaredNorm());
  out.energy_deviation /= out.peak_strain;
  out.energy_drift = (last_sum - first_sum) / n / out.peak_strain;
  out.end_state = {sim.particles().position()[1], sim.particles().angular_velocity()[1]};
  return out;
}

}  // namespace

TEST_CASE("one end fixed, constant shear + twist + bending on the other, no damping, 1e6 steps: bounded, energy kept") {
  const TipLoads loads = combined_loads(1.0);
  const auto report = [](const std::string& name, const CombinedRun& run) {
    MESSAGE(name << ": tip amplitude (rms) over the last tenth of the run / over the first: "
                 << run.last_amplitude / run.first_amplitude << "; energy within " << run.energy_deviation
                 << " of the peak strain energy " << run.peak_strain << " J, drift of its mean " << run.energy_drift);
  };
  const CombinedRun euler = combined_run<Simulation<contact::HertzMindlin, Beam>>(loads, true, 1000000, 0.3);
  report("symplectic Euler, 0.3 x critical", euler);
  const CombinedRun verlet =
      combined_run<Simulation<contact::HertzMindlin, Beam, drag::None, integrate::VelocityVerlet>>(loads, true, 1000000,
                                                                                                   0.3);
  report("velocity Verlet, 0.3 x critical", verlet);
  for (const CombinedRun* run : {&euler, &verlet}) {
    CHECK(std::abs(run->last_amplitude / run->first_amplitude - 1.0) < 0.01);
    CHECK(run->energy_deviation < 1e-6);
    CHECK(std::abs(run->energy_drift) < 1e-6);
  }
}

TEST_CASE(
    "a fixed-direction twisting torque is not conservative: the cantilever flutters at the rate of its linearised "
    "equations") {
  // Ziegler (1977, ch. 2 and 4): a torque of fixed direction does work round closed paths of orientation;
  // a shaft of circular section under an axial torque of fixed direction has no stable equilibrium.
  // Linearised at the loaded equilibrium, M q'' = J q has a J that is not symmetric: the load turns the
  // two equal bending modes into a growing and a decaying pair, exp(s t) with s^2 = mu, mu the
  // eigenvalues of M^-1 J. The run's projection on the growing mode must grow at max Re(s).
  using Sim = Simulation<contact::HertzMindlin, Beam>;
  const TipLoads loads = combined_loads(2.0);
  Sim sim = cantilever<Sim>(Beam(rock_bond()));
  const double m = sim.particles().mass()[1];
  const double inertia = sim.particles().inertia()[1];
  // The equilibrium under the dead loads, by Newton's method on the bond's loads (bond_loads), and J at it.
  using Vec6 = Eigen::Matrix<double, 6, 1>;
  const auto residual = [&]() {
    const BondLoads b = sim.bond_loads(0);
    Vec6 out;
    out << b.force_j + loads.force, b.torque_j + loads.moment;
    return out;
  };
  const auto move = [&](const Vec6& dq) {
    sim.particles().position()[1] += dq.head<3>();
    const double angle = dq.tail<3>().norm();
    if (angle > 0.0) {
      sim.particles().orientation()[1] =
          (Quaternion(Eigen::AngleAxisd(angle, dq.tail<3>() / angle)) * sim.particles().orientation()[1]).normalized();
    }
  };
  const auto jacobian = [&]() {
    Eigen::Matrix<double, 6, 6> j;
    const Vec3 x = sim.particles().position()[1];
    const Quaternion q = sim.particles().orientation()[1];
    for (int c = 0; c < 6; ++c) {
      const double h = c < 3 ? 1e-11 : 1e-9;
      Vec6 step = Vec6::Zero();
      step(c) = h;
      move(step);
      const Vec6 plus = residual();
      sim.particles().position()[1] = x, sim.particles().orientation()[1] = q;
      move(-step);
      const Vec6 minus = residual();
      sim.particles().position()[1] = x, sim.particles().orientation()[1] = q;
      j.col(c) = (plus - minus) / (2 * h);
    }
    return j;
  };
  for (int it = 0; it < 10; ++it) {
    move(jacobian().fullPivLu().solve(-residual()));
  }
  CHECK(residual().head<3>().norm() < 1e-9 * loads.force.norm());
  CHECK(residual().tail<3>().norm() < 1e-9 * loads.moment.norm());
  const Eigen::Matrix<double, 6, 6> j = jacobian();
  const Eigen::Matrix3d rotational = j.block<3, 3>(3, 3);
  const double asymmetry = (rotational - rotational.transpose()).norm() / rotational.norm();
  // p = chi^H q for a left eigenvector chi of B = M^-1 J obeys p'' = mu p; its growing part is
  // eta = chi^H (s q + q'), s = sqrt(mu) with Re s > 0, which grows as exp(s t).
  Eigen::Matrix<double, 6, 6> b = j;
  for (int c = 0; c < 6; ++c) {
    b.row(c) /= c < 3 ? m : inertia;
  }
  const Eigen::EigenSolver<Eigen::Matrix<double, 6, 6>> eig(b.transpose());  // eigenvectors of B^T: left ones of B
  int growing = 0;
  std::complex<double> rate = 0.0;
  for (int c = 0; c < 6; ++c) {
    const std::complex<double> root = std::sqrt(std::complex<double>(eig.eigenvalues()(c)));
    const std::complex<double> s_c = root.real() < 0.0 ? -root : root;
    if (s_c.real() > rate.real()) {
      rate = s_c;
      growing = c;
    }
  }
  const double predicted = rate.real();
  const Eigen::Matrix<std::complex<double>, 6, 1> chi = eig.eigenvectors().col(growing);  // B^T chi = mu chi
  const Vec3 x_eq = sim.particles().position()[1];
  const Quaternion q_eq = sim.particles().orientation()[1];
  // The run from rest, undeformed, under the same dead loads: log |eta| of the growing mode, fitted by
  // least squares against time.
  Sim run = cantilever<Sim>(Beam(rock_bond()));
  run.add_load({.id = 1, .force = loads.force, .torque = loads.moment});
  run.set_timestep(0.3 * run.timestep_limits().critical());
  const long steps = 1000000;
  double st = 0, sl = 0, stt = 0, stl = 0, count = 0, first = 0, last = 0;
  for (long s = 1; s <= steps; ++s) {
    run.step();
    if (s % 1000 != 0) {
      continue;
    }
    Vec6 q, rate_of_q;
    q << run.particles().position()[1] - x_eq, rotation_vector(run.particles().orientation()[1] * q_eq.conjugate());
    rate_of_q << run.particles().velocity()[1], run.particles().angular_velocity()[1];
    const std::complex<double> eta =
        chi.conjugate().dot(rate * q.cast<std::complex<double>>() + rate_of_q.cast<std::complex<double>>());
    const double magnitude = std::abs(eta);
    const double t = run.time(), l = std::log(magnitude);
    st += t, sl += l, stt += t * t, stl += t * l, count += 1;
    first = count == 1 ? magnitude : first;
    last = magnitude;
  }
  const double measured = (count * stl - st * sl) / (count * stt - st * st);
  MESSAGE("dead twist 2e-4 rad with shear and bending: J's rotational block has an antisymmetric part of "
          << asymmetry << "; growth rate " << measured << " 1/s measured, " << predicted
          << " 1/s from the linearised equations; the growing mode grew x" << last / first << " in " << run.time()
          << " s");
  CHECK(asymmetry > 1e-4);
  CHECK(std::abs(measured / predicted - 1.0) < 0.05);
}

namespace {

struct SpinResult {
  double spurious = 0.0;     // largest shear force of any bond over the 0.1 %-strain load F0 = 1e-3 a L, and
                             // largest bending moment over F0 L, whichever is larger
  double first_tenth = 0.0;  // the same over the first and over the last tenth of the run
  double last_tenth = 0.0;
  double tension = 0.0;      // mean tension of bond 0 over F0
  double energy = 0.0;       // largest |E - E_0| / E_0
  std::vector<double> bits;  // positions, spins and orientations at the end
};

// Equal spheres at `shape` (centred on the origin), bonded, spinning freely and rigidly about the unit
// axis n, started on the steady state: each bond stretched by the factor f for which its tension holds
// the spheres on their circles, a L (f - 1) k = m Omega^2 rho f (k = 1 for a pair across its axis, sqrt(3)
// for an equilateral triangle about its normal: the two bonds of a vertex pull at 30 degrees to the
// radius). Omega sets that tension near F0 = 1e-3 a L; on the axis (rho = 0), Omega = 2 pi 10 kHz.
SpinResult spin(const std::vector<Vec3>& shape, const Vec3& n, double turns, int steps_per_turn, int threads) {
  const ThreadSettings guard(threads > 1 ? 0 : parallel_threshold());
  set_thread_count(threads);
  BondedSim sim(rock_table(), {}, Beam(rock_bond()));
  for (const Vec3& x : shape) {
    sim.add_particle({.position = x, .radius = r});
  }
  REQUIRE(sim.create_bonds() ==
          (shape.size() == 3 && (shape[2] - shape[0]).cross(shape[1] - shape[0]).norm() > 0 ? 3 : shape.size() - 1));
  const double a = sim.bonds()[0].state.k.a;
  const double m = sim.particles().mass()[0];
  const double rho = (shape[0] - shape[0].dot(n) * n).norm();
  const double k = shape.size() == 2 ? 1.0 : std::sqrt(3.0);
  const double f0 = 1e-3 * a * length;
  const double omega = rho > 0.0 ? std::sqrt(f0 * k / (m * rho)) : 2 * pi * 1e4;
  const double factor = rho > 0.0 ? a * length * k / (a * length * k - m * omega * omega * rho) : 1.0;
  const Vec3 spin_vector = n * omega;
  const double dt = 2 * pi / omega / steps_per_turn;
  for (std::size_t p = 0; p < shape.size(); ++p) {
    const Vec3 x = shape[p] * factor;
    sim.particles().position()[p] = x;
    // Symplectic Euler holds the velocities of half a step before the positions: the rigid motion's
    // velocity at t = -dt/2 (with the velocity at t = 0 the orbit's phase would lead the spins by
    // Omega dt / 2 for good, a bend of first order in the step).
    sim.particles().velocity()[p] = spin_vector.cross(rotate(x, n, -0.5 * omega * dt));
    sim.particles().angular_velocity()[p] = spin_vector;
  }
  REQUIRE(dt <= sim.timestep_limits().critical());
  sim.set_timestep(dt);
  SpinResult out;
  CentredEnergy centred;
  const long steps = static_cast<long>(turns * steps_per_turn);
  double e0 = 0.0;
  double tension = 0.0;
  for (long s = 0; s < steps; ++s) {
    centred.before(sim);
    sim.step();
    const double e = centred.after(sim);
    if (s == 0) {
      e0 = e;
    }
    out.energy = std::max(out.energy, std::abs(e - e0) / e0);
    double worst = 0.0;
    for (const auto& b : sim.bonds()) {
      const BondReport report = sim.bond_law().report(b.state);
      worst = std::max({worst, report.shear_force / f0, report.bending_moment / (f0 * length)});
    }
    tension += sim.bond_law().report(sim.bonds()[0].state).axial_force;
    out.spurious = std::max(out.spurious, worst);
    if (s < steps / 10) {
      out.first_tenth = std::max(out.first_tenth, worst);
    }
    if (s >= steps - steps / 10) {
      out.last_tenth = std::max(out.last_tenth, worst);
    }
  }
  out.tension = tension / static_cast<double>(steps) / f0;
  for (std::size_t p = 0; p < shape.size(); ++p) {
    for (int c = 0; c < 3; ++c) {
      out.bits.push_back(sim.particles().position()[p][c]);
      out.bits.push_back(sim.particles().angular_velocity()[p][c]);
    }
    for (int c = 0; c < 4; ++c) {
      out.bits.push_back(sim.particles().orientation()[p].coeffs()[c]);
    }
  }
  return out;
}

const std::vector<Vec3> pair_shape{Vec3(-0.5 * length, 0, 0), Vec3(0.5 * length, 0, 0)};
const std::vector<Vec3> triangle_shape{Vec3(-0.5 * length, -length / (2 * std::sqrt(3.0)), 0),
                                       Vec3(0.5 * length, -length / (2 * std::sqrt(3.0)), 0),
                                       Vec3(0, length / std::sqrt(3.0), 0)};
const std::vector<Vec3> chain_shape{Vec3(-length, 0, 0), Vec3(0, 0, 0), Vec3(length, 0, 0)};

}  // namespace

namespace {

struct SpinCase {
  const char* name;
  const std::vector<Vec3>* shape;
  Vec3 axis;
};

void check_spin(const SpinCase& c, int steps_per_turn) {
  const SpinResult fine = spin(*c.shape, c.axis, 1000, steps_per_turn, 1);
  const SpinResult coarse = spin(*c.shape, c.axis, 50, 500, 1);
  const SpinResult middle = spin(*c.shape, c.axis, 50, 2000, 1);
  MESSAGE(std::string(c.name) << ", 1000 turns at " << steps_per_turn << " steps a turn: spurious shear or bending "
                              << fine.spurious << " of the 0.1 %-strain load (first tenth " << fine.first_tenth
                              << ", last tenth " << fine.last_tenth << "); mean tension " << fine.tension
                              << " F0; energy within " << fine.energy << "; 50 turns at 500 and 2000 steps a turn: "
                              << coarse.spurious << ", " << middle.spurious);
  CHECK(fine.spurious < 1e-6);
  CHECK(fine.last_tenth <= 1.5 * fine.first_tenth + 1e-12);  // no growth
  CHECK(fine.energy < 1e-6);
}

}  // namespace

TEST_CASE("a pair and a triangle spinning freely across their bonds for 1000 turns carry no spurious load") {
  // The steady bend that is left is the integrator's, second order in the step: it falls 16-fold from
  // 500 to 2000 steps a turn, and below 1e-6 of the load at 4000.
  check_spin({"pair spinning across its bond", &pair_shape, Vec3(0, 0, 1)}, 4000);
  check_spin({"triangle spinning about its normal (across its three bonds)", &triangle_shape, Vec3(0, 0, 1)}, 4000);
}

TEST_CASE("a pair and a chain spinning freely along their bonds for 1000 turns carry no spurious load") {
  check_spin({"pair spinning along its bond", &pair_shape, Vec3(1, 0, 0)}, 500);
  check_spin({"chain of three spinning along its bonds", &chain_shape, Vec3(1, 0, 0)}, 500);
}

TEST_CASE("the conservation cases give the same bits on one thread and on two") {
  const SpinResult one = spin(triangle_shape, Vec3(0.3, -0.4, 1).normalized(), 20, 500, 1);
  const SpinResult two = spin(triangle_shape, Vec3(0.3, -0.4, 1).normalized(), 20, 500, 2);
  REQUIRE(one.bits.size() == two.bits.size());
  CHECK(std::memcmp(one.bits.data(), two.bits.data(), one.bits.size() * sizeof(double)) == 0);
  const TipLoads loads = combined_loads(1.0);
  using Sim = Simulation<contact::HertzMindlin, Beam>;
  const auto run = [&](int threads) {
    const ThreadSettings guard(0);
    set_thread_count(threads);
    return combined_run<Sim>(loads, true, 100000, 0.3).end_state;
  };
  const std::vector<Vec3> a = run(1), b = run(2);
  CHECK(a == b);
  MESSAGE("a tumbling triangle (20 turns) and the loaded cantilever (1e5 steps): identical on 1 and 2 threads");
}
