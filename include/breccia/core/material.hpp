#ifndef BRECCIA_CORE_MATERIAL_HPP
#define BRECCIA_CORE_MATERIAL_HPP

/// Materials and the interaction coefficients between pairs of them.
///
/// A Material holds the bulk elastic properties (E, nu, rho) and default surface coefficients
/// (restitution, sliding and rolling friction). As in EDEM, the surface coefficients really belong to a
/// pair of materials: set them with MaterialTable::set_interaction. A pair that was never set uses the
/// arithmetic mean of the two materials' defaults (which is the material's own value for like pairs).

#include "breccia/core/error.hpp"
#include "breccia/core/types.hpp"

#include <cstddef>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace breccia {

/// Surface coefficients of a pair of materials.
struct Interaction {
  double restitution = 0.5;       ///< coefficient of restitution e, in (0, 1]
  double sliding_friction = 0.5;  ///< Coulomb coefficient mu_s, >= 0
  double rolling_friction = 0.0;  ///< rolling friction coefficient mu_r (dimensionless, type A), >= 0

  template <class Archive, class Self>
  static void fields(Archive& a, Self& s) {
    a(s.restitution, s.sliding_friction, s.rolling_friction);
  }
};

/// Bulk and surface properties of one material.
struct Material {
  std::string name = "material";
  double youngs_modulus = 0.0;  ///< E, Pa, > 0
  double poisson_ratio = 0.25;  ///< nu, in (-1, 0.5)
  double density = 0.0;         ///< rho, kg/m^3, > 0
  double restitution = 0.5;     ///< default e for pairs with this material
  double sliding_friction = 0.5;
  double rolling_friction = 0.0;

  [[nodiscard]] double shear_modulus() const noexcept { return youngs_modulus / (2.0 * (1.0 + poisson_ratio)); }
  [[nodiscard]] Interaction interaction() const noexcept { return {restitution, sliding_friction, rolling_friction}; }

  template <class Archive, class Self>
  static void fields(Archive& a, Self& s) {
    a(s.name, s.youngs_modulus, s.poisson_ratio, s.density, s.restitution, s.sliding_friction, s.rolling_friction);
  }
};

/// Throws InputError unless every coefficient lies in its physical range. prefix names the owner in the message.
inline void validate(const Interaction& interaction, const std::string& prefix) {
  require_in_range(prefix + ".restitution", interaction.restitution, 0.0, 1.0, false, true);
  require_non_negative(prefix + ".sliding_friction", interaction.sliding_friction);
  require_non_negative(prefix + ".rolling_friction", interaction.rolling_friction);
}

inline void validate(const Material& material, const std::string& prefix) {
  require_positive(prefix + ".youngs_modulus", material.youngs_modulus);
  require_in_range(prefix + ".poisson_ratio", material.poisson_ratio, -1.0, 0.5, false, false);
  require_positive(prefix + ".density", material.density);
  validate(material.interaction(), prefix);
}

/// The materials of one simulation, with the coefficients of every pair.
class MaterialTable {
 public:
  MaterialTable() = default;

  /// Adds a material and returns its index. Throws InputError if a property is out of range.
  MaterialIndex add(Material material) {
    validate(material, "Material '" + material.name + "' (index " + std::to_string(materials_.size()) + ")");
    materials_.push_back(std::move(material));
    const std::size_t n = materials_.size();
    std::vector<std::optional<Interaction>> grown(n * n);
    for (std::size_t a = 0; a + 1 < n; ++a) {
      for (std::size_t b = 0; b + 1 < n; ++b) {
        grown[a * n + b] = explicit_[a * (n - 1) + b];
      }
    }
    explicit_ = std::move(grown);
    return static_cast<MaterialIndex>(n - 1);
  }

  /// Sets the surface coefficients of the pair (a, b), symmetric in a and b.
  void set_interaction(MaterialIndex a, MaterialIndex b, const Interaction& interaction) {
    check_index("set_interaction: first material", a);
    check_index("set_interaction: second material", b);
    validate(interaction, "Interaction(" + materials_[a].name + ", " + materials_[b].name + ")");
    explicit_[a * size() + b] = interaction;
    explicit_[b * size() + a] = interaction;
  }

  /// The coefficients of the pair (a, b): the ones set explicitly, else the mean of the two defaults.
  [[nodiscard]] Interaction interaction(MaterialIndex a, MaterialIndex b) const {
    check_index("interaction: first material", a);
    check_index("interaction: second material", b);
    if (const auto& set = explicit_[a * size() + b]) {
      return *set;
    }
    const Material& ma = materials_[a];
    const Material& mb = materials_[b];
    return {0.5 * (ma.restitution + mb.restitution), 0.5 * (ma.sliding_friction + mb.sliding_friction),
            0.5 * (ma.rolling_friction + mb.rolling_friction)};
  }

  [[nodiscard]] const Material& operator[](MaterialIndex index) const {
    check_index("material", index);
    return materials_[index];
  }
  [[nodiscard]] std::size_t size() const noexcept { return materials_.size(); }
  [[nodiscard]] bool empty() const noexcept { return materials_.empty(); }

  /// Throws InputError unless index names a material of this table.
  void check_index(const std::string& what, MaterialIndex index) const {
    if (index >= materials_.size()) {
      throw InputError("breccia: " + what + " index = " + std::to_string(index) +
                       " is outside the allowed range [0, " + std::to_string(materials_.size()) +
                       ") of materials defined");
    }
  }

 private:
  std::vector<Material> materials_;
  std::vector<std::optional<Interaction>> explicit_;
};

/// Effective Young's modulus of a Hertz contact: 1/E* = (1 - nu_a^2)/E_a + (1 - nu_b^2)/E_b (Hertz 1882;
/// the study's eq. 23).
[[nodiscard]] inline double effective_youngs_modulus(const Material& a, const Material& b) noexcept {
  return 1.0 / ((1.0 - a.poisson_ratio * a.poisson_ratio) / a.youngs_modulus +
                (1.0 - b.poisson_ratio * b.poisson_ratio) / b.youngs_modulus);
}

/// Effective shear modulus of a Mindlin contact: 1/G* = (2 - nu_a)/G_a + (2 - nu_b)/G_b (Mindlin 1949;
/// the study's eq. 32 prints (1 - nu^2)/G, a misprint: see DESIGN.md sec. 1).
[[nodiscard]] inline double effective_shear_modulus(const Material& a, const Material& b) noexcept {
  return 1.0 / ((2.0 - a.poisson_ratio) / a.shear_modulus() + (2.0 - b.poisson_ratio) / b.shear_modulus());
}

}  // namespace breccia

#endif  // BRECCIA_CORE_MATERIAL_HPP
