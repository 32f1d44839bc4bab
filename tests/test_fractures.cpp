// Main fractures from broken bonds (lab/fractures.hpp) and the boreholes of the fluid grid
// (lab/fracturing.hpp), on synthetic cracks whose count, directions and lengths are known.
#include "breccia/lab/fractures.hpp"
#include "breccia/lab/fracturing.hpp"

#include "approx.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <numeric>
#include <utility>
#include <vector>

using namespace breccia;

namespace {

constexpr double deg = pi / 180.0;

/// Points every `step` along a ray from (x, y) at azimuth a, from distance r0 to r1.
void ray(std::vector<Vec3>& out, double x, double y, double a, double r0, double r1, double step = 1.5e-3) {
  for (double r = r0; r <= r1 + 1e-12; r += step) {
    out.emplace_back(x + r * std::cos(a), y + r * std::sin(a), 5e-3);
  }
}

}  // namespace

TEST_CASE("fractures: a straight fracture through a hole along sigma1 is two, each along sigma1") {
  const std::vector<specimen::Hole> holes{{0.0, 0.0, 10e-3}};
  std::vector<Vec3> points;
  ray(points, 0, 0, 90 * deg, 10.5e-3, 60e-3);
  ray(points, 0, 0, -90 * deg, 10.5e-3, 45e-3);
  const lab::FractureReport r = lab::find_fractures(points, holes, 90 * deg);
  REQUIRE(r.fractures.size() == 2);
  CHECK(r.attached.size() == points.size());
  // by decreasing length: the upper wing first
  CHECK(r.fractures[0].length == testing::Relative(60e-3 - 10e-3).epsilon(0.02));
  CHECK(r.fractures[1].length == testing::Relative(45e-3 - 10e-3).epsilon(0.03));
  CHECK(r.fractures[0].azimuth == doctest::Approx(90 * deg).epsilon(1e-9));
  CHECK(r.fractures[1].azimuth == doctest::Approx(-90 * deg).epsilon(1e-9));
  CHECK(r.fractures[0].angle_to_sigma1 == doctest::Approx(0.0).epsilon(1e-9));
  CHECK(r.fractures[1].angle_to_sigma1 == doctest::Approx(0.0).epsilon(1e-9));
  CHECK(r.longest() == 0);
}

TEST_CASE("fractures: four radiating fractures, their angles to sigma1 folded into [0, 90] degrees") {
  const std::vector<specimen::Hole> holes{{5e-3, -3e-3, 10e-3}};
  std::vector<Vec3> points;
  const std::vector<double> azimuths{20 * deg, 110 * deg, -150 * deg, -60 * deg};
  const std::vector<double> expected{70, 20, 60, 30};  // to sigma1 at 90 degrees
  for (std::size_t k = 0; k < azimuths.size(); ++k) {
    ray(points, 5e-3, -3e-3, azimuths[k], 10.2e-3, (40.0 - 5.0 * static_cast<double>(k)) * 1e-3);
  }
  // a short crack (5 mm) and a crack far from the hole: neither is a main fracture
  ray(points, 5e-3, -3e-3, 200 * deg - 180 * deg + 135 * deg, 10.2e-3, 15e-3);
  ray(points, 80e-3, 80e-3, 0.0, 0.0, 20e-3);
  const lab::FractureReport r = lab::find_fractures(points, holes, 90 * deg);
  REQUIRE(r.fractures.size() == 4);
  for (std::size_t k = 0; k < 4; ++k) {
    CAPTURE(k);
    CHECK(r.fractures[k].azimuth == doctest::Approx(azimuths[k]).epsilon(1e-9));
    CHECK(r.fractures[k].angle_to_sigma1 / deg == doctest::Approx(expected[k]).epsilon(1e-9));
  }
  // the far crack is not attached: 14 points of the 20 mm ray at 1.5 mm
  const std::size_t far = 14;
  CHECK(r.attached.size() == points.size() - far);
}

TEST_CASE("fractures: a crack between two holes is split at the midline, and both holes own a branch") {
  const std::vector<specimen::Hole> holes{{-20e-3, 0.0, 10e-3}, {20e-3, 0.0, 10e-3}};
  std::vector<Vec3> points;
  ray(points, -20e-3, 0.0, 0.0, 10.5e-3, 29.5e-3);  // from wall to wall along the line of the holes
  ray(points, 20e-3, 0.0, 90 * deg, 10.5e-3, 50e-3);  // and one wing up from the right hole
  const lab::FractureReport r = lab::find_fractures(points, holes, 90 * deg);
  // the 19 mm bridge, split at the midline, gives each hole a branch whose farthest bond lies 9.5 (left)
  // and 9 mm (right) from its wall: short of the 10 mm a main fracture needs ...
  std::size_t from_left = 0, from_right = 0;
  for (const lab::Fracture& f : r.fractures) {
    (f.hole == 0 ? from_left : from_right) += 1;
  }
  // ... so only the upward wing counts
  CHECK(from_left == 0);
  REQUIRE(from_right == 1);
  CHECK(r.fractures[0].angle_to_sigma1 == doctest::Approx(0.0).epsilon(1e-9));
  // with a shorter minimum both bridge branches count, pointing at each other
  lab::FractureParameters p;
  p.min_length = 8e-3;
  const lab::FractureReport s = lab::find_fractures(points, holes, 90 * deg, p);
  REQUIRE(s.fractures.size() == 3);
  CHECK(s.fractures[0].hole == 0);
  CHECK(s.fractures[0].azimuth == doctest::Approx(0.0).epsilon(1e-9));
  CHECK(s.fractures[0].angle_to_sigma1 / deg == doctest::Approx(90.0).epsilon(1e-9));
  CHECK(s.fractures[1].azimuth == doctest::Approx(90 * deg).epsilon(1e-9));  // the right hole's, longest first
  CHECK(s.fractures[2].length == doctest::Approx(9e-3).epsilon(1e-6));
  CHECK(std::abs(s.fractures[2].azimuth) == doctest::Approx(pi).epsilon(1e-9));  // pointing left
}

TEST_CASE("fractures: bad parameters are named") {
  const std::vector<specimen::Hole> holes{{0.0, 0.0, 10e-3}};
  lab::FractureParameters p;
  p.link = 0.0;
  CHECK_THROWS_WITH_AS((void)lab::find_fractures({}, holes, 0.0, p), doctest::Contains("FractureParameters.link"), InputError);
}

TEST_CASE("boreholes: a hole's cells carry the fractions of its section, which add up to one") {
  fluid::GridParameters g;
  g.lower = Vec3(-0.05, -0.05, 0.0);
  g.upper = Vec3(0.05, 0.05, 0.01);
  g.cells = {15, 15, 1};  // 6.67 mm cells
  fluid::Grid grid(g);
  // a hole of radius 10 mm centred on a cell corner: four cells hold equal shares, by symmetry
  const double h = 0.1 / 15;
  const specimen::Hole hole{-0.05 + 7 * h, -0.05 + 7 * h, 10e-3};
  const lab::BoreholeCells b = lab::borehole_cells(grid, hole);
  CHECK(std::accumulate(b.fractions.begin(), b.fractions.end(), 0.0) == doctest::Approx(1.0).epsilon(1e-12));
  // the cells touching the corner hold the square h x h of the circle: h^2 / (pi r^2) each
  double corner = 0.0;
  for (std::size_t k = 0; k < b.cells.size(); ++k) {
    const Vec3 c = grid.centre(b.cells[k]);
    if (std::abs(std::abs(c.x() - hole.x) - 0.5 * h) < 1e-9 && std::abs(std::abs(c.y() - hole.y) - 0.5 * h) < 1e-9) {
      CHECK(b.fractions[k] == testing::Relative(h * h / (pi * 1e-4)).epsilon(0.01));
      corner += b.fractions[k];
    }
  }
  CHECK(corner == testing::Relative(4 * h * h / (pi * 1e-4)).epsilon(0.01));
  // the inlet then feeds v pi d t, split by those fractions
  const std::vector<lab::BoreholeCells> bs{b};
  const std::vector<specimen::Hole> hs{hole};
  lab::inject_into_boreholes(grid, bs, hs, 33.0, 0.0);
  CHECK(grid.inlet_cells().size() == b.cells.size());
  CHECK_THROWS_WITH_AS((void)lab::borehole_cells(grid, specimen::Hole{0.045, 0.0, 10e-3}),
                       doctest::Contains("reaches outside the fluid grid"), InputError);
}

TEST_CASE("Hubbert-Willis: 3 sigma3 - sigma1 + T") {
  CHECK(lab::hubbert_willis(4e6, 2e6, 5.12e6) == doctest::Approx(7.12e6));
  CHECK(lab::hubbert_willis(20e6, 4e6, 18.54e6) == doctest::Approx(10.54e6));
}

TEST_CASE("the average-stress breakdown: Kirsch and Lame averaged over d from the wall, Hubbert-Willis at d = 0") {
  // the hoop stress on sigma1's axis at r, with the borehole pressure p (compression positive)
  const auto hoop = [](double s1, double s3, double p, double a, double r) {
    const double q = a * a / (r * r);
    return 0.5 * (s1 + s3) * (1.0 + q) - 0.5 * (s1 - s3) * (1.0 + 3.0 * q * q) - p * q;
  };
  const double a = 10e-3, d = 2.5e-3, s1 = 20e6, s3 = 4e6, t = 52e6;
  const double p = lab::average_stress_breakdown(s1, s3, t, a, d);
  // Simpson's rule over [a, a + d]: the mean hoop stress at that pressure is -T
  const int n = 2000;
  double sum = 0.0;
  for (int i = 0; i <= n; ++i) {
    const double w = i == 0 || i == n ? 1.0 : (i % 2 == 1 ? 4.0 : 2.0);
    sum += w * hoop(s1, s3, p, a, a + d * i / n);
  }
  const double mean = sum / (3.0 * n);
  std::printf("average-stress breakdown, a 10 mm, d 2.5 mm, sigma 20 / 4 MPa, T 52 MPa: %.3f MPa (Hubbert-Willis "
              "%.3f); the mean hoop stress over d at it %.6f MPa (-T)\n",
              p / 1e6, lab::hubbert_willis(s1, s3, t) / 1e6, mean / 1e6);
  CHECK(mean == testing::Relative(-t).epsilon(1e-9));
  CHECK(lab::average_stress_breakdown(s1, s3, t, a, 0.0) == doctest::Approx(lab::hubbert_willis(s1, s3, t)));
  CHECK(lab::average_stress_breakdown(s1, s3, t, a, 1e-9 * a) == testing::Relative(lab::hubbert_willis(s1, s3, t)).epsilon(1e-6));
  // a larger d averages further from the wall, where the hoop tension has fallen: a higher breakdown
  CHECK(lab::average_stress_breakdown(0.0, 0.0, t, a, d) == testing::Relative(t * (a + d) / a).epsilon(1e-12));
  CHECK_THROWS_WITH_AS((void)lab::average_stress_breakdown(s1, s3, t, -a, d),
                       doctest::Contains("average_stress_breakdown radius = -0.01"), InputError);
  CHECK_THROWS_WITH_AS((void)lab::average_stress_breakdown(s1, s3, t, a, -d),
                       doctest::Contains("average_stress_breakdown distance = -0.0025"), InputError);
}

namespace {

struct Break {  // the three fields first_breaks reads of a Simulation's BondBreak
  double time;
  Vec3 midpoint;
  std::uint8_t mode;
};

/// A break at distance `depth` behind the wall of a hole (x, y, radius a), at azimuth `az`.
Break at(double time, double x, double y, double a, double az, double depth, std::uint8_t mode = 1) {
  return {time, Vec3(x + (a + depth) * std::cos(az), y + (a + depth) * std::sin(az), 5e-3), mode};
}

}  // namespace

TEST_CASE("first breaks: their axis on doubled angles, R = cos 2 delta, depths behind the wall, modes") {
  const std::vector<specimen::Hole> holes{{0.0, 0.0, 10e-3}, {60e-3, 0.0, 10e-3}};
  const double axis = 60 * deg, delta = 20 * deg;
  std::vector<Break> b;
  // ten breaks at the first hole: five each side of the axis by delta, on both wings (60 and -120 deg)
  for (int k = 0; k < 10; ++k) {
    const double az = axis + (k % 2 == 0 ? delta : -delta) + (k % 4 < 2 ? 0.0 : pi);
    b.push_back(at(1e-3 + 1e-5 * k, 0.0, 0.0, 10e-3, az, 1e-3 + 0.5e-3 * k, k < 7 ? 1 : 3));
  }
  // left out: one before `since`, one 15 mm behind the wall, one after the first ten (by time, though listed first)
  b.insert(b.begin(), at(5e-3, 0.0, 0.0, 10e-3, 0.0, 1e-3));
  b.push_back(at(0.5e-3, 0.0, 0.0, 10e-3, 0.0, 1e-3));
  b.push_back(at(1.02e-3, 0.0, 0.0, 10e-3, 0.0, 15e-3));
  const lab::FirstBreaks r = lab::first_breaks(b, holes, 0.9e-3);
  CHECK(r.count == 10);
  CHECK(r.hole == 0);
  CHECK(r.first_time == doctest::Approx(1e-3));
  CHECK(r.last_time == doctest::Approx(1.09e-3));
  CHECK(r.axis == doctest::Approx(axis).epsilon(1e-12));
  CHECK(r.concentration == doctest::Approx(std::cos(2 * delta)).epsilon(1e-12));
  CHECK(r.depth_min == doctest::Approx(1e-3));
  CHECK(r.depth_max == doctest::Approx(5.5e-3));
  CHECK(r.depth_mean == doctest::Approx(3.25e-3));
  REQUIRE(r.modes.size() == 2);
  CHECK(r.modes[0] == std::pair<std::uint8_t, std::size_t>{1, 7});
  CHECK(r.modes[1] == std::pair<std::uint8_t, std::size_t>{3, 3});

  // spread evenly round the wall: no axis (R = 0); each break goes with its nearest hole
  std::vector<Break> round;
  for (int k = 0; k < 8; ++k) {
    round.push_back(at(1e-3 + 1e-6 * k, 60e-3, 0.0, 10e-3, k * 22.5 * deg, 2e-3));
  }
  const lab::FirstBreaks e = lab::first_breaks(round, holes, 0.0, 8);
  CHECK(e.count == 8);
  CHECK(e.hole == 1);
  CHECK(e.concentration < 1e-12);
  CHECK(e.depth_mean == doctest::Approx(2e-3));
  // an axis near -90 degrees is reported at +90: (-pi/2, pi/2]
  const std::vector<Break> down{at(1e-3, 0.0, 0.0, 10e-3, -90 * deg, 1e-3)};
  CHECK(lab::first_breaks(down, holes, 0.0).axis == doctest::Approx(pi / 2));
  // fewer than asked: all of them; none: count 0
  CHECK(lab::first_breaks(down, holes, 0.0, 5).count == 1);
  CHECK(lab::first_breaks(down, holes, 2e-3).count == 0);
}

TEST_CASE("first breaks: bad input is named") {
  const std::vector<specimen::Hole> holes{{0.0, 0.0, 10e-3}};
  const std::vector<Break> none;
  CHECK_THROWS_WITH_AS((void)lab::first_breaks(none, {}, 0.0), doctest::Contains("holes"), InputError);
  CHECK_THROWS_WITH_AS((void)lab::first_breaks(none, holes, 0.0, 0), doctest::Contains("count = 0"), InputError);
  CHECK_THROWS_WITH_AS((void)lab::first_breaks(none, holes, 0.0, 10, 0.0), doctest::Contains("reach = 0"), InputError);
  CHECK_THROWS_WITH_AS((void)lab::first_breaks(none, holes, std::nan(""), 10), doctest::Contains("since"), InputError);
}
