#include "scene/bench_scene.hpp"

#include <cstdio>
#include <fstream>
#include <sstream>

#include "core/error.hpp"

namespace mhslide {

BenchScene load_bench_scene(const std::string& path, DemSystem& sys, double density) {
  std::ifstream in(path);
  if (!in) throw InputError("cannot open scene file " + path + ": no such file (see ../shared/bench/README.md)");
  BenchScene scene;
  std::string line;
  std::size_t lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    if (line.empty()) continue;
    if (line[0] == '#') {
      double w, h;
      if (std::sscanf(line.c_str(), "# box x in [0, %lf] m, y in [0, %lf] m", &w, &h) == 2) {
        scene.width = w;
        scene.height = h;
      }
      continue;
    }
    std::istringstream ss(line);
    unsigned long long id;
    int cls;
    double d, x, y;
    if (!(ss >> id >> cls >> d >> x >> y))
      throw InputError(path + ":" + std::to_string(lineno) + ": expected 'id class diameter x y'");
    if (!(d > 0)) throw InputError(path + ":" + std::to_string(lineno) + ": non-positive diameter");
    sys.particles.add(id, x, y, 0.5 * d, density);
  }
  if (!(scene.width > 0 && scene.height > 0))
    throw InputError(path + ": no '# box x in [0, W] m, y in [0, H] m' header: not a benchmark scene file");
  sys.walls = make_box_walls(0.0, scene.width, 0.0, scene.height, true);
  return scene;
}

}  // namespace mhslide
