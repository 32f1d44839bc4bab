// The fluid grid and the drag laws against closed forms: the drag laws themselves, deposition that
// conserves particle volume, Ergun's pressure drop through a packed bed, terminal settling (Stokes and
// Schiller-Naumann), steady radial flow p ~ ln(R/r), 1-D compressible pressure diffusion (erfc), the
// mass balance over 10^4 solves with moving particles, and action = reaction.
#include "breccia/breccia.hpp"
#include "breccia/specimen/packing.hpp"

#include "approx.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

using namespace breccia;

namespace {

constexpr double water_density = 1000.0;
constexpr double water_viscosity = 1e-3;

MaterialTable one_material(double density = 2500.0, double youngs = 1e9) {
  MaterialTable table;
  table.add({.name = "grain", .youngs_modulus = youngs, .poisson_ratio = 0.25, .density = density});
  return table;
}

double sphere_volume(double r) { return 4.0 / 3.0 * pi * r * r * r; }

// Ergun's pressure gradient for superficial velocity u through a bed of porosity eps, grains of diameter d.
double ergun_gradient(double u, double eps, double d, double rho = water_density, double mu = water_viscosity) {
  return 150.0 * mu * (1 - eps) * (1 - eps) * u / (eps * eps * eps * d * d) +
         1.75 * rho * (1 - eps) * u * u / (eps * eps * eps * d);
}

// A lattice of equal spheres filling a box, `per_cell` spheres along each axis of every grid cell, each
// sphere wholly inside its cell: every cell then holds exactly the same solid volume.
ParticleStore lattice(const fluid::GridParameters& g, std::array<int, 3> per_cell, double radius,
                      const MaterialTable& table) {
  ParticleStore store;
  const Vec3 h = (g.upper - g.lower).cwiseQuotient(Vec3(g.cells[0], g.cells[1], g.cells[2]));
  const Vec3 step = h.cwiseQuotient(Vec3(per_cell[0], per_cell[1], per_cell[2]));
  const std::array<int, 3> total{g.cells[0] * per_cell[0], g.cells[1] * per_cell[1], g.cells[2] * per_cell[2]};
  for (int k = 0; k < total[2]; ++k) {
    for (int j = 0; j < total[1]; ++j) {
      for (int i = 0; i < total[0]; ++i) {
        const Vec3 x = g.lower + Vec3((i + 0.5) * step.x(), (j + 0.5) * step.y(), (k + 0.5) * step.z());
        store.add({.position = x, .radius = radius, .motion = Motion::fixed}, table);
      }
    }
  }
  return store;
}

// alpha_l of a cell of volume `cell` holding 16 lattice spheres, and the mobility alpha_l^2 / (K + R) of
// that uniform medium from Ergun's law at zero slip (K = alpha_s beta) and R = mu alpha_l / k_open.
std::pair<double, double> lattice_mobility(double radius, double cell, double mu, double open_permeability) {
  const double alpha = 1.0 - 16.0 * sphere_volume(radius) / cell;
  const double k = (1 - alpha) * 150.0 * (1 - alpha) * mu / (alpha * 4 * radius * radius);
  return {alpha, alpha * alpha / (k + alpha * mu / open_permeability)};
}

}  // namespace

TEST_CASE("drag laws: Stokes limit, the 0.44 cap, Ergun, Gidaspow's switch and blend") {
  const double d = 1e-3;
  DragInput in{.fluid_fraction = 1.0, .diameter = d, .slip_speed = 0.0, .fluid_density = water_density,
               .fluid_viscosity = water_viscosity};
  // Stokes: beta = 18 mu / d^2 at zero slip and alpha_l = 1
  CHECK(drag::WenYu{}.coefficient(in) == doctest::Approx(18.0 * water_viscosity / (d * d)).epsilon(1e-14));
  // Schiller-Naumann at Re = 100
  in.slip_speed = 0.1;
  const double re = 100.0;
  const double cd = 24.0 / re * (1.0 + 0.15 * std::pow(re, 0.687));
  CHECK(drag::WenYu{}.coefficient(in) == doctest::Approx(0.75 * cd * water_density * 0.1 / d).epsilon(1e-13));
  // above alpha_l Re = 1000: C_D = 0.44
  in.slip_speed = 2.0;
  CHECK(drag::WenYu{}.coefficient(in) == doctest::Approx(0.75 * 0.44 * water_density * 2.0 / d).epsilon(1e-13));
  // the alpha_l^-2.65 factor and the alpha_l inside Re
  in.fluid_fraction = 0.9;
  in.slip_speed = 0.1;
  const double re_a = 0.9 * re;
  const double cd_a = 24.0 / re_a * (1.0 + 0.15 * std::pow(re_a, 0.687));
  const double wen_yu = 0.75 * cd_a * 0.9 * water_density * 0.1 / d * std::pow(0.9, -2.65);
  CHECK(drag::WenYu{}.coefficient(in) == doctest::Approx(wen_yu).epsilon(1e-13));
  CHECK(drag::Gidaspow{}.coefficient(in) == doctest::Approx(wen_yu).epsilon(1e-15));
  // Ergun: per unit particle volume, K/alpha_s
  in.fluid_fraction = 0.4;
  const double ergun = 150.0 * 0.6 * water_viscosity / (0.4 * d * d) + 1.75 * water_density * 0.1 / d;
  CHECK(drag::Ergun{}.coefficient(in) == doctest::Approx(ergun).epsilon(1e-14));
  CHECK(drag::Gidaspow{}.coefficient(in) == doctest::Approx(ergun).epsilon(1e-15));
  // the switch at 0.8 (Ergun at and below), the blend halfway there and continuous
  in.fluid_fraction = 0.8;
  const double e8 = drag::Ergun{}.coefficient(in), w8 = drag::WenYu{}.coefficient(in);
  CHECK(drag::Gidaspow{}.coefficient(in) == e8);
  CHECK(drag::Gidaspow{.blend = true}.coefficient(in) == doctest::Approx(0.5 * (e8 + w8)).epsilon(1e-14));
  in.fluid_fraction = 0.8 + 1e-9;
  const double above = drag::Gidaspow{.blend = true}.coefficient(in);
  in.fluid_fraction = 0.8 - 1e-9;
  const double below = drag::Gidaspow{.blend = true}.coefficient(in);
  CHECK(std::abs(above - below) < 1e-5 * e8);
  // far from 0.8 the blend is its branch within 1 %
  in.fluid_fraction = 0.4;
  CHECK(drag::Gidaspow{.blend = true}.coefficient(in) == doctest::Approx(ergun).epsilon(0.01));
}

TEST_CASE("deposition conserves the particles' volume to round-off, for particles crossing cell faces") {
  fluid::GridParameters g;
  g.lower = Vec3(0, 0, 0);
  g.upper = Vec3(0.05, 0.04, 0.03);
  g.cells = {5, 4, 3};
  const MaterialTable table = one_material();
  ParticleStore store;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  double total = 0.0;
  for (int p = 0; p < 400; ++p) {
    // centres anywhere in the box (spheres poke out of it at its faces), radii up to the cell size
    const Vec3 x(0.05 * u(rng), 0.04 * u(rng), 0.03 * u(rng));
    const double r = 0.5e-3 + 9.5e-3 * u(rng);
    store.add({.position = x, .radius = r, .motion = Motion::prescribed}, table);
    total += sphere_volume(r);
  }
  for (const int passes : {0, 2}) {
    g.smoothing_passes = passes;
    fluid::Grid grid(g);
    grid.couple(store, drag::Gidaspow{}, 0.0, 1e-6, false);
    double deposited = 0.0;
    for (const double v : grid.solid_volume()) {
      deposited += v;
    }
    std::printf("deposit (%d smoothing passes): sum %.17g m^3, particles %.17g m^3, relative difference %.2e\n",
                passes, deposited, total, std::abs(deposited - total) / total);
    CHECK(std::abs(deposited - total) <= 1e-12 * total);
  }
  // one sphere moved through a face: the volume changes sides continuously and is always all there
  fluid::GridParameters one = g;
  one.smoothing_passes = 0;
  ParticleStore single;
  single.add({.position = Vec3(0.0095, 0.025, 0.015), .radius = 3e-3, .motion = Motion::prescribed}, table);
  double previous_left = -1.0;
  double largest_jump = 0.0;
  for (int s = 0; s <= 100; ++s) {
    single.position()[0].x() = 0.0095 - 0.004 + 0.008 * s / 100.0;
    fluid::Grid grid(one);
    grid.couple(single, drag::Gidaspow{}, 0.0, 1e-6, false);
    const double left = grid.solid_volume()[grid.index(0, 2, 1)];
    const double right = grid.solid_volume()[grid.index(1, 2, 1)];
    CHECK(std::abs(left + right - sphere_volume(3e-3)) <= 1e-12 * sphere_volume(3e-3));
    if (previous_left >= 0.0) {
      largest_jump = std::max(largest_jump, std::abs(left - previous_left));
    }
    previous_left = left;
  }
  // the exact slab fraction moves at most (3/4)(dx/r) of the volume for a step dx
  CHECK(largest_jump <= 0.75 * (0.008 / 100.0) / 3e-3 * sphere_volume(3e-3) * 1.0001);
}

TEST_CASE("Ergun: pressure drop through a fixed packed bed at three superficial velocities") {
  // a random packing of 1 mm spheres at porosity 0.45 in a 10 x 10 x 40 mm column, one cell across
  specimen::PackingParameters pp;
  pp.min_radius = pp.max_radius = 0.5e-3;
  pp.porosity = 0.45;
  pp.seed = 3;
  const specimen::Packing packing = specimen::pack(specimen::Box(Vec3::Zero(), Vec3(0.01, 0.01, 0.04)), pp);
  const MaterialTable table = one_material();
  ParticleStore bed;
  for (const auto& s : packing.spheres) {
    bed.add({.position = s.centre, .radius = s.radius, .motion = Motion::fixed}, table);
  }
  fluid::GridParameters g;
  g.lower = Vec3::Zero();
  g.upper = Vec3(0.01, 0.01, 0.04);
  g.cells = {1, 1, 10};
  g.steady = true;
  g.faces[static_cast<std::size_t>(fluid::Face::z_plus)] = {fluid::FaceCondition::fixed_pressure, 0.0};
  const double area = 1e-4;
  for (const double u : {1e-3, 1e-2, 1e-1}) {
    fluid::Grid grid(g);
    grid.set_inlet({0}, [=](double) { return u * area; });
    grid.solve_now(bed, drag::Gidaspow{}, 0.0);  // initialises
    grid.solve_now(bed, drag::Gidaspow{}, 1.0);
    // between the centres of cells 2 and 7 (away from the ends, where the packing loosens at the walls)
    const double dz = 5 * 0.004;
    const double measured = (grid.pressure()[2] - grid.pressure()[7]) / dz;
    double eps = 0.0;
    for (int c = 2; c <= 7; ++c) {
      eps += (c == 2 || c == 7 ? 0.5 : 1.0) * grid.fluid_fraction()[static_cast<std::size_t>(c)] / 5.0;
    }
    const double expected = ergun_gradient(u, eps, 1e-3);
    // the force on the bed equals the pressure drop times the area (momentum balance of the mixture)
    double cells_force = 0.0;
    for (std::size_t c = 0; c < grid.cell_count(); ++c) {
      cells_force -= grid.cell_volume() * grid.pressure_gradient()[c].z();
    }
    std::printf("Ergun, U = %g m/s, eps = %.4f: -dp/dz %.6g Pa/m against %.6g (%+.2f %%); force on the bed %.6g N, "
                "-sum V grad p %.6g N; %d Picard passes\n",
                u, eps, measured, expected, 100.0 * (measured / expected - 1.0), grid.particle_force_sum().z(),
                cells_force, grid.history().back().picard_iterations);
    CHECK(measured == doctest::Approx(expected).epsilon(0.02));
    CHECK(grid.particle_force_sum().z() == testing::Relative(cells_force).epsilon(0.02));
  }
}

namespace {

using SettlingSim = Simulation<contact::None, bond::None, drag::Gidaspow, integrate::SymplecticEuler, fluid::Grid>;

// Terminal velocity of one sphere falling in a closed box of still liquid.
double settle(double d, double rho_p, double rho_f, double mu, double duration, double dt) {
  fluid::GridParameters g;
  g.lower = Vec3(0, 0, 0);
  g.upper = Vec3(0.12, 0.12, 0.4);
  g.cells = {3, 3, 10};
  g.fluid = {.density = rho_f, .viscosity = mu, .bulk_modulus = 2.2e9};
  g.gravity = Vec3(0, 0, -9.81);
  g.coupling_interval = 10;
  MaterialTable table = one_material(rho_p, 1e6);  // soft: no contacts here, and the Rayleigh step is long
  SettlingSim sim(table, {}, {}, drag::Gidaspow{}, integrate::SymplecticEuler{}, fluid::Grid(g));
  sim.set_gravity(Vec3(0, 0, -9.81));
  sim.add_particle({.position = Vec3(0.06, 0.06, 0.35), .radius = 0.5 * d});
  sim.set_timestep(dt);
  sim.run(static_cast<std::uint64_t>(duration / dt));
  return -sim.particles().velocity()[0].z();
}

// v such that (rho_p - rho_f) g = beta(v) v with Wen-Yu at alpha_l = 1, by bisection.
double schiller_naumann_terminal(double d, double rho_p, double rho_f, double mu) {
  double lo = 0.0, hi = 10.0;
  for (int it = 0; it < 200; ++it) {
    const double v = 0.5 * (lo + hi);
    const double re = rho_f * d * v / mu;
    const double cd = 24.0 / re * (1.0 + 0.15 * std::pow(re, 0.687));
    const double drag = 0.75 * cd * rho_f * v * v / d;
    (drag > (rho_p - rho_f) * 9.81 ? hi : lo) = v;
  }
  return 0.5 * (lo + hi);
}

}  // namespace

TEST_CASE("terminal settling velocity of one sphere: Stokes and Schiller-Naumann regimes") {
  {
    // 1 mm sphere, rho 2500, in a liquid of 1 Pa s: Re ~ 1e-3
    const double d = 1e-3, mu = 1.0;
    const double stokes = (2500.0 - 1000.0) * 9.81 * d * d / (18.0 * mu);
    const double tau = 2500.0 * d * d / (18.0 * mu);
    const double v = settle(d, 2500.0, 1000.0, mu, 12.0 * tau, tau / 100.0);
    std::printf("settling, Stokes regime (Re %.1e): %.6g m/s against %.6g (%+.2f %%)\n", 1000.0 * d * stokes / mu, v,
                stokes, 100.0 * (v / stokes - 1.0));
    CHECK(v == testing::Relative(stokes).epsilon(0.03));
  }
  {
    // 0.3 mm sphere in water: Re ~ 12
    const double d = 0.3e-3;
    const double expected = schiller_naumann_terminal(d, 2500.0, 1000.0, water_viscosity);
    const double v = settle(d, 2500.0, 1000.0, water_viscosity, 0.05, 2e-6);
    std::printf("settling, Schiller-Naumann regime (Re %.1f): %.6g m/s against %.6g (%+.2f %%)\n",
                1000.0 * d * expected / water_viscosity, v, expected, 100.0 * (v / expected - 1.0));
    CHECK(v == testing::Relative(expected).epsilon(0.03));
  }
}

TEST_CASE("steady radial flow from a hole in a uniform porous slab: p(r) = Q ln(R/r) / (2 pi t lambda)") {
  fluid::GridParameters g;
  const int n = 41;
  const double h = 5e-3, t = 0.01;
  g.lower = Vec3(-0.5 * n * h, -0.5 * n * h, 0.0);
  g.upper = Vec3(0.5 * n * h, 0.5 * n * h, t);
  g.cells = {n, n, 1};
  g.steady = true;
  const MaterialTable table = one_material();
  const double radius = 1e-3;
  ParticleStore slab = lattice(g, {2, 2, 4}, radius, table);
  fluid::Grid grid(g);
  const double outer = 0.09;
  grid.fix_pressure(grid.cells_where([&](const Vec3& c) { return std::hypot(c.x(), c.y()) > outer; }), 0.0);
  const double q = 1e-9;  // slow: Darcy's regime, the Forchheimer term below 1e-4 of it
  grid.set_inlet({grid.cell_of(Vec3(0, 0, 0.5 * t))}, [=](double) { return q; });
  grid.solve_now(slab, drag::Gidaspow{}, 0.0);
  grid.solve_now(slab, drag::Gidaspow{}, 1.0);
  // the mobility alpha_l^2 / (K + R) of the uniform medium, from Ergun's law at zero slip
  const auto [alpha, lambda] = lattice_mobility(radius, h * h * t, water_viscosity, grid.open_permeability());
  const double slope = q / (2.0 * pi * t * lambda);
  CHECK(grid.fluid_fraction()[0] == doctest::Approx(alpha).epsilon(1e-12));
  // fit p = a - s ln r over the cells between 3 h and 0.7 R
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  int count = 0;
  std::vector<std::pair<double, double>> points;
  for (std::size_t c = 0; c < grid.cell_count(); ++c) {
    const Vec3 x = grid.centre(c);
    const double r = std::hypot(x.x(), x.y());
    if (r >= 3 * h && r <= 0.7 * outer) {
      const double l = std::log(r);
      sx += l, sy += grid.pressure()[c], sxx += l * l, sxy += l * grid.pressure()[c];
      ++count;
      points.emplace_back(r, grid.pressure()[c]);
    }
  }
  const double fitted = -(count * sxy - sx * sy) / (count * sxx - sx * sx);
  const double intercept = (sy + fitted * sx) / count;
  double worst = 0.0;
  double range = 0.0;
  for (const auto& [r, p] : points) {
    range = std::max(range, p);
    worst = std::max(worst, std::abs(p - (intercept - fitted * std::log(r))));
  }
  std::printf("radial flow: slope of p against ln r %.6g Pa against Q/(2 pi t lambda) = %.6g (%+.2f %%); "
              "largest deviation from the fitted log %.2f %% of the pressure at 3h (%d cells)\n",
              fitted, slope, 100.0 * (fitted / slope - 1.0), 100.0 * worst / range, count);
  CHECK(fitted == doctest::Approx(slope).epsilon(0.02));
  CHECK(worst <= 0.02 * range);
}

TEST_CASE("1-D compressible pressure diffusion: p = p0 erfc(x / (2 sqrt(D t)))") {
  // a viscous liquid and a small step p0, so that the flow stays in Darcy's regime (Forchheimer's term
  // below 1e-4 of it) and the equation is linear: (alpha_l / K_f) dp/dt = lambda d2p/dx2
  const double mu = 1.0, p0 = 100.0;
  fluid::GridParameters g;
  const int n = 120;
  const double h = 5e-3;
  g.lower = Vec3::Zero();
  g.upper = Vec3(n * h, h, 0.01);
  g.cells = {n, 1, 1};
  g.fluid.viscosity = mu;
  g.faces[static_cast<std::size_t>(fluid::Face::x_minus)] = {fluid::FaceCondition::fixed_pressure, p0};
  const MaterialTable table = one_material();
  const double radius = 1e-3;
  ParticleStore column = lattice(g, {2, 2, 4}, radius, table);
  fluid::Grid grid(g);
  const auto [alpha, lambda] = lattice_mobility(radius, h * h * 0.01, mu, grid.open_permeability());
  const double diffusivity = lambda * 2.2e9 / alpha;
  const double end = 0.15 * 0.15 / (4.0 * diffusivity);  // 2 sqrt(D t) = 0.15 m
  const int steps = 2000;
  grid.solve_now(column, drag::Gidaspow{}, 0.0);
  for (int s = 1; s <= steps; ++s) {
    grid.solve_now(column, drag::Gidaspow{}, end * s / steps);
  }
  double worst = 0.0;
  for (int i = 0; i < n; ++i) {
    const double x = (i + 0.5) * h;
    const double exact = p0 * std::erfc(x / (2.0 * std::sqrt(diffusivity * end)));
    worst = std::max(worst, std::abs(grid.pressure()[static_cast<std::size_t>(i)] - exact));
  }
  std::printf("pressure diffusion: D = %.4g m^2/s, t = %.4g s in %d steps, largest difference from erfc %.3f %% of p0\n",
              diffusivity, end, steps, 100.0 * worst / p0);
  CHECK(worst <= 0.02 * p0);
}

TEST_CASE("mass balance: injected = stored + outflow over 10^4 solves, with particles moving through cells") {
  fluid::GridParameters g;
  g.lower = Vec3::Zero();
  g.upper = Vec3(0.04, 0.04, 0.01);
  g.cells = {8, 8, 1};
  g.coupling_interval = 1;
  g.faces[static_cast<std::size_t>(fluid::Face::x_plus)] = {fluid::FaceCondition::fixed_pressure, 0.0};
  const MaterialTable table = one_material();
  ParticleStore store;
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Vec3> home;
  std::vector<double> phase;
  for (int p = 0; p < 300; ++p) {
    const Vec3 x(0.04 * u(rng), 0.04 * u(rng), 0.002 + 0.006 * u(rng));
    home.push_back(x);
    phase.push_back(2 * pi * u(rng));
    store.add({.position = x, .radius = 0.6e-3 + 1.2e-3 * u(rng), .motion = Motion::prescribed}, table);
  }
  fluid::Grid grid(g);
  grid.fix_pressure({grid.index(7, 7, 0)}, 0.0);
  const double dt = 1e-6;
  grid.set_inlet({grid.index(1, 3, 0)}, [](double time) { return 2e-6 * (1.0 + 0.5 * std::sin(2e3 * time)); });
  const auto move = [&](double time) {
    for (std::size_t p = 0; p < store.size(); ++p) {
      const double w = 3e3;
      const Vec3 offset = 4e-3 * Vec3(std::sin(w * time + phase[p]), std::cos(1.3 * w * time + phase[p]), 0.0);
      store.position()[p] = (home[p] + offset).cwiseMax(Vec3::Zero()).cwiseMin(Vec3(0.04, 0.04, 0.01));
      store.velocity()[p] = 4e-3 * w * Vec3(std::cos(w * time + phase[p]), -1.3 * std::sin(1.3 * w * time + phase[p]), 0.0);
    }
  };
  move(0.0);
  grid.solve_now(store, drag::Gidaspow{}, 0.0);
  double stored = 0.0;  // recomputed here from the fields the grid exposes
  std::vector<double> p_old(grid.pressure().begin(), grid.pressure().end());
  std::vector<double> a_old(grid.fluid_fraction().begin(), grid.fluid_fraction().end());
  const int solves = 10000;
  for (int s = 1; s <= solves; ++s) {
    const double time = s * dt;
    move(time);
    grid.solve_now(store, drag::Gidaspow{}, time);
    for (std::size_t c = 0; c < grid.cell_count(); ++c) {
      if (grid.fixed_cells()[c] == 0) {
        const double a = grid.fluid_fraction()[c];
        stored += grid.cell_volume() * (a / 2.2e9 * (grid.pressure()[c] - p_old[c]) + a - a_old[c]);
      }
      p_old[c] = grid.pressure()[c];
      a_old[c] = grid.fluid_fraction()[c];
    }
  }
  const fluid::CouplingRecord& last = grid.history().back();
  const double imbalance = last.injected - stored - last.drained;
  std::printf("mass balance over %d solves: injected %.12g m^3, stored %.12g m^3 (grid's own %.12g), drained %.12g m^3, "
              "imbalance %.2e of injected\n",
              solves, last.injected, stored, last.stored, last.drained, std::abs(imbalance) / last.injected);
  CHECK(grid.solves() == static_cast<std::size_t>(solves));
  CHECK(std::abs(imbalance) <= 1e-9 * last.injected);
  CHECK(std::abs(stored - last.stored) <= 1e-9 * last.injected);
}

TEST_CASE("action and reaction: the fluid's forces on the particles and the particles' on the fluid cancel") {
  fluid::GridParameters g;
  g.lower = Vec3::Zero();
  g.upper = Vec3(0.03, 0.03, 0.03);
  g.cells = {4, 4, 4};
  g.gravity = Vec3(0, 0, -9.81);
  g.faces[static_cast<std::size_t>(fluid::Face::z_plus)] = {fluid::FaceCondition::fixed_pressure, 0.0};
  const MaterialTable table = one_material();
  ParticleStore store;
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int p = 0; p < 500; ++p) {
    store.add({.position = Vec3(0.03 * u(rng), 0.03 * u(rng), 0.03 * u(rng)), .radius = 0.5e-3 + 1.5e-3 * u(rng),
               .velocity = Vec3(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5), .motion = Motion::prescribed},
              table);
  }
  fluid::Grid grid(g);
  grid.set_inlet({grid.index(1, 2, 0)}, [](double) { return 1e-5; });
  grid.solve_now(store, drag::Gidaspow{}, 0.0);
  for (auto& f : store.force()) {
    f.setZero();
  }
  grid.solve_now(store, drag::Gidaspow{}, 1e-4);
  Vec3 applied = Vec3::Zero();
  double scale = 0.0;
  for (const Vec3& f : store.force()) {
    applied += f;
    scale += f.norm();
  }
  Vec3 exchange = Vec3::Zero();
  for (const Vec3& e : grid.momentum_exchange()) {
    exchange += e;
  }
  std::printf("action and reaction: particles %.9g %.9g %.9g N, fluid %.9g %.9g %.9g N, |sum| %.2e of sum |F|\n",
              applied.x(), applied.y(), applied.z(), exchange.x(), exchange.y(), exchange.z(),
              (applied + exchange).norm() / scale);
  CHECK((applied - grid.particle_force_sum()).norm() <= 1e-13 * scale);
  CHECK((applied + exchange).norm() <= 1e-13 * scale);
  CHECK(scale > 0.0);
}

TEST_CASE("each particle's fluid quantities through the API are the forces the grid applied to it") {
  fluid::GridParameters g;
  g.lower = Vec3::Zero();
  g.upper = Vec3(0.03, 0.03, 0.03);
  g.cells = {4, 4, 4};
  g.gravity = Vec3(0, 0, -9.81);
  g.faces[static_cast<std::size_t>(fluid::Face::z_plus)] = {fluid::FaceCondition::fixed_pressure, 0.0};
  const MaterialTable table = one_material();
  ParticleStore store;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int p = 0; p < 300; ++p) {
    store.add({.position = Vec3(0.036 * u(rng) - 0.003, 0.03 * u(rng), 0.03 * u(rng)), .radius = 0.5e-3 + 1.5e-3 * u(rng),
               .velocity = Vec3(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5), .motion = Motion::prescribed},
              table);
  }
  fluid::Grid grid(g);
  CHECK_THROWS_WITH_AS((void)grid.particle_fluid(store), doctest::Contains("has not placed these 300 particles"),
                       InputError);
  grid.set_inlet({grid.index(1, 2, 0)}, [](double) { return 1e-5; });
  grid.solve_now(store, drag::Gidaspow{}, 0.0);
  for (auto& f : store.force()) {
    f.setZero();
  }
  grid.solve_now(store, drag::Gidaspow{}, 1e-4);
  const auto fluid = grid.particle_fluid(store);
  REQUIRE(fluid.size() == store.size());
  std::size_t outside = 0;
  double drag = 0.0;
  for (std::size_t p = 0; p < store.size(); ++p) {
    const auto& f = fluid[p];
    CHECK(f.force() == store.force()[p]);  // to the bit: the same sums
    if (!f.coupled) {
      ++outside;
      CHECK(f.force() == Vec3::Zero());
      continue;
    }
    CHECK(f.slip == f.liquid_velocity - store.velocity()[p]);
    CHECK(f.fluid_fraction > 0.0);
    CHECK(f.fluid_fraction < 1.0);
    CHECK(f.drag.dot(f.slip) >= 0.0);  // drag pulls a particle towards the liquid's velocity
    drag += f.drag.norm();
  }
  std::printf("particle_fluid: %zu of %zu particles outside the grid; the drag on the others sums to %.4g N\n",
              outside, store.size(), drag);
  CHECK(outside == grid.uncoupled_particles());
  CHECK(outside > 0);
  CHECK(drag > 0.0);
  io::UnstructuredGrid vertices = io::particle_grid(store);
  io::add_particle_fluid(vertices, grid, store);
  std::ostringstream xml;
  vertices.write(xml);
  for (const char* name : {"fluid_fraction", "liquid_velocity_m_s", "slip_m_s", "drag_N", "seepage_N", "fluid_force_N", "coupled"}) {
    CHECK(xml.str().find("Name=\"" + std::string(name) + "\"") != std::string::npos);
  }
  io::UnstructuredGrid wrong;
  CHECK_THROWS_WITH_AS(io::add_particle_fluid(wrong, grid, store), doctest::Contains("0 points for 300 particles"),
                       InputError);
}

TEST_CASE("fluid grid: bad input is named") {
  fluid::GridParameters g;
  g.cells = {0, 1, 1};
  CHECK_THROWS_WITH_AS(fluid::Grid{g}, doctest::Contains("GridParameters.cells.x"), InputError);
  g = {};
  g.upper = Vec3(1, -1, 1);
  CHECK_THROWS_WITH_AS(fluid::Grid{g}, doctest::Contains("GridParameters.upper.y"), InputError);
  g = {};
  g.fluid.bulk_modulus = 0;
  CHECK_THROWS_WITH_AS(fluid::Grid{g}, doctest::Contains("GridParameters.fluid.bulk_modulus"), InputError);
  g = {};
  g.coupling_interval = 0;
  CHECK_THROWS_WITH_AS(fluid::Grid{g}, doctest::Contains("GridParameters.coupling_interval"), InputError);
  g = {};
  g.min_fluid_fraction = 1.0;
  CHECK_THROWS_WITH_AS(fluid::Grid{g}, doctest::Contains("GridParameters.min_fluid_fraction"), InputError);
  fluid::Grid grid(fluid::GridParameters{});
  CHECK_THROWS_WITH_AS(grid.set_inlet({5}, [](double) { return 1.0; }), doctest::Contains("cell 5"), InputError);
  grid.fix_pressure({0}, 0.0);
  CHECK_THROWS_WITH_AS(grid.set_inlet({0}, [](double) { return 1.0; }), doctest::Contains("fixed pressure"),
                       InputError);
  // a particle larger than the cells
  fluid::GridParameters small;
  small.cells = {10, 10, 10};
  fluid::Grid fine(small);
  ParticleStore store;
  store.add({.position = Vec3(0.5, 0.5, 0.5), .radius = 0.2}, one_material());
  CHECK_THROWS_WITH_AS(fine.couple(store, drag::Gidaspow{}, 0.0, 1e-6, false), doctest::Contains("spans more than"),
                       InputError);
  // a steady solve with nothing fixed
  fluid::GridParameters closed;
  closed.steady = true;
  fluid::Grid singular(closed);
  ParticleStore none;
  singular.solve_now(none, drag::Gidaspow{}, 0.0);
  CHECK_THROWS_WITH_AS(singular.solve_now(none, drag::Gidaspow{}, 1.0), doctest::Contains("GridParameters.steady"),
                       InputError);
}

namespace {

// A fluid model with a defect: the grid, and a force along each particle's velocity that nothing pays
// for (F = c v), as a drag taken at the wrong speed would be. Its energy books are the grid's.
struct EnergyCreatingGrid : fluid::Grid {
  using fluid::Grid::Grid;
  double c = 0.0;  // N s/m
  template <class Drag>
  void couple(ParticleStore& particles, const Drag& drag, double time, double dt, bool advance) {
    fluid::Grid::couple(particles, drag, time, dt, advance);
    for (std::size_t p = 0; p < particles.size(); ++p) {
      particles.force()[p] += c * particles.velocity()[p];
    }
  }
};

template <class Fluid>
using PumpedSim = Simulation<contact::None, bond::None, drag::Gidaspow, integrate::SymplecticEuler, Fluid>;

// 40 grains of 1 mm in a column of liquid fed from its floor at 2e-6 m^3/s and open at its top.
template <class Fluid>
PumpedSim<Fluid> pumped_column(Fluid grid) {
  grid.set_inlet(std::vector<std::size_t>{0}, [](double) { return 2e-6; });
  PumpedSim<Fluid> sim(one_material(), {}, {}, drag::Gidaspow{}, integrate::SymplecticEuler{}, std::move(grid));
  std::mt19937 random(7);
  std::uniform_real_distribution<double> at(0.0025, 0.0075);
  for (int k = 0; k < 40; ++k) {
    sim.add_particle({.position = Vec3(at(random), at(random), 0.002 + 0.0005 * k), .radius = 5e-4});
  }
  sim.set_timestep(2e-6);
  return sim;
}

fluid::GridParameters column_parameters() {
  fluid::GridParameters g;
  g.lower = Vec3(0, 0, 0);
  g.upper = Vec3(0.01, 0.01, 0.04);
  g.cells = {1, 1, 8};
  g.faces[static_cast<std::size_t>(fluid::Face::z_plus)] = {fluid::FaceCondition::fixed_pressure, 0.0};
  return g;
}

}  // namespace

TEST_CASE("the energy check books the liquid's work: a pumped column passes, a fluid force that creates energy stops") {
  // Sound: the inflow drags the grains up the column; all their kinetic energy comes from the inlet's work.
  auto sound = pumped_column(fluid::Grid(column_parameters()));
  sound.set_energy_check({.interval = 50, .factor = 1.01});
  sound.run(20000);
  const double kinetic = sound.energies().kinetic();
  const double supplied = sound.fluid().supplied_work();
  std::printf("pumped column: after %llu steps the grains carry %.4g J; the inlet did %.4g J on the liquid\n",
              static_cast<unsigned long long>(sound.step_count()), kinetic, supplied);
  CHECK(sound.step_count() == 20000);
  CHECK(kinetic > 1e-9);
  CHECK(kinetic < supplied);
  // With a force that pushes each grain along its velocity, the audit stops the run and says so.
  EnergyCreatingGrid defect(column_parameters());
  defect.c = 2e-4;  // the grains' own time m / c = 6.5 ms
  auto bad = pumped_column(std::move(defect));
  bad.set_energy_check({.interval = 50, .factor = 1.5});
  const auto error = [&]() -> std::string {
    try {
      bad.run(20000);
    } catch (const InstabilityError& e) {
      return e.what();
    }
    return "";
  }();
  MESSAGE("the defective fluid stopped at step " << bad.step_count() << ": " << error);
  CHECK(error.find("exceeds what the run was given") != std::string::npos);
  CHECK(error.find("of the liquid") != std::string::npos);
  CHECK(bad.step_count() < 20000);
  // Refused where the books leave out work: the liquid's weight.
  fluid::GridParameters heavy = column_parameters();
  heavy.gravity = Vec3(0, 0, -9.81);
  auto weighed = pumped_column(fluid::Grid(heavy));
  try {
    weighed.set_energy_check({});
    FAIL("the energy check took a liquid whose weight it does not book");
  } catch (const InputError& e) {
    CHECK(std::string(e.what()).find("GridParameters::gravity") != std::string::npos);
  }
}
