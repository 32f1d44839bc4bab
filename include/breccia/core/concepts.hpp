#ifndef BRECCIA_CORE_CONCEPTS_HPP
#define BRECCIA_CORE_CONCEPTS_HPP

/// The contracts of the five kinds of policy a Simulation is composed of, as C++20 concepts, and the
/// plain data that passes between the simulation's loops and the laws.
///
/// A law is a small value type: its parameters, a per-pair state type and one pure function per pair.
/// It knows nothing of storage, loops or threads; the Simulation owns all of those. Each kind has an
/// "off" policy (contact::None, bond::None, drag::None, fluid::None) whose `enabled` is false: the
/// Simulation then compiles the corresponding phase away.

#include "breccia/core/material.hpp"
#include "breccia/core/particles.hpp"
#include "breccia/core/types.hpp"

#include <concepts>
#include <cstdint>

namespace breccia {

/// Kinematics of one touching pair as a contact law sees it: body i and body j (j may be a wall).
struct ContactKinematics {
  Vec3 normal;              ///< unit vector from i towards j
  double overlap;           ///< delta = R_i + R_j - |x_j - x_i| > 0 (for a wall: R_i - distance)
  double effective_radius;  ///< R* = R_i R_j / (R_i + R_j); R_i for a wall
  double effective_mass;    ///< m* = m_i m_j / (m_i + m_j); m_i for a wall
  double lever_i;           ///< distance from the centre of i to the contact point, R_i - delta/2
  double lever_j;           ///< the same for j (0 for a wall)
  Vec3 velocity_i;
  Vec3 velocity_j;
  Vec3 angular_velocity_i;
  Vec3 angular_velocity_j;
};

/// What a contact law returns for one pair. Forces and torques in the global frame.
struct ContactForces {
  Vec3 force = Vec3::Zero();     ///< force on j; i receives -force
  Vec3 torque_i = Vec3::Zero();  ///< torque on i about its centre
  Vec3 torque_j = Vec3::Zero();  ///< torque on j about its centre
  double rolling_i = 0.0;        ///< magnitude of the rolling-resistance torque opposing i's spin
  double rolling_j = 0.0;        ///< the same for j
  double normal_force = 0.0;     ///< scalar normal force, repulsion positive (N)
  double normal_stiffness = 0.0; ///< tangent normal stiffness dF_n/d(delta) (N/m), for servo walls
};

/// A contact law for non-bonded pairs and particle-wall contacts.
///  - `state_type`: per-contact history; a value-initialised one is a fresh contact.
///  - `pair_parameters`: what the law precomputes per pair of materials in bind().
///  - `evaluate`: forces for one touching pair, updating the history.
///  - `elastic_energy`: energy stored in the contact (for energy balances).
template <class Law>
concept ContactLaw =
    std::copy_constructible<Law> && std::default_initializable<typename Law::state_type> &&
    requires(Law& law, const Law& bound, const MaterialTable& materials, const ContactKinematics& kinematics,
             typename Law::state_type& state, const typename Law::state_type& stored, MaterialIndex a,
             MaterialIndex b, double dt) {
      { Law::enabled } -> std::convertible_to<bool>;
      law.bind(materials);
      { bound.parameters(a, b) } -> std::convertible_to<const typename Law::pair_parameters&>;
      { bound.evaluate(kinematics, bound.parameters(a, b), state, dt) } -> std::same_as<ContactForces>;
      { bound.elastic_energy(kinematics, bound.parameters(a, b), stored) } -> std::convertible_to<double>;
    };

/// Kinematics of a bonded pair: the present centre positions, orientations and velocities of both ends.
struct BondKinematics {
  Vec3 position_i;
  Vec3 position_j;
  Quaternion orientation_i;  ///< the particles' orientations (body -> global), unit
  Quaternion orientation_j;
  Vec3 velocity_i;
  Vec3 velocity_j;
  Vec3 angular_velocity_i;
  Vec3 angular_velocity_j;
};

/// What a bond law returns for one bond.
struct BondForces {
  Vec3 force = Vec3::Zero();  ///< force on j; i receives -force
  Vec3 torque_i = Vec3::Zero();
  Vec3 torque_j = Vec3::Zero();
  bool broken = false;        ///< the bond broke in this step: no force from now on
  std::uint8_t failure_mode = 0;  ///< law-specific code of the criterion that broke it
};

/// What a bond law is given when it decides whether, and how, to bond two particles (i has the lower id).
struct BondCandidate {
  Vec3 position_i;
  Vec3 position_j;
  Quaternion orientation_i;  ///< the particles' orientations (body -> global), unit
  Quaternion orientation_j;
  double radius_i;
  double radius_j;
  double mass_i;
  double mass_j;
  MaterialIndex material_i;
  MaterialIndex material_j;
  ParticleId id_i;
  ParticleId id_j;
};

/// Stiffnesses of one bond that set the time-step limit
///     dt <= step_factor min_i min( sqrt(m_i / sum translational), sqrt(I_i / sum rotational) ),
/// the sums over the intact bonds of particle i.
struct BondStiffness {
  double translational = 0.0;  ///< N/m
  double rotational = 0.0;     ///< N m / rad
  double step_factor = 0.8;    ///< safety factor of the limit
};

/// What output shows of one bond (a law that has nothing to say leaves it zero).
struct BondReport {
  double axial_force = 0.0;     ///< N, tension positive
  double shear_force = 0.0;     ///< N, magnitude
  double torsion = 0.0;         ///< N m, magnitude
  double bending_moment = 0.0;  ///< N m, the larger of the two ends
  double utilisation = 0.0;     ///< load over strength by the law's failure criterion; 1 at failure
};

/// A bond law (a cemented link between two particles that can break).
///  - `state_type`: everything one bond stores (frame, stored forces, strengths ...);
///  - `creates`: whether a pair should be bonded, and `create` its initial state;
///  - `evaluate`: forces for one intact bond in the present kinematics, updating its state; sets `broken`
///    when it fails. The Simulation calls it once per force evaluation, on a copy of the state outside a
///    time step (evaluate_forces(), bond_loads());
///  - `strain_energy`: energy stored in the bond;
///  - `stiffness`: what the bond adds to the time-step limit.
/// Optional members the Simulation uses when present: `report(state)` -> BondReport (output),
/// `search_gap(max_radius)` (create_bonds() without an argument), `contact_on_bonded_pairs()`.
template <class Law>
concept BondLaw = std::copy_constructible<Law> && std::default_initializable<typename Law::state_type> &&
                  requires(const Law& law, const BondCandidate& candidate, const BondKinematics& kinematics,
                           typename Law::state_type& state, const typename Law::state_type& stored, double dt) {
                    { Law::enabled } -> std::convertible_to<bool>;
                    { law.creates(candidate) } -> std::convertible_to<bool>;
                    { law.create(candidate) } -> std::convertible_to<typename Law::state_type>;
                    { law.evaluate(kinematics, state, dt) } -> std::same_as<BondForces>;
                    { law.strain_energy(stored) } -> std::convertible_to<double>;
                    { law.stiffness(stored) } -> std::same_as<BondStiffness>;
                  };

/// Local fluid and particle state a drag law needs.
struct DragInput {
  double fluid_fraction;   ///< alpha_l in (0, 1]
  double diameter;         ///< particle diameter d_s (m)
  double slip_speed;       ///< |v_s - u_l| (m/s)
  double fluid_density;    ///< rho_l (kg/m^3)
  double fluid_viscosity;  ///< mu_l (Pa s)
};

/// A drag law: the momentum-exchange coefficient per unit particle volume, beta = K_sl / alpha_s
/// (kg m^-3 s^-1), so that the drag on a particle of volume V_p is V_p beta (u_l - v_p).
template <class Law>
concept DragLaw = std::copy_constructible<Law> && requires(const Law& law, const DragInput& input) {
  { Law::enabled } -> std::convertible_to<bool>;
  { law.coefficient(input) } -> std::convertible_to<double>;
};

/// An integrator: advances particles by dt around one force evaluation.
///  - `before_forces` runs before the forces of the step are computed, `after_forces` after;
///  - `drift_phase` says in which of the two the positions move (the Simulation moves walls and checks
///    the neighbour list there);
///  - `needs_initial_forces`: whether before_forces reads forces (then the Simulation computes them once
///    before the first step).
enum class DriftPhase : std::uint8_t { before_forces, after_forces };

template <class Method>
concept Integrator = std::copy_constructible<Method> && requires(const Method& method, ParticleStore& particles, double dt) {
  { Method::drift_phase } -> std::convertible_to<DriftPhase>;
  { Method::needs_initial_forces } -> std::convertible_to<bool>;
  method.before_forces(particles, dt);
  method.after_forces(particles, dt);
};

/// A fluid model coupled to the particles with drag law Drag: `couple` is called in every force
/// evaluation after the particle forces are cleared and adds the fluid's forces to them; `advance` is
/// true when the evaluation belongs to a time step (a model counting steps counts only those);
/// `enabled` false compiles it away.
template <class Model, class Drag>
concept FluidModelFor =
    requires(Model& model, ParticleStore& particles, const Drag& drag, double time, double dt, bool advance) {
      { Model::enabled } -> std::convertible_to<bool>;
      model.couple(particles, drag, time, dt, advance);
    };

/// The drag law every fluid model must accept, to check FluidModel on its own.
struct ArchetypeDrag {
  static constexpr bool enabled = false;
  [[nodiscard]] double coefficient(const DragInput& /*input*/) const noexcept { return 0.0; }
};

template <class Model>
concept FluidModel = std::copy_constructible<Model> && FluidModelFor<Model, ArchetypeDrag>;

}  // namespace breccia

#endif  // BRECCIA_CORE_CONCEPTS_HPP
