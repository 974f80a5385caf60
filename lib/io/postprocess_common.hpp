#pragma once
// Internal to lib/io/postprocess*.cpp (not part of the interface, which is io/postprocess.hpp): the
// helpers those files share (number formatting, optional datasets, rendering a figure).
#include <hdf5.h>

#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include "io/figures.hpp"
#include "io/hdf5.hpp"
#include "io/postprocess.hpp"

namespace mhslide::post::detail {

using figures::Plot;

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
inline constexpr double kKPa = 1e-3;  // Pa -> kPa

inline std::string fmt(const char* f, double v) {
  char b[96];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

template <class T>
std::vector<T> optional_1d(hid_t f, const std::string& path) {
  return h5::exists(f, path) ? h5::read_1d<T>(f, path) : std::vector<T>{};
}

// ---- rendering -----------------------------------------------------------------------------

template <class P>
void render(Output& out, const std::string& stem, const P& plot) {
  const std::string gp = out.folder + "/" + stem + ".gp";
  figures::write_gnuplot_script(gp, plot);
  out.figures.push_back(figures::image_name(plot.png));
  if (!figures::gnuplot_available()) return;
  if (figures::run_gnuplot(gp)) {
    ++out.rendered;
  } else {
    ++out.failed;
    out.note("gnuplot failed on " + stem + ".gp (its messages are in " + stem + ".gp.log)");
  }
}

inline Plot plot(const std::string& stem, const std::string& title, const std::string& xlabel, const std::string& ylabel) {
  Plot p;
  p.png = stem + ".png";
  p.title = title;
  p.xlabel = xlabel;
  p.ylabel = ylabel;
  return p;
}

inline const char* kProtoTime = "time [s, prototype]";

}  // namespace mhslide::post::detail
