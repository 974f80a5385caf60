#pragma once
// Reader of the benchmark scene's neutral format (../shared/bench SCENE.md): a header line
// "# box x in [0, W] m, y in [0, H] m", then one disk a line: "id class diameter_m x_m y_m".
#include <string>

#include "integrate/dem_system.hpp"

namespace mhslide {

struct BenchScene {
  double width = 0, height = 0;  // m
};

// Fills sys.particles (density 2600 kg/m^3, at rest) and sys.walls (four walls); throws InputError.
BenchScene load_bench_scene(const std::string& path, DemSystem& sys, double density = 2600.0);

}  // namespace mhslide
