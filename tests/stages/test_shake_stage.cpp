// shake-couple end to end on the shared tiny slope: base shaking with the fluid on, the study's
// monitoring histories, checkpoints and --resume (bit for bit on one thread), refusal of a
// corrupted or foreign checkpoint.
#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>

#include <hdf5.h>
#include <signal.h>
#include <unistd.h>

#include "io/hdf5.hpp"
#include "stage_helpers.hpp"
#include "tiny_slope.hpp"

using namespace mhslide;
using namespace mhslide::testing;
namespace fs = std::filesystem;

namespace {
// The tiny slope's box is 0.40 m wide from x = 0; sea level 0.30 m. Cells of about 4 d50.
std::string shake_options(const std::string& in, const std::string& out) {
  return bin("shake-couple") + " --in " + in + " --out " + out +
         " --fluid_x0 -0.1 --fluid_width 0.6 --fluid_height 0.30 --fluid_nx 20 --fluid_ny 10 --threads 1"
         " --duration 2 --frame_times 1";
}
// The same /history columns in both files, each equal to the bit (NaN included).
void check_same_history(hid_t a, hid_t b) {
  const auto names = h5::child_names(a, "/history");
  CHECK(names == h5::child_names(b, "/history"));
  for (const auto& n : names) {
    const auto va = h5::read_1d<double>(a, "/history/" + n), vb = h5::read_1d<double>(b, "/history/" + n);
    INFO("/history/" << n);
    REQUIRE(va.size() == vb.size());
    CHECK(std::memcmp(va.data(), vb.data(), va.size() * sizeof(double)) == 0);
  }
}
std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}
}  // namespace

TEST_CASE("shake-couple: the study's input drives the box; histories and frames in the contract's layout", "[stage]") {
  const auto dir = tiny_slope_dir();
  const auto work = scratch("shake");
  const std::string in = (dir / "consolidate.h5").string(), out = (work / "shake.h5").string();
  REQUIRE(run(shake_options(in, out), (work / "log").string()) == 0);
  auto f = h5::open_file(out);
  for (const char* name : {"time", "max_particle_speed", "input_acc", "acc_A", "acc_B", "disp_C", "disp_D",
                           "mh_bonds_intact_fraction", "excess_pressure_min", "excess_pressure_max", "energy_kinetic",
                           "energy_elastic", "energy_work_gravity", "energy_work_walls", "energy_work_fluid",
                           "energy_dashpot", "energy_friction", "energy_hysteresis", "energy_bond_breakage"})
    CHECK(h5::exists(f, std::string("/history/") + name));
  const auto t = h5::read_1d<double>(f, "/history/time");
  const auto a = h5::read_1d<double>(f, "/history/input_acc_nominal");
  const auto x = h5::read_1d<double>(f, "/history/base_displacement");
  REQUIRE(t.size() > 100);
  // 2 s prototype of the 15-cycle ramp: 6 cycles, whose largest peak (at 5.75 cycles) is 5.75/15 of 0.5 g
  // (N = 1000), sampled at history_interval_shaking = 1e-5 s (30 samples a cycle: within 0.6 % of it).
  double peak = 0, xpeak = 0;
  for (std::size_t k = 0; k < a.size(); ++k) { peak = std::max(peak, std::fabs(a[k])); xpeak = std::max(xpeak, std::fabs(x[k])); }
  CHECK(peak == Approx(0.5 * 9.81 * 1000 * 5.75 / 15.0).epsilon(0.01));
  CHECK(xpeak == Approx(peak / std::pow(2 * 3.14159265358979 * 3000, 2)).epsilon(0.02));
  // Frames at the start, at 1 s prototype and at the end, with the fluid fields and the intact bonds.
  const auto frames = h5::child_names(f, "/frames");
  REQUIRE(frames.size() == 3);
  for (const auto& k : frames) {
    const std::string g = "/frames/" + k;
    CHECK(h5::exists(f, g + "/fluid/excess_pressure"));
    CHECK(h5::exists(f, g + "/fluid/velocity"));
    CHECK(h5::exists(f, g + "/fluid/porosity"));
    CHECK(h5::exists(f, g + "/bonds/i"));
  }
  CHECK(h5::read_double_attribute(h5::open_group(f, "/frames/000001"), "time") == Approx(1e-3).margin(3e-6));
  CHECK_FALSE(fs::exists(work / "shake.checkpoint.h5"));
  fs::remove_all(work);
}

TEST_CASE("shake-couple --resume continues a checkpoint bit for bit; corrupted or foreign checkpoints are refused", "[stage]") {
  const auto dir = tiny_slope_dir();
  const auto work = scratch("resume");
  const std::string in = (dir / "consolidate.h5").string();
  const std::string whole = (work / "whole.h5").string(), parts = (work / "parts.h5").string();
  const std::string ckpt = (work / "parts.checkpoint.h5").string();
  REQUIRE(run(shake_options(in, whole) + " --checkpoint_every_steps 500", (work / "log.whole").string()) == 0);
  // Interrupted after its first checkpoint, then resumed by the same command.
  REQUIRE(run(shake_options(in, parts) + " --checkpoint_every_steps 500 --stop_after_checkpoint", (work / "log.1").string()) == 0);
  REQUIRE(fs::exists(ckpt));
  CHECK_FALSE(fs::exists(parts));
  REQUIRE(run(shake_options(in, parts) + " --checkpoint_every_steps 500 --resume", (work / "log.2").string()) == 0);
  CHECK(slurp((work / "log.2").string()).find("resuming from") != std::string::npos);
  CHECK_FALSE(fs::exists(ckpt));
  {
    auto a = h5::open_file(whole), b = h5::open_file(parts);
    for (const char* d : {"/particles/position", "/particles/velocity"}) {
      const auto va = h5::read_2d<double>(a, d).data, vb = h5::read_2d<double>(b, d).data;
      REQUIRE(va.size() == vb.size());
      CHECK(va == vb);  // bit for bit
    }
    CHECK(h5::read_1d<double>(a, "/particles/omega") == h5::read_1d<double>(b, "/particles/omega"));
    // Every /history column, NaN included, to the bit: the first row after the resume too (its
    // magnus_max_ratio was 0.0 before the coupling's measures were checkpointed; issue 17).
    check_same_history(a, b);
    CHECK(h5::read_2d<double>(a, "/fluid/excess_pressure").data == h5::read_2d<double>(b, "/fluid/excess_pressure").data);
    CHECK(h5::child_names(a, "/frames") == h5::child_names(b, "/frames"));
  }
  // stop_at cuts a run at a prototype time (a long run split over sessions): the checkpoint holds the
  // frames so far and is a state file of its own; --resume (without stop_at) gives the same result.
  const std::string cut_at = (work / "at.h5").string(), at_ckpt = (work / "at.checkpoint.h5").string();
  REQUIRE(run(shake_options(in, cut_at) + " --checkpoint_every_steps 500 --stop_at 1.2", (work / "log.at1").string()) == 0);
  REQUIRE(fs::exists(at_ckpt));
  CHECK_FALSE(fs::exists(cut_at));
  {
    auto c = h5::open_file(at_ckpt);
    const double t_stop = h5::read_double_attribute(c, "time");
    CHECK(t_stop >= 1.2e-3 - 1e-9);
    CHECK(t_stop < 1.2e-3 + 1e-4);  // the next fluid-step boundary (n_c of a few DEM steps)
    CHECK(h5::child_names(c, "/frames").size() == 2);  // the start and 1 s
  }
  REQUIRE(run(shake_options(in, cut_at) + " --checkpoint_every_steps 500 --resume", (work / "log.at2").string()) == 0);
  {
    auto a = h5::open_file(whole), b = h5::open_file(cut_at);
    CHECK(h5::read_2d<double>(a, "/particles/position").data == h5::read_2d<double>(b, "/particles/position").data);
    CHECK(h5::read_1d<double>(a, "/history/max_particle_speed") == h5::read_1d<double>(b, "/history/max_particle_speed"));
  }
  // A truncated checkpoint is refused with exit 2, naming the checkpoint; nothing is written.
  const std::string cut = (work / "cut.h5").string(), cut_ckpt = (work / "cut.checkpoint.h5").string();
  REQUIRE(run(shake_options(in, cut) + " --checkpoint_every_steps 500 --stop_after_checkpoint", (work / "log.3").string()) == 0);
  REQUIRE(fs::exists(cut_ckpt));
  fs::resize_file(cut_ckpt, fs::file_size(cut_ckpt) / 2);
  CHECK(run(shake_options(in, cut) + " --checkpoint_every_steps 500 --resume", (work / "log.4").string()) == 2);
  CHECK(slurp((work / "log.4").string()).find("checkpoint") != std::string::npos);
  CHECK_FALSE(fs::exists(cut));
  // A checkpoint of another command (another history interval) is refused too.
  fs::remove(cut_ckpt);
  REQUIRE(run(shake_options(in, cut) + " --checkpoint_every_steps 500 --stop_after_checkpoint", (work / "log.5").string()) == 0);
  CHECK(run(shake_options(in, cut) + " --checkpoint_every_steps 500 --resume --history_interval 2e-4", (work / "log.6").string()) == 2);
  CHECK(slurp((work / "log.6").string()).find("other inputs or options") != std::string::npos);
  fs::remove_all(work);
}

TEST_CASE("shake-couple reads a false flag from the case file (energy_ledger = false books the kinetic energy only)", "[stage]") {
  const auto dir = tiny_slope_dir();
  const auto work = scratch("shake-flag");
  const std::string in = (dir / "consolidate.h5").string(), out = (work / "s.h5").string();
  const std::string cfg = (work / "case.toml").string();
  std::ofstream(cfg) << "[shake-couple]\nenergy_ledger = false\nstatic_buoyancy = true\n";
  REQUIRE(run(shake_options(in, out) + " --config " + cfg, (work / "log").string()) == 0);
  auto f = h5::open_file(out);
  CHECK(h5::exists(f, "/history/energy_kinetic"));
  CHECK_FALSE(h5::exists(f, "/history/energy_dashpot"));
  CHECK_FALSE(h5::exists(f, "/history/energy_residual"));
  fs::remove_all(work);
}

TEST_CASE("shake-couple refuses a checkpoint whose own numbers are impossible, a zero duration and duration = true, with exit 2", "[stage]") {
  // Each of these crashed, hung or ran at once before (issue 17): an empty external/ux or a short
  // drag_rate (read past the end), an empty monitor_origin, next_history_time = -1e9 (rows added
  // for ever), steps_done above steps_total (--out written at once), --duration 0 (SIGSEGV on the
  // empty history), and duration = true in a case file ("Value --config not in range").
  const auto dir = tiny_slope_dir();
  const auto work = scratch("shake-damaged-checkpoint");
  const std::string in = (dir / "consolidate.h5").string(), out = (work / "s.h5").string();
  const std::string ckpt = (work / "s.checkpoint.h5").string(), kept = (work / "kept.h5").string();
  REQUIRE(run(shake_options(in, out) + " --checkpoint_every_steps 500 --stop_after_checkpoint", (work / "log.0").string()) == 0);
  REQUIRE(fs::exists(ckpt));
  fs::copy_file(ckpt, kept);
  const auto spoil = [&](const std::string& what, const std::function<void(hid_t)>& edit) {
    fs::copy_file(kept, ckpt, fs::copy_options::overwrite_existing);
    {
      h5::Handle f(H5Fopen(ckpt.c_str(), H5F_ACC_RDWR, H5P_DEFAULT), H5Fclose);
      h5::Handle g = h5::open_group(f, "/checkpoint");
      edit(g);
    }
    const std::string log = (work / ("log." + what)).string();
    CHECK(run(shake_options(in, out) + " --checkpoint_every_steps 500 --resume", log) == 2);
    const std::string text = slurp(log);
    INFO(what << ": " << text);
    CHECK(text.find("checkpoint") != std::string::npos);
    CHECK_FALSE(fs::exists(out));
  };
  const auto replace = [](hid_t g, const char* name, std::size_t keep) {
    auto v = h5::read_1d<double>(g, name);
    v.resize(std::min(keep, v.size()));
    H5Ldelete(g, name, H5P_DEFAULT);
    h5::write_1d(g, name, v);
  };
  const auto set_attr = [](hid_t g, const char* name, auto value) {
    H5Adelete(g, name);
    h5::write_attribute(g, name, value);
  };
  spoil("ux", [&](hid_t g) { replace(g, "external/ux", 0); });
  spoil("drag", [&](hid_t g) { replace(g, "external/drag_rate", 3); });
  spoil("origin", [&](hid_t g) { replace(g, "monitor_origin", 0); });
  spoil("history-time", [&](hid_t g) { set_attr(g, "next_history_time", -1e9); });
  spoil("steps", [&](hid_t g) {
    const uint64_t total = h5::read_uint_attribute(g, "steps_total");
    set_attr(g, "steps_done", total + 5);
  });
  spoil("fluid-u", [&](hid_t g) { replace(g, "fluid/u", 7); });
  // The untouched checkpoint still resumes.
  fs::copy_file(kept, ckpt, fs::copy_options::overwrite_existing);
  CHECK(run(shake_options(in, out) + " --checkpoint_every_steps 500 --resume", (work / "log.ok").string()) == 0);
  // A shaken state continues its fluid from /fluid; with half the porosity rows it is refused (it
  // was read past its end before).
  const std::string half = (work / "half.h5").string();
  fs::copy_file(out, half);
  fs::remove(out);
  {
    h5::Handle f(H5Fopen(half.c_str(), H5F_ACC_RDWR, H5P_DEFAULT), H5Fclose);
    auto eps = h5::read_2d<double>(f, "/fluid/porosity");
    eps.data.resize(eps.data.size() / 2);
    H5Ldelete(f, "/fluid/porosity", H5P_DEFAULT);
    h5::write_2d(f, "/fluid/porosity", eps.data, eps.cols);
  }
  CHECK(run(shake_options(half, out), (work / "log.half").string()) == 2);
  CHECK(slurp((work / "log.half").string()).find("/fluid/porosity has shape (5, 20), not (10, 20)") != std::string::npos);
  CHECK_FALSE(fs::exists(out));
  // A zero duration and a boolean for a number: one line naming the cause.
  std::string zero = shake_options(in, out);
  zero.replace(zero.find("--duration 2"), 12, "--duration 0");
  CHECK(run(zero, (work / "log.d0").string()) == 2);
  CHECK(slurp((work / "log.d0").string()).find("shorter than one DEM step") != std::string::npos);
  const std::string cfg = (work / "bool.toml").string();
  std::ofstream(cfg) << "[shake-couple]\nfluid_nx = 20\nduration = true\n";
  CHECK(run(bin("shake-couple") + " --config " + cfg + " --in " + in + " --out " + out, (work / "log.bool").string()) == 2);
  CHECK(slurp((work / "log.bool").string()).find("duration = true, but duration takes a value") != std::string::npos);
  CHECK_FALSE(fs::exists(out));
  fs::remove_all(work);
}

TEST_CASE("shake-couple --fluid off takes the static buoyancy's sea water from --fluid_density", "[stage]") {
  // Before, the fluid-off buoyancy kept the library's 1000 kg/m^3 whatever the options said (issue
  // 16). From the tiny slope's equilibrium under 1000 kg/m^3, water of 2000 kg/m^3 adds an upward
  // (2000 - 1000) g V per disk: the disks' mean vertical velocity grows at (1000 / rho_s) g until the
  // base contacts have unloaded, which takes longer than the 5e-5 s (model) run here (measured:
  // 92 % of the free rate), so it must lie within 80-105 % of (1000 / rho_s) g t; the default water
  // leaves the packing at rest (under 1 % of that).
  const auto dir = tiny_slope_dir();
  const auto work = scratch("shake-buoyancy");
  const std::string in = (dir / "consolidate.h5").string();
  const auto mean_vy = [&](const std::string& extra, double& t, double& rho_s) {
    const std::string out = (work / "s.h5").string();
    REQUIRE(run(bin("shake-couple") + " --in " + in + " --out " + out + " --fluid off --shaking off --duration 0.05 --threads 1" + extra,
                (work / "log").string()) == 0);
    auto f = h5::open_file(out);
    const auto v = h5::read_2d<double>(f, "/particles/velocity");
    const auto r = h5::read_1d<double>(f, "/particles/radius");
    const auto rho = h5::read_1d<double>(f, "/particles/density");
    double mv = 0, m = 0;
    for (std::size_t i = 0; i < r.size(); ++i) {
      mv += rho[i] * r[i] * r[i] * v(i, 1);
      m += rho[i] * r[i] * r[i];
    }
    t = h5::read_double_attribute(f, "time");
    rho_s = m / [&] { double a = 0; for (double x : r) a += x * x; return a; }();
    f = {};
    fs::remove(out);
    return mv / m;
  };
  double t = 0, rho_s = 0;
  const double at_rest = mean_vy("", t, rho_s);
  const double heavy = mean_vy(" --fluid_density 2000", t, rho_s);
  const double free_rate = (2000.0 - 1000.0) / rho_s * 9810.0 * t;
  INFO("mean vy " << at_rest << " / " << heavy << " m/s, free rate " << free_rate << " m/s at t = " << t << " s");
  CHECK(std::fabs(at_rest) < 0.01 * free_rate);
  CHECK(heavy > 0.80 * free_rate);
  CHECK(heavy < 1.05 * free_rate);
  fs::remove_all(work);
}

TEST_CASE("no tool loses a user's file: --out as the case file, a folder, empty, or --in as --out's own checkpoint exit 2 before any work", "[stage]") {
  // Before (issue 17): --out case.toml overwrote the case file; a folder or "" as --out ran the whole
  // stage and only then failed to rename; --in s.checkpoint.h5 --out s.h5 deleted its input on success.
  const auto dir = tiny_slope_dir();
  const auto work = scratch("lose-nothing");
  const std::string in = (dir / "consolidate.h5").string(), cfg = (work / "case.toml").string();
  const std::string text = "[shake-couple]\nduration = 2\n";
  std::ofstream(cfg) << text;
  const auto refused = [&](const std::string& args, const std::string& expected) {
    const std::string log = (work / "log").string();
    CHECK(run(bin("shake-couple") + " --config " + cfg + " " + args + " --threads 1", log) == 2);
    const std::string said = slurp(log);
    INFO(args << ": " << said);
    CHECK(said.find(expected) != std::string::npos);
    CHECK(slurp(cfg) == text);
  };
  refused("--in " + in + " --out " + cfg, "is the case file");
  // Every tool shares the check (tool_runner): the case file as --out, and a symlink to the input.
  const std::string all = (work / "all.toml").string();
  const std::string all_text = "[deposit]\n[carve-slope]\n[consolidate]\n[calibrate-biaxial]\n[shake-couple]\n";
  std::ofstream(all) << all_text;
  for (const auto& [tool, input] : std::vector<std::pair<std::string, std::string>>{
           {"deposit", ""}, {"carve-slope", "deposit.h5"}, {"consolidate", "carve.h5"}, {"calibrate-biaxial", ""},
           {"shake-couple", "consolidate.h5"}}) {
    const std::string log = (work / "log.tool").string();
    const std::string with_in = input.empty() ? "" : " --in " + (dir / input).string();
    CHECK(run(bin(tool) + " --config " + all + with_in + " --out " + all, log) == 2);
    INFO(tool << ": " << slurp(log));
    CHECK(slurp(log).find("is the case file") != std::string::npos);
    CHECK(slurp(all) == all_text);
  }
  for (const auto& [tool, input] : std::vector<std::pair<std::string, std::string>>{
           {"carve-slope", "deposit.h5"}, {"consolidate", "carve.h5"}, {"shake-couple", "consolidate.h5"}}) {
    const std::string copy = (work / input).string(), link = (work / ("link-" + input)).string();
    fs::copy_file(dir / input, copy);
    fs::create_symlink(copy, link);
    const std::string bytes = slurp(copy);
    const std::string log = (work / "log.link").string();
    CHECK(run(bin(tool) + " --in " + copy + " --out " + link + " --threads 1", log) == 2);
    INFO(tool << ": " << slurp(log));
    CHECK(slurp(log).find("is the input file") != std::string::npos);
    CHECK(slurp(copy) == bytes);
  }
  fs::create_directories(work / "adir");
  refused("--in " + in + " --out " + (work / "adir").string(), "is a folder");
  refused("--in " + in + " --out " + (work / "adir").string() + "/", "is a folder");
  refused("--in " + in + " --out ''", "--out is empty");
  // A checkpoint as --in of the run that would delete it.
  const std::string out = (work / "s.h5").string(), ckpt = (work / "s.checkpoint.h5").string();
  REQUIRE(run(shake_options(in, out) + " --checkpoint_every_steps 500 --stop_after_checkpoint", (work / "log.0").string()) == 0);
  REQUIRE(fs::exists(ckpt));
  const auto size = fs::file_size(ckpt);
  refused("--in " + ckpt + " --out " + out, "is the checkpoint of --out");
  CHECK(fs::file_size(ckpt) == size);
  CHECK_FALSE(fs::exists(out));
  fs::remove_all(work);
}

TEST_CASE("a seeded slice of the hostile-input harness: no signal, no time-out, every invalid input refused with exit 2, nothing modified or left", "[stage]") {
  // 44 inputs, four of each mutation family (truncations, flipped bytes, dropped and mis-shaped
  // datasets, NaN/inf/negative values, root attributes, ids, overlaps, huge headers, damaged
  // checkpoints, broken case files); the full target is make -f Makefile.cases fuzz (docs/reliability.md).
  const auto work = scratch("fuzz-slice");
  const std::string log = (work / "log").string();
  const int rc = run(bin("fuzz-inputs") + " --count 44 --seed 1 --timeout 60 --work " + (work / "w").string(), log);
  INFO(slurp(log));
  CHECK(rc == 0);
  fs::remove_all(work);
}

TEST_CASE("shake-couple stopped three times and killed once still ends bit for bit in every /history column", "[stage]") {
  // Issue 17: a long run is split over sessions, and a session may end with kill -9. Stops after the
  // 1st, 2nd and 3rd checkpoint (each resume stops again at its next one), then a kill -9 while
  // running after a 4th, then a resume to the end: the state and every /history column (NaN
  // included) are those of the uninterrupted run, and no temporary is left.
  const auto dir = tiny_slope_dir();
  const auto work = scratch("resume-many");
  const std::string in = (dir / "consolidate.h5").string();
  const std::string whole = (work / "whole.h5").string(), parts = (work / "parts.h5").string();
  const std::string ckpt = (work / "parts.checkpoint.h5").string();
  const std::string every = " --checkpoint_every_steps 300";
  REQUIRE(run(shake_options(in, whole) + every, (work / "log.whole").string()) == 0);
  REQUIRE(run(shake_options(in, parts) + every + " --stop_after_checkpoint", (work / "log.1").string()) == 0);
  for (int k = 2; k <= 3; ++k)
    REQUIRE(run(shake_options(in, parts) + every + " --resume --stop_after_checkpoint", (work / ("log." + std::to_string(k))).string()) == 0);
  REQUIRE(fs::exists(ckpt));
  // The kill: a resumed run in the background, killed once its next checkpoint is in place.
  const auto written = fs::last_write_time(ckpt);
  const std::string pidfile = (work / "pid").string();
  REQUIRE(std::system(("(" + shake_options(in, parts) + every + " --resume > " + (work / "log.4").string() +
                       " 2>&1 & echo $! > " + pidfile + ")").c_str()) == 0);
  long pid = 0;
  for (int i = 0; i < 400 && pid == 0; ++i) {
    std::ifstream(pidfile) >> pid;
    if (pid == 0) ::usleep(10000);
  }
  REQUIRE(pid > 0);
  bool killed = false;
  for (int i = 0; i < 3000 && !killed; ++i) {  // up to 30 s
    std::error_code ec;
    if (fs::exists(ckpt) && fs::last_write_time(ckpt, ec) != written) {
      ::kill(static_cast<pid_t>(pid), SIGKILL);
      killed = true;
    }
    ::usleep(10000);
  }
  ::usleep(200000);
  if (!killed) WARN("the run ended before its next checkpoint: no kill happened");
  REQUIRE(run(shake_options(in, parts) + every + " --resume", (work / "log.5").string()) == 0);
  auto a = h5::open_file(whole), b = h5::open_file(parts);
  CHECK(h5::read_2d<double>(a, "/particles/position").data == h5::read_2d<double>(b, "/particles/position").data);
  check_same_history(a, b);
  a = {};
  b = {};
  for (const auto& e : fs::directory_iterator(work)) CHECK(e.path().filename().string().find(".tmp.") == std::string::npos);
  fs::remove_all(work);
}

TEST_CASE("shake-couple removes a disk that leaves the fluid domain, logs it and counts it in /history/particles_removed", "[stage]") {
  // A disk beside the box and outside the grid (x = 0.55 m; the grid ends at 0.5 m) feels no water
  // and would fall for ever: it is removed at the first neighbour rebuild, named in the log.
  const auto dir = tiny_slope_dir();
  const auto work = scratch("shake-escape");
  const std::string in = (work / "in.h5").string(), out = (work / "out.h5").string();
  fs::copy_file(dir / "consolidate.h5", in);
  std::size_t n = 0;
  {
    h5::Handle f(H5Fopen(in.c_str(), H5F_ACC_RDWR, H5P_DEFAULT), H5Fclose);
    auto pos = h5::read_2d<double>(f, "/particles/position");
    n = pos.rows;
    pos.data[0] = 0.55;  // disk 0, beside the right wall (x = 0.40 m), above the floor
    pos.data[1] = 0.05;
    h5::Handle d(H5Dopen2(f, "/particles/position", H5P_DEFAULT), H5Dclose);
    H5Dwrite(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, pos.data.data());
    H5Ldelete(f, "/state", H5P_DEFAULT);  // the stored neighbour lists no longer match
  }
  REQUIRE(run(shake_options(in, out) + " --shaking off", (work / "log").string()) == 0);
  const std::string said = slurp((work / "log").string());
  INFO(said);
  CHECK(said.find("left the domain") != std::string::npos);
  auto f = h5::open_file(out);
  CHECK(h5::read_1d<double>(f, "/particles/radius").size() == n - 1);
  CHECK(h5::read_1d<double>(f, "/history/particles_removed").back() == 1.0);
  f = {};
  fs::remove_all(work);
}
