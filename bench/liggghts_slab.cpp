// Writes the benchmarks' unbonded slab (BM_GranularSlabStep: the same spheres, radii x 1.005, six fixed
// walls, gravity, the rock material, the same time step and neighbour skin) as a LIGGGHTS 3.8 case, so
// that the two codes can be timed on one specimen, on the same machine, at the same time
// (scripts/compare-liggghts). The physics is the same model in both: Hertz-Mindlin without slip,
// Coulomb friction, rolling friction of EDEM's type A ("cdt" in LIGGGHTS), plane walls of the same
// law, symplectic Euler (LIGGGHTS: velocity Verlet, nve/sphere). LIGGGHTS damps with the closed form of
// the restitution coefficient; breccia's default solves for the damping that restitutes e exactly, the
// same cost per contact.
//
//   liggghts_slab [--out DIR] [--count N] [--steps S]
//
// writes DIR/slab.data (atom_style granular: id type diameter density x y z) and DIR/in.slab, which
// settles the slab for 500 steps, as the benchmark does before it times, then runs S steps (default
// 1,000); LIGGGHTS prints "Loop time of T on 1 procs for S steps with N atoms" for each run.
#include "slab.hpp"

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <stdexcept>
#include <string>

namespace {

using namespace breccia;

struct Options {
  std::string out = ".";
  std::size_t count = 42162;
  std::size_t steps = 1000;
};

std::size_t positive(const std::string& name, const char* text) {
  char* end = nullptr;
  const long long v = std::strtoll(text, &end, 10);
  if (end == text || *end != '\0' || v < 1) {
    throw std::invalid_argument(name + " = " + text + " is outside the allowed range: a whole number >= 1");
  }
  return static_cast<std::size_t>(v);
}

Options parse(int argc, char** argv) {
  Options o;
  for (int k = 1; k < argc; ++k) {
    const std::string a = argv[k];
    if (a == "--help" || a == "-h") {
      std::cout << "usage: liggghts_slab [--out DIR] [--count N] [--steps S]\n";
      std::exit(0);
    }
    if (k + 1 >= argc) {
      throw std::invalid_argument("option " + a + " needs a value (see --help)");
    }
    const char* value = argv[++k];
    if (a == "--out") {
      o.out = value;
    } else if (a == "--count") {
      o.count = positive("--count", value);
    } else if (a == "--steps") {
      o.steps = positive("--steps", value);
    } else {
      throw std::invalid_argument("unknown option " + a + " (known: --out, --count, --steps)");
    }
  }
  return o;
}

void write(const Options& o) {
  const auto open = [&](const std::string& name) {
    const std::string path = o.out + "/" + name;
    std::ofstream file(path);
    if (!file) {
      throw std::runtime_error("cannot write " + path + " (--out must name a folder that exists)");
    }
    return file;
  };
  std::ofstream data = open("slab.data");
  std::ofstream in = open("in.slab");
  const auto& spheres = bench::slab_spheres(o.count);
  const MaterialTable table = bench::rock_table();
  const Material& rock = table[0];
  // The time step and skin the benchmark's simulation chooses for these particles.
  Simulation<> sim(table);
  sim.reserve_particles(spheres.size());
  for (const auto& s : spheres) {
    sim.add_particle({.position = s.centre, .radius = 1.005 * s.radius});
  }
  const double dt = sim.timestep_limits().recommended();
  sim.set_timestep(dt);
  sim.evaluate_forces();  // builds the neighbour list, which sets the default skin
  const double skin = sim.neighbor_list().skin();
  const double side = bench::slab_side(o.count);
  const double margin = 0.01 * side;  // the box holds the walls; nothing leaves it

  data.precision(17);
  data << "breccia benchmark slab: " << spheres.size() << " spheres, side " << side << " m\n\n"
       << spheres.size() << " atoms\n1 atom types\n\n"
       << -margin << ' ' << side + margin << " xlo xhi\n"
       << -margin << ' ' << side + margin << " ylo yhi\n"
       << -margin << ' ' << bench::thickness + margin << " zlo zhi\n\nAtoms\n\n";
  for (std::size_t k = 0; k < spheres.size(); ++k) {
    const auto& s = spheres[k];
    data << k + 1 << " 1 " << 2.0 * 1.005 * s.radius << ' ' << rock.density << ' ' << s.centre.x() << ' '
         << s.centre.y() << ' ' << s.centre.z() << '\n';
  }

  in.precision(17);
  const std::string model = "model hertz tangential history rolling_friction cdt";
  in << "# breccia's BM_GranularSlabStep specimen, written by liggghts_slab\n"
     << "atom_style granular\natom_modify map array\nboundary f f f\nnewton off\n"
     << "communicate single vel yes\nunits si\n"
     << "hard_particles yes\n"  // LIGGGHTS refuses E > 1 GPa in SI units without it
     << "read_data slab.data\n"
     << "neighbor " << skin << " bin\nneigh_modify delay 0\n"
     << "fix m1 all property/global youngsModulus peratomtype " << rock.youngs_modulus << '\n'
     << "fix m2 all property/global poissonsRatio peratomtype " << rock.poisson_ratio << '\n'
     << "fix m3 all property/global coefficientRestitution peratomtypepair 1 " << rock.restitution << '\n'
     << "fix m4 all property/global coefficientFriction peratomtypepair 1 " << rock.sliding_friction << '\n'
     << "fix m5 all property/global coefficientRollingFriction peratomtypepair 1 " << rock.rolling_friction << '\n'
     << "pair_style gran " << model << "\npair_coeff * *\n"
     << "timestep " << dt << '\n'
     << "fix gravity all gravity 9.81 vector 0.0 0.0 -1.0\n"
     << "fix x0 all wall/gran " << model << " primitive type 1 xplane 0.0\n"
     << "fix x1 all wall/gran " << model << " primitive type 1 xplane " << side << '\n'
     << "fix y0 all wall/gran " << model << " primitive type 1 yplane 0.0\n"
     << "fix y1 all wall/gran " << model << " primitive type 1 yplane " << side << '\n'
     << "fix z0 all wall/gran " << model << " primitive type 1 zplane 0.0\n"
     << "fix z1 all wall/gran " << model << " primitive type 1 zplane " << bench::thickness << '\n'
     << "fix integrate all nve/sphere\n"
     << "thermo_style custom step atoms ke\nthermo 500\n"
     << "run 500\n"
     << "run " << o.steps << '\n';
  data.close();
  in.close();
  if (!data || !in) {
    throw std::runtime_error("writing " + o.out + "/slab.data or " + o.out + "/in.slab failed");
  }
  std::cout << "wrote " << o.out << "/slab.data and " << o.out << "/in.slab: " << spheres.size()
            << " spheres, time step " << dt << " s, skin " << skin << " m, " << o.steps << " timed steps\n";
}

}  // namespace

int main(int argc, char** argv) {
  try {
    write(parse(argc, argv));
  } catch (const std::exception& e) {
    std::cerr << "liggghts_slab: " << e.what() << '\n';
    return 2;
  }
  return 0;
}
