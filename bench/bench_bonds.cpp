// Microbenchmarks of the Timoshenko-beam bond: the kernel alone (with and without the failure check)
// and a full step of a bonded slab of the study's shape (300 x 300 x 10 mm, radii uniform in
// [0.5, 2] mm, bonded with lambda_c = 1.1, the study's Table 2 bond).
//
//   build/bench/bench_bonds --benchmark_out=bonds.json --benchmark_out_format=json
//
// The argument is the particle count (see slab.hpp).
#include "breccia/breccia.hpp"
#include "slab.hpp"
#include "threads.hpp"

#include <benchmark/benchmark.h>

#include <array>
#include <chrono>
#include <cmath>
#include <map>
#include <memory>
#include <random>
#include <vector>

using namespace breccia;

namespace {

using BondedSim = Simulation<contact::HertzMindlin, bond::TimoshenkoBeam>;

BondedSim bonded_slab(std::size_t count) { return bench::bonded_slab<BondedSim>(count); }

template <bool CheckFailure>
void bond_kernel(benchmark::State& state) {
  BondedSim sim = bonded_slab(static_cast<std::size_t>(state.range(0)));
  const ParticleStore& p = sim.particles();
  std::vector<BondKinematics> kinematics;
  std::vector<bond::TimoshenkoBeam::state_type> states;
  for (const auto& b : sim.bonds()) {
    kinematics.push_back({p.position()[b.i], p.position()[b.j], p.orientation()[b.i], p.orientation()[b.j],
                          p.velocity()[b.i], p.velocity()[b.j], p.angular_velocity()[b.i], p.angular_velocity()[b.j]});
    states.push_back(b.state);
  }
  const bond::TimoshenkoBeam& law = sim.bond_law();
  const double dt = sim.timestep();
  for (auto _ : state) {
    Vec3 sum = Vec3::Zero();
    for (std::size_t b = 0; b < states.size(); ++b) {
      sum += law.evaluate<CheckFailure>(kinematics[b], states[b], dt).torque_i;
    }
    benchmark::DoNotOptimize(sum);
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(states.size()));
  state.counters["bonds"] = static_cast<double>(states.size());
  state.counters["state_bytes"] = static_cast<double>(sizeof(bond::TimoshenkoBeam::state_type));
}

// The law alone on precomputed kinematics: bond updates per second.
void BM_BondKernel(benchmark::State& state) { bond_kernel<true>(state); }
void BM_BondKernelNoFailureCheck(benchmark::State& state) { bond_kernel<false>(state); }

// The same in batches of TimoshenkoBeam::batch bonds (one per SIMD lane), as the simulation's bond loop
// evaluates them.
void BM_BondKernelBatch(benchmark::State& state) {
  using Law = bond::TimoshenkoBeam;
  BondedSim sim = bonded_slab(static_cast<std::size_t>(state.range(0)));
  const ParticleStore& p = sim.particles();
  std::vector<BondKinematics> kinematics;
  std::vector<Law::state_type> states;
  for (const auto& b : sim.bonds()) {
    kinematics.push_back({p.position()[b.i], p.position()[b.j], p.orientation()[b.i], p.orientation()[b.j],
                          p.velocity()[b.i], p.velocity()[b.j], p.angular_velocity()[b.i], p.angular_velocity()[b.j]});
    states.push_back(b.state);
  }
  const std::size_t whole = states.size() / Law::batch * Law::batch;
  const Law& law = sim.bond_law();
  const double dt = sim.timestep();
  std::array<BondForces, Law::batch> out;
  std::array<Law::state_type*, Law::batch> pointers{};
  for (auto _ : state) {
    Vec3 sum = Vec3::Zero();
    for (std::size_t b = 0; b < whole; b += Law::batch) {
      for (std::size_t l = 0; l < Law::batch; ++l) {
        pointers[l] = &states[b + l];
      }
      law.evaluate_batch(&kinematics[b], pointers.data(), dt, out.data());
      for (std::size_t l = 0; l < Law::batch; ++l) {
        sum += out[l].torque_i;
      }
    }
    benchmark::DoNotOptimize(sum);
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(whole));
  state.counters["lanes"] = static_cast<double>(Law::batch);
}

// The same on the four-lane AVX2 path, which processors with AVX2 but not AVX-512 take, and on the
// two-lane path (DoubleLanes) of processors without either: lanes::LaneLimit for the run, on the same
// machine.
void BM_BondKernelBatchAvx2(benchmark::State& state) {
  const lanes::LaneLimit four(4);
  BM_BondKernelBatch(state);
}
void BM_BondKernelBatchNarrow(benchmark::State& state) {
  const lanes::LaneLimit two(2);
  BM_BondKernelBatch(state);
}

// One full step of the bonded slab: neighbour upkeep, contacts between unbonded touching pairs, the
// bond loop (kinematics gather, law, force scatter) and the integrator.
template <bool SpatialOrder>
void bonded_slab_step(benchmark::State& state) {
  const auto count = static_cast<std::size_t>(state.range(0));
  (void)bench::slab_spheres(count, SpatialOrder);  // packed outside the measurement of memory
  const std::size_t before = bench::heap_bytes();
  BondedSim sim = bench::bonded_slab<BondedSim, SpatialOrder>(count);
  const double bytes = static_cast<double>(bench::heap_bytes() - before);
  sim.step();  // the first step builds the neighbour lists
  const std::uint64_t builds = sim.neighbor_build_count();
  for (auto _ : state) {
    sim.step();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(sim.particles().size()));
  state.counters["neighbor_builds"] = static_cast<double>(sim.neighbor_build_count() - builds);
  state.counters["bonds"] = static_cast<double>(sim.intact_bond_count());
  state.counters["bonds_per_particle"] = static_cast<double>(sim.intact_bond_count()) / static_cast<double>(sim.particles().size());
  state.counters["contacts"] = static_cast<double>(sim.contact_count());
  state.counters["bytes_per_particle"] = bytes / static_cast<double>(sim.particles().size());
}
// The particles in Morton order, as specimen::pack lists them.
void BM_BondedSlabStep(benchmark::State& state) { bonded_slab_step<true>(state); }
// The same slab in the order the test packer placed its spheres (random in space): what the spatial
// order gains.
void BM_BondedSlabStepUnordered(benchmark::State& state) { bonded_slab_step<false>(state); }
// The ordered slab with the bond law on the four- and two-lane paths (see BM_BondKernelBatchAvx2).
void BM_BondedSlabStepAvx2(benchmark::State& state) {
  const lanes::LaneLimit four(4);
  bonded_slab_step<true>(state);
}
void BM_BondedSlabStepNarrow(benchmark::State& state) {
  const lanes::LaneLimit two(2);
  bonded_slab_step<true>(state);
}

// One simulation of each type and size, made once and kept between the rows of the benchmarks that
// step it: separate simulations differ by where their memory lands (docs/performance.md), by more than the threads
// or the shares change.
template <class Sim, class Make>
Sim& kept_simulation(std::size_t count, Make make) {
  static std::map<std::size_t, std::unique_ptr<Sim>> kept;
  if (kept.count(count) == 0) {
    kept[count] = std::make_unique<Sim>(make(count));
  }
  return *kept.at(count);
}

// Steps the kept simulation made by make(range(0)) on range(1) OpenMP threads.
template <class Sim, class Make>
void step_on_threads(benchmark::State& state, Make make) {
  Sim& sim = kept_simulation<Sim>(static_cast<std::size_t>(state.range(0)), make);
  {
    const testing::ThreadSettings settings;
    set_thread_count(static_cast<int>(state.range(1)));
    for (auto _ : state) {
      sim.step();
    }
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(sim.particles().size()));
  state.counters["threads"] = static_cast<double>(state.range(1));
}

// One kept simulation on two threads, its pair and bond loops shared by measured speed (range(1) = 1,
// LoadBalance::adaptive) or by expected cost alone (0); run in turn, the two see the same machine.
template <class Sim, class Make>
void step_with_balance(benchmark::State& state, Make make) {
  Sim& sim = kept_simulation<Sim>(static_cast<std::size_t>(state.range(0)), make);
  {
    const testing::ThreadSettings settings;
    set_thread_count(2);
    sim.set_load_balance({.adaptive = state.range(1) != 0});
    const std::uint64_t changes = sim.load_balance_changes();
    for (auto _ : state) {
      sim.step();
    }
    state.counters["share_changes"] = static_cast<double>(sim.load_balance_changes() - changes);
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(sim.particles().size()));
  state.counters["adaptive"] = static_cast<double>(state.range(1));
}

// The ordered bonded slab on range(1) threads.
void BM_BondedSlabStepThreads(benchmark::State& state) {
  step_on_threads<BondedSim>(state, [](std::size_t count) { return bench::bonded_slab<BondedSim>(count); });
}

// The same slab unbonded under gravity: radii grown by 0.5 % so that touching neighbours press on each
// other, six walls (the faces of the slab's box), Hertz-Mindlin with rolling friction 0.5 (the study's
// particles), settled for 500 steps.
Simulation<> granular_slab(std::size_t count) {
  const auto& spheres = bench::slab_spheres(count);
  Simulation<> sim(bench::rock_table());
  sim.reserve_particles(spheres.size());
  for (const auto& s : spheres) {
    sim.add_particle({.position = s.centre, .radius = 1.005 * s.radius});
  }
  const double side = bench::slab_side(count);
  const Vec3 far(side, side, bench::thickness);
  for (int k = 0; k < 3; ++k) {
    sim.add_wall(PlaneWall::fixed(Vec3::Zero(), Vec3::Unit(k), 0));
    sim.add_wall(PlaneWall::fixed(far, -Vec3::Unit(k), 0));
  }
  sim.set_gravity(Vec3(0, 0, -9.81));
  sim.set_timestep(sim.timestep_limits().recommended());
  sim.run(500);
  return sim;
}

// One full step of the unbonded slab (its touching pairs in batches on AVX-512 lanes where the processor
// has them; the Avx2 and Narrow rows force the four-lane path and the one-contact-at-a-time path).
void granular_slab_step(benchmark::State& state) {
  const auto count = static_cast<std::size_t>(state.range(0));
  (void)bench::slab_spheres(count);  // packed before the heap is counted
  const std::size_t before = bench::heap_bytes();
  Simulation<> sim = granular_slab(count);
  const double bytes = static_cast<double>(bench::heap_bytes() - before);
  const std::uint64_t builds = sim.neighbor_build_count();
  for (auto _ : state) {
    sim.step();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(sim.particles().size()));
  state.counters["contacts"] = static_cast<double>(sim.contact_count());
  state.counters["rebuilds"] = static_cast<double>(sim.neighbor_build_count() - builds);
  state.counters["bytes_per_particle"] = bytes / static_cast<double>(sim.particles().size());
}
void BM_GranularSlabStep(benchmark::State& state) { granular_slab_step(state); }
void BM_GranularSlabStepAvx2(benchmark::State& state) {
  const lanes::LaneLimit four(4);
  granular_slab_step(state);
}
void BM_GranularSlabStepNarrow(benchmark::State& state) {
  const lanes::LaneLimit two(2);
  granular_slab_step(state);
}

// The unbonded slab on range(1) threads.
void BM_GranularSlabStepThreads(benchmark::State& state) { step_on_threads<Simulation<>>(state, granular_slab); }

// Both slabs on two threads, the loops' shares adaptive or not (step_with_balance).
void BM_BondedSlabStepBalance(benchmark::State& state) {
  step_with_balance<BondedSim>(state, [](std::size_t count) { return bench::bonded_slab<BondedSim>(count); });
}
void BM_GranularSlabStepBalance(benchmark::State& state) { step_with_balance<Simulation<>>(state, granular_slab); }

// What the speed check costs (each particle's speed and spin against its bound, in the scan of the state
// before the forces, every fourth step; Simulation::set_speed_limit): two copies of a slab stepped in
// turn, 20 steps each, one with the check and one without, in one process so that the machine's drift
// cancels (and in alternating order). The counter with_over_without is the ratio of their times.
template <class Sim, class Make>
void speed_check_cost(benchmark::State& state, Make make) {
  Sim with = make(static_cast<std::size_t>(state.range(0)));
  Sim without = make(static_cast<std::size_t>(state.range(0)));
  without.set_speed_limit(infinity);
  double checked = 0.0, unchecked = 0.0;
  bool with_first = true;  // the order alternates, so that neither copy always finds the other's data in cache
  const auto timed = [](Sim& sim) {
    const auto t0 = std::chrono::steady_clock::now();
    sim.run(20);
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  for (auto _ : state) {
    if (with_first) {
      checked += timed(with);
      unchecked += timed(without);
    } else {
      unchecked += timed(without);
      checked += timed(with);
    }
    with_first = !with_first;
  }
  state.SetItemsProcessed(state.iterations() * 40 * static_cast<std::int64_t>(with.particles().size()));
  state.counters["with_over_without"] = checked / unchecked;
}
void BM_BondedSlabSpeedCheck(benchmark::State& state) {
  speed_check_cost<BondedSim>(state, [](std::size_t count) { return bench::bonded_slab<BondedSim>(count); });
}
void BM_GranularSlabSpeedCheck(benchmark::State& state) { speed_check_cost<Simulation<>>(state, granular_slab); }

// The integrator alone (symplectic Euler: kick with the rolling limiter, drift) on the slab's particles.
void BM_Integrator(benchmark::State& state) {
  BondedSim sim = bonded_slab(static_cast<std::size_t>(state.range(0)));
  ParticleStore particles = sim.particles();
  const integrate::SymplecticEuler method;
  const double dt = 1e-12;  // moves nothing measurable: the timing is what counts
  for (auto _ : state) {
    method.before_forces(particles, dt);
    method.after_forces(particles, dt);
    benchmark::DoNotOptimize(particles.position().data());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(particles.size()));
}

}  // namespace

BENCHMARK(BM_BondKernel)->Arg(2000)->Arg(42162)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_BondKernelNoFailureCheck)->Arg(2000)->Arg(42162)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_BondKernelBatch)->Arg(2000)->Arg(42162)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_BondKernelBatchAvx2)->Arg(42162)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_BondKernelBatchNarrow)->Arg(42162)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_BondedSlabStep)->Arg(2000)->Arg(42162)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_BondedSlabStepUnordered)->Arg(42162)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_BondedSlabStepAvx2)->Arg(42162)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_BondedSlabStepNarrow)->Arg(42162)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_BondedSlabStepThreads)->Args({42162, 1})->Args({42162, 2})->Args({42162, 1})->Args({42162, 2})
    ->Args({42162, 1})->Args({42162, 2})
    ->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_GranularSlabStep)->Arg(2000)->Arg(42162)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_GranularSlabStepAvx2)->Arg(42162)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_GranularSlabStepNarrow)->Arg(42162)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_GranularSlabStepThreads)->Args({42162, 1})->Args({42162, 2})->Args({42162, 1})->Args({42162, 2})
    ->Args({42162, 1})->Args({42162, 2})
    ->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_BondedSlabStepBalance)->Args({42162, 0})->Args({42162, 1})->Args({42162, 0})->Args({42162, 1})
    ->Args({42162, 0})->Args({42162, 1})
    ->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_GranularSlabStepBalance)->Args({42162, 0})->Args({42162, 1})->Args({42162, 0})->Args({42162, 1})
    ->Args({42162, 0})->Args({42162, 1})
    ->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_BondedSlabSpeedCheck)->Arg(42162)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_GranularSlabSpeedCheck)->Arg(42162)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Integrator)->Arg(2000)->Arg(42162)->Unit(benchmark::kMicrosecond);

BENCHMARK_MAIN();
