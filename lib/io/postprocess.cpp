#include "io/postprocess.hpp"

#include <hdf5.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <unordered_map>

#include "core/error.hpp"
#include "io/figures.hpp"
#include "io/hdf5.hpp"
#include "io/xdmf_sidecar.hpp"
#include "io/postprocess_common.hpp"
#include "io/state_file.hpp"

namespace mhslide::post {

namespace fs = std::filesystem;

using namespace detail;

namespace {

// Any-rank dataset as a flat array of doubles (C order), with its dimensions.
std::vector<double> read_flat(hid_t f, const std::string& path, std::vector<hsize_t>& dims) {
  dims = h5::shape(f, path);
  h5::Handle ds(H5Dopen2(f, path.c_str(), H5P_DEFAULT), H5Dclose);
  if (!ds.valid()) throw InputError(h5::file_name(f) + ": cannot open dataset " + path);
  std::size_t n = 1;
  for (auto d : dims) n *= static_cast<std::size_t>(d);
  std::vector<double> v(n);
  if (n > 0 && H5Dread(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) < 0)
    throw InputError(h5::file_name(f) + ": cannot read dataset " + path + " as numbers");
  return v;
}

std::string file_stem(const std::string& path) { return fs::path(path).stem().string(); }

// The first row of the stage's own breaks in the log (which runs across stages, each row timed by
// its stage's clock). The stage's rows are a tail of the log, in time order, inside the stage's
// clock window [t_lo, t_hi]; when the file says how many bonds broke in the stage (/results/
// consolidate, or the intact-bond counts at the ends of /history), the tail is that long.
std::size_t stage_start_of(const std::vector<double>& t, double t_lo, double t_hi, long counted) {
  const double tol = 1e-9 * std::max(1.0, std::abs(t_hi));
  std::size_t start = t.size();
  while (start > 0 && t[start - 1] >= t_lo - tol && t[start - 1] <= t_hi + tol &&
         (start == t.size() || t[start - 1] <= t[start]))
    --start;
  if (counted >= 0) start = std::max(start, t.size() - std::min<std::size_t>(t.size(), static_cast<std::size_t>(counted)));
  return start;
}

}  // namespace

// ---------------------------------------------------------------- data

const std::vector<double>* History::find(const std::string& name) const {
  for (std::size_t k = 0; k < names.size(); ++k)
    if (names[k] == name) return &columns[k];
  return nullptr;
}

double Snapshot::speed(std::size_t k) const { return std::hypot(vx[k], vy[k]); }

SnapshotInfo info_of(const Snapshot& snap) {
  SnapshotInfo i;
  i.tag = snap.tag;
  i.group = snap.group;
  i.time = snap.time;
  i.n = snap.size();
  i.particle_sets = snap.particle_sets;
  i.fluid_sets = snap.fluid_sets;
  for (std::size_t k = 0; k < snap.size(); ++k) i.speed.push_back(snap.speed(k));
  return i;
}

void Output::note(const std::string& line) {
  if (std::find(notes.begin(), notes.end(), line) == notes.end()) notes.push_back(line);
}

Input read_input(const std::string& path) {
  Input in;
  in.path = path;
  in.stage = read_stage(path);  // existence, HDF5, format, version, stage: one-line InputErrors
  h5::Handle f = h5::open_file(path);
  for (const char* a : {"time", "gravity", "scale_N"})
    if (!h5::has_attribute(f, a))
      throw InputError(path + " has no root attribute '" + a + "', which every state file needs (docs/state-format.md)");
  in.time = h5::read_double_attribute(f, "time");
  in.gravity = h5::read_double_attribute(f, "gravity");
  in.scale.N = h5::read_double_attribute(f, "scale_N");
  if (!(in.scale.N > 0))
    throw InputError(path + ": root attribute scale_N = " + fmt("%g", in.scale.N) + " is not positive");
  if (h5::exists(f, "/history")) {
    std::vector<std::string> names = h5::child_names(f, "/history");
    // `time` first, then the rest in name order.
    std::stable_partition(names.begin(), names.end(), [](const std::string& n) { return n == "time"; });
    for (const auto& n : names) {
      const std::string p = "/history/" + n;
      if (h5::shape(f, p).size() != 1) continue;
      in.history.names.push_back(n);
      in.history.columns.push_back(h5::read_1d<double>(f, p));
    }
  }
  if (h5::exists(f, "/frames")) in.frames = h5::child_names(f, "/frames");
  if (h5::exists(f, "/fluid")) {
    h5::Handle g = h5::open_group(f, "/fluid");
    bool ok = true;
    for (const char* a : {"origin_x", "origin_y", "spacing_x", "spacing_y", "nx", "ny"}) ok = ok && h5::has_attribute(g, a);
    if (ok) {
      Grid& gr = in.grid;
      gr.x0 = h5::read_double_attribute(g, "origin_x");
      gr.y0 = h5::read_double_attribute(g, "origin_y");
      gr.dx = h5::read_double_attribute(g, "spacing_x");
      gr.dy = h5::read_double_attribute(g, "spacing_y");
      const int64_t nx = h5::read_int_attribute(g, "nx"), ny = h5::read_int_attribute(g, "ny");
      // At most 2^24 cells a side: nx ny then cannot wrap, and no grid of a real case comes near it.
      constexpr int64_t kMaxSide = int64_t{1} << 24;
      gr.present = nx > 0 && ny > 0 && nx <= kMaxSide && ny <= kMaxSide && std::isfinite(gr.x0) && std::isfinite(gr.y0) &&
                   gr.dx > 0 && gr.dy > 0 && std::isfinite(gr.dx) && std::isfinite(gr.dy);
      gr.nx = static_cast<std::size_t>(std::max<int64_t>(nx, 0));
      gr.ny = static_cast<std::size_t>(std::max<int64_t>(ny, 0));
    }
  }
  if (h5::exists(f, "/slope/profile")) {
    const auto m = h5::read_2d<double>(f, "/slope/profile");
    if (m.cols == 2)
      for (std::size_t r = 0; r < m.rows; ++r) {
        in.profile_x.push_back(m(r, 0));
        in.profile_y.push_back(m(r, 1));
      }
  }
  if (h5::exists(f, "/bonds/breaks/time") && h5::exists(f, "/bonds/breaks/position")) {
    in.has_breaks = true;
    Breaks& b = in.breaks;
    b.time = h5::read_1d<double>(f, "/bonds/breaks/time");
    const auto pos = h5::read_2d<double>(f, "/bonds/breaks/position");
    if (pos.rows != b.time.size() || (pos.rows > 0 && pos.cols != 2))
      throw InputError(path + ": /bonds/breaks/position has " + std::to_string(pos.rows) + " rows, /bonds/breaks/time " +
                       std::to_string(b.time.size()) + " (docs/state-format.md)");
    for (std::size_t r = 0; r < pos.rows; ++r) {
      b.x.push_back(pos(r, 0));
      b.y.push_back(pos(r, 1));
    }
    b.mode = optional_1d<int32_t>(f, "/bonds/breaks/mode");
    b.kind = optional_1d<int32_t>(f, "/bonds/breaks/kind");
    b.mode.resize(b.time.size(), 0);
    b.kind.resize(b.time.size(), 0);
    long counted = -1;
    if (h5::exists(f, "/results/consolidate")) {
      h5::Handle rc = h5::open_group(f, "/results/consolidate");
      if (h5::has_attribute(rc, "breaks_contact_bond") && h5::has_attribute(rc, "breaks_mh_bond"))
        counted = static_cast<long>(h5::read_double_attribute(rc, "breaks_contact_bond") +
                                    h5::read_double_attribute(rc, "breaks_mh_bond"));
    }
    const auto* mh = in.history.find("mh_bonds_intact");
    const auto* cb = in.history.find("contact_bonds_intact");
    if (counted < 0 && mh && cb && !mh->empty() && !cb->empty())
      counted = std::lround(mh->front() - mh->back() + cb->front() - cb->back());
    double t_lo = 0.0;  // the stage clock starts at 0, or continues (shake-couple on its own output)
    if (!in.frames.empty()) {
      h5::Handle g0 = h5::open_group(f, "/frames/" + in.frames.front());
      if (h5::has_attribute(g0, "time")) t_lo = h5::read_double_attribute(g0, "time");
    }
    b.stage_start = stage_start_of(b.time, t_lo, in.time, counted);
  }
  in.biaxial = h5::exists(f, "/results/saturations");
  if (h5::exists(f, "/results/shake-couple/lockin_profile")) {
    const auto m = h5::read_2d<double>(f, "/results/shake-couple/lockin_profile");
    if (m.cols != 2)
      throw InputError(path + ": /results/shake-couple/lockin_profile is not (n, 2) (docs/state-format.md)");
    for (std::size_t r = 0; r < m.rows; ++r) {
      in.lockin_depth.push_back(m(r, 0));
      in.lockin_ratio.push_back(m(r, 1));
    }
    h5::Handle ds = h5::open_object(f, "/results/shake-couple/lockin_profile");
    if (h5::has_attribute(ds, "frequency")) in.lockin_frequency = h5::read_double_attribute(ds, "frequency");
    if (h5::has_attribute(ds, "column_height")) in.lockin_column_height = h5::read_double_attribute(ds, "column_height");
    if (h5::exists(f, "/results/shake-couple/lockin_profile_phase")) {
      in.lockin_phase = h5::read_1d<double>(f, "/results/shake-couple/lockin_profile_phase");
      if (in.lockin_phase.size() != in.lockin_depth.size())
        throw InputError(path + ": /results/shake-couple/lockin_profile_phase does not match the profile's rows (docs/state-format.md)");
    }
  }
  return in;
}

namespace {

// Bonds of the state's /contacts (intact: kind 1 or 2 with a bond stiffness) as rows of snap.
void bonds_from_contacts(hid_t f, const std::vector<uint64_t>& ids, Snapshot& snap) {
  if (!h5::exists(f, "/contacts/i") || !h5::exists(f, "/contacts/j")) {
    snap.has_bonds = true;  // no contact records: no bonds
    snap.bonds_from = "/contacts";
    return;
  }
  const auto ci = h5::read_1d<uint64_t>(f, "/contacts/i");
  const auto cj = h5::read_1d<uint64_t>(f, "/contacts/j");
  auto kind = optional_1d<int32_t>(f, "/contacts/kind");
  auto stiff = optional_1d<double>(f, "/contacts/bond_normal_stiffness");
  kind.resize(ci.size(), 0);
  std::unordered_map<uint64_t, std::size_t> row;
  for (std::size_t k = 0; k < ids.size(); ++k) row[ids[k]] = k;
  for (std::size_t k = 0; k < ci.size() && k < cj.size(); ++k) {
    if (kind[k] != 1 && kind[k] != 2) continue;
    if (k < stiff.size() && !(stiff[k] > 0)) continue;
    if (cj[k] >= kWallIdOffset) continue;
    const auto a = row.find(ci[k]), b = row.find(cj[k]);
    if (a == row.end() || b == row.end()) continue;
    snap.bond_i.push_back(a->second);
    snap.bond_j.push_back(b->second);
    snap.bond_kind.push_back(kind[k]);
  }
  snap.has_bonds = true;
  snap.bonds_from = "/contacts";
}

// Particles of group g (a frame's "particles/" or the root "/particles/").
void read_particles(hid_t f, const std::string& pp, Snapshot& snap, std::vector<std::string>& notes,
                    const std::string& what) {
  const auto pos = h5::read_2d<double>(f, pp + "position");
  if (pos.cols != 2) throw InputError(h5::file_name(f) + ": " + pp + "position is not (N, 2)");
  const std::size_t n = pos.rows;
  snap.particle_sets.push_back("position");
  for (std::size_t k = 0; k < n; ++k) {
    snap.x.push_back(pos(k, 0));
    snap.y.push_back(pos(k, 1));
  }
  auto column = [&](const std::string& name, std::vector<double>& v) {
    if (!h5::exists(f, pp + name)) return false;
    v = h5::read_1d<double>(f, pp + name);
    if (v.size() != n) throw InputError(h5::file_name(f) + ": " + pp + name + " has " + std::to_string(v.size()) +
                                        " rows, position " + std::to_string(n));
    snap.particle_sets.push_back(name);
    return true;
  };
  if (h5::exists(f, pp + "velocity")) {
    const auto vel = h5::read_2d<double>(f, pp + "velocity");
    if (vel.rows != n || vel.cols != 2) throw InputError(h5::file_name(f) + ": " + pp + "velocity is not (N, 2)");
    for (std::size_t k = 0; k < n; ++k) {
      snap.vx.push_back(vel(k, 0));
      snap.vy.push_back(vel(k, 1));
    }
    snap.particle_sets.push_back("velocity");
  } else {
    snap.vx.assign(n, 0.0);
    snap.vy.assign(n, 0.0);
    notes.push_back(what + ": no particles/velocity; speeds drawn as 0");
  }
  if (!column("radius", snap.radius)) {
    notes.push_back(what + ": no particles/radius; disks drawn with the state's radii where they match, else 1 mm");
    snap.radius.clear();
  }
  if (!column("omega", snap.omega)) snap.omega.assign(n, 0.0);
  if (h5::exists(f, pp + "zone")) {
    snap.zone = h5::read_1d<int32_t>(f, pp + "zone");
    if (snap.zone.size() != n) throw InputError(h5::file_name(f) + ": " + pp + "zone has the wrong length");
    snap.particle_sets.push_back("zone");
  } else {
    snap.zone.assign(n, 0);
  }
  if (h5::exists(f, pp + "id")) {
    snap.id = h5::read_1d<uint64_t>(f, pp + "id");
    if (snap.id.size() != n) throw InputError(h5::file_name(f) + ": " + pp + "id has the wrong length");
    snap.particle_sets.push_back("id");
  }
  if (h5::exists(f, pp + "monitor") && h5::shape(f, pp + "monitor").size() == 1) snap.particle_sets.push_back("monitor");
  column("magnus_ratio", snap.magnus);
}

void read_fluid(hid_t f, const std::string& fp, const Grid& grid, Snapshot& snap, std::vector<std::string>& notes) {
  if (!h5::exists(f, fp + "excess_pressure")) return;
  if (!grid.present) {
    notes.push_back("fluid fields present but /fluid has no grid attributes (origin_x, spacing_x, nx, ...): fluid not drawn");
    return;
  }
  const std::size_t cells = grid.nx * grid.ny;
  std::vector<hsize_t> dims;
  snap.excess_pressure = read_flat(f, fp + "excess_pressure", dims);
  if (snap.excess_pressure.size() != cells) {
    notes.push_back(fp + "excess_pressure does not match the /fluid grid (" + std::to_string(grid.ny) + " x " +
                    std::to_string(grid.nx) + "): fluid not drawn");
    snap.excess_pressure.clear();
    return;
  }
  snap.fluid_sets.push_back("excess_pressure");
  if (h5::exists(f, fp + "porosity")) {
    snap.porosity = read_flat(f, fp + "porosity", dims);
    if (snap.porosity.size() == cells) snap.fluid_sets.push_back("porosity");
    else {
      notes.push_back(fp + "porosity does not match the /fluid grid: porosity not drawn");
      snap.porosity.clear();
    }
  }
  if (h5::exists(f, fp + "velocity")) {
    snap.velocity = read_flat(f, fp + "velocity", dims);
    if (snap.velocity.size() == 2 * cells && dims.size() == 3) snap.fluid_sets.push_back("velocity");
    else snap.velocity.clear();
  }
  if (snap.velocity.empty()) notes.push_back("fluid: no velocity (ny, nx, 2) with the fields; arrows not drawn");
  for (auto [name, field] : {std::pair{"excess_pressure_lowpass", &snap.excess_pressure_lowpass},
                             std::pair{"excess_pressure_amplitude", &snap.excess_pressure_amplitude}}) {
    if (!h5::exists(f, fp + name)) continue;
    *field = read_flat(f, fp + name, dims);
    if (field->size() == cells) snap.fluid_sets.push_back(name);
    else field->clear();
  }
  snap.has_fluid = true;
}

}  // namespace

Snapshot read_snapshot(const Input& in, std::size_t k, std::vector<std::string>& notes) {
  Snapshot snap;
  h5::Handle f = h5::open_file(in.path);
  std::vector<uint64_t> root_ids;
  std::vector<double> root_radius;
  if (h5::exists(f, "/particles/id")) root_ids = h5::read_1d<uint64_t>(f, "/particles/id");
  if (h5::exists(f, "/particles/radius")) root_radius = h5::read_1d<double>(f, "/particles/radius");
  for (double r : root_radius)
    if (!(r > 0.0 && std::isfinite(r)))
      throw InputError(in.path + ": /particles/radius holds " + std::to_string(r) + " m (the file is damaged)");
  if (h5::exists(f, "/particles/position"))
    for (double x : h5::read_2d<double>(f, "/particles/position").data)
      if (!std::isfinite(x)) throw InputError(in.path + ": /particles/position holds a non-finite value (the file is damaged)");
  if (h5::exists(f, "/particles/density"))
    for (double rho : h5::read_1d<double>(f, "/particles/density"))
      if (!(rho > 0.0 && std::isfinite(rho)))
        throw InputError(in.path + ": /particles/density holds " + std::to_string(rho) + " kg/m^3 (the file is damaged)");
  if (in.frames.empty()) {
    snap.tag = "state";
    snap.group = "";
    snap.time = in.time;
    read_particles(f, "/particles/", snap, notes, "/particles");
    if (snap.id.empty()) snap.id = root_ids;
    bonds_from_contacts(f, snap.id, snap);
    read_fluid(f, "/fluid/", in.grid, snap, notes);
  } else {
    const std::string name = in.frames.at(k);
    snap.tag = "frame" + name;
    snap.group = "/frames/" + name;
    h5::Handle g = h5::open_group(f, snap.group);
    if (h5::has_attribute(g, "time")) {
      snap.time = h5::read_double_attribute(g, "time");
    } else {
      notes.push_back("frames: a frame without a time attribute is drawn at the file's time");
      snap.time = in.time;
    }
    if (!h5::exists(f, snap.group + "/particles/position")) {
      notes.push_back(snap.group + ": no particles/position; frame skipped");
      return snap;
    }
    read_particles(f, snap.group + "/particles/", snap, notes, "frames");
    const bool same_as_state = k + 1 == in.frames.size() && std::abs(snap.time - in.time) <= 1e-12 * std::max(1.0, std::abs(in.time)) &&
                               snap.size() == root_ids.size();
    if (snap.radius.empty() && root_radius.size() == snap.size()) snap.radius = root_radius;
    const std::string bp = snap.group + "/bonds/";
    if (h5::exists(f, bp + "i") && h5::exists(f, bp + "j")) {
      const auto bi = h5::read_1d<uint64_t>(f, bp + "i"), bj = h5::read_1d<uint64_t>(f, bp + "j");
      auto kind = optional_1d<int32_t>(f, bp + "kind");
      if (kind.empty()) {
        notes.push_back("frames: bonds without bonds/kind are drawn as MH bonds");
        kind.assign(bi.size(), 2);
      }
      for (std::size_t b = 0; b < bi.size() && b < bj.size() && b < kind.size(); ++b) {
        if (bi[b] >= snap.size() || bj[b] >= snap.size()) continue;
        snap.bond_i.push_back(bi[b]);
        snap.bond_j.push_back(bj[b]);
        snap.bond_kind.push_back(kind[b]);
      }
      snap.has_bonds = true;
      snap.bonds_from = "frame";
    } else if (same_as_state) {
      bonds_from_contacts(f, snap.id.empty() ? root_ids : snap.id, snap);
      notes.push_back("frames: no bonds/ in the frames; the last frame (the final state) takes its bonds from /contacts");
    } else {
      notes.push_back("frames: no bonds/ in the frames; bond lines and counts skipped for them");
    }
    read_fluid(f, snap.group + "/fluid/", in.grid, snap, notes);
  }
  if (snap.radius.empty()) snap.radius.assign(snap.size(), 1e-3);
  // A disk no stage writes is not drawn as if it were one (issue 17: negative radii made figures).
  const std::string where = h5::file_name(f) + ": " + (snap.group.empty() ? std::string("/particles") : snap.group + "/particles");
  for (std::size_t i = 0; i < snap.size(); ++i) {
    if (!std::isfinite(snap.x[i]) || !std::isfinite(snap.y[i]))
      throw InputError(where + ": disk " + std::to_string(i) + " has a non-finite position (the file is damaged)");
    if (!(snap.radius[i] > 0.0 && std::isfinite(snap.radius[i])))
      throw InputError(where + ": disk " + std::to_string(i) + " has radius " + std::to_string(snap.radius[i]) +
                       " m (the file is damaged)");
  }
  return snap;
}

// ---------------------------------------------------------------- XDMF

void write_frames_xdmf(const Input& in, const std::vector<SnapshotInfo>& snaps, const std::string& h5_reference,
                       Output& out) {
  const std::string file = xml_escape(h5_reference);
  const std::string speed_file = "frames_speed.h5";
  {
    h5::Handle sf = h5::create_file(out.folder + "/" + speed_file);
    for (const auto& s : snaps) h5::write_1d(sf, "/" + s.tag + "/speed", s.speed);
    sf.close();
  }
  auto item = [](const std::string& f, const std::string& dims, const char* type, int precision, const std::string& ds) {
    return "<DataItem Dimensions=\"" + dims + "\" NumberType=\"" + type + "\" Precision=\"" + std::to_string(precision) +
           "\" Format=\"HDF\">" + f + ":" + ds + "</DataItem>";
  };
  auto has = [](const std::vector<std::string>& v, const char* name) { return std::find(v.begin(), v.end(), name) != v.end(); };
  std::ostringstream x;
  x << "<?xml version=\"1.0\" ?>\n<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n<Xdmf Version=\"3.0\">\n  <Domain>\n";
  x << "    <Information Name=\"mhslide\" Value=\"" << xml_escape(in.stage) << " state " << xml_escape(fs::path(in.path).filename().string())
    << "; model scale (lengths m, times s): multiply by scale_N = " << fmt("%g", in.scale.N)
    << " for prototype lengths and times\"/>\n";
  x << "    <Grid Name=\"frames\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  for (const auto& s : snaps) {
    const std::string n = std::to_string(s.n);
    const std::string pp = (s.group.empty() ? std::string("/particles/") : s.group + "/particles/");
    x << "      <Grid Name=\"" << s.tag << "\" GridType=\"Collection\" CollectionType=\"Spatial\">\n";
    x << "        <Time Value=\"" << fmt("%.17g", s.time) << "\"/>\n";
    x << "        <Grid Name=\"particles\" GridType=\"Uniform\">\n";
    x << "          <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" << n << "\" NodesPerElement=\"1\"/>\n";
    x << "          <Geometry GeometryType=\"XY\">\n            " << item(file, n + " 2", "Float", 8, pp + "position")
      << "\n          </Geometry>\n";
    auto attribute = [&](const std::string& name, const char* kind, const std::string& dims, const char* type, int precision,
                         const std::string& f, const std::string& ds) {
      x << "          <Attribute Name=\"" << name << "\" AttributeType=\"" << kind << "\" Center=\"Node\">\n            "
        << item(f, dims, type, precision, ds) << "\n          </Attribute>\n";
    };
    if (has(s.particle_sets, "radius")) attribute("radius", "Scalar", n, "Float", 8, file, pp + "radius");
    if (has(s.particle_sets, "velocity")) attribute("velocity", "Vector", n + " 2", "Float", 8, file, pp + "velocity");
    attribute("speed", "Scalar", n, "Float", 8, speed_file, "/" + s.tag + "/speed");
    if (has(s.particle_sets, "zone")) attribute("zone", "Scalar", n, "Int", 4, file, pp + "zone");
    if (has(s.particle_sets, "omega")) attribute("omega", "Scalar", n, "Float", 8, file, pp + "omega");
    if (has(s.particle_sets, "monitor")) attribute("monitor", "Scalar", n, "Int", 4, file, pp + "monitor");
    if (has(s.particle_sets, "magnus_ratio")) attribute("magnus_ratio", "Scalar", n, "Float", 8, file, pp + "magnus_ratio");
    x << "        </Grid>\n";
    if (!s.fluid_sets.empty() && in.grid.present) {
      const Grid& g = in.grid;
      const std::string fp = (s.group.empty() ? std::string("/fluid/") : s.group + "/fluid/");
      const std::string cells = std::to_string(g.ny) + " " + std::to_string(g.nx);
      x << "        <Grid Name=\"fluid\" GridType=\"Uniform\">\n";
      x << "          <Topology TopologyType=\"2DCoRectMesh\" Dimensions=\"" << g.ny + 1 << " " << g.nx + 1 << "\"/>\n";
      x << "          <Geometry GeometryType=\"ORIGIN_DXDY\">\n";
      x << "            <DataItem Dimensions=\"2\" NumberType=\"Float\" Precision=\"8\" Format=\"XML\">" << fmt("%.17g", g.y0)
        << " " << fmt("%.17g", g.x0) << "</DataItem>\n";
      x << "            <DataItem Dimensions=\"2\" NumberType=\"Float\" Precision=\"8\" Format=\"XML\">" << fmt("%.17g", g.dy)
        << " " << fmt("%.17g", g.dx) << "</DataItem>\n";
      x << "          </Geometry>\n";
      for (const char* name : {"excess_pressure", "excess_pressure_lowpass", "excess_pressure_amplitude", "porosity", "velocity"}) {
        if (!has(s.fluid_sets, name)) continue;
        const bool vec = std::string(name) == "velocity";
        x << "          <Attribute Name=\"" << name << "\" AttributeType=\"" << (vec ? "Vector" : "Scalar")
          << "\" Center=\"Cell\">\n            " << item(file, vec ? cells + " 2" : cells, "Float", 8, fp + name)
          << "\n          </Attribute>\n";
      }
      x << "        </Grid>\n";
    }
    x << "      </Grid>\n";
  }
  x << "    </Grid>\n  </Domain>\n</Xdmf>\n";
  std::ofstream f(out.folder + "/frames.xdmf");
  if (!f) throw InputError("cannot write " + out.folder + "/frames.xdmf");
  f << x.str();
  if (!f) throw InputError("writing " + out.folder + "/frames.xdmf failed (disk full?)");
}

// ---------------------------------------------------------------- the stage

std::vector<std::string> split_list(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    const auto a = item.find_first_not_of(" \t"), b = item.find_last_not_of(" \t");
    if (a != std::string::npos) out.push_back(item.substr(a, b - a + 1));
  }
  return out;
}

namespace {

Curve max_speed_curve(const Input& in, const std::string& label) {
  Curve c;
  c.label = label;
  const auto* t = in.history.find("time");
  const auto* v = in.history.find("max_particle_speed");
  if (!t || !v) return c;
  for (std::size_t k = 0; k < t->size() && k < v->size(); ++k) {
    c.t.push_back(in.scale.time((*t)[k]));
    c.v.push_back((*v)[k]);
  }
  return c;
}

void write_notes(const Input& in, const Options& opts, const Output& out) {
  std::ofstream f(out.folder + "/notes.txt");
  f << "postprocess of " << in.path << " (stage " << in.stage << ", scale_N " << in.scale.N << ", model time " << in.time
    << " s)\n";
  if (!opts.provenance.empty()) f << opts.provenance << "\n";
  f << "\nfigures:\n";
  for (const auto& fig : out.figures) f << "  " << fig << "\n";
  f << "\nnotes (what the file does not hold, and so was skipped):\n";
  for (const auto& n : out.notes) f << "  " << n << "\n";
  if (out.notes.empty()) f << "  none\n";
}

}  // namespace

Output run_postprocess(const Options& opts) {
  // Every check before anything is written.
  if (opts.format != "png" && opts.format != "svg")
    throw InputError("--format " + opts.format + ": choose png or svg");
  const PressureMap pressure_map = parse_pressure_map(opts.pressure_map);
  if (opts.reference_shear_speed < 0 || opts.reference_damping_ratio < 0)
    throw InputError("--reference_shear_speed and --reference_damping_ratio must not be negative");
  const Input in = read_input(opts.in);
  std::vector<Input> others;
  for (const auto& c : opts.compare) others.push_back(read_input(c));
  if (!opts.labels.empty() && opts.labels.size() != 1 + opts.compare.size())
    throw InputError("--labels has " + std::to_string(opts.labels.size()) + " names for " +
                     std::to_string(1 + opts.compare.size()) + " files (the input, then each --compare file)");
  std::string out_dir = opts.out;
  while (out_dir.size() > 1 && out_dir.back() == '/') out_dir.pop_back();
  if (out_dir.empty()) throw InputError("--out is empty: give the folder to write the figures into");
  const fs::path final_dir = fs::absolute(out_dir);
  std::error_code ec;
  if (fs::exists(final_dir, ec) && !fs::is_directory(final_dir, ec))
    throw InputError("--out " + out_dir + " exists and is not a folder; give a folder name");
  const fs::path parent = final_dir.parent_path();
  if (!fs::is_directory(parent, ec)) throw InputError("--out " + out_dir + ": folder " + parent.string() + " does not exist");
  const fs::path in_abs = fs::absolute(opts.in);
  // An existing folder is replaced only if an earlier postprocess wrote it (its notes.txt says
  // so) and it holds none of the inputs: never a folder of other things.
  if (fs::exists(final_dir, ec)) {
    std::ifstream notes(final_dir / "notes.txt");
    std::string first;
    std::getline(notes, first);
    if (first.rfind("postprocess of ", 0) != 0)
      throw InputError("--out " + out_dir +
                       " exists and is not a postprocess folder (no notes.txt of ours); remove it or give a new name");
    std::vector<std::string> inputs = opts.compare;
    inputs.push_back(opts.in);
    for (const auto& i : inputs) {
      const std::string a = fs::weakly_canonical(fs::absolute(i)).string(), d = fs::weakly_canonical(final_dir).string() + "/";
      if (a.rfind(d, 0) == 0)
        throw InputError("--out " + out_dir + " holds the input " + i + "; give another folder for the figures");
    }
  }

  const std::string pid = std::to_string(::getpid());
  const fs::path tmp = parent / ("." + final_dir.filename().string() + ".tmp." + pid);
  fs::remove_all(tmp, ec);
  fs::create_directories(tmp);
  Output out;
  out.folder = tmp.string();
  try {
    figures::ScopedImageFormat format(opts.format == "svg" ? figures::ImageFormat::svg : figures::ImageFormat::png);
    if (!figures::gnuplot_available()) out.note("gnuplot is not on the PATH: the CSV tables and scripts are written, no images");
    const Scale& s = in.scale;
    // Histories.
    if (in.history.names.empty()) out.note("no /history: Fig 8, Fig 11, the energy ledger and the histories skipped");
    if (!in.history.names.empty()) {
      fig08_accelerations(in.history, s, out);
      fig08_displacements(in.history, s, out);
      energy_ledger(in.history, s, out);
      other_histories(in.history, s, out);
      seismic_monitoring(in.history, s, out);
    }
    lockin_profile(in, opts.reference_shear_speed, opts.reference_damping_ratio, out);
    std::vector<Curve> curves;
    auto label = [&](std::size_t k, const std::string& path) {
      return opts.labels.empty() ? file_stem(path) : opts.labels[k];
    };
    if (Curve c = max_speed_curve(in, label(0, in.path)); !c.t.empty()) curves.push_back(c);
    else if (!in.history.names.empty()) out.note("Fig 11: the input has no /history/max_particle_speed");
    for (std::size_t k = 0; k < others.size(); ++k) {
      Curve c = max_speed_curve(others[k], label(k + 1, others[k].path));
      if (c.t.empty()) out.note("Fig 11: " + others[k].path + " has no /history/time and max_particle_speed; left out");
      else curves.push_back(c);
    }
    fig11_max_speed(curves, out);
    // Snapshots.
    write_slope_profile(in, out);
    if (in.profile_x.empty()) out.note("no /slope/profile: maps drawn without the initial surface");
    if (in.frames.empty()) out.note("no /frames: the maps and frames.xdmf show the file's own (final) state");
    std::vector<SnapshotInfo> infos;
    std::vector<BondCount> counts;
    for (std::size_t k = 0; k < in.snapshot_count(); ++k) {
      std::vector<std::string> notes;
      Snapshot snap = read_snapshot(in, k, notes);
      for (const auto& n : notes) out.note(n);
      if (snap.size() == 0) continue;
      write_snapshot_data(snap, in, out);
      fig09_speed_map(snap, in, out, pressure_map);
      fig10_magnus(snap, in, out);
      bond_map(snap, in, out);
      if (snap.has_bonds) counts.push_back(count_bonds(snap));
      infos.push_back(info_of(snap));
    }
    if (!counts.empty() || in.has_breaks || !in.frames.empty()) bond_counts(counts, s, out);
    if (in.biaxial) fig12_biaxial(in, out);
    else if (in.stage == "calibrate-biaxial") out.note("Fig 12 skipped: the calibrate-biaxial file has no /results/saturations");
    // XDMF, referencing the input relative to the final folder (absolute if no relative path exists).
    fs::path ref = fs::relative(in_abs, final_dir, ec);
    if (ec || ref.empty()) ref = in_abs;
    write_frames_xdmf(in, infos, ref.string(), out);
    write_notes(in, opts, out);
  } catch (...) {
    fs::remove_all(tmp, ec);
    throw;
  }
  // Into place: an existing folder is moved aside first and removed once the new one is in.
  const fs::path old = parent / ("." + final_dir.filename().string() + ".old." + pid);
  const bool replace = fs::exists(final_dir, ec);
  if (replace) fs::rename(final_dir, old);
  try {
    fs::rename(tmp, final_dir);
  } catch (...) {
    if (replace) fs::rename(old, final_dir, ec);
    fs::remove_all(tmp, ec);
    throw;
  }
  if (replace) fs::remove_all(old, ec);
  out.folder = final_dir.string();
  return out;
}

}  // namespace mhslide::post
