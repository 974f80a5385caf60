// fluid-bench: cost of one fluid step and of one coupling update on the paper-scale grid
// (269 x 123 cells over 7 x 3.2 m) with about 1.2e5 disks of d50 = 7.6 mm filling a slope-shaped
// region, against the cost of DEM steps of the same disks. Prints ms per fluid step, per coupling
// update and per DEM step, and the fluid's share of a coupled step at the chosen n_c.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "core/random.hpp"
#include "coupling/coupling.hpp"
#include "fluid/fluid.hpp"
#include "integrate/dem_system.hpp"

using namespace mhslide;
using clk = std::chrono::steady_clock;

int main(int argc, char** argv) {
  const int threads = argc > 1 ? std::atoi(argv[1]) : 1;
  const long nc = argc > 2 ? std::atol(argv[2]) : 10;
  // Disks on a jittered square lattice (solid fraction ~0.7) below a slope surface.
  DemSystem sys;
  Random rng(1);
  const double d = 0.0076, a = 0.0085;
  uint64_t id = 1;
  for (double y = 0.5 * a; y < 2.2; y += a)
    for (double x = 0.5 * a; x < 3.4; x += a) {
      const double surf = x < 1.4 ? 2.2 : (x < 2.0 ? 2.2 - (x - 1.4) : 1.6);
      if (y > surf) continue;
      sys.particles.add(id++, x + rng.uniform(-2e-4, 2e-4), y + rng.uniform(-2e-4, 2e-4), 0.5 * d * rng.uniform(0.8, 1.18), 2600);
    }
  sys.walls = make_box_walls(0, 3.4, 0, 2.4, false);
  sys.gravity = {0, -9810};
  sys.settings.threads = threads;
  sys.initialize();
  Fluid fluid;
  FluidParams fp;
  fluid.initialize(fp, 9810);
  Coupling coupling;
  coupling.map_particles_to_fluid(sys, fluid);
  coupling.fluid_forces_on_particles(sys, fluid);
  const int reps = 10;
  auto t0 = clk::now();
  for (int k = 0; k < reps; ++k) {
    coupling.map_particles_to_fluid(sys, fluid);
    coupling.fluid_forces_on_particles(sys, fluid);
  }
  const double t_couple = std::chrono::duration<double>(clk::now() - t0).count() / reps;
  t0 = clk::now();
  for (int k = 0; k < reps; ++k) fluid.step(nc * sys.dt());
  const double t_fluid = std::chrono::duration<double>(clk::now() - t0).count() / reps;
  t0 = clk::now();
  sys.advance(50);
  const double t_dem = std::chrono::duration<double>(clk::now() - t0).count() / 50;
  const double per_step_fluid = (t_fluid + t_couple) / nc;
  std::printf("disks %zu grid %ld x %ld threads %d n_c %ld\n", sys.particles.size(), fluid.state.nx, fluid.state.ny, threads, nc);
  std::printf("fluid_step_ms %.3f (CG iterations %ld) coupling_update_ms %.3f dem_step_ms %.3f\n", 1e3 * t_fluid,
              fluid.state.last_iterations, 1e3 * t_couple, 1e3 * t_dem);
  std::printf("fluid_share_of_coupled_step %.3f\n", per_step_fluid / (t_dem + per_step_fluid));
  return 0;
}
