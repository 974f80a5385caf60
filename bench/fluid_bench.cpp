// fluid-bench: cost of the fluid against the DEM in a coupled step of the paper-scale slope.
//
//   fluid-bench [THREADS] [N_C] [REPEATS] [CYCLES] [SCENE]
//
// THREADS is one count or a comma list (default "1,2"), N_C the DEM steps per fluid step (default
// 10), REPEATS the measurements per thread count (default 3; the minimum of each item is reported,
// since a shared machine makes single timings unreliable), CYCLES the coupled cycles per
// measurement (default 20), SCENE "packed" (default) or "loose".
//
// The scene: the study's fluid grid (269 x 123 cells over 7 x 3.2 m, FluidParams defaults) and
// 1.19e5 disks filling the paper slope's profile (3.4 m box, crest 2.2 m over a 1.4 m plateau,
// 45 degrees, toe 1.6 m; pipelines/paper.toml) at 1000 g, spinning at up to 1 rad/s.
//   packed: disks of 7.35-7.42 mm on a square lattice (e_2D = 0.27, four contacts per disk, two
//           per disk in the DEM's half list, as the demo's consolidated slope has: the paper's
//           1.2e5 disks at e = 0.27 in this profile have an rms diameter of 7.35 mm);
//   loose:  disks of 6.8-7.9 mm on a jittered hexagonal lattice of 7.9 mm, almost none touching
//           at the start (the DEM step costs about half as much: the fluid's share doubles).
// Each cycle is what run_coupled does: N_C DEM steps, then
// map_particles_to_fluid, Fluid::step(N_C dt) and fluid_forces_on_particles, each timed. The disks
// settle under gravity and drag while it runs, so the porosity and the fluid really change.
//
// Prints per fluid step, for each thread count: the fluid step (ms, with the CG iterations), the
// coupling update (map + forces, ms), N_C DEM steps (ms) and the fraction
// (fluid + coupling) / (fluid + coupling + N_C DEM steps) of a coupled step (issue 5 target <= 0.20).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#ifdef _OPENMP
#include <omp.h>
#endif

#include "core/random.hpp"
#include "coupling/coupling.hpp"
#include "fluid/fluid.hpp"
#include "integrate/dem_system.hpp"

using namespace mhslide;
using clk = std::chrono::steady_clock;

namespace {

double seconds_since(clk::time_point t0) { return std::chrono::duration<double>(clk::now() - t0).count(); }

void build_scene(DemSystem& sys, int threads, bool loose) {
  Random rng(1);
  uint64_t id = 1;
  auto inside = [](double x, double y, double margin) {
    const double surf = x < 1.4 ? 2.2 : (x < 2.0 ? 2.2 - (x - 1.4) : 1.6);
    return y <= surf - margin;
  };
  if (loose) {
    const double d50 = 0.0076, a = 0.0079, row = a * std::sqrt(3.0) / 2;
    long j = 0;
    for (double y = 0.5 * a; y < 2.2; y += row, ++j)
      for (double x = 0.5 * a + (j % 2 ? 0.5 * a : 0.0); x < 3.4 - 0.5 * a; x += a)
        if (inside(x, y, 0.5 * a))
          sys.particles.add(id++, x + rng.uniform(-1e-4, 1e-4), y + rng.uniform(-1e-4, 1e-4),
                            0.5 * d50 * rng.uniform(0.9, 1.04), 2600);
  } else {
    // A square lattice of touching disks has the paper's void ratio (e_2D = 4/pi - 1 = 0.273)
    // and four contacts per disk; diameters a (1 + U(0, 0.01)) overlap their neighbours by up to
    // 0.07 mm (the weight of the slope at 1000 g presses its lower disks 0.2 mm into each other).
    const double a = 0.00735;
    for (double y = 0.5 * a; y < 2.2; y += a)
      for (double x = 0.5 * a; x < 3.4 - 0.5 * a; x += a)
        if (inside(x, y, 0.5 * a))
          sys.particles.add(id++, x + rng.uniform(-2e-5, 2e-5), y + rng.uniform(-2e-5, 2e-5),
                            0.5 * a * rng.uniform(1.0, 1.01), 2600);
  }
  // The disks of a consolidated slope all turn a little, so every disk takes the Magnus path.
  for (double& w : sys.particles.omega) w = rng.uniform(-1.0, 1.0);
  sys.walls = make_box_walls(0, 3.4, 0, 2.4, false);
  sys.gravity = {0, -9810};
  sys.settings.threads = threads;
  sys.initialize();
}

struct Times {
  double fluid = 1e300, map = 1e300, forces = 1e300, dem = 1e300;  // per fluid step, s
  long iterations = 0;
};

}  // namespace

int main(int argc, char** argv) {
  std::vector<int> thread_counts;
  {
    const std::string list = argc > 1 ? argv[1] : "1,2";
    std::size_t pos = 0;
    while (pos < list.size()) {
      const std::size_t comma = list.find(',', pos);
      thread_counts.push_back(std::max(1, std::atoi(list.substr(pos, comma - pos).c_str())));
      if (comma == std::string::npos) break;
      pos = comma + 1;
    }
  }
  const long nc = argc > 2 ? std::max(1L, std::atol(argv[2])) : 10;
  const int repeats = argc > 3 ? std::max(1, std::atoi(argv[3])) : 3;
  const int cycles = argc > 4 ? std::max(1, std::atoi(argv[4])) : 20;
  const bool loose = argc > 5 && std::string(argv[5]) == "loose";

  std::vector<Times> results;
  for (const int threads : thread_counts) {
#ifdef _OPENMP
    omp_set_num_threads(threads);
#endif
    DemSystem sys;
    build_scene(sys, threads, loose);
    Fluid fluid;
    FluidParams fp;
    fp.threads = threads;
    fluid.initialize(fp, 9810);
    Coupling coupling;
    // As run_coupled starts: from rest, no porosity change yet.
    coupling.map_particles_to_fluid(sys, fluid);
    fluid.state.eps_old = fluid.state.eps;
    coupling.fluid_forces_on_particles(sys, fluid);
    // Warm-up: one cycle (page faults, first list rebuilds).
    sys.advance(nc);
    coupling.map_particles_to_fluid(sys, fluid);
    fluid.step(nc * sys.dt());
    coupling.fluid_forces_on_particles(sys, fluid);
    Times best;
    long iter_sum = 0, steps = 0;
    for (int rep = 0; rep < repeats; ++rep) {
      double t_dem = 0, t_map = 0, t_fluid = 0, t_forces = 0;
      for (int k = 0; k < cycles; ++k) {
        auto t0 = clk::now();
        sys.advance(nc);
        t_dem += seconds_since(t0);
        t0 = clk::now();
        coupling.map_particles_to_fluid(sys, fluid);
        t_map += seconds_since(t0);
        t0 = clk::now();
        fluid.step(nc * sys.dt());
        t_fluid += seconds_since(t0);
        t0 = clk::now();
        coupling.fluid_forces_on_particles(sys, fluid);
        t_forces += seconds_since(t0);
        iter_sum += fluid.state.last_iterations;
        ++steps;
      }
      best.dem = std::min(best.dem, t_dem / cycles);
      best.map = std::min(best.map, t_map / cycles);
      best.fluid = std::min(best.fluid, t_fluid / cycles);
      best.forces = std::min(best.forces, t_forces / cycles);
    }
    best.iterations = steps ? (iter_sum + steps / 2) / steps : 0;
    const long cells = fluid.state.nx * fluid.state.ny;
    const long fluid_threads = std::max(1L, std::min<long>(threads, cells / std::max(1L, fp.min_cells_per_thread)));
    std::printf("%s scene: disks %zu (touching %zu) grid %ld x %ld threads %d (fluid %ld) n_c %ld dt_DEM %.3g s "
                "(minimum of %d runs of %d cycles)\n",
                loose ? "loose" : "packed", sys.particles.size(), sys.touching_contacts(), fluid.state.nx, fluid.state.ny,
                threads, fluid_threads, nc, sys.dt(), repeats, cycles);
    const double couple = best.map + best.forces, fluid_plus = best.fluid + couple;
    std::printf("  per fluid step: fluid_step_ms %.3f (CG iterations %ld) coupling_update_ms %.3f (map %.3f forces %.3f) "
                "n_c_dem_steps_ms %.3f fraction %.3f\n",
                1e3 * best.fluid, best.iterations, 1e3 * couple, 1e3 * best.map, 1e3 * best.forces, 1e3 * best.dem,
                fluid_plus / (fluid_plus + best.dem));
    std::fflush(stdout);
    results.push_back(best);
  }
  std::printf("summary (n_c %ld): threads fluid_ms coupling_ms n_c_dem_ms fraction (target <= 0.20)\n", nc);
  for (std::size_t k = 0; k < results.size(); ++k) {
    const Times& t = results[k];
    const double f = t.fluid + t.map + t.forces;
    std::printf("  %d %.3f %.3f %.3f %.3f\n", thread_counts[k], 1e3 * t.fluid, 1e3 * (t.map + t.forces), 1e3 * t.dem,
                f / (f + t.dem));
  }
  return 0;
}
