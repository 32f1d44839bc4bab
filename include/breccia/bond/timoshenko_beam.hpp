#ifndef BRECCIA_BOND_TIMOSHENKO_BEAM_HPP
#define BRECCIA_BOND_TIMOSHENKO_BEAM_HPP

/// The Edinburgh Bonded Particle Model (Brown 2013; Brown, Chen & Ooi 2014): a Timoshenko beam of
/// circular section between the centres of two particles, with failure (DESIGN.md sec. 2; the study's
/// eqs. 1-19 with its four misprints corrected), written as a total co-rotational element (in the manner of
/// Crisfield 1990) whose loads are the exact gradient of a strain energy of the two particles' present
/// configuration.
///
/// Section and stiffness, for a bond created at centre distance L between radii R_i, R_j:
///   r_b = lambda min(R_i, R_j), A = pi r_b^2, I = pi r_b^4 / 4, J = 2 I, G_b = E_b / (2 (1 + nu_b)),
///   Phi = 12 E_b I / (kappa G_b A L^2) = 6 (1 + nu_b) r_b^2 / (kappa L^2)   (kappa = 0.9: f_s = 10/9),
///   a = E A / L, t = G J / L, b = 12 E I / (L^3 (1 + Phi)), c = 6 E I / (L^2 (1 + Phi)),
///   d = (4 + Phi) E I / (L (1 + Phi)), e = (2 - Phi) E I / (L (1 + Phi)).
/// The 12 x 12 stiffness K (dof order [u_x u_y u_z th_x th_y th_z]_i then _j) is stiffness_matrix(), with
/// K(7,5) = -c (the EBPM manual prints +c); it is the Hessian of the energy below at the rest state.
///
/// The configuration:
///  - at creation the bond frame F0 (x' along the axis from i to j) is stored in each particle's body
///    frame, rest_i = q_i^-1 F0 and rest_j = q_j^-1 F0; the ends' frames now are E_i = q_i rest_i and
///    E_j = q_j rest_j (q: the particles' orientations), with columns e_1, e_2, e_3;
///  - n = (x_j - x_i)/l, l = |x_j - x_i|. Six deformations, each invariant under rigid motion:
///      stretch     u = l - L,
///      twist       tau = (e_i3.e_j2 - e_i2.e_j3)/2                  (= sin of the relative roll),
///      bending     th_iy = n.e_i3, th_iz = -n.e_i2, th_jy = n.e_j3, th_jz = -n.e_j2
///                  (each end's rotation relative to the chord);
///  - strain energy U = a u^2/2 + t tau^2/2 + sum over the planes y, z of
///      (d th_i^2 + 2 e th_i th_j + d th_j^2)/2,
///    the natural-mode stiffness of the Timoshenko element; the chord's rotation carries the lateral
///    displacements, so that its Hessian at rest is K exactly.
/// Per bond and step:
///  1. the deformations from the present positions and orientations (nothing is accumulated);
///  2. generalised loads N = a u, T = t tau, M_yi = d th_iy + e th_jy, M_yj = e th_iy + d th_jy, and the
///     same for z; with damping, beta times the same stiffness times the deformations' rates is added;
///  3. the particles receive the exact gradient of U: force on j -(N n + P g/l) (g = -M_zi e_i2 + M_yi e_i3
///     - M_zj e_j2 + M_yj e_j3, P = 1 - n n^T), on i the opposite; torques
///       on i:  M_zi e_i2 x n - M_yi e_i3 x n + T w,   on j:  M_zj e_j2 x n - M_yj e_j3 x n - T w,
///     w = (e_i2 x e_j3 - e_i3 x e_j2)/2. Forces and torques balance exactly (U does not change under
///     rigid motion), and the work the particles do on the bond over any closed path is zero: the
///     elastic part can neither gain nor lose energy, whatever the loads and however the pair tumbles;
///  4. stored for output and failure, in the bond's local components (the beam's end loads, as K u
///     gives them): force = (N, -(M_zi + M_zj)/l, (M_yi + M_yj)/l) on node j, moment_i = (-T, M_yi, M_zi),
///     moment_j = (T, M_yj, M_zj);
///  5. failure, with F_x the axial force (tension positive) and M_b = sqrt(M_y^2 + M_z^2) at each end:
///       sigma_t = F_x/A + r_b max_end(M_b)/I, sigma_c = -F_x/A + r_b max_end(M_b)/I,
///       tau = |M_x| r_b / J + 4 sqrt(F_y^2 + F_z^2) / (3 A);
///     the bond breaks when sigma_t >= S_t, sigma_c >= S_c or tau >= S_s.
/// Strengths: S_k = S_k_mean (1 + cv_k N), one standard normal N per bond shared by the three, redrawn
/// until every S_k lies in [0, 2 S_k_mean]. N comes from a counter-based generator keyed by the seed and
/// the pair of particle ids, so a bond's strengths do not depend on the order bonds are created in.
/// Optional stiffness-proportional (Rayleigh beta) damping: the generalised loads of step 2 gain
/// beta (a du/dt, t dtau/dt, D dth/dt), with beta = 2 zeta / omega_axial, omega_axial = sqrt(a/m*), so
/// that the pair's axial mode has damping ratio zeta; it dissipates beta (rates)^T K (rates) >= 0 and
/// leaves rigid motion undamped.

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
  /// Timoshenko's shear coefficient kappa of the section, in (0, 1]: the shear strain energy is that of a
  /// shear area kappa A. 0.9 (the form factor f_s = 10/9 of EBPM's implementations) by default;
  /// cowper_shear_coefficient(nu_b) gives Cowper's 6 (1 + nu)/(7 + 6 nu) for a solid circle.
  double shear_coefficient = 0.9;
};

/// Cowper's (1966) shear coefficient of a solid circular section, 6 (1 + nu) / (7 + 6 nu) (0.882 at nu = 0.25).
[[nodiscard]] constexpr double cowper_shear_coefficient(double poisson_ratio) noexcept {
  return 6.0 * (1.0 + poisson_ratio) / (7.0 + 6.0 * poisson_ratio);
}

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
  /// A rotation without Eigen's 16-byte alignment: a bond record then needs no padding.
  using Frame = Eigen::Quaternion<double, Eigen::DontAlign>;

  /// Everything one bond stores, packed together (the bond update touches all of it).
  struct state_type {
    Frame rest_i = Frame::Identity();  ///< the bond's frame at creation in i's body frame (q_i rest_i: end i now)
    Frame rest_j = Frame::Identity();  ///< the same in j's body frame
    Vec3 force = Vec3::Zero();     ///< elastic load on node j, local components (F_x axial, tension > 0); i: -force
    Vec3 moment_i = Vec3::Zero();  ///< elastic moment on node i, local components
    Vec3 moment_j = Vec3::Zero();  ///< elastic moment on node j, local components
    StoredCoefficients k;          ///< unpack(k, length) gives all six
    double length = 0.0;           ///< L, the centre distance at creation (m)
    double radius = 0.0;           ///< r_b (m)
    double tensile_strength = infinity;      ///< this bond's S_t (Pa)
    double compressive_strength = infinity;  ///< S_c
    double shear_strength = infinity;        ///< S_s
    double damping_time = 0.0;               ///< beta (s): damping loads beta K d(deformation)/dt

    template <class Archive, class Self>
    static void fields(Archive& a, Self& s) {
      a(s.rest_i, s.rest_j, s.force, s.moment_i, s.moment_j, s.k, s.length, s.radius, s.tensile_strength,
        s.compressive_strength, s.shear_strength, s.damping_time);
    }
  };

  /// The 12 x 12 stiffness matrix of DESIGN.md sec. 2: the Hessian of the bond's strain energy at rest, in
  /// the bond's frame (for tests and eigen-analyses, not for the kernel).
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
    const double phi =
        6.0 * (1.0 + p_.poisson_ratio) * bond_radius * bond_radius / (p_.shear_coefficient * length * length);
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
    require_in_range("bond shear_coefficient", p_.shear_coefficient, 0.0, 1.0, false, true);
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

  /// A stress-free bond in the particles' present configuration: its frame along the present axis, held in
  /// both particles' body frames, and strengths drawn for this pair of ids.
  [[nodiscard]] state_type create(const BondCandidate& c) const {
    const Vec3 d = c.position_j - c.position_i;
    const double length = d.norm();
    if (!(length > 0.0)) {
      throw InputError("breccia: bond between particles " + std::to_string(c.id_i) + " and " + std::to_string(c.id_j) +
                       ": centre distance = " + detail::format_number(length) + " m is outside the allowed range (0, inf)");
    }
    state_type s;
    const Quaternion frame = Quaternion::FromTwoVectors(Vec3::UnitX(), d / length);
    s.rest_i = Frame((c.orientation_i.normalized().conjugate() * frame).normalized());
    s.rest_j = Frame((c.orientation_j.normalized().conjugate() * frame).normalized());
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

  /// One intact bond in its present configuration (see the header comment): the loads on its particles;
  /// the state's stored loads are brought up to date. dt plays no part (nothing is accumulated).
  /// CheckFailure = false skips the failure criteria (for benchmarks and purely elastic studies).
  template <bool CheckFailure = true>
  [[nodiscard]] BondForces evaluate(const BondKinematics& kin, state_type& s, double dt) const noexcept {
    return evaluate_one<CheckFailure>(kin, s, dt);
  }

  /// Bonds evaluated together, one per SIMD lane (core/lanes.hpp): evaluate() on each, in fewer cycles.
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

  /// Strain energy U of the header comment (J), from the stored loads: N^2/(2a) + T^2/(2t) and, for each
  /// bending plane, m^T D^-1 m / 2 with m = (M_i, M_j) and D = [[d, e], [e, d]] (d^2 - e^2 > 0).
  [[nodiscard]] double strain_energy(const state_type& s) const noexcept {
    const Coefficients k = unpack(s.k, s.length);
    const double det = k.d * k.d - k.e * k.e;
    const auto plane = [&](double mi, double mj) {
      return (k.d * mi * mi - 2.0 * k.e * mi * mj + k.d * mj * mj) / det;
    };
    return 0.5 * (s.force.x() * s.force.x() / k.a + s.moment_j.x() * s.moment_j.x() / k.t +
                  plane(s.moment_i.y(), s.moment_j.y()) + plane(s.moment_i.z(), s.moment_j.z()));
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
  /// One bond per lane of T: its kinematics and the part of its state the step reads.
  template <class T>
  struct Lanes {
    lanes::Vec<T> xi, xj, vi, vj, wi, wj;
    T qiw, qix, qiy, qiz, qjw, qjx, qjy, qjz;  // the particles' orientations
    T riw, rix, riy, riz, rjw, rjx, rjy, rjz;  // rest_i, rest_j
    T ka, kt, kb, kd, length, radius, tensile, compressive, shear, damping;
  };
  template <class T>
  using Mask = decltype(T{} < T{});
  template <class T>
  struct LaneResult {
    lanes::Vec<T> force, torque_i, torque_j;  // on j, on i, on j (step 3)
    lanes::Vec<T> stored_force, stored_i, stored_j;  // step 4
    Mask<T> tension, compression, shear;      // criteria met (step 5)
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
      const LaneResult<T> r = update<CheckFailure>(l);
      for (std::size_t k = 0; k < width; ++k) {
        store(r, *s[k], k);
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
  [[nodiscard]] static BondForces evaluate_one(const BondKinematics& kin, state_type& s, double /*dt*/) noexcept {
    Lanes<double> l;
    const state_type* state = &s;
    load_all(l, &kin, &state);
    const LaneResult<double> r = update<CheckFailure>(l);
    store(r, s, 0);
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
    l.qiw = one([](K a, S) { return a.orientation_i.w(); });
    l.qix = one([](K a, S) { return a.orientation_i.x(); });
    l.qiy = one([](K a, S) { return a.orientation_i.y(); });
    l.qiz = one([](K a, S) { return a.orientation_i.z(); });
    l.qjw = one([](K a, S) { return a.orientation_j.w(); });
    l.qjx = one([](K a, S) { return a.orientation_j.x(); });
    l.qjy = one([](K a, S) { return a.orientation_j.y(); });
    l.qjz = one([](K a, S) { return a.orientation_j.z(); });
    l.riw = one([](K, S b) { return b.rest_i.w(); });
    l.rix = one([](K, S b) { return b.rest_i.x(); });
    l.riy = one([](K, S b) { return b.rest_i.y(); });
    l.riz = one([](K, S b) { return b.rest_i.z(); });
    l.rjw = one([](K, S b) { return b.rest_j.w(); });
    l.rjx = one([](K, S b) { return b.rest_j.x(); });
    l.rjy = one([](K, S b) { return b.rest_j.y(); });
    l.rjz = one([](K, S b) { return b.rest_j.z(); });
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
  [[gnu::always_inline]] static void store(const LaneResult<T>& r, state_type& s, std::size_t k) noexcept {
    s.force = get(r.stored_force, k);
    s.moment_i = get(r.stored_i, k);
    s.moment_j = get(r.stored_j, k);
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

  /// The second and third columns of the rotation of the unit quaternion (w, x, y, z) product p q.
  template <class T>
  struct Columns {
    lanes::Vec<T> e2, e3;
  };
  template <class T>
  [[nodiscard, gnu::always_inline]] static Columns<T> end_axes(const T& pw, const T& px, const T& py, const T& pz,
                                                               const T& qw, const T& qx, const T& qy,
                                                               const T& qz) noexcept {
    const T w = pw * qw - px * qx - py * qy - pz * qz;
    const T x = pw * qx + px * qw + py * qz - pz * qy;
    const T y = pw * qy - px * qz + py * qw + pz * qx;
    const T z = pw * qz + px * qy - py * qx + pz * qw;
    const T one(1.0), two(2.0);
    return {{two * (x * y - w * z), one - two * (x * x + z * z), two * (y * z + w * x)},
            {two * (x * z + w * y), two * (y * z - w * x), one - two * (x * x + y * y)}};
  }

  /// Steps 1-5 of the header comment on the bonds in l's lanes.
  template <bool CheckFailure, class T>
  [[nodiscard, gnu::always_inline]] static LaneResult<T> update(const Lanes<T>& l) noexcept {
    using V = lanes::Vec<T>;
    const T one(1.0), half(0.5);
    // 1. deformations
    const V d = l.xj - l.xi;
    const T length = lanes::sqrt(dot(d, d));
    const T per_length = one / length;
    const V n = d * per_length;
    const Columns<T> ei = end_axes(l.qiw, l.qix, l.qiy, l.qiz, l.riw, l.rix, l.riy, l.riz);
    const Columns<T> ej = end_axes(l.qjw, l.qjx, l.qjy, l.qjz, l.rjw, l.rjx, l.rjy, l.rjz);
    const T stretch = length - l.length;
    const T twist = half * (dot(ei.e3, ej.e2) - dot(ei.e2, ej.e3));
    const T iy = dot(n, ei.e3), iz = -dot(n, ei.e2), jy = dot(n, ej.e3), jz = -dot(n, ej.e2);
    // 2. generalised loads: K_natural times the deformations (unpack(): c = b L / 2, e = c L - d)
    const T kd = l.kd;
    const T ke = half * l.kb * l.length * l.length - kd;
    T axial = l.ka * stretch;
    T torsion = l.kt * twist;
    T myi = kd * iy + ke * jy, myj = ke * iy + kd * jy;
    T mzi = kd * iz + ke * jz, mzj = ke * iz + kd * jz;
    LaneResult<T> r;
    r.stored_force = V{axial, -(mzi + mzj) * per_length, (myi + myj) * per_length};
    r.stored_i = V{-torsion, myi, mzi};
    r.stored_j = V{torsion, myj, mzj};
    const V w = (cross(ei.e2, ej.e3) - cross(ei.e3, ej.e2)) * half;
    // The optional damping: beta times the same stiffness times the deformations' rates, from
    //   du/dt = n.(v_j - v_i), dn/dt = P (v_j - v_i)/l, d(n.e)/dt = e.(dn/dt + n x omega) for an end axis e
    //   and dtau/dt = (omega_j - omega_i).w.
    const auto damped = l.damping > T(0.0);
    if (lanes::any(damped)) {
      const V dv = l.vj - l.vi;
      const T rate = dot(n, dv);
      const V turn = (dv - n * rate) * per_length;
      const V at_i = turn + cross(n, l.wi);
      const V at_j = turn + cross(n, l.wj);
      const T beta = lanes::select(damped, l.damping, T(0.0));
      const T riy = dot(ei.e3, at_i), riz = -dot(ei.e2, at_i), rjy = dot(ej.e3, at_j), rjz = -dot(ej.e2, at_j);
      axial = axial + beta * (l.ka * rate);
      torsion = torsion + beta * (l.kt * dot(l.wj - l.wi, w));
      myi = myi + beta * (kd * riy + ke * rjy);
      myj = myj + beta * (ke * riy + kd * rjy);
      mzi = mzi + beta * (kd * riz + ke * rjz);
      mzj = mzj + beta * (ke * riz + kd * rjz);
    }
    // 3. the exact gradient of U
    const V g = ei.e3 * myi - ei.e2 * mzi + ej.e3 * myj - ej.e2 * mzj;
    const V lateral = (g - n * dot(n, g)) * per_length;
    r.force = -(n * axial + lateral);
    r.torque_i = cross(ei.e2, n) * mzi - cross(ei.e3, n) * myi + w * torsion;
    r.torque_j = cross(ej.e2, n) * mzj - cross(ej.e3, n) * myj - w * torsion;
    // 5. failure
    if constexpr (CheckFailure) {
      criteria(r.stored_force, r.stored_i, r.stored_j, l.radius, l.tensile, l.compressive, l.shear, r);
    } else {
      r.tension = r.compression = r.shear = Mask<T>(false);
    }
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
