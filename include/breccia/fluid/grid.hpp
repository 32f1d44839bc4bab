#ifndef BRECCIA_FLUID_GRID_HPP
#define BRECCIA_FLUID_GRID_HPP

/// Unresolved CFD-DEM coupling on a structured Cartesian grid (DESIGN.md sec. 4).
///
/// The grid covers a box with nx x ny x nz equal cells (one cell through the thickness of a slab is
/// fine). Every `coupling_interval` DEM steps it
///  1. deposits the particles' volume into the cells. Each particle's volume is split between cells by
///     the product of its exact slab fractions along x, y and z (the share of the sphere's volume
///     between two planes: spherical caps). The weights of a particle add up to one, so the deposited
///     volume is the particles' volume to round-off; they vary smoothly as a particle crosses a face.
///     Parts of a sphere beyond the grid's faces go to the edge cell. The solid volume is then smoothed
///     by `smoothing_passes` passes of the (1/4, 1/2, 1/4) filter along each axis, mirrored at the faces,
///     which keeps the total (two passes: a spread of about one cell). alpha_l = 1 - V_solid / V_cell.
///  2. evaluates the drag law for every particle (beta_p = K/alpha_s at its interpolated alpha_l and slip)
///     and forms per cell K = sum_p w V_p beta_p / V_cell and the beta-weighted solid velocity v_s.
///  3. solves the fluid's mass balance, backward Euler over the interval dt_f:
///       V [alpha_l/K_f (p - p_old) + (alpha_l - alpha_l_old)] / dt_f + sum_faces q = Q
///     with the inertia-free momentum balance of the fluid (model A) giving the face fluxes:
///       0 = -alpha_l (grad p - rho_l g) - K (u_l - v_s) - R u_l,
///       alpha_l u_l = chi alpha_l v_s - lambda (grad p - rho_l g),
///       lambda = alpha_l^2 / (K + R), chi = K / (K + R), R = alpha_l mu_l / k_open.
///     In a packing R << K and the flux is Darcy-Forchheimer relative to the solid with the drag law's own
///     coefficient (Ergun's for Gidaspow's dense branch). R is the liquid's own viscous resistance at the
///     scale of a cell: k_open defaults to h^2 / (8 pi) with h = V_cell^(1/3), which makes a point force
///     F in an empty cell move the liquid at F / (8 pi mu h), as a Stokeslet moves it at distance h. It
///     keeps cells without particles (a borehole) finite and adds mu alpha_l / k_open to K, which in a
///     packing of millimetre grains in cells of a few millimetres is under 1 % of K.
///     Face mobilities are harmonic means of the cells'. K depends on the slip, so the step is repeated
///     (Picard, the slip relaxed geometrically, which solves a pure Forchheimer law in one pass) until
///     no cell's mobility changes by more than picard_tolerance. One symmetric positive definite sparse system per
///     pass (Eigen's SimplicialLDLT); the last pass's fluxes close the mass balance exactly.
///  4. gives each particle F_p = V_p beta_p (u_l(x_p) - v_p) - V_p grad p(x_p), where u_l and grad p are
///     interpolated with the particle's deposition weights. The coefficient, u_l and grad p are held
///     until the next solve; the slip uses the particle's velocity of every step. The fluid receives
///     the opposite force, cell by cell with the same weights (momentum_exchange()).
/// Boundaries: each face of the box is no-flow or at a fixed pressure; cells can be held at a fixed
/// pressure (a drained region); an inlet feeds a volumetric rate Q(t) (v_in A_in) into chosen cells,
/// split by cell volume or by given shares. Inflow, outflow (each face of the box and the fixed cells
/// apart) and stored volume are booked every solve (history()).
///
/// Intact rock and boreholes (set_cell_flow, add_node; docs/fluid.md):
///  - A cell given a matrix permeability k_m is intact rock: its liquid flows by Darcy's law through the
///    rock's own pores, alpha_l u_l = -(k / mu_l)(grad p - rho_l g) with k = k_m plus the cell's fracture
///    permeability along each axis (cracks smeared over the cell), and it stores phi_m V / K_f per pascal
///    (phi_m: the matrix porosity; the matrix's pores are rigid, so the rock's motion does not pump its
///    liquid). Its particles feel no drag; they carry the whole seepage force of the cell, -V_cell grad p,
///    shared by their volume (V_p / V_solid of the cell: Terzaghi's effective stress, Biot coefficient 1),
///    so the force is the one the flux that flows through the cell needs, and the drag law is not asked.
///    A face between two matrix cells adds the mean of their fracture mobilities to the harmonic mean of
///    their matrices' (a band of cracked cells carries its flow in parallel); a face between a matrix
///    cell and a packing takes the harmonic mean of the two whole mobilities (a crack hands its liquid
///    to the packing, in series).
///  - A node is a set of cells with one pressure: a borehole, whose liquid is one compressible volume,
///    with an extra volume V_x stored at the same pressure (the injection system's lines and pump):
///      (V_liquid + V_x) / K_f dp/dt = Q_in - Q_out - dV_liquid/dt,
///    one unknown of the implicit solve. Its pressure gradient is zero, and so is the gradient a
///    neighbouring cell takes from their common face: the drop from the node's pressure to the rock's at
///    the wall is the wall's load (the wall's particles carry it; lab/borehole.hpp), and is not counted a
///    second time as a seepage force. Nor as a drag: the liquid velocity the drag sees in a node's
///    cells and across its wall is the cells' own momentum balance's (the particles' in the node).
///  - A node's liquid cavitates: where a solve would take its pressure below cavitation_pressure (the
///    volume the node gains, by a crack opening or a withdrawal, outgrowing the liquid's expansion), the
///    node is held at that pressure and the deficit is vapour (Node::vapour). While vapour is left, the
///    node stays there, the liquid that comes in fills it first, and the pressure rises again once it
///    is gone. Unsteady solves only. The balance: injected = stored + leaked - vapour.

#include "breccia/core/archive.hpp"
#include "breccia/core/concepts.hpp"
#include "breccia/core/error.hpp"
#include "breccia/core/particles.hpp"
#include "breccia/core/types.hpp"

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <limits>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

namespace breccia::fluid {

/// The liquid (defaults: water at 20 C).
struct FluidProperties {
  double density = 1000.0;      ///< rho_l (kg/m^3)
  double viscosity = 1e-3;      ///< mu_l (Pa s)
  double bulk_modulus = 2.2e9;  ///< K_f (Pa)
};

enum class FaceCondition : std::uint8_t { no_flow, fixed_pressure };

/// Condition on one face of the grid's box.
struct FaceBoundary {
  FaceCondition condition = FaceCondition::no_flow;
  double pressure = 0.0;  ///< for fixed_pressure (Pa)
};

/// The six faces, in the order of GridParameters::faces.
enum class Face : std::uint8_t { x_minus, x_plus, y_minus, y_plus, z_minus, z_plus };

struct GridParameters {
  Vec3 lower = Vec3::Zero();   ///< corner of the box (m)
  Vec3 upper = Vec3::Ones();   ///< opposite corner (m)
  std::array<int, 3> cells{1, 1, 1};
  FluidProperties fluid;
  std::uint32_t coupling_interval = 10;  ///< DEM steps per fluid solve
  std::array<FaceBoundary, 6> faces{};   ///< by Face; default no-flow everywhere
  int smoothing_passes = 2;              ///< passes of the (1/4, 1/2, 1/4) filter on the solid volume
  int picard_iterations = 12;            ///< at most, per solve
  double picard_tolerance = 1e-3;        ///< stop when no cell's mobility changes by more than this
  double open_permeability = 0.0;        ///< k_open (m^2); 0: V_cell^(2/3) / (8 pi)
  Vec3 gravity = Vec3::Zero();           ///< acting on the fluid (m/s^2): hydrostatic pressure, buoyancy
  double min_fluid_fraction = 0.05;      ///< alpha_l is clipped here (overlapping particles)
  double initial_pressure = 0.0;         ///< Pa
  bool steady = false;                   ///< drop storage and porosity change (needs a fixed pressure)
  /// Pa: cracks opening in matrix cells at or below this pressure fill with vapour, not liquid (CellFlow);
  /// a node's pressure does not fall below it (its liquid cavitates: Node::vapour)
  double cavitation_pressure = 0.0;
  /// Whether a matrix cell's cracks draw liquid as they open (CellFlow::crack_volume's growth). With it
  /// the cell's pressure follows its cracks between solves too: set_crack_volumes, called every step,
  /// lowers it by K_f dV / (S V) (S = phi_m + V_crack / V now, as the solve's storage; the liquid
  /// expanding into the room the cracks gained) and brings its particles' seepage force up to date, so the cracks'
  /// liquid pays for their opening step by step; the next solve takes the same volume as a demand. Off
  /// by default (docs/fluid.md): without it the cracks' liquid pushes with a pressure that their opening
  /// does not lower, and a fracture running through tight rock gains energy from nowhere.
  bool crack_storage = false;
  /// The Reynolds number Re_c = rho v w / mu of a crack's flow at which its inertial loss equals its
  /// viscous one: a matrix cell's cracks carry -grad p = (12 mu / w^2) v (1 + Re / Re_c) (Forchheimer's
  /// law in a crack of aperture w, mean speed v; their smeared permeability taken as the cubic law's
  /// divided by 1 + Re / Re_c). Rough rock fractures lose 10 % of the cubic law's flow near Re = 20
  /// (Zimmerman, Al-Yaarubi, Pain and Grattoni 2004), which makes Re_c about 180. 0 (the default): the
  /// cubic law at any speed; with 180 the hydraulic-fracturing cases went unstable by the borehole's
  /// wall at their peak (docs/fluid.md), which is not yet understood.
  double fracture_critical_reynolds = 0.0;
};

/// How the liquid crosses one cell (set_cell_flow). The default is a packing: the liquid flows through the
/// particles' pore space against the drag law.
struct CellFlow {
  /// m^2; > 0 makes the cell intact rock (Darcy's law through its own pores, no drag law); 0: a packing.
  double matrix_permeability = 0.0;
  /// The matrix's pore fraction, in (0, 1]: its storage phi_m V / K_f per pascal (matrix cells only).
  double matrix_porosity = 0.0;
  /// m^2 added to a matrix cell's permeability along x, y and z: its cracks, smeared over the cell.
  Vec3 fracture_permeability = Vec3::Zero();
  /// m^3 of open cracks in a matrix cell, at most the cell's volume: stored liquid beside the pores; with
  /// GridParameters::crack_storage its growth since the last solve takes liquid as a packing's growth of
  /// pore volume does.
  double crack_volume = 0.0;

  [[nodiscard]] bool matrix() const noexcept { return matrix_permeability > 0.0; }
  template <class Archive, class Self>
  static void fields(Archive& a, Self& s) {
    a(s.matrix_permeability, s.matrix_porosity, s.fracture_permeability, s.crack_volume);
  }
};

/// A node (add_node): cells that share one pressure, with an extra volume stored at it, and its balance.
struct Node {
  std::vector<std::size_t> cells;
  double extra_volume = 0.0;  ///< V_x (m^3)
  double pressure = 0.0;      ///< after the last solve (Pa)
  double inflow = 0.0;        ///< the inlet's rate into the node's cells at the last solve (m^3/s)
  double leak_rate = 0.0;     ///< out of the node's cells into the others and out of the box at the last solve (m^3/s)
  double injected = 0.0;      ///< cumulative inflow (m^3)
  double leaked = 0.0;        ///< cumulative leak (m^3)
  double stored = 0.0;        ///< cumulative: compression of the node's liquid and of V_x, plus its gain of volume (m^3)
  /// The vapour in it now (m^3): while above 0 its pressure is GridParameters::cavitation_pressure.
  /// injected = stored + leaked - vapour.
  double vapour = 0.0;
  template <class Archive, class Self>
  static void fields(Archive& a, Self& s) {
    a(s.cells, s.extra_volume, s.pressure, s.inflow, s.leak_rate, s.injected, s.leaked, s.stored, s.vapour);
  }
};

/// What one solve booked.
struct CouplingRecord {
  double time = 0.0;            ///< end of the interval (s)
  double interval = 0.0;        ///< dt_f (s)
  double inlet_pressure = 0.0;  ///< mean over the inlet cells, weighted by their shares of the inflow (Pa)
  double inflow = 0.0;          ///< Q at time (m^3/s)
  double outflow = 0.0;         ///< through fixed-pressure faces and into fixed cells (m^3/s)
  std::array<double, 6> face_outflow{};  ///< the part through each face of the box, by Face (m^3/s)
  double fixed_cell_outflow = 0.0;       ///< the part into fixed cells (m^3/s)
  double injected = 0.0;        ///< cumulative (m^3)
  double drained = 0.0;         ///< cumulative outflow (m^3)
  double stored = 0.0;          ///< cumulative: compression of the liquid plus gain of pore volume (m^3)
  double vapour = 0.0;          ///< in the nodes now (m^3): injected = stored + drained - vapour
  /// cumulative work of the inlets and the fixed pressures on the liquid (J): the sum over the solves of
  /// dt_f (sum_c Q_c p_c - sum p_b q_out), the inflow at its cells' pressures less the outflow at the
  /// pressures it leaves at (fixed-pressure faces and fixed cells). All the energy the liquid can give
  /// the particles comes from it and from its compression at the start (Grid::compression_energy).
  double supplied_work = 0.0;
  int picard_iterations = 0;

  template <class Archive, class Self>
  static void fields(Archive& a, Self& s) {
    a(s.time, s.interval, s.inlet_pressure, s.inflow, s.outflow, s.face_outflow, s.fixed_cell_outflow, s.injected,
      s.drained, s.stored, s.vapour, s.supplied_work, s.picard_iterations);
  }
};

class Grid {
 public:
  static constexpr bool enabled = true;
  static constexpr int max_span = 3;  ///< cells a particle may cover along one axis
  static constexpr std::size_t none = std::numeric_limits<std::size_t>::max();
  static constexpr std::uint32_t no_node = std::numeric_limits<std::uint32_t>::max();

  explicit Grid(GridParameters p) : p_(std::move(p)) {
    for (int a = 0; a < 3; ++a) {
      const std::string axis(1, static_cast<char>('x' + a));
      require_finite("GridParameters.lower." + axis, p_.lower[a]);
      require_finite("GridParameters.upper." + axis, p_.upper[a]);
      if (!(p_.upper[a] > p_.lower[a])) {
        throw InputError("breccia: GridParameters.upper." + axis + " = " + detail::format_number(p_.upper[a]) +
                         " must exceed lower." + axis + " = " + detail::format_number(p_.lower[a]));
      }
      require_in_range("GridParameters.cells." + axis, p_.cells[static_cast<std::size_t>(a)], 1, 1e7, true, true);
      n_[a] = static_cast<std::size_t>(p_.cells[static_cast<std::size_t>(a)]);
      h_[a] = (p_.upper[a] - p_.lower[a]) / static_cast<double>(n_[a]);
      require_finite("GridParameters.gravity." + axis, p_.gravity[a]);
    }
    require_positive("GridParameters.fluid.density", p_.fluid.density);
    require_positive("GridParameters.fluid.viscosity", p_.fluid.viscosity);
    require_positive("GridParameters.fluid.bulk_modulus", p_.fluid.bulk_modulus);
    require_in_range("GridParameters.coupling_interval", p_.coupling_interval, 1, 1e9, true, true);
    require_in_range("GridParameters.smoothing_passes", p_.smoothing_passes, 0, 20, true, true);
    require_in_range("GridParameters.picard_iterations", p_.picard_iterations, 1, 1000, true, true);
    require_in_range("GridParameters.picard_tolerance", p_.picard_tolerance, 0.0, 1.0, false, true);
    require_non_negative("GridParameters.open_permeability", p_.open_permeability);
    require_in_range("GridParameters.min_fluid_fraction", p_.min_fluid_fraction, 0.0, 1.0, false, false);
    require_non_negative("GridParameters.fracture_critical_reynolds", p_.fracture_critical_reynolds);
    require_finite("GridParameters.fracture_critical_reynolds", p_.fracture_critical_reynolds);
    require_finite("GridParameters.initial_pressure", p_.initial_pressure);
    require_finite("GridParameters.cavitation_pressure", p_.cavitation_pressure);
    for (std::size_t f = 0; f < 6; ++f) {
      require_finite("GridParameters.faces[" + std::to_string(f) + "].pressure", p_.faces[f].pressure);
    }
    k_open_ = p_.open_permeability > 0.0 ? p_.open_permeability : std::pow(h_.prod(), 2.0 / 3.0) / (8.0 * pi);
    const std::size_t cells = n_[0] * n_[1] * n_[2];
    pressure_.assign(cells, p_.initial_pressure);
    fixed_.assign(cells, 0);
    fluid_fraction_.assign(cells, 1.0);
    old_fraction_.assign(cells, 1.0);
    solid_volume_.assign(cells, 0.0);
    drag_.assign(cells, 0.0);
    solid_velocity_.assign(cells, Vec3::Zero());
    velocity_.assign(cells, Vec3::Zero());
    gradient_.assign(cells, Vec3::Zero());
    exchange_.assign(cells, Vec3::Zero());
    inlet_share_.assign(cells, 0.0);
    cell_flow_.assign(cells, CellFlow{});
    node_of_.assign(cells, no_node);
    raw_solid_.assign(cells, 0.0);
    old_held_.assign(cells, 1.0);
    old_matrix_.assign(cells, 0);
    crack_change_.assign(cells, 0.0);
    for (std::size_t c = 0; c < cells; ++c) {
      gradient_[c] = p_.fluid.density * p_.gravity;  // hydrostatic until the first solve
    }
  }

  // ------------------------------------------------------------ geometry

  [[nodiscard]] const GridParameters& parameters() const noexcept { return p_; }
  [[nodiscard]] std::size_t cell_count() const noexcept { return pressure_.size(); }
  [[nodiscard]] std::array<std::size_t, 3> dimensions() const noexcept { return {n_[0], n_[1], n_[2]}; }
  [[nodiscard]] Vec3 cell_size() const noexcept { return h_; }
  [[nodiscard]] double cell_volume() const noexcept { return h_.prod(); }
  [[nodiscard]] double open_permeability() const noexcept { return k_open_; }
  [[nodiscard]] std::size_t index(std::size_t i, std::size_t j, std::size_t k) const noexcept {
    return i + n_[0] * (j + n_[1] * k);
  }
  [[nodiscard]] std::array<std::size_t, 3> ijk(std::size_t c) const noexcept {
    return {c % n_[0], (c / n_[0]) % n_[1], c / (n_[0] * n_[1])};
  }
  [[nodiscard]] Vec3 centre(std::size_t c) const noexcept {
    const auto [i, j, k] = ijk(c);
    return p_.lower + Vec3((static_cast<double>(i) + 0.5) * h_.x(), (static_cast<double>(j) + 0.5) * h_.y(),
                           (static_cast<double>(k) + 0.5) * h_.z());
  }
  /// The cell holding x, or none outside the box (its upper faces belong to the last cells).
  [[nodiscard]] std::size_t cell_of(const Vec3& x) const noexcept {
    std::array<std::size_t, 3> at{};
    for (int a = 0; a < 3; ++a) {
      if (!(x[a] >= p_.lower[a] && x[a] <= p_.upper[a])) {
        return none;
      }
      at[static_cast<std::size_t>(a)] = std::min(n_[a] - 1, static_cast<std::size_t>((x[a] - p_.lower[a]) / h_[a]));
    }
    return index(at[0], at[1], at[2]);
  }
  /// Cells whose centre satisfies pred(centre).
  template <class Predicate>
  [[nodiscard]] std::vector<std::size_t> cells_where(Predicate&& pred) const {
    std::vector<std::size_t> out;
    for (std::size_t c = 0; c < cell_count(); ++c) {
      if (pred(centre(c))) {
        out.push_back(c);
      }
    }
    return out;
  }

  // ------------------------------------------------------------ boundaries and sources

  /// Feeds rate(t) (m^3/s) into cells, split by volume (equal cells: equally). Replaces an earlier inlet.
  void set_inlet(std::vector<std::size_t> cells, std::function<double(double)> rate) {
    std::vector<double> shares(cells.size(), 1.0);
    set_inlet(std::move(cells), std::move(shares), std::move(rate));
  }

  /// Feeds rate(t) (m^3/s) into cells, cell cells[k] taking the part shares[k] / sum(shares) (a cell
  /// listed twice takes both parts): an inlet that covers cells in part, such as a borehole's section
  /// over the cells it crosses. Replaces an earlier inlet.
  void set_inlet(std::vector<std::size_t> cells, std::vector<double> shares, std::function<double(double)> rate) {
    check_cells("set_inlet", cells);
    if (cells.empty()) {
      throw InputError("breccia: Grid::set_inlet: the inlet needs at least one cell");
    }
    if (shares.size() != cells.size()) {
      throw InputError("breccia: Grid::set_inlet: " + std::to_string(shares.size()) + " shares for " +
                       std::to_string(cells.size()) + " cells");
    }
    if (!rate) {
      throw InputError("breccia: Grid::set_inlet: the rate function is empty");
    }
    double total = 0.0;
    for (std::size_t k = 0; k < cells.size(); ++k) {
      require_positive("Grid::set_inlet shares[" + std::to_string(k) + "]", shares[k]);
      if (fixed_[cells[k]] != 0) {
        throw InputError("breccia: Grid::set_inlet: cell " + std::to_string(cells[k]) + " is held at a fixed pressure");
      }
      total += shares[k];
    }
    std::fill(inlet_share_.begin(), inlet_share_.end(), 0.0);
    for (std::size_t k = 0; k < cells.size(); ++k) {
      inlet_share_[cells[k]] += shares[k] / total;
    }
    inlet_cells_ = std::move(cells);
    std::sort(inlet_cells_.begin(), inlet_cells_.end());
    inlet_cells_.erase(std::unique(inlet_cells_.begin(), inlet_cells_.end()), inlet_cells_.end());
    rate_ = std::move(rate);
  }

  /// Holds cells at pressure (Pa) from now on; what flows into them counts as outflow.
  void fix_pressure(const std::vector<std::size_t>& cells, double pressure) {
    check_cells("fix_pressure", cells);
    require_finite("Grid::fix_pressure pressure", pressure);
    for (const std::size_t c : cells) {
      if (inlet_share_[c] > 0.0) {
        throw InputError("breccia: Grid::fix_pressure: cell " + std::to_string(c) + " is an inlet cell");
      }
      if (node_of_[c] != no_node) {
        throw InputError("breccia: Grid::fix_pressure: cell " + std::to_string(c) + " belongs to node " +
                         std::to_string(node_of_[c]));
      }
      fixed_[c] = 1;
      pressure_[c] = pressure;
    }
    pattern_ready_ = false;
  }


  /// How the liquid crosses each cell from the next solve on (CellFlow: a packing, or intact rock with its
  /// matrix and fracture permeabilities), one entry per cell. A program that follows the rock's damage
  /// calls it again as bonds break (lab::RockFlow does).
  void set_cell_flow(std::vector<CellFlow> flow) {
    if (flow.size() != cell_count()) {
      throw InputError("breccia: Grid::set_cell_flow: " + std::to_string(flow.size()) + " entries for " +
                       std::to_string(cell_count()) + " cells");
    }
    for (std::size_t c = 0; c < flow.size(); ++c) {
      const CellFlow& f = flow[c];
      const std::string at = "Grid::set_cell_flow cell " + std::to_string(c);
      require_non_negative(at + " matrix_permeability", f.matrix_permeability);
      require_finite(at + " matrix_permeability", f.matrix_permeability);
      for (int a = 0; a < 3; ++a) {
        require_non_negative(at + " fracture_permeability." + std::string(1, static_cast<char>('x' + a)),
                             f.fracture_permeability[a]);
        require_finite(at + " fracture_permeability." + std::string(1, static_cast<char>('x' + a)),
                       f.fracture_permeability[a]);
      }
      require_non_negative(at + " crack_volume", f.crack_volume);
      require_finite(at + " crack_volume", f.crack_volume);
      if (f.matrix()) {
        require_in_range(at + " matrix_porosity", f.matrix_porosity, 0.0, 1.0, false, true);
        if (f.crack_volume > cell_volume()) {
          throw InputError("breccia: " + at + " crack_volume = " + detail::format_number(f.crack_volume) +
                           " m^3 exceeds the cell's volume " + detail::format_number(cell_volume()) + " m^3");
        }
      }
    }
    cell_flow_ = std::move(flow);
  }
  [[nodiscard]] std::span<const CellFlow> cell_flow() const noexcept { return cell_flow_; }

  /// The matrix cells' crack volumes now (m^3 per cell, in [0, V_cell]; other cells' entries are not
  /// read), between solves: with GridParameters::crack_storage each matrix cell's pressure follows its
  /// cracks' growth since the last solve, p_now = p - K_f dV / (S V) with S = phi_m + V_crack / V now
  /// (the next solve's storage, so that without flow it finds the same pressure), and not below the
  /// cavitation pressure (the cracks' further room is vapour; a cell at or below it at the solve keeps
  /// its pressure); its particles' seepage force takes the change of the gradient (pressure_change()). Call it every step, after the particles moved, with the same volumes as
  /// CellFlow::crack_volume measures; the next solve books the growth as the cell's demand. Without
  /// crack_storage it sets the volumes and changes nothing else.
  void set_crack_volumes(const ParticleStore& particles, std::span<const double> volume) {
    if (volume.size() != cell_count()) {
      throw InputError("breccia: Grid::set_crack_volumes: " + std::to_string(volume.size()) + " volumes for " +
                       std::to_string(cell_count()) + " cells");
    }
    for (std::size_t c = 0; c < cell_count(); ++c) {
      if (!cell_flow_[c].matrix()) {
        continue;
      }
      if (!(volume[c] >= 0.0 && volume[c] <= cell_volume())) {
        throw InputError("breccia: Grid::set_crack_volumes: cell " + std::to_string(c) + " crack volume " +
                         detail::format_number(volume[c]) + " m^3 is outside [0, " +
                         detail::format_number(cell_volume()) + "] (the cell's volume)");
      }
      cell_flow_[c].crack_volume = volume[c];
    }
    if (!p_.crack_storage || p_.steady || !initialised_ || mobility_.size() != cell_count()) {
      return;
    }
    bool any = false, was = false;
    for (std::size_t c = 0; c < cell_count(); ++c) {
      was = was || crack_change_[c] != 0.0;
      double dp = 0.0;
      if (tracks_cracks(c) && pressure_[c] > p_.cavitation_pressure) {
        const double gain = stored_fraction(c) - old_held_[c];
        dp = std::max(-p_.fluid.bulk_modulus * gain / stored_fraction(c), p_.cavitation_pressure - pressure_[c]);
      }
      crack_change_[c] = dp;
      any = any || dp != 0.0;
    }
    if ((!any && !was) || particles.structure_version() != deposited_version_ || weights_.size() != particles.size()) {
      return;  // nothing changed, or particles the grid has not placed yet (the next force evaluation does)
    }
    std::vector<Vec3>& change = crack_gradient_;
    change.resize(cell_count());
    for (std::size_t c = 0; c < cell_count(); ++c) {
      change[c] = gradient_change(c, crack_change_);
    }
    for (std::size_t p = 0; p < particles.size(); ++p) {
      if (weights_[p].count[0] == 0) {
        continue;
      }
      Vec3 gradient = Vec3::Zero();
      for_cells(weights_[p], [&](std::size_t c, double weight) { gradient += weight * seepage_scale(c) * change[c]; });
      const double r = particles.radius()[p];
      carried_[p].crack_force = -(4.0 / 3.0 * pi * r * r * r) * gradient;
    }
  }
  /// Each cell's pressure change since the last solve from its cracks' growth (Pa; set_crack_volumes).
  [[nodiscard]] std::span<const double> pressure_change() const noexcept { return crack_change_; }

  /// Makes cells one node (a borehole): one pressure for all of them, set to their mean volume-weighted
  /// pressure now, and an extra volume V_x (m^3, >= 0; the injection system) stored at it. A cell belongs to
  /// one node at most and is not fixed. Returns the node's index (nodes()).
  std::size_t add_node(std::vector<std::size_t> cells, double extra_volume) {
    check_cells("add_node", cells);
    require_non_negative("Grid::add_node extra_volume", extra_volume);
    require_finite("Grid::add_node extra_volume", extra_volume);
    if (cells.empty()) {
      throw InputError("breccia: Grid::add_node: a node needs at least one cell");
    }
    std::sort(cells.begin(), cells.end());
    cells.erase(std::unique(cells.begin(), cells.end()), cells.end());
    double mean = 0.0;
    for (const std::size_t c : cells) {
      if (fixed_[c] != 0) {
        throw InputError("breccia: Grid::add_node: cell " + std::to_string(c) + " is held at a fixed pressure");
      }
      if (node_of_[c] != no_node) {
        throw InputError("breccia: Grid::add_node: cell " + std::to_string(c) + " belongs to node " +
                         std::to_string(node_of_[c]) + " already");
      }
      mean += pressure_[c] / static_cast<double>(cells.size());
    }
    const auto index = static_cast<std::uint32_t>(nodes_.size());
    for (const std::size_t c : cells) {
      node_of_[c] = index;
      pressure_[c] = mean;
    }
    Node node;
    node.cells = std::move(cells);
    node.extra_volume = extra_volume;
    node.pressure = mean;
    nodes_.push_back(std::move(node));
    pattern_ready_ = false;
    return index;
  }
  /// The nodes, in the order add_node made them, with their pressures and balances after the last solve.
  [[nodiscard]] std::span<const Node> nodes() const noexcept { return nodes_; }
  /// The node of each cell (no_node for most).
  [[nodiscard]] std::span<const std::uint32_t> node_of() const noexcept { return node_of_; }

  // ------------------------------------------------------------ state

  [[nodiscard]] std::span<const double> pressure() const noexcept { return pressure_; }
  [[nodiscard]] std::span<const double> fluid_fraction() const noexcept { return fluid_fraction_; }
  /// Solid volume per cell after smoothing (m^3).
  [[nodiscard]] std::span<const double> solid_volume() const noexcept { return solid_volume_; }
  /// Interstitial liquid velocity u_l per cell (m/s).
  [[nodiscard]] std::span<const Vec3> velocity() const noexcept { return velocity_; }
  /// Beta-weighted solid velocity per cell (m/s).
  [[nodiscard]] std::span<const Vec3> solid_velocity() const noexcept { return solid_velocity_; }
  /// The particle whose drag relaxes its velocity fastest at the coefficients now held: its id and its
  /// relaxation time tau_p = m_p / (V_p beta_p) (s; infinite when no particle feels drag). The explicit
  /// drag update is stable only for dt < 2 tau_p; the Simulation takes it into its time-step limits and
  /// stops a run whose step exceeds it (core/timestep.hpp).
  struct DragRelaxation {
    double time = infinity;
    ParticleId id = 0;
    template <class Archive, class Self>
    static void fields(Archive& a, Self& s) {
      a(s.time, s.id);
    }
  };
  [[nodiscard]] const DragRelaxation& drag_relaxation() const noexcept { return relaxation_; }

  /// Momentum-exchange coefficient K = sum_p w V_p beta_p / V_cell per cell (kg m^-3 s^-1).
  [[nodiscard]] std::span<const double> drag_coefficient() const noexcept { return drag_; }
  /// Pressure gradient per cell (Pa/m), as the particles feel it.
  [[nodiscard]] std::span<const Vec3> pressure_gradient() const noexcept { return gradient_; }
  /// Force on the liquid from the particles per cell at the last solve (N): minus the particles' forces.
  [[nodiscard]] std::span<const Vec3> momentum_exchange() const noexcept { return exchange_; }
  /// Sum of the fluid forces on the particles at the last solve (N).
  [[nodiscard]] const Vec3& particle_force_sum() const noexcept { return force_sum_; }
  /// Volume flux out of each cell through each of its faces at the last solve, by Face order (m^3/s;
  /// a face inside the box has the same flux with opposite signs in its two cells; no-flow faces 0).
  [[nodiscard]] std::span<const std::array<double, 6>> face_flux() const noexcept { return face_flux_; }
  /// The mobility of each cell along x, y and z: alpha_l^2 / (K + R) in a packing, k / mu_l in a matrix
  /// cell (m^2 Pa^-1 s^-1); empty before the first solve.
  [[nodiscard]] std::span<const Vec3> mobility() const noexcept { return mobility_; }
  [[nodiscard]] std::span<const std::uint8_t> fixed_cells() const noexcept { return fixed_; }
  [[nodiscard]] std::span<const std::size_t> inlet_cells() const noexcept { return inlet_cells_; }
  [[nodiscard]] const std::vector<CouplingRecord>& history() const noexcept { return history_; }

  /// The liquid's energy books, for Simulation::set_energy_check. supplied_work(): the inlets' and fixed
  /// pressures' work on the liquid since the start (J; CouplingRecord::supplied_work of the last solve).
  /// compression_energy(): the elastic energy of the liquid now, sum over the free cells of
  /// S V p^2 / (2 K_f) (S: the share that stores liquid) and over the nodes of V_x p^2 / (2 K_f) (J).
  /// What the liquid gives the particles, over any span, is at most the work supplied over it plus the
  /// compression energy at its start: viscous and drag losses only take from it.
  [[nodiscard]] double supplied_work() const noexcept { return history_.empty() ? 0.0 : history_.back().supplied_work; }
  [[nodiscard]] double compression_energy() const noexcept {
    double e = 0.0;
    const double k2 = 2.0 * p_.fluid.bulk_modulus;
    for (std::size_t c = 0; c < cell_count(); ++c) {
      if (fixed_[c] == 0) {
        e += cell_volume() * stored_fraction(c) * pressure_[c] * pressure_[c] / k2;
      }
    }
    for (const Node& node : nodes_) {
      e += node.extra_volume * node.pressure * node.pressure / k2;
    }
    return e;
  }
  /// What the energy books leave out, in a sentence ("" when nothing): the liquid's weight, whose work
  /// (buoyancy, the liquid's own fall) they do not book.
  [[nodiscard]] std::string energy_books_omit() const {
    return p_.gravity.squaredNorm() > 0.0 ? std::string("the liquid's weight (GridParameters::gravity), whose work the "
                                                        "fluid grid's energy books do not hold")
                                          : std::string();
  }
  /// What the liquid does to one particle, as the grid applies it between solves.
  struct ParticleFluid {
    bool coupled = false;            ///< its centre lies in the grid (otherwise all below are zero)
    double fluid_fraction = 0.0;     ///< alpha_l at the particle (interpolated from the cells)
    Vec3 liquid_velocity = Vec3::Zero();  ///< u_l at the particle (m/s), from its packing cells alone (0 in matrix cells)
    Vec3 slip = Vec3::Zero();        ///< u_l - v_p (m/s), v_p now
    Vec3 drag = Vec3::Zero();        ///< V_p beta_p (u_l - v_p) (N): the drag law's force (0 in matrix cells)
    Vec3 seepage = Vec3::Zero();     ///< the pressure's force: -V_p grad p in a packing, its share of
                                     ///< -V_cell grad p + V_liquid rho g in a matrix cell (N)
    [[nodiscard]] Vec3 force() const { return drag + seepage; }  ///< all the liquid's force on it (N)
  };
  /// Each particle's fluid quantities now, in the particles' storage order (particles: the store the
  /// grid is coupled to). Before the first force evaluation, or after particles were added, removed or
  /// reordered, the grid has not placed them yet: InputError (step once, or call solve_now).
  [[nodiscard]] std::vector<ParticleFluid> particle_fluid(const ParticleStore& particles) const {
    if (!initialised_ || weights_.size() != particles.size() || carried_.size() != particles.size() ||
        particles.structure_version() != deposited_version_) {
      throw InputError("breccia: fluid::Grid::particle_fluid: the grid has not placed these " +
                       std::to_string(particles.size()) +
                       " particles yet (it holds " + std::to_string(weights_.size()) +
                       "); step the simulation once, or call solve_now, first");
    }
    const auto v = particles.velocity();
    std::vector<ParticleFluid> out(particles.size());
    for (std::size_t p = 0; p < particles.size(); ++p) {
      if (weights_[p].count[0] == 0) {
        continue;
      }
      const Carried& k = carried_[p];
      ParticleFluid& f = out[p];
      f.coupled = true;
      f.fluid_fraction = interpolate(weights_[p], fluid_fraction_);
      f.liquid_velocity = k.fluid_velocity;
      f.slip = k.fluid_velocity - v[p];
      f.drag = k.coefficient * f.slip;
      f.seepage = k.pressure_force + k.crack_force;
    }
    return out;
  }
  /// Particles whose centre lies outside the box at the last deposit (they feel no fluid).
  [[nodiscard]] std::size_t uncoupled_particles() const noexcept { return uncoupled_; }
  /// Solves so far (the first call only initialises).
  [[nodiscard]] std::size_t solves() const noexcept { return history_.size(); }

  /// The grid's state for checkpoints (core/archive.hpp): pressures, fractions, the cells' and the
  /// particles' coupling data held between solves, fixed and inlet cells, the booked history and the
  /// coupling clock. The parameters and the inlet's rate function belong to the program, which makes
  /// the grid the same way before it restores; a checkpoint of a grid with other dimensions is refused.
  /// The sparse factorisation is analysed afresh after a restore, to the same result.
  template <class Archive, class Self>
  static void fields(Archive& a, Self& s) {
    std::array<std::uint64_t, 3> dims{s.n_[0], s.n_[1], s.n_[2]};
    a(dims);
    if constexpr (!std::is_const_v<Self>) {
      if (dims[0] != s.n_[0] || dims[1] != s.n_[1] || dims[2] != s.n_[2]) {
        a.fail("was written with a fluid grid of " + std::to_string(dims[0]) + " x " + std::to_string(dims[1]) + " x " +
               std::to_string(dims[2]) + " cells; this one has " + std::to_string(s.n_[0]) + " x " +
               std::to_string(s.n_[1]) + " x " + std::to_string(s.n_[2]));
      }
    }
    a(s.pressure_, s.fluid_fraction_, s.old_fraction_, s.solid_volume_, s.raw_solid_, s.drag_, s.mobility_,
      s.inlet_share_, s.solid_velocity_, s.velocity_, s.gradient_, s.exchange_, s.carry_, s.fixed_, s.inlet_cells_,
      s.weights_, s.carried_, s.slip_, s.history_, s.relaxation_, s.force_sum_, s.cell_flow_, s.old_held_, s.old_matrix_, s.node_of_, s.nodes_,
      s.crack_change_, s.crack_speed_, s.deposited_version_, s.steps_since_, s.uncoupled_, s.last_time_, s.initialised_, s.exchange_due_);
    if constexpr (!std::is_const_v<Self>) {
      s.check_restored(a);
      s.pattern_ready_ = false;  // the free-cell numbering and the factorisation's analysis are redone
    }
  }

  // ------------------------------------------------------------ the policy

  /// Called by the Simulation in every force evaluation; `advance` is true in a time step.
  template <class Drag>
  void couple(ParticleStore& particles, const Drag& drag, double time, double dt, bool advance) {
    (void)dt;
    if (!initialised_) {
      deposit(particles);
      old_fraction_ = fluid_fraction_;
      hold_now();
      slip_.assign(particles.size(), 0.0);
      coefficients(particles, drag);
      last_time_ = time;
      initialised_ = true;
      steps_since_ = 0;
      exchange_due_ = true;
    } else if (particles.structure_version() != deposited_version_ || weights_.size() != particles.size()) {
      // particles added, removed or reordered: per-particle data is rebuilt, the fluid state kept
      deposit(particles);
      slip_.assign(particles.size(), 0.0);
      coefficients(particles, drag);
      exchange_due_ = true;
    }
    if (advance && steps_since_ >= p_.coupling_interval) {
      solve(particles, drag, time);
      steps_since_ = 0;
    }
    apply(particles);
    if (advance) {
      ++steps_since_;
    }
  }

  /// Deposits the particles, then solves from the last solve's time to `time` (the DEM-free use: tests,
  /// a fixed bed). The first call initialises instead.
  template <class Drag>
  void solve_now(ParticleStore& particles, const Drag& drag, double time) {
    if (!initialised_) {
      couple(particles, drag, time, 0.0, false);
      return;
    }
    solve(particles, drag, time);
    apply(particles);
  }

 private:
  struct Weights {
    std::array<std::uint32_t, 3> first{};   ///< first cell index along each axis
    std::array<std::uint8_t, 3> count{};    ///< cells along each axis (0: particle not coupled)
    std::array<std::array<double, max_span>, 3> w{};
    template <class Archive, class Self>
    static void fields(Archive& a, Self& s) {
      a(s.first, s.count, s.w);
    }
  };
  struct Carried {                          ///< what a particle keeps between solves
    double coefficient = 0.0;               ///< V_p beta_p (kg/s)
    Vec3 fluid_velocity = Vec3::Zero();     ///< u_l at the particle
    Vec3 pressure_force = Vec3::Zero();     ///< -V_p grad p
    Vec3 crack_force = Vec3::Zero();        ///< -V_p grad dp: the cracks' opening since (set_crack_volumes)
    template <class Archive, class Self>
    static void fields(Archive& a, Self& s) {
      a(s.coefficient, s.fluid_velocity, s.pressure_force, s.crack_force);
    }
  };

  /// After a restore: every per-cell array of the grid's size, every particle's cells inside the grid.
  template <class Archive>
  void check_restored(Archive& a) const {
    const std::size_t cells = cell_count();
    const std::size_t sizes[] = {pressure_.size(), fluid_fraction_.size(), old_fraction_.size(), solid_volume_.size(), drag_.size(),
                                 inlet_share_.size(), solid_velocity_.size(), velocity_.size(), gradient_.size(),
                                 exchange_.size(), fixed_.size(), raw_solid_.size(), cell_flow_.size(), node_of_.size(),
                                 old_held_.size(), old_matrix_.size(), crack_change_.size()};
    for (const std::size_t size : sizes) {
      if (size != cells) {
        a.fail("is inconsistent: a fluid array holds " + std::to_string(size) + " cells of " + std::to_string(cells));
      }
    }
    if ((!mobility_.empty() && mobility_.size() != cells) || (!carry_.empty() && carry_.size() != cells) ||
        (!crack_speed_.empty() && crack_speed_.size() != cells)) {
      a.fail("is inconsistent: the fluid mobilities are not of the grid's size");
    }
    if (carried_.size() != weights_.size()) {
      a.fail("is inconsistent: fluid coupling data of " + std::to_string(carried_.size()) + " and " +
             std::to_string(weights_.size()) + " particles");
    }
    for (const std::size_t c : inlet_cells_) {
      if (c >= cells) {
        a.fail("is inconsistent: inlet cell " + std::to_string(c) + " is outside the grid");
      }
    }
    for (std::size_t k = 0; k < nodes_.size(); ++k) {
      for (const std::size_t c : nodes_[k].cells) {
        if (c >= cells || node_of_[c] != k) {
          a.fail("is inconsistent: node " + std::to_string(k) + " lists a cell that is not its own");
        }
      }
    }
    for (const std::uint32_t k : node_of_) {
      if (k != no_node && k >= nodes_.size()) {
        a.fail("is inconsistent: a cell belongs to node " + std::to_string(k) + " of " + std::to_string(nodes_.size()));
      }
    }
    for (const Weights& w : weights_) {
      for (std::size_t axis = 0; axis < 3; ++axis) {
        if (w.count[axis] > max_span || w.first[axis] + std::size_t{w.count[axis]} > n_[static_cast<Eigen::Index>(axis)] ||
            (w.count[axis] == 0) != (w.count[0] == 0)) {
          a.fail("is inconsistent: a particle's fluid cells lie outside the grid");
        }
      }
    }
  }

  void check_cells(const char* what, const std::vector<std::size_t>& cells) const {
    for (const std::size_t c : cells) {
      if (c >= cell_count()) {
        throw InputError(std::string("breccia: Grid::") + what + ": cell " + std::to_string(c) +
                         " is outside [0, " + std::to_string(cell_count() - 1) + "]");
      }
    }
  }

  /// Fraction of a sphere of radius r centred at 0 lying below the plane at s.
  [[nodiscard]] static double below(double s, double r) noexcept {
    if (s <= -r) {
      return 0.0;
    }
    if (s >= r) {
      return 1.0;
    }
    const double h = s + r;
    return h * h * (3.0 * r - h) / (4.0 * r * r * r);
  }

  template <class Visit>
  void for_cells(const Weights& w, Visit&& visit) const {
    for (std::uint8_t c = 0; c < w.count[2]; ++c) {
      for (std::uint8_t b = 0; b < w.count[1]; ++b) {
        const double wyz = w.w[1][b] * w.w[2][c];
        const std::size_t row = index(w.first[0], w.first[1] + b, w.first[2] + c);
        for (std::uint8_t a = 0; a < w.count[0]; ++a) {
          visit(row + a, w.w[0][a] * wyz);
        }
      }
    }
  }

  void deposit(const ParticleStore& particles) {
    const std::size_t n = particles.size();
    const auto x = particles.position();
    const auto radius = particles.radius();
    const auto id = particles.id();
    weights_.resize(n);
    std::fill(solid_volume_.begin(), solid_volume_.end(), 0.0);
    uncoupled_ = 0;
    for (std::size_t p = 0; p < n; ++p) {
      Weights& w = weights_[p];
      if (cell_of(x[p]) == none) {
        w.count = {0, 0, 0};
        ++uncoupled_;
        continue;
      }
      const double r = radius[p];
      for (int a = 0; a < 3; ++a) {
        const auto axis = static_cast<std::size_t>(a);
        const double rel = (x[p][a] - p_.lower[a]) / h_[a];
        const auto last = static_cast<long>(n_[a]) - 1;
        // Clamped as doubles: a huge radius must give the span error below, not overflow a long.
        const double top = static_cast<double>(last);
        const long lo = static_cast<long>(std::clamp(std::floor(rel - r / h_[a]), 0.0, top));
        const long hi = static_cast<long>(std::clamp(std::floor(rel + r / h_[a]), 0.0, top));
        if (hi - lo + 1 > max_span) {
          throw InputError("breccia: fluid::Grid: particle " + std::to_string(id[p]) + " of radius " +
                           detail::format_number(r) + " m spans more than " + std::to_string(max_span) +
                           " cells along " + std::string(1, static_cast<char>('x' + a)) +
                           " (cell size " + detail::format_number(h_[a]) +
                           " m): unresolved coupling needs cells at least as large as the particles' radius");
        }
        w.first[axis] = static_cast<std::uint32_t>(lo);
        w.count[axis] = static_cast<std::uint8_t>(hi - lo + 1);
        double previous = 0.0;  // cumulative fraction below the lower face of the cell (the first: all below)
        for (long i = lo; i <= hi; ++i) {
          const double upper_face = p_.lower[a] + static_cast<double>(i + 1) * h_[a];
          const double cumulative = i == hi ? 1.0 : below(upper_face - x[p][a], r);
          w.w[axis][static_cast<std::size_t>(i - lo)] = cumulative - previous;
          previous = cumulative;
        }
      }
      const double volume = 4.0 / 3.0 * pi * r * r * r;
      for_cells(w, [&](std::size_t c, double weight) { solid_volume_[c] += volume * weight; });
    }
    raw_solid_ = solid_volume_;  // the matrix cells share their seepage force by this
    smooth(solid_volume_);
    const double v = cell_volume();
    for (std::size_t c = 0; c < cell_count(); ++c) {
      fluid_fraction_[c] = std::clamp(1.0 - solid_volume_[c] / v, p_.min_fluid_fraction, 1.0);
    }
    deposited_version_ = particles.structure_version();
  }

  /// Passes of the (1/4, 1/2, 1/4) filter along each axis with more than one cell, mirrored at the ends:
  /// every value keeps a total weight of one, so the sum is kept.
  void smooth(std::vector<double>& field) const {
    std::vector<double> line;
    for (int pass = 0; pass < p_.smoothing_passes; ++pass) {
      for (int a = 0; a < 3; ++a) {
        const std::size_t len = n_[a];
        if (len < 2) {
          continue;
        }
        const std::size_t stride = a == 0 ? 1 : a == 1 ? n_[0] : n_[0] * n_[1];
        line.resize(len);
        for (std::size_t c = 0; c < cell_count(); ++c) {
          if (ijk(c)[static_cast<std::size_t>(a)] != 0) {
            continue;  // c starts a line along a
          }
          for (std::size_t i = 0; i < len; ++i) {
            line[i] = field[c + i * stride];
          }
          for (std::size_t i = 0; i < len; ++i) {
            const double left = line[i == 0 ? 0 : i - 1];
            const double right = line[i + 1 == len ? i : i + 1];
            field[c + i * stride] = 0.25 * left + 0.5 * line[i] + 0.25 * right;
          }
        }
      }
    }
  }

  template <class T>
  [[nodiscard]] T interpolate(const Weights& w, const std::vector<T>& field) const {
    T value = T(field[0] * 0.0);
    for_cells(w, [&](std::size_t c, double weight) { value += weight * field[c]; });
    return value;
  }

  /// The liquid's velocity that a particle's drag sees: interpolated over its packing cells alone, with
  /// their weights made up to one (0 where it has none). A matrix cell's liquid flows through the rock's
  /// pores and cracks, and pushes on the rock through the cell's seepage force; its velocity (a crack's
  /// flux over the packing's pore space) is not a stream the particles stand in. By a node's wall the
  /// cell's own gradient sets it (drag_field_), not its faces' flux.
  [[nodiscard]] Vec3 drag_velocity(const Weights& w) const {
    Vec3 value = Vec3::Zero();
    double share = 0.0;
    for_cells(w, [&](std::size_t c, double weight) {
      if (!cell_flow_[c].matrix()) {
        value += weight * drag_field_[c];
        share += weight;
      }
    });
    return share > 0.0 ? Vec3(value / share) : Vec3::Zero();
  }

  /// A matrix cell's cracks' aperture, as one crack would have it: w = sqrt(12 k_f / phi_c), from their
  /// smeared permeability k_f (the larger in the slab's plane) and volume fraction phi_c (m; 0: none).
  [[nodiscard]] double crack_aperture(std::size_t c) const noexcept {
    const CellFlow& f = cell_flow_[c];
    const double k = std::max(f.fracture_permeability.x(), f.fracture_permeability.y());
    const double phi = f.crack_volume / cell_volume();
    return k > 0.0 && phi > 0.0 ? std::sqrt(12.0 * k / phi) : 0.0;
  }
  /// The share of the cubic law's permeability a matrix cell's cracks keep at their speed of the last
  /// solve: 1 / (1 + Re / Re_c), Re = rho v w / mu (GridParameters::fracture_critical_reynolds). It is
  /// held through a solve's Picard passes: taken inside them, with the packings' slips beside it, the
  /// passes stopped converging by a borehole's wall and its flux swung by 1 m^3/s from solve to solve;
  /// from solve to solve it lags by one interval, against the tens of microseconds a crack's liquid
  /// takes to speed up.
  [[nodiscard]] double crack_inertia(std::size_t c) const noexcept {
    if (p_.fracture_critical_reynolds <= 0.0 || c >= crack_speed_.size()) {
      return 1.0;
    }
    const double re = p_.fluid.density * crack_speed_[c] * crack_aperture(c) / p_.fluid.viscosity;
    return 1.0 / (1.0 + re / p_.fracture_critical_reynolds);
  }
  /// After a solve: the mean speed in each matrix cell's cracks, v = |q| / phi_c (q: the cell's flux
  /// density), relaxed geometrically from solve to solve (the iteration that solves a pure Forchheimer
  /// law, as the particles' slips are relaxed in the passes).
  void measure_crack_speeds() {
    crack_speed_.resize(cell_count(), 0.0);
    for (std::size_t c = 0; c < cell_count(); ++c) {
      const CellFlow& f = cell_flow_[c];
      const double phi = f.crack_volume / cell_volume();
      if (!f.matrix() || phi <= 0.0) {
        crack_speed_[c] = 0.0;
        continue;
      }
      const double fresh = (velocity_[c] * fluid_fraction_[c]).norm() / phi;
      crack_speed_[c] = crack_speed_[c] > 0.0 && fresh > 0.0 ? std::sqrt(crack_speed_[c] * fresh) : fresh;
    }
  }

  /// Drag coefficients of the particles at their present slip_, and the cells' K, v_s and mobilities.
  template <class Drag>
  void coefficients(const ParticleStore& particles, const Drag& drag) {
    const std::size_t n = particles.size();
    const auto v = particles.velocity();
    const auto radius = particles.radius();
    const auto mass = particles.mass();
    const auto id = particles.id();
    relaxation_ = DragRelaxation{};
    carried_.resize(n);
    std::fill(drag_.begin(), drag_.end(), 0.0);
    std::vector<Vec3>& momentum = momentum_;
    momentum.assign(cell_count(), Vec3::Zero());
    const double cell = cell_volume();
    for (std::size_t p = 0; p < n; ++p) {
      const Weights& w = weights_[p];
      if (w.count[0] == 0) {
        carried_[p] = Carried{};
        continue;
      }
      // the part of the particle in packing cells feels the drag law; matrix cells have none
      double packing = 0.0;
      for_cells(w, [&](std::size_t c, double weight) { packing += cell_flow_[c].matrix() ? 0.0 : weight; });
      if (packing <= 0.0) {
        carried_[p].coefficient = 0.0;
        continue;
      }
      const double alpha = interpolate(w, fluid_fraction_);
      const double volume = 4.0 / 3.0 * pi * radius[p] * radius[p] * radius[p];
      const double beta = drag.coefficient(DragInput{.fluid_fraction = alpha,
                                                     .diameter = 2.0 * radius[p],
                                                     .slip_speed = slip_[p],
                                                     .fluid_density = p_.fluid.density,
                                                     .fluid_viscosity = p_.fluid.viscosity});
      const double coefficient = packing * volume * beta;
      carried_[p].coefficient = coefficient;
      if (coefficient > 0.0 && mass[p] < relaxation_.time * coefficient) {
        relaxation_ = {mass[p] / coefficient, id[p]};
      }
      const double share = volume * beta / cell;
      const Vec3 carried_momentum = share * v[p];
      for_cells(w, [&](std::size_t c, double weight) {
        if (!cell_flow_[c].matrix()) {
          drag_[c] += weight * share;
          momentum[c] += weight * carried_momentum;
        }
      });
    }
    mobility_.resize(cell_count());
    carry_.resize(cell_count());
    for (std::size_t c = 0; c < cell_count(); ++c) {
      const double alpha = fluid_fraction_[c];
      solid_velocity_[c] = drag_[c] > 0.0 ? Vec3(momentum[c] / drag_[c]) : Vec3::Zero();
      const CellFlow& flow = cell_flow_[c];
      if (flow.matrix()) {  // Darcy through the rock's pores, relative to the grid (rigid pores, no drag)
        mobility_[c] = (Vec3::Constant(flow.matrix_permeability) + flow.fracture_permeability * crack_inertia(c)) /
                       p_.fluid.viscosity;
        carry_[c] = Vec3::Zero();
        continue;
      }
      const double friction = alpha * p_.fluid.viscosity / k_open_;
      const double total = drag_[c] + friction;
      mobility_[c] = Vec3::Constant(alpha * alpha / total);
      carry_[c] = drag_[c] / total * alpha * solid_velocity_[c];  // chi alpha_l v_s
    }
  }

  /// The share of a cell that stores liquid under pressure: alpha_l, or a matrix cell's pores and cracks.
  [[nodiscard]] double stored_fraction(std::size_t c) const noexcept {
    const CellFlow& f = cell_flow_[c];
    return f.matrix() ? f.matrix_porosity + f.crack_volume / cell_volume() : fluid_fraction_[c];
  }
  /// The cell's gain of room for liquid since the last solve, as a fraction of the cell: the particles'
  /// motion in a packing (alpha_l - alpha_l,old), the cracks' opening in a matrix cell when
  /// GridParameters::crack_storage is on (its pores are rigid). A cell that turned from one to the other
  /// since takes none: a packing's alpha_l is the pore space of the spheres, not of the rock, and the
  /// room that rock coming apart gains is its cracks'. Cracks that open in a matrix cell whose liquid was
  /// at or below the cavitation pressure take none either: they open as vapour (the lag of the liquid
  /// behind a crack's tip), where a liquid's compressibility alone would make them suck at thousands of
  /// atmospheres.
  [[nodiscard]] double volume_change(std::size_t c, double old_pressure) const noexcept {
    if ((old_matrix_[c] != 0) != cell_flow_[c].matrix()) {
      return 0.0;
    }
    if (cell_flow_[c].matrix() && !p_.crack_storage) {
      return 0.0;
    }
    const double change = stored_fraction(c) - old_held_[c];
    if (!cell_flow_[c].matrix() || change <= 0.0) {
      return change;
    }
    // the liquid fills the cracks' new room until it has expanded to the cavitation pressure; the rest
    // is vapour (set_crack_volumes holds the pressure there between solves)
    return std::min(change, crack_room(c, old_pressure));
  }

  /// How much of a cell's gradient a particle's volume carries: V_cell / V_solid in a matrix cell (its
  /// particles share the cell's whole seepage force), 1 in a packing.
  [[nodiscard]] double seepage_scale(std::size_t c) const noexcept {
    return cell_flow_[c].matrix() && raw_solid_[c] > 0.0 ? cell_volume() / raw_solid_[c] : 1.0;
  }

  /// The room (fraction of the cell) a matrix cell's cracks can gain before its liquid, at `pressure`,
  /// expands to the cavitation pressure (with the cell's storage now, as the solve's).
  [[nodiscard]] double crack_room(std::size_t c, double pressure) const noexcept {
    return std::max(0.0, stored_fraction(c) * (pressure - p_.cavitation_pressure) / p_.fluid.bulk_modulus);
  }

  /// Whether a cell's pressure follows its cracks between solves (set_crack_volumes).
  [[nodiscard]] bool tracks_cracks(std::size_t c) const noexcept {
    return p_.crack_storage && !p_.steady && cell_flow_[c].matrix() && old_matrix_[c] != 0 && fixed_[c] == 0 &&
           node_of_[c] == no_node;
  }

  /// d grad p in cell c from the pressure changes dp, by the face rules of fluxes(): a face between two
  /// cells takes their mobility-weighted mean, a node's wall and a no-flow face the cell's own, a face at
  /// a fixed pressure none.
  [[nodiscard]] Vec3 gradient_change(std::size_t c, const std::vector<double>& dp) const {
    const auto at = ijk(c);
    Vec3 g = Vec3::Zero();
    for (int a = 0; a < 3; ++a) {
      const auto axis = static_cast<std::size_t>(a);
      double face[2] = {dp[c], dp[c]};
      for (int side = 0; side < 2; ++side) {
        const bool inside = side == 0 ? at[axis] > 0 : at[axis] + 1 < n_[axis];
        if (inside) {
          const std::size_t n = side == 0 ? c - (neighbour(c, a) - c) : neighbour(c, a);
          if (node_of_[c] == node_of_[n]) {
            const double l = mobility_[c][a], r = mobility_[n][a];
            face[side] = l + r > 0.0 ? (l * dp[c] + r * dp[n]) / (l + r) : 0.5 * (dp[c] + dp[n]);
          }
        } else if (p_.faces[2 * axis + static_cast<std::size_t>(side)].condition == FaceCondition::fixed_pressure &&
                   node_of_[c] == no_node) {
          face[side] = 0.0;
        }
      }
      g[a] = (face[1] - face[0]) / h_[a];
    }
    return g;
  }

  void hold_now() {
    old_held_.resize(cell_count());
    old_matrix_.resize(cell_count());
    for (std::size_t c = 0; c < cell_count(); ++c) {
      old_held_[c] = stored_fraction(c);
      old_matrix_[c] = cell_flow_[c].matrix() ? 1 : 0;
    }
  }

  [[nodiscard]] std::size_t neighbour(std::size_t c, int axis) const noexcept {
    return c + (axis == 0 ? 1 : axis == 1 ? n_[0] : n_[0] * n_[1]);
  }

  /// Numbers the unknowns: one per free cell outside the nodes, then one per node for all its cells.
  void build_pattern() {
    free_index_.assign(cell_count(), none);
    std::size_t count = 0;
    for (std::size_t c = 0; c < cell_count(); ++c) {
      if (fixed_[c] == 0 && node_of_[c] == no_node) {
        free_index_[c] = count++;
      }
    }
    node_index_.resize(nodes_.size());
    for (std::size_t k = 0; k < nodes_.size(); ++k) {
      node_index_[k] = count++;
      for (const std::size_t c : nodes_[k].cells) {
        free_index_[c] = node_index_[k];
      }
    }
    free_count_ = count;
    pattern_ready_ = true;
    solver_.analysed = false;
  }

  [[nodiscard]] double face_area(int axis) const noexcept {
    return axis == 0 ? h_.y() * h_.z() : axis == 1 ? h_.x() * h_.z() : h_.x() * h_.y();
  }

  /// A matrix cell's fracture mobility along axis (0 elsewhere).
  [[nodiscard]] double fracture_mobility(std::size_t c, int axis) const noexcept {
    return cell_flow_[c].matrix() ? cell_flow_[c].fracture_permeability[axis] / p_.fluid.viscosity : 0.0;
  }
  /// The mobility of the face between c and n along axis: the harmonic mean of the two cells' own (the
  /// series of two media), plus the mean of their fracture mobilities. Cracks are smeared over a band of
  /// cells along them, and a band carries its flow in parallel, not in series: the harmonic mean of a
  /// band's varying fracture mobilities would choke an oblique band at every step of its staircase.
  /// Between a matrix cell and a packing outside a node the two are in series, cracks and all: a crack
  /// that runs into rock come apart hands its liquid to the packing, whose drag resists it. In parallel,
  /// the crack's mobility would carry the packing's liquid at a crack's speed past the packing's own
  /// resistance, and its particles' drag, taken at that speed, would be a force no pressure drop pays
  /// for (grains dragged with 60 kN in the flat jacks' runs; docs/fluid.md).
  [[nodiscard]] double face_mobility(std::size_t c, std::size_t n, int axis) const noexcept {
    if (cell_flow_[c].matrix() != cell_flow_[n].matrix() && node_of_[c] == no_node && node_of_[n] == no_node) {
      const double l = mobility_[c][axis], r = mobility_[n][axis];
      return 2.0 * l * r / (l + r);
    }
    const double fc = fracture_mobility(c, axis), fn = fracture_mobility(n, axis);
    const double l = mobility_[c][axis] - fc, r = mobility_[n][axis] - fn;
    return 2.0 * l * r / (l + r) + 0.5 * (fc + fn);
  }

  /// Whether c is a node's cell or shares a face with a node's cell it is not one of (a node's wall).
  [[nodiscard]] bool by_node_wall(std::size_t c) const noexcept {
    if (node_of_[c] != no_node) {
      return true;
    }
    const auto at = ijk(c);
    for (int a = 0; a < 3; ++a) {
      const auto axis = static_cast<std::size_t>(a);
      const std::size_t step = neighbour(c, a) - c;  // the index step along axis
      if ((at[axis] > 0 && node_of_[c - step] != no_node) || (at[axis] + 1 < n_[axis] && node_of_[c + step] != no_node)) {
        return true;
      }
    }
    return false;
  }

  /// Flux from c to its + neighbour n along axis, split into T (p_c - p_n) + constant.
  [[nodiscard]] std::pair<double, double> face_terms(std::size_t c, std::size_t n, int axis) const noexcept {
    const double lambda = face_mobility(c, n, axis);
    const double area = face_area(axis);
    const double t = lambda * area / h_[axis];
    // liquid carried with the solid crosses a face between two packing cells only: the matrix's liquid is
    // not carried (rigid pores), and the solid of a packing moving against rock does not push its liquid
    // into the rock's pores (it squeezes its own pore space, which the pressure drains)
    const bool carried = !cell_flow_[c].matrix() && !cell_flow_[n].matrix();
    const double constant = lambda * area * p_.fluid.density * p_.gravity[axis] +
                            (carried ? area * 0.5 * (carry_[c][axis] + carry_[n][axis]) : 0.0);
    return {t, constant};
  }

  /// Outward flux through a fixed-pressure boundary face of c: T (p_c - p_b) + constant.
  [[nodiscard]] std::pair<double, double> boundary_terms(std::size_t c, int axis, double sign) const noexcept {
    const double area = face_area(axis);
    const double t = mobility_[c][axis] * area / (0.5 * h_[axis]);
    const double constant =
        sign * (mobility_[c][axis] * area * p_.fluid.density * p_.gravity[axis] + area * carry_[c][axis]);
    return {t, constant};
  }

  template <class Visit>
  void for_boundary_faces(std::size_t c, Visit&& visit) const {
    const auto at = ijk(c);
    for (int a = 0; a < 3; ++a) {
      const auto axis = static_cast<std::size_t>(a);
      for (int side = 0; side < 2; ++side) {
        const bool on_face = side == 0 ? at[axis] == 0 : at[axis] + 1 == n_[axis];
        const FaceBoundary& face = p_.faces[2 * axis + static_cast<std::size_t>(side)];
        if (on_face && face.condition == FaceCondition::fixed_pressure) {
          visit(a, side == 0 ? -1.0 : 1.0, face.pressure);
        }
      }
    }
  }

  /// One linear solve of the mass balance over dt_f with the present mobilities; sets pressure_ and
  /// returns the outflow rate (m^3/s).
  double linear_solve(double dt_f, double inflow, const std::vector<double>& old_pressure) {
    using Triplet = Eigen::Triplet<double>;
    std::vector<Triplet> entries;
    entries.reserve(7 * free_count_);
    Eigen::VectorXd rhs = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(free_count_));
    std::vector<double> diagonal(free_count_, 0.0);
    const double v = cell_volume();
    for (std::size_t c = 0; c < cell_count(); ++c) {
      const std::size_t fc = free_index_[c];
      if (fc != none) {
        if (!p_.steady) {
          const double storage = v * stored_fraction(c) / (p_.fluid.bulk_modulus * dt_f);
          diagonal[fc] += storage;
          rhs[static_cast<Eigen::Index>(fc)] += storage * old_pressure[c] - v * volume_change(c, old_pressure[c]) / dt_f;
        }
        rhs[static_cast<Eigen::Index>(fc)] += inflow * inlet_share_[c];
        for_boundary_faces(c, [&](int axis, double sign, double pb) {
          const auto [t, constant] = boundary_terms(c, axis, sign);
          diagonal[fc] += t;
          rhs[static_cast<Eigen::Index>(fc)] += t * pb - constant;
        });
      }
      const auto at = ijk(c);
      for (int a = 0; a < 3; ++a) {
        if (at[static_cast<std::size_t>(a)] + 1 == n_[a]) {
          continue;
        }
        const std::size_t n = neighbour(c, a);
        const std::size_t fn = free_index_[n];
        if ((fc == none && fn == none) || (node_of_[c] != no_node && node_of_[c] == node_of_[n])) {
          continue;  // a face inside a node has one pressure on both sides: no term (and no round-off)
        }
        const auto [t, constant] = face_terms(c, n, a);
        if (fc != none) {
          diagonal[fc] += t;
          rhs[static_cast<Eigen::Index>(fc)] -= constant;
          if (fn != none) {
            entries.emplace_back(static_cast<int>(fc), static_cast<int>(fn), -t);
          } else {
            rhs[static_cast<Eigen::Index>(fc)] += t * pressure_[n];
          }
        }
        if (fn != none) {
          diagonal[fn] += t;
          rhs[static_cast<Eigen::Index>(fn)] += constant;
          if (fc != none) {
            entries.emplace_back(static_cast<int>(fn), static_cast<int>(fc), -t);
          } else {
            rhs[static_cast<Eigen::Index>(fn)] += t * pressure_[c];
          }
        }
      }
    }
    if (!p_.steady) {
      for (std::size_t k = 0; k < nodes_.size(); ++k) {  // the extra volume, at the node's pressure
        const double storage = nodes_[k].extra_volume / (p_.fluid.bulk_modulus * dt_f);
        diagonal[node_index_[k]] += storage;
        rhs[static_cast<Eigen::Index>(node_index_[k])] += storage * old_pressure[nodes_[k].cells.front()];
      }
      // a cavitated node: held at the cavitation pressure by a penalty 1e8 times its row's weight, whose
      // term penalty (p_c - p) is then the vapour's growth (m^3/s); vapour gone within the step is
      // liquid the node takes in
      for (std::size_t k = 0; k < nodes_.size() && k < cavitated_.size(); ++k) {
        const auto row = static_cast<Eigen::Index>(node_index_[k]);
        rhs[row] -= refilled_[k] / dt_f;
        penalty_[k] = cavitated_[k] != 0 ? 1e8 * diagonal[node_index_[k]] : 0.0;
        diagonal[node_index_[k]] += penalty_[k];
        rhs[row] += penalty_[k] * p_.cavitation_pressure;
      }
    }
    for (std::size_t fc = 0; fc < free_count_; ++fc) {
      entries.emplace_back(static_cast<int>(fc), static_cast<int>(fc), diagonal[fc]);
    }
    Eigen::SparseMatrix<double> matrix(static_cast<Eigen::Index>(free_count_), static_cast<Eigen::Index>(free_count_));
    matrix.setFromTriplets(entries.begin(), entries.end());
    if (!solver_.analysed) {
      solver_.ldlt.analyzePattern(matrix);
      solver_.analysed = true;
    }
    solver_.ldlt.factorize(matrix);
    if (solver_.ldlt.info() != Eigen::Success) {
      throw std::runtime_error("breccia: fluid::Grid: the pressure system is singular at t = " +
                             detail::format_number(last_time_ + dt_f) +
                             " s (a steady solve needs a fixed-pressure face or fixed cells)");
    }
    const Eigen::VectorXd solution = solver_.ldlt.solve(rhs);
    for (std::size_t c = 0; c < cell_count(); ++c) {
      if (free_index_[c] != none) {
        const double value = solution[static_cast<Eigen::Index>(free_index_[c])];
        if (!std::isfinite(value)) {
          throw std::runtime_error("breccia: fluid::Grid: pressure of cell " + std::to_string(c) +
                                 " is not finite at t = " + detail::format_number(last_time_ + dt_f) + " s");
        }
        pressure_[c] = value;
      }
    }
    return fluxes();
  }

  /// Face fluxes from the present pressure: cell velocities, pressure gradients; returns the outflow rate.
  double fluxes() {
    auto& q = face_flux_;               // outward, by Face order
    auto& face_pressure = face_pressure_;
    q.assign(cell_count(), std::array<double, 6>{});
    face_pressure.assign(cell_count(), std::array<double, 6>{});
    double outflow = 0.0;
    face_outflow_.fill(0.0);
    fixed_cell_outflow_ = 0.0;
    drain_power_ = 0.0;
    for (Node& node : nodes_) {
      node.leak_rate = 0.0;
    }
    drag_field_.resize(cell_count());
    const double rho = p_.fluid.density;
    for (std::size_t c = 0; c < cell_count(); ++c) {
      const auto at = ijk(c);
      for (int a = 0; a < 3; ++a) {
        const auto axis = static_cast<std::size_t>(a);
        const double half = 0.5 * h_[a];
        // defaults for faces on the box: no flow, the pressure that gives no pressure-driven flux
        if (at[axis] == 0) {
          face_pressure[c][2 * axis] = pressure_[c] - rho * p_.gravity[a] * half;
        }
        if (at[axis] + 1 == n_[axis]) {
          face_pressure[c][2 * axis + 1] = pressure_[c] + rho * p_.gravity[a] * half;
        }
        if (at[axis] + 1 < n_[axis]) {
          const std::size_t n = neighbour(c, a);
          const auto [t, constant] = face_terms(c, n, a);
          const double flux = t * (pressure_[c] - pressure_[n]) + constant;
          q[c][2 * axis + 1] = flux;
          q[n][2 * axis] = -flux;
          if (fixed_[c] != fixed_[n]) {
            outflow += fixed_[n] != 0 ? flux : -flux;
            fixed_cell_outflow_ += fixed_[n] != 0 ? flux : -flux;
            drain_power_ += fixed_[n] != 0 ? flux * pressure_[n] : -flux * pressure_[c];
          }
          if (node_of_[c] != node_of_[n]) {  // a node's wall: each side keeps its own pressure
            if (node_of_[c] != no_node) {
              nodes_[node_of_[c]].leak_rate += flux;
            }
            if (node_of_[n] != no_node) {
              nodes_[node_of_[n]].leak_rate -= flux;
            }
            face_pressure[c][2 * axis + 1] = pressure_[c] + rho * p_.gravity[a] * half;
            face_pressure[n][2 * axis] = pressure_[n] - rho * p_.gravity[a] * half;
            continue;
          }
          // face pressure from flux continuity (potential p - rho g x, mobility-weighted)
          const double l = mobility_[c][a], r = mobility_[n][a];
          const double potential = (l * (pressure_[c] + rho * p_.gravity[a] * half) +
                                    r * (pressure_[n] - rho * p_.gravity[a] * half)) / (l + r);
          face_pressure[c][2 * axis + 1] = potential;
          face_pressure[n][2 * axis] = potential;
        }
      }
      for_boundary_faces(c, [&](int a, double sign, double pb) {
        const auto axis = static_cast<std::size_t>(a);
        const auto [t, constant] = boundary_terms(c, a, sign);
        const double flux = t * (pressure_[c] - pb) + constant;
        q[c][2 * axis + (sign > 0 ? 1 : 0)] = flux;
        face_pressure[c][2 * axis + (sign > 0 ? 1 : 0)] = node_of_[c] != no_node ? pressure_[c] : pb;
        if (fixed_[c] == 0) {
          outflow += flux;
          drain_power_ += flux * pb;
          face_outflow_[2 * axis + (sign > 0 ? 1 : 0)] += flux;
          if (node_of_[c] != no_node) {
            nodes_[node_of_[c]].leak_rate += flux;
          }
        }
      });
    }
    for (std::size_t c = 0; c < cell_count(); ++c) {
      Vec3 flux_density, gradient;
      for (int a = 0; a < 3; ++a) {
        const auto axis = static_cast<std::size_t>(a);
        flux_density[a] = 0.5 * (q[c][2 * axis + 1] - q[c][2 * axis]) / face_area(a);
        gradient[a] = (face_pressure[c][2 * axis + 1] - face_pressure[c][2 * axis]) / h_[a];
      }
      velocity_[c] = flux_density / fluid_fraction_[c];
      gradient_[c] = gradient;
      // The drag's liquid velocity. Away from a node it is the flux's: face pressures from flux
      // continuity make the mean of a cell's face fluxes its own momentum balance's. A node's wall keeps
      // each side's pressure, so the drop across it (the wall's load, lab/borehole.hpp) is in the flux but
      // not in either side's gradient; there the cell's momentum balance, alpha_l u_l = chi alpha_l v_s -
      // lambda (grad p - rho_l g), with the gradient it has, gives the velocity its drag is paid for by
      // (in a node, where grad p = 0, the particles' own: no slip). The flux's velocity would drag the
      // lining with the leak's speed on top of the wall's load, a force no pressure drop pays for.
      drag_field_[c] = by_node_wall(c) && !cell_flow_[c].matrix()
                           ? Vec3((carry_[c] - mobility_[c].cwiseProduct(gradient - rho * p_.gravity)) /
                                  fluid_fraction_[c])
                           : velocity_[c];
    }
    return outflow;
  }

  template <class Drag>
  void solve(ParticleStore& particles, const Drag& drag, double time) {
    const double dt_f = time - last_time_;
    if (!(dt_f > 0.0) && !p_.steady) {
      return;  // nothing elapsed
    }
    if (!pattern_ready_) {
      build_pattern();
    }
    if (p_.steady && free_count_ == cell_count() &&
        std::none_of(p_.faces.begin(), p_.faces.end(),
                     [](const FaceBoundary& f) { return f.condition == FaceCondition::fixed_pressure; })) {
      throw InputError("breccia: fluid::Grid: GridParameters.steady needs a fixed-pressure face or fixed cells "
                       "(otherwise the pressure is defined only up to a constant)");
    }
    deposit(particles);
    if (slip_.size() != particles.size()) {
      slip_.assign(particles.size(), 0.0);
    }
    const std::vector<double> old_pressure = pressure_;
    const double inflow = rate_ ? rate_(time) : 0.0;
    require_finite("inlet rate", inflow);
    const auto v = particles.velocity();
    double outflow = 0.0;
    int iterations = 0;
    coefficients(particles, drag);  // at the slips of the last solve
    std::vector<Vec3> used;
    // the nodes whose vapour is left stay at the cavitation pressure
    cavitated_.assign(nodes_.size(), 0);
    refilled_.assign(nodes_.size(), 0.0);
    penalty_.assign(nodes_.size(), 0.0);
    for (std::size_t k = 0; k < nodes_.size(); ++k) {
      cavitated_[k] = nodes_[k].vapour > 0.0 ? 1 : 0;
    }
    const auto picard = [&] {
      for (int it = 1;; ++it) {
        outflow = linear_solve(dt_f, inflow, old_pressure);
        iterations = it;
        for (std::size_t p = 0; p < particles.size(); ++p) {
          if (weights_[p].count[0] == 0) {
            continue;
          }
          const double fresh = (drag_velocity(weights_[p]) - v[p]).norm();
          slip_[p] = slip_[p] > 0.0 && fresh > 0.0 ? std::sqrt(slip_[p] * fresh) : fresh;
        }
        if (it == p_.picard_iterations) {
          break;
        }
        used = mobility_;
        coefficients(particles, drag);
        double change = 0.0;
        for (std::size_t c = 0; c < cell_count(); ++c) {
          change = std::max(change, ((mobility_[c] - used[c]).cwiseAbs().cwiseQuotient(used[c])).maxCoeff());
        }
        if (change <= p_.picard_tolerance) {
          break;  // the solve just made used mobilities within the tolerance of these
        }
      }
    };
    // Picard passes; after each, a node that fell below the cavitation pressure is held there, and one
    // whose vapour the step would more than fill lets go (its vapour taken in as liquid): then again
    for (int pass = 0; pass < 3; ++pass) {
      picard();
      if (p_.steady) {
        break;
      }
      bool changed = false;
      for (std::size_t k = 0; k < nodes_.size(); ++k) {
        const double p_now = pressure_[nodes_[k].cells.front()];
        if (cavitated_[k] == 0 && refilled_[k] == 0.0 && p_now < p_.cavitation_pressure) {
          cavitated_[k] = 1;
          changed = true;
        } else if (cavitated_[k] != 0 && nodes_[k].vapour + penalty_[k] * (p_.cavitation_pressure - p_now) * dt_f < 0.0) {
          cavitated_[k] = 0;
          refilled_[k] = nodes_[k].vapour;
          changed = true;
        }
      }
      if (!changed) {
        break;
      }
    }
    measure_crack_speeds();  // for the next solve's crack mobilities
    // book the step
    CouplingRecord r;
    r.time = time;
    r.interval = dt_f;
    r.inflow = inflow;
    r.outflow = outflow;
    r.face_outflow = face_outflow_;
    r.fixed_cell_outflow = fixed_cell_outflow_;
    r.picard_iterations = iterations;
    double stored = 0.0, share_sum = 0.0, inlet_pressure = 0.0;
    const double cell = cell_volume();
    std::vector<double> node_stored(nodes_.size(), 0.0), node_inflow(nodes_.size(), 0.0);
    for (std::size_t c = 0; c < cell_count(); ++c) {
      if (fixed_[c] == 0 && !p_.steady) {
        const double gain = cell * (stored_fraction(c) / p_.fluid.bulk_modulus * (pressure_[c] - old_pressure[c]) +
                                    volume_change(c, old_pressure[c]));
        stored += gain;
        if (node_of_[c] != no_node) {
          node_stored[node_of_[c]] += gain;
        }
      }
      if (node_of_[c] != no_node) {
        node_inflow[node_of_[c]] += inflow * inlet_share_[c];
      }
      if (inlet_share_[c] > 0.0) {
        share_sum += inlet_share_[c];
        inlet_pressure += inlet_share_[c] * pressure_[c];
      }
    }
    for (std::size_t k = 0; k < nodes_.size(); ++k) {
      Node& node = nodes_[k];
      const double p_new = pressure_[node.cells.front()];
      if (!p_.steady) {
        node_stored[k] += node.extra_volume / p_.fluid.bulk_modulus * (p_new - node.pressure);
        stored += node.extra_volume / p_.fluid.bulk_modulus * (p_new - node.pressure);
      }
      if (cavitated_[k] != 0) {
        node.vapour = std::max(0.0, node.vapour + penalty_[k] * (p_.cavitation_pressure - p_new) * dt_f);
      } else if (refilled_[k] > 0.0) {
        node.vapour = 0.0;
      }
      r.vapour += node.vapour;
      node.pressure = p_new;
      node.inflow = node_inflow[k];
      node.injected += node_inflow[k] * dt_f;
      node.leaked += node.leak_rate * dt_f;
      node.stored += node_stored[k];
    }
    r.inlet_pressure = share_sum > 0.0 ? inlet_pressure / share_sum : 0.0;
    const CouplingRecord previous = history_.empty() ? CouplingRecord{} : history_.back();
    r.injected = previous.injected + inflow * dt_f;
    r.drained = previous.drained + outflow * dt_f;
    r.stored = previous.stored + stored;
    // the inlets' work: Q_c = Q s_c at p_c, so sum_c Q_c p_c = Q sum_c s_c p_c
    r.supplied_work = previous.supplied_work + (inflow * inlet_pressure - drain_power_) * dt_f;
    history_.push_back(r);
    // what the particles carry until the next solve
    for (std::size_t p = 0; p < particles.size(); ++p) {
      if (weights_[p].count[0] == 0) {
        continue;
      }
      carried_[p].fluid_velocity = drag_velocity(weights_[p]);
      const double r = particles.radius()[p];
      // a packing's particles feel -V_p grad p (with the drag, the rest); a matrix cell's its whole
      // seepage force, -V_cell grad p + V_liquid rho_l g (the liquid's own weight stays with the liquid),
      // shared by their volume
      Vec3 gradient = Vec3::Zero();
      const Vec3 weight_density = p_.fluid.density * p_.gravity;
      for_cells(weights_[p], [&](std::size_t c, double weight) {
        const double scale = seepage_scale(c);
        gradient += weight * (scale * gradient_[c] - (scale - 1.0) * weight_density);
      });
      carried_[p].pressure_force = -(4.0 / 3.0 * pi * r * r * r) * gradient;
      carried_[p].crack_force = Vec3::Zero();
    }
    std::fill(crack_change_.begin(), crack_change_.end(), 0.0);
    old_fraction_ = fluid_fraction_;
    hold_now();
    last_time_ = time;
    exchange_due_ = true;
  }

  /// Adds the fluid forces to the particles (every force evaluation); after a solve also books the
  /// opposite force on the cells.
  void apply(ParticleStore& particles) {
    auto force = particles.force();
    const auto v = particles.velocity();
    if (exchange_due_) {
      std::fill(exchange_.begin(), exchange_.end(), Vec3::Zero());
      force_sum_.setZero();
    }
    for (std::size_t p = 0; p < particles.size(); ++p) {
      if (weights_[p].count[0] == 0) {
        continue;
      }
      const Carried& k = carried_[p];
      const Vec3 f = k.coefficient * (k.fluid_velocity - v[p]) + k.pressure_force + k.crack_force;
      force[p] += f;
      if (exchange_due_) {
        force_sum_ += f;
        for_cells(weights_[p], [&](std::size_t c, double weight) { exchange_[c] -= weight * f; });
      }
    }
    exchange_due_ = false;
  }

  GridParameters p_;
  Eigen::Array<std::size_t, 3, 1> n_;
  Vec3 h_;
  double k_open_ = 0.0;
  std::vector<double> pressure_, fluid_fraction_, old_fraction_, solid_volume_, raw_solid_, drag_, inlet_share_,
      old_held_, crack_change_;
  std::vector<Vec3> mobility_, solid_velocity_, velocity_, gradient_, exchange_, carry_, momentum_;
  std::vector<CellFlow> cell_flow_;
  std::vector<std::uint32_t> node_of_;
  std::vector<Node> nodes_;
  // one solve's: each node held at the cavitation pressure (1), its penalty, its vapour refilled as liquid
  std::vector<char> cavitated_;
  std::vector<double> penalty_, refilled_;
  std::vector<std::uint8_t> fixed_, old_matrix_;
  std::vector<std::array<double, 6>> face_flux_, face_pressure_;  // scratch of fluxes(), kept between passes
  std::vector<std::size_t> inlet_cells_, free_index_, node_index_;
  std::array<double, 6> face_outflow_{};
  double fixed_cell_outflow_ = 0.0;
  double drain_power_ = 0.0;  ///< fluxes()': sum p_b q_out over the fixed-pressure faces and fixed cells (W)
  std::size_t free_count_ = 0;
  std::function<double(double)> rate_;
  std::vector<Weights> weights_;
  std::vector<Carried> carried_;
  std::vector<double> slip_;
  std::vector<Vec3> drag_field_;     ///< per cell: the liquid's velocity the drag sees (fluxes(); not state)
  std::vector<double> crack_speed_;  ///< per cell: the mean speed of the liquid in a matrix cell's cracks (m/s)
  std::vector<Vec3> crack_gradient_;  ///< set_crack_volumes' room for the gradients' change (not state)
  std::vector<CouplingRecord> history_;
  DragRelaxation relaxation_;
  Vec3 force_sum_ = Vec3::Zero();
  /// Eigen's solvers cannot be copied; a copied Grid analyses its pattern afresh.
  struct Factorisation {
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt;
    bool analysed = false;
    Factorisation() = default;
    Factorisation(const Factorisation& /*other*/) {}
    Factorisation& operator=(const Factorisation& /*other*/) {
      analysed = false;
      return *this;
    }
    ~Factorisation() = default;
  };
  Factorisation solver_;
  std::uint64_t deposited_version_ = 0;
  std::uint32_t steps_since_ = 0;
  std::size_t uncoupled_ = 0;
  double last_time_ = 0.0;
  bool initialised_ = false, pattern_ready_ = false, exchange_due_ = false;
};

}  // namespace breccia::fluid

#endif  // BRECCIA_FLUID_GRID_HPP
