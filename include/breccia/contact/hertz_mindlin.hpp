#ifndef BRECCIA_CONTACT_HERTZ_MINDLIN_HPP
#define BRECCIA_CONTACT_HERTZ_MINDLIN_HPP

/// Hertz-Mindlin (no slip) contact with viscous damping, Coulomb friction and type A rolling friction,
/// as EDEM documents it (the study's eqs. 20-32, with Mindlin's G* of DESIGN.md sec. 1).
///
/// For spheres i, j with unit normal n from i to j and overlap delta > 0:
///   S_n = 2 E* sqrt(R* delta),  S_t = 8 G* sqrt(R* delta)                       (eqs. 28, 31)
///   F_n = 4/3 E* sqrt(R*) delta^{3/2} - 2 sqrt(5/6) zeta sqrt(S_n m*) v_n        (eqs. 22, 25)
///         clamped at F_n >= 0 unless attraction is allowed
///   tangential spring: the stored displacement is turned into the current tangent plane with its
///   magnitude kept (Luding 2008, eq. 17), then delta_t += v_t dt; F_t = -S_t delta_t - c_t v_t (eqs. 29-30)
///   Coulomb: if |S_t delta_t| > mu_s F_n the contact slides: F_t is scaled to mu_s F_n,
///   delta_t = -F_t/S_t and there is no tangential damping; otherwise |F_t| is still capped at mu_s F_n.
///   torques: the forces act at the contact point, at R_i - delta/2 from the centre of i.
///   rolling friction type A (Sakaguchi et al. 1993; EDEM "standard" rolling friction):
///   tau_i = -mu_r F_n (R_i - delta/2) omega_i/|omega_i|. The law reports its magnitude; the integrator
///   applies it with a limiter so that within one step it can stop a spin but never reverse it.
/// Here zeta >= 0 is EDEM's -beta. By default it is chosen so that a head-on collision restitutes the
/// pair's e exactly with the F_n >= 0 limit in place (see restitution.hpp); DampingCalibration::closed_form
/// uses EDEM's beta = ln e / sqrt(ln^2 e + pi^2) instead, which is exact only when attraction is allowed.

#include "breccia/contact/restitution.hpp"
#include "breccia/core/concepts.hpp"
#include "breccia/core/error.hpp"
#include "breccia/core/lanes.hpp"
#include "breccia/core/material.hpp"
#include "breccia/core/types.hpp"

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <map>
#include <utility>
#include <vector>

namespace breccia::contact {

enum class DampingCalibration : std::uint8_t {
  match_restitution,  ///< zeta solved so that a head-on collision restitutes e exactly, given the clamp setting
  closed_form,        ///< EDEM's formula beta = ln e / sqrt(ln^2 e + pi^2)
};

struct HertzMindlinOptions {
  DampingCalibration damping = DampingCalibration::match_restitution;
  bool allow_attraction = false;  ///< false: F_n >= 0 (no pull at the end of a damped collision)
};

class HertzMindlin {
 public:
  static constexpr bool enabled = true;

  struct state_type {
    Vec3 tangential_displacement = Vec3::Zero();  ///< delta_t, of j's contact point relative to i's (m)
    template <class Archive, class Self>
    static void fields(Archive& a, Self& s) {
      a(s.tangential_displacement);
    }
  };

  struct pair_parameters {
    double effective_youngs = 0.0;  ///< E* (Pa)
    double effective_shear = 0.0;   ///< G* (Pa)
    double damping = 0.0;           ///< zeta >= 0 (EDEM's -beta)
    double sliding_friction = 0.0;  ///< mu_s
    double rolling_friction = 0.0;  ///< mu_r
  };

  HertzMindlin() = default;
  explicit HertzMindlin(const HertzMindlinOptions& options) : options_(options) {}

  [[nodiscard]] const HertzMindlinOptions& options() const noexcept { return options_; }

  /// Precomputes the parameters of every pair of materials.
  void bind(const MaterialTable& materials) {
    material_count_ = materials.size();
    table_.assign(material_count_ * material_count_, pair_parameters{});
    std::map<double, double> damping_of;  // restitution -> zeta, solved once per distinct value
    for (std::size_t a = 0; a < material_count_; ++a) {
      for (std::size_t b = 0; b < material_count_; ++b) {
        const auto ia = static_cast<MaterialIndex>(a);
        const auto ib = static_cast<MaterialIndex>(b);
        const Interaction coefficients = materials.interaction(ia, ib);
        auto found = damping_of.find(coefficients.restitution);
        if (found == damping_of.end()) {
          const double zeta = options_.damping == DampingCalibration::closed_form
                                  ? closed_form_damping(coefficients.restitution)
                                  : damping_for_restitution(coefficients.restitution, !options_.allow_attraction);
          found = damping_of.emplace(coefficients.restitution, zeta).first;
        }
        table_[a * material_count_ + b] = {effective_youngs_modulus(materials[ia], materials[ib]),
                                           effective_shear_modulus(materials[ia], materials[ib]), found->second,
                                           coefficients.sliding_friction, coefficients.rolling_friction};
      }
    }
  }

  [[nodiscard]] const pair_parameters& parameters(MaterialIndex a, MaterialIndex b) const noexcept {
    return table_[a * material_count_ + b];
  }

  /// The law of the header comment. Written on plain doubles (lanes::Vec<double>) rather than Eigen's
  /// three-vectors: Eigen splits a three-vector into a packet of two and one double, and GCC then joins
  /// scalar results into packets through memory, a stalled store-to-load forwarding on every pair
  /// (28 % of this function's time in the unbonded slab). The operations and their order are the same.
  /// Inlined into the pair and wall loops for the same reason (core/types.hpp): 9 % off the unbonded step.
  [[nodiscard]] BRECCIA_ALWAYS_INLINE ContactForces evaluate(const ContactKinematics& k, const pair_parameters& p,
                                                             state_type& state, double dt) const noexcept {
    using V = lanes::Vec<double>;
    const auto v = [](const Vec3& a) { return V{a.x(), a.y(), a.z()}; };
    const auto back = [](const V& a) { return Vec3(a.x, a.y, a.z); };
    const V n = v(k.normal);
    const V contact_velocity_i = v(k.velocity_i) + cross(v(k.angular_velocity_i), n * k.lever_i);
    const V contact_velocity_j = v(k.velocity_j) - cross(v(k.angular_velocity_j), n * k.lever_j);
    const V relative = contact_velocity_j - contact_velocity_i;
    const double normal_speed = dot(relative, n);  // > 0 when separating
    const V tangential_velocity = relative - n * normal_speed;

    const double root = std::sqrt(k.effective_radius * k.overlap);
    const double normal_stiffness = 2.0 * p.effective_youngs * root;
    const double tangential_stiffness = 8.0 * p.effective_shear * root;
    const double elastic = normal_stiffness * k.overlap * (2.0 / 3.0);  // 4/3 E* sqrt(R*) delta^{3/2}
    const double damping_factor = 2.0 * std::sqrt(5.0 / 6.0) * p.damping;
    double normal_force = elastic - damping_factor * std::sqrt(normal_stiffness * k.effective_mass) * normal_speed;
    if (!options_.allow_attraction && normal_force < 0.0) {
      normal_force = 0.0;
    }
    const double limit = p.sliding_friction * std::abs(normal_force);

    V spring = v(state.tangential_displacement);
    const double stored = dot(spring, spring);
    if (stored > 0.0) {
      spring = spring - n * dot(spring, n);
      const double projected = dot(spring, spring);
      spring = projected > 0.0 ? spring * std::sqrt(stored / projected) : V{0.0, 0.0, 0.0};
    }
    spring = spring + tangential_velocity * dt;
    V tangential = spring * -tangential_stiffness;
    const double spring_force = dot(tangential, tangential);
    if (spring_force > limit * limit) {
      tangential = tangential * (limit / std::sqrt(spring_force));
      spring = V{-tangential.x / tangential_stiffness, -tangential.y / tangential_stiffness,
                 -tangential.z / tangential_stiffness};
    } else {
      tangential = tangential - tangential_velocity * (damping_factor * std::sqrt(tangential_stiffness * k.effective_mass));
      const double total = dot(tangential, tangential);
      if (total > limit * limit) {
        tangential = tangential * (limit / std::sqrt(total));
      }
    }
    state.tangential_displacement = back(spring);

    const V moment_arm_product = cross(n, tangential);
    ContactForces out;
    out.force = back(n * normal_force + tangential);
    out.torque_i = back(moment_arm_product * -k.lever_i);
    out.torque_j = back(moment_arm_product * -k.lever_j);
    out.rolling_i = p.rolling_friction * std::abs(normal_force) * k.lever_i;
    out.rolling_j = p.rolling_friction * std::abs(normal_force) * k.lever_j;
    out.normal_force = normal_force;
    out.normal_stiffness = normal_stiffness;
    return out;
  }

  /// Elastic energy in the contact: 8/15 E* sqrt(R*) delta^{5/2} (the work of the Hertz force) plus
  /// 1/2 S_t |delta_t|^2 in the tangential spring.
  [[nodiscard]] double elastic_energy(const ContactKinematics& k, const pair_parameters& p,
                                      const state_type& state) const noexcept {
    const double root = std::sqrt(k.effective_radius * k.overlap);
    const double normal = 8.0 / 15.0 * p.effective_youngs * root * k.overlap * k.overlap;
    const double tangential = 4.0 * p.effective_shear * root * state.tangential_displacement.squaredNorm();
    return normal + tangential;
  }

 private:
  HertzMindlinOptions options_{};
  std::size_t material_count_ = 0;
  std::vector<pair_parameters> table_;
};

static_assert(ContactLaw<HertzMindlin>);

}  // namespace breccia::contact

#endif  // BRECCIA_CONTACT_HERTZ_MINDLIN_HPP
