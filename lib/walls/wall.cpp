#include "walls/wall.hpp"

namespace mhslide {

std::vector<Wall> make_box_walls(double x0, double x1, double y0, double y1, bool with_lid) {
  std::vector<Wall> w;
  w.push_back({"floor", {x0, y0}, {x1, y0}, {}, true, false, {}, {}});
  w.push_back({"left", {x0, y0}, {x0, y1}, {}, true, false, {}, {}});
  w.push_back({"right", {x1, y0}, {x1, y1}, {}, true, false, {}, {}});
  if (with_lid) w.push_back({"lid", {x0, y1}, {x1, y1}, {}, true, false, {}, {}});
  return w;
}

}  // namespace mhslide
