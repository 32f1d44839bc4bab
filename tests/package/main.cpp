// A user's program: one elastic head-on collision, checked against momentum conservation.
#include <breccia/breccia.hpp>

#include <cmath>
#include <cstdio>

int main() {
  using namespace breccia;
  MaterialTable materials;
  materials.add({.name = "steel", .youngs_modulus = 2e11, .poisson_ratio = 0.3, .density = 7850, .restitution = 1.0});
  Simulation<> sim(materials);
  sim.add_particle({.position = Vec3(0, 0, 0), .radius = 1e-3, .velocity = Vec3(1, 0, 0)});
  sim.add_particle({.position = Vec3(2.5e-3, 0, 0), .radius = 1e-3, .velocity = Vec3(0, 0, 0)});
  sim.set_expected_impact_speed(1.0);
  sim.set_timestep(sim.timestep_limits().recommended());
  sim.run(5000);
  const double v0 = sim.particles().velocity()[0].x();
  const double v1 = sim.particles().velocity()[1].x();
  std::printf("breccia %s: velocities after the collision %.6f %.6f m/s\n", BRECCIA_VERSION_STRING, v0, v1);
  // Equal masses, e = 1: the velocities are exchanged.
  return (std::abs(v0) < 1e-3 && std::abs(v1 - 1.0) < 1e-3) ? 0 : 1;
}
