#pragma once
// Two-way coupling of the disks and the fluid (docs/physics.md sections 5-6): porosity of the disks read
// as fictitious spheres, the drag law, the pressure-gradient force, Magnus lift, the 2D/3D force
// mapping and the reaction on the fluid. Called once per fluid step; the drag is then applied by
// the DEM integrator implicitly at every DEM step with the current disk velocity.
#include <cstdint>
#include <vector>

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
  bool pressure_gradient = true;  // Model A: -V_s grad p (buoyancy included); Model B: -V_s grad p_h (Archimedes)
  bool magnus = true;
  MagnusParams magnus_params;
  // Drained cells (fluid_regime.hpp): true takes the fluid's inertial share of the interaction out
  // with its inertia, by the cell's inertia weight w: the drag law at the slip w |u - v| (so Darcy's
  // slow-flow limit at w = 0, the full law at w = 1) and Magnus lift times w (docs/fluid.md,
  // "Regimes"). false: the full law and Magnus at the disk's own slip in every cell.
  bool drained_darcy = true;
  ForceMapping mapping = ForceMapping::sphere_to_disk;
  bool exact_porosity = true;  // exact disk-cell overlap areas; false: the n x n subsample
  long subsample = 4;  // n x n points per disk for the subsampled porosity
};

struct CouplingReport {
  uint64_t porosity_floor_hits = 0;  // cumulative
  double min_porosity = 1, max_porosity = 0;
  double magnus_max_ratio = 0;       // max |F_M|/W over the disks at the last update
  double magnus_fraction_above_005 = 0;
  // Largest drag rate f k over the disks at the last update (1/s): the disks relax toward a fluid
  // velocity held for a fluid step, so run_coupled keeps dt_f <= 1/(f k)max (docs/fluid.md).
  double max_drag_rate = 0;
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
  // The disks go in chunks of kChunk consecutive disks, handed to the threads dynamically; each
  // chunk sums into its own cells, over the band of grid rows its disks touch (the DEM keeps the
  // disks sorted by cell, y-major, so a chunk covers a few rows), and the cells then add the
  // chunks in chunk order: the same bits whatever the thread count and whichever thread took a
  // chunk. The buffers are kept between calls (no allocation or page faults per update).
  static constexpr long kChunk = 4096;
  struct MapSums { double solid = 0, v = 0, kv = 0, kvx = 0, kvy = 0; };
  struct ForceSums { double mx = 0, my = 0, v = 0; };
  std::vector<std::vector<MapSums>> map_chunks_;
  std::vector<std::vector<ForceSums>> force_chunks_;
  std::vector<long> band_;  // first and last row per chunk
};

}  // namespace mhslide
