#ifndef BRECCIA_BRECCIA_HPP
#define BRECCIA_BRECCIA_HPP

/// Everything breccia offers, in one include.

#include "breccia/version.hpp"

#include "breccia/core/archive.hpp"
#include "breccia/core/concepts.hpp"
#include "breccia/core/error.hpp"
#include "breccia/core/material.hpp"
#include "breccia/core/neighbor_list.hpp"
#include "breccia/core/parallel.hpp"
#include "breccia/core/particles.hpp"
#include "breccia/core/simulation.hpp"
#include "breccia/core/spatial_order.hpp"
#include "breccia/core/timestep.hpp"
#include "breccia/core/types.hpp"
#include "breccia/core/wall.hpp"

#include "breccia/contact/hertz_mindlin.hpp"
#include "breccia/contact/none.hpp"
#include "breccia/contact/restitution.hpp"

#include "breccia/bond/none.hpp"
#include "breccia/bond/timoshenko_beam.hpp"

#include "breccia/drag/ergun.hpp"
#include "breccia/drag/gidaspow.hpp"
#include "breccia/drag/none.hpp"
#include "breccia/drag/wen_yu.hpp"

#include "breccia/fluid/grid.hpp"
#include "breccia/fluid/none.hpp"

#include "breccia/integrate/motion.hpp"
#include "breccia/integrate/symplectic_euler.hpp"
#include "breccia/integrate/velocity_verlet.hpp"

#include "breccia/io/atomic_file.hpp"
#include "breccia/io/checkpoint.hpp"
#include "breccia/io/csv.hpp"
#include "breccia/io/fluid_output.hpp"
#include "breccia/io/progress.hpp"
#include "breccia/io/time_series.hpp"
#include "breccia/io/vtk.hpp"
#include "breccia/io/vtk_bonds.hpp"

#endif  // BRECCIA_BRECCIA_HPP
