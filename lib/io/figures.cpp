#include "io/figures.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "core/error.hpp"

namespace mhslide::figures {

namespace {

std::string quote(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '\n') {  // a line break in a title or label
      out += "\\n";
      continue;
    }
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

std::string shell_quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'') out += "'\\''";
    else out += c;
  }
  return out + "'";
}

std::string folder_of(const std::string& path) {
  const auto slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  return slash == 0 ? "/" : path.substr(0, slash);
}

std::string base_of(const std::string& path) {
  const auto slash = path.find_last_of('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

}  // namespace

void write_csv(const std::string& path, const Table& t) { write_csv_blocks(path, t, 0); }

void write_csv_blocks(const std::string& path, const Table& t, std::size_t block_rows) {
  std::ofstream f(path);
  if (!f) throw InputError("cannot write " + path + ": check that the folder exists and is writable");
  for (std::size_t c = 0; c < t.names.size(); ++c) f << (c ? "," : "") << t.names[c];
  f << "\n";
  std::size_t rows = 0;
  for (const auto& col : t.columns) rows = std::max(rows, col.size());
  char buf[64];
  for (std::size_t r = 0; r < rows; ++r) {
    for (std::size_t c = 0; c < t.columns.size(); ++c) {
      if (c) f << ",";
      if (r < t.columns[c].size()) {
        const double v = t.columns[c][r];
        if (std::isfinite(v)) {
          std::snprintf(buf, sizeof buf, "%.10g", v);
          f << buf;
        } else {
          f << "nan";
        }
      }
    }
    f << "\n";
    if (block_rows > 0 && (r + 1) % block_rows == 0) f << "\n";
  }
  if (!f) throw InputError("writing " + path + " failed (disk full?)");
}

namespace {
thread_local ImageFormat current_format = ImageFormat::png;
bool ends_with(const std::string& s, const std::string& tail) {
  return s.size() >= tail.size() && s.compare(s.size() - tail.size(), tail.size(), tail) == 0;
}
}  // namespace

void set_image_format(ImageFormat f) { current_format = f; }
ImageFormat image_format() { return current_format; }

std::string image_name(const std::string& png_name) {
  if (current_format == ImageFormat::svg && ends_with(png_name, ".png"))
    return png_name.substr(0, png_name.size() - 4) + ".svg";
  return png_name;
}

namespace {

void header(std::ostringstream& s, const std::string& png, int width, int height) {
  const std::string out = image_name(png);
  s << "# gnuplot script written by mhslide; run `gnuplot <this file>` in this folder.\n";
  if (ends_with(out, ".svg"))
    s << "set terminal svg size " << width << "," << height << " enhanced font 'Sans,11' background '#ffffff'\n";
  else
    s << "set terminal pngcairo size " << width << "," << height << " enhanced font 'Sans,11'\n";
  s << "set output " << quote(out) << "\n";
  s << "set datafile separator ','\n";
  s << "set key autotitle columnhead\n";
}

// The settings and the plot command of one plot (or panel); settings are reset afterwards.
void body(std::ostringstream& s, const Plot& p) {
  s << "set grid\n";
  s << "set key outside right top\n";
  if (!p.title.empty()) s << "set title " << quote(p.title) << "\n";
  if (!p.xlabel.empty()) s << "set xlabel " << quote(p.xlabel) << "\n";
  if (!p.ylabel.empty()) s << "set ylabel " << quote(p.ylabel) << "\n";
  bool y2 = false;
  for (const auto& ser : p.series) y2 = y2 || ser.right_axis;
  if (y2) {
    s << "set y2tics\nset ytics nomirror\n";
    if (!p.y2label.empty()) s << "set y2label " << quote(p.y2label) << "\n";
  }
  for (const auto& e : p.extra) s << e << "\n";
  s << "plot ";
  for (std::size_t k = 0; k < p.series.size(); ++k) {
    const auto& ser = p.series[k];
    if (k) s << ", \\\n     ";
    if (ser.csv.empty()) {  // a key entry only (gnuplot 5.4 keyentry)
      s << "keyentry with " << ser.style << " title " << quote(ser.title);
      continue;
    }
    s << quote(ser.csv) << " using ";
    if (ser.columns.empty()) s << ser.x << ":" << ser.y;
    else s << ser.columns;
    s << (ser.right_axis ? " axes x1y2" : "") << " with "
      << ser.style << " title " << quote(ser.title);
  }
  s << "\n";
  s << "reset\nset datafile separator ','\nset key autotitle columnhead\n";
}

}  // namespace

std::string gnuplot_script(const Plot& p) {
  std::ostringstream s;
  header(s, p.png, p.width, p.height);
  body(s, p);
  return s.str();
}

std::string gnuplot_script(const Multiplot& m) {
  std::ostringstream s;
  header(s, m.png, m.width, m.height);
  s << "set multiplot layout " << m.rows << "," << m.cols;
  if (!m.title.empty()) s << " title " << quote(m.title) << " font 'Sans,13'";
  s << "\n";
  for (const auto& p : m.panels) body(s, p);
  s << "unset multiplot\n";
  return s.str();
}

void write_gnuplot_script(const std::string& path, const Multiplot& m) {
  std::ofstream f(path);
  if (!f) throw InputError("cannot write " + path + ": check that the folder exists and is writable");
  f << gnuplot_script(m);
  if (!f) throw InputError("writing " + path + " failed (disk full?)");
}

void write_gnuplot_script(const std::string& path, const Plot& p) {
  std::ofstream f(path);
  if (!f) throw InputError("cannot write " + path + ": check that the folder exists and is writable");
  f << gnuplot_script(p);
  if (!f) throw InputError("writing " + path + " failed (disk full?)");
}

bool gnuplot_available() {
  static const bool available = std::system("command -v gnuplot >/dev/null 2>&1") == 0;
  return available;
}

bool run_gnuplot(const std::string& script_path) {
  if (!gnuplot_available()) return false;
  const std::string dir = folder_of(script_path), base = base_of(script_path);
  const std::string cmd = "cd " + shell_quote(dir) + " && gnuplot " + shell_quote(base) + " >" +
                          shell_quote(base + ".log") + " 2>&1";
  const bool ok = std::system(cmd.c_str()) == 0;
  if (ok) std::remove((script_path + ".log").c_str());
  return ok;
}

std::string figures_folder_for(const std::string& out_path) {
  std::string stem = out_path;
  if (stem.size() > 3 && stem.compare(stem.size() - 3, 3, ".h5") == 0) stem.resize(stem.size() - 3);
  return stem + "-figures";
}

}  // namespace mhslide::figures
