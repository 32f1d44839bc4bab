// Cost of the fluid coupling on the study's slab: one fluid solve (deposit, drag coefficients, Picard
// passes of the implicit pressure equation, particle forces) on a grid of 6.67 mm cells through the
// 10 mm thickness (45 x 45 x 1 = 2,025 cells; the study had 2,066), the per-step application of the
// held fluid forces, and full steps of the bonded slab without and with the fluid coupled every 10 steps.
//
//   build/bench/bench_fluid --benchmark_out=fluid.json --benchmark_out_format=json
//
// The inlet is the study's verification case: 16 m/s into a hole of 25 mm diameter, Q = v pi d t, in the
// cells within 12.5 mm of the centre; the slab's four edges are drained (p = 0). The argument is the
// particle count (see slab.hpp); the grid keeps cells of the study's size.
#include "breccia/breccia.hpp"
#include "slab.hpp"

#include <benchmark/benchmark.h>

#include <chrono>
#include <cmath>

using namespace breccia;

namespace {

using DrySim = Simulation<contact::HertzMindlin, bond::TimoshenkoBeam>;
using WetSim = Simulation<contact::HertzMindlin, bond::TimoshenkoBeam, drag::Gidaspow, integrate::SymplecticEuler,
                          fluid::Grid>;

fluid::Grid slab_grid(std::size_t count) {
  const double side = bench::slab_side(count);
  fluid::GridParameters g;
  g.lower = Vec3::Zero();
  g.upper = Vec3(side, side, bench::thickness);
  const int n = std::max(1, static_cast<int>(std::lround(side / (0.3 / 45.0))));
  g.cells = {n, n, 1};
  g.coupling_interval = 10;
  for (const fluid::Face f : {fluid::Face::x_minus, fluid::Face::x_plus, fluid::Face::y_minus, fluid::Face::y_plus}) {
    g.faces[static_cast<std::size_t>(f)] = {fluid::FaceCondition::fixed_pressure, 0.0};
  }
  fluid::Grid grid(g);
  const Vec3 centre(0.5 * side, 0.5 * side, 0.5 * bench::thickness);
  auto hole = grid.cells_where([&](const Vec3& c) { return (c - centre).head<2>().norm() <= 0.0125; });
  if (hole.empty()) {
    hole.push_back(grid.cell_of(centre));
  }
  const double rate = 16.0 * pi * 0.025 * bench::thickness;
  grid.set_inlet(hole, [rate](double) { return rate; });
  return grid;
}

// One solve, after 5 solves from rest (the slips, and so the Picard passes, are those of a running case).
void BM_FluidSolve(benchmark::State& state) {
  const auto count = static_cast<std::size_t>(state.range(0));
  DrySim sim = bench::bonded_slab<DrySim>(count);
  ParticleStore particles = sim.particles();
  fluid::Grid grid = slab_grid(count);
  const double dt = 10 * sim.timestep();
  double time = 0.0;
  for (int s = 0; s < 6; ++s) {
    grid.solve_now(particles, drag::Gidaspow{}, time);
    time += dt;
  }
  for (auto _ : state) {
    grid.solve_now(particles, drag::Gidaspow{}, time);
    time += dt;
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(count));
  state.counters["cells"] = static_cast<double>(grid.cell_count());
  state.counters["picard_passes"] = grid.history().back().picard_iterations;
  state.counters["inlet_pressure_MPa"] = grid.history().back().inlet_pressure / 1e6;
}

// One solve in a running case: the dry slab runs 10 steps between solves (not timed), so that the
// particles move as they do in a run and Picard takes the passes it takes there. The counter
// dry_10_steps_ms is those 10 steps, timed in the same process: the coupling's share of a run with
// a solve every 10 steps is (solve + 10 apply) / dry_10_steps.
void BM_FluidSolveRunning(benchmark::State& state) {
  const auto count = static_cast<std::size_t>(state.range(0));
  DrySim sim = bench::bonded_slab<DrySim>(count);
  fluid::Grid grid = slab_grid(count);
  ParticleStore particles = sim.particles();
  const double dt = 10 * sim.timestep();
  double time = 0.0, dry_seconds = 0.0, passes = 0.0;
  for (int s = 0; s < 6; ++s) {
    grid.solve_now(particles, drag::Gidaspow{}, time);
    time += dt;
  }
  for (auto _ : state) {
    state.PauseTiming();
    const auto start = std::chrono::steady_clock::now();
    sim.run(10);
    dry_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    particles = sim.particles();
    state.ResumeTiming();
    grid.solve_now(particles, drag::Gidaspow{}, time);
    time += dt;
    passes += grid.history().back().picard_iterations;
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(count));
  state.counters["picard_passes"] = passes / static_cast<double>(state.iterations());
  state.counters["dry_10_steps_ms"] = 1e3 * dry_seconds / static_cast<double>(state.iterations());
}

// The held forces added to the particles, as in every DEM step between solves.
void BM_FluidApply(benchmark::State& state) {
  const auto count = static_cast<std::size_t>(state.range(0));
  DrySim sim = bench::bonded_slab<DrySim>(count);
  ParticleStore particles = sim.particles();
  fluid::Grid grid = slab_grid(count);
  grid.solve_now(particles, drag::Gidaspow{}, 0.0);
  grid.solve_now(particles, drag::Gidaspow{}, 1e-6);
  for (auto _ : state) {
    grid.couple(particles, drag::Gidaspow{}, 1e-6, 1e-7, false);
    benchmark::DoNotOptimize(particles.force().data());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(count));
}

// Ten full steps of the bonded slab, dry.
void BM_SlabTenStepsDry(benchmark::State& state) {
  DrySim sim = bench::bonded_slab<DrySim>(static_cast<std::size_t>(state.range(0)));
  for (auto _ : state) {
    sim.run(10);
  }
  state.SetItemsProcessed(state.iterations() * 10 * static_cast<std::int64_t>(sim.particles().size()));
}

// Ten full steps of the same slab with the fluid grid coupled every 10 steps (one solve each time),
// after 60 steps.
void BM_SlabTenStepsWithFluid(benchmark::State& state) {
  const auto count = static_cast<std::size_t>(state.range(0));
  WetSim sim = bench::bonded_slab<WetSim>(count, drag::Gidaspow{}, integrate::SymplecticEuler{}, slab_grid(count));
  sim.run(60);  // the first solves from rest take more Picard passes; time those of a running case
  for (auto _ : state) {
    sim.run(10);
  }
  state.SetItemsProcessed(state.iterations() * 10 * static_cast<std::int64_t>(sim.particles().size()));
  state.counters["solves"] = static_cast<double>(sim.fluid().solves());
  state.counters["picard_passes"] = sim.fluid().history().back().picard_iterations;
}

}  // namespace

BENCHMARK(BM_FluidSolve)->Arg(2000)->Arg(42162)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_FluidSolveRunning)->Arg(2000)->Arg(42162)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_FluidApply)->Arg(2000)->Arg(42162)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_SlabTenStepsDry)->Arg(2000)->Arg(42162)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SlabTenStepsWithFluid)->Arg(2000)->Arg(42162)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
