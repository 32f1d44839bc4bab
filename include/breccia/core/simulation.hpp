#ifndef BRECCIA_CORE_SIMULATION_HPP
#define BRECCIA_CORE_SIMULATION_HPP

/// The simulation: particles, walls and bonds advanced in time by five policies chosen at compile time.
///
///     Simulation<Contact, Bond, Drag, Integrator, Fluid>
///
/// Every loop over pairs, bonds and walls is written here once; the laws are evaluated per pair. One
/// step (see ARCHITECTURE.md):
///   1. integrator.before_forces       (velocity Verlet: half kick and drift)
///   2. [drift before forces] walls move
///   3. scan: stop on a non-finite state; rebuild the neighbour lists if a particle moved more than
///      half the skin (carrying every contact's history over by pair key)
///   4. forces: clear, gravity, particle pairs, particle-wall contacts, bonds, fluid coupling; servo walls
///      set their speed from the force they felt
///   5. integrator.after_forces        (symplectic Euler: kick and drift; velocity Verlet: half kick)
///   6. [drift after forces] walls move
///
/// Pairs are oriented and ordered by particle id, and each particle's force is summed in that order,
/// so a run does not depend on how the particles are stored.

#include "breccia/bond/none.hpp"
#include "breccia/core/archive.hpp"
#include "breccia/contact/hertz_mindlin.hpp"
#include "breccia/core/concepts.hpp"
#include "breccia/core/error.hpp"
#include "breccia/core/material.hpp"
#include "breccia/core/neighbor_list.hpp"
#include "breccia/core/parallel.hpp"
#include "breccia/core/particles.hpp"
#include "breccia/core/timestep.hpp"
#include "breccia/core/types.hpp"
#include "breccia/core/wall.hpp"
#include "breccia/drag/none.hpp"
#include "breccia/fluid/none.hpp"
#include "breccia/integrate/symplectic_euler.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <concepts>
#include <cstring>
#include <limits>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <typeinfo>
#include <utility>
#include <vector>

namespace breccia {

/// Energies of the whole system (J).
struct Energies {
  double kinetic_translational = 0.0;  ///< sum 1/2 m v^2
  double kinetic_rotational = 0.0;     ///< sum 1/2 I omega^2
  double gravitational = 0.0;          ///< -sum m g.x (zero at the origin)
  double contact_elastic = 0.0;        ///< energy stored in contacts (pairs and walls)
  double bond_strain = 0.0;            ///< energy stored in intact bonds

  [[nodiscard]] double kinetic() const noexcept { return kinetic_translational + kinetic_rotational; }
  [[nodiscard]] double mechanical() const noexcept {
    return kinetic() + gravitational + contact_elastic + bond_strain;
  }
};

/// One bond failure.
struct BondBreak {
  double time;           ///< s, the time of the state in which the bond failed
  std::uint64_t step;    ///< the step in which it failed
  ParticleId id_i;       ///< the bond's particles (lower id first)
  ParticleId id_j;
  Vec3 midpoint;         ///< midpoint of the two centres at failure (m)
  std::uint8_t mode;     ///< the law's failure code (TimoshenkoBeam: bond::BeamFailure)

  template <class Archive, class Self>
  static void fields(Archive& a, Self& s) {
    a(s.time, s.step, s.id_i, s.id_j, s.midpoint, s.mode);
  }
};

/// A constant external force and torque on one particle (N, N m), added in every force evaluation.
/// The force acts at the point `arm` from the centre, given in the particle's body frame, so it turns
/// with the particle and adds the moment (q arm) x force; `torque` keeps its direction in space.
/// A force of fixed direction at a material point is conservative (its potential is -force . x_point);
/// a torque of fixed direction is not, for finite rotations about more than one axis (Ziegler 1977,
/// ch. 2: it does work round a closed path of orientations), and a bonded cantilever under a twisting
/// `torque` flutters (docs/physics.md). A conservative moment is a couple: two opposite forces at
/// opposite arms.
struct PointLoad {
  ParticleId id;
  Vec3 force = Vec3::Zero();
  Vec3 torque = Vec3::Zero();
  Vec3 arm = Vec3::Zero();  ///< point of application of `force`, body frame (m)

  template <class Archive, class Self>
  static void fields(Archive& a, Self& s) {
    a(s.id, s.force, s.torque, s.arm);
  }
};

/// The loads one bond applies to its two particles now, in global components (N, N m): force on i and
/// on j, torque on i and on j (about their centres). The bond itself carries the opposites.
struct BondLoads {
  Vec3 force_i = Vec3::Zero();
  Vec3 force_j = Vec3::Zero();
  Vec3 torque_i = Vec3::Zero();
  Vec3 torque_j = Vec3::Zero();
};

/// One touching pair of particles and the loads its contact applies to them (Simulation::contact_loads).
struct PairContactLoads {
  ParticleId id_i;
  ParticleId id_j;
  BondLoads loads;  ///< force and torque on i and on j (the same record as a bond's)
};

/// An optional audit of the run's energy (Simulation::set_energy_check): every `interval` steps the
/// kinetic and elastic energy E (kinetic + contact elastic + bond strain) is held against what the run
/// was given: E at the start of the audit plus the work of gravity, point loads and moving walls since
/// (W, net; W_in, its positive part). Damping only takes energy out, so a sound run keeps
/// E <= E_0 + W; the run stops with InstabilityError when E - (E_0 + W) > (factor - 1) (E_0 + W_in).
/// With a fluid model that keeps energy books (fluid::Grid: supplied_work, compression_energy), E_0
/// takes in the liquid's compression energy at the start and W the work its inlets and fixed pressures
/// have done on it since: what the liquid gives the particles cannot exceed these (its viscous and drag
/// losses only take), so a fluid law that creates energy stops the run too. The bound is loose where
/// point loads come from the liquid's pressure (a borehole's wall): their work is counted as loads and
/// again in the liquid's supply.
struct EnergyCheck {
  std::uint64_t interval = 1000;  ///< steps between checks, >= 1
  double factor = 1.5;            ///< > 1
};

template <ContactLaw Contact = contact::HertzMindlin, BondLaw Bond = bond::None, DragLaw Drag = drag::None,
          Integrator Method = integrate::SymplecticEuler, FluidModel Fluid = fluid::None>
  requires FluidModelFor<Fluid, Drag>
class Simulation {
 public:
  using contact_law_type = Contact;
  using bond_law_type = Bond;
  using drag_law_type = Drag;
  using integrator_type = Method;
  using fluid_model_type = Fluid;

  /// One bond between two particles.
  struct BondRecord {
    ParticleId id_i;  ///< the lower id
    ParticleId id_j;
    std::uint32_t i;  ///< storage index of id_i
    std::uint32_t j;
    bool intact;
    typename Bond::state_type state;

    template <class Archive, class Self>
    static void fields(Archive& a, Self& s) {
      a(s.id_i, s.id_j, s.i, s.j, s.intact, s.state);
    }
  };

  explicit Simulation(MaterialTable materials, Contact contact = Contact{}, Bond bond = Bond{}, Drag drag = Drag{},
                      Method integrator = Method{}, Fluid fluid = Fluid{})
      : materials_(std::move(materials)),
        contact_(std::move(contact)),
        bond_(std::move(bond)),
        drag_(std::move(drag)),
        method_(std::move(integrator)),
        fluid_(std::move(fluid)) {
    if (materials_.empty()) {
      throw InputError("breccia: Simulation: the material table is empty; add at least one material");
    }
    contact_.bind(materials_);
  }

  // ---------------------------------------------------------------- set-up

  /// Adds a particle; returns its storage index (its id is particles().id()[index]).
  std::size_t add_particle(const ParticleInit& init) { return particles_.add(init, materials_); }

  /// Makes room for `count` particles in all before adding them one by one (otherwise the particle
  /// arrays grow by doubling and may hold up to twice the memory they need).
  void reserve_particles(std::size_t count) { particles_.reserve(count); }

  /// Adds a wall; returns its index.
  std::size_t add_wall(const PlaneWall& wall) {
    materials_.check_index("wall " + std::to_string(walls_.size()) + " material", wall.material());
    walls_.push_back(wall);
    wall_contacts_.emplace_back();
    ++wall_list_version_;
    structure_dirty_ = true;
    forces_current_ = false;
    checked_version_ = ~std::uint64_t{0};  // the wall's material enters the contact-time limit
    return walls_.size() - 1;
  }

  /// Gravitational acceleration (m/s^2).
  void set_gravity(const Vec3& gravity) {
    for (int k = 0; k < 3; ++k) {
      require_finite("gravity[" + std::to_string(k) + "]", gravity[k]);
    }
    gravity_ = gravity;
    forces_current_ = false;
  }
  [[nodiscard]] const Vec3& gravity() const noexcept { return gravity_; }

  /// Sets the time step (s). Throws InputError unless 0 < dt <= timestep_limits().critical(). The check
  /// is repeated when particles or walls are added later.
  void set_timestep(double dt) {
    check_timestep(dt, timestep_limits());
    dt_ = dt;
    checked_version_ = particles_.structure_version();
  }
  [[nodiscard]] double timestep() const noexcept { return dt_; }

  /// The fastest impact the run is expected to see (m/s), for the Hertz contact-time limit. Without it,
  /// twice the fastest particle speed plus the fastest wall speed at the time of the check is used.
  void set_expected_impact_speed(double speed) {
    require_non_negative("expected impact speed", speed);
    expected_impact_speed_ = speed;
    checked_version_ = ~std::uint64_t{0};
  }

  /// The speed above which a particle stops the run with InstabilityError (m/s; its centre's speed and
  /// the speed of its surface from its spin, |omega| R, are each held against it). By default each
  /// particle's own P-wave speed sqrt(E (1 - nu) / (rho (1 + nu) (1 - 2 nu))) at its density (m / V):
  /// no elastic disturbance in its material travels faster, and in a sound run no grain comes near it.
  /// speed > 0 sets one bound for all particles; infinity turns the check off; 0 restores the default.
  /// The check is made every fourth step (steps 0, 4, 8 ...), in the scan of the state before the forces.
  void set_speed_limit(double speed) {
    if (!(speed >= 0.0)) {
      detail::fail_range("speed limit", speed, "[0, inf] (0: each particle's P-wave speed)");
    }
    speed_limit_ = speed;
    speed_limit_version_ = ~std::uint64_t{0};
  }
  [[nodiscard]] double speed_limit() const noexcept { return speed_limit_; }

  /// Starts an energy audit now (EnergyCheck). With a fluid model only if it keeps energy books
  /// (fluid::Grid does, without gravity on its liquid); not with prescribed particles (their driven
  /// motion's work is not booked): the check throws InputError when it meets one.
  void set_energy_check(const EnergyCheck& check) {
    if (check.interval < 1) {
      throw InputError("breccia: energy check interval = 0 is outside the allowed range [1, inf) (steps)");
    }
    if (!(check.factor > 1.0) || !std::isfinite(check.factor)) {
      detail::fail_range("energy check factor", check.factor, "(1, inf)");
    }
    if constexpr (Fluid::enabled) {
      if constexpr (!fluid_keeps_energy_books()) {
        throw InputError("breccia: set_energy_check: this fluid model keeps no energy books (supplied_work, "
                         "compression_energy), so the audit cannot book what its forces do; it is not available "
                         "with it");
      } else {
        const std::string omitted = fluid_.energy_books_omit();
        if (!omitted.empty()) {
          throw InputError("breccia: set_energy_check: the energy audit cannot book " + omitted +
                           "; it is not available with it");
        }
      }
    }
    audit_ = Audit{};
    audit_.check = check;
    audit_.active = true;
    audit_.started = false;
  }
  /// Ends the energy audit.
  void clear_energy_check() noexcept { audit_.active = false; }

  /// Skin of the neighbour lists (m). Default: 0.3 times the mean radius at the first build.
  void set_neighbor_skin(double skin) {
    neighbors_.set_skin(skin);
    skin_set_ = true;
    structure_dirty_ = true;
  }

  /// How the pair and bond loops share their work among the threads (see LoadBalance, core/parallel.hpp):
  /// by default adaptively, towards each thread's measured speed. Results do not depend on it.
  void set_load_balance(const LoadBalance& balance) {
    if (balance.window < 1) {
      throw InputError("breccia: load balance window = 0 is outside the allowed range [1, inf) (passes)");
    }
    require_in_range("load balance gain", balance.gain, 0.0, 1.0, true, false);
    balance_ = balance;
    pair_shares_ = WorkShares(balance.window, balance.gain);
    bond_shares_ = WorkShares(balance.window, balance.gain);
    pair_split_version_ = ~std::uint64_t{0};  // both loops split anew, in equal shares
    bond_split_.clear();
  }
  [[nodiscard]] const LoadBalance& load_balance() const noexcept { return balance_; }
  /// How many times the pair and bond loops were split anew after their threads' measured speeds.
  [[nodiscard]] std::uint64_t load_balance_changes() const noexcept {
    return pair_shares_.changes() + bond_shares_.changes();
  }

  /// Bonds every pair whose gap is below search_gap and that the bond law accepts; returns the number
  /// of new bonds. Pairs already bonded are skipped.
  std::size_t create_bonds(double search_gap)
    requires(Bond::enabled)
  {
    require_positive("bond search gap", search_gap);
    VerletList search(search_gap);
    search.build(particles_);
    const auto id = particles_.id();
    std::vector<BondRecord> added;
    std::size_t existing = 0;
    const auto pairs = search.pairs();
    const auto keys = search.keys();
    for (std::size_t p = 0; p < pairs.size(); ++p) {
      while (existing < bonds_.size() && pair_key(bonds_[existing].id_i, bonds_[existing].id_j) < keys[p]) {
        ++existing;
      }
      if (existing < bonds_.size() && pair_key(bonds_[existing].id_i, bonds_[existing].id_j) == keys[p]) {
        continue;
      }
      const auto [i, j] = pairs[p];
      const BondCandidate c = candidate(i, j);
      if (bond_.creates(c)) {
        added.push_back({id[i], id[j], i, j, true, bond_.create(c)});
      }
    }
    const std::size_t count = added.size();
    bonds_.insert(bonds_.end(), std::make_move_iterator(added.begin()), std::make_move_iterator(added.end()));
    std::sort(bonds_.begin(), bonds_.end(), [](const BondRecord& l, const BondRecord& r) {
      return pair_key(l.id_i, l.id_j) < pair_key(r.id_i, r.id_j);
    });
    bonds_changed();
    return count;
  }

  /// Bonds the particles with ids a and b as create_bonds() bonds a pair (the law's create(), stress-free
  /// in the present configuration), whatever their distance; returns the bond's index in bonds().
  /// Throws InputError for an unknown id, a == b, or a pair that has a bond already (intact or broken).
  std::size_t create_bond(ParticleId a, ParticleId b)
    requires(Bond::enabled)
  {
    const std::size_t ia = particle_index("create_bond: first particle", a);
    const std::size_t ib = particle_index("create_bond: second particle", b);
    if (a == b) {
      throw InputError("breccia: create_bond: both particles have id " + std::to_string(a) +
                       "; a bond joins two different particles");
    }
    if (find_bond(a, b) != bonds_.size()) {
      throw InputError("breccia: create_bond: particles " + std::to_string(a) + " and " + std::to_string(b) +
                       " are bonded already (bond " + std::to_string(find_bond(a, b)) + ")");
    }
    const auto lower = static_cast<std::uint32_t>(a < b ? ia : ib);
    const auto higher = static_cast<std::uint32_t>(a < b ? ib : ia);
    const std::uint64_t key = pair_key(a, b);
    const auto at = std::lower_bound(bonds_.begin(), bonds_.end(), key,
                                     [](const BondRecord& r, std::uint64_t k) { return pair_key(r.id_i, r.id_j) < k; });
    const auto placed = bonds_.insert(
        at, BondRecord{std::min(a, b), std::max(a, b), lower, higher, true, bond_.create(candidate(lower, higher))});
    bonds_changed();
    return static_cast<std::size_t>(placed - bonds_.begin());
  }

  /// Index in bonds() of the bond between the particles with ids a and b (in either order), intact or
  /// broken; bonds().size() when there is none.
  [[nodiscard]] std::size_t find_bond(ParticleId a, ParticleId b) const noexcept {
    const std::uint64_t key = pair_key(a, b);
    const auto found = std::lower_bound(bonds_.begin(), bonds_.end(), key, [](const BondRecord& r, std::uint64_t k) {
      return pair_key(r.id_i, r.id_j) < k;
    });
    return found != bonds_.end() && pair_key(found->id_i, found->id_j) == key
               ? static_cast<std::size_t>(found - bonds_.begin())
               : bonds_.size();
  }

  /// The loads bond `index` applies to its particles in the present configuration (BondLoads), by the
  /// law's own evaluation on a copy of its state, whether or not they meet its failure criterion; zero for
  /// a broken bond. Throws InputError for an index outside [0, bonds().size()).
  [[nodiscard]] BondLoads bond_loads(std::size_t index) const
    requires(Bond::enabled)
  {
    if (index >= bonds_.size()) {
      throw InputError("breccia: bond_loads: bond index = " + std::to_string(index) +
                       " is outside the allowed range [0, " + std::to_string(bonds_.size()) + ") of bonds created");
    }
    return bond_loads_at(bonds_[index], particles_.index_by_id());  // b.i, b.j may predate a reorder
  }
  /// The same for every bond, in the order of bonds() (one pass: use it rather than bond_loads(index) in
  /// a loop over the bonds, which looks up the particles' storage for each).
  [[nodiscard]] std::vector<BondLoads> bond_loads() const
    requires(Bond::enabled)
  {
    const std::vector<std::uint32_t> index_of = particles_.index_by_id();
    std::vector<BondLoads> loads(bonds_.size());
    for (std::size_t k = 0; k < bonds_.size(); ++k) {
      loads[k] = bond_loads_at(bonds_[k], index_of);
    }
    return loads;
  }

  /// The loads of every touching pair of particles now (not the walls'), by the contact law's own
  /// evaluation on a copy of each contact's history (fresh histories before the first step or right after
  /// the particles changed): which pairs touch, and the force and torques on each.
  [[nodiscard]] std::vector<PairContactLoads> contact_loads() const {
    const bool current = neighbors_.build_count() > 0 && !structure_dirty_ &&
                         built_version_ == particles_.structure_version() && neighbors_.size() == pair_state_.size();
    VerletList fresh_list;
    if (!current) {
      fresh_list.set_skin(std::numeric_limits<double>::min());
      fresh_list.build(particles_);
    }
    const VerletList& list = current ? neighbors_ : fresh_list;
    const auto id = particles_.id();
    std::vector<PairContactLoads> out;
    const auto pairs = list.pairs();
    for (std::size_t p = 0; p < pairs.size(); ++p) {
      if (current && is_excluded(p)) {
        continue;
      }
      const auto [i, j] = pairs[p];
      if (!current && bonded(list.keys()[p])) {
        continue;
      }
      const auto touch = touching(i, j);
      if (!touch) {
        continue;
      }
      typename Contact::state_type copy = current ? pair_state_[p] : typename Contact::state_type{};
      const ContactForces f =
          contact_.evaluate(pair_kinematics(i, j, touch->normal, touch->overlap), parameters(i, j), copy, dt_);
      out.push_back({id[i], id[j], {-f.force, f.force, f.torque_i, f.torque_j}});
    }
    return out;
  }

  /// Bonds every pair the bond law accepts, searching as far as the law asks (its search_gap for the
  /// largest particle); returns the number of new bonds.
  std::size_t create_bonds()
    requires(Bond::enabled && requires(const Bond& law) { { law.search_gap(1.0) } -> std::convertible_to<double>; })
  {
    double largest = 0.0;
    for (const double r : particles_.radius()) {
      largest = std::max(largest, r);
    }
    if (!(largest > 0.0)) {
      return 0;
    }
    return create_bonds(bond_.search_gap(largest));
  }

  /// Adds a constant load (PointLoad) on the particle with its id; returns the load's index.
  std::size_t add_load(const PointLoad& load) {
    const std::size_t index = particle_index("load", load.id);
    check_load(load.force, load.torque, load.arm);
    loads_.push_back(load);
    load_index_.push_back(static_cast<std::uint32_t>(index));
    forces_current_ = false;
    return loads_.size() - 1;
  }
  /// Changes load k's force and torque (k: what add_load returned; its particle and arm stay).
  void set_load(std::size_t k, const Vec3& force, const Vec3& torque = Vec3::Zero()) {
    if (k >= loads_.size()) {
      throw InputError("breccia: set_load: load index = " + std::to_string(k) + " is outside the allowed range [0, " +
                       std::to_string(loads_.size()) +
                       ") of loads added (the index add_load returned, not a particle id)");
    }
    PointLoad& load = loads_[k];
    check_load(force, torque, load.arm);
    load.force = force;
    load.torque = torque;
    forces_current_ = false;
  }
  [[nodiscard]] std::span<const PointLoad> loads() const noexcept { return loads_; }

  /// Sets how the particle with this id moves (Motion). Throws InputError for an unknown id.
  void set_motion(ParticleId id, Motion motion) {
    particles_.set_motion(particle_index("set_motion", id), motion);
    forces_current_ = false;
  }

  // ---------------------------------------------------------------- access

  [[nodiscard]] ParticleStore& particles() noexcept { return particles_; }
  [[nodiscard]] const ParticleStore& particles() const noexcept { return particles_; }
  [[nodiscard]] std::span<PlaneWall> walls() noexcept { return walls_; }
  [[nodiscard]] std::span<const PlaneWall> walls() const noexcept { return walls_; }
  [[nodiscard]] const MaterialTable& materials() const noexcept { return materials_; }
  [[nodiscard]] std::span<const BondRecord> bonds() const noexcept { return bonds_; }
  [[nodiscard]] std::size_t intact_bond_count() const noexcept {
    return static_cast<std::size_t>(std::count_if(bonds_.begin(), bonds_.end(), [](const BondRecord& b) { return b.intact; }));
  }
  /// The failure code break_bonds records (BondBreak::mode): cut by the user, not by the law.
  static constexpr std::uint8_t cut_mode = 255;
  /// Breaks every intact bond for which cut(x_i, x_j) holds (x_i, x_j: its particles' centres now), as a
  /// pre-existing crack or joint: each is recorded in breaks() with mode cut_mode at the present time and
  /// step, and its pair is left to the contact law from now on. Returns the number broken.
  template <class Cut>
  std::size_t break_bonds(Cut&& cut)
    requires(Bond::enabled && std::predicate<Cut&, const Vec3&, const Vec3&>)
  {
    const auto x = particles_.position();
    const std::vector<std::uint32_t> index_of = particles_.index_by_id();
    std::size_t count = 0;
    for (BondRecord& b : bonds_) {
      if (!b.intact) {
        continue;
      }
      const Vec3& xi = x[index_of[b.id_i]];
      const Vec3& xj = x[index_of[b.id_j]];
      if (!cut(xi, xj)) {
        continue;
      }
      b.intact = false;
      breaks_.push_back({state_time(), step_, b.id_i, b.id_j, Vec3(0.5 * (xi + xj)), cut_mode});
      release_pair(pair_key(b.id_i, b.id_j));
      ++count;
    }
    if (count > 0) {
      forces_current_ = false;
    }
    return count;
  }
  /// Every bond failure so far, in the order they happened (within a step: in bond order).
  [[nodiscard]] std::span<const BondBreak> breaks() const noexcept { return breaks_; }

  /// Damage ratio D_r = (B0 - B) / B0 (the study's eq. 41): B0 bonds created, B of them intact; 0
  /// when there are no bonds.
  [[nodiscard]] double damage_ratio() const noexcept {
    return bonds_.empty() ? 0.0 : static_cast<double>(bonds_.size() - intact_bond_count()) / static_cast<double>(bonds_.size());
  }
  /// D_r of the bonds whose midpoint (the midpoint of the two centres now) lies in a region:
  /// inside(const Vec3&) -> bool. 0 when no bond lies in it.
  template <class Region>
  [[nodiscard]] double damage_ratio(Region&& inside) const {
    const auto x = particles_.position();
    const std::vector<std::uint32_t> index_of = particles_.index_by_id();  // the bonds' indices may predate a reorder
    std::size_t total = 0;
    std::size_t broken = 0;
    for (const BondRecord& b : bonds_) {
      if (inside(Vec3(0.5 * (x[index_of[b.id_i]] + x[index_of[b.id_j]])))) {
        ++total;
        broken += b.intact ? 0 : 1;
      }
    }
    return total == 0 ? 0.0 : static_cast<double>(broken) / static_cast<double>(total);
  }

  [[nodiscard]] Contact& contact_law() noexcept { return contact_; }
  [[nodiscard]] const Contact& contact_law() const noexcept { return contact_; }
  [[nodiscard]] Bond& bond_law() noexcept { return bond_; }
  [[nodiscard]] const Bond& bond_law() const noexcept { return bond_; }
  [[nodiscard]] Drag& drag_law() noexcept { return drag_; }
  [[nodiscard]] const Drag& drag_law() const noexcept { return drag_; }
  [[nodiscard]] Method& integrator() noexcept { return method_; }
  [[nodiscard]] const Method& integrator() const noexcept { return method_; }
  [[nodiscard]] Fluid& fluid() noexcept { return fluid_; }
  [[nodiscard]] const Fluid& fluid() const noexcept { return fluid_; }

  [[nodiscard]] const VerletList& neighbor_list() const noexcept { return neighbors_; }
  [[nodiscard]] double time() const noexcept { return time_; }
  [[nodiscard]] std::uint64_t step_count() const noexcept { return step_; }
  /// Touching particle pairs (not walls) in the last force evaluation.
  [[nodiscard]] std::size_t contact_count() const noexcept { return contact_count_; }
  /// How many times the neighbour lists were built so far (a diagnostic of the skin's choice).
  [[nodiscard]] std::uint64_t neighbor_build_count() const noexcept { return neighbors_.build_count(); }

  /// The time-step limits for the present particles, walls and expected impact speed.
  [[nodiscard]] TimestepLimits timestep_limits() const {
    TimestepLimits limits;
    if constexpr (Contact::enabled) {
      contact_timestep_limits(limits);
    }
    if constexpr (Bond::enabled) {
      bond_timestep_limit(limits);
    }
    if constexpr (fluid_reports_drag()) {
      const auto relaxation = fluid_.drag_relaxation();
      if (std::isfinite(relaxation.time)) {
        limits.drag = 2.0 * relaxation.time;
        limits.drag_source = "particle " + std::to_string(relaxation.id) +
                             ", drag relaxation time tau_p = m/(V beta) = " + detail::format_number(relaxation.time) +
                             " s at the last fluid solve";
      }
    }
    return limits;
  }

 private:
  /// The Rayleigh and Hertz limits and the contact damping's (core/timestep.hpp).
  void contact_timestep_limits(TimestepLimits& limits) const {
    const std::size_t n = particles_.size();
    const auto radius = particles_.radius();
    const auto mass = particles_.mass();
    const auto material = particles_.material();
    const auto velocity = particles_.velocity();
    // Smallest particle of each material (the Hertz time scales with R).
    std::vector<std::size_t> smallest(materials_.size(), n);
    double fastest = 0.0;
    for (std::size_t a = 0; a < n; ++a) {
      const Material& m = materials_[material[a]];
      const double density = mass[a] / (4.0 / 3.0 * pi * radius[a] * radius[a] * radius[a]);
      const double t = rayleigh_time(radius[a], density, m.shear_modulus(), m.poisson_ratio);
      if (t < limits.rayleigh) {
        limits.rayleigh = t;
        limits.rayleigh_source = "material '" + m.name + "', radius " + detail::format_number(radius[a]) + " m";
      }
      if (smallest[material[a]] == n || radius[a] < radius[smallest[material[a]]]) {
        smallest[material[a]] = a;
      }
      fastest = std::max(fastest, velocity[a].norm());
    }
    double wall_speed = 0.0;
    for (const PlaneWall& wall : walls_) {
      wall_speed = std::max(wall_speed, wall.mode() == WallMode::servo ? wall.servo_control().max_speed : wall.velocity().norm());
    }
    const double speed = expected_impact_speed_ >= 0.0 ? expected_impact_speed_ : 2.0 * fastest + wall_speed;
    const auto consider = [&](double m_star, double r_star, double e_star, MaterialIndex a, MaterialIndex b,
                              const std::string& what) {
      const double t = hertz_contact_time(m_star, r_star, e_star, speed);
      if (t < limits.contact) {
        limits.contact = t;
        limits.contact_source = what + " at " + detail::format_number(speed) + " m/s";
      }
      if constexpr (requires { { contact_.damping_ratio(a, b) } -> std::convertible_to<double>; }) {
        // The damped normal mode at the impact's largest overlap: omega^2 = S_n / m*, S_n = 2 E* sqrt(R* delta).
        if (speed > 0.0) {
          const double overlap = hertz_impact_overlap(m_star, r_star, e_star, speed);
          const double omega = std::sqrt(2.0 * e_star * std::sqrt(r_star * overlap) / m_star);
          const double ratio = contact_.damping_ratio(a, b);
          const double bound = 2.0 * damped_step_factor(ratio) / omega;
          if (ratio > 0.0) {
            limits.damping_accuracy = std::min(limits.damping_accuracy, 0.05 / (2.0 * ratio * omega));
          }
          if (bound < limits.damping) {
            limits.damping = bound;
            limits.damping_source = what + " at " + detail::format_number(speed) + " m/s: restitution " +
                                    detail::format_number(materials_.interaction(a, b).restitution) +
                                    ", damping ratio " + detail::format_number(ratio) + ", omega = " +
                                    detail::format_number(omega) + " rad/s at the impact's largest overlap";
          }
        }
      }
    };
    for (std::size_t ma = 0; ma < materials_.size(); ++ma) {
      if (smallest[ma] == n) {
        continue;
      }
      const std::size_t a = smallest[ma];
      const auto ia = static_cast<MaterialIndex>(ma);
      for (std::size_t mb = ma; mb < materials_.size(); ++mb) {
        if (smallest[mb] == n) {
          continue;
        }
        const std::size_t b = smallest[mb];
        const auto ib = static_cast<MaterialIndex>(mb);
        consider(mass[a] * mass[b] / (mass[a] + mass[b]), radius[a] * radius[b] / (radius[a] + radius[b]),
                 effective_youngs_modulus(materials_[ia], materials_[ib]), ia, ib,
                 "smallest particles of '" + materials_[ia].name + "' and '" + materials_[ib].name + "'");
      }
      for (const PlaneWall& wall : walls_) {
        consider(mass[a], radius[a], effective_youngs_modulus(materials_[ia], materials_[wall.material()]), ia,
                 wall.material(),
                 "smallest particle of '" + materials_[ia].name + "' on a wall of '" +
                     materials_[wall.material()].name + "'");
      }
    }
  }

  /// Whether the fluid model keeps the energy books the audit needs (fluid::Grid::supplied_work()).
  static constexpr bool fluid_keeps_energy_books() {
    if constexpr (Fluid::enabled) {
      return requires(const Fluid& f) {
        { f.supplied_work() } -> std::convertible_to<double>;
        { f.compression_energy() } -> std::convertible_to<double>;
        { f.energy_books_omit() } -> std::convertible_to<std::string>;
      };
    } else {
      return false;
    }
  }

  /// Whether the fluid model reports its drag relaxation time (fluid::Grid::drag_relaxation()).
  static constexpr bool fluid_reports_drag() {
    if constexpr (Fluid::enabled) {
      return requires(const Fluid& f) {
        { f.drag_relaxation().time } -> std::convertible_to<double>;
        { f.drag_relaxation().id } -> std::convertible_to<ParticleId>;
      };
    } else {
      return false;
    }
  }

 public:

  // ---------------------------------------------------------------- running

  /// Advances the system by one time step.
  void step() {
    prepare();
    if (audit_.active) {
      audit_before_step();
    }
    method_.before_forces(particles_, dt_);
    if constexpr (Method::drift_phase == DriftPhase::before_forces) {
      move_walls();
    }
    refresh();
    compute_forces<true>();
    method_.after_forces(particles_, dt_);
    if constexpr (Method::drift_phase == DriftPhase::after_forces) {
      move_walls();
    }
    ++step_;
    time_ += dt_;
    if (audit_.active) {
      audit_after_step();
    }
  }

  void run(std::uint64_t steps) {
    for (std::uint64_t s = 0; s < steps; ++s) {
      step();
    }
  }

  /// Runs `steps` steps and calls observe(*this) after each.
  template <class Observer>
  void run(std::uint64_t steps, Observer&& observe) {
    for (std::uint64_t s = 0; s < steps; ++s) {
      step();
      observe(*this);
    }
  }

  /// Evaluates the forces for the present state without advancing it: particles().force() and the
  /// walls' forces are set, while contact and bond histories, bonds and servo speeds stay as they are,
  /// so calling it (for output, say) does not change the run. With an integrator that keeps its forces
  /// from one step to the next (velocity Verlet), the forces it holds already belong to the present
  /// positions and are left as they are.
  void evaluate_forces() {
    prepare();  // with velocity Verlet this brings the held forces up to date if anything changed
    if constexpr (!Method::needs_initial_forces) {
      refresh();
      compute_forces<false>();
    }
  }

  // ---------------------------------------------------------------- checkpoints

  /// Whether checkpoint() and restore() are available: the laws' histories, and the fluid model's
  /// state when there is one, list their fields for the archive (core/archive.hpp).
  static constexpr bool checkpointable =
      archive::HasFields<const typename Contact::state_type, archive::Writer> &&
      archive::HasFields<const typename Bond::state_type, archive::Writer> &&
      (!Fluid::enabled || archive::HasFields<const Fluid, archive::Writer>);

  /// The state of the run as the bytes of a checkpoint file (core/archive.hpp): particles, walls,
  /// bonds with their histories and strengths, every break so far, point loads, the contact histories
  /// of pairs and walls, the neighbour lists' last build, the fluid model's state, gravity, time step,
  /// step count and time. The laws' parameters and the materials belong to the program: restore() reads
  /// a checkpoint into a simulation made the same way (same type, same materials), and the run then
  /// goes on to the last bit as if it had not stopped. io/checkpoint.hpp writes and reads files.
  [[nodiscard]] std::string checkpoint() const
    requires checkpointable
  {
    archive::Writer w;
    w.begin_section("CONF");
    w(configuration());
    w.end_section();
    state_sections(w, *this);
    return w.file(type_tag());
  }

  /// Replaces the whole state by a checkpoint's (the bytes checkpoint() gave; `source` names them in
  /// messages). Throws CheckpointError, and leaves this simulation as it was, when the bytes are
  /// truncated or damaged, of another format version, or were written by a simulation of another type
  /// or with other materials.
  void restore(std::string_view file, const std::string& source = "(in memory)")
    requires checkpointable
  {
    archive::Reader r(file, source);
    if (r.type_tag() != type_tag()) {
      r.fail("was written by another kind of simulation (" + r.type_tag() + "); this one is " + type_tag());
    }
    r.begin_section("CONF");
    std::vector<std::string> materials;
    r(materials);
    r.end_section();
    const std::vector<std::string> own = configuration();
    if (materials != own) {
      std::size_t k = 0;
      while (k < materials.size() && k < own.size() && materials[k] == own[k]) {
        ++k;
      }
      // n materials give n entries and n (n + 1) / 2 pairs.
      const auto count = [](std::size_t entries) {
        return static_cast<std::size_t>(std::lround((std::sqrt(9.0 + 8.0 * static_cast<double>(entries)) - 3.0) / 2.0));
      };
      r.fail("was written with other materials: " +
             (materials.size() != own.size()
                  ? std::to_string(count(materials.size())) + " materials against " + std::to_string(materials_.size()) +
                        " here"
                  : k < materials_.size() ? "material " + std::to_string(k) + " ('" + materials_[static_cast<MaterialIndex>(k)].name +
                                                "') differs"
                                          : "the coefficients of a pair of materials differ"));
    }
    // Read into copies: nothing changes unless all of it was read and agrees.
    Snapshot in(fluid_);
    state_sections(r, in);
    if (!r.at_end()) {
      r.fail("has bytes after its last section");
    }
    check_restored(r, in);
    particles_ = std::move(in.particles_);
    walls_ = std::move(in.walls_);
    wall_contacts_ = std::move(in.wall_contacts_);
    ++wall_list_version_;
    wall_reference_ = std::move(in.wall_reference_);
    bonds_ = std::move(in.bonds_);
    breaks_ = std::move(in.breaks_);
    loads_ = std::move(in.loads_);
    load_index_ = std::move(in.load_index_);
    neighbors_ = std::move(in.neighbors_);
    skin_set_ = in.skin_set_;
    pair_state_ = std::move(in.pair_state_);
    excluded_ = std::move(in.excluded_);
    fluid_ = std::move(in.fluid_);
    gravity_ = in.gravity_;
    dt_ = in.dt_;
    time_ = in.time_;
    step_ = in.step_;
    expected_impact_speed_ = in.expected_impact_speed_;
    checked_version_ = in.checked_version_;
    built_version_ = in.built_version_;
    structure_dirty_ = in.structure_dirty_;
    forces_current_ = in.forces_current_;
    forces_shape_ = in.forces_shape_;
    contact_count_ = in.contact_count_;
    bond_split_.clear();  // rebuilt from the bonds at the next bond loop
    ++pair_version_;      // the pair loop's split and active pairs likewise
  }

  // ---------------------------------------------------------------- diagnostics

  [[nodiscard]] Energies energies() const {
    Energies e;
    const std::size_t n = particles_.size();
    const auto x = particles_.position();
    const auto v = particles_.velocity();
    const auto w = particles_.angular_velocity();
    const auto mass = particles_.mass();
    const auto inertia = particles_.inertia();
    const auto motion = particles_.motion();
    for (std::size_t a = 0; a < n; ++a) {
      if (motion[a] == Motion::fixed) {
        continue;
      }
      e.kinetic_translational += 0.5 * mass[a] * v[a].squaredNorm();
      e.kinetic_rotational += 0.5 * inertia[a] * w[a].squaredNorm();
      e.gravitational -= mass[a] * gravity_.dot(x[a]);
    }
    if constexpr (Contact::enabled) {
      e.contact_elastic = contact_energy();
    }
    if constexpr (Bond::enabled) {
      for (const BondRecord& b : bonds_) {
        if (b.intact) {
          e.bond_strain += bond_.strain_energy(b.state);
        }
      }
    }
    return e;
  }

 private:
  struct WallContact {
    std::uint32_t index;  ///< storage index of the particle
    ParticleId id;
    typename Contact::state_type state;

    template <class Archive, class Self>
    static void fields(Archive& a, Self& s) {
      a(s.index, s.id, s.state);
    }
  };

  /// Elastic energy of all touching pairs and wall contacts. Uses the neighbour lists and contact
  /// histories when they are current; before the first step (or right after a structural change) it
  /// finds the touching pairs afresh, with zero tangential history.
  [[nodiscard]] double contact_energy() const {
    const auto x = particles_.position();
    const auto radius = particles_.radius();
    const auto material = particles_.material();
    const bool current = neighbors_.build_count() > 0 && !structure_dirty_ &&
                         built_version_ == particles_.structure_version() && neighbors_.size() == pair_state_.size();
    VerletList fresh_list;
    if (!current) {
      fresh_list.set_skin(std::numeric_limits<double>::min());
      fresh_list.build(particles_);
    }
    const VerletList& list = current ? neighbors_ : fresh_list;
    const typename Contact::state_type fresh{};
    double energy = 0.0;
    const auto pairs = list.pairs();
    for (std::size_t p = 0; p < pairs.size(); ++p) {
      if (current && is_excluded(p)) {
        continue;
      }
      const auto [i, j] = pairs[p];
      if (!current && bonded(list.keys()[p])) {
        continue;
      }
      const auto touch = touching(i, j);
      if (!touch) {
        continue;
      }
      if (touch->overlap > std::min(radius[i], radius[j])) {
        return std::numeric_limits<double>::quiet_NaN();  // unstable: the next step stops with the particles named
      }
      const ContactKinematics k = pair_kinematics(i, j, touch->normal, touch->overlap);
      energy += contact_.elastic_energy(k, parameters(i, j), current ? pair_state_[p] : fresh);
    }
    for (std::size_t wi = 0; wi < walls_.size(); ++wi) {
      const PlaneWall& wall = walls_[wi];
      const auto wall_energy = [&](std::uint32_t a, const typename Contact::state_type& state) {
        const double overlap = radius[a] - wall.distance(x[a]);
        if (overlap > 0.0) {
          energy += contact_.elastic_energy(wall_kinematics(a, wall, overlap), contact_.parameters(material[a], wall.material()),
                                            state);
        }
      };
      if (current && wi < wall_contacts_.size()) {
        for (const WallContact& c : wall_contacts_[wi]) {
          wall_energy(c.index, c.state);
        }
      } else {
        for (std::size_t a = 0; a < particles_.size(); ++a) {
          wall_energy(static_cast<std::uint32_t>(a), fresh);
        }
      }
    }
    return energy;
  }

  /// Whether an intact bond joins the pair with this key.
  [[nodiscard]] bool bonded(std::uint64_t key) const noexcept {
    if constexpr (Bond::enabled) {
      const auto found = std::lower_bound(bonds_.begin(), bonds_.end(), key, [](const BondRecord& b, std::uint64_t k) {
        return pair_key(b.id_i, b.id_j) < k;
      });
      return found != bonds_.end() && pair_key(found->id_i, found->id_j) == key && found->intact && !contact_on_bonded();
    } else {
      return false;
    }
  }

  void prepare() {
    if (!(dt_ > 0.0)) {
      throw InputError("breccia: time step = " + detail::format_number(dt_) +
                       " s is outside the allowed range (0, critical]: call set_timestep first (critical step now " +
                       detail::format_number(timestep_limits().critical()) + " s)");
    }
    if (checked_version_ != particles_.structure_version()) {
      check_timestep(dt_, timestep_limits());
      checked_version_ = particles_.structure_version();
    }
    if constexpr (fluid_reports_drag()) {
      check_drag_step();
    }
    if constexpr (Method::needs_initial_forces) {
      // The half kick before the forces needs F(t). It is still valid after a pure reorder (forces
      // travel with their particles), not after particles, radii, walls, bonds or gravity changed.
      if (!forces_current_ || forces_shape_ != particles_.shape_version()) {
        refresh();
        compute_forces<false>();
      }
    }
  }

  void move_walls() {
    for (PlaneWall& wall : walls_) {
      wall.advance(dt_);
    }
  }

  /// Stops on a non-finite state, and rebuilds the neighbour lists when they may have gone stale.
  void refresh() {
    const std::size_t n = particles_.size();
    const auto x = particles_.position();
    const auto v = particles_.velocity();
    const auto w = particles_.angular_velocity();
    bool rebuild = structure_dirty_ || neighbors_.build_count() == 0 || built_version_ != particles_.structure_version();
    // One pass: stop on a non-finite state and, when the list may be kept, find the largest displacement.
    const auto reference = neighbors_.reference_positions();
    const bool measure = Contact::enabled && !rebuild && reference.size() == n;
    // In parallel: a maximum and the first non-finite or too fast particle's index do not depend on the
    // threads.
    // The speed bound every speed_check_interval steps: a diverging run grows by orders of magnitude in
    // that many steps still, and the check costs a quarter as much (it adds 16 instructions a particle,
    // 1.1 % of a bonded step and 1.5 % of an unbonded one, when made every step).
    const bool check_speed = std::isfinite(speed_limit_) && step_ % speed_check_interval == 0;
    if (check_speed) {
      update_speed_limits();
    }
    const double* speed_squared = speed_squared_.data();
    const double* surface_squared = surface_squared_.data();
    double farthest = 0.0;
    std::size_t first_bad = n;
    std::size_t first_fast = n;
    BRECCIA_OMP(parallel for schedule(static) reduction(max : farthest) reduction(min : first_bad, first_fast) \
                if (n > parallel_threshold()))
    for (std::size_t a = 0; a < n; ++a) {
      if (!std::isfinite(x[a].sum() + v[a].sum() + w[a].sum())) {
        first_bad = std::min(first_bad, a);
      }
      if (check_speed && (v[a].squaredNorm() > speed_squared[a] || w[a].squaredNorm() > surface_squared[a])) {
        first_fast = std::min(first_fast, a);
      }
      if (measure) {
        farthest = std::max(farthest, (x[a] - reference[a]).squaredNorm());
      }
    }
    if (first_bad < n) {
      throw InstabilityError(describe_nonfinite(first_bad), step_, particles_.id()[first_bad]);
    }
    if (first_fast < n) {
      throw InstabilityError(describe_fast(first_fast), step_, particles_.id()[first_fast]);
    }
    if constexpr (Contact::enabled) {
      if (!rebuild) {
        const double moved = std::sqrt(farthest);
        double wall_moved = 0.0;
        for (std::size_t wi = 0; wi < walls_.size(); ++wi) {
          wall_moved = std::max(wall_moved, (walls_[wi].point() - wall_reference_[wi]).norm());
        }
        rebuild = moved > 0.5 * neighbors_.skin() || moved + wall_moved > neighbors_.skin();
      }
      if (rebuild) {
        rebuild_neighbors();
      }
    } else {
      if (rebuild) {
        remap_indices();
      }
    }
    built_version_ = particles_.structure_version();
    structure_dirty_ = false;
  }

  [[nodiscard]] std::string describe_nonfinite(std::size_t a) const {
    return "breccia: unstable run: particle " + std::to_string(particles_.id()[a]) +
           " has a non-finite position, velocity or angular velocity at step " + std::to_string(step_) +
           " (t = " + detail::format_number(time_) + " s); the time step " + detail::format_number(dt_) +
           " s may be too large (critical now " + detail::format_number(timestep_limits().critical()) + " s)";
  }

  /// The speed bounds of the particles (set_speed_limit), squared: of the centre, and of the spin (the bound
  /// over R). Rebuilt when particles or their radii or masses changed, or the limit did.
  void update_speed_limits() {
    const std::uint64_t version = particles_.structure_version() * 0x9E3779B97F4A7C15ULL ^ particles_.shape_version();
    if (version == speed_limit_version_ && speed_squared_.size() == particles_.size()) {
      return;
    }
    const std::size_t n = particles_.size();
    speed_squared_.resize(n);
    surface_squared_.resize(n);
    const auto radius = particles_.radius();
    for (std::size_t a = 0; a < n; ++a) {
      const double limit = speed_limit_ > 0.0 ? speed_limit_ : p_wave_speed(a);
      speed_squared_[a] = limit * limit;
      surface_squared_[a] = limit * limit / (radius[a] * radius[a]);
    }
    speed_limit_version_ = version;
  }

  /// sqrt(E (1 - nu) / (rho (1 + nu) (1 - 2 nu))) of particle a's material at its own density m / V.
  [[nodiscard]] double p_wave_speed(std::size_t a) const {
    const Material& m = materials_[particles_.material()[a]];
    const double r = particles_.radius()[a];
    const double density = particles_.mass()[a] / (4.0 / 3.0 * pi * r * r * r);
    const double nu = m.poisson_ratio;
    return std::sqrt(m.youngs_modulus * (1.0 - nu) / (density * (1.0 + nu) * (1.0 - 2.0 * nu)));
  }

  [[nodiscard]] std::string describe_fast(std::size_t a) const {
    const double limit = std::sqrt(speed_squared_[a]);
    const double speed = particles_.velocity()[a].norm();
    const double surface = particles_.angular_velocity()[a].norm() * particles_.radius()[a];
    const std::string bound = speed_limit_ > 0.0 ? std::string("the speed limit set")
                                                 : "the P-wave speed of its material '" +
                                                       materials_[particles_.material()[a]].name + "' at its density";
    return "breccia: unstable run: particle " + std::to_string(particles_.id()[a]) + " moves at " +
           detail::format_number(speed) + " m/s with its surface at " + detail::format_number(surface) +
           " m/s from its spin, above " + bound + ", " + detail::format_number(limit) + " m/s, at step " +
           std::to_string(step_) + " (t = " + detail::format_number(time_) + " s); the time step " +
           detail::format_number(dt_) + " s may be too large (critical now " +
           detail::format_number(timestep_limits().critical()) +
           " s), or a law or a load creates energy (set_speed_limit changes the bound)";
  }

  /// Stops a run whose step has come to exceed twice the smallest drag relaxation time the fluid model
  /// found at its last solve (the explicit drag update is unstable there).
  void check_drag_step() const {
    const auto relaxation = fluid_.drag_relaxation();
    if (dt_ > 2.0 * relaxation.time) {
      throw InstabilityError(
          "breccia: time step " + detail::format_number(dt_) +
              " s exceeds the stability bound of the explicit drag, 2 tau_p = " +
              detail::format_number(2.0 * relaxation.time) + " s: particle " + std::to_string(relaxation.id) +
              " has a drag relaxation time tau_p = m/(V beta) = " + detail::format_number(relaxation.time) +
              " s at the fluid solve before step " + std::to_string(step_) + " (t = " + detail::format_number(time_) +
              " s); reduce the time step to at most " + detail::format_number(2.0 * relaxation.time) +
              " s (recommended " + detail::format_number(relaxation.time) + " s)",
          step_, relaxation.id);
    }
  }

  /// The energy audit's books (set_energy_check). At each check the energy is taken as the integrator
  /// keeps it: symplectic Euler's kinetic energy 1/2 m v_{n-1/2}.v_{n+1/2} with the elastic energies and
  /// the work of the state x_n the step evaluated, velocity Verlet's 1/2 m v^2 - dt^2 |F|^2 / (8 m) at the
  /// step's end (both the leapfrog's own energy, which it conserves exactly for a linear system).
  struct Audit {
    EnergyCheck check;
    bool active = false;
    bool started = false;
    std::uint64_t steps = 0;   // steps audited
    double start = 0.0;        // E_0 (J)
    double work = 0.0;         // work of the loads and walls summed over the steps audited (J)
    double work_in = 0.0;      // its positive part, step by step, plus gravity's, check by check (J)
    double origin = 0.0;       // work (loads, walls) and gravitational energy at the start
    double gravity_start = 0.0;
    double gravity_last = 0.0;
    double fluid_start = 0.0;    // the liquid's compression energy at the start (J)
    double fluid_origin = 0.0;   // its supplied work at the start (J)
    double fluid_last = 0.0;     // its supplied work at the last check (J)
    // at a check's step, before it: the velocities, the contact energy and the work and gravitational
    // energy of x_n (symplectic Euler)
    std::vector<Vec3> velocity, spin;
    double contact = 0.0, work_before = 0.0, gravity = 0.0;
    std::vector<Vec3> load_point;        // each load's point of application before the step
    std::vector<Quaternion> load_turn;   // and its particle's orientation
    std::vector<Vec3> wall_point;        // each wall's reference point before the step
  };

  [[nodiscard]] bool audit_due() const noexcept {
    return !audit_.started || (audit_.steps + 1) % audit_.check.interval == 0;
  }

  void audit_before_step() {
    const auto x = particles_.position();
    const auto q = particles_.orientation();
    audit_.load_point.resize(loads_.size());
    audit_.load_turn.resize(loads_.size());
    for (std::size_t k = 0; k < loads_.size(); ++k) {
      audit_.load_point[k] = x[load_index_[k]] + q[load_index_[k]] * loads_[k].arm;
      audit_.load_turn[k] = q[load_index_[k]];
    }
    audit_.wall_point.resize(walls_.size());
    for (std::size_t w = 0; w < walls_.size(); ++w) {
      audit_.wall_point[w] = walls_[w].point();
    }
    if (audit_due()) {
      for (const Motion m : particles_.motion()) {
        if (m == Motion::prescribed) {
          throw InputError("breccia: energy check: a prescribed particle's driven motion does work the audit does "
                           "not book; the check is not available with prescribed particles (clear_energy_check)");
        }
      }
      if constexpr (Method::drift_phase == DriftPhase::after_forces) {
        audit_.velocity.assign(particles_.velocity().begin(), particles_.velocity().end());
        audit_.spin.assign(particles_.angular_velocity().begin(), particles_.angular_velocity().end());
        audit_.contact = Contact::enabled ? contact_energy() : 0.0;
        audit_.work_before = audit_.work;
        audit_.gravity = energies().gravitational;
      }
    }
  }

  void audit_after_step() {
    const auto x = particles_.position();
    const auto q = particles_.orientation();
    double step_work = 0.0;
    for (std::size_t k = 0; k < loads_.size(); ++k) {
      const std::uint32_t a = load_index_[k];
      const Eigen::AngleAxisd turn(q[a] * audit_.load_turn[k].conjugate());
      step_work += loads_[k].force.dot(x[a] + q[a] * loads_[k].arm - audit_.load_point[k]) +
                   loads_[k].torque.dot(turn.angle() * turn.axis());
    }
    for (std::size_t w = 0; w < walls_.size(); ++w) {
      step_work -= walls_[w].force().dot(walls_[w].point() - audit_.wall_point[w]);  // the wall pushes with -force()
    }
    const bool due = audit_due();
    audit_.work += step_work;
    audit_.work_in += std::max(step_work, 0.0);
    ++audit_.steps;
    if (!due) {
      return;
    }
    // The energy, the work of the loads and walls, and the gravitational energy, all of one state.
    double energy = 0.0, work = 0.0, gravity = 0.0;
    const auto mass = particles_.mass();
    const auto inertia = particles_.inertia();
    const auto motion = particles_.motion();
    const auto v = particles_.velocity();
    const auto w = particles_.angular_velocity();
    if constexpr (Method::drift_phase == DriftPhase::after_forces) {
      for (std::size_t a = 0; a < particles_.size(); ++a) {
        if (motion[a] != Motion::fixed) {
          energy += 0.5 * mass[a] * audit_.velocity[a].dot(v[a]) + 0.5 * inertia[a] * audit_.spin[a].dot(w[a]);
        }
      }
      energy += audit_.contact;
      work = audit_.work_before;
      gravity = audit_.gravity;
    } else {
      const auto f = particles_.force();
      const auto t = particles_.torque();
      for (std::size_t a = 0; a < particles_.size(); ++a) {
        if (motion[a] != Motion::fixed) {
          energy += 0.5 * mass[a] * v[a].squaredNorm() - dt_ * dt_ * f[a].squaredNorm() / (8.0 * mass[a]) +
                    0.5 * inertia[a] * w[a].squaredNorm() - dt_ * dt_ * t[a].squaredNorm() / (8.0 * inertia[a]);
        }
      }
      energy += Contact::enabled ? contact_energy() : 0.0;
      work = audit_.work;
      gravity = energies().gravitational;
    }
    if constexpr (Bond::enabled) {
      for (const BondRecord& b : bonds_) {
        if (b.intact) {
          energy += bond_.strain_energy(b.state);
        }
      }
    }
    double supplied = 0.0;  // the liquid's supplied work (fluid models that keep energy books)
    if constexpr (fluid_keeps_energy_books()) {
      supplied = fluid_.supplied_work();
    }
    if (!audit_.started) {
      audit_.started = true;
      audit_.start = energy;
      audit_.origin = work;
      audit_.gravity_start = audit_.gravity_last = gravity;
      audit_.work_in = 0.0;
      if constexpr (fluid_keeps_energy_books()) {
        audit_.fluid_start = fluid_.compression_energy();
      }
      audit_.fluid_origin = audit_.fluid_last = supplied;
      return;
    }
    audit_.work_in += std::max(audit_.gravity_last - gravity, 0.0);  // gravity's work is the fall of its potential
    audit_.gravity_last = gravity;
    audit_.work_in += std::max(supplied - audit_.fluid_last, 0.0);
    audit_.fluid_last = supplied;
    const double given = work - audit_.origin - (gravity - audit_.gravity_start) + audit_.fluid_start +
                         (supplied - audit_.fluid_origin);
    const double excess = energy - (audit_.start + given);
    const double allowed = (audit_.check.factor - 1.0) * (audit_.start + audit_.fluid_start + audit_.work_in);
    if (excess > allowed) {
      std::size_t fastest = 0;
      double most = -1.0;
      for (std::size_t a = 0; a < particles_.size(); ++a) {
        const double k = mass[a] * v[a].squaredNorm() + inertia[a] * w[a].squaredNorm();
        if (k > most) {
          most = k;
          fastest = a;
        }
      }
      const ParticleId id = particles_.empty() ? 0 : particles_.id()[fastest];
      throw InstabilityError(
          "breccia: unstable run: the kinetic and elastic energy " + detail::format_number(energy) + " J at step " +
              std::to_string(step_) + " (t = " + detail::format_number(time_) + " s) exceeds what the run was given, " +
              detail::format_number(audit_.start) + " J at the start of the energy check plus " +
              detail::format_number(given) + " J of work by gravity, loads and walls" +
              (fluid_keeps_energy_books() ? std::string(" and of the liquid (its compression at the start and its "
                                                        "inlets' and fixed pressures' work)")
                                          : std::string()) +
              ", by " +
              detail::format_number(excess) + " J, more than the allowed (factor - 1) x " +
              detail::format_number(audit_.start + audit_.fluid_start + audit_.work_in) + " J = " +
              detail::format_number(allowed) +
              " J; the most energetic particle is " + std::to_string(id) + " (kinetic energy " +
              detail::format_number(0.5 * most) + " J); a law, a load or the time step creates energy",
          step_, id);
    }
  }

  void rebuild_neighbors() {
    ++pair_version_;  // the list and its exclusions change
    if (!skin_set_) {
      double sum = 0.0;
      for (const double r : particles_.radius()) {
        sum += r;
      }
      if (!particles_.empty()) {
        neighbors_.set_skin(0.3 * sum / static_cast<double>(particles_.size()));
        skin_set_ = true;
      }
    }
    remap_indices();
    // Pairs: carry each contact's history over by key (both lists are sorted by key).
    old_keys_.assign(neighbors_.keys().begin(), neighbors_.keys().end());
    old_states_.swap(pair_state_);
    neighbors_.build(particles_);
    const auto keys = neighbors_.keys();
    pair_state_.assign(keys.size(), typename Contact::state_type{});
    for (std::size_t p = 0, q = 0; p < keys.size() && q < old_keys_.size();) {
      if (keys[p] == old_keys_[q]) {
        pair_state_[p] = old_states_[q];
        ++p;
        ++q;
      } else if (keys[p] < old_keys_[q]) {
        ++p;
      } else {
        ++q;
      }
    }
    std::vector<std::uint64_t>().swap(old_keys_);  // scratch of the carry-over, not held between builds
    std::vector<typename Contact::state_type>().swap(old_states_);
    if constexpr (Bond::enabled) {
      // Intact bonds keep their pairs out of the contact law.
      excluded_.assign(keys.size(), 0);
      for (std::size_t p = 0, b = 0; p < keys.size() && b < bonds_.size();) {
        const std::uint64_t bond_key = pair_key(bonds_[b].id_i, bonds_[b].id_j);
        if (keys[p] == bond_key) {
          excluded_[p] = bonds_[b].intact && !contact_on_bonded() ? 1 : 0;
          ++p;
          ++b;
        } else if (keys[p] < bond_key) {
          ++p;
        } else {
          ++b;
        }
      }
    }
    // Walls: particles within the skin of each wall, ordered by id, histories carried over by id.
    const auto x = particles_.position();
    const auto radius = particles_.radius();
    const auto id = particles_.id();
    wall_reference_.resize(walls_.size());
    for (std::size_t wi = 0; wi < walls_.size(); ++wi) {
      wall_reference_[wi] = walls_[wi].point();
      std::vector<WallContact> fresh;
      for (std::size_t a = 0; a < particles_.size(); ++a) {
        if (walls_[wi].distance(x[a]) < radius[a] + neighbors_.skin()) {
          fresh.push_back({static_cast<std::uint32_t>(a), id[a], typename Contact::state_type{}});
        }
      }
      std::sort(fresh.begin(), fresh.end(), [](const WallContact& l, const WallContact& r) { return l.id < r.id; });
      const std::vector<WallContact>& old = wall_contacts_[wi];
      for (std::size_t p = 0, q = 0; p < fresh.size() && q < old.size();) {
        if (fresh[p].id == old[q].id) {
          fresh[p].state = old[q].state;
          ++p;
          ++q;
        } else if (fresh[p].id < old[q].id) {
          ++p;
        } else {
          ++q;
        }
      }
      wall_contacts_[wi] = std::move(fresh);
    }
    ++wall_list_version_;
    built_version_ = particles_.structure_version();
  }

  [[nodiscard]] BondLoads bond_loads_at(const BondRecord& b, const std::vector<std::uint32_t>& index_of) const
    requires(Bond::enabled)
  {
    if (!b.intact) {
      return {};
    }
    BondRecord at = b;
    at.i = index_of[b.id_i];
    at.j = index_of[b.id_j];
    typename Bond::state_type copy = b.state;
    BondForces f;
    if constexpr (requires { bond_.template evaluate<false>(bond_kinematics(at), copy, dt_); }) {
      f = bond_.template evaluate<false>(bond_kinematics(at), copy, dt_);
    } else {
      f = bond_.evaluate(bond_kinematics(at), copy, dt_);
    }
    if (f.broken) {
      return {};
    }
    return {-f.force, f.force, f.torque_i, f.torque_j};
  }

  /// Storage indices of the bonds' and loads' particles after the particles were added to or reordered.
  void remap_indices() {
    if (bonds_.empty() && loads_.empty()) {
      return;
    }
    const std::vector<std::uint32_t> index_of = particles_.index_by_id();
    for (BondRecord& b : bonds_) {
      b.i = index_of[b.id_i];
      b.j = index_of[b.id_j];
    }
    for (std::size_t k = 0; k < loads_.size(); ++k) {
      load_index_[k] = index_of[loads_[k].id];
    }
  }

  static void check_load(const Vec3& force, const Vec3& torque, const Vec3& arm) {
    for (int c = 0; c < 3; ++c) {
      require_finite("load force[" + std::to_string(c) + "]", force[c]);
      require_finite("load torque[" + std::to_string(c) + "]", torque[c]);
      require_finite("load arm[" + std::to_string(c) + "]", arm[c]);
    }
  }

  /// Storage index of the particle with this id; InputError naming `what` and the id when there is none.
  [[nodiscard]] std::size_t particle_index(std::string_view what, ParticleId id) const {
    const std::size_t index = particles_.find(id);
    if (index == particles_.size()) {
      std::string message = "breccia: ";
      message += what;
      const std::string ids =
          particles_.empty() ? std::string("none: no particles yet") : std::to_string(particles_.next_id() - 1);
      message += ": particle id = " + std::to_string(id) + " is not a particle of this simulation (ids are 0 to " +
                 ids + ", in the order particles were added)";
      throw InputError(message);
    }
    return index;
  }

  /// What the bond law is given to bond the particles at storage indices i and j (id[i] < id[j]).
  [[nodiscard]] BondCandidate candidate(std::uint32_t i, std::uint32_t j) const {
    const auto x = particles_.position();
    const auto q = particles_.orientation();
    const auto radius = particles_.radius();
    const auto mass = particles_.mass();
    const auto material = particles_.material();
    const auto id = particles_.id();
    return {x[i], x[j], q[i], q[j], radius[i], radius[j], mass[i], mass[j], material[i], material[j], id[i], id[j]};
  }

  /// The kinematics of bond b's particles now.
  [[nodiscard]] BondKinematics bond_kinematics(const BondRecord& b) const noexcept {
    const auto x = particles_.position();
    const auto q = particles_.orientation();
    const auto v = particles_.velocity();
    const auto w = particles_.angular_velocity();
    return {x[b.i], x[b.j], q[b.i], q[b.j], v[b.i], v[b.j], w[b.i], w[b.j]};
  }

  /// After bonds were added: the lists, the forces and the time-step limit follow.
  void bonds_changed() noexcept {
    structure_dirty_ = true;
    forces_current_ = false;
    checked_version_ = ~std::uint64_t{0};  // bonds enter the time-step limit
  }

  /// The time of the positions forces are evaluated at: the step's start for an integrator that
  /// drifts after the forces, its end for one that drifts before.
  [[nodiscard]] double state_time() const noexcept {
    return Method::drift_phase == DriftPhase::before_forces ? time_ + dt_ : time_;
  }

  [[nodiscard]] bool contact_on_bonded() const noexcept {
    if constexpr (requires { { bond_.contact_on_bonded_pairs() } -> std::convertible_to<bool>; }) {
      return bond_.contact_on_bonded_pairs();
    } else {
      return false;
    }
  }

  /// dt <= f min_i min(sqrt(m_i / sum k_t), sqrt(I_i / sum k_r)), sums over the intact bonds of i.
  void bond_timestep_limit(TimestepLimits& limits) const {
    const std::size_t n = particles_.size();
    std::vector<double> translational(n, 0.0);
    std::vector<double> rotational(n, 0.0);
    std::vector<double> factor(n, 1.0);
    const std::vector<std::uint32_t> index_of = particles_.index_by_id();
    for (const BondRecord& b : bonds_) {
      if (!b.intact) {
        continue;
      }
      const BondStiffness k = bond_.stiffness(b.state);
      for (const std::size_t a : {std::size_t{index_of[b.id_i]}, std::size_t{index_of[b.id_j]}}) {
        translational[a] += k.translational;
        rotational[a] += k.rotational;
        factor[a] = std::min(factor[a], k.step_factor);
      }
    }
    const auto mass = particles_.mass();
    const auto inertia = particles_.inertia();
    const auto id = particles_.id();
    for (std::size_t a = 0; a < n; ++a) {
      const auto consider = [&](double limit, const char* what) {
        if (limit < limits.bond) {
          limits.bond = limit;
          limits.bond_source = std::string(what) + " of particle " + std::to_string(id[a]);
        }
      };
      if (translational[a] > 0.0) {
        consider(factor[a] * std::sqrt(mass[a] / translational[a]), "translation");
      }
      if (rotational[a] > 0.0) {
        consider(factor[a] * std::sqrt(inertia[a] / rotational[a]), "rotation");
      }
    }
  }

  [[nodiscard]] bool is_excluded(std::size_t p) const noexcept {
    if constexpr (Bond::enabled) {
      return excluded_[p] != 0;
    } else {
      return false;
    }
  }

  [[nodiscard]] const typename Contact::pair_parameters& parameters(std::uint32_t i, std::uint32_t j) const noexcept {
    const auto material = particles_.material();
    return contact_.parameters(material[i], material[j]);
  }

  struct Touch {
    Vec3 normal;     ///< unit, from i to j
    double overlap;  ///< R_i + R_j - |x_j - x_i| > 0
  };
  /// The normal and overlap of a pair whose spheres overlap; nothing for a pair that does not touch.
  [[nodiscard]] std::optional<Touch> touching(std::uint32_t i, std::uint32_t j) const noexcept {
    const auto x = particles_.position();
    const auto radius = particles_.radius();
    const Vec3 d = x[j] - x[i];
    const double reach = radius[i] + radius[j];
    const double squared = d.squaredNorm();
    if (squared >= reach * reach) {
      return std::nullopt;
    }
    const double distance = std::sqrt(squared);
    // Coincident centres give a zero normal; the overlap (R_i + R_j) exceeds a radius and is reported.
    return Touch{distance > 0.0 ? Vec3(d / distance) : Vec3(Vec3::Zero()), reach - distance};
  }

  /// Makes a history fresh; one that is fresh already is only read (most pairs of a Verlet list do not
  /// touch, and a write per pair and step costs memory bandwidth).
  template <class State>
  static void forget(State& state) noexcept {
    const State fresh{};  // not a static: its guard would be checked in every call
    if constexpr (std::is_trivially_copyable_v<State>) {
      if (std::memcmp(&state, &fresh, sizeof(State)) == 0) {
        return;
      }
    }
    state = fresh;
  }

  /// The history a law updates: the stored one in a time step, a copy of it otherwise.
  template <bool Advance, class State>
  [[nodiscard]] static State& history(State& stored, State& scratch) {
    if constexpr (Advance) {
      return stored;
    } else {
      scratch = stored;
      return scratch;
    }
  }

  [[nodiscard]] ContactKinematics pair_kinematics(std::uint32_t i, std::uint32_t j, const Vec3& normal,
                                                  double overlap) const noexcept {
    const auto radius = particles_.radius();
    const auto mass = particles_.mass();
    return {normal,
            overlap,
            radius[i] * radius[j] / (radius[i] + radius[j]),
            mass[i] * mass[j] / (mass[i] + mass[j]),
            radius[i] - 0.5 * overlap,
            radius[j] - 0.5 * overlap,
            particles_.velocity()[i],
            particles_.velocity()[j],
            particles_.angular_velocity()[i],
            particles_.angular_velocity()[j]};
  }

  [[nodiscard]] ContactKinematics wall_kinematics(std::uint32_t a, const PlaneWall& wall, double overlap) const noexcept {
    const double radius = particles_.radius()[a];
    return {-wall.normal(),
            overlap,
            radius,
            particles_.mass()[a],
            radius - 0.5 * overlap,
            0.0,
            particles_.velocity()[a],
            wall.velocity(),
            particles_.angular_velocity()[a],
            Vec3::Zero()};
  }

  [[noreturn]] void fail_overlap(std::uint32_t i, std::uint32_t j, double overlap) const {
    const auto id = particles_.id();
    const double smaller = std::min(particles_.radius()[i], particles_.radius()[j]);
    throw InstabilityError("breccia: unstable run: particles " + std::to_string(id[i]) + " and " + std::to_string(id[j]) +
                               " overlap by " + detail::format_number(overlap) + " m, more than the smaller radius " +
                               detail::format_number(smaller) + " m, at step " + std::to_string(step_) + " (t = " +
                               detail::format_number(time_) + " s); reduce the time step " +
                               detail::format_number(dt_) + " s",
                           step_, id[i]);
  }

  [[noreturn]] void fail_wall_overlap(std::uint32_t a, std::size_t wall, double overlap) const {
    const auto id = particles_.id();
    throw InstabilityError("breccia: unstable run: particle " + std::to_string(id[a]) + " overlaps wall " +
                               std::to_string(wall) + " by " + detail::format_number(overlap) +
                               " m, more than its radius " + detail::format_number(particles_.radius()[a]) +
                               " m, at step " + std::to_string(step_) + " (t = " + detail::format_number(time_) +
                               " s); reduce the time step " + detail::format_number(dt_) + " s",
                           step_, id[a]);
  }

  /// Advance = true in a time step: contact and bond histories move on, bonds may break, servo walls
  /// set their speed. Advance = false evaluates the same forces on copies of the histories.
  template <bool Advance>
  void compute_forces() {
    const std::size_t n = particles_.size();
    auto force = particles_.force();
    auto torque = particles_.torque();
    auto rolling = particles_.rolling_resistance();
    const auto mass = particles_.mass();
    BRECCIA_OMP(parallel for schedule(static) if (n > parallel_threshold()))
    for (std::size_t a = 0; a < n; ++a) {
      force[a] = mass[a] * gravity_;
      torque[a].setZero();
      rolling[a] = 0.0;
    }
    const auto orientation = particles_.orientation();
    for (std::size_t k = 0; k < loads_.size(); ++k) {
      const PointLoad& load = loads_[k];
      const std::uint32_t a = load_index_[k];
      force[a] += load.force;
      torque[a] += load.torque;
      if (!load.arm.isZero(0.0)) {
        torque[a] += (orientation[a] * load.arm).cross(load.force);
      }
    }
    for (PlaneWall& wall : walls_) {
      wall.begin_force_sum();
    }
    contact_count_ = 0;
    if constexpr (Contact::enabled) {
      pair_forces<Advance>();
      wall_forces<Advance>();
    }
    if constexpr (Bond::enabled) {
      bond_forces<Advance>();
    }
    if constexpr (Fluid::enabled) {
      fluid_.couple(particles_, drag_, time_, dt_, Advance);
    }
    if constexpr (Advance) {
      for (PlaneWall& wall : walls_) {
        wall.update_servo(dt_);
      }
    }
    forces_current_ = true;
    forces_shape_ = particles_.shape_version();
  }

  template <bool Advance>
  void pair_forces() {
    const auto x = particles_.position();
    const auto v = particles_.velocity();
    const auto w = particles_.angular_velocity();
    const auto radius = particles_.radius();
    auto force = particles_.force();
    auto torque = particles_.torque();
    auto rolling = particles_.rolling_resistance();
    const auto pairs = neighbors_.pairs();
    // Each thread walks the pairs of its own particles in key order and adds their loads at once
    // (ordered_sums); the few whose other particle another thread owns are computed first.
    // With bonds, the loop walks only the pairs no intact bond excludes (active_pairs_, rebuilt when
    // the list or an exclusion changes); an excluded pair adds nothing, so the sums stay as they were.
    if constexpr (Bond::enabled) {
      if (active_version_ != pair_version_) {
        active_pairs_.clear();
        for (std::size_t p = 0; p < pairs.size(); ++p) {
          if (!is_excluded(p)) {
            active_pairs_.push_back(static_cast<std::uint32_t>(p));
          }
        }
        active_version_ = pair_version_;
      }
    }
    const auto listed = [this](std::size_t q) -> std::size_t {
      if constexpr (Bond::enabled) {
        return active_pairs_[q];
      } else {
        return q;
      }
    };
    const std::size_t entries = Bond::enabled ? active_pairs_.size() : pairs.size();
    const std::size_t team = entries > parallel_threshold() ? static_cast<std::size_t>(thread_count()) : 1;
    const auto keys = neighbors_.keys();
    const auto split_pairs = [&] {
      pair_split_.build(entries, team, [&](std::size_t q) { return keys[listed(q)]; },
                        [&](std::size_t q) { return static_cast<double>(pair_weight_[q]); }, pair_shares_.shares());
    };
    if (!pair_split_.fits(entries, team) || pair_split_version_ != pair_version_) {
      // Segments of about equal work: a pair that touches now (and so most likely in the steps until
      // the list changes) costs about four that do not (kinematics, contact law, loads added); each
      // thread's share of it follows its measured speed (WorkShares), kept from list to list.
      if (pair_shares_.team() != team) {
        pair_shares_.reset(team);
      }
      pair_weight_.resize(team > 1 ? entries : 0);
      for (std::size_t q = 0; q < pair_weight_.size(); ++q) {
        const auto [i, j] = pairs[listed(q)];
        pair_weight_[q] = touching(i, j) ? 4 : 1;
      }
      split_pairs();
      pair_split_version_ = pair_version_;
    }
    pair_tally_.assign(team, PairTally{});
    using State = typename Contact::state_type;
    constexpr std::size_t lanes = contact_batch();
    // A pair whose spheres overlap by more than the smaller radius adds nothing; the first one in key
    // order is reported after the loop.
    const auto too_deep = [&](std::size_t p, std::uint32_t i, std::uint32_t j, double overlap, PairTally& tally) {
      if (overlap <= std::min(radius[i], radius[j])) {
        return false;
      }
      if (p < tally.first_overlap) {
        tally.first_overlap = p;
        tally.overlap = overlap;
      }
      return true;
    };
    // The pairs at `positions` one after another.
    const auto one_by_one = [&](PairTally& tally, const std::size_t* positions, std::size_t count, PairLoads* out) {
      for (std::size_t k = 0; k < count; ++k) {
        if (k + prefetch_distance < count) {  // the higher particle of a pair ahead: anywhere in the arrays
          prefetch_element(pairs[listed(positions[k + prefetch_distance])].j, x, radius, v, w);
        }
        const std::size_t p = listed(positions[k]);
        out[k].touching = false;
        const auto [i, j] = pairs[p];
        const auto touch = touching(i, j);
        if (!touch) {
          if constexpr (Advance) {
            forget(pair_state_[p]);
          }
          continue;
        }
        if (too_deep(p, i, j, touch->overlap, tally)) {
          continue;
        }
        const ContactKinematics kin = pair_kinematics(i, j, touch->normal, touch->overlap);
        State scratch;
        out[k].forces = contact_.evaluate(kin, parameters(i, j), history<Advance>(pair_state_[p], scratch), dt_);
        out[k].touching = true;
        ++tally.touching;
      }
    };
    // The same in blocks of ordered_block pairs: first which of them touch, without a branch on it (as
    // good as random: 43 % of the listed pairs touch in the settled unbonded slab), then the touching ones
    // in batches of `lanes` through the law's evaluate_batch (a short batch repeats its first contact in
    // the other lanes).
    const auto in_batches = [&](PairTally& tally, const std::size_t* positions, std::size_t count, PairLoads* out) {
      std::array<std::uint8_t, ordered_block> touches;
      std::array<std::uint8_t, ordered_block> listed_touching;  // positions in the block
      std::array<std::uint8_t, ordered_block> listed_apart;
      ContactBatch<lanes> batch;
      const auto put = [&](std::size_t k, const ContactForces& forces) {
        out[k].forces = forces;
        out[k].touching = true;
        ++tally.touching;
      };
      for (std::size_t from = 0; from < count; from += ordered_block) {
        const std::size_t to = std::min(count, from + ordered_block);
        for (std::size_t k = from; k < to; ++k) {
          if (k + prefetch_distance < count) {  // the higher particle of a pair ahead: anywhere in the arrays
            prefetch_element(pairs[listed(positions[k + prefetch_distance])].j, x, radius, v, w);
          }
          const auto [i, j] = pairs[listed(positions[k])];
          const double reach = radius[i] + radius[j];
          touches[k - from] = (x[j] - x[i]).squaredNorm() < reach * reach ? 1 : 0;  // as touching() decides
          out[k].touching = false;
        }
        const std::size_t touching_count =
            list_where(to - from, [&](std::size_t k) { return touches[k] != 0; }, listed_touching.data());
        if constexpr (Advance) {
          const std::size_t apart_count =
              list_where(to - from, [&](std::size_t k) { return touches[k] == 0; }, listed_apart.data());
          for (std::size_t r = 0; r < apart_count; ++r) {
            forget(pair_state_[listed(positions[from + listed_apart[r]])]);
          }
        }
        for (std::size_t r = 0; r < touching_count; ++r) {
          const std::size_t k = from + listed_touching[r];
          const std::size_t p = listed(positions[k]);
          const auto [i, j] = pairs[p];
          const auto touch = touching(i, j);
          if (too_deep(p, i, j, touch->overlap, tally)) {
            continue;
          }
          batch.template add<Advance>(pair_kinematics(i, j, touch->normal, touch->overlap), parameters(i, j),
                                      pair_state_[p], k);
          if (batch.full()) {
            batch.flush(contact_, dt_, put);
          }
        }
      }
      batch.flush(contact_, dt_, put);
    };
    const bool batched = contact_batched();
    // `slot`: ordered_sums' slot, one per thread at a time (the tallies' sums do not depend on it).
    const auto evaluate = [&](std::size_t slot, const std::size_t* positions, std::size_t count, PairLoads* out) {
      PairTally tally = pair_tally_[slot];  // a local copy: the slots' tallies share cache lines
      if constexpr (lanes > 1) {
        if (batched) {
          in_batches(tally, positions, count, out);
          pair_tally_[slot] = tally;
          return;
        }
      }
      one_by_one(tally, positions, count, out);
      pair_tally_[slot] = tally;
    };
    const auto add_lower = [&](std::size_t q, const PairLoads& l) {
      if (l.touching) {
        const std::uint32_t i = pairs[listed(q)].i;
        force[i] -= l.forces.force;
        torque[i] += l.forces.torque_i;
        rolling[i] += l.forces.rolling_i;
      }
    };
    const auto add_higher = [&](std::size_t q, const PairLoads& l) {
      if (l.touching) {
        const std::uint32_t j = pairs[listed(q)].j;
        force[j] += l.forces.force;
        torque[j] += l.forces.torque_j;
        rolling[j] += l.forces.rolling_j;
      }
    };
    if (sums_on_threads(team, pair_split_, pair_crossing_, pair_shares_, pair_walk_time_, evaluate, add_lower,
                        add_higher)) {
      split_pairs();
    }
    PairTally all;
    for (const PairTally& t : pair_tally_) {
      all.touching += t.touching;
      if (t.first_overlap < all.first_overlap) {
        all.first_overlap = t.first_overlap;
        all.overlap = t.overlap;
      }
    }
    if (all.first_overlap < pairs.size()) {
      fail_overlap(pairs[all.first_overlap].i, pairs[all.first_overlap].j, all.overlap);
    }
    contact_count_ += all.touching;
  }

  template <bool Advance>
  void wall_forces() {
    const auto x = particles_.position();
    const auto v = particles_.velocity();
    const auto w = particles_.angular_velocity();
    const auto mass = particles_.mass();
    const auto radius = particles_.radius();
    const auto material = particles_.material();
    auto force = particles_.force();
    auto torque = particles_.torque();
    auto rolling = particles_.rolling_resistance();
    // All walls in one parallel region. Thread t evaluates, wall after wall, the contacts of the particles
    // whose storage index lies in its own range (about the one the integrator's loop gives it), so every
    // particle gets its wall loads in the order of the walls, as one serial pass adds them, and no thread
    // waits for another between walls. Then each wall's own sums are made by one thread in its list's
    // order (the walls shared among the threads), starting from zero as one serial pass does; one thread
    // alone makes them as it goes.
    wall_offset_.resize(walls_.size() + 1);
    wall_offset_[0] = 0;
    for (std::size_t wi = 0; wi < walls_.size(); ++wi) {
      wall_offset_[wi + 1] = wall_offset_[wi] + wall_contacts_[wi].size();
    }
    const std::size_t total = wall_offset_.back();
    if (total == 0) {
      return;
    }
    const std::size_t team = total > parallel_threshold() ? static_cast<std::size_t>(thread_count()) : 1;
    if (team > 1 && (wall_owned_team_ != team || wall_owned_version_ != wall_list_version_)) {
      // wall_owned_[wi * team + t]: positions in wall wi's list of the particles range t holds. The range
      // is a function of the storage index alone, so a particle stays with one thread on every wall; the
      // lists are remade with the walls' contact lists, which any change of the particles remakes.
      const std::size_t n = particles_.size();
      wall_owned_.assign(walls_.size() * team, {});
      for (std::size_t wi = 0; wi < walls_.size(); ++wi) {
        const std::vector<WallContact>& contacts = wall_contacts_[wi];
        for (std::size_t q = 0; q < contacts.size(); ++q) {
          const std::size_t t = std::min(team - 1, static_cast<std::size_t>(contacts[q].index) * team / n);
          wall_owned_[wi * team + t].push_back(static_cast<std::uint32_t>(q));
        }
      }
      wall_owned_team_ = team;
      wall_owned_version_ = wall_list_version_;
    }
    if (team > 1) {
      wall_out_.resize(total);
      wall_flag_.assign(total, 0);  // set where a contact touches
    }
    wall_overlap_.assign(team, WallOverlap{});
    const bool batched = contact_batched();
    const auto note_overlap = [](WallOverlap& first, std::size_t wi, std::size_t q) {
      if (wi < first.wall || (wi == first.wall && q < first.position)) {
        first = {wi, q};
      }
    };
    // Wall wi's contacts at positions at(0), ..., at(count - 1) of its list, in blocks: a block's contacts
    // are evaluated into a buffer first, then the loads of those that touch are added onto the particles
    // and record(q, forces) is called for each, in order (for the wall's sums); a particle that overlaps the
    // wall by more than its radius adds nothing and is noted in `first`. (Added at once, the loads were
    // read back as pairs of doubles right after the law had written them one by one, a stalled
    // store-to-load forwarding on every contact: a quarter of the wall loop's time.)
    const auto walk = [&](std::size_t wi, std::size_t count, const auto& at, const auto& record, WallOverlap& first) {
      const PlaneWall& wall = walls_[wi];
      std::vector<WallContact>& contacts = wall_contacts_[wi];
      std::array<ContactForces, ordered_block> out;
      std::array<std::uint8_t, ordered_block> touching;
      std::array<std::uint8_t, ordered_block> loaded;  // positions in `out`
      // The touching contacts, listed without a branch (list_where), then their loads added in order.
      const auto add_block = [&](std::size_t from, std::size_t to) {
        const std::size_t loaded_count =
            list_where(to - from, [&](std::size_t k) { return touching[k] != 0; }, loaded.data());
        for (std::size_t r = 0; r < loaded_count; ++r) {
          const std::size_t q = at(from + loaded[r]);
          const ContactForces& f = out[loaded[r]];
          const std::uint32_t a = contacts[q].index;
          force[a] -= f.force;
          torque[a] += f.torque_i;
          rolling[a] += f.rolling_i;
          record(q, f);
        }
      };
      for (std::size_t from = 0; from < count; from += ordered_block) {
        const std::size_t to = std::min(count, from + ordered_block);
        if constexpr (contact_batch() > 1) {
          if (batched) {  // the block's touching contacts found first, then evaluated in batches
            std::array<double, ordered_block> overlap;
            std::array<std::uint8_t, ordered_block> listed;
            for (std::size_t k = from; k < to; ++k) {
              if (k + prefetch_distance < count) {
                prefetch_element(contacts[at(k + prefetch_distance)].index, x, radius, v, w, mass);
              }
              const std::uint32_t a = contacts[at(k)].index;
              overlap[k - from] = radius[a] - wall.distance(x[a]);
              touching[k - from] = overlap[k - from] > 0.0 ? 1 : 0;
            }
            if constexpr (Advance) {
              const std::size_t apart =
                  list_where(to - from, [&](std::size_t k) { return touching[k] == 0; }, listed.data());
              for (std::size_t r = 0; r < apart; ++r) {
                forget(contacts[at(from + listed[r])].state);
              }
            }
            const std::size_t touching_count =
                list_where(to - from, [&](std::size_t k) { return touching[k] != 0; }, listed.data());
            ContactBatch<contact_batch()> batch;  // (not a local constexpr: GCC 12 fails on it here)
            const auto put = [&](std::size_t k, const ContactForces& forces) { out[k] = forces; };
            for (std::size_t r = 0; r < touching_count; ++r) {
              const std::size_t k = listed[r];
              const std::size_t q = at(from + k);
              WallContact& c = contacts[q];
              const std::uint32_t a = c.index;
              if (overlap[k] > radius[a]) {
                note_overlap(first, wi, q);
                touching[k] = 0;
                continue;
              }
              batch.template add<Advance>(wall_kinematics(a, wall, overlap[k]),
                                          contact_.parameters(material[a], wall.material()), c.state, k);
              if (batch.full()) {
                batch.flush(contact_, dt_, put);
              }
            }
            batch.flush(contact_, dt_, put);
            add_block(from, to);
            continue;
          }
        }
        for (std::size_t k = from; k < to; ++k) {
          touching[k - from] = 0;
          if (k + prefetch_distance < count) {  // a wall's particles are spread through the arrays
            prefetch_element(contacts[at(k + prefetch_distance)].index, x, radius, v, w, mass);
          }
          const std::size_t q = at(k);
          WallContact& c = contacts[q];
          const std::uint32_t a = c.index;
          const double overlap = radius[a] - wall.distance(x[a]);
          if (overlap <= 0.0) {
            if constexpr (Advance) {
              forget(c.state);
            }
            continue;
          }
          if (overlap > radius[a]) {
            note_overlap(first, wi, q);
            continue;
          }
          const ContactKinematics kin = wall_kinematics(a, wall, overlap);
          typename Contact::state_type scratch;
          out[k - from] = contact_.evaluate(kin, contact_.parameters(material[a], wall.material()),
                                            history<Advance>(c.state, scratch), dt_);
          touching[k - from] = 1;
        }
        add_block(from, to);
      }
    };
    // A wall's sums over its touching contacts, in the order they are added.
    struct WallSum {
      Vec3 force = Vec3::Zero();
      double stiffness = 0.0;
      std::size_t count = 0;
      void add(const Vec3& f, double k) {
        force += f;
        stiffness += k;
        ++count;
      }
    };
    const auto sum_wall = [&](std::size_t wi) {
      WallSum sum;
      for (std::size_t slot = wall_offset_[wi]; slot < wall_offset_[wi + 1]; ++slot) {
        if (wall_flag_[slot] == 1) {
          sum.add(wall_out_[slot].force, wall_out_[slot].normal_stiffness);
        }
      }
      walls_[wi].add_contacts(sum.force, sum.stiffness, sum.count);
    };
    if (team == 1) {
      // One thread: the sums are made as the contacts are evaluated, in the list's order.
      for (std::size_t wi = 0; wi < walls_.size(); ++wi) {
        WallSum sum;
        walk(
            wi, wall_contacts_[wi].size(), [](std::size_t k) { return k; },
            [&](std::size_t, const ContactForces& f) { sum.add(f.force, f.normal_stiffness); },
            wall_overlap_[0]);
        walls_[wi].add_contacts(sum.force, sum.stiffness, sum.count);
      }
    } else {
      const std::size_t wall_count = walls_.size();
      BRECCIA_OMP(parallel num_threads(static_cast<int>(team)))
      {
        // With fewer threads than asked, the ranges are shared round-robin; a range stays with one thread.
        for (std::size_t t = team_member(); t < team; t += team_size()) {
          WallOverlap first;
          for (std::size_t wi = 0; wi < wall_count; ++wi) {
            const std::size_t offset = wall_offset_[wi];
            const std::vector<std::uint32_t>& owned = wall_owned_[wi * team + t];
            walk(
                wi, owned.size(), [&](std::size_t k) { return static_cast<std::size_t>(owned[k]); },
                [&](std::size_t q, const ContactForces& f) {
                  const std::size_t slot = offset + q;
                  wall_flag_[slot] = 1;
                  wall_out_[slot] = {f.force, f.normal_stiffness};
                },
                first);
          }
          wall_overlap_[t] = first;
        }
        BRECCIA_OMP(barrier)
        BRECCIA_OMP(for schedule(dynamic, 1))
        for (std::size_t wi = 0; wi < wall_count; ++wi) {
          sum_wall(wi);
        }
      }
    }
    WallOverlap first;
    for (const WallOverlap& o : wall_overlap_) {
      note_overlap(first, o.wall, o.position);
    }
    if (first.wall < walls_.size()) {
      const std::uint32_t a = wall_contacts_[first.wall][first.position].index;
      fail_wall_overlap(a, first.wall, radius[a] - walls_[first.wall].distance(x[a]));
    }
  }

  template <bool Advance>
  void bond_forces()
    requires(Bond::enabled)
  {
    const auto x = particles_.position();
    const auto q = particles_.orientation();
    const auto v = particles_.velocity();
    const auto w = particles_.angular_velocity();
    auto force = particles_.force();
    auto torque = particles_.torque();
    // Each thread walks the bonds of its own particles in key order and adds their loads at once
    // (ordered_sums); the few whose other particle another thread owns are computed first. Breaks are
    // recorded afterwards by one thread in key order (they are rare, and they change the contact list).
    const std::size_t team = bonds_.size() > parallel_threshold() ? static_cast<std::size_t>(thread_count()) : 1;
    const auto split_bonds = [&] {
      bond_split_.build(
          bonds_.size(), team, [this](std::size_t q) { return pair_key(bonds_[q].id_i, bonds_[q].id_j); },
          [](std::size_t) { return 1.0; }, bond_shares_.shares());
    };
    if (!bond_split_.fits(bonds_.size(), team)) {
      if (bond_shares_.team() != team) {
        bond_shares_.reset(team);
      }
      split_bonds();
    }
    bond_broken_.resize(team);
    using State = typename Bond::state_type;
    constexpr std::size_t lanes = bond_batch();
    // The bonds at `positions` in batches of `lanes` intact bonds (the law's evaluate_batch, when it has
    // one; a short batch repeats its first bond in the other lanes).
    // `worker`: ordered_sums' slot, one per thread at a time (the breaks are sorted afterwards).
    const auto evaluate = [&](std::size_t worker, const std::size_t* positions, std::size_t count, BondForces* out) {
      LawBatch<BondKinematics, NoParameter, State, BondForces, lanes> batch;
      const auto law = [&](const BondKinematics* k, const NoParameter* const*, State* const* st, BondForces* result) {
        if constexpr (lanes == 1) {
          result[0] = bond_.evaluate(k[0], *st[0], dt_);
        } else {
          bond_.evaluate_batch(k, st, dt_, result);
        }
      };
      const auto put = [&](std::size_t k, const BondForces& result) {
        out[k] = result;
        if constexpr (Advance) {
          if (result.broken) {
            bond_broken_[worker].push_back({positions[k], result.failure_mode});
          }
        }
      };
      const NoParameter none;
      for (std::size_t k = 0; k < count; ++k) {
        if (k + 2 * prefetch_distance < count) {  // the record of the bond twice as far ahead, all of it
          prefetch_record(bonds_[positions[k + 2 * prefetch_distance]]);
        }
        if (k + prefetch_distance < count) {  // the higher particle of a bond ahead: anywhere in the arrays
          prefetch_element(bonds_[positions[k + prefetch_distance]].j, x, q, v, w);
        }
        BondRecord& b = bonds_[positions[k]];
        if (!b.intact) {
          out[k] = BondForces{.broken = true};  // no loads (and not a new break: it is not intact)
          continue;
        }
        batch.template add<Advance>(BondKinematics{x[b.i], x[b.j], q[b.i], q[b.j], v[b.i], v[b.j], w[b.i], w[b.j]}, none,
                                    b.state, k);
        if (batch.full()) {
          batch.flush(law, put);
        }
      }
      batch.flush(law, put);
    };
    const auto add_lower = [&](std::size_t q, const BondForces& f) {
      if (!f.broken) {
        const std::uint32_t a = bonds_[q].i;
        force[a] -= f.force;
        torque[a] += f.torque_i;
      }
    };
    const auto add_higher = [&](std::size_t q, const BondForces& f) {
      if (!f.broken) {
        const std::uint32_t a = bonds_[q].j;
        force[a] += f.force;
        torque[a] += f.torque_j;
      }
    };
    if (sums_on_threads(team, bond_split_, bond_crossing_, bond_shares_, bond_walk_time_, evaluate, add_lower,
                        add_higher)) {
      split_bonds();
    }
    if constexpr (Advance) {
      std::vector<std::pair<std::size_t, std::uint8_t>>& broken = bond_broken_[0];
      for (std::size_t t = 1; t < team; ++t) {
        broken.insert(broken.end(), bond_broken_[t].begin(), bond_broken_[t].end());
        bond_broken_[t].clear();
      }
      std::sort(broken.begin(), broken.end());
      for (const auto& [q, mode] : broken) {
        BondRecord& b = bonds_[q];
        b.intact = false;
        breaks_.push_back({state_time(), step_, b.id_i, b.id_j, Vec3(0.5 * (x[b.i] + x[b.j])), mode});
        release_pair(pair_key(b.id_i, b.id_j));
      }
      broken.clear();
    }
  }

  /// ordered_sums over `split` on `team` threads. With adaptive balance each segment's walk is timed and
  /// handed to `shares`; true when the shares changed (the caller then cuts its list anew).
  template <class Result, class Evaluate, class AddLower, class AddHigher>
  bool sums_on_threads(std::size_t team, const KeyOrderedSplit& split, std::vector<std::vector<Result>>& crossing,
                       WorkShares& shares, std::vector<double>& walk_time, Evaluate&& evaluate, AddLower&& add_lower,
                       AddHigher&& add_higher) {
    size_crossing(split, crossing);
    const bool measure = team > 1 && balance_.adaptive;
    walk_time.assign(team, 0.0);
    std::size_t ran_with = 1;
    BRECCIA_OMP(parallel num_threads(static_cast<int>(team)) if (team > 1))
    {
      if (team_member() == 0) {
        ran_with = team_size();
      }
      ordered_sums(split, crossing, evaluate, add_lower, add_higher,
                   measure ? std::span<double>(walk_time) : std::span<double>());
    }
    return measure && ran_with == team && shares.record(split, walk_time);
  }

  /// Bonds evaluated at once: the law's `batch` when it has evaluate_batch (TimoshenkoBeam: one per SIMD
  /// lane), else 1.
  static constexpr std::size_t bond_batch() {
    if constexpr (requires(const Bond& law, const BondKinematics* k, typename Bond::state_type* const* st,
                           BondForces* out) {
                    { Bond::batch } -> std::convertible_to<std::size_t>;
                    law.evaluate_batch(k, st, 0.0, out);
                  }) {
      return Bond::batch;
    } else {
      return 1;
    }
  }
  /// Contacts the law evaluates at once: its `batch` when it has evaluate_batch and batched() (HertzMindlin:
  /// one per SIMD lane), else 1.
  static constexpr std::size_t contact_batch() {
    if constexpr (requires(const Contact& law, const ContactKinematics* k,
                           const typename Contact::pair_parameters* const* p, typename Contact::state_type* const* st,
                           ContactForces* out) {
                    { Contact::batch } -> std::convertible_to<std::size_t>;
                    law.evaluate_batch(k, p, st, 0.0, out);
                    { Contact::batched() } -> std::convertible_to<bool>;
                  }) {
      return Contact::batch;
    } else {
      return 1;
    }
  }
  /// Whether the pair and wall loops take their contacts in batches here (the law's batched(), checked at
  /// run time).
  static bool contact_batched() {
    if constexpr (contact_batch() > 1) {
      return Contact::batched();
    } else {
      return false;
    }
  }
  /// What a checkpoint holds besides the configuration, read into here before it replaces the
  /// simulation's own (same names as the members, so that state_sections serves both).
  struct Snapshot {
    explicit Snapshot(const Fluid& fluid) : fluid_(fluid) {}  // the fluid model's parameters stay the program's
    ParticleStore particles_;
    std::vector<PlaneWall> walls_;
    std::vector<std::vector<WallContact>> wall_contacts_;
    std::vector<Vec3> wall_reference_;
    std::vector<BondRecord> bonds_;
    std::vector<BondBreak> breaks_;
    std::vector<PointLoad> loads_;
    std::vector<std::uint32_t> load_index_;
    VerletList neighbors_;
    bool skin_set_ = false;
    std::vector<typename Contact::state_type> pair_state_;
    std::vector<std::uint8_t> excluded_;
    Fluid fluid_;
    Vec3 gravity_ = Vec3::Zero();
    double dt_ = 0.0;
    double time_ = 0.0;
    std::uint64_t step_ = 0;
    double expected_impact_speed_ = 0.0;
    std::uint64_t checked_version_ = 0;
    std::uint64_t built_version_ = 0;
    bool structure_dirty_ = false;
    bool forces_current_ = false;
    std::uint64_t forces_shape_ = 0;
    std::size_t contact_count_ = 0;
  };

  /// The sections of a checkpoint after its configuration, in order: written from the simulation
  /// (Self = const Simulation) or read into a Snapshot.
  template <class Archive, class Self>
  static void state_sections(Archive& a, Self& s) {
    const auto section = [&a](const char* tag, auto&&... parts) {
      a.begin_section(tag);
      a(parts...);
      a.end_section();
    };
    section("PART", s.particles_);
    section("WALL", s.walls_, s.wall_contacts_, s.wall_reference_);
    section("BOND", s.bonds_, s.breaks_);
    section("LOAD", s.loads_, s.load_index_);
    section("PAIR", s.neighbors_, s.skin_set_, s.pair_state_, s.excluded_);
    if constexpr (Fluid::enabled) {
      section("FLUI", s.fluid_);
    } else {
      section("FLUI");
    }
    section("CLCK", s.gravity_, s.dt_, s.time_, s.step_, s.expected_impact_speed_, s.checked_version_, s.built_version_,
            s.structure_dirty_, s.forces_current_, s.forces_shape_, s.contact_count_);
  }

  /// The type a checkpoint was written by (the C++ type's name where RTTI is on).
  [[nodiscard]] static std::string type_tag() {
#if defined(__cpp_rtti) || defined(__GXX_RTTI)
    return std::string("breccia::Simulation ") + typeid(Simulation).name();
#else
    return "breccia::Simulation (contact history " + std::to_string(sizeof(typename Contact::state_type)) +
           " B, bond state " + std::to_string(sizeof(typename Bond::state_type)) + " B, fluid " +
           (Fluid::enabled ? "on" : "off") + ")";
#endif
  }

  /// The materials and the coefficients of every pair, each as the archive's bytes: what a checkpoint
  /// has to agree with.
  [[nodiscard]] std::vector<std::string> configuration() const {
    std::vector<std::string> entries;
    for (std::size_t a = 0; a < materials_.size(); ++a) {
      archive::Writer w;
      w(materials_[static_cast<MaterialIndex>(a)]);
      entries.push_back(w.bytes());
    }
    for (std::size_t a = 0; a < materials_.size(); ++a) {
      for (std::size_t b = a; b < materials_.size(); ++b) {
        archive::Writer w;
        w(materials_.interaction(static_cast<MaterialIndex>(a), static_cast<MaterialIndex>(b)));
        entries.push_back(w.bytes());
      }
    }
    return entries;
  }

  /// Every index a later step follows must lie in range, and every per-pair array must match the list.
  void check_restored(const archive::Reader& r, const Snapshot& in) const {
    const ParticleStore& particles = in.particles_;
    const std::vector<PlaneWall>& walls = in.walls_;
    const std::vector<std::vector<WallContact>>& wall_contacts = in.wall_contacts_;
    const std::vector<Vec3>& wall_reference = in.wall_reference_;
    const std::vector<BondRecord>& bonds = in.bonds_;
    const std::vector<PointLoad>& loads = in.loads_;
    const std::vector<std::uint32_t>& load_index = in.load_index_;
    const VerletList& neighbors = in.neighbors_;
    const std::vector<typename Contact::state_type>& pair_state = in.pair_state_;
    const std::vector<std::uint8_t>& excluded = in.excluded_;
    const bool structure_dirty = in.structure_dirty_;
    const std::size_t n = particles.size();
    const auto bad = [&](const std::string& what) { r.fail("is inconsistent: " + what); };
    const std::size_t sizes[] = {particles.position().size(), particles.velocity().size(), particles.angular_velocity().size(),
                                 particles.orientation().size(), particles.force().size(), particles.torque().size(),
                                 particles.rolling_resistance().size(), particles.radius().size(), particles.mass().size(),
                                 particles.inertia().size(), particles.material().size(), particles.motion().size()};
    for (const std::size_t size : sizes) {
      if (size != n) {
        bad("a particle array holds " + std::to_string(size) + " entries, the ids " + std::to_string(n));
      }
    }
    if (n > std::numeric_limits<std::uint32_t>::max()) {
      bad("more particles than 32-bit indices address");
    }
    for (std::size_t a = 0; a < n; ++a) {
      if (particles.material()[a] >= materials_.size()) {
        bad("particle " + std::to_string(particles.id()[a]) + " has material index " +
            std::to_string(particles.material()[a]) + ", outside [0, " + std::to_string(materials_.size()) + ")");
      }
      if (!(particles.radius()[a] > 0.0 && particles.mass()[a] > 0.0 && particles.inertia()[a] > 0.0) ||
          !std::isfinite(particles.radius()[a] + particles.mass()[a] + particles.inertia()[a])) {
        bad("particle " + std::to_string(particles.id()[a]) + " has radius " +
            detail::format_number(particles.radius()[a]) + " m, mass " + detail::format_number(particles.mass()[a]) +
            " kg and moment of inertia " + detail::format_number(particles.inertia()[a]) +
            " kg m^2; each must be finite and > 0");
      }
      if (static_cast<unsigned>(particles.motion()[a]) > static_cast<unsigned>(Motion::pinned)) {
        bad("particle " + std::to_string(particles.id()[a]) + " has an unknown motion code");
      }
    }
    // Particles are never removed, so the ids are 0 ... n - 1, each once, and the next is n (checked
    // without a table by id: a damaged id must not make a huge allocation).
    std::vector<ParticleId> ids(particles.id().begin(), particles.id().end());
    std::sort(ids.begin(), ids.end());
    for (std::size_t k = 0; k < n; ++k) {
      if (ids[k] != k) {
        bad(k > 0 && ids[k] == ids[k - 1] ? "two particles have the id " + std::to_string(ids[k])
                                          : "the particle ids are not 0 ... " + std::to_string(n - 1));
      }
    }
    if (particles.next_id() != n) {
      bad("the next particle id is " + std::to_string(particles.next_id()) + ", not " + std::to_string(n));
    }
    const auto known = [&](ParticleId id) { return id < n; };
    for (const PlaneWall& wall : walls) {
      if (wall.material() >= materials_.size()) {
        bad("a wall has material index " + std::to_string(wall.material()));
      }
      if (static_cast<unsigned>(wall.mode()) > static_cast<unsigned>(WallMode::servo)) {
        bad("a wall has an unknown mode");
      }
    }
    if (wall_contacts.size() != walls.size()) {
      bad(std::to_string(walls.size()) + " walls but contact lists for " + std::to_string(wall_contacts.size()));
    }
    if (wall_reference.size() != walls.size() && !structure_dirty) {  // a wall added since the last build sets the flag
      bad(std::to_string(walls.size()) + " walls but reference points for " + std::to_string(wall_reference.size()) +
          ", and no rebuild due");
    }
    for (const auto& list : wall_contacts) {
      for (const WallContact& c : list) {
        if (c.index >= n || particles.id()[c.index] != c.id) {
          bad("a wall contact names particle index " + std::to_string(c.index));
        }
      }
    }
    for (const BondRecord& b : bonds) {
      const std::string which = "a bond between particles " + std::to_string(b.id_i) + " and " + std::to_string(b.id_j);
      if (!known(b.id_i) || !known(b.id_j)) {
        bad(which + " names a particle that is not there");
      }
      if (b.id_i >= b.id_j) {
        bad(which + " does not list the lower id first");
      }
      if (b.i >= n || b.j >= n || particles.id()[b.i] != b.id_i || particles.id()[b.j] != b.id_j) {
        bad(which + " has storage indices " + std::to_string(b.i) + " and " + std::to_string(b.j) +
            " that do not hold them");
      }
    }
    if (load_index.size() != loads.size()) {
      bad(std::to_string(loads.size()) + " loads but " + std::to_string(load_index.size()) + " load indices");
    }
    for (std::size_t k = 0; k < loads.size(); ++k) {
      if (!known(loads[k].id) || load_index[k] >= n) {
        bad("a load names particle " + std::to_string(loads[k].id));
      }
    }
    const auto pairs = neighbors.pairs();
    if (neighbors.keys().size() != pairs.size() || pair_state.size() != pairs.size() ||
        (Bond::enabled && excluded.size() != pairs.size())) {
      bad("the neighbour list has " + std::to_string(pairs.size()) + " pairs, " + std::to_string(pair_state.size()) +
          " contact histories and " + std::to_string(excluded.size()) + " bond flags");
    }
    for (const PairIndex& p : pairs) {
      if (p.i >= n || p.j >= n) {
        bad("a listed pair names particle index " + std::to_string(std::max(p.i, p.j)));
      }
    }
    if (!neighbors.reference_positions().empty() && neighbors.reference_positions().size() != n) {
      bad("the neighbour list's positions are of " + std::to_string(neighbors.reference_positions().size()) +
          " particles, not " + std::to_string(n));
    }
    if (!(neighbors.skin() > 0.0)) {
      bad("the neighbour list's skin is " + detail::format_number(neighbors.skin()) + " m");
    }
  }

  /// A broken bond hands its pair to the contact law with a fresh history.
  void release_pair(std::uint64_t key) {
    if (contact_on_bonded()) {
      return;  // the contact law already acts on the pair, with its own history
    }
    if constexpr (Contact::enabled) {
      const auto keys = neighbors_.keys();
      const auto found = std::lower_bound(keys.begin(), keys.end(), key);
      if (found != keys.end() && *found == key) {
        const auto p = static_cast<std::size_t>(found - keys.begin());
        excluded_[p] = 0;
        pair_state_[p] = typename Contact::state_type{};
        ++pair_version_;
      }
    }
  }

  MaterialTable materials_;
  [[no_unique_address]] Contact contact_;
  [[no_unique_address]] Bond bond_;
  [[no_unique_address]] Drag drag_;
  [[no_unique_address]] Method method_;
  [[no_unique_address]] Fluid fluid_;

  ParticleStore particles_;
  std::vector<PlaneWall> walls_;
  std::vector<BondRecord> bonds_;
  std::vector<BondBreak> breaks_;
  KeyOrderedSplit bond_split_;                           // the bonds among the threads (bond_forces)
  std::vector<std::vector<BondForces>> bond_crossing_;   // per segment: its crossing bonds' loads
  std::vector<double> bond_walk_time_;                   // per segment: seconds of its walk, last pass
  WorkShares bond_shares_;                               // each thread's share of the bonds
  LoadBalance balance_;
  std::vector<std::vector<std::pair<std::size_t, std::uint8_t>>> bond_broken_;  // per ordered_sums slot: new breaks
  /// Entries (contacts or bonds) gathered for a law's evaluate_batch, `Lanes` at a time: add() each one,
  /// flush() when full() and after the last; a short batch repeats its first entry in the other lanes.
  /// Each entry has its kinematics, a law parameter it points to (NoParameter: none) and its history,
  /// the stored one in a time step (Advance), a copy otherwise. flush(evaluate, put) calls
  /// evaluate(kinematics, parameters, histories, results) for all lanes, then put(at, result) for each
  /// entry added, `at` being what add() was given.
  struct NoParameter {};
  template <class Kinematics, class Parameter, class State, class Result, std::size_t Lanes>
  struct LawBatch {
    std::array<Kinematics, Lanes> kin;
    std::array<const Parameter*, Lanes> parameter{};
    std::array<State*, Lanes> state{};
    std::array<State, Lanes> copy;  // histories evaluated but not advanced; padding of a short batch
    std::array<std::size_t, Lanes> at{};
    std::size_t filled = 0;

    template <bool Advance>
    void add(const Kinematics& k, const Parameter& p, State& stored, std::size_t where) {
      kin[filled] = k;
      parameter[filled] = &p;
      if constexpr (Advance) {
        state[filled] = &stored;
      } else {
        copy[filled] = stored;
        state[filled] = &copy[filled];
      }
      at[filled] = where;
      ++filled;
    }
    [[nodiscard]] bool full() const noexcept { return filled == Lanes; }
    template <class Evaluate, class Put>
    void flush(Evaluate&& evaluate, Put&& put) {
      if (filled == 0) {
        return;
      }
      for (std::size_t l = filled; l < Lanes; ++l) {
        kin[l] = kin[0];
        parameter[l] = parameter[0];
        copy[l] = *state[0];
        state[l] = &copy[l];
      }
      std::array<Result, Lanes> result;
      evaluate(kin.data(), parameter.data(), state.data(), result.data());
      for (std::size_t l = 0; l < filled; ++l) {
        put(at[l], result[l]);
      }
      filled = 0;
    }
  };
  /// The touching contacts of the pair and wall loops, where contact_batched() holds.
  template <std::size_t Lanes>
  struct ContactBatch : LawBatch<ContactKinematics, typename Contact::pair_parameters, typename Contact::state_type,
                                 ContactForces, Lanes> {
    using Base = LawBatch<ContactKinematics, typename Contact::pair_parameters, typename Contact::state_type,
                          ContactForces, Lanes>;
    template <class Put>
    void flush(const Contact& law, double dt, Put&& put) {
      Base::flush([&](const auto* k, const auto* p, const auto* st, ContactForces* out) {
        law.evaluate_batch(k, p, st, dt, out);
      }, put);
    }
  };
  struct PairLoads {
    ContactForces forces;
    bool touching;  // forces holds its loads
    friend bool has_loads(const PairLoads& l) noexcept { return l.touching; }  // see ordered_sums
  };
  struct PairTally {
    std::size_t touching = 0;
    std::size_t first_overlap = ~std::size_t{0};  // the first pair, in key order, that overlaps too far
    double overlap = 0.0;
  };
  KeyOrderedSplit pair_split_;                           // the walked pairs among the threads (pair_forces)
  std::uint64_t pair_version_ = 0;                       // counts changes of the list or its exclusions
  std::uint64_t pair_split_version_ = ~std::uint64_t{0};  // the pair_version_ pair_split_ was made for
  std::vector<std::uint32_t> active_pairs_;              // with bonds: the listed pairs not excluded
  std::uint64_t active_version_ = ~std::uint64_t{0};     // the pair_version_ active_pairs_ was made for
  std::vector<std::vector<PairLoads>> pair_crossing_;    // per segment: its crossing pairs' loads
  std::vector<PairTally> pair_tally_;                    // per ordered_sums slot
  std::vector<std::uint8_t> pair_weight_;                // on threads: each walked pair's expected cost
  std::vector<double> pair_walk_time_;                   // per segment: seconds of its walk, last pass
  WorkShares pair_shares_;                               // each thread's share of the walked pairs
  std::vector<std::uint8_t> wall_flag_;                  // wall_forces: 1 where wall_out_ holds loads
  struct WallLoad {
    Vec3 force;               // on the wall
    double normal_stiffness;  // of the contact
  };
  std::vector<WallLoad> wall_out_;       // wall_forces on threads: every wall's contacts, wall after wall
  std::vector<std::size_t> wall_offset_;  // where wall wi's contacts begin in wall_out_ and wall_flag_
  std::vector<std::vector<std::uint32_t>> wall_owned_;  // [wall * team + thread]: positions it evaluates
  std::size_t wall_owned_team_ = 0;                       // the team wall_owned_ was made for
  std::uint64_t wall_list_version_ = 0;                   // counts changes of the walls' contact lists
  std::uint64_t wall_owned_version_ = ~std::uint64_t{0};  // the wall_list_version_ wall_owned_ was made for
  struct WallOverlap {
    std::size_t wall = ~std::size_t{0};
    std::size_t position = 0;
  };
  std::vector<WallOverlap> wall_overlap_;  // per thread range: its first contact overlapping too far
  std::vector<PointLoad> loads_;
  std::vector<std::uint32_t> load_index_;
  static constexpr std::uint64_t speed_check_interval = 4;
  double speed_limit_ = 0.0;  // 0: each particle's P-wave speed
  std::uint64_t speed_limit_version_ = ~std::uint64_t{0};
  std::vector<double> speed_squared_, surface_squared_;
  Audit audit_;

  VerletList neighbors_;
  bool skin_set_ = false;
  std::vector<typename Contact::state_type> pair_state_;
  std::vector<std::uint8_t> excluded_;
  std::vector<std::uint64_t> old_keys_;
  std::vector<typename Contact::state_type> old_states_;
  std::vector<std::vector<WallContact>> wall_contacts_;
  std::vector<Vec3> wall_reference_;

  Vec3 gravity_ = Vec3::Zero();
  double dt_ = 0.0;
  double time_ = 0.0;
  std::uint64_t step_ = 0;
  double expected_impact_speed_ = -1.0;
  std::uint64_t checked_version_ = ~std::uint64_t{0};
  std::uint64_t built_version_ = ~std::uint64_t{0};
  bool structure_dirty_ = true;
  bool forces_current_ = false;
  std::uint64_t forces_shape_ = ~std::uint64_t{0};
  std::size_t contact_count_ = 0;
};

}  // namespace breccia

#endif  // BRECCIA_CORE_SIMULATION_HPP
