#ifndef BRECCIA_BOND_TIMOSHENKO_BEAM_HPP
#define BRECCIA_BOND_TIMOSHENKO_BEAM_HPP

/// The Edinburgh Bonded Particle Model (Brown 2013; Brown, Chen & Ooi 2014): a Timoshenko beam of
/// circular section between the centres of two particles, with failure (DESIGN.md sec. 2; the study's
/// eqs. 1-19 with its four misprints corrected).
///
/// Section and stiffness, for a bond created at centre distance L between radii R_i, R_j:
///   r_b = lambda min(R_i, R_j), A = pi r_b^2, I = pi r_b^4 / 4, J = 2 I, G_b = E_b / (2 (1 + nu_b)),
///   Phi = 12 E_b I f_s / (G_b A L^2) = 20 r_b^2 (1 + nu_b) / (3 L^2)   (f_s = 10/9),
///   a = E A / L, t = G J / L, b = 12 E I / (L^3 (1 + Phi)), c = 6 E I / (L^2 (1 + Phi)),
///   d = (4 + Phi) E I / (L (1 + Phi)), e = (2 - Phi) E I / (L (1 + Phi)).
/// The 12 x 12 stiffness K (dof order [u_x u_y u_z th_x th_y th_z]_i then _j) is stiffness_matrix(); the
/// kernel (increment()) is its expanded form, K(7,5) = -c included (the EBPM manual prints +c).
///
/// Per bond and step:
///  1. frame: the stored quaternion (local -> global) is turned by the minimal rotation that takes its
///     x' axis onto the present axis n = (x_j - x_i)/|x_j - x_i|, then rolled about n by
///     1/2 (omega_i + omega_j).n dt. (A frame rebuilt from a fixed global axis is singular in one
///     direction; a carried frame is not.)
///  2. increments in the new frame: du = T^T (v_j - v_i) dt (L / |x_j - x_i|), dth_i = T^T omega_i dt,
///     dth_j = T^T omega_j dt; the stored shear forces and the four bending/torsion moments (local
///     components, so they turn with the frame) advance by K du. The factor L/|x_j - x_i| makes the
///     element see the chord's rotation, so that a stretched bond turned rigidly gains no load (with
///     L in K and the present length in du, a rigid turn of a bond stretched by s would add b s omega dt
///     of shear each step).
///  3. the axial force is a (|x_j - x_i| - L), from the present length. It is the same row of K, but
///     summed exactly rather than step by step: increments from velocities projected on a turning axis
///     drift (a spinning pair would gain spurious stretch L (omega dt)^2 / 2 every step); the length
///     does not.
///  4. failure, with F_x the axial force (tension positive) and M_b = sqrt(M_y^2 + M_z^2) at each end:
///       sigma_t = F_x/A + r_b max_end(M_b)/I, sigma_c = -F_x/A + r_b max_end(M_b)/I,
///       tau = |M_x| r_b / J + 4 sqrt(F_y^2 + F_z^2) / (3 A);
///     the bond breaks when sigma_t >= S_t, sigma_c >= S_c or tau >= S_s.
///  5. the particles receive the reactions: -T F_j on j, +T F_j on i, -T M_i and -T M_j as torques.
/// Strengths: S_k = S_k_mean (1 + cv_k N), one standard normal N per bond shared by the three, redrawn
/// until every S_k lies in [0, 2 S_k_mean]. N comes from a counter-based generator keyed by the seed and
/// the pair of particle ids, so a bond's strengths do not depend on the order bonds are created in.
/// Optional stiffness-proportional (Rayleigh beta) damping: the bond adds beta K du/dt to the loads it
/// applies (not to the stored ones), with beta = 2 zeta / omega_axial, omega_axial = sqrt(a/m*), so the
/// pair's axial mode has damping ratio zeta and a mode of frequency omega has zeta omega/omega_axial.

#include "breccia/core/concepts.hpp"
#include "breccia/core/error.hpp"
#include "breccia/core/lanes.hpp"
#include "breccia/core/types.hpp"

#include <Eigen/Core>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <string_view>
#include <type_traits>

namespace breccia::bond {

/// Which criterion broke a bond (BondForces::failure_mode, BondBreak::mode).
enum class BeamFailure : std::uint8_t { none = 0, tension = 1, compression = 2, shear = 3 };

[[nodiscard]] constexpr std::string_view to_string(BeamFailure mode) noexcept {
  switch (mode) {
    case BeamFailure::tension:
      return "tension";
    case BeamFailure::compression:
      return "compression";
    case BeamFailure::shear:
      return "shear";
    case BeamFailure::none:
      break;
  }
  return "none";
}

/// Micro-parameters of the bond (the study's Table 2 names them). Strengths default to unbreakable.
struct TimoshenkoBeamParameters {
  double youngs_modulus = 0.0;             ///< E_b (Pa)
  double poisson_ratio = 0.25;             ///< nu_b, sets G_b = E_b / (2 (1 + nu_b)); in (-1, 0.5]
  double radius_multiplier = 1.0;          ///< lambda: r_b = lambda min(R_i, R_j); > 0
  double contact_radius_multiplier = 1.1;  ///< lambda_c: pairs closer than lambda_c (R_i + R_j) are bonded; >= 1
  double tensile_strength = infinity;      ///< mean S_t (Pa)
  double compressive_strength = infinity;  ///< mean S_c (Pa)
  double shear_strength = infinity;        ///< mean S_s (Pa)
  double tensile_cv = 0.0;                 ///< coefficient of variation of S_t, in [0, 1)
  double compressive_cv = 0.0;
  double shear_cv = 0.0;
  std::uint64_t seed = 0;                  ///< seed of the strength draws
  double damping_ratio = 0.0;              ///< zeta of the pair's axial mode (stiffness-proportional); 0: off
  bool contact_on_bonded_pairs = false;    ///< let the contact law act on a bonded pair as well
};

class TimoshenkoBeam {
 public:
  static constexpr bool enabled = true;
  /// Safety factor alpha of the bond time-step limit dt <= alpha min_i sqrt(m_i / sum a), sqrt(I_i / sum max(d, t)).
  static constexpr double step_safety = 0.8;

  /// The six stiffness coefficients of one bond (N/m for a, b; N for c; N m for t, d, e).
  struct Coefficients {
    double a = 0.0, t = 0.0, b = 0.0, c = 0.0, d = 0.0, e = 0.0;
  };
  /// What a bond stores of them: c = b L / 2 and e = c L - d follow from b, d and the length L (the
  /// element's 12 EI/(L^3 (1+Phi)), 6 EI/(L^2 (1+Phi)), (4+Phi) EI/(L (1+Phi)) and (2-Phi) EI/(L (1+Phi))),
  /// 16 bytes less per bond.
  struct StoredCoefficients {
    double a = 0.0, t = 0.0, b = 0.0, d = 0.0;
    template <class Archive, class Self>
    static void fields(Archive& ar, Self& s) {
      ar(s.a, s.t, s.b, s.d);
    }
  };
  [[nodiscard]] static constexpr StoredCoefficients pack(const Coefficients& k) noexcept { return {k.a, k.t, k.b, k.d}; }
  [[nodiscard]] static constexpr Coefficients unpack(const StoredCoefficients& k, double length) noexcept {
    const double c = 0.5 * k.b * length;
    return {k.a, k.t, k.b, c, k.d, c * length - k.d};
  }
  /// The frame without Eigen's 16-byte alignment: a bond record then needs no padding (16 bytes less).
  using Frame = Eigen::Quaternion<double, Eigen::DontAlign>;

  /// Everything one bond stores, packed together (the bond update touches all of it).
  struct state_type {
    Frame frame = Frame::Identity();  ///< local -> global; x' along the bond from i to j
    Vec3 force = Vec3::Zero();     ///< total load on node j in local components (F_x = axial, tension > 0); node i carries -force
    Vec3 moment_i = Vec3::Zero();  ///< total moment on node i, local components
    Vec3 moment_j = Vec3::Zero();  ///< total moment on node j, local components
    StoredCoefficients k;          ///< unpack(k, length) gives all six
    double length = 0.0;           ///< L, the centre distance at creation (m)
    double radius = 0.0;           ///< r_b (m)
    double tensile_strength = infinity;      ///< this bond's S_t (Pa)
    double compressive_strength = infinity;  ///< S_c
    double shear_strength = infinity;        ///< S_s
    double damping_time = 0.0;     ///< beta (s): damping loads beta K du/dt

    template <class Archive, class Self>
    static void fields(Archive& a, Self& s) {
      a(s.frame, s.force, s.moment_i, s.moment_j, s.k, s.length, s.radius, s.tensile_strength, s.compressive_strength,
        s.shear_strength, s.damping_time);
    }
  };

  /// Load increments K du in local components (the expanded kernel). du_y, du_z: translation of j
  /// relative to i; th_i, th_j: rotations of the ends. Returns the increments of F_y, F_z (on j) and of
  /// the moments on both nodes. (The axial row, a (du_xj - du_xi), and F_i = -F_j complete K du.)
  struct Increment {
    double force_y, force_z;
    Vec3 moment_i, moment_j;
  };
  [[nodiscard]] static Increment increment(const Coefficients& k, double du_y, double du_z, const Vec3& th_i,
                                             const Vec3& th_j) noexcept {
    const LaneIncrement<double> inc =
        increment_lanes<double>(k.t, k.b, k.c, k.d, k.e, du_y, du_z, {th_i.x(), th_i.y(), th_i.z()},
                                {th_j.x(), th_j.y(), th_j.z()});
    return {inc.force_y, inc.force_z, get(inc.moment_i, 0), get(inc.moment_j, 0)};
  }

  /// The 12 x 12 stiffness matrix of DESIGN.md sec. 2 (for tests and eigen-analyses, not for the kernel).
  [[nodiscard]] static Eigen::Matrix<double, 12, 12> stiffness_matrix(const Coefficients& k) {
    Eigen::Matrix<double, 12, 12> m = Eigen::Matrix<double, 12, 12>::Zero();
    const auto set = [&m](int r, int c, double value) {
      m(r, c) = value;
      m(c, r) = value;
    };
    set(0, 0, k.a), set(0, 6, -k.a), set(6, 6, k.a);
    set(3, 3, k.t), set(3, 9, -k.t), set(9, 9, k.t);
    set(1, 1, k.b), set(1, 5, k.c), set(1, 7, -k.b), set(1, 11, k.c);
    set(2, 2, k.b), set(2, 4, -k.c), set(2, 8, -k.b), set(2, 10, -k.c);
    set(4, 4, k.d), set(4, 8, k.c), set(4, 10, k.e);
    set(5, 5, k.d), set(5, 7, -k.c), set(5, 11, k.e);
    set(7, 7, k.b), set(7, 11, -k.c);
    set(8, 8, k.b), set(8, 10, k.c);
    set(10, 10, k.d), set(11, 11, k.d);
    return m;
  }

  /// Section properties of a bond of radius r_b and length L.
  struct Section {
    double radius, length, area, inertia, polar, phi;
  };
  [[nodiscard]] Section section(double bond_radius, double length) const noexcept {
    const double area = pi * bond_radius * bond_radius;
    const double inertia = 0.25 * pi * bond_radius * bond_radius * bond_radius * bond_radius;
    const double phi = 20.0 * bond_radius * bond_radius * (1.0 + p_.poisson_ratio) / (3.0 * length * length);
    return {bond_radius, length, area, inertia, 2.0 * inertia, phi};
  }
  [[nodiscard]] Coefficients coefficients(const Section& s) const noexcept {
    const double youngs = p_.youngs_modulus;
    const double shear = shear_modulus();
    const double ei = youngs * s.inertia;
    const double l = s.length;
    const double f = 1.0 + s.phi;
    return {youngs * s.area / l,       shear * s.polar / l,     12.0 * ei / (l * l * l * f),
            6.0 * ei / (l * l * f),    (4.0 + s.phi) * ei / (l * f), (2.0 - s.phi) * ei / (l * f)};
  }

  TimoshenkoBeam() = default;
  /// Throws InputError naming the parameter for anything out of range.
  explicit TimoshenkoBeam(const TimoshenkoBeamParameters& parameters) : p_(parameters) {
    require_positive("bond youngs_modulus", p_.youngs_modulus);
    require_in_range("bond poisson_ratio", p_.poisson_ratio, -1.0, 0.5, false, true);
    require_positive("bond radius_multiplier", p_.radius_multiplier);
    require_in_range("bond contact_radius_multiplier", p_.contact_radius_multiplier, 1.0, 10.0, true, true);
    check_strength("bond tensile_strength", p_.tensile_strength);
    check_strength("bond compressive_strength", p_.compressive_strength);
    check_strength("bond shear_strength", p_.shear_strength);
    require_in_range("bond tensile_cv", p_.tensile_cv, 0.0, 1.0, true, false);
    require_in_range("bond compressive_cv", p_.compressive_cv, 0.0, 1.0, true, false);
    require_in_range("bond shear_cv", p_.shear_cv, 0.0, 1.0, true, false);
    require_non_negative("bond damping_ratio", p_.damping_ratio);
  }

  [[nodiscard]] const TimoshenkoBeamParameters& parameters() const noexcept { return p_; }
  [[nodiscard]] double shear_modulus() const noexcept { return p_.youngs_modulus / (2.0 * (1.0 + p_.poisson_ratio)); }
  [[nodiscard]] bool contact_on_bonded_pairs() const noexcept { return p_.contact_on_bonded_pairs; }

  /// Gap up to which the simulation must look for candidates, for particles no larger than max_radius.
  [[nodiscard]] double search_gap(double max_radius) const noexcept {
    return std::max((p_.contact_radius_multiplier - 1.0) * 2.0 * max_radius, 1e-3 * max_radius);
  }

  [[nodiscard]] bool creates(const BondCandidate& c) const noexcept {
    const double reach = p_.contact_radius_multiplier * (c.radius_i + c.radius_j);
    return (c.position_j - c.position_i).squaredNorm() < reach * reach;
  }

  /// A stress-free bond: frame along the present axis, strengths drawn for this pair of ids.
  [[nodiscard]] state_type create(const BondCandidate& c) const {
    const Vec3 d = c.position_j - c.position_i;
    const double length = d.norm();
    if (!(length > 0.0)) {
      throw InputError("breccia: bond between particles " + std::to_string(c.id_i) + " and " + std::to_string(c.id_j) +
                       ": centre distance = " + detail::format_number(length) + " m is outside the allowed range (0, inf)");
    }
    state_type s;
    s.frame = Quaternion::FromTwoVectors(Vec3::UnitX(), d / length);
    s.length = length;
    s.radius = p_.radius_multiplier * std::min(c.radius_i, c.radius_j);
    s.k = pack(coefficients(section(s.radius, length)));
    const double normal = strength_deviate(p_.seed, pair_key(c.id_i, c.id_j), max_cv());
    s.tensile_strength = p_.tensile_strength * (1.0 + p_.tensile_cv * normal);
    s.compressive_strength = p_.compressive_strength * (1.0 + p_.compressive_cv * normal);
    s.shear_strength = p_.shear_strength * (1.0 + p_.shear_cv * normal);
    if (p_.damping_ratio > 0.0) {
      const double reduced_mass = c.mass_i * c.mass_j / (c.mass_i + c.mass_j);
      s.damping_time = 2.0 * p_.damping_ratio / std::sqrt(s.k.a / reduced_mass);
    }
    return s;
  }

  /// One step of one intact bond (see the header comment); updates the stored loads and frame.
  /// CheckFailure = false skips step 4 (for benchmarks and purely elastic studies).
  template <bool CheckFailure = true>
  [[nodiscard]] BondForces evaluate(const BondKinematics& kin, state_type& s, double dt) const noexcept {
    return evaluate_one<CheckFailure>(kin, s, dt);
  }

  /// Bonds evaluated together, one per SIMD lane (core/lanes.hpp): evaluate() on each, in fewer cycles
  /// (the kernel is a chain of dependent square roots and divisions; lanes run several chains at once).
  /// Where the processor has AVX-512 and the build targets less (a default x86-64 build), the batch is
  /// eight bonds on one AVX-512 register (lanes::Wide); with AVX2 but not AVX-512, two registers of four
  /// (lanes::Wide4); else it is taken DoubleLanes at a time.
  /// Each lane's result is evaluate()'s to the last bit where the compiler fuses no multiply with an add
  /// (the default x86-64 target, and the AVX2 and AVX-512 paths); with fused multiply-adds (-march=native, say)
  /// the two paths may round differently.
  static constexpr std::size_t batch = lanes::wide_width;
  template <bool CheckFailure = true>
  void evaluate_batch(const BondKinematics* kin, state_type* const* s, double dt, BondForces* out) const noexcept {
#if BRECCIA_HAS_WIDE_LANES
    if (lanes::wide_lanes()) {
      evaluate_wide<CheckFailure>(kin, s, dt, out);
      return;
    }
#endif
#if BRECCIA_HAS_AVX2_LANES
    if (lanes::avx2_lanes()) {
      evaluate_avx2<CheckFailure>(kin, s, dt, out);
      return;
    }
#endif
    for (std::size_t k = 0; k < batch; k += lanes::width) {
      evaluate_lanes<CheckFailure, lanes::DoubleLanes>(kin + k, s + k, dt, out + k);
    }
  }

  /// Bond stresses of a bond (Pa), DESIGN.md sec. 2.
  struct Stresses {
    double tensile, compressive, shear;
  };
  [[nodiscard]] static Stresses stresses(const state_type& s) noexcept {
    const double r = s.radius;
    const double per_area = 1.0 / (pi * r * r);  // 1/A; r/I = 4/(pi r^3) = 4 (1/A) / r, r/J = 2 (1/A) / r
    const double per_section = 2.0 * per_area / r;  // r_b / J
    const double axial = s.force.x() * per_area;
    const double bending =
        2.0 * per_section *
        std::sqrt(std::max(s.moment_i.y() * s.moment_i.y() + s.moment_i.z() * s.moment_i.z(),
                           s.moment_j.y() * s.moment_j.y() + s.moment_j.z() * s.moment_j.z()));
    const double shear = std::abs(s.moment_j.x()) * per_section +
                         (4.0 / 3.0) * per_area * std::sqrt(s.force.y() * s.force.y() + s.force.z() * s.force.z());
    return {axial + bending, -axial + bending, shear};
  }

  /// The criterion a bond's present loads violate (tension, then compression, then shear), or none.
  /// The criteria of stresses() multiplied through by A r_b > 0 (A = pi r_b^2), which leaves them free of
  /// divisions (the bond kernel evaluates them for every bond in every step):
  ///     tension      r_b F_x + 4 |M_b| >= S_t A r_b,     compression  -r_b F_x + 4 |M_b| >= S_c A r_b,
  ///     shear        2 |M_x| + (4/3) r_b |F_s| >= S_s A r_b,
  /// with |M_b| the larger bending moment of the two ends and F_s the shear force.
  [[nodiscard]] static BeamFailure failure(const state_type& s) noexcept {
    LaneResult<double> r;
    const auto v = [](const Vec3& x) { return lanes::Vec<double>{x.x(), x.y(), x.z()}; };
    criteria(v(s.force), v(s.moment_i), v(s.moment_j), s.radius, s.tensile_strength, s.compressive_strength,
             s.shear_strength, r);
    return r.tension ? BeamFailure::tension
           : r.compression ? BeamFailure::compression
           : r.shear       ? BeamFailure::shear
                           : BeamFailure::none;
  }

  /// max(sigma_t/S_t, sigma_c/S_c, tau/S_s): 1 at failure.
  [[nodiscard]] static double utilisation(const state_type& s) noexcept {
    const Stresses st = stresses(s);
    return std::max({st.tensile / s.tensile_strength, st.compressive / s.compressive_strength,
                     st.shear / s.shear_strength});
  }

  /// What output shows of one bond.
  [[nodiscard]] BondReport report(const state_type& s) const noexcept {
    return {s.force.x(),
            std::hypot(s.force.y(), s.force.z()),
            std::abs(s.moment_j.x()),
            std::sqrt(std::max(s.moment_i.y() * s.moment_i.y() + s.moment_i.z() * s.moment_i.z(),
                               s.moment_j.y() * s.moment_j.y() + s.moment_j.z() * s.moment_j.z())),
            utilisation(s)};
  }

  /// Strain energy of the beam from its end loads (J): axial F_x^2/(2a), torsion M_x^2/(2t), and for each
  /// bending plane 1/2 q^T K_jj^{-1} q with q the loads at j (the flexibility of the element clamped at i).
  [[nodiscard]] double strain_energy(const state_type& s) const noexcept {
    const Coefficients k = unpack(s.k, s.length);
    const double det = k.b * k.d - k.c * k.c;
    const double fy = s.force.y(), fz = s.force.z(), my = s.moment_j.y(), mz = s.moment_j.z();
    const double plane_y = (k.d * fy * fy + 2.0 * k.c * fy * mz + k.b * mz * mz) / det;
    const double plane_z = (k.d * fz * fz - 2.0 * k.c * fz * my + k.b * my * my) / det;
    return 0.5 * (s.force.x() * s.force.x() / k.a + s.moment_j.x() * s.moment_j.x() / k.t + plane_y + plane_z);
  }

  /// Stiffnesses for the time-step limit.
  [[nodiscard]] BondStiffness stiffness(const state_type& s) const noexcept {
    const double z = s.damping_time > 0.0 ? p_.damping_ratio : 0.0;
    return {s.k.a, std::max(s.k.d, s.k.t), step_safety * (std::sqrt(1.0 + z * z) - z)};
  }

  // ------------------------------------------------------------ strengths

  /// A standard normal deviate for the pair `key`, from the counter-based generator splitmix64
  /// (Steele, Lea & Flood 2014) and the Box-Muller transform, redrawn until |N| cv_max <= 1 so that
  /// every strength lies in [0, 2 S_mean].
  [[nodiscard]] static double strength_deviate(std::uint64_t seed, std::uint64_t key, double cv_max) noexcept {
    std::uint64_t counter = seed ^ (key * 0x9E3779B97F4A7C15ULL);
    for (;;) {
      const double u1 = unit_open(splitmix64(counter));
      const double u2 = unit_open(splitmix64(counter));
      const double normal = std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * pi * u2);
      if (cv_max * std::abs(normal) <= 1.0) {
        return normal;
      }
    }
  }

 private:
  /// One bond per lane of T: its kinematics and the part of its state the step changes or reads.
  template <class T>
  struct Lanes {
    lanes::Vec<T> xi, xj, vi, vj, wi, wj;
    T qw, qx, qy, qz;  // frame
    lanes::Vec<T> force, mi, mj;
    T ka, kt, kb, kd, length, radius, tensile, compressive, shear, damping;
  };
  template <class T>
  using Mask = decltype(T{} < T{});
  template <class T>
  struct LaneResult {
    lanes::Vec<T> force, torque_i, torque_j;  // reactions (step 5)
    Mask<T> tension, compression, shear;      // criteria met (step 4)
    Mask<T> flipped;                          // the axis reversed (lanes only; the scalar path handles it)
  };

  /// evaluate_batch on the lanes of T (DoubleLanes, lanes::Wide, lanes::Wide4 or double).
  template <bool CheckFailure, class T>
  [[gnu::always_inline]] static void evaluate_lanes(const BondKinematics* kin, state_type* const* s, double dt,
                                                    BondForces* out) noexcept {
    constexpr std::size_t width = lanes::lane_count<T>();
    if constexpr (width == 1) {
      out[0] = evaluate_one<CheckFailure>(kin[0], *s[0], dt);
    } else {
      Lanes<T> l;
      load_all(l, kin, s);
      const LaneResult<T> r = update<CheckFailure>(l, dt);
      if (lanes::any(r.flipped)) {  // an axis that reversed within the step: the scalar path's rotation
        for (std::size_t k = 0; k < width; ++k) {
          out[k] = evaluate_one<CheckFailure>(kin[k], *s[k], dt);
        }
        return;
      }
      for (std::size_t k = 0; k < width; ++k) {
        store(l, *s[k], k);
        out[k] = forces(r, k);
      }
    }
  }
#if BRECCIA_HAS_WIDE_LANES
  /// evaluate_lanes on eight bonds, compiled for AVX-512F: called only where lanes::wide_lanes() holds.
  template <bool CheckFailure>
  BRECCIA_WIDE_TARGET static void evaluate_wide(const BondKinematics* kin, state_type* const* s, double dt,
                                                BondForces* out) noexcept {
    evaluate_lanes<CheckFailure, lanes::Wide>(kin, s, dt, out);
  }
#endif
#if BRECCIA_HAS_AVX2_LANES
  /// The same eight bonds as two batches of four, compiled for AVX2: where lanes::avx2_lanes() holds.
  template <bool CheckFailure>
  BRECCIA_AVX2_TARGET static void evaluate_avx2(const BondKinematics* kin, state_type* const* s, double dt,
                                                BondForces* out) noexcept {
    evaluate_lanes<CheckFailure, lanes::Wide4>(kin, s, dt, out);
    evaluate_lanes<CheckFailure, lanes::Wide4>(kin + 4, s + 4, dt, out + 4);
  }
#endif
  /// evaluate() without the instance (the law's parameters play no part in a step).
  template <bool CheckFailure>
  [[nodiscard]] static BondForces evaluate_one(const BondKinematics& kin, state_type& s, double dt) noexcept {
    Lanes<double> l;
    const state_type* state = &s;
    load_all(l, &kin, &state);
    const LaneResult<double> r = update<CheckFailure>(l, dt);
    store(l, s, 0);
    return forces(r, 0);
  }

  template <class T>
  [[nodiscard, gnu::always_inline]] static Vec3 get(const lanes::Vec<T>& v, std::size_t k) noexcept {
    return {lanes::lane(v.x, k), lanes::lane(v.y, k), lanes::lane(v.z, k)};
  }
  /// Every lane of l at once: lane k from kin[k] and *s[k] (lanes::make builds each field).
  template <class T>
  [[gnu::always_inline]] static void load_all(Lanes<T>& l, const BondKinematics* kin,
                                              const state_type* const* s) noexcept {
    using K = const BondKinematics&;
    using S = const state_type&;
    const auto one = [&](auto field) BRECCIA_LAMBDA_INLINE {
      return lanes::make<T>([&](std::size_t k) BRECCIA_LAMBDA_INLINE { return field(kin[k], *s[k]); });
    };
    const auto three = [&](auto field) BRECCIA_LAMBDA_INLINE {
      return lanes::Vec<T>{one([&](K a, S b) { return field(a, b).x(); }),
                           one([&](K a, S b) { return field(a, b).y(); }),
                           one([&](K a, S b) { return field(a, b).z(); })};
    };
    l.xi = three([](K a, S) -> const Vec3& { return a.position_i; });
    l.xj = three([](K a, S) -> const Vec3& { return a.position_j; });
    l.vi = three([](K a, S) -> const Vec3& { return a.velocity_i; });
    l.vj = three([](K a, S) -> const Vec3& { return a.velocity_j; });
    l.wi = three([](K a, S) -> const Vec3& { return a.angular_velocity_i; });
    l.wj = three([](K a, S) -> const Vec3& { return a.angular_velocity_j; });
    l.qw = one([](K, S b) { return b.frame.w(); });
    l.qx = one([](K, S b) { return b.frame.x(); });
    l.qy = one([](K, S b) { return b.frame.y(); });
    l.qz = one([](K, S b) { return b.frame.z(); });
    l.force = three([](K, S b) -> const Vec3& { return b.force; });
    l.mi = three([](K, S b) -> const Vec3& { return b.moment_i; });
    l.mj = three([](K, S b) -> const Vec3& { return b.moment_j; });
    l.ka = one([](K, S b) { return b.k.a; });
    l.kt = one([](K, S b) { return b.k.t; });
    l.kb = one([](K, S b) { return b.k.b; });
    l.kd = one([](K, S b) { return b.k.d; });
    l.length = one([](K, S b) { return b.length; });
    l.radius = one([](K, S b) { return b.radius; });
    l.tensile = one([](K, S b) { return b.tensile_strength; });
    l.compressive = one([](K, S b) { return b.compressive_strength; });
    l.shear = one([](K, S b) { return b.shear_strength; });
    l.damping = one([](K, S b) { return b.damping_time; });
  }
  template <class T>
  [[gnu::always_inline]] static void store(const Lanes<T>& l, state_type& s, std::size_t k) noexcept {
    s.frame = Frame(lanes::lane(l.qw, k), lanes::lane(l.qx, k), lanes::lane(l.qy, k), lanes::lane(l.qz, k));
    s.force = get(l.force, k);
    s.moment_i = get(l.mi, k);
    s.moment_j = get(l.mj, k);
  }
  template <class T>
  [[nodiscard, gnu::always_inline]] static BondForces forces(const LaneResult<T>& r, std::size_t k) noexcept {
    BondForces out;
    const BeamFailure mode = lanes::lane(r.tension, k)       ? BeamFailure::tension
                             : lanes::lane(r.compression, k) ? BeamFailure::compression
                             : lanes::lane(r.shear, k)       ? BeamFailure::shear
                                                             : BeamFailure::none;
    if (mode != BeamFailure::none) {
      out.broken = true;
      out.failure_mode = static_cast<std::uint8_t>(mode);
      return out;
    }
    out.force = get(r.force, k);
    out.torque_i = get(r.torque_i, k);
    out.torque_j = get(r.torque_j, k);
    return out;
  }

  template <class T>
  struct LaneIncrement {
    T force_y, force_z;
    lanes::Vec<T> moment_i, moment_j;
  };
  /// increment(), lane by lane: the kernel's K du.
  template <class T>
  [[nodiscard, gnu::always_inline]] static LaneIncrement<T> increment_lanes(const T& kt, const T& kb, const T& kc,
                                                                          const T& kd, const T& ke, const T& du_y,
                                                                          const T& du_z, const lanes::Vec<T>& th_i,
                                                                          const lanes::Vec<T>& th_j) noexcept {
    const T sum_y = th_i.y + th_j.y;
    const T sum_z = th_i.z + th_j.z;
    const T twist = kt * (th_i.x - th_j.x);
    return {kb * du_y - kc * sum_z,
            kb * du_z + kc * sum_y,
            {twist, kc * du_z + kd * th_i.y + ke * th_j.y, -kc * du_y + kd * th_i.z + ke * th_j.z},
            {-twist, kc * du_z + ke * th_i.y + kd * th_j.y, -kc * du_y + ke * th_i.z + kd * th_j.z}};
  }

  /// The failure criteria of failure(), lane by lane.
  template <class T>
  [[gnu::always_inline]] static void criteria(const lanes::Vec<T>& force, const lanes::Vec<T>& mi,
                                              const lanes::Vec<T>& mj, const T& r, const T& tensile,
                                              const T& compressive, const T& shear, LaneResult<T>& out) noexcept {
    const T area_radius = T(pi) * r * r * r;  // A r_b
    const T axial = r * force.x;
    const T bending = T(4.0) * lanes::sqrt(lanes::max(mi.y * mi.y + mi.z * mi.z, mj.y * mj.y + mj.z * mj.z));
    const T torsion_shear =
        T(2.0) * lanes::abs(mj.x) + T(4.0 / 3.0) * r * lanes::sqrt(force.y * force.y + force.z * force.z);
    out.tension = axial + bending >= tensile * area_radius;
    out.compression = bending - axial >= compressive * area_radius;
    out.shear = torsion_shear >= shear * area_radius;
  }

  /// Steps 1-5 of the header comment on the bonds in l's lanes; l's frame and loads are updated.
  template <bool CheckFailure, class T>
  [[nodiscard, gnu::always_inline]] static LaneResult<T> update(Lanes<T>& l, double dt_value) noexcept {
    using V = lanes::Vec<T>;
    const T dt(dt_value);
    const T one(1.0), two(2.0);
    const V d = l.xj - l.xi;
    const T length = lanes::sqrt(dot(d, d));
    const T per_length = one / length;
    const V n = d * per_length;
    // 1. frame: minimal rotation of the old axis onto n, then the roll; q = (1 + a.n, a x n) is the
    //    minimal rotation scaled by 2 cos(theta/2), (1, phi/2 n) a roll by 2 atan(phi/2) = phi + O(phi^3).
    const V axis{one - two * (l.qy * l.qy + l.qz * l.qz), two * (l.qx * l.qy + l.qw * l.qz),
                 two * (l.qx * l.qz - l.qw * l.qy)};  // the old frame's x' axis
    const T roll = T(0.25) * dot(l.wi + l.wj, n) * dt;
    const T cosine = dot(axis, n);
    LaneResult<T> r;
    r.flipped = !(cosine > T(-0.999999));
    // turn = (1, roll n) (1 + cosine, axis x n)
    const V c = cross(axis, n);
    const T m0 = one + cosine;
    const V rv = n * roll;
    T tw = m0 - dot(rv, c);
    V tv = c + rv * m0 + cross(rv, c);
    if constexpr (std::is_same_v<T, double>) {
      if (r.flipped) {  // the axis flipped within a step (only in a run that is already unstable)
        const Quaternion f = Quaternion::FromTwoVectors(Vec3(axis.x, axis.y, axis.z), Vec3(n.x, n.y, n.z));
        tw = f.w();
        tv = V{f.x(), f.y(), f.z()};
        r.flipped = false;
      }
    }
    // frame = turn * frame, normalised
    const V qv{l.qx, l.qy, l.qz};
    T qw = tw * l.qw - dot(tv, qv);
    V q = qv * tw + tv * l.qw + cross(tv, qv);
    const T per_norm = one / lanes::sqrt(qw * qw + dot(q, q));
    qw = qw * per_norm;
    q = q * per_norm;
    l.qw = qw, l.qx = q.x, l.qy = q.y, l.qz = q.z;
    // its rotation matrix, by columns (the local axes in global components)
    const T tx = two * q.x, ty = two * q.y, tz = two * q.z;
    const T twx = tx * qw, twy = ty * qw, twz = tz * qw;
    const T txx = tx * q.x, txy = ty * q.x, txz = tz * q.x, tyy = ty * q.y, tyz = tz * q.y, tzz = tz * q.z;
    const V e1{one - (tyy + tzz), txy + twz, txz - twy};
    const V e2{txy - twz, one - (txx + tzz), tyz + twx};
    const V e3{txz + twy, tyz - twx, one - (txx + tyy)};
    // 2. increments in the new frame. The lateral ones are scaled by L/|x_j - x_i|: the element sees
    //    the chord's rotation du/|x_j - x_i| (b L = 2c), so that a stretched bond turned rigidly gains no load.
    const V dv = (l.vj - l.vi) * (dt * l.length * per_length);
    const T du_y = dot(e2, dv), du_z = dot(e3, dv);
    const V wi = l.wi * dt, wj = l.wj * dt;
    const V th_i{dot(e1, wi), dot(e2, wi), dot(e3, wi)};
    const V th_j{dot(e1, wj), dot(e2, wj), dot(e3, wj)};
    const T kc = T(0.5) * l.kb * l.length;  // unpack(): c = b L / 2, e = c L - d
    const T ke = kc * l.length - l.kd;
    const LaneIncrement<T> inc = increment_lanes(l.kt, l.kb, kc, l.kd, ke, du_y, du_z, th_i, th_j);
    // 3. axial force from the length.
    const T axial = l.ka * (length - l.length);
    const V delta_force{axial - l.force.x, inc.force_y, inc.force_z};
    l.force = l.force + delta_force;
    l.mi = l.mi + inc.moment_i;
    l.mj = l.mj + inc.moment_j;
    // 4. failure.
    if constexpr (CheckFailure) {
      criteria(l.force, l.mi, l.mj, l.radius, l.tensile, l.compressive, l.shear, r);
    } else {
      r.tension = r.compression = r.shear = Mask<T>(false);
    }
    // 5. reactions (with the optional damping loads beta K du / dt).
    const auto damped = l.damping > T(0.0);
    const T g = l.damping / dt;
    V f = l.force, mi = l.mi, mj = l.mj;
    if (lanes::any(damped)) {
      f = V{lanes::select(damped, f.x + g * delta_force.x, f.x), lanes::select(damped, f.y + g * delta_force.y, f.y),
            lanes::select(damped, f.z + g * delta_force.z, f.z)};
      const V& dmi = inc.moment_i;
      const V& dmj = inc.moment_j;
      mi = V{lanes::select(damped, mi.x + g * dmi.x, mi.x), lanes::select(damped, mi.y + g * dmi.y, mi.y),
             lanes::select(damped, mi.z + g * dmi.z, mi.z)};
      mj = V{lanes::select(damped, mj.x + g * dmj.x, mj.x), lanes::select(damped, mj.y + g * dmj.y, mj.y),
             lanes::select(damped, mj.z + g * dmj.z, mj.z)};
    }
    const auto turned = [&](const V& local) BRECCIA_LAMBDA_INLINE {
      return e1 * local.x + e2 * local.y + e3 * local.z;
    };
    r.force = -turned(f);
    r.torque_i = -turned(mi);
    r.torque_j = -turned(mj);
    return r;
  }

  static void check_strength(std::string_view name, double value) {
    if (!(value > 0.0)) {  // +inf (unbreakable) is allowed
      detail::fail_range(name, value, "(0, inf]");
    }
  }
  [[nodiscard]] double max_cv() const noexcept {
    return std::max({p_.tensile_cv, p_.compressive_cv, p_.shear_cv});
  }
  [[nodiscard]] static std::uint64_t splitmix64(std::uint64_t& state) noexcept {
    std::uint64_t z = (state += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30U)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27U)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31U);
  }
  /// (0, 1): the top 53 bits plus half a unit.
  [[nodiscard]] static double unit_open(std::uint64_t bits) noexcept {
    return (static_cast<double>(bits >> 11U) + 0.5) * 0x1.0p-53;
  }

  TimoshenkoBeamParameters p_;
};

static_assert(BondLaw<TimoshenkoBeam>);

}  // namespace breccia::bond

#endif  // BRECCIA_BOND_TIMOSHENKO_BEAM_HPP
