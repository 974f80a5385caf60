#pragma once
// Small figure machinery shared by the stages that draw (calibrate-biaxial, postprocess): CSV
// tables, gnuplot scripts that read them, and rendering to PNG by gnuplot when it is on the PATH
// (docs/architecture.md: "figures (PNG, with the gnuplot scripts kept beside them), CSV tables").
// Everything a figure needs stays in one folder: the .csv, the .gp that reads it by its base name
// and the .png it makes, so a user can edit a script and rerun `gnuplot name.gp` in that folder.
#include <string>
#include <vector>

namespace mhslide::figures {

// A table of named columns (equal lengths are not required: shorter columns leave empty cells).
struct Table {
  std::vector<std::string> names;
  std::vector<std::vector<double>> columns;
  void add(const std::string& name, std::vector<double> values) {
    names.push_back(name);
    columns.push_back(std::move(values));
  }
};

// Writes the table as CSV with a header line (full precision, '.' decimal point). Non-finite
// values are written as "nan" (gnuplot skips them). Throws InputError if the file cannot be written.
void write_csv(const std::string& path, const Table& t);
// The same, with an empty line after every block_rows rows: gnuplot's scan lines, so a grid
// written row by row plots `with image` or `with pm3d` (block_rows = the grid's nx).
void write_csv_blocks(const std::string& path, const Table& t, std::size_t block_rows);

// One curve of a plot: columns x and y (1-based, gnuplot's numbering) of a CSV beside the script.
struct Series {
  std::string csv;         // file name (relative to the script's folder); empty: a key entry only
                           // (the legend shows title in style, nothing is plotted)
  int x = 1, y = 2;
  std::string title;       // legend entry
  std::string style = "lines";  // gnuplot "with" clause: lines, linespoints, points, ...
  bool right_axis = false;      // plot against y2
  std::string columns{};        // if not empty, the whole `using` spec (e.g. "1:2:3:4"), replacing x:y
};

struct Plot {
  std::string png;         // output file name (relative to the script's folder)
  std::string title, xlabel, ylabel, y2label;
  std::vector<Series> series;
  int width = 900, height = 640;  // pixels
  std::vector<std::string> extra; // further gnuplot commands placed before `plot`
};

// Several plots on one page (gnuplot multiplot), rows x cols panels; each panel's png is ignored.
struct Multiplot {
  std::string png, title;
  int rows = 1, cols = 1;
  int width = 1200, height = 900;
  std::vector<Plot> panels;
};

// The image format of the scripts written on this thread: png (pngcairo, the default) or svg.
// An output name ending in .png is written as .svg (and the svg terminal used) while svg is set,
// so figure code that names its outputs *.png draws either; ScopedImageFormat sets it for a scope.
enum class ImageFormat { png, svg };
void set_image_format(ImageFormat f);
ImageFormat image_format();
struct ScopedImageFormat {
  explicit ScopedImageFormat(ImageFormat f) : previous(image_format()) { set_image_format(f); }
  ~ScopedImageFormat() { set_image_format(previous); }
  ScopedImageFormat(const ScopedImageFormat&) = delete;
  ScopedImageFormat& operator=(const ScopedImageFormat&) = delete;
  ImageFormat previous;
};
// The file an output name becomes under the current format ("a.png" -> "a.svg" under svg).
std::string image_name(const std::string& png_name);

// The gnuplot script text of a plot (pngcairo terminal, CSV with a header line). Labels use
// gnuplot's enhanced text: x_1 is a subscript, x_{MH} a longer one; write "\\_" for an underscore;
// a '\n' in a title or label breaks the line.
std::string gnuplot_script(const Plot& p);
std::string gnuplot_script(const Multiplot& m);
// Writes the script to path.
void write_gnuplot_script(const std::string& path, const Plot& p);
void write_gnuplot_script(const std::string& path, const Multiplot& m);
// True if `gnuplot` runs (looked up on the PATH once).
bool gnuplot_available();
// Runs `gnuplot <script>` inside the script's folder; returns true if it succeeded (output and
// errors go to <script>.log beside it). Returns false without running when gnuplot is missing.
bool run_gnuplot(const std::string& script_path);

// The conventional figures folder of an output file: <out without .h5>-figures.
std::string figures_folder_for(const std::string& out_path);

}  // namespace mhslide::figures
