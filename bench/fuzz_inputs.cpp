// fuzz-inputs: the hostile-input harness (issue 17; docs/reliability.md). From the tiny slope of the
// stage tests (deposit, carve, 500 g and 1000 g states), a shake-couple output and a checkpoint made
// from them, and the case file, it generates mutated inputs, each labelled with the rule it breaks
// (or "none" when the mutation may be harmless, e.g. a flipped byte in the middle of a data block),
// runs the tool that reads it under a time limit, and fails on any signal, any time-out, any exit
// other than 2 for an input labelled invalid, any change to the input, and any file left behind by
// a refused run or any temporary left by any run.
//   fuzz-inputs [--count N] [--seed S] [--timeout SECONDS] [--work DIR] [--table FILE.md] [--bin DIR]
// Exit 0 when nothing failed, 1 otherwise; the table per mutation family goes to stdout (and FILE).
#include <hdf5.h>
#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "../tests/stages/stage_helpers.hpp"
#include "../tests/stages/tiny_slope.hpp"
#include "io/hdf5.hpp"

namespace fs = std::filesystem;
using namespace mhslide;
// The tools under test: this build's unless --bin names another build's bin folder (to measure an
// older commit against the same inputs).
std::string g_bin_dir = MHSLIDE_BIN_DIR;
std::string bin(const std::string& tool) { return g_bin_dir + "/" + tool; }

namespace {

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// One generated input: the file to hand over, how the tool takes it, and what it breaks.
struct Case {
  std::string family, rule;  // rule empty: may be harmless (exit 0 allowed)
  fs::path input;            // the mutated file (compared before and after the run)
  std::string command;       // with OUT for the output path
  bool checkpoint = false;   // input is the checkpoint of OUT (copied into place), not --in
};

struct Outcome {
  long inputs = 0, exit0 = 0, exit1 = 0, exit2 = 0, other = 0, signals = 0, timeouts = 0;
  long invalid_accepted = 0, modified = 0, litter = 0;
  std::vector<std::string> failures;
};

// HDF5 edits of a copy (errors of the library are the harness's own, so printed).
void edit(const fs::path& p, const std::function<void(hid_t)>& f) {
  h5::Handle file(H5Fopen(p.c_str(), H5F_ACC_RDWR, H5P_DEFAULT), H5Fclose);
  if (!file.valid()) throw std::runtime_error("cannot open " + p.string());
  f(file);
}
std::vector<double> read_all(hid_t f, const std::string& ds, std::vector<hsize_t>& dims) {
  h5::Handle d(H5Dopen2(f, ds.c_str(), H5P_DEFAULT), H5Dclose);
  h5::Handle s(H5Dget_space(d), H5Sclose);
  const int rank = H5Sget_simple_extent_ndims(s);
  dims.assign(static_cast<std::size_t>(rank), 0);
  H5Sget_simple_extent_dims(s, dims.data(), nullptr);
  std::vector<double> v(static_cast<std::size_t>(H5Sget_simple_extent_npoints(s)));
  if (!v.empty()) H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
  return v;
}
void replace(hid_t f, const std::string& ds, const std::vector<double>& v, const std::vector<hsize_t>& dims, hid_t type) {
  H5Ldelete(f, ds.c_str(), H5P_DEFAULT);
  h5::Handle s(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr), H5Sclose);
  h5::Handle d(H5Dcreate2(f, ds.c_str(), type, s, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Dclose);
  if (!v.empty()) H5Dwrite(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
}
void set_attr(hid_t obj, const char* name, double v) {
  H5Adelete(obj, name);
  h5::write_attribute(obj, name, v);
}

class Generator {
 public:
  Generator(fs::path fixtures, fs::path work, uint64_t seed) : fx_(std::move(fixtures)), work_(std::move(work)), rng_(seed) {}

  // The bases: {file, command reading it}. OUT is replaced per run.
  void prepare() {
    const std::string cfg = (fx_ / "case.toml").string();
    const std::string shake_opts = " --fluid_x0 -0.1 --fluid_width 0.6 --fluid_height 0.30 --fluid_nx 20 --fluid_ny 10 --threads 1";
    bases_ = {
        {"deposit", fx_ / "deposit.h5", bin("carve-slope") + " --config " + cfg + " --in IN --out OUT --relax_crossings 0 --threads 1"},
        {"carve", fx_ / "carve.h5", bin("consolidate") + " --config " + cfg + " --section consolidate-500g --in IN --out OUT --threads 1 --max_steps 300000"},
        {"consolidate", fx_ / "consolidate.h5", bin("shake-couple") + " --in IN --out OUT --duration 0.05" + shake_opts},
    };
    // A shake-couple output (its /fluid and /frames) and a checkpoint, made once.
    shake_ = work_ / "base-shake.h5";
    if (!fs::exists(shake_) &&
        testing::run(bin("shake-couple") + " --in " + (fx_ / "consolidate.h5").string() + " --out " + shake_.string() +
                         " --duration 0.2 --frame_times 0.1" + shake_opts,
                     (work_ / "base-shake.log").string()) != 0)
      throw std::runtime_error("could not make the base shake-couple output");
    bases_.push_back({"shake", shake_, bin("postprocess") + " --in IN --out OUT"});
    bases_.push_back({"shake-continued", shake_, bin("shake-couple") + " --in IN --out OUT --duration 0.05" + shake_opts});
    ckpt_cmd_ = bin("shake-couple") + " --in " + (fx_ / "consolidate.h5").string() + " --out OUT --duration 1 --checkpoint_every_steps 200 --resume" + shake_opts;
    // The checkpoint cases all run in one folder with one --out, the one the base checkpoint was
    // written for: its fingerprint holds the command line, and a checkpoint of another --out is
    // refused for that before any of its numbers are read.
    ckpt_ = work_ / "base-ckpt.h5";
    fs::create_directories(checkpoint_dir());
    if (!fs::exists(ckpt_)) {
      std::string cmd = ckpt_cmd_;
      cmd.replace(cmd.find("OUT"), 3, (checkpoint_dir() / "out.h5").string());
      if (testing::run(cmd + " --stop_after_checkpoint", (work_ / "base-ckpt.log").string()) != 0)
        throw std::runtime_error("could not make the base checkpoint");
      fs::rename(checkpoint_dir() / "out.checkpoint.h5", ckpt_);
      fs::remove(checkpoint_dir() / "out.checkpoint.xdmf");
    }
    case_text_ = slurp(fx_ / "case.toml");
  }

  fs::path checkpoint_dir() const { return work_ / "checkpoint-runs"; }

  Case next(long k) {
    static const std::vector<std::string> families{"truncate", "flip", "drop", "reshape", "value", "root", "ids", "overlap", "huge", "checkpoint", "case-file"};
    const std::string family = families[static_cast<std::size_t>(k) % families.size()];
    const fs::path in = work_ / ("input-" + std::to_string(k) + ".h5");
    Case c;
    c.family = family;
    c.input = in;
    // postprocess draws what a file holds with notes (it refuses only what it cannot draw: shapes,
    // radii, positions, densities), so it gets the file-level families; the stages get all.
    std::vector<std::size_t> eligible;
    for (std::size_t i = 0; i < bases_.size(); ++i)
      if (bases_[i].name != "shake" || family == "truncate" || family == "flip" || family == "huge") eligible.push_back(i);
    const auto& b = bases_[eligible[pick(eligible.size())]];
    auto from_base = [&](const Base& base) {
      fs::copy_file(base.file, in, fs::copy_options::overwrite_existing);
      c.command = base.command;
      c.command.replace(c.command.find("IN"), 2, in.string());
    };
    if (family == "checkpoint") {
      fs::copy_file(ckpt_, in, fs::copy_options::overwrite_existing);
      c.command = ckpt_cmd_;
      c.checkpoint = true;
      mutate_checkpoint(c);
      return c;
    }
    if (family == "case-file") {
      const fs::path cfg = work_ / ("case-" + std::to_string(k) + ".toml");
      c.input = cfg;
      mutate_case(c, cfg);
      return c;
    }
    from_base(b);
    const std::string stage_of_base = b.name;
    if (family == "truncate") {
      const auto size = fs::file_size(in);
      fs::resize_file(in, static_cast<uintmax_t>(size * uniform(0.02, 0.97)));
      c.rule = "truncated file";
    } else if (family == "flip") {
      std::string bytes = slurp(in);
      const int n = 1 + static_cast<int>(uniform(0, 8));
      for (int i = 0; i < n; ++i) bytes[static_cast<std::size_t>(uniform(0, static_cast<double>(bytes.size() - 1)))] ^= 0xFF;
      std::ofstream(in, std::ios::binary) << bytes;
      c.rule = "";  // a flipped byte may land in data that is still valid
    } else if (family == "drop") {
      static const std::vector<std::string> required{"/particles/id", "/particles/position", "/particles/velocity", "/particles/radius",
                                                     "/particles/density", "/particles/angle", "/particles/omega", "/walls/a", "/walls/b"};
      const std::string ds = required[pick(required.size())];
      edit(in, [&](hid_t f) { H5Ldelete(f, ds.c_str(), H5P_DEFAULT); });
      c.rule = "missing " + ds;
    } else if (family == "reshape") {
      std::vector<std::string> sets{"/particles/id", "/particles/position", "/particles/velocity", "/particles/radius",
                                    "/particles/density", "/walls/a", "/walls/b"};
      h5::Handle f0 = h5::open_file(in.string());
      if (h5::exists(f0, "/bonds/breaks/position")) sets.push_back("/bonds/breaks/position");
      if (stage_of_base == "shake-continued") for (const char* s : {"/fluid/porosity", "/fluid/density", "/fluid/face_velocity_x"}) sets.push_back(s);
      f0 = {};
      const std::string ds = sets[pick(sets.size())];
      const int how = static_cast<int>(pick(3));
      edit(in, [&](hid_t f) {
        std::vector<hsize_t> dims;
        auto v = read_all(f, ds, dims);
        h5::Handle d(H5Dopen2(f, ds.c_str(), H5P_DEFAULT), H5Dclose);
        h5::Handle type(H5Dget_type(d), H5Tclose);
        const hid_t t = H5Tget_class(type) == H5T_FLOAT ? H5T_NATIVE_DOUBLE : H5T_NATIVE_UINT64;
        d = {};
        if (how == 0) {  // half the rows
          dims[0] = std::max<hsize_t>(dims[0] / 2, 1) - (dims[0] == 1 ? 1 : 0);
          std::size_t per = 1;
          for (std::size_t i = 1; i < dims.size(); ++i) per *= dims[i];
          v.resize(dims[0] * per);
        } else if (how == 1 && dims.size() == 2) {  // (M, 0)
          dims[1] = 0;
          v.clear();
        } else {  // one extra column or element
          if (dims.size() == 2) {
            std::vector<double> w;
            for (hsize_t r = 0; r < dims[0]; ++r) {
              for (hsize_t q = 0; q < dims[1]; ++q) w.push_back(v[r * dims[1] + q]);
              w.push_back(0.0);
            }
            dims[1] += 1;
            v = w;
          } else {
            dims[0] += 1;
            v.push_back(v.empty() ? 0.0 : v.back() + 1);
          }
        }
        replace(f, ds, v, dims, t);
      });
      c.rule = "wrong shape of " + ds;
    } else if (family == "value") {
      struct Bad { const char* ds; std::vector<double> values; };
      static const std::vector<Bad> bad{{"/particles/position", {NAN, INFINITY, -INFINITY}},
                                        {"/particles/velocity", {NAN, INFINITY}},
                                        {"/particles/radius", {NAN, INFINITY, 0.0, -0.004, 1e-30, 1e3}},
                                        {"/particles/density", {NAN, 0.0, -2600.0}},
                                        {"/particles/omega", {NAN}},
                                        {"/particles/angle", {INFINITY}},
                                        {"/walls/a", {NAN, INFINITY}},
                                        {"/walls/b", {INFINITY}}};
      const Bad& choice = bad[pick(bad.size())];
      const double value = choice.values[pick(choice.values.size())];
      edit(in, [&](hid_t f) {
        std::vector<hsize_t> dims;
        auto v = read_all(f, choice.ds, dims);
        v[pick(v.size())] = value;
        h5::Handle d(H5Dopen2(f, choice.ds, H5P_DEFAULT), H5Dclose);
        H5Dwrite(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
      });
      c.rule = std::string(choice.ds) + " = " + std::to_string(value);
    } else if (family == "root") {
      struct Bad { const char* name; double value; };
      static const std::vector<Bad> bad{{"gravity", NAN}, {"gravity", -9.81}, {"gravity", 1e9}, {"scale_N", 0.0},
                                        {"scale_N", NAN}, {"scale_N", -1.0}, {"time", NAN}, {"time", -1.0},
                                        {"format_version", 99.0}, {"format_version", 1.5}};
      const Bad& choice = bad[pick(bad.size())];
      edit(in, [&](hid_t f) { set_attr(f, choice.name, choice.value); });
      c.rule = std::string("root ") + choice.name + " = " + std::to_string(choice.value);
    } else if (family == "ids") {
      const int how = static_cast<int>(pick(3));
      edit(in, [&](hid_t f) {
        std::vector<hsize_t> dims;
        auto v = read_all(f, "/particles/id", dims);
        if (how == 0) { v[1] = v[0]; replace(f, "/particles/id", v, dims, H5T_NATIVE_UINT64); }
        else if (how == 1) { v[0] = -5; replace(f, "/particles/id", v, dims, H5T_NATIVE_INT64); }
        else { for (auto& x : v) x += 0.5; replace(f, "/particles/id", v, dims, H5T_NATIVE_DOUBLE); }
      });
      c.rule = how == 0 ? "duplicate id" : (how == 1 ? "negative id" : "ids not whole numbers");
    } else if (family == "overlap") {
      edit(in, [&](hid_t f) {
        std::vector<hsize_t> dims;
        auto pos = read_all(f, "/particles/position", dims);
        const std::size_t i = pick(dims[0] - 1);
        pos[2 * (i + 1)] = pos[2 * i] + 1e-4;
        pos[2 * (i + 1) + 1] = pos[2 * i + 1];
        h5::Handle d(H5Dopen2(f, "/particles/position", H5P_DEFAULT), H5Dclose);
        H5Dwrite(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, pos.data());
      });
      c.rule = "two disks on top of each other";
    } else if (family == "huge") {
      // postprocess does not read the walls: for it a huge /walls/a is an unused dataset, not an error.
      const std::vector<std::string> sets = stage_of_base == "shake"
                                                ? std::vector<std::string>{"/particles/id", "/particles/radius"}
                                                : std::vector<std::string>{"/particles/id", "/particles/radius", "/walls/a"};
      const std::string ds = sets[pick(sets.size())];
      edit(in, [&](hid_t f) {
        H5Ldelete(f, ds.c_str(), H5P_DEFAULT);
        const hsize_t dims[2] = {hsize_t{1} << 29, 2};
        h5::Handle s(H5Screate_simple(ds == "/walls/a" ? 2 : 1, dims, nullptr), H5Sclose);
        h5::Handle d(H5Dcreate2(f, ds.c_str(), H5T_NATIVE_DOUBLE, s, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Dclose);
      });
      c.rule = ds + " claiming 2^29 rows";
    }
    return c;
  }

 private:
  struct Base { std::string name; fs::path file; std::string command; };
  std::size_t pick(std::size_t n) { return n ? std::uniform_int_distribution<std::size_t>(0, n - 1)(rng_) : 0; }
  double uniform(double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng_); }

  void mutate_checkpoint(Case& c) {
    const int how = static_cast<int>(pick(8));
    const auto shorten = [&](const char* ds, std::size_t keep) {
      edit(c.input, [&](hid_t f) {
        std::vector<hsize_t> dims;
        auto v = read_all(f, ds, dims);
        v.resize(std::min(keep, v.size()));
        replace(f, ds, v, {static_cast<hsize_t>(v.size())}, H5T_NATIVE_DOUBLE);
      });
    };
    switch (how) {
      case 0: shorten("/checkpoint/external/ux", 0); c.rule = "checkpoint external/ux empty"; break;
      case 1: shorten("/checkpoint/external/drag_rate", 3); c.rule = "checkpoint external/drag_rate short"; break;
      case 2: shorten("/checkpoint/monitor_origin", 0); c.rule = "checkpoint monitor_origin empty"; break;
      case 3: shorten("/checkpoint/fluid/u", 7); c.rule = "checkpoint fluid/u off the grid"; break;
      case 4:
        edit(c.input, [&](hid_t f) { set_attr(h5::open_group(f, "/checkpoint"), "next_history_time", -1e9); });
        c.rule = "checkpoint next_history_time -1e9";
        break;
      case 5:
        edit(c.input, [&](hid_t f) {
          auto g = h5::open_group(f, "/checkpoint");
          const uint64_t total = h5::read_uint_attribute(g, "steps_total");
          H5Adelete(g, "steps_done");
          h5::write_uint_attribute(g, "steps_done", total + 5);
        });
        c.rule = "checkpoint steps_done > steps_total";
        break;
      case 6: fs::resize_file(c.input, fs::file_size(c.input) / 2); c.rule = "truncated checkpoint"; break;
      default:
        edit(c.input, [&](hid_t f) { H5Adelete(h5::open_group(f, "/checkpoint"), "complete"); });
        c.rule = "incomplete checkpoint";
    }
  }

  void mutate_case(Case& c, const fs::path& cfg) {
    std::string text = case_text_;
    const int how = static_cast<int>(pick(6));
    const auto section_add = [&](const std::string& line) {
      const auto at = text.find("[consolidate]");
      text.insert(at == std::string::npos ? text.size() : at, line + "\n");
    };
    switch (how) {
      case 0: text += "\n[shake-couple]\nno_such_key = 1\n"; c.rule = "unknown key"; break;
      case 1: text += "\n[shake-couple]\nduration = true\n"; c.rule = "a boolean for a number"; break;
      case 2: text += "\n[shake-couple]\nfluid_nx = nan\n"; c.rule = "nan for an integer"; break;
      case 3: text += "\n[shake-couple]\nduration = \n"; c.rule = "empty value"; break;
      case 4: text += "\n[shake-couple]\nthis line has no equals sign\n"; c.rule = "not key = value"; break;
      default: section_add("# a comment the parser must skip"); text += "\n[shake-couple]\nmax_fluid_speed = 1e3\n"; c.rule = ""; break;
    }
    std::ofstream(cfg) << text;
    c.command = bin("shake-couple") + " --config " + cfg.string() + " --in " + (fx_ / "consolidate.h5").string() +
                " --out OUT --duration 0.05 --fluid_x0 -0.1 --fluid_width 0.6 --fluid_height 0.30 --fluid_ny 10 --threads 1";
    if (how != 2) c.command += " --fluid_nx 20";
  }

  fs::path fx_, work_, shake_, ckpt_;
  std::string ckpt_cmd_, case_text_;
  std::vector<Base> bases_;
  std::mt19937_64 rng_;
};

}  // namespace

int main(int argc, char** argv) {
  long count = 1100, timeout = 60;
  uint64_t seed = 1;
  fs::path work = fs::temp_directory_path() / "mhslide-fuzz";
  std::string table;
  for (int k = 1; k + 1 < argc; k += 2) {
    const std::string a = argv[k], v = argv[k + 1];
    if (a == "--count") count = std::stol(v);
    else if (a == "--seed") seed = std::stoull(v);
    else if (a == "--timeout") timeout = std::stol(v);
    else if (a == "--work") work = v;
    else if (a == "--table") table = v;
    else if (a == "--bin") g_bin_dir = v;
    else { std::fprintf(stderr, "fuzz-inputs: unknown option %s\n", a.c_str()); return 2; }
  }
  fs::create_directories(work);
  work = fs::absolute(work);  // each run starts in its own folder: every path handed over is absolute
  Generator gen(testing::tiny_slope_dir(), work, seed);
  gen.prepare();
  std::map<std::string, Outcome> by_family;
  Outcome total;
  for (long k = 0; k < count; ++k) {
    Case c = gen.next(k);
    const fs::path run_dir = c.checkpoint ? gen.checkpoint_dir() : work / ("run-" + std::to_string(k));
    fs::remove_all(run_dir);
    fs::create_directories(run_dir);
    const fs::path out = run_dir / (c.command.find("postprocess") != std::string::npos ? "figures" : "out.h5");
    std::string cmd = c.command;
    cmd.replace(cmd.find("OUT"), 3, out.string());
    fs::path watched = c.input;
    if (c.checkpoint) {  // the mutated file is --out's checkpoint
      watched = run_dir / "out.checkpoint.h5";
      fs::copy_file(c.input, watched);
    }
    const std::string before = slurp(watched);
    const fs::path log = run_dir / "log.txt";
    const int status = std::system(("cd " + run_dir.string() + " && timeout -s KILL " + std::to_string(timeout) + " " + cmd +
                                    " > " + log.string() + " 2>&1").c_str());
    const int rc = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    if (!fs::exists(log) || slurp(log).find("sh: ") == 0) {  // the shell itself failed: a harness error, not a tool's exit
      std::fprintf(stderr, "fuzz-inputs: could not run %s (see %s)\n", cmd.c_str(), log.c_str());
      return 1;
    }
    Outcome& o = by_family[c.family];
    for (Outcome* t : {&o, &total}) {
      ++t->inputs;
      if (rc == 0) ++t->exit0;
      else if (rc == 1) ++t->exit1;
      else if (rc == 2) ++t->exit2;
      else if (rc == 137) ++t->timeouts;
      else if (rc > 128) ++t->signals;
      else ++t->other;
    }
    std::string why;
    if (rc == 137) why = "time-out";
    else if (rc > 128) why = "signal " + std::to_string(rc - 128);
    else if (!c.rule.empty() && rc != 2) why = "exit " + std::to_string(rc) + " for an invalid input";
    const bool modified = !(c.checkpoint && rc == 0) && slurp(watched) != before;  // a finished resume deletes its checkpoint
    if (modified) why += std::string(why.empty() ? "" : "; ") + "input modified";
    long left = 0;
    for (const auto& e : fs::recursive_directory_iterator(run_dir)) {
      const std::string name = e.path().filename().string();
      if (name.find(".tmp.") != std::string::npos) ++left;
      else if (rc == 2 && e.path() != log && e.path() != watched) ++left;  // a refused run writes nothing
    }
    if (left) why += std::string(why.empty() ? "" : "; ") + std::to_string(left) + " file(s) left";
    if (!why.empty()) {
      for (Outcome* t : {&o, &total}) {
        if (why.find("invalid") != std::string::npos) ++t->invalid_accepted;
        if (modified) ++t->modified;
        if (left) ++t->litter;
      }
      if (fs::exists(c.input) && !c.checkpoint) fs::copy_file(c.input, run_dir / ("input" + c.input.extension().string()));
      const std::string line = c.family + " [" + (c.rule.empty() ? "none" : c.rule) + "]: " + why + " (" + run_dir.string() + ")";
      total.failures.push_back(line);
      std::fprintf(stderr, "FAIL %s\n", line.c_str());
    } else {
      fs::remove_all(run_dir);
    }
    fs::remove(c.input);
    if ((k + 1) % 50 == 0) std::fprintf(stderr, "fuzz-inputs: %ld of %ld, %zu failed\n", k + 1, count, total.failures.size());
  }
  std::ostringstream t;
  t << "| family | inputs | exit 0 | exit 1 | exit 2 | signals | time-outs | invalid accepted | inputs modified | files left |\n"
       "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
  auto row = [&](const std::string& name, const Outcome& o) {
    t << "| " << name << " | " << o.inputs << " | " << o.exit0 << " | " << o.exit1 << " | " << o.exit2 << " | " << o.signals << " | "
      << o.timeouts << " | " << o.invalid_accepted << " | " << o.modified << " | " << o.litter << " |\n";
  };
  for (const auto& [name, o] : by_family) row(name, o);
  row("**all**", total);
  std::printf("%s", t.str().c_str());
  std::printf("fuzz-inputs: %ld inputs (seed %llu, time limit %ld s), %zu failed\n", count, (unsigned long long)seed, timeout,
              total.failures.size());
  if (!table.empty()) std::ofstream(table) << t.str();
  return total.failures.empty() ? 0 : 1;
}
