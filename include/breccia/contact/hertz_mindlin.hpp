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
/// The normal mode's damping ratio is c / (2 sqrt(S_n m*)) = sqrt(5/6) zeta at any overlap, and an
/// explicit step is stable only for omega dt <= 2 (sqrt(1 + ratio^2) - ratio) (core/timestep.hpp). A small
/// e with the clamp needs a large zeta (16 for e = 1e-3, 50 for 1e-4): bind() refuses a pair whose
/// damping would cut the stable step below a tenth of the undamped one, and names the alternatives.

#include "breccia/contact/restitution.hpp"
#include "breccia/core/concepts.hpp"
#include "breccia/core/error.hpp"
#include "breccia/core/lanes.hpp"
#include "breccia/core/material.hpp"
#include "breccia/core/timestep.hpp"
#include "breccia/core/types.hpp"

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

namespace breccia::contact {

enum class DampingCalibration : std::uint8_t {
  match_restitution,  ///< zeta solved so that a head-on collision restitutes e exactly, given the clamp setting
  closed_form,        ///< EDEM's formula beta = ln e / sqrt(ln^2 e + pi^2)
};

/// A pair of materials whose damping is calibrated otherwise than HertzMindlinOptions::damping.
struct PairDamping {
  MaterialIndex a = 0;
  MaterialIndex b = 0;
  DampingCalibration damping = DampingCalibration::closed_form;
};

struct HertzMindlinOptions {
  DampingCalibration damping = DampingCalibration::match_restitution;
  bool allow_attraction = false;  ///< false: F_n >= 0 (no pull at the end of a damped collision)
  std::vector<PairDamping> pair_damping = {};  ///< pairs calibrated otherwise (in either order)
  /// Accept a damping that cuts the stable contact step below a tenth of the undamped one (the time-step
  /// limits then follow it); false: bind() refuses it.
  bool allow_small_step = false;
};

/// The smallest factor sqrt(1 + ratio^2) - ratio by which a pair's damping may shorten the stable contact
/// step unless HertzMindlinOptions::allow_small_step is set.
inline constexpr double smallest_damped_step_factor = 0.1;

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
    for (const PairDamping& pair : options_.pair_damping) {
      materials.check_index("HertzMindlinOptions.pair_damping: first material", pair.a);
      materials.check_index("HertzMindlinOptions.pair_damping: second material", pair.b);
    }
    std::map<std::pair<double, int>, double> damping_of;  // (restitution, calibration) -> zeta, solved once each
    for (std::size_t a = 0; a < material_count_; ++a) {
      for (std::size_t b = 0; b < material_count_; ++b) {
        const auto ia = static_cast<MaterialIndex>(a);
        const auto ib = static_cast<MaterialIndex>(b);
        const Interaction coefficients = materials.interaction(ia, ib);
        const DampingCalibration calibration = calibration_of(ia, ib);
        const auto key = std::make_pair(coefficients.restitution, static_cast<int>(calibration));
        auto found = damping_of.find(key);
        if (found == damping_of.end()) {
          const double zeta = calibration == DampingCalibration::closed_form
                                  ? closed_form_damping(coefficients.restitution)
                                  : damping_for_restitution(coefficients.restitution, !options_.allow_attraction);
          found = damping_of.emplace(key, zeta).first;
        }
        const double zeta = found->second;
        if (!options_.allow_small_step && damped_step_factor(ratio(zeta)) < smallest_damped_step_factor) {
          refuse(materials[ia].name, materials[ib].name, coefficients.restitution, zeta);
        }
        table_[a * material_count_ + b] = {effective_youngs_modulus(materials[ia], materials[ib]),
                                           effective_shear_modulus(materials[ia], materials[ib]), zeta,
                                           coefficients.sliding_friction, coefficients.rolling_friction};
      }
    }
  }

  /// The damping ratio of the pair's normal oscillation, c / (2 sqrt(S_n m*)) = sqrt(5/6) zeta, the same
  /// at any overlap (for the time-step limit).
  [[nodiscard]] double damping_ratio(MaterialIndex a, MaterialIndex b) const noexcept {
    return ratio(parameters(a, b).damping);
  }

  [[nodiscard]] const pair_parameters& parameters(MaterialIndex a, MaterialIndex b) const noexcept {
    return table_[a * material_count_ + b];
  }

  /// The law of the header comment, for one touching pair. Written on plain doubles (lanes::Vec<double>)
  /// rather than Eigen's three-vectors: Eigen splits a three-vector into a packet of two and one double,
  /// and GCC then joins scalar results into packets through memory, a stalled store-to-load forwarding on
  /// every pair (28 % of this function's time in the unbonded slab). The operations and their order are
  /// the same. Inlined into the pair and wall loops for the same reason (core/types.hpp): 9 % off the
  /// unbonded step.
  [[nodiscard]] BRECCIA_ALWAYS_INLINE ContactForces evaluate(const ContactKinematics& k, const pair_parameters& p,
                                                             state_type& state, double dt) const noexcept {
    Lanes<double> l;
    const pair_parameters* parameters = &p;
    const state_type* stored = &state;
    load_all(l, &k, &parameters, &stored);
    const LaneForces<double> f = update(l, dt, options_.allow_attraction);
    store(l, state, 0);
    return forces(f, 0);
  }

  /// Contacts evaluated together, one per SIMD lane (core/lanes.hpp): evaluate() on each, to the last
  /// bit, in fewer cycles. As the bond law's (bond/timoshenko_beam.hpp): eight contacts on one AVX-512
  /// register where the processor has AVX-512 and the build targets less, two registers of four with
  /// AVX2, else DoubleLanes at a time. kin[k], *p[k] and *s[k] are contact k's; s[k] is advanced.
  static constexpr std::size_t batch = lanes::wide_width;
  void evaluate_batch(const ContactKinematics* kin, const pair_parameters* const* p, state_type* const* s, double dt,
                      ContactForces* out) const noexcept {
    const bool attraction = options_.allow_attraction;
#if BRECCIA_HAS_WIDE_LANES
    if (lanes::wide_lanes()) {
      evaluate_wide(kin, p, s, dt, attraction, out);
      return;
    }
#endif
#if BRECCIA_HAS_AVX2_LANES
    if (lanes::avx2_lanes()) {
      evaluate_avx2(kin, p, s, dt, attraction, out);
      return;
    }
#endif
    for (std::size_t k = 0; k < batch; k += lanes::width) {
      evaluate_lanes<lanes::DoubleLanes>(kin + k, p + k, s + k, dt, attraction, out + k);
    }
  }
  /// Whether evaluate_batch pays here: on four lanes or more (AVX2, AVX-512, or a build whose own target
  /// gives DoubleLanes four). On SSE2's two, a pair loop in batches took 6-9 % longer than one contact
  /// at a time.
  [[nodiscard]] static bool batched() noexcept {
    return lanes::width >= 4 || lanes::wide_lanes() || lanes::avx2_lanes();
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
  [[nodiscard]] static double ratio(double zeta) noexcept { return std::sqrt(5.0 / 6.0) * zeta; }

  [[nodiscard]] DampingCalibration calibration_of(MaterialIndex a, MaterialIndex b) const noexcept {
    for (const PairDamping& pair : options_.pair_damping) {
      if ((pair.a == a && pair.b == b) || (pair.a == b && pair.b == a)) {
        return pair.damping;
      }
    }
    return options_.damping;
  }

  /// The message for a pair whose damping would need a step below a tenth of the undamped one.
  [[noreturn]] void refuse(const std::string& a, const std::string& b, double restitution, double zeta) const {
    // The matched restitution at the edge: the zeta whose factor is exactly the smallest allowed.
    const double f = smallest_damped_step_factor;
    const double edge_ratio = (1.0 - f * f) / (2.0 * f);
    const double edge = restitution_for_damping(edge_ratio / std::sqrt(5.0 / 6.0), !options_.allow_attraction);
    const double closed = closed_form_damping(restitution);
    throw InputError(
        "breccia: HertzMindlin: restitution = " + detail::format_number(restitution) + " of materials '" + a +
        "' and '" + b + "' needs a damping zeta = " + detail::format_number(zeta) + " (damping ratio " +
        detail::format_number(ratio(zeta)) + ")" + (options_.allow_attraction ? "" : " with F_n >= 0") +
        ", and an explicit step is then stable only below " +
        detail::format_number(damped_step_factor(ratio(zeta))) +
        " of the undamped contact step; allowed: factors >= " + detail::format_number(f) +
        " (matched restitutions >= " + detail::format_number(edge) +
        "). Alternatives: DampingCalibration::closed_form for the pair (PairDamping; EDEM's zeta = " +
        detail::format_number(closed) + ", which restitutes " +
        detail::format_number(restitution_for_damping(closed, !options_.allow_attraction)) +
        (options_.allow_attraction ? "" : " with F_n >= 0") +
        "), a larger restitution, or HertzMindlinOptions::allow_small_step to accept the smaller step");
  }

  /// One contact per lane of T: its kinematics, parameters and tangential spring.
  template <class T>
  struct Lanes {
    lanes::Vec<T> normal, vi, vj, wi, wj, spring;
    T overlap, radius, mass, lever_i, lever_j;  // R*, m*
    T youngs, shear, damping, sliding, rolling;
  };
  template <class T>
  struct LaneForces {
    lanes::Vec<T> force, torque_i, torque_j;
    T rolling_i, rolling_j, normal_force, normal_stiffness;
  };

  /// The law on the contacts in l's lanes; l.spring is advanced.
  template <class T>
  [[nodiscard, gnu::always_inline]] static LaneForces<T> update(Lanes<T>& l, double dt_value,
                                                                bool allow_attraction) noexcept {
    using V = lanes::Vec<T>;
    const T dt(dt_value);
    const T zero(0.0);
    const V& n = l.normal;
    const V contact_velocity_i = l.vi + cross(l.wi, n * l.lever_i);
    const V contact_velocity_j = l.vj - cross(l.wj, n * l.lever_j);
    const V relative = contact_velocity_j - contact_velocity_i;
    const T normal_speed = dot(relative, n);  // > 0 when separating
    const V tangential_velocity = relative - n * normal_speed;

    const T root = lanes::sqrt(l.radius * l.overlap);
    const T normal_stiffness = T(2.0) * l.youngs * root;
    const T tangential_stiffness = T(8.0) * l.shear * root;
    const T elastic = normal_stiffness * l.overlap * T(2.0 / 3.0);  // 4/3 E* sqrt(R*) delta^{3/2}
    const T damping_factor = T(2.0 * std::sqrt(5.0 / 6.0)) * l.damping;
    T normal_force = elastic - damping_factor * lanes::sqrt(normal_stiffness * l.mass) * normal_speed;
    if (!allow_attraction) {
      normal_force = lanes::select(normal_force < zero, zero, normal_force);
    }
    const T limit = l.sliding * lanes::abs(normal_force);

    // The stored spring turned into the tangent plane, its length kept (a fresh one, zero, stays zero).
    // Here as below, a branch is computed only where some lane takes it (on one double: a plain branch).
    V spring = l.spring;
    const T stored = dot(spring, spring);
    const auto kept = stored > zero;
    if (lanes::any(kept)) {
      const V in_plane = spring - n * dot(spring, n);
      const T projected = dot(in_plane, in_plane);
      const V turned = in_plane * lanes::sqrt(stored / projected);
      spring = lanes::select(kept, lanes::select(projected > zero, turned, V{zero, zero, zero}), spring);
    }
    spring = spring + tangential_velocity * dt;
    const V elastic_tangential = spring * -tangential_stiffness;
    const T spring_force = dot(elastic_tangential, elastic_tangential);
    // Coulomb: a sliding contact's spring force scaled to the limit, the spring to match; a sticking one
    // damped, then capped at the limit.
    const auto sliding = spring_force > limit * limit;
    V tangential{zero, zero, zero};
    if (lanes::any(sliding)) {
      const V scaled = elastic_tangential * (limit / lanes::sqrt(spring_force));
      tangential = scaled;
      spring = lanes::select(sliding,
                             V{-scaled.x / tangential_stiffness, -scaled.y / tangential_stiffness,
                               -scaled.z / tangential_stiffness},
                             spring);
    }
    if (lanes::any(!sliding)) {
      V damped = elastic_tangential -
                 tangential_velocity * (damping_factor * lanes::sqrt(tangential_stiffness * l.mass));
      const T total = dot(damped, damped);
      const auto capped = total > limit * limit;
      if (lanes::any(capped)) {
        damped = lanes::select(capped, damped * (limit / lanes::sqrt(total)), damped);
      }
      tangential = lanes::select(sliding, tangential, damped);
    }
    l.spring = spring;

    const V moment_arm_product = cross(n, tangential);
    LaneForces<T> out;
    out.force = n * normal_force + tangential;
    out.torque_i = moment_arm_product * -l.lever_i;
    out.torque_j = moment_arm_product * -l.lever_j;
    const T rolling = l.rolling * lanes::abs(normal_force);
    out.rolling_i = rolling * l.lever_i;
    out.rolling_j = rolling * l.lever_j;
    out.normal_force = normal_force;
    out.normal_stiffness = normal_stiffness;
    return out;
  }

  /// evaluate_batch on the lanes of T (DoubleLanes, lanes::Wide or lanes::Wide4).
  template <class T>
  [[gnu::always_inline]] static void evaluate_lanes(const ContactKinematics* kin, const pair_parameters* const* p,
                                                    state_type* const* s, double dt, bool allow_attraction,
                                                    ContactForces* out) noexcept {
    constexpr std::size_t width = lanes::lane_count<T>();
    Lanes<T> l;
    load_all(l, kin, p, s);
    const LaneForces<T> f = update(l, dt, allow_attraction);
    for (std::size_t k = 0; k < width; ++k) {
      store(l, *s[k], k);
      out[k] = forces(f, k);
    }
  }
#if BRECCIA_HAS_WIDE_LANES
  /// evaluate_lanes on eight contacts, compiled for AVX-512F: called only where lanes::wide_lanes() holds.
  BRECCIA_WIDE_TARGET static void evaluate_wide(const ContactKinematics* kin, const pair_parameters* const* p,
                                                state_type* const* s, double dt, bool allow_attraction,
                                                ContactForces* out) noexcept {
    evaluate_lanes<lanes::Wide>(kin, p, s, dt, allow_attraction, out);
  }
#endif
#if BRECCIA_HAS_AVX2_LANES
  /// The same eight contacts as two batches of four, compiled for AVX2: where lanes::avx2_lanes() holds.
  BRECCIA_AVX2_TARGET static void evaluate_avx2(const ContactKinematics* kin, const pair_parameters* const* p,
                                                state_type* const* s, double dt, bool allow_attraction,
                                                ContactForces* out) noexcept {
    evaluate_lanes<lanes::Wide4>(kin, p, s, dt, allow_attraction, out);
    evaluate_lanes<lanes::Wide4>(kin + 4, p + 4, s + 4, dt, allow_attraction, out + 4);
  }
#endif

  /// Every lane of l at once: lane k from kin[k], *p[k] and *s[k] (lanes::make builds each field).
  template <class T>
  [[gnu::always_inline]] static void load_all(Lanes<T>& l, const ContactKinematics* kin,
                                              const pair_parameters* const* p, const state_type* const* s) noexcept {
    const auto one = [&](auto field) BRECCIA_LAMBDA_INLINE {
      return lanes::make<T>([&](std::size_t k) BRECCIA_LAMBDA_INLINE { return field(kin[k], *p[k], *s[k]); });
    };
    using K = const ContactKinematics&;
    using P = const pair_parameters&;
    using S = const state_type&;
    const auto three = [&](auto field) BRECCIA_LAMBDA_INLINE {
      return lanes::Vec<T>{one([&](K a, P b, S c) { return field(a, b, c).x(); }),
                           one([&](K a, P b, S c) { return field(a, b, c).y(); }),
                           one([&](K a, P b, S c) { return field(a, b, c).z(); })};
    };
    l.normal = three([](K a, P, S) -> const Vec3& { return a.normal; });
    l.vi = three([](K a, P, S) -> const Vec3& { return a.velocity_i; });
    l.vj = three([](K a, P, S) -> const Vec3& { return a.velocity_j; });
    l.wi = three([](K a, P, S) -> const Vec3& { return a.angular_velocity_i; });
    l.wj = three([](K a, P, S) -> const Vec3& { return a.angular_velocity_j; });
    l.spring = three([](K, P, S c) -> const Vec3& { return c.tangential_displacement; });
    l.overlap = one([](K a, P, S) { return a.overlap; });
    l.radius = one([](K a, P, S) { return a.effective_radius; });
    l.mass = one([](K a, P, S) { return a.effective_mass; });
    l.lever_i = one([](K a, P, S) { return a.lever_i; });
    l.lever_j = one([](K a, P, S) { return a.lever_j; });
    l.youngs = one([](K, P b, S) { return b.effective_youngs; });
    l.shear = one([](K, P b, S) { return b.effective_shear; });
    l.damping = one([](K, P b, S) { return b.damping; });
    l.sliding = one([](K, P b, S) { return b.sliding_friction; });
    l.rolling = one([](K, P b, S) { return b.rolling_friction; });
  }
  template <class T>
  [[nodiscard, gnu::always_inline]] static Vec3 get(const lanes::Vec<T>& v, std::size_t k) noexcept {
    return {lanes::lane(v.x, k), lanes::lane(v.y, k), lanes::lane(v.z, k)};
  }
  template <class T>
  [[gnu::always_inline]] static void store(const Lanes<T>& l, state_type& s, std::size_t k) noexcept {
    s.tangential_displacement = get(l.spring, k);
  }
  template <class T>
  [[nodiscard, gnu::always_inline]] static ContactForces forces(const LaneForces<T>& f, std::size_t k) noexcept {
    ContactForces out;
    out.force = get(f.force, k);
    out.torque_i = get(f.torque_i, k);
    out.torque_j = get(f.torque_j, k);
    out.rolling_i = lanes::lane(f.rolling_i, k);
    out.rolling_j = lanes::lane(f.rolling_j, k);
    out.normal_force = lanes::lane(f.normal_force, k);
    out.normal_stiffness = lanes::lane(f.normal_stiffness, k);
    return out;
  }

  HertzMindlinOptions options_{};
  std::size_t material_count_ = 0;
  std::vector<pair_parameters> table_;
};

static_assert(ContactLaw<HertzMindlin>);

}  // namespace breccia::contact

#endif  // BRECCIA_CONTACT_HERTZ_MINDLIN_HPP
