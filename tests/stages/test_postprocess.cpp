// [stage] tests of postprocess, run as an executable on tiny synthetic state files written here
// (a shake-couple-like file with every dataset postprocess draws, a consolidate-like state without
// frames, a calibrate-biaxial-like /results): each figure comes with its script and CSV, the CSV
// numbers are the input's converted to prototype scale, frames.xdmf is well formed with one Grid
// per frame, and a missing or foreign file gives exit 2 and no folder. About a second each.
#include <catch2/catch.hpp>

#include <hdf5.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <algorithm>
#include <map>
#include <tuple>
#include <sstream>
#include <string>
#include <vector>

#include "io/figures.hpp"
#include "io/hdf5.hpp"
#include "stage_helpers.hpp"
#include "tiny_slope.hpp"

using namespace mhslide;
using namespace mhslide::testing;
namespace fs = std::filesystem;

namespace {

constexpr double kN = 100.0;  // scale_N of the synthetic files

void root_attributes(hid_t f, const std::string& stage, double time, double N) {
  h5::write_attribute(f, "format", "mhslide-state");
  h5::write_attribute(f, "format_version", int64_t{1});
  h5::write_attribute(f, "stage", stage);
  h5::write_attribute(f, "time", time);
  h5::write_attribute(f, "gravity", 9.81 * N);
  h5::write_attribute(f, "scale_N", N);
}

// A 10 x 4 block of disks (radius 5 mm, model scale) starting at (x0, 0).
struct Disks {
  std::vector<double> pos, vel, radius, omega, magnus;
  std::vector<int32_t> zone;
  std::vector<uint64_t> id;
  std::size_t n() const { return radius.size(); }
};

Disks disks(double shift, double speed) {
  Disks d;
  for (int j = 0; j < 4; ++j)
    for (int i = 0; i < 10; ++i) {
      const std::size_t k = d.radius.size();
      d.pos.insert(d.pos.end(), {0.005 + 0.01 * i + shift, 0.005 + 0.01 * j});
      d.vel.insert(d.vel.end(), {speed * i / 9.0, 0.0});
      d.radius.push_back(0.005);
      d.omega.push_back(0.1 * i);
      d.zone.push_back(j >= 2 ? 1 : 0);
      d.id.push_back(100 + k);
      d.magnus.push_back(k % 4 == 0 ? 0.08 : 1e-3 * (k + 1));  // 10 of 40 above 0.05: 25 %
    }
  return d;
}

void write_particles(hid_t f, const std::string& g, const Disks& d, bool full_state) {
  h5::write_2d(f, g + "/position", d.pos, 2);
  h5::write_2d(f, g + "/velocity", d.vel, 2);
  h5::write_1d(f, g + "/radius", d.radius);
  h5::write_1d(f, g + "/omega", d.omega);
  h5::write_1d(f, g + "/zone", d.zone);
  h5::write_1d(f, g + "/id", d.id);
  if (full_state) {
    h5::write_1d(f, g + "/angle", std::vector<double>(d.n(), 0.0));
    h5::write_1d(f, g + "/density", std::vector<double>(d.n(), 2600.0));
  } else {
    h5::write_1d(f, g + "/magnus_ratio", d.magnus);
  }
}

// History of the synthetic shake: 11 rows at 1 ms model steps.
std::map<std::string, std::vector<double>> history() {
  std::map<std::string, std::vector<double>> h;
  for (int k = 0; k <= 10; ++k) {
    const double t = 1e-3 * k;
    h["time"].push_back(t);
    h["max_particle_speed"].push_back(0.1 * k);
    h["input_acc"].push_back(0.5 * 9.81 * kN * std::sin(2 * M_PI * 300 * t));
    h["acc_A"].push_back(0.9 * 9.81 * kN * std::sin(2 * M_PI * 300 * t));
    h["acc_B"].push_back(0.8 * 9.81 * kN * std::sin(2 * M_PI * 300 * t));
    h["disp_C"].push_back(1e-3 * k);
    h["disp_D"].push_back(2e-3 * k);
    h["disp_C_y"].push_back(-1e-4 * k);
    h["disp_D_y"].push_back(-2e-4 * k);
    h["mh_bonds_intact_fraction"].push_back(1.0 - 0.01 * k);
    h["excess_pressure_min"].push_back(-1000.0 * k);
    h["excess_pressure_max"].push_back(1500.0 * k);
    h["energy_kinetic"].push_back(1.0 * k);
    h["energy_elastic"].push_back(2.0 + 0.1 * k);
    h["energy_work_gravity"].push_back(0.5 * k);
    h["energy_friction"].push_back(0.2 * k);
    h["energy_residual"].push_back(1e-3 * k);
    h["magnus_fraction_above_005"].push_back(0.25);
  }
  return h;
}

// A shake-couple-like file: root state, /history, two frames with bonds, fluid and F_M/W, the
// fluid grid, the slope profile and a break log (one row of an earlier stage, two of this one).
void write_shake_file(const std::string& path) {
  h5::Handle f = h5::create_file(path);
  root_attributes(f, "shake-couple", 0.01, kN);
  const Disks end = disks(0.002, 0.5);
  write_particles(f, "/particles", end, true);
  for (const auto& [name, v] : history()) h5::write_1d(f, "/history/" + name, v);
  const std::size_t nx = 8, ny = 4;
  for (int k = 0; k < 2; ++k) {
    const std::string g = k == 0 ? "/frames/000000" : "/frames/000001";
    const Disks d = k == 0 ? disks(0.0, 0.0) : end;
    h5::Handle grp = h5::create_group(f, g);
    h5::write_attribute(grp, "time", k == 0 ? 0.0 : 0.01);
    write_particles(f, g + "/particles", d, false);
    // Bonds between horizontal neighbours: MH bonds in the top rows (zone 1), contact bonds below;
    // the second frame has lost two MH bonds.
    std::vector<uint32_t> bi, bj;
    std::vector<int32_t> kind;
    for (int j = 0; j < 4; ++j)
      for (int i = 0; i < 9; ++i) {
        if (k == 1 && j == 3 && i < 2) continue;
        bi.push_back(static_cast<uint32_t>(10 * j + i));
        bj.push_back(static_cast<uint32_t>(10 * j + i + 1));
        kind.push_back(j >= 2 ? 2 : 1);
      }
    std::vector<uint64_t> bi64(bi.begin(), bi.end()), bj64(bj.begin(), bj.end());
    h5::write_1d(f, g + "/bonds/i", bi64);
    h5::write_1d(f, g + "/bonds/j", bj64);
    h5::write_1d(f, g + "/bonds/kind", kind);
    std::vector<double> p(nx * ny), por(nx * ny, 0.4), vel(nx * ny * 2);
    for (std::size_t c = 0; c < nx * ny; ++c) {
      p[c] = (k + 1) * 1000.0 * std::sin(0.7 * c);
      vel[2 * c] = 0.01 * (k + 1);
      vel[2 * c + 1] = 0.005 * std::cos(0.3 * c);
    }
    h5::write_2d(f, g + "/fluid/excess_pressure", p, nx);
    h5::write_2d(f, g + "/fluid/porosity", por, nx);
    const hsize_t dims[3] = {ny, nx, 2};
    h5::Handle space(H5Screate_simple(3, dims, nullptr), H5Sclose);
    h5::Handle fg = h5::open_group(f, g + "/fluid");
    h5::Handle ds(H5Dcreate2(fg, "velocity", H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Dclose);
    H5Dwrite(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, vel.data());
  }
  {
    h5::Handle fl = h5::create_group(f, "/fluid");
    h5::write_attribute(fl, "origin_x", -0.01);
    h5::write_attribute(fl, "origin_y", 0.0);
    h5::write_attribute(fl, "spacing_x", 0.015);
    h5::write_attribute(fl, "spacing_y", 0.015);
    h5::write_attribute(fl, "nx", static_cast<int64_t>(nx));
    h5::write_attribute(fl, "ny", static_cast<int64_t>(ny));
  }
  h5::write_2d(f, "/slope/profile", std::vector<double>{0.0, 0.045, 0.05, 0.045, 0.1, 0.02}, 2);
  h5::write_1d(f, "/bonds/breaks/time", std::vector<double>{0.05, 0.004, 0.008});
  h5::write_2d(f, "/bonds/breaks/position", std::vector<double>{0.01, 0.01, 0.035, 0.035, 0.045, 0.035}, 2);
  h5::write_1d(f, "/bonds/breaks/mode", std::vector<int32_t>{4, 1, 3});
  h5::write_1d(f, "/bonds/breaks/kind", std::vector<int32_t>{1, 2, 2});
  h5::write_1d(f, "/bonds/breaks/i", std::vector<uint64_t>{100, 130, 131});
  h5::write_1d(f, "/bonds/breaks/j", std::vector<uint64_t>{101, 131, 132});
  f.close();
}

// A consolidate-like state: particles, bonds in /contacts, a consolidate /history, no frames.
void write_consolidate_file(const std::string& path) {
  h5::Handle f = h5::create_file(path);
  root_attributes(f, "consolidate", 0.2, 1000.0);
  const Disks d = disks(0.0, 0.01);
  write_particles(f, "/particles", d, true);
  std::vector<uint64_t> ci, cj;
  std::vector<int32_t> kind;
  std::vector<double> kn;
  for (int i = 0; i < 9; ++i) {
    ci.push_back(130 + i);
    cj.push_back(131 + i);
    kind.push_back(2);
    kn.push_back(1e8);
  }
  ci.push_back(100);  // an unbonded contact: not drawn, not counted
  cj.push_back(101);
  kind.push_back(0);
  kn.push_back(0.0);
  h5::write_1d(f, "/contacts/i", ci);
  h5::write_1d(f, "/contacts/j", cj);
  h5::write_1d(f, "/contacts/kind", kind);
  h5::write_1d(f, "/contacts/bond_normal_stiffness", kn);
  h5::write_1d(f, "/history/time", std::vector<double>{0.0, 0.1, 0.2});
  h5::write_1d(f, "/history/gravity", std::vector<double>{4905.0, 9810.0, 9810.0});
  h5::write_1d(f, "/history/unbalanced_ratio", std::vector<double>{0.5, 0.01, 1e-4});
  h5::write_1d(f, "/history/max_particle_speed", std::vector<double>{0.1, 0.01, 0.001});
  f.close();
}

// A calibrate-biaxial-like /results with two saturations and two cycles each.
void write_biaxial_file(const std::string& path) {
  h5::Handle f = h5::create_file(path);
  root_attributes(f, "calibrate-biaxial", 1.0, 1.0);
  write_particles(f, "/particles", disks(0.0, 0.0), true);
  h5::Handle r = h5::create_group(f, "/results");
  h5::write_attribute(r, "confining_stress", 1e6);
  h5::write_attribute(r, "cyclic_amplitude", 0.6e6);
  h5::write_1d(f, "/results/saturations", std::vector<double>{0.0, 50.0});
  for (const std::string g : {"/results/S00", "/results/S50"}) {
    const double k = g == "/results/S00" ? 1.0 : 2.0;
    std::vector<double> eps, q, ev, s3, ct, ce, cq, cqt, du;
    for (int i = 0; i <= 20; ++i) {
      eps.push_back(0.15 * i / 20);
      q.push_back(k * 1e6 * std::tanh(40 * eps.back()));
      ev.push_back(0.01 * eps.back());
      s3.push_back(1e6);
    }
    const int per = 16;
    for (int i = 0; i <= 2 * per; ++i) {
      ct.push_back(0.001 * i);
      cq.push_back(0.6e6 * std::sin(2 * M_PI * i / per));
      cqt.push_back(cq.back());
      ce.push_back(cq.back() / (k * 1e8) + 1e-5 * std::cos(2 * M_PI * i / per));
      du.push_back(1e4 * i);
    }
    h5::write_1d(f, g + "/eps_1", eps);
    h5::write_1d(f, g + "/q", q);
    h5::write_1d(f, g + "/eps_v", ev);
    h5::write_1d(f, g + "/sigma_3", s3);
    h5::write_1d(f, g + "/peak_q", std::vector<double>{k * 1e6});
    h5::write_1d(f, g + "/residual_q", std::vector<double>{0.8 * k * 1e6});
    h5::write_1d(f, g + "/cyclic_time", ct);
    h5::write_1d(f, g + "/cyclic_eps_1", ce);
    h5::write_1d(f, g + "/cyclic_q", cq);
    h5::write_1d(f, g + "/cyclic_q_target", cqt);
    h5::write_1d(f, g + "/cyclic_excess_pore_pressure", du);
    h5::write_1d(f, g + "/E_d", std::vector<double>{k * 1e8, k * 1e8});
    h5::write_1d(f, g + "/damping_ratio", std::vector<double>{0.02, 0.02});
    h5::write_1d(f, g + "/excess_pore_pressure", std::vector<double>{1.6e5, 3.2e5});
    h5::Handle grp = h5::open_group(f, g);
    h5::write_attribute(grp, "cyclic_period_model", 0.016);
  }
  f.close();
}

// A CSV written by postprocess: header names and rows of numbers (empty cells and nan as NaN).
struct Csv {
  std::vector<std::string> names;
  std::vector<std::vector<double>> rows;
  std::vector<double> column(const std::string& name) const {
    std::vector<double> out;
    for (std::size_t c = 0; c < names.size(); ++c)
      if (names[c] == name)
        for (const auto& r : rows) out.push_back(c < r.size() ? r[c] : NAN);
    return out;
  }
};

Csv read_csv(const fs::path& path) {
  Csv c;
  std::ifstream f(path);
  std::string line;
  std::getline(f, line);
  std::stringstream hs(line);
  for (std::string item; std::getline(hs, item, ',');) c.names.push_back(item);
  while (std::getline(f, line)) {
    if (line.empty()) continue;
    std::vector<double> row;
    std::stringstream ls(line);
    for (std::string item; std::getline(ls, item, ',');) row.push_back(item.empty() || item == "nan" ? NAN : std::stod(item));
    c.rows.push_back(row);
  }
  return c;
}

std::string read_text(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

bool non_empty(const fs::path& p) { return fs::exists(p) && fs::file_size(p) > 0; }

// The figure's image (when gnuplot runs), script and data are there and non-empty.
void check_figure(const fs::path& dir, const std::string& stem, const std::string& csv, const std::string& ext = "png") {
  INFO(stem);
  CHECK(non_empty(dir / (stem + ".gp")));
  CHECK(non_empty(dir / csv));
  if (figures::gnuplot_available()) CHECK(non_empty(dir / (stem + "." + ext)));
}

// A small XML check: every tag closes in order; counts the Grids of the time series (the children
// of the temporal collection) and collects the HDF references (the text of HDF DataItems).
bool xml_well_formed(const std::string& x, int& frame_grids, std::vector<std::string>& hdf_refs) {
  std::vector<std::string> stack;
  frame_grids = 0;
  std::size_t pos = 0;
  while ((pos = x.find('<', pos)) != std::string::npos) {
    const std::size_t end = x.find('>', pos);
    if (end == std::string::npos) return false;
    std::string tag = x.substr(pos + 1, end - pos - 1);
    if (tag.starts_with("?") || tag.starts_with("!")) {
      pos = end + 1;
      continue;
    }
    if (tag.starts_with("/")) {
      const std::string name = tag.substr(1);
      if (stack.empty() || stack.back() != name) return false;
      stack.pop_back();
    } else {
      const bool self_closing = tag.ends_with("/");
      const std::string name = tag.substr(0, tag.find_first_of(" /"));
      // A frame: a Grid directly inside the temporal collection (Xdmf > Domain > Grid > Grid).
      if (name == "Grid" && stack.size() == 3 && stack[2] == "Grid") ++frame_grids;
      if (name == "DataItem" && tag.find("Format=\"HDF\"") != std::string::npos) {
        const std::size_t close = x.find("</DataItem>", end);
        if (close == std::string::npos) return false;
        hdf_refs.push_back(x.substr(end + 1, close - end - 1));
      }
      if (!self_closing) stack.push_back(name);
    }
    pos = end + 1;
  }
  return stack.empty();
}

// Nothing of a refused run is left beside its --out: no folder, no temporary.
bool nothing_beside(const fs::path& parent, const std::string& name) {
  for (const auto& e : fs::directory_iterator(parent)) {
    const std::string n = e.path().filename().string();
    if (n == name || n.rfind("." + name + ".", 0) == 0) return false;
  }
  return true;
}

}  // namespace

TEST_CASE("postprocess: a shake-couple file gives every figure with its script and data, at prototype scale", "[stage]") {
  const auto dir = scratch("post-shake");
  const std::string in = (dir / "shake.h5").string();
  write_shake_file(in);
  const fs::path out = dir / "figures";
  const std::string log = (dir / "log.txt").string();
  REQUIRE(run(bin("postprocess") + " --in " + in + " --out " + out.string(), log) == 0);
  INFO(read_text(log));
  REQUIRE(fs::is_directory(out));
  check_figure(out, "fig08_accelerations", "fig08_accelerations.csv");
  check_figure(out, "fig08_displacements", "fig08_displacements.csv");
  check_figure(out, "fig11_max_speed", "fig11_max_speed.csv");
  check_figure(out, "energy", "energy.csv");
  check_figure(out, "histories", "histories.csv");
  check_figure(out, "bond_counts", "bond_counts.csv");
  for (const std::string tag : {"frame000000", "frame000001"}) {
    check_figure(out, "fig09_" + tag, tag + "_particles.csv");
    CHECK(non_empty(out / (tag + "_fluid_pressure.csv")));
    CHECK(non_empty(out / (tag + "_fluid_arrows.csv")));
    CHECK(non_empty(out / (tag + "_mh_bonds.csv")));
    check_figure(out, "fig10_" + tag, "fig10_" + tag + "_histogram.csv");
    check_figure(out, "bonds_" + tag, "bonds_" + tag + "_breaks.csv");
  }
  CHECK(non_empty(out / "frames.xdmf"));
  CHECK(non_empty(out / "frames_speed.h5"));
  CHECK(non_empty(out / "notes.txt"));
  CHECK_FALSE(fs::exists(out / "fig12_biaxial"));

  // Prototype scale: t N, a / (N g), x N; speeds and the break log's own numbers unchanged.
  const auto h = history();
  const Csv acc = read_csv(out / "fig08_accelerations.csv");
  const auto t = acc.column("time_proto_s"), a_in = acc.column("input_acc_g"), a_a = acc.column("acc_A_g");
  REQUIRE(t.size() == h.at("time").size());
  REQUIRE(a_a.size() == t.size());
  for (std::size_t k = 0; k < t.size(); ++k) {
    CHECK(t[k] == Approx(h.at("time")[k] * kN).margin(1e-12));
    CHECK(a_in[k] == Approx(h.at("input_acc")[k] / (kN * 9.81)).margin(1e-9));
    CHECK(a_a[k] == Approx(h.at("acc_A")[k] / (kN * 9.81)).margin(1e-9));
  }
  const Csv disp = read_csv(out / "fig08_displacements.csv");
  const auto dc = disp.column("disp_C_proto_m"), dd = disp.column("disp_D_y_proto_m");
  REQUIRE(dc.size() == t.size());
  for (std::size_t k = 0; k < t.size(); ++k) {
    CHECK(dc[k] == Approx(h.at("disp_C")[k] * kN).margin(1e-12));
    CHECK(dd[k] == Approx(h.at("disp_D_y")[k] * kN).margin(1e-12));
  }
  const Csv speed = read_csv(out / "fig11_max_speed.csv");
  const auto sv = speed.column("max_speed_m_s_shake"), st = speed.column("time_proto_s_shake");
  REQUIRE(sv.size() == t.size());
  CHECK(sv.back() == Approx(1.0));
  CHECK(st.back() == Approx(0.01 * kN));
  const Csv parts = read_csv(out / "frame000001_particles.csv");
  const auto px = parts.column("x_proto_m"), pr = parts.column("radius_proto_m"), pv = parts.column("speed_m_s");
  REQUIRE(px.size() == 40);
  CHECK(px[0] == Approx((0.005 + 0.002) * kN));
  CHECK(pr[0] == Approx(0.005 * kN));
  CHECK(pv[9] == Approx(0.5));
  const Csv pres = read_csv(out / "frame000001_fluid_pressure.csv");
  const auto pk = pres.column("excess_pressure_kPa"), pxx = pres.column("x_proto_m");
  REQUIRE(pk.size() == 32);
  CHECK(pk[3] == Approx(2.0 * std::sin(0.7 * 3)));  // Pa -> kPa
  CHECK(pxx[1] == Approx((-0.01 + 1.5 * 0.015) * kN));
  // Intact bonds per zone: frame 0 has 18 MH (zone 1) and 18 contact bonds (zone 0), frame 1 two MH fewer.
  const Csv bonds = read_csv(out / "bond_counts.csv");
  const auto mh1 = bonds.column("mh_bonds_zone1"), cb0 = bonds.column("contact_bonds_zone0");
  REQUIRE(mh1.size() == 2);
  CHECK(mh1[0] == 18);
  CHECK(mh1[1] == 16);
  CHECK(cb0[1] == 18);
  CHECK(bonds.column("time_proto_s")[1] == Approx(0.01 * kN));
  // Breaks: the earlier stage's row (time 0.05 > this stage's end) in every map, this stage's by time.
  const Csv b0 = read_csv(out / "bonds_frame000000_breaks.csv"), b1 = read_csv(out / "bonds_frame000001_breaks.csv");
  CHECK(b0.column("this_stage") == std::vector<double>{0});
  CHECK(b1.column("this_stage") == std::vector<double>{0, 1, 1});
  CHECK(b1.column("x_proto_m")[1] == Approx(0.035 * kN));
  // F_M/W: a quarter of the disks above 0.05, said in the title.
  CHECK(read_text(out / "fig10_frame000000.gp").find("fraction above 0.05: 25.000 %") != std::string::npos);
  CHECK(read_text(out / "fig09_frame000001.gp").find("t = 1.00 s (prototype") != std::string::npos);

  // frames.xdmf: well formed, one Grid per frame, references that resolve from its folder.
  int grids = 0;
  std::vector<std::string> refs;
  const std::string x = read_text(out / "frames.xdmf");
  REQUIRE(xml_well_formed(x, grids, refs));
  CHECK(grids == 2);
  CHECK(x.find("Polyvertex") != std::string::npos);
  CHECK(x.find("2DCoRectMesh") != std::string::npos);
  for (const char* name : {"\"radius\"", "\"velocity\"", "\"speed\"", "\"zone\"", "\"excess_pressure\"", "\"porosity\""})
    CHECK(x.find(std::string("Name=") + name) != std::string::npos);
  REQUIRE_FALSE(refs.empty());
  for (const auto& r : refs) {
    INFO(r);
    const std::string file = r.substr(0, r.find(':')), object = r.substr(r.find(':') + 1);
    const fs::path p = fs::path(file).is_absolute() ? fs::path(file) : out / file;
    REQUIRE(fs::exists(p));
    h5::Handle f = h5::open_file(p.string());
    CHECK(h5::exists(f, object));
  }

  // Run again over the folder: it is replaced whole.
  std::ofstream(out / "stale.txt") << "x";
  REQUIRE(run(bin("postprocess") + " --in " + in + " --out " + out.string() + " --format svg", log) == 0);
  CHECK_FALSE(fs::exists(out / "stale.txt"));
  if (figures::gnuplot_available()) {
    CHECK(non_empty(out / "fig08_accelerations.svg"));
    CHECK(non_empty(out / "fig09_frame000001.svg"));
    CHECK_FALSE(fs::exists(out / "fig08_accelerations.png"));
  }
  for (const auto& e : fs::directory_iterator(dir)) CHECK(e.path().filename().string().rfind(".figures.", 0) != 0);
}

TEST_CASE("postprocess: Fig 11 compares files with their labels; a label count that does not match is refused", "[stage]") {
  const auto dir = scratch("post-compare");
  const std::string a = (dir / "a.h5").string(), b = (dir / "b.h5").string(), c = (dir / "c.h5").string();
  write_shake_file(a);
  write_shake_file(b);
  write_consolidate_file(c);
  const fs::path out = dir / "figs";
  const std::string log = (dir / "log.txt").string();
  REQUIRE(run(bin("postprocess") + " --in " + a + " --out " + out.string() + " --compare " + b + "," + c +
                  " --labels MH25,MH30,cons",
              log) == 0);
  const Csv speed = read_csv(out / "fig11_max_speed.csv");
  CHECK(speed.column("max_speed_m_s_MH25").size() == 11);
  CHECK(speed.column("max_speed_m_s_MH30").size() == 11);
  const auto tc = speed.column("time_proto_s_cons");  // each file at its own scale (N = 1000)
  REQUIRE(tc.size() >= 3);
  CHECK(tc[2] == Approx(0.2 * 1000));
  const std::string gp = read_text(out / "fig11_max_speed.gp");
  CHECK(gp.find("\"MH30\"") != std::string::npos);
  CHECK(gp.find("\"cons\"") != std::string::npos);

  const fs::path bad = dir / "bad";
  CHECK(run(bin("postprocess") + " --in " + a + " --out " + bad.string() + " --compare " + b + " --labels one", log) == 2);
  CHECK(nothing_beside(dir, "bad"));
}

TEST_CASE("postprocess: a missing, foreign or non-mhslide file gives exit 2 and no output folder", "[stage]") {
  const auto dir = scratch("post-foreign");
  const fs::path out = dir / "out";
  const std::string log = (dir / "log.txt").string();
  // Not there.
  CHECK(run(bin("postprocess") + " --in " + (dir / "none.h5").string() + " --out " + out.string(), log) == 2);
  CHECK(nothing_beside(dir, "out"));
  // Not HDF5.
  std::ofstream(dir / "text.h5") << "hello\n";
  CHECK(run(bin("postprocess") + " --in " + (dir / "text.h5").string() + " --out " + out.string(), log) == 2);
  CHECK(nothing_beside(dir, "out"));
  // HDF5 of another program.
  {
    h5::Handle f = h5::create_file((dir / "foreign.h5").string());
    h5::write_1d(f, "/data", std::vector<double>{1, 2, 3});
    f.close();
  }
  CHECK(run(bin("postprocess") + " --in " + (dir / "foreign.h5").string() + " --out " + out.string(), log) == 2);
  CHECK(read_text(log).find("not an mhslide state file") != std::string::npos);
  CHECK(nothing_beside(dir, "out"));
  // A good input with a foreign --compare file.
  const std::string good = (dir / "good.h5").string();
  write_shake_file(good);
  CHECK(run(bin("postprocess") + " --in " + good + " --out " + out.string() + " --compare " + (dir / "foreign.h5").string(),
            log) == 2);
  CHECK(nothing_beside(dir, "out"));
  // An existing folder that postprocess did not write is not replaced.
  fs::create_directories(dir / "mine");
  std::ofstream(dir / "mine" / "keep.txt") << "x";
  CHECK(run(bin("postprocess") + " --in " + good + " --out " + (dir / "mine").string(), log) == 2);
  CHECK(fs::exists(dir / "mine" / "keep.txt"));
}

TEST_CASE("postprocess: a state without frames gives its maps and histories and notes what it lacks", "[stage]") {
  const auto dir = scratch("post-state");
  const std::string in = (dir / "consolidate.h5").string();
  write_consolidate_file(in);
  const fs::path out = dir / "figures";
  const std::string log = (dir / "log.txt").string();
  REQUIRE(run(bin("postprocess") + " --in " + in + " --out " + out.string(), log) == 0);
  check_figure(out, "fig09_state", "state_particles.csv");
  check_figure(out, "bonds_state", "bonds_state_breaks.csv");
  check_figure(out, "histories", "histories.csv");
  check_figure(out, "fig11_max_speed", "fig11_max_speed.csv");
  CHECK_FALSE(fs::exists(out / "fig08_accelerations.gp"));
  CHECK_FALSE(fs::exists(out / "fig10_state.gp"));
  const Csv bonds = read_csv(out / "bond_counts.csv");
  CHECK(bonds.column("mh_bonds_zone1") == std::vector<double>{9});
  const Csv hist = read_csv(out / "histories.csv");
  CHECK(hist.column("gravity") == std::vector<double>{500.0, 1000.0, 1000.0});  // in g
  const std::string notes = read_text(out / "notes.txt");
  CHECK(notes.find("Fig 8a skipped") != std::string::npos);
  CHECK(notes.find("no /frames") != std::string::npos);
  int grids = 0;
  std::vector<std::string> refs;
  REQUIRE(xml_well_formed(read_text(out / "frames.xdmf"), grids, refs));
  CHECK(read_text(out / "frames.xdmf").find("Name=\"state\"") != std::string::npos);
}

TEST_CASE("postprocess: a calibrate-biaxial file gives the biaxial figures of Fig 12", "[stage]") {
  const auto dir = scratch("post-biaxial");
  const std::string in = (dir / "biaxial.h5").string();
  write_biaxial_file(in);
  const fs::path out = dir / "figures";
  const std::string log = (dir / "log.txt").string();
  REQUIRE(run(bin("postprocess") + " --in " + in + " --out " + out.string(), log) == 0);
  const fs::path b = out / "fig12_biaxial";
  for (const std::string stem : {"q_eps1", "epsv_eps1", "pore_pressure", "Ed_damping", "strength", "loops"}) {
    INFO(stem);
    CHECK(non_empty(b / (stem + ".gp")));
    if (figures::gnuplot_available()) CHECK(non_empty(b / (stem + ".png")));
  }
  const Csv summary = read_csv(b / "summary.csv");
  CHECK(summary.column("peak_q_MPa") == std::vector<double>{1.0, 2.0});
}

TEST_CASE("docs/parameters.md is generated from the tools' declarations and is up to date", "[stage]") {
  // The page is scripts/parameters-doc.sh's output; regenerate it with
  //   scripts/parameters-doc.sh build/bin > docs/parameters.md
  // whenever a parameter's name, unit, default, range or meaning changes.
  const auto work = scratch("parameters-doc");
  const std::string fresh = (work / "parameters.md").string();
  REQUIRE(run(std::string(MHSLIDE_SOURCE_DIR) + "/scripts/parameters-doc.sh " + MHSLIDE_BIN_DIR, fresh) == 0);
  const auto text = [](const std::string& path) {
    std::ifstream in(path);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  };
  const std::string committed = text(std::string(MHSLIDE_SOURCE_DIR) + "/docs/parameters.md");
  const std::string generated = text(fresh);
  CHECK(generated.find("| `normal_stiffness` | N/m |") != std::string::npos);
  CHECK(generated.find("## shake-couple") != std::string::npos);
  INFO("docs/parameters.md is stale: run scripts/parameters-doc.sh build/bin > docs/parameters.md");
  CHECK(committed == generated);
  std::filesystem::remove_all(work);
}

TEST_CASE("postprocess refuses a state with a negative radius, a non-finite position or a zero density, drawing nothing", "[stage]") {
  // It drew figures of such states before (issue 17).
  const auto dir = tiny_slope_dir();
  const auto work = scratch("postprocess-damaged");
  const auto spoil = [&](const std::string& name, const char* dataset, std::size_t at, double value) {
    const std::string path = (work / (name + ".h5")).string();
    std::filesystem::copy_file(dir / "consolidate.h5", path);
    h5::Handle f(H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT), H5Fclose);
    h5::Handle ds(H5Dopen2(f, dataset, H5P_DEFAULT), H5Dclose);
    h5::Handle space(H5Dget_space(ds), H5Sclose);
    std::vector<double> v(static_cast<std::size_t>(H5Sget_simple_extent_npoints(space)));
    H5Dread(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
    if (at == static_cast<std::size_t>(-1)) std::fill(v.begin(), v.end(), value);
    else v[at] = value;
    H5Dwrite(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
    return path;
  };
  const std::vector<std::tuple<std::string, std::string, std::string>> cases{
      {spoil("radius", "/particles/radius", 0, -0.003), "radius", "/particles/radius holds -0.003"},
      {spoil("position", "/particles/position", 1, std::nan("")), "position", "/particles/position holds a non-finite value"},
      {spoil("density", "/particles/density", static_cast<std::size_t>(-1), 0.0), "density", "/particles/density holds 0"}};
  for (const auto& [in, name, expected] : cases) {
    const auto out = work / ("figures-" + name);
    const std::string log = (work / ("log." + name)).string();
    CHECK(run(bin("postprocess") + " --in " + in + " --out " + out.string(), log) == 2);
    std::ifstream l(log);
    const std::string text((std::istreambuf_iterator<char>(l)), std::istreambuf_iterator<char>());
    INFO(text);
    CHECK(text.find(expected) != std::string::npos);
    CHECK_FALSE(std::filesystem::exists(out / "notes.txt"));
  }
  std::filesystem::remove_all(work);
}

TEST_CASE("postprocess of a /fluid whose nx and ny multiply past 2^64 draws no fluid and says why, without crashing", "[stage]") {
  // nx = ny = 2^32: nx ny wrapped to 0 and the fluid arrays were read past their end (issue 17).
  const auto work = scratch("postprocess-grid-wrap");
  const std::string in = (work / "shake.h5").string();
  write_shake_file(in);
  {
    h5::Handle f(H5Fopen(in.c_str(), H5F_ACC_RDWR, H5P_DEFAULT), H5Fclose);
    h5::Handle g = h5::open_group(f, "/fluid");
    for (const char* a : {"nx", "ny"}) {
      H5Adelete(g, a);
      h5::write_attribute(g, a, int64_t{1} << 32);
    }
  }
  const auto out = work / "figures";
  const std::string log = (work / "log").string();
  CHECK(run(bin("postprocess") + " --in " + in + " --out " + out.string(), log) == 0);
  std::ifstream n(out / "notes.txt");
  const std::string notes((std::istreambuf_iterator<char>(n)), std::istreambuf_iterator<char>());
  INFO(notes);
  CHECK(notes.find("fluid not drawn") != std::string::npos);
  std::filesystem::remove_all(work);
}
