#pragma once
// Two-way coupling of the disks and the fluid (PHYSICS.md sections 5-6): porosity of the disks read
// as fictitious spheres, the drag law, the pressure-gradient force, Magnus lift, the 2D/3D force
// mapping and the reaction on the fluid. Called once per fluid step; the drag is then applied by
// the DEM integrator implicitly at every DEM step with the current disk velocity.
#include <cstdint>

#include "coupling/drag_laws.hpp"
#include "coupling/magnus.hpp"
#include "fluid/fluid.hpp"
#include "integrate/dem_system.hpp"

namespace mhslide {

enum class ForceMapping {
  sphere_to_disk,  // default: disk force = sphere force x m_disk/m_sphere (accelerations of the sphere)
  conservative     // disk force = sphere force (momentum-conservative; fluid effects become tiny)
};

struct CouplingParams {
  bool drag = true;
  DragLaw drag_law = DragLaw::ergun_wen_yu;
  bool pressure_gradient = true;
  bool magnus = true;
  MagnusParams magnus_params;
  ForceMapping mapping = ForceMapping::sphere_to_disk;
  bool exact_porosity = true;  // exact disk-cell overlap areas; false: the n x n subsample
  long subsample = 4;  // n x n points per disk for the subsampled porosity
};

struct CouplingReport {
  uint64_t porosity_floor_hits = 0;  // cumulative
  double min_porosity = 1, max_porosity = 0;
  double magnus_max_ratio = 0;       // max |F_M|/W over the disks at the last update
  double magnus_fraction_above_005 = 0;
};

class Coupling {
 public:
  CouplingParams params;
  CouplingReport report;

  // The fluid's porosity from the disks (eps_old keeps the previous step's), and the per-cell
  // drag coefficient and mean particle velocity for the fluid's implicit drag.
  void map_particles_to_fluid(const DemSystem& sys, Fluid& fluid);
  // The forces on the disks from the current fluid (sys.external), and the fluid's explicit
  // reaction (Magnus) per cell.
  void fluid_forces_on_particles(DemSystem& sys, Fluid& fluid);

 private:
  // Work arrays kept between calls (no allocation or page faults per update).
  std::vector<double> solid_, part_, sum_v_, sum_kv_, sum_kvx_, sum_kvy_, mag_x_, mag_y_, fsum_v_, fpart_;
};

}  // namespace mhslide
