#ifndef BRECCIA_LAB_HOOP_STRESS_HPP
#define BRECCIA_LAB_HOOP_STRESS_HPP

/// The hoop stress a bonded slab carries round an axis (a borehole's), read as the traction on radial
/// cuts: along each cut (a half-line from the axis at angle theta in the slab's plane) the pairs joined
/// across it, intact bonds and touching contacts, by the radius where their centre line crosses, carry
/// sigma_theta(r) = -sum (F . t) / (dr t_s) in a bin of width dr, F the pair's force on its particle on
/// the cut's +t side (t the hoop direction, tension positive), t_s the slab's thickness. (In compression
/// the contacts between unbonded neighbours carry a tenth or more of the load.) Summed over a cut from the wall to the rim, this is the
/// hoop force the cut carries, which equilibrium fixes: for a hole of radius a at pressure p in a slab
/// free outside, the cuts carry p a t_s on average (two cuts along a diameter hold the half-slab against
/// the pressure on its half of the wall, 2 p a t_s). Unlike a ring's mean stress (Love-Weber), each bin is
/// read on the cuts alone, so profiles along chosen directions (Kirsch's sigma_theta at theta = 0 and
/// pi/2) can be read.
///
/// The crossings per cut show where the bonded skeleton is: it begins about a particle radius behind a
/// carved wall (the bonds join centres, which lie at least a radius from it) and ends as far inside the
/// rim, which is what a continuum of the same bonds' stiffness sees as the body's boundaries.

#include "breccia/core/error.hpp"
#include "breccia/core/types.hpp"

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace breccia::lab {

/// sigma_theta(r) in bins [begin + k width, begin + (k + 1) width), averaged over the cuts.
struct HoopProfile {
  double begin = 0.0;  ///< m, from the axis
  double width = 0.0;  ///< m
  std::vector<double> stress;     ///< Pa, tension positive
  std::vector<double> crossings;  ///< bonds and contacts crossing one cut in the bin, the mean over the cuts

  [[nodiscard]] std::size_t size() const noexcept { return stress.size(); }
  [[nodiscard]] double inner(std::size_t k) const noexcept { return begin + static_cast<double>(k) * width; }
  [[nodiscard]] double outer(std::size_t k) const noexcept { return inner(k) + width; }
  /// The hoop force per unit thickness the cuts carry between `from` and `to` (N/m): sum sigma_theta dr
  /// over the bins that lie between them.
  [[nodiscard]] double force_per_thickness(double from, double to) const noexcept {
    double sum = 0.0;
    for (std::size_t k = 0; k < size(); ++k) {
      if (inner(k) >= from - 1e-12 * width && outer(k) <= to + 1e-12 * width) {
        sum += stress[k] * width;
      }
    }
    return sum;
  }
};

/// The hoop profile round the axis (cx, cy) over [begin, end) in `bins` bins, read on the cuts at
/// `angles` (radians from +x), for a slab of thickness `thickness` (m). Any Simulation with bonds; its
/// contacts too where it reports them (contact_loads()).
template <class Sim>
[[nodiscard]] HoopProfile hoop_profile(const Sim& sim, double cx, double cy, double begin, double end, int bins,
                                       std::span<const double> angles, double thickness) {
  require_non_negative("hoop_profile begin", begin);
  if (!(end > begin)) {
    throw InputError("breccia: hoop_profile: end = " + breccia::detail::format_number(end) + " m must exceed begin = " +
                     breccia::detail::format_number(begin) + " m");
  }
  if (bins < 1) {
    throw InputError("breccia: hoop_profile: bins = " + std::to_string(bins) + " must be at least 1");
  }
  if (angles.empty()) {
    throw InputError("breccia: hoop_profile: no cut angles given");
  }
  require_positive("hoop_profile thickness", thickness);
  HoopProfile h;
  h.begin = begin;
  h.width = (end - begin) / bins;
  h.stress.assign(static_cast<std::size_t>(bins), 0.0);
  h.crossings.assign(static_cast<std::size_t>(bins), 0.0);
  const auto x = sim.particles().position();
  const std::vector<std::uint32_t> index_of = sim.particles().index_by_id();
  // every load a pair of particles shares: the intact bonds' and the touching contacts'
  struct Shared {
    std::uint32_t i, j;
    Vec3 force_i, force_j;
  };
  std::vector<Shared> shared;
  const auto bonds = sim.bonds();
  const auto bond_loads = sim.bond_loads();
  for (std::size_t k = 0; k < bonds.size(); ++k) {
    if (bonds[k].intact) {
      shared.push_back({index_of[bonds[k].id_i], index_of[bonds[k].id_j], bond_loads[k].force_i, bond_loads[k].force_j});
    }
  }
  if constexpr (requires { sim.contact_loads(); }) {
    for (const auto& c : sim.contact_loads()) {
      shared.push_back({index_of[c.id_i], index_of[c.id_j], c.loads.force_i, c.loads.force_j});
    }
  }
  const Vec3 axis(cx, cy, 0.0);
  for (const double theta : angles) {
    const Vec3 u(std::cos(theta), std::sin(theta), 0.0), t(-std::sin(theta), std::cos(theta), 0.0);
    for (const Shared& pair : shared) {
      const Vec3 xi = x[pair.i] - axis, xj = x[pair.j] - axis;
      const double si = xi.dot(t), sj = xj.dot(t);
      if ((si > 0.0) == (sj > 0.0)) {
        continue;
      }
      const Vec3 cross = xi + si / (si - sj) * (xj - xi);
      const double along = cross.dot(u);
      if (along <= 0.0) {
        continue;  // the opposite half-line
      }
      const double bin = std::floor((along - begin) / h.width);
      if (bin < 0.0 || bin >= bins) {
        continue;
      }
      const auto b = static_cast<std::size_t>(bin);
      h.stress[b] -= (sj > 0.0 ? pair.force_j : pair.force_i).dot(t);
      h.crossings[b] += 1.0;
    }
  }
  const auto cuts = static_cast<double>(angles.size());
  for (std::size_t b = 0; b < h.size(); ++b) {
    h.stress[b] /= cuts * h.width * thickness;
    h.crossings[b] /= cuts;
  }
  return h;
}

/// Cuts at n angles evenly round the axis (a quarter-step off 0 so that none runs along a lattice line).
[[nodiscard]] inline std::vector<double> cuts_around(int n) {
  if (n < 1) {
    throw InputError("breccia: cuts_around: n = " + std::to_string(n) + " must be at least 1");
  }
  std::vector<double> angles;
  for (int k = 0; k < n; ++k) {
    angles.push_back(2.0 * pi * (k + 0.25) / n);
  }
  return angles;
}

}  // namespace breccia::lab

#endif  // BRECCIA_LAB_HOOP_STRESS_HPP
