// Microbenchmarks of the contact kernel and the neighbour build on a dense polydisperse packing
// (radii uniform in [0.5, 2] mm, as in the study's rock).
//
//   build/bench/bench_kernels --benchmark_out=bench.json --benchmark_out_format=json
//
// Each benchmark reports items per second: contacts for the kernels, particles for the neighbour build,
// particle-steps for the full step.
#include "breccia/breccia.hpp"
#include "packing.hpp"

#include <benchmark/benchmark.h>

#include <array>
#include <cmath>
#include <map>
#include <random>
#include <vector>

using namespace breccia;

namespace {

MaterialTable rock() {
  MaterialTable table;
  table.add({.name = "rock", .youngs_modulus = 4e10, .poisson_ratio = 0.28, .density = 2500, .restitution = 0.5,
             .sliding_friction = 0.5, .rolling_friction = 0.05});
  return table;
}

// A dense polydisperse packing (solid fraction 0.55, relaxed to overlaps below 0.1 % of a radius), then
// every radius grown by 0.5 % so that touching neighbours are in contact. Small random velocities and spins.
// The packing sits in a box of six fixed walls.
Simulation<> dense_packing(std::size_t count) {
  Simulation<> sim(rock());
  const double side = std::cbrt(static_cast<double>(count) * 11.1e-9 / 0.55);  // mean sphere volume 11.1 mm^3
  static std::map<std::size_t, std::vector<testing::Sphere>> made;  // each size is packed once per run
  if (made.count(count) == 0) {
    made[count] = testing::dense_spheres(count, 0.5e-3, 2e-3, Vec3::Zero(), Vec3(side, side, side), 0.55, 42);
  }
  const auto& spheres = made[count];
  std::mt19937_64 rng(1);
  std::normal_distribution<double> gauss(0.0, 1e-3);
  for (const auto& s : spheres) {
    sim.add_particle({.position = s.centre, .radius = 1.005 * s.radius,
                      .velocity = Vec3(gauss(rng), gauss(rng), gauss(rng)),
                      .angular_velocity = Vec3(gauss(rng), gauss(rng), gauss(rng))});
  }
  for (int k = 0; k < 3; ++k) {
    sim.add_wall(PlaneWall::fixed(Vec3::Zero(), Vec3::Unit(k), 0));
    sim.add_wall(PlaneWall::fixed(Vec3(side, side, side), -Vec3::Unit(k), 0));
  }
  sim.set_timestep(sim.timestep_limits().recommended());
  sim.evaluate_forces();
  return sim;
}

// The kinematics of every touching pair of the packing.
std::vector<ContactKinematics> touching_kinematics(const Simulation<>& sim) {
  const ParticleStore& p = sim.particles();
  std::vector<ContactKinematics> contacts;
  for (const PairIndex& pair : sim.neighbor_list().pairs()) {
    const Vec3 d = p.position()[pair.j] - p.position()[pair.i];
    const double reach = p.radius()[pair.i] + p.radius()[pair.j];
    const double distance = d.norm();
    if (distance < reach) {
      const double ri = p.radius()[pair.i], rj = p.radius()[pair.j];
      const double mi = p.mass()[pair.i], mj = p.mass()[pair.j];
      const double overlap = reach - distance;
      contacts.push_back({d / distance, overlap, ri * rj / (ri + rj), mi * mj / (mi + mj), ri - overlap / 2,
                          rj - overlap / 2, p.velocity()[pair.i], p.velocity()[pair.j], p.angular_velocity()[pair.i],
                          p.angular_velocity()[pair.j]});
    }
  }
  return contacts;
}

// The Hertz-Mindlin law alone, on the kinematics of every touching pair of the packing.
void BM_HertzMindlinLaw(benchmark::State& state) {
  Simulation<> sim = dense_packing(static_cast<std::size_t>(state.range(0)));
  std::vector<ContactKinematics> contacts = touching_kinematics(sim);
  std::vector<contact::HertzMindlin::state_type> history(contacts.size());
  const contact::HertzMindlin& law = sim.contact_law();
  const auto& parameters = law.parameters(0, 0);
  for (auto _ : state) {
    Vec3 sum = Vec3::Zero();
    for (std::size_t c = 0; c < contacts.size(); ++c) {
      sum += law.evaluate(contacts[c], parameters, history[c], sim.timestep()).force;
    }
    benchmark::DoNotOptimize(sum);
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(contacts.size()));
  state.counters["contacts"] = static_cast<double>(contacts.size());
}

// The same contacts through evaluate_batch, `batch` at a time, on the lanes range(1) allows (8: AVX-512
// where the processor has it, 4: AVX2, 2: DoubleLanes), as the pair loop takes them where batched() holds.
void BM_HertzMindlinLawBatch(benchmark::State& state) {
  Simulation<> sim = dense_packing(static_cast<std::size_t>(state.range(0)));
  const lanes::LaneLimit limit(static_cast<std::size_t>(state.range(1)));
  using Law = contact::HertzMindlin;
  constexpr std::size_t batch = Law::batch;
  std::vector<ContactKinematics> contacts = touching_kinematics(sim);
  contacts.resize(contacts.size() / batch * batch);
  std::vector<Law::state_type> history(contacts.size());
  std::vector<Law::state_type*> history_of(history.size());
  for (std::size_t c = 0; c < history.size(); ++c) {
    history_of[c] = &history[c];
  }
  const Law& law = sim.contact_law();
  const std::array<const Law::pair_parameters*, batch> parameters = [&] {
    std::array<const Law::pair_parameters*, batch> all;
    all.fill(&law.parameters(0, 0));
    return all;
  }();
  std::array<ContactForces, batch> out;
  for (auto _ : state) {
    Vec3 sum = Vec3::Zero();
    for (std::size_t c = 0; c < contacts.size(); c += batch) {
      law.evaluate_batch(contacts.data() + c, parameters.data(), history_of.data() + c, sim.timestep(), out.data());
      sum += out[0].force;
    }
    benchmark::DoNotOptimize(sum);
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(contacts.size()));
  state.counters["contacts"] = static_cast<double>(contacts.size());
}

// The simulation's whole contact phase: pair and wall loops with kinematics, law and force sums.
void BM_ContactForces(benchmark::State& state) {
  Simulation<> sim = dense_packing(static_cast<std::size_t>(state.range(0)));
  for (auto _ : state) {
    sim.evaluate_forces();
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(sim.contact_count()));
  state.counters["contacts"] = static_cast<double>(sim.contact_count());
  state.counters["listed_pairs"] = static_cast<double>(sim.neighbor_list().size());
}

// Building the Verlet list from scratch (cell list, half stencil, sort by key).
void BM_NeighborBuild(benchmark::State& state) {
  Simulation<> sim = dense_packing(static_cast<std::size_t>(state.range(0)));
  VerletList list(0.3e-3);
  for (auto _ : state) {
    list.build(sim.particles());
    benchmark::DoNotOptimize(list.pairs().data());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(sim.particles().size()));
  state.counters["pairs"] = static_cast<double>(list.size());
}

// One full step of the packing (forces, integration, occasional rebuilds).
void BM_FullStep(benchmark::State& state) {
  Simulation<> sim = dense_packing(static_cast<std::size_t>(state.range(0)));
  for (auto _ : state) {
    sim.step();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(sim.particles().size()));
  state.counters["contacts"] = static_cast<double>(sim.contact_count());
}

}  // namespace

BENCHMARK(BM_HertzMindlinLaw)->Arg(2000)->Arg(20000)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_HertzMindlinLawBatch)->Args({20000, 8})->Args({20000, 4})->Args({20000, 2})->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_ContactForces)->Arg(2000)->Arg(20000)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_NeighborBuild)->Arg(2000)->Arg(20000)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_FullStep)->Arg(2000)->Arg(20000)->Unit(benchmark::kMicrosecond);

BENCHMARK_MAIN();
