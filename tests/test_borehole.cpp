// Boreholes and intact rock on the fluid grid against closed forms: a sealed compressible borehole
// (dp/dt = K_f Q / (V_hole + V_x), and its volume balance), steady radial Darcy flow from a borehole
// through intact rock (p(r) = p_w ln(R/r) / ln(R/a), Q = 2 pi k t p_w / (mu ln(R/a))), the outflow of each
// face of the box apart, and the seepage force of a matrix cell (-V_cell grad p on its particles, nothing
// across a borehole's wall); the borehole wall's loads (p 2 pi R t in all), the bond and contact loads a
// user reads (against the law's own and Hertz's), lab::hoop_profile's errors; lab::EdgeConfinement holding
// a bonded slab's edges at their targets, against the stress the slab carries across its midlines.
#include "breccia/core/particles.hpp"
#include "breccia/drag/gidaspow.hpp"
#include "breccia/fluid/grid.hpp"
#include "breccia/lab/borehole.hpp"
#include "breccia/lab/confinement.hpp"
#include "breccia/lab/fracturing.hpp"
#include "breccia/lab/hoop_stress.hpp"
#include "breccia/specimen/packing.hpp"

#include "approx.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

using namespace breccia;

namespace {

constexpr double water_viscosity = 1e-3;

// A square slab of n x n cells of side h, one cell through its thickness t, centred on the origin.
fluid::GridParameters slab(int n, double h, double t) {
  fluid::GridParameters g;
  g.lower = Vec3(-0.5 * n * h, -0.5 * n * h, 0.0);
  g.upper = Vec3(0.5 * n * h, 0.5 * n * h, t);
  g.cells = {n, n, 1};
  return g;
}

// Every cell intact rock of permeability k and porosity phi.
std::vector<fluid::CellFlow> rock(const fluid::Grid& grid, double k, double phi) {
  return std::vector<fluid::CellFlow>(grid.cell_count(),
                                      fluid::CellFlow{.matrix_permeability = k, .matrix_porosity = phi});
}

// One fixed grain of radius 1 mm at each cell's centre.
ParticleStore one_grain_per_cell(const fluid::Grid& grid) {
  MaterialTable table;
  table.add({.name = "grain", .youngs_modulus = 1e9, .poisson_ratio = 0.25, .density = 2500.0});
  ParticleStore store;
  for (std::size_t c = 0; c < grid.cell_count(); ++c) {
    store.add({.position = grid.centre(c), .radius = 1e-3, .motion = Motion::fixed}, table);
  }
  return store;
}

}  // namespace

TEST_CASE("sealed compressible borehole in rigid impermeable rock: dp/dt = K_f Q / (V_hole + V_x)") {
  const double h = 2e-3, t = 0.01, a = 12.5e-3;
  fluid::Grid grid(slab(31, h, t));
  grid.set_cell_flow(rock(grid, 1e-30, 0.01));
  std::vector<std::size_t> hole = lab::borehole_node_cells(grid, specimen::Hole{0.0, 0.0, a});
  std::vector<fluid::CellFlow> flow = rock(grid, 1e-30, 0.01);
  for (const std::size_t c : hole) {
    flow[c] = fluid::CellFlow{};  // the hole: open liquid
  }
  grid.set_cell_flow(flow);
  const double extra = 2e-4;  // m^3: the injection system
  const std::size_t node = grid.add_node(hole, extra);
  const double q = 1e-4;  // m^3/s
  grid.set_inlet(hole, [=](double) { return q; });
  ParticleStore none;
  const double v_hole = static_cast<double>(hole.size()) * grid.cell_volume();
  const double k_f = grid.parameters().fluid.bulk_modulus;
  const double expected = k_f * q / (v_hole + extra);
  grid.solve_now(none, drag::Gidaspow{}, 0.0);
  const double end = 1e-3;
  const int solves = 100;
  for (int s = 1; s <= solves; ++s) {
    grid.solve_now(none, drag::Gidaspow{}, end * s / solves);
  }
  const fluid::Node& n = grid.nodes()[node];
  const double rate = n.pressure / end;
  const double imbalance = std::abs(n.injected - n.stored - n.leaked) / n.injected;
  std::printf("sealed borehole: dp/dt %.6g Pa/s against K_f Q / (V_hole + V_x) = %.6g (%+.4f %%); injected %.6g m^3, "
              "stored %.6g, leaked %.3g, imbalance %.2g of the injected\n",
              rate, expected, 100.0 * (rate / expected - 1.0), n.injected, n.stored, n.leaked, imbalance);
  CHECK(rate == testing::Relative(expected).epsilon(0.01));
  CHECK(imbalance <= 1e-6);
  CHECK(n.injected == testing::Relative(q * end).epsilon(1e-12));
  for (const std::size_t c : hole) {
    CHECK(grid.pressure()[c] == n.pressure);  // one pressure
  }
  const fluid::CouplingRecord& last = grid.history().back();
  CHECK(std::abs(last.injected - last.stored - last.drained) <= 1e-6 * last.injected);
  // The energy books: the inlet's work, sum p_n Q dt over the solves, is the compression energy
  // p^2 (V_hole + V_x) / (2 K_f) the liquid holds, and more by backward Euler's one step in the solves
  // (a factor 1 + 1/N); the rock's pores hold the little else.
  const double held = n.pressure * n.pressure * (v_hole + extra) / (2.0 * k_f);
  std::printf("  the inlet's work %.6g J, the liquid's compression energy %.6g J, p^2 (V_hole + V_x) / (2 K_f) = "
              "%.6g J\n",
              grid.supplied_work(), grid.compression_energy(), held);
  CHECK(grid.compression_energy() == testing::Relative(held).epsilon(1e-9));
  CHECK(grid.supplied_work() == testing::Relative(held * (1.0 + 1.0 / solves)).epsilon(1e-9));
}

TEST_CASE("a sealed borehole's liquid cavitates: held at the cavitation pressure while vapour fills what it loses") {
  // the sealed node of the test above, at 1 MPa, drained at Q for 2 ms and then fed at Q for 2 ms: its
  // pressure falls at K_f Q / V to the cavitation pressure (0) at t_c = p_0 V / (K_f Q), stays there while
  // vapour grows at Q (Q (2 ms - t_c) at 2 ms), and once fed, the vapour goes first (by 4 ms - t_c) and
  // the pressure is back at p_0 at 4 ms, the liquid all returned
  const double h = 2e-3, t = 0.01, a = 12.5e-3, p0 = 1e6;
  fluid::GridParameters g = slab(31, h, t);
  g.initial_pressure = p0;
  fluid::Grid grid(g);
  std::vector<std::size_t> hole = lab::borehole_node_cells(grid, specimen::Hole{0.0, 0.0, a});
  std::vector<fluid::CellFlow> flow = rock(grid, 1e-30, 0.01);
  for (const std::size_t c : hole) {
    flow[c] = fluid::CellFlow{};
  }
  grid.set_cell_flow(flow);
  const double extra = 2e-4, q = 1e-4, half = 2e-3;
  const std::size_t node = grid.add_node(hole, extra);
  grid.set_inlet(hole, [=](double time) { return time <= half ? -q : q; });
  ParticleStore none;
  const double v = static_cast<double>(hole.size()) * grid.cell_volume() + extra;
  const double k_f = grid.parameters().fluid.bulk_modulus;
  const double t_c = p0 * v / (k_f * q);
  grid.solve_now(none, drag::Gidaspow{}, 0.0);
  const int solves = 400;
  double largest_held = 0.0, vapour_at_half = 0.0, lowest = p0;
  double vapour_gone = -1.0, worst_balance = 0.0;
  for (int k = 1; k <= solves; ++k) {
    const double now = 2.0 * half * k / solves;
    grid.solve_now(none, drag::Gidaspow{}, now);
    const fluid::Node& n = grid.nodes()[node];
    lowest = std::min(lowest, n.pressure);
    if (n.vapour > 0.0) {
      largest_held = std::max(largest_held, std::abs(n.pressure));
    }
    if (std::abs(now - half) < 1e-12) {
      vapour_at_half = n.vapour;
    }
    if (now > half && n.vapour == 0.0 && vapour_gone < 0.0) {
      vapour_gone = now;
    }
    worst_balance = std::max(worst_balance, std::abs(n.injected - n.stored - n.leaked + n.vapour) / (q * half));
  }
  const fluid::Node& n = grid.nodes()[node];
  std::printf("cavitating borehole: held at %.3g Pa at most while vapour was left (lowest %.3g Pa); vapour %.6g m^3 at "
              "2 ms against Q (2 ms - t_c) = %.6g (t_c %.4f ms); gone by %.3f ms against %.3f; back at %.6f MPa at 4 ms "
              "(p_0 1); balance to %.2g of Q 2 ms\n",
              largest_held, lowest, vapour_at_half, q * (half - t_c), t_c * 1e3, vapour_gone * 1e3,
              (2.0 * half - t_c) * 1e3, n.pressure / 1e6, worst_balance);
  CHECK(t_c < 0.6 * half);
  CHECK(largest_held < 1e-6 * p0);   // at the cavitation pressure, 0
  CHECK(lowest > -1e-6 * p0);        // never below it
  CHECK(vapour_at_half == testing::Relative(q * (half - t_c)).epsilon(0.01));
  CHECK(vapour_gone == testing::Relative(2.0 * half - t_c).epsilon(0.01));
  CHECK(n.vapour == 0.0);
  CHECK(n.pressure == testing::Relative(p0).epsilon(0.01));
  CHECK(worst_balance < 1e-6);
  const fluid::CouplingRecord& last = grid.history().back();
  CHECK(std::abs(last.injected - last.stored - last.drained + last.vapour) <= 1e-6 * q * half);
}

TEST_CASE("steady radial Darcy flow from a borehole through intact rock: p = p_w ln(R/r) / ln(R/a)") {
  const int n = 161;
  const double h = 1e-3, t = 0.01, a = 10e-3, outer = 70e-3, k = 1e-15;
  fluid::GridParameters g = slab(n, h, t);
  g.steady = true;
  fluid::Grid grid(g);
  std::vector<std::size_t> hole = lab::borehole_node_cells(grid, specimen::Hole{0.0, 0.0, a});
  std::vector<fluid::CellFlow> flow = rock(grid, k, 0.01);
  for (const std::size_t c : hole) {
    flow[c] = fluid::CellFlow{};
  }
  grid.set_cell_flow(flow);
  grid.fix_pressure(grid.cells_where([&](const Vec3& c) { return std::hypot(c.x(), c.y()) > outer; }), 0.0);
  grid.add_node(hole, 0.0);
  const double q = 1e-9;
  grid.set_inlet(hole, [=](double) { return q; });
  ParticleStore none;
  grid.solve_now(none, drag::Gidaspow{}, 0.0);
  grid.solve_now(none, drag::Gidaspow{}, 1.0);
  const double p_w = grid.nodes()[0].pressure;
  const double q_theory = 2.0 * pi * k * t * p_w / (water_viscosity * std::log(outer / a));
  double worst = 0.0;
  int count = 0;
  for (std::size_t c = 0; c < grid.cell_count(); ++c) {
    const Vec3 x = grid.centre(c);
    const double r = std::hypot(x.x(), x.y());
    if (r >= 1.5 * a && r <= 0.8 * outer) {
      const double expected = p_w * std::log(outer / r) / std::log(outer / a);
      worst = std::max(worst, std::abs(grid.pressure()[c] - expected) / p_w);
      ++count;
    }
  }
  std::printf("radial Darcy: borehole pressure %.6g Pa; Q %.6g m^3/s against 2 pi k t p_w / (mu ln(R/a)) = %.6g "
              "(%+.2f %%); p(r) within %.2f %% of p_w of p_w ln(R/r)/ln(R/a) over %d cells, 1.5 a <= r <= 0.8 R\n",
              p_w, q, q_theory, 100.0 * (q / q_theory - 1.0), 100.0 * worst, count);
  CHECK(q == testing::Relative(q_theory).epsilon(0.03));
  CHECK(worst <= 0.02);
  // the node leaks what it takes; the fixed cells drain it
  const fluid::CouplingRecord& last = grid.history().back();
  CHECK(grid.nodes()[0].leak_rate == testing::Relative(q).epsilon(1e-9));
  CHECK(last.fixed_cell_outflow == testing::Relative(q).epsilon(1e-9));
}

TEST_CASE("the outflow of each face of the box apart: a column driven by a pressure difference") {
  fluid::GridParameters g;
  g.lower = Vec3(0, 0, 0);
  g.upper = Vec3(0.1, 0.01, 0.01);
  g.cells = {20, 1, 1};
  g.steady = true;
  g.faces[static_cast<std::size_t>(fluid::Face::x_minus)] = {fluid::FaceCondition::fixed_pressure, 1e5};
  g.faces[static_cast<std::size_t>(fluid::Face::x_plus)] = {fluid::FaceCondition::fixed_pressure, 0.0};
  fluid::Grid grid(g);
  const double k = 1e-12;
  grid.set_cell_flow(rock(grid, k, 0.1));
  ParticleStore none;
  grid.solve_now(none, drag::Gidaspow{}, 0.0);
  grid.solve_now(none, drag::Gidaspow{}, 1.0);
  const fluid::CouplingRecord& r = grid.history().back();
  const double darcy = k / water_viscosity * 1e5 / 0.1 * (0.01 * 0.01);
  const double out = r.face_outflow[static_cast<std::size_t>(fluid::Face::x_plus)];
  const double in = -r.face_outflow[static_cast<std::size_t>(fluid::Face::x_minus)];
  std::printf("column: out of x+ %.6g m^3/s, into x- %.6g, Darcy k A dp / (mu L) = %.6g; net outflow %.2g\n", out, in,
              darcy, r.outflow);
  CHECK(out == testing::Relative(darcy).epsilon(1e-9));
  CHECK(in == testing::Relative(darcy).epsilon(1e-9));
  CHECK(std::abs(r.outflow) <= 1e-9 * darcy);
  // the flux through every face inside: the same Q
  for (std::size_t c = 0; c + 1 < grid.cell_count(); ++c) {
    CHECK(grid.face_flux()[c][1] == testing::Relative(darcy).epsilon(1e-9));
  }
  // the energy books: over the steady second, the inflow face does Q dp of work (all of it viscous loss)
  std::printf("  supplied work %.6g J over 1 s against Q dp = %.6g J\n", r.supplied_work, darcy * 1e5);
  CHECK(r.supplied_work == testing::Relative(darcy * 1e5).epsilon(1e-9));
}

TEST_CASE("a matrix cell's particles carry its whole seepage force, and nothing crosses a borehole's wall") {
  // 7 x 7 cells of 4 mm; a node in the middle cell; one particle wholly inside each cell's centre
  const double h = 4e-3, t = 4e-3;
  fluid::GridParameters g = slab(7, h, t);
  g.smoothing_passes = 0;
  g.faces[static_cast<std::size_t>(fluid::Face::x_plus)] = {fluid::FaceCondition::fixed_pressure, 0.0};
  fluid::Grid grid(g);
  ParticleStore store = one_grain_per_cell(grid);
  std::vector<fluid::CellFlow> flow = rock(grid, 1e-14, 0.05);
  const std::size_t middle = grid.cell_of(Vec3::Zero() + Vec3(0, 0, 0.5 * t));
  flow[middle] = fluid::CellFlow{};
  grid.set_cell_flow(flow);
  grid.add_node({middle}, 1e-6);
  grid.set_inlet({middle}, [](double) { return 1e-7; });
  grid.solve_now(store, drag::Gidaspow{}, 0.0);
  grid.solve_now(store, drag::Gidaspow{}, 1e-3);
  std::fill(store.force().begin(), store.force().end(), Vec3::Zero());
  grid.solve_now(store, drag::Gidaspow{}, 2e-3);
  // the force on each matrix cell's particle is -V_cell grad p of that cell
  double worst = 0.0, scale = 0.0;
  for (std::size_t c = 0; c < grid.cell_count(); ++c) {
    if (c == middle) {
      continue;
    }
    const Vec3 expected = -grid.cell_volume() * grid.pressure_gradient()[c];
    scale = std::max(scale, expected.norm());
    worst = std::max(worst, (store.force()[c] - expected).norm());
  }
  // Across the wall the neighbour takes its own pressure at the common face: its x-gradient comes from
  // its far face alone, at the mean of its and the next cell's pressures (equal mobilities).
  const std::size_t right = middle + 1;
  const double p_node = grid.nodes()[0].pressure;
  const double p_right = grid.pressure()[right], p_next = grid.pressure()[right + 1];
  const double expected_gradient = (p_next - p_right) / (2.0 * h);
  const double g_right = grid.pressure_gradient()[right].x();
  std::printf("matrix seepage: the particles' forces within %.2g of -V_cell grad p (largest %.3g N); borehole "
              "%.5g Pa, its right neighbour %.5g Pa; the neighbour's gradient %.5g Pa/m against (p_next - p) / 2h = "
              "%.5g (the wall's drop would add %.5g)\n",
              worst / scale, scale, p_node, p_right, g_right, expected_gradient, (p_right - p_node) / h);
  CHECK(worst <= 1e-12 * scale);
  CHECK(g_right == testing::Relative(expected_gradient).epsilon(1e-12));
  CHECK(p_node - p_right > 0.2 * p_node);  // a real drop at the wall, which the wall's particles carry
  CHECK(grid.pressure_gradient()[middle].norm() == 0.0);
}

// The drag model A's momentum balance gives a packing cell's particles, K V_cell u_l with alpha_l u_l =
// -lambda grad p (particles at rest): -(lambda K / alpha_l) V_cell grad p, from the cell's own gradient.
Vec3 drag_of_own_gradient(const fluid::Grid& grid, std::size_t c) {
  return -(grid.mobility()[c].x() * grid.drag_coefficient()[c] / grid.fluid_fraction()[c]) * grid.cell_volume() *
         grid.pressure_gradient()[c];
}

TEST_CASE("a borehole's and its neighbours' particles are dragged by their cells' own gradients, not by the leak") {
  // 7 x 7 packing cells of 4 mm, one fixed grain in each; a node in the middle cell, fed at a steady rate
  const double h = 4e-3, t = 4e-3;
  fluid::GridParameters g = slab(7, h, t);
  g.smoothing_passes = 0;
  g.picard_iterations = 60;
  g.picard_tolerance = 1e-12;
  g.faces[static_cast<std::size_t>(fluid::Face::x_plus)] = {fluid::FaceCondition::fixed_pressure, 0.0};
  fluid::Grid grid(g);
  ParticleStore store = one_grain_per_cell(grid);
  const std::size_t middle = grid.cell_of(Vec3::Zero() + Vec3(0, 0, 0.5 * t));
  grid.add_node({middle}, 1e-6);
  grid.set_inlet({middle}, [](double) { return 1e-6; });
  for (int k = 0; k <= 4; ++k) {
    grid.solve_now(store, drag::Gidaspow{}, 1e-3 * k);
  }
  const auto fluid = grid.particle_fluid(store);
  // In the node the gradient is zero, so the liquid does not slip past the particle, whatever leaves it.
  const double leak_speed = grid.velocity()[middle].norm();
  std::printf("borehole's particle: drag %.3g N, seepage %.3g N; the leak's mean speed in its cell %.4g m/s\n",
              fluid[middle].drag.norm(), fluid[middle].seepage.norm(), leak_speed);
  CHECK(leak_speed > 1e-3);
  CHECK(fluid[middle].drag.norm() == 0.0);
  CHECK(fluid[middle].seepage.norm() == 0.0);
  // Across the wall, the drop from the node's pressure to the neighbour's is the wall's load: the
  // neighbour's drag is the one its own gradient pays for, a fraction of the flux's.
  const std::size_t right = middle + 1;
  const Vec3 expected = drag_of_own_gradient(grid, right);
  const Vec3 by_flux = grid.drag_coefficient()[right] * grid.cell_volume() * grid.velocity()[right];
  std::printf("the wall's neighbour: drag %.6g N against -(lambda K / alpha) V grad p = %.6g N; the flux's "
              "velocity would drag it with %.6g N\n",
              fluid[right].drag.x(), expected.x(), by_flux.x());
  CHECK(fluid[right].drag.x() == testing::Relative(expected.x()).epsilon(1e-9));
  CHECK((fluid[right].drag - expected).norm() <= 1e-9 * expected.norm());
  CHECK(by_flux.x() > 1.5 * expected.x());
  // away from the node the flux's velocity and the gradient's agree
  const std::size_t far = right + 1;
  CHECK((fluid[far].drag - drag_of_own_gradient(grid, far)).norm() <= 1e-9 * fluid[far].drag.norm());
}

TEST_CASE("a crack that runs into rock come apart hands its liquid to the packing in series") {
  // three cells along x: cracked rock | a packing with one grain | cracked rock, 1 MPa across
  const double h = 4e-3;
  fluid::GridParameters g;
  g.lower = Vec3::Zero();
  g.upper = Vec3(3 * h, h, h);
  g.cells = {3, 1, 1};
  g.steady = true;
  g.smoothing_passes = 0;
  g.picard_iterations = 60;
  g.picard_tolerance = 1e-12;
  const double dp = 1e6;
  g.faces[static_cast<std::size_t>(fluid::Face::x_minus)] = {fluid::FaceCondition::fixed_pressure, dp};
  g.faces[static_cast<std::size_t>(fluid::Face::x_plus)] = {fluid::FaceCondition::fixed_pressure, 0.0};
  fluid::Grid grid(g);
  const double k_m = 1e-17, k_f = 1e-8;
  fluid::CellFlow cracked{.matrix_permeability = k_m, .matrix_porosity = 0.01,
                          .fracture_permeability = Vec3(k_f, k_f, 0.0)};
  grid.set_cell_flow({cracked, fluid::CellFlow{}, cracked});
  MaterialTable table;
  table.add({.name = "grain", .youngs_modulus = 1e9, .poisson_ratio = 0.25, .density = 2500.0});
  ParticleStore store;  // a grain in each cell: the rock's carry its cell's seepage force
  for (std::size_t c = 0; c < 3; ++c) {
    store.add({.position = grid.centre(c), .radius = 1.5e-3, .motion = Motion::fixed}, table);
  }
  grid.solve_now(store, drag::Gidaspow{}, 0.0);
  grid.solve_now(store, drag::Gidaspow{}, 1.0);
  // the column's resistance: half a cell of rock at each end, and the two faces between unlike cells
  // each the series of half a cell of each: h (2 / lambda_rock + 1 / lambda_packing) / A
  const double rock_mobility = (k_m + k_f) / water_viscosity;
  const double packing_mobility = grid.mobility()[1].x();
  const double area = h * h;
  const double series = area * dp / (h * (2.0 / rock_mobility + 1.0 / packing_mobility));
  const double q = grid.face_flux()[0][1];
  const auto fluid = grid.particle_fluid(store);
  const Vec3 expected = drag_of_own_gradient(grid, 1);
  std::printf("crack into a packing: Q %.6g m^3/s against the series h (2 / lambda_r + 1 / lambda_p) = %.6g "
              "(lambda_r %.3g, lambda_p %.3g); the grain's drag %.6g N against -(lambda K / alpha) V grad p = "
              "%.6g N\n",
              q, series, rock_mobility, packing_mobility, fluid[1].drag.x(), expected.x());
  CHECK(q == testing::Relative(series).epsilon(1e-6));
  CHECK(grid.face_flux()[1][1] == testing::Relative(series).epsilon(1e-6));
  CHECK(fluid[1].drag.x() == testing::Relative(expected.x()).epsilon(1e-6));
  // momentum: the solid takes what the liquid loses across the column, A dp, less the liquid's own
  // friction at the scale of a cell (R, under 1 % of K in the packing)
  double pushed = 0.0;
  for (const auto& f : fluid) {
    pushed += f.force().x();
  }
  std::printf("  the grains' fluid forces add up to %.6g N; A dp = %.6g N\n", pushed, area * dp);
  CHECK(pushed == testing::Relative(area * dp).epsilon(1e-2));
  CHECK(pushed <= area * dp);
  // with the crack's mobility in parallel across the two faces (the rule inside rock), the crack would
  // carry the packing's liquid past the packing's resistance: a larger flux, which the grain's drag,
  // taken at its speed, would not be paid for by
  const double matrix_only = k_m / water_viscosity;
  const double bypass = 2.0 * matrix_only * packing_mobility / (matrix_only + packing_mobility) + 0.5 * k_f / water_viscosity;
  std::printf("  the faces' mobility in series %.4g, with the crack's in parallel %.4g\n",
              2.0 * rock_mobility * packing_mobility / (rock_mobility + packing_mobility), bypass);
  CHECK(bypass > 1.5 * 2.0 * rock_mobility * packing_mobility / (rock_mobility + packing_mobility));
}

TEST_CASE("a matrix cell's cracks draw its liquid step by step: dp = -K_f dV / (S V), down to the cavitation pressure") {
  // 7 x 7 sealed cells of 4 mm of tight rock at 10 MPa, one fixed particle at each cell's centre. The
  // middle cell's cracks grow between solves: its pressure falls at once by K_f dV / (S V), S = phi_m +
  // V_crack / V, its neighbours' particles are pulled towards it by the gradient's change, and the next
  // solve (no flow worth the name at k = 1e-22 m^2) finds the same pressure. Growth beyond the room the
  // liquid can expand into holds the cell at the cavitation pressure (0), and the solve keeps it there.
  const double h = 4e-3, t = 4e-3, p0 = 10e6, phi = 0.01;
  fluid::GridParameters g = slab(7, h, t);
  g.smoothing_passes = 0;
  g.initial_pressure = p0;
  g.crack_storage = true;
  fluid::Grid grid(g);
  ParticleStore store = one_grain_per_cell(grid);
  grid.set_cell_flow(rock(grid, 1e-22, phi));
  grid.solve_now(store, drag::Gidaspow{}, 0.0);
  grid.solve_now(store, drag::Gidaspow{}, 1e-3);
  const std::size_t middle = grid.cell_of(Vec3(0, 0, 0.5 * t)), right = middle + 1;
  const double v = grid.cell_volume(), k_f = g.fluid.bulk_modulus;
  const Vec3 before = grid.particle_fluid(store)[right].seepage;
  std::vector<double> cracks(grid.cell_count(), 0.0);
  cracks[middle] = 2e6 * phi * v / k_f;  // about 2 MPa's worth
  grid.set_crack_volumes(store, cracks);
  const double s_now = phi + cracks[middle] / v;
  const double expected = -k_f * cracks[middle] / (s_now * v);
  const double dp = grid.pressure_change()[middle];
  // the right neighbour's gradient changes by (0 - dp / 2) / h (equal mobilities: the common face takes
  // the mean); its particle carries the cell's whole seepage force, -V_cell grad p
  const double pull = (grid.particle_fluid(store)[right].seepage - before).x();
  const double expected_pull = -v * (0.0 - 0.5 * expected) / h;
  grid.solve_now(store, drag::Gidaspow{}, 2e-3);
  const double after_solve = grid.pressure()[middle] - p0;
  const double left_over = grid.pressure_change()[middle];
  // beyond the room: 20 MPa's worth more
  cracks[middle] += 20e6 * s_now * v / k_f;
  grid.set_crack_volumes(store, cracks);
  const double held = grid.pressure()[middle] + grid.pressure_change()[middle];
  grid.solve_now(store, drag::Gidaspow{}, 3e-3);
  const double held_after = grid.pressure()[middle];
  std::printf("crack storage: dp %.6g Pa against -K_f dV / (S V) = %.6g; the neighbour pulled by %.6g N against %.6g; "
              "after the solve %.6g Pa; grown past its room %.3g Pa now, %.3g Pa after the solve (cavitation 0)\n",
              dp, expected, pull, expected_pull, after_solve, held, held_after);
  CHECK(dp == testing::Relative(expected).epsilon(1e-12));
  CHECK(pull == testing::Relative(expected_pull).epsilon(1e-9));
  CHECK(after_solve == testing::Relative(expected).epsilon(1e-4));
  CHECK(left_over == 0.0);
  CHECK(std::abs(held) <= 1e-6 * p0);
  CHECK(std::abs(held_after) <= 1e-3 * p0);
  // without crack_storage the volumes are set and nothing else changes
  fluid::GridParameters off = g;
  off.crack_storage = false;
  fluid::Grid plain(off);
  plain.set_cell_flow(rock(plain, 1e-22, phi));
  plain.solve_now(store, drag::Gidaspow{}, 0.0);
  plain.solve_now(store, drag::Gidaspow{}, 1e-3);
  plain.set_crack_volumes(store, cracks);
  CHECK(plain.pressure_change()[middle] == 0.0);
  CHECK(plain.cell_flow()[middle].crack_volume == cracks[middle]);
  // errors name the cell and the range
  cracks[middle] = 2.0 * v;
  CHECK_THROWS_WITH_AS(grid.set_crack_volumes(store, cracks), doctest::Contains("is outside [0,"), InputError);
  CHECK_THROWS_WITH_AS(grid.set_crack_volumes(store, std::vector<double>(3, 0.0)), doctest::Contains("3 volumes for 49 cells"),
                       InputError);
}

TEST_CASE("a crack's flow at high Reynolds numbers: Forchheimer's law, (12 mu / w^2) v (1 + Re / Re_c) = dp / L") {
  // A row of 8 cells of 5 mm along x, tight rock, one planar crack of aperture w along x through all of
  // them (smeared: k_f = w^3 / (12 h), phi_c = w / h), dp at x = 0 and 0 Pa at x = L, steady, solved
  // until the flux settles (the cracks' mobility follows their speed from solve to solve). The flow per
  // unit thickness w v solves (12 mu / w^2) v + (12 / Re_c) rho v^2 / w = dp / L.
  const double h = 5e-3, t = 5e-3, w = 100e-6, length = 8 * h;
  const double mu = 1e-3, rho = 1000.0, re_c = 180.0;
  for (const double dp : {1e2, 1e4, 1e6, 1e8}) {
    fluid::GridParameters g;
    g.lower = Vec3(0, 0, 0);
    g.upper = Vec3(length, h, t);
    g.cells = {8, 1, 1};
    g.steady = true;
    g.fluid = {rho, mu, 2.2e9};
    g.fracture_critical_reynolds = re_c;
    g.faces[static_cast<std::size_t>(fluid::Face::x_minus)] = {fluid::FaceCondition::fixed_pressure, dp};
    g.faces[static_cast<std::size_t>(fluid::Face::x_plus)] = {fluid::FaceCondition::fixed_pressure, 0.0};
    fluid::Grid grid(g);
    std::vector<fluid::CellFlow> flow(grid.cell_count());
    for (fluid::CellFlow& f : flow) {
      f.matrix_permeability = 1e-22;
      f.matrix_porosity = 0.01;
      f.fracture_permeability = Vec3::Constant(w * w * w / (12.0 * h));
      f.crack_volume = w * h * t;
    }
    grid.set_cell_flow(flow);
    ParticleStore none;
    grid.solve_now(none, drag::Gidaspow{}, 0.0);
    int solves = 0;  // the cracks' mobility follows their speed from solve to solve
    double last = -1.0;
    for (; solves < 100; ++solves) {
      grid.solve_now(none, drag::Gidaspow{}, 1e-3 * (solves + 1));
      const double now = grid.history().back().face_outflow[static_cast<std::size_t>(fluid::Face::x_plus)];
      if (std::abs(now - last) <= 1e-6 * std::abs(now)) {
        break;
      }
      last = now;
    }
    const double q = grid.history().back().face_outflow[static_cast<std::size_t>(fluid::Face::x_plus)];  // m^3/s
    const double a = 12.0 / re_c * rho / w, b = 12.0 * mu / (w * w), gradient = dp / length;
    const double v = (-b + std::sqrt(b * b + 4.0 * a * gradient)) / (2.0 * a);
    const double expected = v * w * t;
    const double cubic = w * w * w * t / (12.0 * mu) * gradient;
    std::printf("crack at dp %.0e Pa: Q %.6g m^3/s against Forchheimer's %.6g (%+.3f %%), the cubic law's %.6g; Re %.3g; %d solves\n",
                dp, q, expected, 100.0 * (q / expected - 1.0), cubic, rho * v * w / mu, solves + 1);
    CHECK(q == testing::Relative(expected).epsilon(0.01));
  }
}

namespace {

// A bonded slab 40 x 40 x 10 mm of the calibrated rock with a hole of radius 6 mm at its centre.
lab::FracturingSimulation holed_slab() {
  specimen::PackingParameters pp;
  pp.porosity = 0.42;
  pp.seed = 5;
  pp.min_radius = 0.5e-3;
  pp.max_radius = 2e-3;
  const lab::RockParameters rock = lab::calibrated_table2();
  pp.contact_radius_multiplier = rock.bond.contact_radius_multiplier;
  std::vector<specimen::Sphere> spheres =
      specimen::pack(specimen::Box(Vec3(-0.02, -0.02, 0.0), Vec3(0.02, 0.02, 0.01)), pp).spheres;
  std::vector<specimen::Hole> holes{specimen::Hole{0.0, 0.0, 6e-3}};
  specimen::carve_holes(spheres, holes);
  specimen::remove_floaters(spheres, rock.bond.contact_radius_multiplier);
  fluid::GridParameters g = slab(8, 5e-3, 0.01);
  return lab::make_fracturing_simulation(spheres, rock, fluid::Grid(g));
}

}  // namespace

TEST_CASE("a borehole wall's loads add up to the pressure on the whole wall, rays through the lining's gaps too") {
  lab::FracturingSimulation sim = holed_slab();
  const double radius = 6e-3, t = 0.01;
  const lab::BoreholeWall<lab::FracturingSimulation> wall(sim, specimen::Hole{0.0, 0.0, radius}, 0.0, t);
  std::printf("borehole wall: %.4g m^2 carried against 2 pi R t = %.4g; %.1f %% of its rays pass through gaps\n",
              wall.wall_area(), 2 * pi * radius * t, 100.0 * wall.gap_area() / wall.wall_area());
  CHECK(wall.wall_area() == testing::Relative(2 * pi * radius * t).epsilon(1e-12));
  CHECK(wall.gap_area() >= 0.0);
  CHECK(wall.gap_area() < 0.5 * wall.wall_area());
  Vec3 sum = Vec3::Zero();
  double outward = 0.0;
  const auto x = sim.particles().position();
  const auto index = sim.particles().index_by_id();
  for (const auto& l : wall.lining()) {
    sum += l.area;
    const Vec3 at = x[index[sim.loads()[l.load].id]];
    outward += l.area.dot(Vec3(at.x(), at.y(), 0.0).normalized());
  }
  CHECK(sum.norm() < 1e-12 * wall.wall_area());  // a closed wall: no net push
  CHECK(outward > 0.9 * wall.wall_area());        // each particle pushed away from the axis
}

TEST_CASE("the bond and contact loads a user reads: every bond's at once as each alone, a contact's as Hertz's") {
  lab::FracturingSimulation sim = holed_slab();
  sim.set_timestep(0.5 * sim.timestep_limits().critical());
  auto v = sim.particles().velocity();
  for (std::size_t a = 0; a < v.size(); ++a) {
    v[a] = Vec3(std::sin(3.0 * a), std::cos(5.0 * a), 0.3 * std::sin(7.0 * a)) * 0.05;  // strain the bonds
  }
  for (int k = 0; k < 20; ++k) {
    sim.step();
  }
  const auto all = sim.bond_loads();
  REQUIRE(all.size() == sim.bonds().size());
  double largest = 0.0;
  for (std::size_t k = 0; k < all.size(); ++k) {
    const BondLoads one = sim.bond_loads(k);
    CHECK(all[k].force_j == one.force_j);
    CHECK(all[k].torque_i == one.torque_i);
    largest = std::max(largest, one.force_j.norm());
  }
  CHECK(largest > 0.0);

  // two glass spheres pressed together by delta, at rest: F = 4/3 E* sqrt(R*) delta^1.5
  MaterialTable table;
  table.add({.name = "glass", .youngs_modulus = 7e10, .poisson_ratio = 0.25, .density = 2500});
  Simulation<> pair(table);
  const double r1 = 1e-3, r2 = 2e-3, delta = 2e-6;
  pair.add_particle({.position = Vec3(0, 0, 0), .radius = r1});
  pair.add_particle({.position = Vec3(r1 + r2 - delta, 0, 0), .radius = r2});
  const auto contacts = pair.contact_loads();
  REQUIRE(contacts.size() == 1);
  const double e_star = 7e10 / (2.0 * (1.0 - 0.25 * 0.25)), r_star = r1 * r2 / (r1 + r2);
  const double hertz = 4.0 / 3.0 * e_star * std::sqrt(r_star) * std::pow(delta, 1.5);
  const Vec3 on_j = contacts[0].id_j == pair.particles().id()[1] ? contacts[0].loads.force_j : contacts[0].loads.force_i;
  std::printf("contact_loads: %.6g N on the second sphere against Hertz's %.6g N\n", on_j.x(), hertz);
  CHECK(on_j.x() == testing::Relative(hertz).epsilon(1e-12));
  CHECK(std::abs(on_j.y()) + std::abs(on_j.z()) == 0.0);
  CHECK(contacts[0].loads.force_i == -contacts[0].loads.force_j);
}

TEST_CASE("lab::hoop_profile names what it cannot read") {
  const lab::FracturingSimulation sim = holed_slab();
  const std::vector<double> cuts = lab::cuts_around(8);
  CHECK_THROWS_WITH_AS(lab::hoop_profile(sim, 0.0, 0.0, 0.02, 0.01, 10, cuts, 0.01), doctest::Contains("end = 0.01"),
                       InputError);
  CHECK_THROWS_WITH_AS(lab::hoop_profile(sim, 0.0, 0.0, 0.006, 0.02, 0, cuts, 0.01), doctest::Contains("bins = 0"),
                       InputError);
  CHECK_THROWS_WITH_AS(lab::hoop_profile(sim, 0.0, 0.0, 0.006, 0.02, 10, {}, 0.01), doctest::Contains("no cut angles"),
                       InputError);
  CHECK_THROWS_WITH_AS(lab::hoop_profile(sim, 0.0, 0.0, 0.006, 0.02, 10, cuts, -1.0), doctest::Contains("thickness"),
                       InputError);
  CHECK_THROWS_WITH_AS(lab::cuts_around(0), doctest::Contains("n = 0"), InputError);
  // at rest nothing is carried
  const lab::HoopProfile h = lab::hoop_profile(sim, 0.0, 0.0, 0.006, 0.02, 7, cuts, 0.01);
  CHECK(h.size() == 7);
  CHECK(std::abs(h.force_per_thickness(0.006, 0.02)) < 1e-6);  // N/m: round-off of the rest lengths
  CHECK(h.crossings[3] > 0.0);
}

namespace {

// holed_slab() between two fixed frictionless faces, its edges under EdgeConfinement at sigma_x 2 and
// sigma_y 4 MPa (tau four P-wave transits of the half-width), at half the critical step, damped 0.7.
struct ConfinedSlab {
  lab::FracturingSimulation sim;
  lab::EdgeConfinement<lab::FracturingSimulation> edges;
  double sigma_x = 2e6, sigma_y = 4e6, thickness = 0.01, youngs = 15.64e9, tau = 0.0, dt = 0.0;
  void run(double time) {
    for (auto k = static_cast<std::uint64_t>(std::ceil(time / dt)); k > 0; --k) {
      sim.step();
      edges.after_step(sim);
    }
  }
};

ConfinedSlab confined_slab() {
  ConfinedSlab c{holed_slab(), {}};  // 40 x 40 x 10 mm, a 6 mm hole at its centre
  const double wave = std::sqrt(c.youngs / (2650.0 * 0.58));
  c.tau = 4.0 * 0.02 / wave;
  c.edges = lab::EdgeConfinement<lab::FracturingSimulation>(
      c.sim,
      lab::ConfinementParameters{.sigma_x = c.sigma_x, .sigma_y = c.sigma_y, .width = 0.04, .height = 0.04,
                                 .thickness = c.thickness, .youngs_modulus = c.youngs, .time_constant = c.tau},
      lab::smooth_wall_material);
  c.sim.add_wall(PlaneWall::fixed(Vec3(0, 0, 0), Vec3::UnitZ(), lab::smooth_wall_material));
  c.sim.add_wall(PlaneWall::fixed(Vec3(0, 0, c.thickness), -Vec3::UnitZ(), lab::smooth_wall_material));
  c.dt = 0.5 * c.sim.timestep_limits().critical();
  c.sim.set_timestep(c.dt);
  c.sim.integrator().set_global_damping(0.7);
  c.edges.set_control_steps(std::max<std::uint64_t>(1, static_cast<std::uint64_t>(std::lround(c.tau / 20.0 / c.dt))));
  return c;
}

}  // namespace

TEST_CASE("EdgeConfinement holds a bonded slab's edges at their targets, which the slab carries across its midlines") {
  ConfinedSlab slab = confined_slab();
  lab::FracturingSimulation& sim = slab.sim;
  lab::EdgeConfinement<lab::FracturingSimulation>& edges = slab.edges;
  const double sx = slab.sigma_x, sy = slab.sigma_y, t = slab.thickness, youngs = slab.youngs, tau = slab.tau;
  const auto run = [&](double time) { slab.run(time); };
  run(12.0 * tau);
  std::printf("EdgeConfinement after 12 tau (%.1f us): sigma_x %.4f MPa (target 2), sigma_y %.4f MPa (target 4)\n",
              tau * 1e6 * 12.0, edges.stress(0) / 1e6, edges.stress(1) / 1e6);
  CHECK(edges.stress(0) == testing::Relative(sx).epsilon(0.02));
  CHECK(edges.stress(1) == testing::Relative(sy).epsilon(0.02));
  edges.watch();
  run(6.0 * tau);
  std::printf("  held for 6 tau more: the largest departure of an interval's mean %.2f %%\n", 100.0 * edges.excursion());
  CHECK(edges.excursion() < 0.05);
  CHECK(edges.departure() <= edges.excursion() * sy * (1.0 + 1e-12));
  // the stress the slab carries across its midlines x = 0 and y = 0 (both halves of each), tension positive
  const std::vector<double> along_y{0.5 * pi, 1.5 * pi}, along_x{0.0, pi};
  const double carried_x = -2.0 * lab::hoop_profile(sim, 0, 0, 0.0, 0.03, 30, along_y, t).force_per_thickness(0, 0.03) / 0.04;
  const double carried_y = -2.0 * lab::hoop_profile(sim, 0, 0, 0.0, 0.03, 30, along_x, t).force_per_thickness(0, 0.03) / 0.04;
  std::printf("  the slab carries sigma_x %.4f MPa across x = 0, sigma_y %.4f MPa across y = 0 (the walls: %.4f, %.4f)\n",
              carried_x / 1e6, carried_y / 1e6, edges.stress(0) / 1e6, edges.stress(1) / 1e6);
  CHECK(carried_x == testing::Relative(edges.stress(0)).epsilon(0.03));
  CHECK(carried_y == testing::Relative(edges.stress(1)).epsilon(0.03));

  lab::ConfinementParameters bad{.sigma_x = sx, .sigma_y = sy, .width = 0.0, .height = 0.04, .thickness = t,
                                 .youngs_modulus = youngs, .time_constant = tau};
  CHECK_THROWS_WITH_AS(lab::EdgeConfinement<lab::FracturingSimulation>(sim, bad, lab::smooth_wall_material),
                       doctest::Contains("ConfinementParameters.width"), InputError);
  bad.width = 0.04;
  bad.sigma_y = -1.0;
  CHECK_THROWS_WITH_AS(lab::EdgeConfinement<lab::FracturingSimulation>(sim, bad, lab::smooth_wall_material),
                       doctest::Contains("ConfinementParameters.sigma_y"), InputError);
  CHECK_THROWS_WITH_AS((void)edges.stress(2), doctest::Contains("axis = 2"), InputError);
  CHECK_THROWS_WITH_AS(edges.set_control_steps(0), doctest::Contains("steps = 0"), InputError);
}

TEST_CASE("EdgeConfinement's integral term brings the edges back while the borehole pressurises at a steady rate") {
  ConfinedSlab slab = confined_slab();
  slab.run(12.0 * slab.tau);
  const lab::FracturingSimulation& confined = slab.sim;
  const lab::EdgeConfinement<lab::FracturingSimulation>& held = slab.edges;
  const double sx = slab.sigma_x, t = slab.thickness, tau = slab.tau, dt = slab.dt;
  // the same confined slab pressurised to 8 MPa over 10 tau, with a proportional and a PI controller
  // (tau_i = 4 tau); departures of sigma_x (the smaller target, which the hole's push changes most)
  const double ramp = 10.0 * tau, p_end = 8e6;
  struct Run {
    double largest = 0.0, at_end = 0.0;
    std::size_t broken = 0;
  };
  const auto pressurise = [&](double integral_time) {
    lab::FracturingSimulation sim = confined;
    lab::EdgeConfinement<lab::FracturingSimulation> edges = held;
    edges.set_integral_time(integral_time);
    const lab::BoreholeWall<lab::FracturingSimulation> wall(sim, specimen::Hole{0.0, 0.0, 6e-3}, 0.0, t);
    edges.watch();
    Run r;
    const auto steps = static_cast<std::uint64_t>(std::ceil(ramp / dt));
    for (std::uint64_t k = 1; k <= steps; ++k) {
      wall.press(sim, p_end * static_cast<double>(k) / static_cast<double>(steps), false);
      sim.step();
      if (edges.after_step(sim)) {
        r.largest = std::max(r.largest, std::abs(edges.stress(0) - sx) / sx);
        r.at_end = std::abs(edges.stress(0) - sx) / sx;
      }
    }
    r.broken = sim.bonds().size() - sim.intact_bond_count();
    return r;
  };
  const Run p_only = pressurise(0.0), pi_run = pressurise(4.0 * tau);
  std::printf("EdgeConfinement under a borehole ramp to 8 MPa over 10 tau: sigma_x departs at most %.2f %% and %.2f %% "
              "at the end (proportional), %.2f %% and %.2f %% (PI, tau_i = 4 tau): largest ratio %.2f against the closed "
              "form's 0.74, end ratio %.3f against 10 exp(-5) = 0.067\n",
              100 * p_only.largest, 100 * p_only.at_end, 100 * pi_run.largest, 100 * pi_run.at_end,
              pi_run.largest / p_only.largest, pi_run.at_end / p_only.at_end);
  CHECK(p_only.broken == 0);
  CHECK(pi_run.broken == 0);
  CHECK(p_only.at_end > 0.03);  // the proportional controller's lag is real
  CHECK(pi_run.largest < 0.9 * p_only.largest);
  CHECK(pi_run.at_end < 0.25 * p_only.at_end);
  lab::EdgeConfinement<lab::FracturingSimulation> bad = held;
  CHECK_THROWS_WITH_AS(bad.set_integral_time(-1.0), doctest::Contains("integral_time"), InputError);
}

TEST_CASE("EdgeConfinement's flat jacks: each edge's loads are its target times its area, and the slab carries them") {
  // holed_slab() between two fixed frictionless faces, its edges under jacks at sigma_x 2 and sigma_y 4 MPa
  // ramped over 4 tau (tau four P-wave transits of the half-width), at half the critical step, damped 0.7
  lab::FracturingSimulation sim = holed_slab();
  const double sx = 2e6, sy = 4e6, t = 0.01, side = 0.04, a = 6e-3;
  const double tau = 4.0 * 0.02 / std::sqrt(15.64e9 / (2650.0 * 0.58));
  lab::EdgeConfinement<lab::FracturingSimulation> edges(
      sim,
      lab::ConfinementParameters{.sigma_x = sx, .sigma_y = sy, .width = side, .height = side, .thickness = t,
                                 .hold = lab::EdgeHold::jacks, .ramp_time = 4.0 * tau},
      lab::smooth_wall_material);
  sim.add_wall(PlaneWall::fixed(Vec3(0, 0, 0), Vec3::UnitZ(), lab::smooth_wall_material));
  sim.add_wall(PlaneWall::fixed(Vec3(0, 0, t), -Vec3::UnitZ(), lab::smooth_wall_material));
  const double dt = 0.5 * sim.timestep_limits().critical();
  sim.set_timestep(dt);
  sim.integrator().set_global_damping(0.7);
  edges.set_control_steps(std::max<std::uint64_t>(1, static_cast<std::uint64_t>(std::lround(tau / 20.0 / dt))));
  CHECK(sim.walls().size() == 2);  // the faces only: jacks are loads
  std::size_t carriers = 0;
  for (std::size_t k = 0; k < 4; ++k) {
    double area = 0.0;
    for (const auto& j : edges.jacks(k)) {
      area += j.area;
    }
    CHECK(area == testing::Relative(side * t).epsilon(1e-12));
    carriers += edges.jacks(k).size();
  }
  const auto run = [&](double time, const auto& each) {
    for (auto k = static_cast<std::uint64_t>(std::ceil(time / dt)); k > 0; --k) {
      each(sim.time());
      sim.step();
      edges.after_step(sim);
    }
  };
  const auto nothing = [](double) {};
  run(12.0 * tau, nothing);
  std::printf("EdgeConfinement's jacks: %zu particles carry the four edges; after 12 tau sigma_x %.6f MPa (target 2), "
              "sigma_y %.6f MPa (target 4)\n",
              carriers, edges.stress(0) / 1e6, edges.stress(1) / 1e6);
  CHECK(edges.stress(0) == testing::Relative(sx).epsilon(1e-12));
  CHECK(edges.stress(1) == testing::Relative(sy).epsilon(1e-12));
  // what the slab carries across its midlines x = 0 and y = 0 (both halves of each), compression positive
  const std::vector<double> along_y{0.5 * pi, 1.5 * pi}, along_x{0.0, pi};
  const auto carried = [&](const std::vector<double>& cuts) {
    return -2.0 * lab::hoop_profile(sim, 0, 0, 0.0, 0.03, 30, cuts, t).force_per_thickness(0, 0.03) / side;
  };
  const double at_rest_x = carried(along_y), at_rest_y = carried(along_x);
  std::printf("  the slab carries sigma_x %.4f MPa across x = 0, sigma_y %.4f MPa across y = 0 (the jacks: 2, 4)\n",
              at_rest_x / 1e6, at_rest_y / 1e6);
  CHECK(at_rest_x == testing::Relative(sx).epsilon(0.01));
  CHECK(at_rest_y == testing::Relative(sy).epsilon(0.01));

  // The hole pressurised to 8 MPa over 10 tau and held 4 tau: each half of the slab is held by its jack
  // against the pressure on its half of the wall, so a midline carries sigma H - 2 p a (per thickness);
  // the jacks stay at their targets.
  const lab::BoreholeWall<lab::FracturingSimulation> wall(sim, specimen::Hole{0.0, 0.0, a}, 0.0, t);
  edges.watch();
  const double p_end = 8e6, start = sim.time(), ramp = 10.0 * tau;
  run(14.0 * tau, [&](double now) { wall.press(sim, p_end * std::min(1.0, (now - start) / ramp), false); });
  const double expect_x = sx - 2.0 * p_end * a / side, expect_y = sy - 2.0 * p_end * a / side;
  const double pressed_x = carried(along_y), pressed_y = carried(along_x);
  std::printf("  the hole at 8 MPa: the slab carries %.4f MPa across x = 0 (sigma_x - 2 p a / H = %.4f), %.4f across "
              "y = 0 (%.4f); the jacks departed at most %.2g %% from their targets; %zu bonds broken\n",
              pressed_x / 1e6, expect_x / 1e6, pressed_y / 1e6, expect_y / 1e6, 100.0 * edges.excursion(),
              sim.bonds().size() - sim.intact_bond_count());
  CHECK(sim.bonds().size() == sim.intact_bond_count());
  CHECK(edges.excursion() < 1e-12);
  CHECK(std::abs(pressed_x - expect_x) < 0.02 * sx);
  CHECK(std::abs(pressed_y - expect_y) < 0.02 * sy);

  // a grain that comes off the slab: a jack lets go of a particle that lost all its bonds, and the
  // edge's other jacks take its area
  const auto index = sim.particles().index_by_id();
  const ParticleId loose = sim.loads()[edges.jacks(0).front().load].id;
  const Vec3 at = sim.particles().position()[index[loose]];
  const std::size_t cut = sim.break_bonds([&](const Vec3& xi, const Vec3& xj) { return xi == at || xj == at; });
  CHECK(cut > 0);
  for (int k = 0; k < 2 * static_cast<int>(std::lround(tau / 20.0 / dt)) + 2; ++k) {
    sim.step();
    edges.after_step(sim);
  }
  double worst = 0.0;  // each edge's areas against its own
  for (std::size_t k = 0; k < 4; ++k) {
    double held = 0.0;
    for (const auto& j : edges.jacks(k)) {
      held += j.area;
      if (sim.loads()[j.load].id == loose) {
        CHECK(j.area == 0.0);
        CHECK(sim.loads()[j.load].force.norm() == 0.0);
      }
    }
    worst = std::max(worst, std::abs(held / (side * t) - 1.0));
  }
  std::printf("  a particle of the -x edge cut loose (%zu bonds): %zu jacks let go (its own and any it leaves without a "
              "bond), its load %.3g N; each edge's jacks carry its area to %.2g\n",
              cut, edges.released(), sim.loads()[edges.jacks(0).front().load].force.norm(), worst);
  CHECK(edges.released() >= 1);
  CHECK(worst < 1e-12);
  CHECK(edges.stress(0) == testing::Relative(sx).epsilon(1e-12));

  // bad input is named
  CHECK_THROWS_WITH_AS((void)edges.wall(0), doctest::Contains("jacks"), InputError);
  lab::ConfinementParameters bad{.sigma_x = sx, .sigma_y = sy, .width = 0.2, .height = side, .thickness = t,
                                 .hold = lab::EdgeHold::jacks};
  CHECK_THROWS_WITH_AS(lab::EdgeConfinement<lab::FracturingSimulation>(sim, bad, lab::smooth_wall_material),
                       doctest::Contains("no particle lies within"), InputError);
  bad.width = side;
  bad.ramp_time = -1.0;
  CHECK_THROWS_WITH_AS(lab::EdgeConfinement<lab::FracturingSimulation>(sim, bad, lab::smooth_wall_material),
                       doctest::Contains("ConfinementParameters.ramp_time"), InputError);
  bad.ramp_time = 0.0;
  bad.patch = 0.0;
  CHECK_THROWS_WITH_AS(lab::EdgeConfinement<lab::FracturingSimulation>(sim, bad, lab::smooth_wall_material),
                       doctest::Contains("ConfinementParameters.patch"), InputError);
  bad.patch = 1e-3;
  bad.hold = static_cast<lab::EdgeHold>(7);
  CHECK_THROWS_WITH_AS(lab::EdgeConfinement<lab::FracturingSimulation>(sim, bad, lab::smooth_wall_material),
                       doctest::Contains("ConfinementParameters.hold = 7"), InputError);
}
