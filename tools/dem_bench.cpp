// dem-bench: times the DEM engine on the benchmark scene of ../shared/bench (SCENE.md): the
// linear law of its section 4 as the peers run it, 1000 g, dt = 0.2 sqrt(m_min/k_n), skin 0.1 d_max.
// Last two lines: "kinetic_energy <J>" (translational, at the end) and "ns_per_particle_step <v>".
#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "core/constants.hpp"
#include "core/error.hpp"
#include "integrate/dem_system.hpp"
#include "mhslide/version.hpp"
#include "scene/bench_scene.hpp"

int main(int argc, char** argv) {
  using namespace mhslide;
  CLI::App app{"dem-bench: time the mhslide DEM engine on the peers' benchmark scene (../shared/bench/SCENE.md)"};
  std::string scene_path;
  long steps = 1000;
  int threads = 1;
  std::string dashpot = "half-step";
  bool sort = true;
  app.add_option("--scene", scene_path, "Scene file in the neutral format 'id class d x y' [m]")->required();
  app.add_option("--steps", steps, "Number of time steps [-]")->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--threads", threads, "OpenMP threads [-]")->capture_default_str()->check(CLI::Range(1, 256));
  app.add_option("--dashpot-velocity", dashpot,
                 "Velocity the dashpot sees: half-step (the peers' velocity Verlet) or predicted (mhslide's "
                 "second-order default)")
      ->capture_default_str()
      ->check(CLI::IsMember({"half-step", "predicted"}));
  app.add_flag("--sort,!--no-sort", sort, "Reorder disks by cell at list rebuilds")->capture_default_str();
  app.set_version_flag("--version", std::string("mhslide ") + kVersion + " (git " + kGitHash + ")");
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "dem-bench: %s (see --help)\n", e.what());
    return 2;
  }
  try {
    DemSystem sys;
    load_bench_scene(scene_path, sys);
    sys.settings.law = ContactLaw::linear_peer;
    sys.settings.peer = LinearPeerParams{6e8, 0.1, 4e8, 0.5};
    sys.settings.dashpot_velocity = dashpot == "predicted" ? DashpotVelocity::predicted : DashpotVelocity::half_step;
    sys.settings.threads = threads;
    sys.settings.sort_particles = sort;
    double r_min = 1e300, r_max = 0;
    for (double r : sys.particles.radius) { r_min = std::min(r_min, r); r_max = std::max(r_max, r); }
    sys.settings.time_step = 0.2 * std::sqrt(disk_mass(r_min, 2600.0) / 6e8);  // SCENE.md section 5
    sys.settings.skin = 0.1 * 2.0 * r_max;                                       // SCENE.md section 6
    sys.gravity = {0.0, -1000.0 * kStandardGravity};
    sys.initialize();
    const auto t0 = std::chrono::steady_clock::now();
    sys.advance(static_cast<uint64_t>(steps));
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double n = static_cast<double>(sys.particles.size());
    std::printf("scene %s N %zu steps %ld threads %d dt %.6e s\n", scene_path.c_str(), sys.particles.size(), steps,
                threads, sys.dt());
    std::printf("neighbour_builds %llu touching_contacts %zu loop_seconds %.4f\n",
                (unsigned long long)sys.contacts.builds, sys.touching_contacts(), seconds);
    std::printf("kinetic_energy %.10g\n", sys.particles.kinetic_energy_translational());
    std::printf("ns_per_particle_step %.3f\n", seconds / (n * static_cast<double>(steps)) * 1e9);
    return 0;
  } catch (const InputError& e) {
    std::fprintf(stderr, "dem-bench: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dem-bench: %s\n", e.what());
    return 1;
  }
}
