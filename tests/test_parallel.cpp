// Deterministic parallelism: a bonded specimen pulled apart for 1,000 steps, with bonds breaking and
// broken pairs turning into contacts, and an unbonded granular box settling under gravity onto its
// walls, each end in the same state to the last bit on one thread and on two.
#include "breccia/breccia.hpp"
#include "breccia/lab/rock.hpp"
#include "breccia/specimen/packing.hpp"
#include "support/packing.hpp"
#include "support/threads.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <random>
#include <cstring>
#include <set>
#include <vector>

using namespace breccia;

namespace {

struct Final {
  std::vector<Vec3> x, v, w, f;
  std::vector<Vec3> wall_force;             // each wall's summed force, in the order of the walls
  std::vector<std::uint32_t> wall_contacts;  // and its touching contacts
  std::vector<Quaternion> q;
  std::vector<BondBreak> breaks;
  std::size_t contacts = 0;
  std::size_t crossing = 0;  // bonds whose two particles two threads own (KeyOrderedSplit for two)
  std::uint64_t balance_changes = 0;  // the pair and bond loops split anew after measured times
};

template <class T>
bool same_bits(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}

template <class Sim>
Final final_state(const Sim& sim) {
  Final out;
  const auto& p = sim.particles();
  out.x.assign(p.position().begin(), p.position().end());
  out.v.assign(p.velocity().begin(), p.velocity().end());
  out.w.assign(p.angular_velocity().begin(), p.angular_velocity().end());
  out.f.assign(p.force().begin(), p.force().end());
  out.q.assign(p.orientation().begin(), p.orientation().end());
  out.breaks.assign(sim.breaks().begin(), sim.breaks().end());
  out.contacts = sim.contact_count();
  for (const PlaneWall& wall : sim.walls()) {
    out.wall_force.push_back(wall.force());
    out.wall_contacts.push_back(wall.contact_count());
  }
  return out;
}

void check_same(const Final& one, const Final& two) {
  CHECK(same_bits(one.x, two.x));
  CHECK(same_bits(one.v, two.v));
  CHECK(same_bits(one.w, two.w));
  CHECK(same_bits(one.f, two.f));
  CHECK(same_bits(one.q, two.q));
  CHECK(one.contacts == two.contacts);
  CHECK(same_bits(one.wall_force, two.wall_force));
  CHECK(one.wall_contacts == two.wall_contacts);
}

// The same bonds broken at the same steps, in the same order.
void check_same_breaks(const Final& one, const Final& two) {
  REQUIRE(one.breaks.size() == two.breaks.size());
  for (std::size_t k = 0; k < one.breaks.size(); ++k) {
    CHECK(one.breaks[k].step == two.breaks[k].step);
    CHECK(one.breaks[k].id_i == two.breaks[k].id_i);
    CHECK(one.breaks[k].id_j == two.breaks[k].id_j);
  }
}

Final pull(const std::vector<specimen::Sphere>& spheres, int threads, const LoadBalance& balance = {}) {
  set_thread_count(threads);
  lab::RockSimulation sim = lab::make_rock_simulation(spheres, lab::study_table2());
  sim.set_load_balance(balance);
  for (std::size_t a = 0; a < sim.particles().size(); ++a) {
    const double x = sim.particles().position()[a].x();
    if (x < 0.004 || x > 0.026) {
      sim.particles().set_motion(a, Motion::prescribed);
      sim.particles().velocity()[a] = Vec3(x < 0.004 ? -2.0 : 2.0, 0.0, 0.0);
    }
  }
  sim.set_timestep(0.3 * sim.timestep_limits().critical());
  sim.run(1000);
  Final out = final_state(sim);
  KeyOrderedSplit split;
  split.build(sim.bonds().size(), 2, [&](std::size_t q) { return pair_key(sim.bonds()[q].id_i, sim.bonds()[q].id_j); });
  out.crossing = split.crossing_count();
  out.balance_changes = sim.load_balance_changes();
  return out;
}

// Unbonded spheres, packed with 0.5 % overlaps so that they push apart at once, settling under gravity
// in a box of six walls (Hertz-Mindlin with rolling friction): contacts, wall contacts and neighbour
// rebuilds on every thread count. Also the pairs and wall contacts counted, for the check that the
// run is a real one.
struct Settled {
  Final state;
  std::vector<std::uint64_t> keys;  // the neighbour list's last build
  std::size_t pairs = 0, wall_contacts = 0;
  std::size_t crossing = 0;  // listed pairs whose two particles different threads own, for three threads
  std::uint64_t builds = 0;
};

Settled settle(const std::vector<testing::Sphere>& spheres, const Vec3& hi, int threads, const LoadBalance& balance = {}) {
  set_thread_count(threads);
  MaterialTable table;
  table.add({.name = "rock", .youngs_modulus = 40e9, .poisson_ratio = 0.28, .density = 2650, .restitution = 0.5,
             .sliding_friction = 0.5, .rolling_friction = 0.5});
  Simulation<> sim(table);
  sim.set_load_balance(balance);
  sim.reserve_particles(spheres.size());
  for (const auto& s : spheres) {
    sim.add_particle({.position = s.centre, .radius = 1.005 * s.radius});
  }
  for (int k = 0; k < 3; ++k) {
    sim.add_wall(PlaneWall::fixed(Vec3::Zero(), Vec3::Unit(k), 0));
    sim.add_wall(PlaneWall::fixed(hi, -Vec3::Unit(k), 0));
  }
  sim.set_gravity(Vec3(0, 0, -9.81));
  sim.set_timestep(sim.timestep_limits().recommended());
  Settled out;
  sim.run(400, [&](const auto& s) {
    std::size_t touching = 0;
    for (std::size_t w = 0; w < s.walls().size(); ++w) {
      touching += s.walls()[w].contact_count();
    }
    out.wall_contacts = std::max(out.wall_contacts, touching);
  });
  out.state = final_state(sim);
  out.pairs = sim.neighbor_list().size();
  out.keys.assign(sim.neighbor_list().keys().begin(), sim.neighbor_list().keys().end());
  KeyOrderedSplit split;
  const auto keys = sim.neighbor_list().keys();
  split.build(keys.size(), 3, [&](std::size_t p) { return keys[p]; });
  out.crossing = split.crossing_count();
  out.builds = sim.neighbor_build_count();
  out.state.balance_changes = sim.load_balance_changes();
  return out;
}

}  // namespace

TEST_CASE("a bonded specimen pulled apart ends in the same state to the last bit on one thread and on two") {
  specimen::PackingParameters pp;
  pp.porosity = 0.45;  // a small, thin box jams early
  pp.seed = 9;
  const specimen::Packing packing = specimen::pack(specimen::Box(Vec3::Zero(), Vec3(0.03, 0.03, 0.01)), pp);
  const testing::ThreadSettings settings(0);  // every loop parallel, however short
  const Final one = pull(packing.spheres, 1);
  const Final two = pull(packing.spheres, 2);
  std::printf("parallel determinism (%s): %zu particles, %zu bonds broken, %zu contacts at the end, %zu bonds "
              "shared by the two threads\n",
              has_openmp() ? "OpenMP, 1 and 2 threads" : "built without OpenMP: both runs on one thread",
              one.x.size(), one.breaks.size(), one.contacts, one.crossing);
  CHECK(one.breaks.size() > 20);  // the run does break bonds
  CHECK(one.crossing > 10);        // and two threads share some bonds' particles
  CHECK(one.contacts > 0);
  check_same(one, two);
  check_same_breaks(one, two);
}

// The bond law's lane paths (core/lanes.hpp): eight bonds on one AVX-512 register, two registers of
// four with AVX2, and two SSE2 lanes at a time, where the processor has them; the path must change no
// bit of the run.
TEST_CASE("a bonded specimen pulled apart ends in the same state to the last bit on every bond lane path") {
  specimen::PackingParameters pp;
  pp.porosity = 0.45;
  pp.seed = 9;
  const specimen::Packing packing = specimen::pack(specimen::Box(Vec3::Zero(), Vec3(0.03, 0.03, 0.01)), pp);
  const testing::ThreadSettings settings(0);
  const auto pulled = [&](std::size_t limit, const char* name) {
    const lanes::LaneLimit setting(limit);
    const bool available = limit == 8 ? lanes::wide_lanes() : limit == 4 ? lanes::avx2_lanes() : true;
    std::printf("bond lanes, limit %zu: %s\n", limit,
                available ? name : "not on this processor (or the build targets it already): a narrower path");
    return pull(packing.spheres, 1);
  };
  const Final wide = pulled(8, "AVX-512 (8 lanes)");
  CHECK(wide.breaks.size() > 20);
  for (const std::size_t limit : {4, 2}) {
    CAPTURE(limit);
    const Final narrower = pulled(limit, limit == 4 ? "AVX2 (4 lanes)" : "DoubleLanes");
    check_same(wide, narrower);
    check_same_breaks(wide, narrower);
  }
}

TEST_CASE("an unbonded box settling onto its walls ends in the same state to the last bit on every contact lane path") {
  // Lane limit 8: the pair loop takes its touching pairs in batches on AVX-512 lanes where the processor
  // has them; 4: on AVX2's; 2: one at a time (on SSE2's two lanes batches do not pay).
  const Vec3 hi(0.07, 0.07, 0.012);
  const std::vector<testing::Sphere> spheres = testing::dense_spheres(3000, 0.5e-3, 2e-3, Vec3::Zero(), hi, 0.55, 7, 1e-2);
  const testing::ThreadSettings settings(0);
  const auto settled = [&](std::size_t limit, int threads) {
    const lanes::LaneLimit setting(limit);
    std::printf("contact lanes, limit %zu, %d thread(s): %s\n", limit, threads,
                contact::HertzMindlin::batched()
                    ? (lanes::wide_lanes() ? "AVX-512 batches" : lanes::avx2_lanes() ? "AVX2 batches" : "DoubleLanes batches")
                    : "one contact at a time");
    return settle(spheres, hi, threads);
  };
  const Settled wide = settled(8, 1);
  CHECK(wide.state.contacts > 1000);
  for (const std::size_t limit : {4, 2}) {
    CAPTURE(limit);
    const Settled narrower = settled(limit, 1);
    check_same(wide.state, narrower.state);
    CHECK(wide.builds == narrower.builds);
  }
  check_same(wide.state, settled(2, 2).state);  // one at a time on two threads
}

TEST_CASE("an unbonded box settling onto its walls ends in the same state to the last bit on one, two and three threads") {
  const Vec3 hi(0.07, 0.07, 0.012);  // 3,000 spheres of radii 0.5-2 mm at a solid fraction of 0.55
  const std::vector<testing::Sphere> spheres = testing::dense_spheres(3000, 0.5e-3, 2e-3, Vec3::Zero(), hi, 0.55, 7, 1e-2);
  const testing::ThreadSettings settings(0);  // every loop parallel, however short
  const Settled one = settle(spheres, hi, 1);
  const Settled two = settle(spheres, hi, 2);
  const Settled three = settle(spheres, hi, 3);  // three owners of each chunk's particles in the pair sums
  std::printf("parallel determinism, granular (%s): %zu particles, %zu listed pairs, %zu contacts, up to %zu wall "
              "contacts, %llu neighbour builds, %zu pairs shared by threads on three\n",
              has_openmp() ? "1, 2 and 3 threads" : "no OpenMP", one.state.x.size(), one.pairs, one.state.contacts,
              one.wall_contacts, static_cast<unsigned long long>(one.builds), one.crossing);
  CHECK(one.crossing > 10);  // pairs whose particles two different threads own
  CHECK(one.state.contacts > 1000);
  CHECK(one.wall_contacts > 200);
  CHECK(one.builds > 1);  // the list was rebuilt while the spheres moved
  check_same(one.state, two.state);
  check_same(one.state, three.state);
  CHECK(one.builds == two.builds);
  CHECK(one.builds == three.builds);
  CHECK(one.keys == two.keys);
  CHECK(one.keys == three.keys);
  // Every wall took part; the two that the box rests on and presses against carry loads.
  CHECK(one.state.wall_force.size() == 6);
  CHECK(one.state.wall_force[4].z() < 0.0);  // the floor is pushed down
}

TEST_CASE("the pair and bond loops split anew after every step's measured thread times give the same results to the last bit") {
  // window 1, gain 0: the shares follow every step's timings (which differ from step to step), so the
  // lists are cut at other places again and again; the results must not notice.
  const LoadBalance eager{.adaptive = true, .window = 1, .gain = 0.0};
  const testing::ThreadSettings settings(0);  // every loop parallel, however short
  const Vec3 hi(0.07, 0.07, 0.012);
  const std::vector<testing::Sphere> spheres = testing::dense_spheres(3000, 0.5e-3, 2e-3, Vec3::Zero(), hi, 0.55, 7, 1e-2);
  const Settled one = settle(spheres, hi, 1);
  const Settled two = settle(spheres, hi, 2, eager);
  const Settled three = settle(spheres, hi, 3, eager);
  specimen::PackingParameters pp;
  pp.porosity = 0.45;
  pp.seed = 9;
  const specimen::Packing packing = specimen::pack(specimen::Box(Vec3::Zero(), Vec3(0.03, 0.03, 0.01)), pp);
  const Final pulled_one = pull(packing.spheres, 1);
  const Final pulled_two = pull(packing.spheres, 2, eager);
  MESSAGE("splits anew: granular " << two.state.balance_changes << " on two threads, " << three.state.balance_changes
                                   << " on three; bonded " << pulled_two.balance_changes << " on two");
  CHECK(one.state.balance_changes == 0);  // one thread: nothing to share
  if (has_openmp()) {
    CHECK(two.state.balance_changes > 100);  // of 400 steps
    CHECK(three.state.balance_changes > 100);
    CHECK(pulled_two.balance_changes > 500);  // of 1,000 steps, pairs and bonds
  }
  check_same(one.state, two.state);
  check_same(one.state, three.state);
  CHECK(one.keys == two.keys);
  CHECK(one.keys == three.keys);
  check_same(pulled_one, pulled_two);
  check_same_breaks(pulled_one, pulled_two);
}

TEST_CASE("a simulation's load balance rejects a window of 0 and a gain below 0 or of 1 and more") {
  MaterialTable table;
  table.add({.name = "rock", .youngs_modulus = 1e9, .poisson_ratio = 0.25, .density = 2600});
  Simulation<> sim(table);
  CHECK_THROWS_WITH_AS(sim.set_load_balance({.window = 0}), doctest::Contains("load balance window = 0"), InputError);
  CHECK_THROWS_WITH_AS(sim.set_load_balance({.gain = 1.0}), doctest::Contains("load balance gain = 1"), InputError);
  CHECK_THROWS_WITH_AS(sim.set_load_balance({.gain = -0.1}), doctest::Contains("[0, 1)"), InputError);
  sim.set_load_balance({.adaptive = false});
  CHECK_FALSE(sim.load_balance().adaptive);
}

TEST_CASE("the neighbour list of a thin slab is the brute-force one on 1, 2, 3 and 5 threads") {
  // Two or three cells thick: the runs of cells the threads search are cut by their candidate pairs,
  // not by their number, and every cut must still find each pair exactly once.
  MaterialTable table;
  table.add({.name = "rock", .youngs_modulus = 1e9, .poisson_ratio = 0.25, .density = 2600});
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  ParticleStore particles;
  const Vec3 box(0.08, 0.06, 0.01);
  for (std::size_t a = 0; a < 3000; ++a) {
    particles.add({.position = Vec3(box.x() * unit(rng), box.y() * unit(rng), box.z() * unit(rng)),
                   .radius = 0.5e-3 + 1.5e-3 * unit(rng)},
                  table);
  }
  const double skin = 0.3e-3;
  const auto expected = testing::brute_force_pairs(particles, skin);
  const testing::ThreadSettings settings(0);  // every loop parallel, however short
  std::vector<std::uint64_t> first;
  for (const int threads : {1, 2, 3, 5}) {
    set_thread_count(threads);
    VerletList list(skin);
    list.build(particles);
    const std::set<std::uint64_t> found(list.keys().begin(), list.keys().end());
    CHECK(found.size() == list.size());  // no pair twice
    CHECK(found == expected);
    CHECK(std::is_sorted(list.keys().begin(), list.keys().end()));
    for (std::size_t p = 0; p < list.size(); ++p) {
      CHECK(list.keys()[p] == pair_key(particles.id()[list.pairs()[p].i], particles.id()[list.pairs()[p].j]));
      CHECK(particles.id()[list.pairs()[p].i] < particles.id()[list.pairs()[p].j]);
    }
    if (threads == 1) {
      first.assign(list.keys().begin(), list.keys().end());
    } else {
      CHECK(std::vector<std::uint64_t>(list.keys().begin(), list.keys().end()) == first);
    }
  }
  MESSAGE(expected.size() << " pairs");
  CHECK(expected.size() > 3000);
}

namespace {

// A list of pairs of n particles with keys ascending, about `per` pairs a particle, each with a term
// of a random size (so that the order of the additions shows in the sums' last bits).
struct ToyList {
  std::vector<std::uint64_t> keys;
  std::vector<double> term;
};
ToyList toy_list(ParticleId n, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<ParticleId> reach(1, 40);
  std::uniform_real_distribution<double> exponent(-8.0, 8.0);
  ToyList l;
  for (ParticleId i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) {
      const ParticleId j = i + reach(rng);
      if (j < n) {
        l.keys.push_back(pair_key(i, j));
      }
    }
  }
  std::sort(l.keys.begin(), l.keys.end());
  l.keys.erase(std::unique(l.keys.begin(), l.keys.end()), l.keys.end());
  for (std::size_t p = 0; p < l.keys.size(); ++p) {
    l.term.push_back(std::pow(10.0, exponent(rng)));
  }
  return l;
}

}  // namespace

TEST_CASE("KeyOrderedSplit cuts a key-sorted list where the lower id changes and finds the entries two owners share") {
  const ToyList l = toy_list(300, 3);
  for (const std::size_t team : {1U, 2U, 3U, 7U}) {
    KeyOrderedSplit split;
    split.build(l.keys.size(), team, [&](std::size_t p) { return l.keys[p]; });
    REQUIRE(split.team() == team);
    CHECK(split.begin(0) == 0);
    CHECK(split.end(team - 1) == l.keys.size());
    std::size_t crossing = 0;
    for (std::size_t t = 0; t < team; ++t) {
      CHECK(split.begin(t) <= split.end(t));
      std::size_t next = 0;
      for (std::size_t p = split.begin(t); p < split.end(t); ++p) {
        const auto lower = static_cast<ParticleId>(l.keys[p] >> 32U);
        const auto higher = static_cast<ParticleId>(l.keys[p] & 0xFFFFFFFFU);
        CHECK(split.owner(lower) == t);  // a segment owns the lower particles of all its entries
        CHECK(split.owner(higher) >= t);
        const bool shared = split.owner(higher) != t;
        CHECK(shared == (next < split.crossing(t).size() && split.crossing(t)[next] == p));
        next += shared ? 1 : 0;
      }
      CHECK(next == split.crossing(t).size());
      crossing += next;
    }
    CHECK(crossing == split.crossing_count());
    if (team > 1) {
      CHECK(crossing > 0);
    }
  }
}

TEST_CASE("KeyOrderedSplit with weights cuts segments of about equal weight, still where the lower id changes") {
  // The last quarter of the entries weighs 7 each, the rest 1: by count, the first of two segments
  // would carry 0.5 / (0.75 + 1.75) = 20 % of the weight; by weight, half, up to one particle's entries.
  const ToyList l = toy_list(400, 5);
  const std::size_t size = l.keys.size();
  const auto weight = [&](std::size_t p) { return p >= 3 * size / 4 ? 7.0 : 1.0; };
  double total = 0.0;
  for (std::size_t p = 0; p < size; ++p) {
    total += weight(p);
  }
  for (const std::size_t team : {2U, 3U, 5U}) {
    KeyOrderedSplit split;
    split.build(size, team, [&](std::size_t p) { return l.keys[p]; }, weight);
    REQUIRE(split.team() == team);
    CHECK(split.begin(0) == 0);
    CHECK(split.end(team - 1) == size);
    for (std::size_t t = 0; t < team; ++t) {
      double w = 0.0;
      for (std::size_t p = split.begin(t); p < split.end(t); ++p) {
        w += weight(p);
        CHECK(split.owner(static_cast<ParticleId>(l.keys[p] >> 32U)) == t);
      }
      // Each cut moves on to the next lower id: at most one particle's entries (3, of weight 7) at
      // either end of a segment.
      CHECK(std::abs(w - total / static_cast<double>(team)) <= 2 * 3 * 7.0);
      if (t > 0 && split.begin(t) < size) {
        CHECK((l.keys[split.begin(t)] >> 32U) != (l.keys[split.begin(t) - 1] >> 32U));
      }
    }
  }
}

namespace {

// One serial pass over the toy list in key order: the reference sums.
std::vector<double> serial_sums(const ToyList& l, ParticleId n) {
  std::vector<double> sum(n, 0.0);
  for (std::size_t p = 0; p < l.keys.size(); ++p) {
    sum[l.keys[p] >> 32U] -= l.term[p];
    sum[l.keys[p] & 0xFFFFFFFFU] += 0.5 * l.term[p];
  }
  return sum;
}

// ordered_sums over `split` on the present threads: each entry computed once, in a valid slot, every
// segment's walk timed, and the sums equal to `serial` to the last bit.
void check_ordered_sums(const ToyList& l, const std::vector<double>& serial, const KeyOrderedSplit& split) {
  std::vector<std::vector<double>> crossing;
  size_crossing(split, crossing);
  std::vector<double> sum(serial.size(), 0.0);
  std::vector<int> evaluated(l.keys.size(), 0);
  std::vector<double> walk(split.team(), -1.0);
  std::atomic<int> bad_slots{0};  // doctest's checks are not for threads
  const auto evaluate = [&](std::size_t slot, const std::size_t* positions, std::size_t count, double* out) {
    bad_slots += slot < split.team() ? 0 : 1;
    for (std::size_t k = 0; k < count; ++k) {
      out[k] = l.term[positions[k]];
      ++evaluated[positions[k]];
    }
  };
  const auto add_lower = [&](std::size_t p, double term) { sum[l.keys[p] >> 32U] -= term; };
  const auto add_higher = [&](std::size_t p, double term) { sum[l.keys[p] & 0xFFFFFFFFU] += 0.5 * term; };
  BRECCIA_OMP(parallel)
  ordered_sums(split, crossing, evaluate, add_lower, add_higher, std::span<double>(walk));
  CHECK(std::all_of(evaluated.begin(), evaluated.end(), [](int e) { return e == 1; }));  // each entry once
  CHECK(bad_slots == 0);
  CHECK(std::all_of(walk.begin(), walk.end(), [](double t) { return t >= 0.0; }));
  CHECK(std::memcmp(sum.data(), serial.data(), serial.size() * sizeof(double)) == 0);
}

}  // namespace

TEST_CASE("ordered_sums adds each particle's terms in key order, to the last bit, for any number of threads and segments") {
  const ParticleId n = 2000;
  const ToyList l = toy_list(n, 5);
  const std::vector<double> serial = serial_sums(l, n);
  const testing::ThreadSettings settings;
  for (const int threads : {1, 2, 3}) {
    for (const std::size_t team : {1U, 2U, 3U, 5U}) {
      set_thread_count(threads);
      KeyOrderedSplit split;
      split.build(l.keys.size(), team, [&](std::size_t p) { return l.keys[p]; });
      check_ordered_sums(l, serial, split);
    }
  }
  // A sum in another order differs somewhere in the last bits: the comparison can fail.
  std::vector<double> reversed(n, 0.0);
  for (std::size_t p = l.keys.size(); p-- > 0;) {
    reversed[l.keys[p] >> 32U] -= l.term[p];
    reversed[l.keys[p] & 0xFFFFFFFFU] += 0.5 * l.term[p];
  }
  CHECK(std::memcmp(reversed.data(), serial.data(), n * sizeof(double)) != 0);
}

TEST_CASE("KeyOrderedSplit with shares gives each segment its share of the weight, and walk_weight its part") {
  const ToyList l = toy_list(600, 8);
  const std::size_t size = l.keys.size();
  const auto weight = [&](std::size_t p) { return p % 3 == 0 ? 4.0 : 1.0; };
  double total = 0.0;
  for (std::size_t p = 0; p < size; ++p) {
    total += weight(p);
  }
  const std::vector<double> shares{0.5, 0.2, 0.3};
  KeyOrderedSplit split;
  split.build(size, 3, [&](std::size_t p) { return l.keys[p]; }, weight, shares);
  REQUIRE(split.team() == 3);
  for (std::size_t t = 0; t < 3; ++t) {
    double w = 0.0, crossing = 0.0;
    for (std::size_t p = split.begin(t); p < split.end(t); ++p) {
      w += weight(p);
      CHECK(split.owner(static_cast<ParticleId>(l.keys[p] >> 32U)) == t);
    }
    for (const std::size_t p : split.crossing(t)) {
      crossing += weight(p);
    }
    // A cut moves on to the next lower id: at most one particle's entries (3 of weight <= 4) at each end.
    CHECK(std::abs(w - shares[t] * total) <= 2 * 3 * 4.0);
    CHECK(split.walk_weight(t) == doctest::Approx(w - crossing));
  }
  CHECK(split.crossing_count() > 0);
}

TEST_CASE("ordered_sums with uneven shares still adds each particle's terms in key order, to the last bit") {
  const ParticleId n = 2000;
  const ToyList l = toy_list(n, 6);
  const std::vector<double> serial = serial_sums(l, n);
  const testing::ThreadSettings settings;
  for (const int threads : {1, 2, 3}) {
    for (const std::vector<double>& shares : {std::vector<double>{0.9, 0.1}, std::vector<double>{0.1, 0.6, 0.3},
                                              std::vector<double>{0.05, 0.05, 0.8, 0.1}}) {
      set_thread_count(threads);
      KeyOrderedSplit split;
      split.build(l.keys.size(), shares.size(), [&](std::size_t p) { return l.keys[p]; }, [](std::size_t) { return 1.0; },
                  shares);
      check_ordered_sums(l, serial, split);
    }
  }
}

TEST_CASE("WorkShares moves the shares to the measured speeds when that saves at least the gain") {
  WorkShares shares(4, 0.05);
  shares.reset(2);
  REQUIRE(shares.shares().size() == 2);
  CHECK(shares.shares()[0] == 0.5);
  // Thread 0 takes twice as long as thread 1 for the same work: speeds 1 : 2, so shares 1/3 and 2/3,
  // decided after the fourth pass (the window), not before.
  const std::vector<double> work{50.0, 50.0};
  const std::vector<double> slow_fast{2.0, 1.0};
  for (int pass = 0; pass < 3; ++pass) {
    CHECK_FALSE(shares.record(work, slow_fast));
  }
  CHECK(shares.record(work, slow_fast));
  CHECK(shares.shares()[0] == doctest::Approx(1.0 / 3));
  CHECK(shares.shares()[1] == doctest::Approx(2.0 / 3));
  CHECK(shares.changes() == 1);
  // Balanced now (work 1/3 and 2/3 in equal times), and a 4 % imbalance would save under 3 %: no change.
  const std::vector<double> balanced_work{100.0 / 3, 200.0 / 3};
  for (int pass = 0; pass < 4; ++pass) {
    CHECK_FALSE(shares.record(balanced_work, std::vector<double>{1.0, 1.0}));
  }
  for (int pass = 0; pass < 4; ++pass) {
    CHECK_FALSE(shares.record(balanced_work, std::vector<double>{1.04, 1.0}));
  }
  CHECK(shares.changes() == 1);
  // A thread that all but stalled keeps a quarter of an equal share.
  for (int pass = 0; pass < 4; ++pass) {
    shares.record(balanced_work, std::vector<double>{1000.0, 1.0});
  }
  const double fast = (200.0 / 3) / ((100.0 / 3) / 1000 + 200.0 / 3);  // the fast thread's speed share
  CHECK(shares.shares()[0] == doctest::Approx(0.125 / (0.125 + fast)));
  CHECK(shares.changes() == 2);
  // Nothing measured (no work or no time on a thread): no decision.
  WorkShares idle(1, 0.0);
  idle.reset(2);
  CHECK_FALSE(idle.record(std::vector<double>{0.0, 10.0}, std::vector<double>{0.0, 1.0}));
  CHECK(idle.shares()[0] == 0.5);
}

namespace {

// A toy result that may carry no loads (has_loads, found by argument-dependent lookup).
struct MaybeTerm {
  double term = 0.0;
  bool loads = false;
  friend bool has_loads(const MaybeTerm& m) noexcept { return m.loads; }
};

}  // namespace

TEST_CASE("ordered_sums hands no result without loads to the adders, and adds the others in key order to the last bit") {
  // Every third entry (and every entry of particles 100-199 as the lower one) has no loads: the sums
  // must be those of one serial pass over the other entries, and no adder may see an entry without.
  const ParticleId n = 2000;
  const ToyList l = toy_list(n, 9);
  const auto carries = [&](std::size_t p) {
    const ParticleId lower = static_cast<ParticleId>(l.keys[p] >> 32U);
    return p % 3 != 0 && (lower < 100 || lower >= 200);
  };
  std::vector<double> serial(n, 0.0);
  for (std::size_t p = 0; p < l.keys.size(); ++p) {
    if (carries(p)) {
      serial[l.keys[p] >> 32U] -= l.term[p];
      serial[l.keys[p] & 0xFFFFFFFFU] += 0.5 * l.term[p];
    }
  }
  const testing::ThreadSettings settings;
  for (const int threads : {1, 2, 3}) {
    for (const std::size_t team : {1U, 2U, 5U}) {
      CAPTURE(threads);
      CAPTURE(team);
      set_thread_count(threads);
      KeyOrderedSplit split;
      split.build(l.keys.size(), team, [&](std::size_t p) { return l.keys[p]; });
      std::vector<std::vector<MaybeTerm>> crossing;
      size_crossing(split, crossing);
      std::vector<double> sum(n, 0.0);
      std::atomic<int> empty_added{0};
      const auto evaluate = [&](std::size_t, const std::size_t* positions, std::size_t count, MaybeTerm* out) {
        for (std::size_t k = 0; k < count; ++k) {
          out[k] = {l.term[positions[k]], carries(positions[k])};
        }
      };
      const auto add_lower = [&](std::size_t p, const MaybeTerm& m) {
        empty_added += m.loads ? 0 : 1;
        sum[l.keys[p] >> 32U] -= m.term;
      };
      const auto add_higher = [&](std::size_t p, const MaybeTerm& m) {
        empty_added += m.loads ? 0 : 1;
        sum[l.keys[p] & 0xFFFFFFFFU] += 0.5 * m.term;
      };
      BRECCIA_OMP(parallel)
      ordered_sums(split, crossing, evaluate, add_lower, add_higher);
      CHECK(empty_added == 0);
      CHECK(std::memcmp(sum.data(), serial.data(), n * sizeof(double)) == 0);
    }
  }
}
