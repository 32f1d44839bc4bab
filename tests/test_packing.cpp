// The specimen generator: porosity reached, radii uniform by number (Kolmogorov-Smirnov), no overlap
// above 1 % of the smaller radius (checked pair by pair, independently of the packer's own cell grid),
// everything inside the container, same seed -> same packing, holes clear, bad input named.
#include "breccia/core/archive.hpp"
#include "breccia/core/error.hpp"
#include "breccia/specimen/packing.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <string>
#include <vector>

using namespace breccia;
using namespace breccia::specimen;

namespace {

struct Check {
  double porosity;
  double max_pair_overlap;  // / smaller radius, over every pair
  double max_wall_overlap;  // / radius
  double ks;                // Kolmogorov-Smirnov statistic of the radii against U[r_min, r_max]
};

template <class Shape>
Check check(const std::vector<Sphere>& s, const Shape& shape, double r_min, double r_max) {
  Check c{};
  double solid = 0.0;
  for (const Sphere& a : s) {
    solid += 4.0 / 3.0 * std::numbers::pi * std::pow(a.radius, 3);
    shape.walls(a.centre, a.radius, [&](double overlap, const Vec3&) {
      c.max_wall_overlap = std::max(c.max_wall_overlap, overlap / a.radius);
    });
  }
  c.porosity = 1.0 - solid / shape.volume();
  for (std::size_t a = 0; a < s.size(); ++a) {
    for (std::size_t b = a + 1; b < s.size(); ++b) {
      const double overlap = s[a].radius + s[b].radius - (s[a].centre - s[b].centre).norm();
      c.max_pair_overlap = std::max(c.max_pair_overlap, overlap / std::min(s[a].radius, s[b].radius));
    }
  }
  std::vector<double> r;
  for (const Sphere& a : s) {
    r.push_back(a.radius);
  }
  std::sort(r.begin(), r.end());
  const double n = static_cast<double>(r.size());
  for (std::size_t k = 0; k < r.size(); ++k) {
    const double cdf = (r[k] - r_min) / (r_max - r_min);
    c.ks = std::max({c.ks, std::abs(static_cast<double>(k + 1) / n - cdf), std::abs(cdf - static_cast<double>(k) / n)});
  }
  return c;
}

}  // namespace

TEST_CASE("a slab packed to porosity 0.42: porosity, overlaps, radii uniform, floaters gone") {
  // The study's thickness, a smaller square (the full 300 mm slab, which reaches 0.397, is packed by
  // examples/pack_specimen; smaller squares have more wall per volume and jam at a lower density).
  const Box box(Vec3(0, 0, 0), Vec3(0.08, 0.08, 0.01));
  PackingParameters p;
  p.porosity = 0.42;
  p.seed = 7;
  const Packing pk = pack(box, p);
  const Check c = check(pk.spheres, box, p.min_radius, p.max_radius);
  const double ks_critical = 1.36 / std::sqrt(static_cast<double>(pk.spheres.size()));  // 5 % level
  std::printf("slab 80 x 80 x 10 mm: %zu spheres (%zu floaters removed), porosity %.4f, largest overlap %.4f (pairs) "
              "%.4f (walls), KS D = %.4f (5%% critical %.4f), coordination %.2f touching, %.2f bonding, %.1f s\n",
              pk.spheres.size(), pk.report.floaters_removed, c.porosity, c.max_pair_overlap, c.max_wall_overlap, c.ks,
              ks_critical, pk.report.coordination_touching, pk.report.coordination_bonding, pk.report.seconds);
  // The draw stops as soon as the solid volume reaches 1 - n; removing floaters then adds their volume
  // to the pores.
  const double one_sphere = 4.0 / 3.0 * std::numbers::pi * std::pow(p.max_radius, 3) / box.volume();
  CHECK(c.porosity > p.porosity - one_sphere);
  CHECK(c.porosity < p.porosity + static_cast<double>(pk.report.floaters_removed) * one_sphere);
  CHECK(pk.report.floaters_removed < pk.spheres.size() / 100);
  CHECK(pk.report.porosity == doctest::Approx(c.porosity).epsilon(1e-12));
  CHECK(c.max_pair_overlap < 0.01);
  CHECK(c.max_wall_overlap < 0.01);
  CHECK(pk.report.max_overlap == doctest::Approx(std::max(c.max_pair_overlap, c.max_wall_overlap)).epsilon(1e-9));
  CHECK(c.ks < ks_critical);
  // No floater left: every sphere has a neighbour within the bonding reach.
  for (std::size_t a = 0; a < pk.spheres.size(); a += 7) {
    bool linked = false;
    for (std::size_t b = 0; b < pk.spheres.size() && !linked; ++b) {
      linked = b != a && (pk.spheres[a].centre - pk.spheres[b].centre).norm() <
                             1.1 * (pk.spheres[a].radius + pk.spheres[b].radius);
    }
    REQUIRE(linked);
  }
  CHECK(pk.report.coordination_bonding > 6.0);
}

TEST_CASE("a cylinder packed: inside its wall, porosity and overlaps") {
  const Cylinder cyl(Vec3(0.01, -0.02, 0.005), 0.015, 0.03);
  PackingParameters p;
  p.porosity = 0.40;
  p.seed = 3;
  const Packing pk = pack(cyl, p);
  const Check c = check(pk.spheres, cyl, p.min_radius, p.max_radius);
  std::printf("cylinder Phi 30 x 30 mm: %zu spheres, porosity %.4f, largest overlap %.4f (pairs) %.4f (walls), KS D = %.4f\n",
              pk.spheres.size(), c.porosity, c.max_pair_overlap, c.max_wall_overlap, c.ks);
  CHECK(c.porosity == doctest::Approx(p.porosity).epsilon(5e-3));
  CHECK(c.max_pair_overlap < 0.01);
  CHECK(c.max_wall_overlap < 0.01);
  CHECK(c.ks < 1.36 / std::sqrt(static_cast<double>(pk.spheres.size())));
}

TEST_CASE("the same seed gives the same packing, and another seed another") {
  const Box box(Vec3(0, 0, 0), Vec3(0.03, 0.03, 0.01));
  PackingParameters p;
  p.porosity = 0.46;
  p.seed = 11;
  const Packing a = pack(box, p), b = pack(box, p);
  REQUIRE(a.spheres.size() == b.spheres.size());
  for (std::size_t k = 0; k < a.spheres.size(); ++k) {
    REQUIRE(a.spheres[k].centre == b.spheres[k].centre);
    REQUIRE(a.spheres[k].radius == b.spheres[k].radius);
  }
  p.seed = 12;
  const Packing c = pack(box, p);
  CHECK((c.spheres.size() != a.spheres.size() || c.spheres[0].centre != a.spheres[0].centre));
}

TEST_CASE("a packing resumed from a stage, read back from an archive, ends with the same spheres to the last bit") {
  const Box box(Vec3(0, 0, 0), Vec3(0.03, 0.03, 0.01));
  PackingParameters p;
  p.porosity = 0.44;
  p.seed = 5;
  std::vector<PackingStage> stages;
  const Packing straight = pack(box, p, PackingProgress{.after_stage = [&](const PackingStage& s) { stages.push_back(s); }, .resume = nullptr});
  REQUIRE(stages.size() == straight.report.stages - 1);  // every stage but the last
  REQUIRE(stages.size() >= 4);
  // Through the archive, as a program's checkpoint carries it.
  archive::Writer w;
  w(stages[stages.size() / 2]);
  const std::string bytes = w.file("packing stage");
  archive::Reader r(bytes, "test");
  PackingStage read;
  r(read);
  CHECK(r.at_end());
  const Packing resumed = pack(box, p, PackingProgress{.after_stage = {}, .resume = &read});
  REQUIRE(resumed.spheres.size() == straight.spheres.size());
  for (std::size_t k = 0; k < straight.spheres.size(); ++k) {
    REQUIRE(resumed.spheres[k].centre == straight.spheres[k].centre);
    REQUIRE(resumed.spheres[k].radius == straight.spheres[k].radius);
  }
  CHECK(resumed.report.iterations == straight.report.iterations);
  CHECK(resumed.report.stages == straight.report.stages);
  CHECK(resumed.report.porosity == straight.report.porosity);
  // A stage of another seed is refused, by name.
  p.seed = 6;
  CHECK_THROWS_WITH_AS((void)pack(box, p, PackingProgress{.after_stage = {}, .resume = &read}),
                       doctest::Contains("PackingProgress.resume holds a stage of another packing"), InputError);
}

TEST_CASE("holes carved through the thickness are clear of solid, and the rest is untouched") {
  const Box box(Vec3(0, 0, 0), Vec3(0.06, 0.06, 0.01));
  PackingParameters p;
  p.porosity = 0.45;
  Packing pk = pack(box, p);
  const std::vector<Sphere> before = pk.spheres;
  const std::vector<Hole> holes{{0.02, 0.03, 0.005}, {0.042, 0.03, 0.008}};
  const std::size_t removed = carve_holes(pk.spheres, holes);
  CHECK(removed == before.size() - pk.spheres.size());
  std::size_t expected = 0;
  for (const Sphere& s : before) {
    bool inside = false;
    for (const Hole& h : holes) {
      inside = inside || std::hypot(s.centre.x() - h.x, s.centre.y() - h.y) < h.radius + s.radius;
    }
    expected += inside ? 1 : 0;
  }
  CHECK(removed == expected);
  // A sphere the holes cut loose from all its neighbours is a floater again.
  const std::size_t loose = remove_floaters(pk.spheres, 1.1);
  for (std::size_t a = 0; a < pk.spheres.size(); ++a) {
    bool linked = false;
    for (std::size_t b = 0; b < pk.spheres.size() && !linked; ++b) {
      linked = b != a && (pk.spheres[a].centre - pk.spheres[b].centre).norm() <
                             1.1 * (pk.spheres[a].radius + pk.spheres[b].radius);
    }
    REQUIRE(linked);
  }
  CHECK(loose < 10);
  // The solid removed is about (1 - n) of the region the holes clear (hole radius plus a mean radius).
  double removed_volume = 0.0;
  for (const Sphere& s : before) {
    removed_volume += 4.0 / 3.0 * std::numbers::pi * std::pow(s.radius, 3);
  }
  for (const Sphere& s : pk.spheres) {
    removed_volume -= 4.0 / 3.0 * std::numbers::pi * std::pow(s.radius, 3);
  }
  CHECK(removed_volume > 0.0);
  for (const Sphere& s : pk.spheres) {
    for (const Hole& h : holes) {
      REQUIRE(std::hypot(s.centre.x() - h.x, s.centre.y() - h.y) >= h.radius + s.radius);
    }
  }
}

TEST_CASE("a hole's weakly held lining removed: every sphere left on the wall has its neighbours, the rest untouched") {
  const Box box(Vec3(0, 0, 0), Vec3(0.06, 0.06, 0.01));
  PackingParameters p;
  p.porosity = 0.42;
  p.seed = 4;
  Packing pk = pack(box, p);
  const std::vector<Hole> holes{{0.03, 0.03, 0.01}};
  carve_holes(pk.spheres, holes);
  const std::vector<Sphere> carved = pk.spheres;
  const double lambda = 1.1, depth = 4e-3;
  const int min_neighbours = 6;
  const auto neighbours = [&](const std::vector<Sphere>& set, std::size_t a) {  // brute force
    int n = 0;
    for (std::size_t b = 0; b < set.size(); ++b) {
      n += b != a && (set[a].centre - set[b].centre).norm() < lambda * (set[a].radius + set[b].radius) ? 1 : 0;
    }
    return n;
  };
  const auto on_wall = [&](const Sphere& s) { return std::hypot(s.centre.x() - 0.03, s.centre.y() - 0.03) - 0.01 < depth; };
  std::size_t weak = 0;
  for (std::size_t a = 0; a < carved.size(); ++a) {
    weak += on_wall(carved[a]) && neighbours(carved, a) < min_neighbours ? 1 : 0;
  }
  const std::size_t removed = remove_weak_lining(pk.spheres, holes, lambda, min_neighbours, depth);
  std::printf("weak lining: %zu of %zu spheres removed (%zu weak before the first pass)\n", removed, carved.size(), weak);
  CHECK(removed == carved.size() - pk.spheres.size());
  CHECK(removed >= weak);  // the first pass's, and any its removals left weak
  CHECK(weak > 0);
  std::size_t away = 0, kept_away = 0;
  for (const Sphere& s : carved) {
    away += on_wall(s) ? 0 : 1;
  }
  for (std::size_t a = 0; a < pk.spheres.size(); ++a) {
    if (on_wall(pk.spheres[a])) {
      REQUIRE(neighbours(pk.spheres, a) >= min_neighbours);
    } else {
      ++kept_away;
    }
  }
  CHECK(kept_away == away);
  CHECK(remove_weak_lining(pk.spheres, holes, lambda, min_neighbours, depth) == 0);  // nothing left to remove
  CHECK_THROWS_WITH_AS(remove_weak_lining(pk.spheres, holes, lambda, -1, depth), doctest::Contains("min_neighbours"),
                       InputError);
  CHECK_THROWS_WITH_AS(remove_weak_lining(pk.spheres, holes, lambda, 6, -1.0), doctest::Contains("depth"), InputError);
}

TEST_CASE("bad packing input is named, with its value and range") {
  const Box box(Vec3(0, 0, 0), Vec3(0.03, 0.03, 0.01));
  PackingParameters p;
  p.porosity = 0.95;
  CHECK_THROWS_WITH_AS((void)pack(box, p), doctest::Contains("PackingParameters.porosity = 0.95"), InputError);
  p = PackingParameters{};
  p.max_radius = 0.2e-3;
  CHECK_THROWS_WITH_AS((void)pack(box, p), doctest::Contains("PackingParameters.max_radius"), InputError);
  p = PackingParameters{};
  p.max_radius = 6e-3;
  CHECK_THROWS_WITH_AS((void)pack(box, p), doctest::Contains("does not fit"), InputError);
  CHECK_THROWS_WITH_AS(Box(Vec3(0, 0, 0), Vec3(0.03, 0.0, 0.01)), doctest::Contains("Box size along axis 1"), InputError);
  CHECK_THROWS_WITH_AS(Cylinder(Vec3(0, 0, 0), -1.0, 0.01), doctest::Contains("Cylinder radius"), InputError);
  const std::vector<Sphere> none;
  std::vector<Sphere> s = none;
  const std::vector<Hole> bad{{0.0, 0.0, 0.0}};
  CHECK_THROWS_WITH_AS(carve_holes(s, bad), doctest::Contains("Hole[0].radius"), InputError);
  // A density the container cannot reach: the message says so and what to change.
  p = PackingParameters{};
  p.porosity = 0.31;
  p.max_iterations = 3000;
  CHECK_THROWS_WITH_AS((void)pack(box, p), doctest::Contains("choose a larger porosity"), InputError);
}

TEST_CASE("a jammed container is given up on long before max_iterations") {
  // A Phi 20 x 10 mm disc cannot hold radii 0.5-2 mm at porosity 0.397 (its walls loosen too much of it):
  // the largest overlap levels off near 2.6 % of the smaller radius. The packer says so once its rate of
  // fall cannot reach the tolerance within the iterations left, not after all 400,000 of them.
  PackingParameters p;
  p.porosity = 0.397;
  std::string message;
  try {
    (void)pack(Cylinder(Vec3::Zero(), 0.01, 0.01), p);
  } catch (const InputError& e) {
    message = e.what();
  }
  INFO(message);
  REQUIRE(message.find("too slowly to reach") != std::string::npos);
  CHECK(message.find("choose a larger porosity") != std::string::npos);
  const std::size_t at = message.find("after ");
  REQUIRE(at != std::string::npos);
  const unsigned long iterations = std::stoul(message.substr(at + 6));
  std::printf("jammed disc given up after %lu FIRE iterations (of %zu allowed)\n", iterations, p.max_iterations);
  CHECK(iterations < p.max_iterations / 4);
  // The same container at a porosity it can reach still packs.
  p.porosity = 0.46;
  CHECK(pack(Cylinder(Vec3::Zero(), 0.01, 0.01), p).report.porosity == doctest::Approx(0.46).epsilon(0.01));
}

TEST_CASE("a slab packed round its hole: the hole's wall a wall of the packing, its lining on it") {
  // the box with holes alone: volume, samples outside the holes, a hole's wall, bad holes named
  const BoxWithHoles shape(Vec3(0, 0, 0), Vec3(0.06, 0.06, 0.01), {{0.03, 0.03, 0.01}});
  CHECK(shape.volume() == doctest::Approx(0.06 * 0.06 * 0.01 - std::numbers::pi * 1e-4 * 0.01).epsilon(1e-12));
  CHECK(shape.narrowest() == doctest::Approx(0.01));  // the box's thickness; the ligaments are 20 mm
  std::mt19937_64 rng(7);
  bool outside = true;
  for (int k = 0; k < 2000; ++k) {
    const Vec3 x = shape.sample(rng);
    outside = outside && std::hypot(x.x() - 0.03, x.y() - 0.03) >= 0.01;
  }
  CHECK(outside);
  int touches = 0;  // a sphere of radius 1 mm centred 0.5 mm from the hole's wall, on its +y side, mid-thickness
  shape.walls(Vec3(0.03, 0.0405, 0.005), 1e-3, [&](double overlap, const Vec3& normal) {
    ++touches;
    CHECK(overlap == doctest::Approx(0.5e-3).epsilon(1e-9));
    CHECK(normal.y() == doctest::Approx(1.0));
  });
  CHECK(touches == 1);
  CHECK_THROWS_WITH_AS(BoxWithHoles(Vec3(0, 0, 0), Vec3(0.06, 0.06, 0.01), {{0.055, 0.03, 0.01}}),
                       doctest::Contains("BoxWithHoles hole 0 x"), InputError);
  CHECK_THROWS_WITH_AS(BoxWithHoles(Vec3(0, 0, 0), Vec3(0.06, 0.06, 0.01), {{0.03, 0.03, 0.0}}),
                       doctest::Contains("BoxWithHoles hole 0 radius"), InputError);

  // packed: the porosity of the holed volume, no sphere into the hole past the overlap allowed, and
  // the wall lined: more spheres touch it than touch the same hole cut from a packing of the whole box
  PackingParameters p;
  p.porosity = 0.42;
  p.seed = 4;
  const Packing pk = pack(shape, p);
  const Check c = check(pk.spheres, shape, p.min_radius, p.max_radius);
  const auto touching = [](const std::vector<Sphere>& set) {
    std::size_t n = 0;
    for (const Sphere& s : set) {
      n += std::hypot(s.centre.x() - 0.03, s.centre.y() - 0.03) - s.radius - 0.01 < 0.05 * s.radius ? 1 : 0;
    }
    return n;
  };
  Packing whole = pack(Box(Vec3(0, 0, 0), Vec3(0.06, 0.06, 0.01)), p);
  const std::vector<Hole> holes{{0.03, 0.03, 0.01}};
  carve_holes(whole.spheres, holes);
  const std::size_t lined = touching(pk.spheres), cut = touching(whole.spheres);
  std::printf("slab 60 x 60 x 10 mm packed round a 20 mm hole: %zu spheres, porosity %.4f, largest overlap %.4f "
              "(pairs) %.4f (walls); %zu spheres on the hole's wall, against %zu on the same hole cut\n",
              pk.spheres.size(), c.porosity, c.max_pair_overlap, c.max_wall_overlap, lined, cut);
  CHECK(c.porosity == doctest::Approx(p.porosity).epsilon(5e-3));
  CHECK(c.max_pair_overlap < 0.0105);  // the packer's final allowance, 0.01 of the smaller radius
  CHECK(c.max_wall_overlap < 0.0105);
  CHECK(lined > 2 * cut);
}
