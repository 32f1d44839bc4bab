#ifndef BRECCIA_LAB_ROCK_HPP
#define BRECCIA_LAB_ROCK_HPP

/// A bonded-particle rock: the particle material, the bond law's parameters, and the loading plates
/// of the virtual laboratory, with the study's two parameter sets (its Tables 2 and 4), and the step
/// that turns a packing into a bonded simulation.

#include "breccia/bond/timoshenko_beam.hpp"
#include "breccia/contact/hertz_mindlin.hpp"
#include "breccia/core/material.hpp"
#include "breccia/core/simulation.hpp"
#include "breccia/drag/none.hpp"
#include "breccia/fluid/none.hpp"
#include "breccia/integrate/symplectic_euler.hpp"
#include "breccia/specimen/packing.hpp"

#include <algorithm>
#include <cstddef>
#include <span>
#include <string>
#include <vector>

namespace breccia::lab {

struct RockParameters {
  Material particle;              ///< the particles' bulk properties and particle-particle coefficients
  Material plate;                 ///< the loading plates
  Interaction particle_plate;     ///< coefficients of particle-plate contacts
  bond::TimoshenkoBeamParameters bond;
  double min_radius = 0.5e-3;     ///< particle radii, uniform by number (m)
  double max_radius = 2.0e-3;
};

/// The study's Table 2 (the rock of its verification case; it reports UCS 45.67 MPa, T 5.06 MPa and
/// E 15.86 GPa for it against the laboratory's 45.24, 5.12 and 15.64 of its Table 1).
[[nodiscard]] inline RockParameters study_table2() {
  RockParameters rock;
  rock.particle = Material{.name = "rock", .youngs_modulus = 40e9, .poisson_ratio = 0.28, .density = 2500.0,
                           .restitution = 0.5, .sliding_friction = 0.5, .rolling_friction = 0.5};
  rock.plate = Material{.name = "plate", .youngs_modulus = 200e9, .poisson_ratio = 0.3, .density = 7850.0,
                        .restitution = 1e-4, .sliding_friction = 1.0, .rolling_friction = 0.0};
  rock.particle_plate = Interaction{.restitution = 1e-4, .sliding_friction = 1.0, .rolling_friction = 0.0};
  rock.bond.youngs_modulus = 22.5e9;
  rock.bond.poisson_ratio = 0.2;
  rock.bond.compressive_strength = 320e6;
  rock.bond.tensile_strength = 67.5e6;
  rock.bond.shear_strength = 67.5e6;
  rock.bond.compressive_cv = rock.bond.tensile_cv = rock.bond.shear_cv = 0.0;
  rock.bond.contact_radius_multiplier = 1.1;
  rock.bond.radius_multiplier = 1.0;
  return rock;
}

/// The study's second rock: Table 2's particles with Table 4's bonds (the study calibrated them to
/// UCS 152 MPa, T 18.54 MPa and E 39.99 GPa, after Cheng et al. 2020).
[[nodiscard]] inline RockParameters study_table4() {
  RockParameters rock = study_table2();
  rock.bond.youngs_modulus = 57e9;
  rock.bond.poisson_ratio = 0.2;
  rock.bond.compressive_strength = 1000e6;
  rock.bond.tensile_strength = 230e6;
  rock.bond.shear_strength = 230e6;
  return rock;
}

namespace detail {
/// A rock with its bonds set to the given geometry, modulus and strengths (S_s = S_t).
[[nodiscard]] inline RockParameters with_bonds(RockParameters rock, double contact_radius_multiplier,
                                               double radius_multiplier, double youngs, double tensile,
                                               double compressive) {
  rock.bond.contact_radius_multiplier = contact_radius_multiplier;
  rock.bond.radius_multiplier = radius_multiplier;
  rock.bond.youngs_modulus = youngs;
  rock.bond.tensile_strength = tensile;
  rock.bond.shear_strength = tensile;
  rock.bond.compressive_strength = compressive;
  return rock;
}
}  // namespace detail

/// Table 2's rock calibrated to the study's Table 1 (UCS 45.24 MPa, T 5.12 MPa, E 15.64 GPa). The study's
/// own bonding geometry (lambda_c 1.1, lambda 1) cannot give its UCS / T of 8.84 (5.4 on the small
/// cylinder, 3.8 at full size); a bonding reach lambda_c = 1.571 with a bond radius multiplier lambda = 1.8
/// comes near it (8.30, docs/laboratory.md "Towards 3 % on the means"), and a particle-particle sliding friction of
/// 0.37 instead of Table 2's 0.5 brings it there: friction sets T (the crushed rim under each plate is
/// held by friction alone) and hardly the UCS (docs/laboratory.md, "The particles' friction sets T"). Calibrated by
/// `rock_laboratory --calibrate` in two runs on the means of 4 UCS cylinders (Phi 30 x 60 mm at porosity
/// 0.41, seeds 1-4) and 4 discs (Phi 50 x 25 mm at 0.397, seeds 1-4), without mass scaling: UCS 45.02 +-
/// 0.84 MPa (-0.5 %), T 5.09 +- 0.36 MPa (-0.6 %), E 15.62 +- 0.36 GPa (-0.1 %). With the discs of seeds
/// 5-8 as well, T is 4.98 +- 0.18 MPa over 8 discs (-2.6 %). S_s = S_t and Table 2's S_c / S_t = 4.74;
/// the values are those of the run, to the last digit (a failing specimen's peak answers even round-off).
[[nodiscard]] inline RockParameters calibrated_table2() {
  RockParameters rock =
      detail::with_bonds(study_table2(), 1.571, 1.8, 3.070395929266739e9, 5.929728261104378e6, 28.111160642369516e6);
  rock.particle.sliding_friction = 0.37;
  return rock;
}

/// The second rock (targets UCS 152 MPa, T 18.54 MPa, E 39.99 GPa, the study's Table 4 set), made from
/// calibrated_table2() as a start and calibrated in one run: the bond and particle moduli (not the
/// plates') times 39.99 / 15.62 and every strength times 152 / 45.02 (E's and the UCS's targets over
/// calibrated_table2's figures), with its particle-particle sliding friction 0.37. Every modulus (the
/// plates' too) and strength scaled by one factor, with the plates' speed by its square root, scales
/// every stress exactly (test_lab's similarity test); with two factors the strengths grow against the
/// moduli by 1.319, which lowers UCS / T (docs/laboratory.md, "The second rock calibrated"). `rock_laboratory --rock
/// table4 --size small --calibrate --lever radius` on the means of 4 UCS cylinders (Phi 30 x 60 mm at
/// porosity 0.41, seeds 1-4) and 4 discs (Phi 50 x 25 mm at 0.397, seeds 1-4), without mass scaling, met
/// all three targets with this start: UCS 153.05 +- 5.03 MPa (+0.7 %), T 19.02 +- 1.42 MPa (+2.6 %), E
/// 38.86 +- 2.19 GPa (-2.8 %; seed 1's cylinder, damaged in its gauge length, gives 32.3 GPa, the others
/// 40.8-41.3). S_s = S_t, S_c / S_t = 4.74 as in Table 2.
[[nodiscard]] inline RockParameters calibrated_table4() {
  RockParameters rock = detail::with_bonds(study_table4(), 1.571, 1.8, 7.861e9, 20.02e6, 94.91e6);
  rock.particle.youngs_modulus = 102.41e9;
  rock.particle.sliding_friction = 0.37;
  return rock;
}

/// The simulation every laboratory test and example of the study uses: Hertz-Mindlin contacts,
/// Timoshenko-beam bonds, symplectic Euler.
using RockSimulation =
    Simulation<contact::HertzMindlin, bond::TimoshenkoBeam, drag::None, integrate::SymplecticEuler, fluid::None>;

/// Material indices in a RockSimulation made by make_rock_simulation.
inline constexpr MaterialIndex rock_material = 0;
inline constexpr MaterialIndex plate_material = 1;

/// The laboratory's contact law for a table whose material 0 is the rock: the damping that restitutes
/// the rock's e exactly between its particles (the calibrated sets' e = 0.5), and EDEM's closed form for
/// every pair with a plate or wall material (index >= 1). The study's particle-plate e = 1e-4 with F_n >= 0
/// would need a damping ratio of 45.6, which an explicit step resolves only below 1.1 % of the undamped
/// contact step (core/timestep.hpp); EDEM's zeta = 0.946 keeps the step and, with F_n >= 0, restitutes
/// 0.146: a plate that takes up nearly all of an impact, which in a quasi-static test is what matters.
[[nodiscard]] inline contact::HertzMindlin laboratory_contact(const MaterialTable& materials) {
  contact::HertzMindlinOptions options;
  for (std::size_t a = 0; a < materials.size(); ++a) {
    for (std::size_t b = a; b < materials.size(); ++b) {
      if (b != rock_material) {
        options.pair_damping.push_back({static_cast<MaterialIndex>(a), static_cast<MaterialIndex>(b),
                                        contact::DampingCalibration::closed_form});
      }
    }
  }
  return contact::HertzMindlin(options);
}

namespace detail {
/// The rock's particles (density times density_scale) and its plates, with their interaction.
[[nodiscard]] inline MaterialTable rock_materials(const RockParameters& rock, double density_scale) {
  require_in_range("density_scale", density_scale, 1.0, 1e12, true, true);
  MaterialTable materials;
  Material particle = rock.particle;
  particle.density *= density_scale;
  materials.add(particle);
  materials.add(rock.plate);
  materials.set_interaction(rock_material, plate_material, rock.particle_plate);
  return materials;
}

/// A simulation of the given type holding the spheres as particles of material 0, bonded.
template <class Sim>
[[nodiscard]] Sim bonded(std::span<const specimen::Sphere> spheres, MaterialTable materials, const RockParameters& rock,
                         typename Sim::drag_law_type drag, typename Sim::integrator_type integrator,
                         typename Sim::fluid_model_type fluid) {
  contact::HertzMindlin contact = laboratory_contact(materials);
  Sim sim(std::move(materials), std::move(contact), bond::TimoshenkoBeam(rock.bond), std::move(drag),
          std::move(integrator), std::move(fluid));
  sim.reserve_particles(spheres.size());
  for (const specimen::Sphere& s : spheres) {
    sim.add_particle(ParticleInit{.position = s.centre, .radius = s.radius, .material = rock_material});
  }
  sim.create_bonds();
  return sim;
}
}  // namespace detail

/// A simulation holding the spheres as rock particles, bonded (every pair within lambda_c (R_i + R_j),
/// stress-free). density_scale multiplies the particle density (mass scaling; 1: none).
[[nodiscard]] inline RockSimulation make_rock_simulation(std::span<const specimen::Sphere> spheres,
                                                         const RockParameters& rock, double density_scale = 1.0,
                                                         double global_damping = 0.0) {
  return detail::bonded<RockSimulation>(spheres, detail::rock_materials(rock, density_scale), rock, drag::None{},
                                        integrate::SymplecticEuler(global_damping), fluid::None{});
}

/// Bond count and coordination of a bonded simulation.
struct BondingReport {
  std::size_t particles = 0;
  std::size_t bonds = 0;
  double coordination = 0.0;        ///< 2 bonds / particles
  std::size_t unbonded = 0;         ///< particles without a bond
  std::size_t min_bonds = 0;        ///< fewest bonds of a particle
  std::size_t max_bonds = 0;        ///< most bonds of a particle
};

template <class Sim>
[[nodiscard]] BondingReport bonding_report(const Sim& sim) {
  BondingReport report;
  const std::size_t n = sim.particles().size();
  report.particles = n;
  report.bonds = sim.bonds().size();
  std::vector<std::size_t> count(n, 0);
  const std::vector<std::uint32_t> index_of = sim.particles().index_by_id();
  for (const auto& b : sim.bonds()) {
    ++count[index_of[b.id_i]];
    ++count[index_of[b.id_j]];
  }
  report.coordination = n > 0 ? 2.0 * static_cast<double>(report.bonds) / static_cast<double>(n) : 0.0;
  report.unbonded = static_cast<std::size_t>(std::count(count.begin(), count.end(), std::size_t{0}));
  if (n > 0) {
    report.min_bonds = *std::min_element(count.begin(), count.end());
    report.max_bonds = *std::max_element(count.begin(), count.end());
  }
  return report;
}

/// Per particle (by storage index): broken bonds / bonds created at it (0 for a particle without bonds).
template <class Sim>
[[nodiscard]] std::vector<double> particle_damage(const Sim& sim) {
  const std::size_t n = sim.particles().size();
  std::vector<double> total(n, 0.0), broken(n, 0.0);
  const std::vector<std::uint32_t> index_of = sim.particles().index_by_id();
  for (const auto& b : sim.bonds()) {
    for (const std::uint32_t a : {index_of[b.id_i], index_of[b.id_j]}) {
      total[a] += 1.0;
      broken[a] += b.intact ? 0.0 : 1.0;
    }
  }
  for (std::size_t a = 0; a < n; ++a) {
    broken[a] = total[a] > 0.0 ? broken[a] / total[a] : 0.0;
  }
  return broken;
}

}  // namespace breccia::lab

#endif  // BRECCIA_LAB_ROCK_HPP
