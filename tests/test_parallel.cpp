// Deterministic parallelism: a bonded specimen pulled apart for 1,000 steps, with bonds breaking and
// broken pairs turning into contacts, ends in the same state to the last bit on one thread and on two.
#include "breccia/breccia.hpp"
#include "breccia/lab/rock.hpp"
#include "breccia/specimen/packing.hpp"

#include <doctest/doctest.h>

#include <cstdio>
#include <cstring>
#include <vector>

using namespace breccia;

namespace {

struct Final {
  std::vector<Vec3> x, v, w, f;
  std::vector<Quaternion> q;
  std::vector<BondBreak> breaks;
  std::size_t contacts = 0;
};

template <class T>
bool same_bits(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}

Final pull(const std::vector<specimen::Sphere>& spheres, int threads) {
  set_thread_count(threads);
  lab::RockSimulation sim = lab::make_rock_simulation(spheres, lab::study_table2());
  for (std::size_t a = 0; a < sim.particles().size(); ++a) {
    const double x = sim.particles().position()[a].x();
    if (x < 0.004 || x > 0.026) {
      sim.particles().set_motion(a, Motion::prescribed);
      sim.particles().velocity()[a] = Vec3(x < 0.004 ? -2.0 : 2.0, 0.0, 0.0);
    }
  }
  sim.set_timestep(0.3 * sim.timestep_limits().critical());
  sim.run(1000);
  Final out;
  const auto& p = sim.particles();
  out.x.assign(p.position().begin(), p.position().end());
  out.v.assign(p.velocity().begin(), p.velocity().end());
  out.w.assign(p.angular_velocity().begin(), p.angular_velocity().end());
  out.f.assign(p.force().begin(), p.force().end());
  out.q.assign(p.orientation().begin(), p.orientation().end());
  out.breaks.assign(sim.breaks().begin(), sim.breaks().end());
  out.contacts = sim.contact_count();
  return out;
}

}  // namespace

TEST_CASE("a bonded specimen pulled apart ends in the same state to the last bit on one thread and on two") {
  specimen::PackingParameters pp;
  pp.porosity = 0.45;  // a small, thin box jams early
  pp.seed = 9;
  const specimen::Packing packing = specimen::pack(specimen::Box(Vec3::Zero(), Vec3(0.03, 0.03, 0.01)), pp);
  const std::size_t threshold = parallel_threshold();
  set_parallel_threshold(0);  // every loop parallel, however short
  const int before = thread_count();
  const Final one = pull(packing.spheres, 1);
  const Final two = pull(packing.spheres, 2);
  set_thread_count(before);
  set_parallel_threshold(threshold);
  std::printf("parallel determinism (%s): %zu particles, %zu bonds broken, %zu contacts at the end\n",
              has_openmp() ? "OpenMP, 1 and 2 threads" : "built without OpenMP: both runs on one thread",
              one.x.size(), one.breaks.size(), one.contacts);
  CHECK(one.breaks.size() > 20);  // the run does break bonds
  CHECK(one.contacts > 0);
  CHECK(same_bits(one.x, two.x));
  CHECK(same_bits(one.v, two.v));
  CHECK(same_bits(one.w, two.w));
  CHECK(same_bits(one.f, two.f));
  CHECK(same_bits(one.q, two.q));
  CHECK(one.contacts == two.contacts);
  REQUIRE(one.breaks.size() == two.breaks.size());
  for (std::size_t k = 0; k < one.breaks.size(); ++k) {
    CHECK(one.breaks[k].step == two.breaks[k].step);
    CHECK(one.breaks[k].id_i == two.breaks[k].id_i);
    CHECK(one.breaks[k].id_j == two.breaks[k].id_j);
  }
}
