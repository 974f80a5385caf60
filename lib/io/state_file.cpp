#include "io/state_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <unordered_map>

#include "core/error.hpp"
#include "core/progress.hpp"
#include "io/atomic_file.hpp"
#include "io/xdmf_sidecar.hpp"
#include "io/hdf5.hpp"
#include "particles/overlap_check.hpp"

namespace mhslide {

namespace {

namespace fs = std::filesystem;

// ---------------------------------------------------------------- helpers shared by both sides

std::string join(const std::vector<std::string>& items, const char* sep) {
  std::string s;
  for (std::size_t k = 0; k < items.size(); ++k) s += (k ? sep : "") + items[k];
  return s;
}

std::vector<double> interleave(const std::vector<double>& a, const std::vector<double>& b) {
  std::vector<double> out(2 * a.size());
  for (std::size_t k = 0; k < a.size(); ++k) {
    out[2 * k] = a[k];
    out[2 * k + 1] = b[k];
  }
  return out;
}

// The bond fields stored per bonded contact (/contacts/bond_<name>) and per bond (/state/bonds).
struct BondField {
  const char* name;
  double BondState::*member;
};
const BondField kBondFields[] = {
    {"normal_force", &BondState::normal_force},
    {"shear_force", &BondState::shear_force},
    {"moment", &BondState::moment},
    {"zero_force_overlap", &BondState::zero_force_overlap},
    {"normal_stiffness", &BondState::normal_stiffness},
    {"shear_stiffness", &BondState::shear_stiffness},
    {"rolling_stiffness", &BondState::rolling_stiffness},
    {"tensile_strength", &BondState::tensile_strength},
    {"compressive_strength", &BondState::compressive_strength},
    {"shear_strength", &BondState::shear_strength},
    {"moment_strength", &BondState::moment_strength},
    {"width", &BondState::width},
};

std::vector<int32_t> bond_indices(const std::vector<ContactHistory>& h) {
  std::vector<int32_t> out(h.size());
  for (std::size_t k = 0; k < h.size(); ++k) out[k] = h[k].bond;
  return out;
}

// Columns of the history datasets: shear_force, rolling_moment, max_overlap.
std::vector<double> history_rows(const std::vector<ContactHistory>& h) {
  std::vector<double> out(3 * h.size());
  for (std::size_t k = 0; k < h.size(); ++k) {
    out[3 * k] = h[k].shear_force;
    out[3 * k + 1] = h[k].rolling_moment;
    out[3 * k + 2] = h[k].max_overlap;
  }
  return out;
}

template <class From>
std::vector<uint64_t> widen(const std::vector<From>& v) {
  return std::vector<uint64_t>(v.begin(), v.end());
}

std::vector<double> wall_vectors(const std::vector<Wall>& walls, Vec2 Wall::*member) {
  std::vector<double> out;
  out.reserve(2 * walls.size());
  for (const auto& w : walls) {
    out.push_back((w.*member).x);
    out.push_back((w.*member).y);
  }
  return out;
}

// ---------------------------------------------------------------- writing

std::string provenance_group_name(std::size_t k, const ProvenanceEntry& e) {
  std::string stage = !e.stage.empty() ? e.stage : (!e.tool.empty() ? e.tool : "unknown");
  std::replace(stage.begin(), stage.end(), '/', '_');  // '/' would make a nested group
  char prefix[32];
  std::snprintf(prefix, sizeof prefix, "%03zu_", k);
  return prefix + stage;
}

void write_provenance(hid_t file, const std::vector<ProvenanceEntry>& provenance) {
  h5::Handle root = h5::create_group(file, "/provenance");
  for (std::size_t k = 0; k < provenance.size(); ++k) {
    const auto& e = provenance[k];
    h5::Handle g = h5::create_group(root, provenance_group_name(k, e));
    h5::write_attribute(g, "tool", e.tool);
    h5::write_attribute(g, "version", e.version);
    h5::write_attribute(g, "git", e.git);
    h5::write_attribute(g, "command", e.command);
    h5::write_attribute(g, "config", e.config);
    h5::write_attribute(g, "started", e.started);
    h5::write_attribute(g, "finished", e.finished);
    h5::write_attribute(g, "status", e.status);
  }
}

template <class T>
const std::vector<T>& sized_or(const std::vector<T>& v, std::size_t n, std::vector<T>& zeros, const char* name) {
  if (v.size() == n) return v;
  if (!v.empty())
    throw RunError(std::string("cannot write a state file: particle array '") + name + "' has " +
                   std::to_string(v.size()) + " entries for " + std::to_string(n) + " particles (internal error)");
  zeros.assign(n, T{});
  return zeros;
}

void write_particles(hid_t file, const ParticleStore& p) {
  const std::size_t n = p.size();
  for (auto* v : {&p.x, &p.y, &p.vx, &p.vy, &p.angle, &p.omega, &p.radius, &p.density})
    if (v->size() != n)
      throw RunError("cannot write a state file: the particle arrays have different lengths (internal error)");
  for (auto id : p.id)
    if (id >= kWallIdOffset)
      throw RunError("cannot write a state file: particle id " + std::to_string(id) +
                     " is not below the wall-id offset 2^62");
  std::vector<int32_t> zeros;
  h5::write_1d(file, "/particles/id", p.id);
  h5::write_2d(file, "/particles/position", interleave(p.x, p.y), 2);
  h5::write_2d(file, "/particles/velocity", interleave(p.vx, p.vy), 2);
  h5::write_1d(file, "/particles/angle", p.angle);
  h5::write_1d(file, "/particles/omega", p.omega);
  h5::write_1d(file, "/particles/radius", p.radius);
  h5::write_1d(file, "/particles/density", p.density);
  h5::write_1d(file, "/particles/zone", sized_or(p.zone, n, zeros, "zone"));
  h5::write_1d(file, "/particles/monitor", sized_or(p.monitor, n, zeros, "monitor"));
}

void write_contacts(hid_t file, const DemSystem& sys) {
  const auto records = sys.export_contacts();
  const auto& ids = sys.particles.id;
  std::vector<uint64_t> i, j;
  std::vector<int32_t> kind;
  std::vector<double> shear, rolling, overlap;
  std::vector<std::vector<double>> bond_columns(std::size(kBondFields));
  for (const auto& r : records) {
    i.push_back(ids[r.i]);
    j.push_back(r.is_wall ? kWallIdOffset + r.j : ids[r.j]);
    shear.push_back(r.history.shear_force);
    rolling.push_back(r.history.rolling_moment);
    overlap.push_back(r.history.max_overlap);
    const BondState* b = r.history.bond >= 0 ? &sys.bonds[r.history.bond] : nullptr;
    kind.push_back(b ? b->kind : kUnbonded);
    for (std::size_t f = 0; f < std::size(kBondFields); ++f) bond_columns[f].push_back(b ? b->*kBondFields[f].member : 0.0);
  }
  h5::write_1d(file, "/contacts/i", i);
  h5::write_1d(file, "/contacts/j", j);
  h5::write_1d(file, "/contacts/kind", kind);
  h5::write_1d(file, "/contacts/shear_force", shear);
  h5::write_1d(file, "/contacts/rolling_moment", rolling);
  h5::write_1d(file, "/contacts/max_overlap", overlap);
  for (std::size_t f = 0; f < std::size(kBondFields); ++f)
    h5::write_1d(file, std::string("/contacts/bond_") + kBondFields[f].name, bond_columns[f]);
}

void write_breaks(hid_t file, const std::vector<BondBreak>& breaks) {
  std::vector<double> t, pos;
  std::vector<int32_t> mode, kind;
  std::vector<uint64_t> i, j;
  for (const auto& b : breaks) {
    t.push_back(b.time);
    pos.push_back(b.x);
    pos.push_back(b.y);
    mode.push_back(b.mode);
    kind.push_back(b.kind);
    i.push_back(b.id_i);
    j.push_back(b.id_j);
  }
  h5::write_1d(file, "/bonds/breaks/time", t);
  h5::write_2d(file, "/bonds/breaks/position", pos, 2);
  h5::write_1d(file, "/bonds/breaks/mode", mode);
  h5::write_1d(file, "/bonds/breaks/kind", kind);
  h5::write_1d(file, "/bonds/breaks/i", i);
  h5::write_1d(file, "/bonds/breaks/j", j);
}

void write_walls(hid_t file, const std::vector<Wall>& walls) {
  std::vector<std::string> names;
  std::vector<uint8_t> active, frictionless;
  for (const auto& w : walls) {
    names.push_back(w.name);
    active.push_back(w.active ? 1 : 0);
    frictionless.push_back(w.frictionless ? 1 : 0);
  }
  h5::write_strings(file, "/walls/name", names);
  h5::write_2d(file, "/walls/a", wall_vectors(walls, &Wall::a), 2);
  h5::write_2d(file, "/walls/b", wall_vectors(walls, &Wall::b), 2);
  h5::write_2d(file, "/walls/velocity", wall_vectors(walls, &Wall::velocity), 2);
  h5::write_2d(file, "/walls/reaction", wall_vectors(walls, &Wall::reaction), 2);
  h5::write_2d(file, "/walls/displacement_since_build", wall_vectors(walls, &Wall::displacement_since_build), 2);
  h5::write_1d(file, "/walls/active", active);
  h5::write_1d(file, "/walls/frictionless", frictionless);
}

// True if the neighbour lists belong to the current particles (built and not invalidated by
// adding or removing particles since).
bool lists_match(const DemSystem& sys) {
  const auto& c = sys.contacts;
  const std::size_t n = sys.particles.size();
  return c.start.size() == n + 1 && c.wall_start.size() == n + 1 && c.reference_x.size() == n &&
         c.reference_y.size() == n && c.history.size() == c.partner.size() &&
         c.wall_history.size() == c.wall_id.size() && c.start.back() == c.partner.size() &&
         c.wall_start.back() == c.wall_id.size();
}

bool forces_match(const DemSystem& sys) {
  const auto& p = sys.particles;
  return p.fx.size() == p.size() && p.fy.size() == p.size() && p.torque.size() == p.size();
}

void write_engine_state(hid_t file, const DemSystem& sys) {
  h5::Handle g = h5::create_group(file, "/state");
  h5::write_attribute(g, "step_count", sys.step_count);
  h5::write_attribute(g, "dt", sys.dt());
  h5::write_attribute(g, "removed_particles", sys.removed_particles);
  h5::write_attribute(g, "neighbor_builds", sys.contacts.builds);
  if (lists_match(sys)) {
    const auto& c = sys.contacts;
    h5::write_1d(g, "neighbor_start", widen(c.start));
    h5::write_1d(g, "neighbor_partner", widen(c.partner));
    h5::write_2d(g, "neighbor_history", history_rows(c.history), 3);
    h5::write_1d(g, "wall_start", widen(c.wall_start));
    h5::write_1d(g, "wall_id", widen(c.wall_id));
    h5::write_2d(g, "wall_history", history_rows(c.wall_history), 3);
    h5::write_2d(g, "reference_position", interleave(c.reference_x, c.reference_y), 2);
    h5::write_1d(g, "neighbor_bond", bond_indices(c.history));
    h5::write_1d(g, "wall_bond", bond_indices(c.wall_history));
    std::vector<int32_t> kinds;
    for (const auto& b : sys.bonds) kinds.push_back(b.kind);
    h5::write_1d(g, "bonds/kind", kinds);
    for (const auto& fld : kBondFields) {
      std::vector<double> col;
      for (const auto& b : sys.bonds) col.push_back(b.*fld.member);
      h5::write_1d(g, std::string("bonds/") + fld.name, col);
    }
  }
  if (forces_match(sys)) {
    h5::write_2d(g, "force", interleave(sys.particles.fx, sys.particles.fy), 2);
    h5::write_1d(g, "torque", sys.particles.torque);
  }
}

// ---------------------------------------------------------------- reading

// Opens path as a state file: existence, readability, HDF5, format and version, in that order.
h5::Handle open_state_file(const std::string& path, int64_t& version) {
  std::error_code ec;
  const auto st = fs::status(path, ec);
  if (!fs::exists(st))
    throw InputError("cannot open " + path + ": no such file; check the path or run the stage that writes it");
  if (fs::is_directory(st))
    throw InputError("cannot open " + path + ": it is a folder; give the state file (.h5) inside it");
  {
    std::ifstream probe(path, std::ios::binary);
    if (!probe) throw InputError("cannot open " + path + ": " + std::strerror(errno) + "; check its permissions");
  }
  h5::silence_errors();
  if (H5Fis_hdf5(path.c_str()) <= 0) {
    H5Eclear2(H5E_DEFAULT);
    throw InputError(path +
                     " is not an HDF5 file; give a state file written by an mhslide tool (docs/state-format.md)");
  }
  h5::Handle f = h5::open_file(path);
  if (!h5::has_attribute(f, "format"))
    throw InputError(path +
                     " is not an mhslide state file (no root attribute 'format'); give a file written by an "
                     "mhslide tool, or add format = \"" +
                     std::string(kStateFormat) + "\" (docs/state-format.md)");
  const std::string format = h5::read_string_attribute(f, "format");
  if (format != kStateFormat)
    throw InputError(path + " is not an mhslide state file (format is '" + format + "', expected '" + kStateFormat +
                     "'); give a file written by an mhslide tool");
  if (!h5::has_attribute(f, "format_version"))
    throw InputError(path + " has no root attribute 'format_version'; add format_version = 1 (docs/state-format.md)");
  version = h5::read_int_attribute(f, "format_version");
  if (version > kStateFormatVersion)
    throw InputError(path + " has state format version " + std::to_string(version) + "; this mhslide reads version " +
                     std::to_string(kStateFormatVersion) + " only: update mhslide");
  if (version < 1)
    throw InputError(path + " has an invalid format_version " + std::to_string(version) + "; version 1 is current");
  return f;
}

std::string required_string(hid_t f, const std::string& path, const char* name) {
  if (!h5::has_attribute(f, name))
    throw InputError(path + " has no root attribute '" + name +
                     "', which every state file needs (docs/state-format.md)");
  return h5::read_string_attribute(f, name);
}

double required_double(hid_t f, const std::string& path, const char* name, const char* unit) {
  if (!h5::has_attribute(f, name))
    throw InputError(path + " has no root attribute '" + name + "' (" + unit +
                     "), which every state file needs (docs/state-format.md)");
  return h5::read_double_attribute(f, name);
}

void require_dataset(hid_t f, const std::string& path, const std::string& dataset) {
  if (!h5::exists(f, dataset))
    throw InputError(path + " has no dataset " + dataset + ", which every state file needs (docs/state-format.md)");
}

[[noreturn]] void wrong_shape(const std::string& path, const std::string& dataset, const std::string& got,
                              const std::string& want) {
  throw InputError(path + ": " + dataset + " has shape " + got + " but " + want + " is needed (docs/state-format.md)");
}

template <class T>
std::vector<T> read_column(hid_t f, const std::string& path, const std::string& dataset, std::size_t n) {
  auto v = h5::read_1d<T>(f, dataset);
  if (v.size() != n) wrong_shape(path, dataset, "(" + std::to_string(v.size()) + ")", "(" + std::to_string(n) + ")");
  return v;
}

template <class T>
h5::Matrix<T> read_rows(hid_t f, const std::string& path, const std::string& dataset, std::size_t n, std::size_t cols) {
  auto m = h5::read_2d<T>(f, dataset);
  if (m.rows != n || m.cols != cols)
    wrong_shape(path, dataset, "(" + std::to_string(m.rows) + ", " + std::to_string(m.cols) + ")",
                "(" + std::to_string(n) + ", " + std::to_string(cols) + ")");
  return m;
}

void split_pairs(const h5::Matrix<double>& m, std::vector<double>& a, std::vector<double>& b) {
  a.resize(m.rows);
  b.resize(m.rows);
  for (std::size_t k = 0; k < m.rows; ++k) {
    a[k] = m(k, 0);
    b[k] = m(k, 1);
  }
}

std::vector<ContactHistory> histories(const h5::Matrix<double>& m) {
  std::vector<ContactHistory> h(m.rows);
  for (std::size_t k = 0; k < m.rows; ++k) h[k] = {m(k, 0), m(k, 1), m(k, 2)};
  return h;
}

std::vector<ProvenanceEntry> read_provenance(hid_t f) {
  std::vector<ProvenanceEntry> out;
  if (!h5::exists(f, "/provenance")) return out;
  struct Named {
    unsigned long k;
    std::string name;
  };
  std::vector<Named> groups;
  for (auto& name : h5::child_names(f, "/provenance"))
    groups.push_back({std::strtoul(name.c_str(), nullptr, 10), name});
  // Numeric order of the prefix, so more than 999 entries still come back in order.
  std::stable_sort(groups.begin(), groups.end(), [](const Named& a, const Named& b) { return a.k < b.k; });
  for (const auto& gname : groups) {
    h5::Handle g = h5::open_group(f, "/provenance/" + gname.name);
    auto get = [&](const char* attr) {
      return h5::has_attribute(g, attr) ? h5::read_string_attribute(g, attr) : std::string();
    };
    ProvenanceEntry e{get("tool"),     get("version"), get("git"), get("command"), get("config"), get("started"),
                      get("finished"), get("status"),  ""};
    const auto us = gname.name.find('_');
    e.stage = us == std::string::npos ? gname.name : gname.name.substr(us + 1);
    out.push_back(std::move(e));
  }
  return out;
}

// Two disks overlapping by more than half the smaller radius: no stage leaves that (a stage warns
// from 0.1 on; the paper's worst shaken state reached 0.29), a damaged or hand-edited file does, and
// the contact law would fling the pair apart at tens of m/s (issue 17: 140 m/s, exit 0).
constexpr double kMaxStoredOverlap = 0.5;  // of the smaller radius
void refuse_deep_overlaps(const ParticleStore& p, const std::string& path) {
  const DeepOverlap d = find_deep_overlap(p, kMaxStoredOverlap);
  if (!d.found) return;
  char what[160];
  std::snprintf(what, sizeof what, " overlap by %.3g of the smaller radius (more than %.2g)", d.ratio, kMaxStoredOverlap);
  throw InputError(path + ": disks id " + std::to_string(p.id[d.i]) + " and " + std::to_string(p.id[d.j]) + what +
                   " (the file is damaged or hand-made; rerun the stage that wrote it)");
}

// A disk far outside its box is a damaged position, not a scene: the box and its fluid domain
// extend at most about a box size beyond the walls (the paper's fluid grid reaches half a box width
// beyond them), so a centre farther than one box size (width or height, the larger) outside the
// walls' extent is refused. Without walls nothing is checked.
void refuse_disks_far_outside(const ParticleStore& p, const std::vector<Wall>& walls, const std::string& path) {
  if (walls.empty()) return;
  double x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY;
  for (const auto& w : walls)
    for (const Vec2 e : {w.a, w.b}) {
      x0 = std::min(x0, e.x);
      x1 = std::max(x1, e.x);
      y0 = std::min(y0, e.y);
      y1 = std::max(y1, e.y);
    }
  const double margin = std::max(x1 - x0, y1 - y0);
  for (std::size_t i = 0; i < p.size(); ++i)
    if (p.x[i] < x0 - margin || p.x[i] > x1 + margin || p.y[i] < y0 - margin || p.y[i] > y1 + margin) {
      char where[200];
      std::snprintf(where, sizeof where, " lies at (%.6g, %.6g) m, more than %.3g m outside the walls' extent x %.4g..%.4g, y %.4g..%.4g",
                    p.x[i], p.y[i], margin, x0, x1, y0, y1);
      throw InputError(path + ": disk id " + std::to_string(p.id[i]) + where + " (the file is damaged; rerun the stage that wrote it)");
    }
}

void read_particles(hid_t f, const std::string& path, ParticleStore& p) {
  for (const char* name : {"id", "position", "velocity", "angle", "omega", "radius", "density"})
    require_dataset(f, path, std::string("/particles/") + name);
  p = ParticleStore{};
  // Ids are whole numbers >= 0: HDF5 would truncate 2.5 to 2 and clip -5 to 0 without a word.
  {
    h5::Handle ds(H5Dopen2(f, "/particles/id", H5P_DEFAULT), H5Dclose);
    h5::Handle type(H5Dget_type(ds), H5Tclose);
    if (H5Tget_class(type) != H5T_INTEGER)
      throw InputError(path + ": /particles/id is not an integer dataset (the file is damaged or not a state file)");
    if (H5Tget_sign(type) == H5T_SGN_2)
      for (double id : h5::read_1d<double>(f, "/particles/id"))  // the sign survives the conversion
        if (id < 0) throw InputError(path + ": /particles/id holds " + std::to_string(static_cast<int64_t>(id)) + "; ids must be >= 0");
  }
  p.id = h5::read_1d<uint64_t>(f, "/particles/id");
  const std::size_t n = p.id.size();
  std::unordered_map<uint64_t, std::size_t> seen;
  seen.reserve(n);
  for (auto id : p.id) {
    if (id >= kWallIdOffset)
      throw InputError(path + ": particle id " + std::to_string(id) + " is not below the wall-id offset 2^62");
    if (!seen.emplace(id, 0).second)
      throw InputError(path + ": /particles/id holds id " + std::to_string(id) + " twice; ids must be unique");
  }
  split_pairs(read_rows<double>(f, path, "/particles/position", n, 2), p.x, p.y);
  split_pairs(read_rows<double>(f, path, "/particles/velocity", n, 2), p.vx, p.vy);
  p.angle = read_column<double>(f, path, "/particles/angle", n);
  p.omega = read_column<double>(f, path, "/particles/omega", n);
  p.radius = read_column<double>(f, path, "/particles/radius", n);
  p.density = read_column<double>(f, path, "/particles/density", n);
  p.zone = h5::exists(f, "/particles/zone") ? read_column<int32_t>(f, path, "/particles/zone", n)
                                            : std::vector<int32_t>(n, 0);
  p.monitor = h5::exists(f, "/particles/monitor") ? read_column<int32_t>(f, path, "/particles/monitor", n)
                                                  : std::vector<int32_t>(n, 0);
  // A disk no stage could have written: refused here, naming it, rather than run (a NaN position ran
  // to exit 0, a radius of 1e-30 m asked for a 5e-34 s step and hung, issue 17). The radius bounds
  // are far outside any scene of the study (d50 7.6 mm) and stop only corrupt values.
  constexpr double kMinRadius = 1e-6, kMaxRadius = 100.0;  // m
  for (std::size_t i = 0; i < n; ++i) {
    const auto refuse = [&](const std::string& what) {
      throw InputError(path + ": disk id " + std::to_string(p.id[i]) + " " + what +
                       " (the file is damaged; rerun the stage that wrote it)");
    };
    if (!std::isfinite(p.x[i]) || !std::isfinite(p.y[i])) refuse("has a non-finite position");
    if (!std::isfinite(p.vx[i]) || !std::isfinite(p.vy[i]) || !std::isfinite(p.omega[i]) || !std::isfinite(p.angle[i]))
      refuse("has a non-finite velocity, spin or angle");
    if (!(p.radius[i] >= kMinRadius && p.radius[i] <= kMaxRadius))
      refuse("has radius " + std::to_string(p.radius[i]) + " m, outside 1e-6..100 m");
    if (!(p.density[i] > 0.0 && std::isfinite(p.density[i]))) refuse("has density " + std::to_string(p.density[i]) + " kg/m^3");
  }
  refuse_deep_overlaps(p, path);
}

std::vector<Wall> read_walls(hid_t f, const std::string& path) {
  std::vector<Wall> walls;
  if (!h5::exists(f, "/walls")) return walls;
  require_dataset(f, path, "/walls/a");
  require_dataset(f, path, "/walls/b");
  const auto a = h5::read_2d<double>(f, "/walls/a");
  const std::size_t w = a.rows;
  if (a.cols != 2)
    wrong_shape(path, "/walls/a", "(" + std::to_string(w) + ", " + std::to_string(a.cols) + ")", "(W, 2)");
  const auto b = read_rows<double>(f, path, "/walls/b", w, 2);
  auto optional_rows = [&](const char* name) {
    const std::string ds = std::string("/walls/") + name;
    return h5::exists(f, ds) ? read_rows<double>(f, path, ds, w, 2)
                             : h5::Matrix<double>{w, 2, std::vector<double>(2 * w, 0.0)};
  };
  const auto velocity = optional_rows("velocity");
  const auto reaction = optional_rows("reaction");
  const auto displacement = optional_rows("displacement_since_build");
  std::vector<std::string> names(w);
  if (h5::exists(f, "/walls/name")) {
    names = h5::read_strings(f, "/walls/name");
    if (names.size() != w)
      wrong_shape(path, "/walls/name", "(" + std::to_string(names.size()) + ")", "(" + std::to_string(w) + ")");
  }
  const std::vector<uint8_t> active =
      h5::exists(f, "/walls/active") ? read_column<uint8_t>(f, path, "/walls/active", w) : std::vector<uint8_t>(w, 1);
  const std::vector<uint8_t> frictionless = h5::exists(f, "/walls/frictionless")
                                                ? read_column<uint8_t>(f, path, "/walls/frictionless", w)
                                                : std::vector<uint8_t>(w, 0);
  for (std::size_t k = 0; k < w; ++k) {
    // A wall end at infinity makes its length (and the neighbour grid over it) infinite.
    for (double v : {a(k, 0), a(k, 1), b(k, 0), b(k, 1), velocity(k, 0), velocity(k, 1)})
      if (!std::isfinite(v))
        throw InputError(path + ": wall " + std::to_string(k) + " has a non-finite end or velocity in /walls (the file is "
                         "damaged; rerun the stage that wrote it)");
    Wall wall;
    wall.name = names[k].empty() ? "wall" + std::to_string(k) : names[k];
    wall.a = {a(k, 0), a(k, 1)};
    wall.b = {b(k, 0), b(k, 1)};
    wall.velocity = {velocity(k, 0), velocity(k, 1)};
    wall.active = active[k] != 0;
    wall.frictionless = frictionless[k] != 0;
    wall.reaction = {reaction(k, 0), reaction(k, 1)};
    wall.displacement_since_build = {displacement(k, 0), displacement(k, 1)};
    walls.push_back(wall);
  }
  return walls;
}

// /contacts as records with particle indices; records naming unknown particles or walls are
// skipped (a later stage may have removed particles or walls).
std::vector<ContactRecord> read_contacts(hid_t f, const std::string& path, const ParticleStore& p,
                                         std::size_t wall_count, std::size_t& skipped,
                                         std::vector<BondState>& bonds) {
  std::vector<ContactRecord> records;
  skipped = 0;
  if (!h5::exists(f, "/contacts")) return records;
  require_dataset(f, path, "/contacts/i");
  require_dataset(f, path, "/contacts/j");
  const auto ci = h5::read_1d<uint64_t>(f, "/contacts/i");
  const std::size_t m = ci.size();
  const auto cj = read_column<uint64_t>(f, path, "/contacts/j", m);
  auto optional = [&](const char* name) {
    const std::string ds = std::string("/contacts/") + name;
    return h5::exists(f, ds) ? read_column<double>(f, path, ds, m) : std::vector<double>(m, 0.0);
  };
  const auto shear = optional("shear_force");
  const auto rolling = optional("rolling_moment");
  const auto overlap = optional("max_overlap");
  std::vector<int32_t> kind(m, kUnbonded);
  if (h5::exists(f, "/contacts/kind")) kind = read_column<int32_t>(f, path, "/contacts/kind", m);
  std::vector<std::vector<double>> bond_columns;
  for (const auto& fld : kBondFields) bond_columns.push_back(optional((std::string("bond_") + fld.name).c_str()));
  std::unordered_map<uint64_t, uint32_t> index;
  index.reserve(p.size());
  for (std::size_t k = 0; k < p.size(); ++k) index.emplace(p.id[k], static_cast<uint32_t>(k));
  records.reserve(m);
  for (std::size_t k = 0; k < m; ++k) {
    const auto it = index.find(ci[k]);
    if (it == index.end()) {
      ++skipped;
      continue;
    }
    ContactRecord r;
    r.i = it->second;
    if (cj[k] >= kWallIdOffset) {
      const uint64_t w = cj[k] - kWallIdOffset;
      if (w >= wall_count) {
        ++skipped;
        continue;
      }
      r.j = static_cast<uint32_t>(w);
      r.is_wall = true;
    } else {
      const auto jt = index.find(cj[k]);
      if (jt == index.end()) {
        ++skipped;
        continue;
      }
      r.j = jt->second;
    }
    r.history = {shear[k], rolling[k], overlap[k]};
    if (kind[k] == kContactBond || kind[k] == kMhBond) {
      BondState b;
      b.kind = kind[k];
      for (std::size_t c = 0; c < std::size(kBondFields); ++c) b.*kBondFields[c].member = bond_columns[c][k];
      if (!(b.normal_stiffness > 0))
        throw InputError(path + ": contact " + std::to_string(k) + " is bonded (kind " + std::to_string(kind[k]) +
                         ") but has no /contacts/bond_normal_stiffness (docs/state-format.md)");
      r.history.bond = static_cast<int32_t>(bonds.size());
      bonds.push_back(b);
    } else if (kind[k] != kUnbonded) {
      throw InputError(path + ": /contacts/kind holds " + std::to_string(kind[k]) + "; known kinds are 0, 1, 2");
    }
    records.push_back(r);
  }
  return records;
}

std::vector<BondBreak> read_breaks(hid_t f, const std::string& path) {
  std::vector<BondBreak> out;
  if (!h5::exists(f, "/bonds/breaks/time")) return out;
  const auto t = h5::read_1d<double>(f, "/bonds/breaks/time");
  const std::size_t m = t.size();
  const auto pos = read_rows<double>(f, path, "/bonds/breaks/position", m, 2);
  const auto mode = read_column<int32_t>(f, path, "/bonds/breaks/mode", m);
  const auto kind = read_column<int32_t>(f, path, "/bonds/breaks/kind", m);
  const auto i = read_column<uint64_t>(f, path, "/bonds/breaks/i", m);
  const auto j = read_column<uint64_t>(f, path, "/bonds/breaks/j", m);
  for (std::size_t k = 0; k < m; ++k) out.push_back({t[k], pos(k, 0), pos(k, 1), mode[k], kind[k], i[k], j[k]});
  return out;
}

// A CSR offset array: n + 1 entries, starting at 0, non-decreasing, ending at the entry count,
// each partner below `limit`.
bool valid_csr(const std::vector<uint64_t>& start, const std::vector<uint64_t>& partner, uint64_t limit) {
  if (start.empty() || start.front() != 0 || start.back() != partner.size()) return false;
  for (std::size_t k = 1; k < start.size(); ++k)
    if (start[k] < start[k - 1]) return false;
  return std::all_of(partner.begin(), partner.end(), [&](uint64_t j) { return j < limit; });
}

std::vector<uint32_t> narrow(const std::vector<uint64_t>& v) { return std::vector<uint32_t>(v.begin(), v.end()); }

// Restores /state into sys if it matches the particles just read; returns {lists, forces}.
std::pair<bool, bool> read_engine_state(hid_t f, const std::string& path, DemSystem& sys, double& dt) {
  if (!h5::exists(f, "/state")) return {false, false};
  h5::Handle g = h5::open_group(f, "/state");
  if (h5::has_attribute(g, "step_count")) sys.step_count = h5::read_uint_attribute(g, "step_count");
  if (h5::has_attribute(g, "removed_particles"))
    sys.removed_particles = h5::read_uint_attribute(g, "removed_particles");
  if (h5::has_attribute(g, "dt")) dt = h5::read_double_attribute(g, "dt");
  const std::size_t n = sys.particles.size();
  auto rows_of = [&](const char* name) { return h5::exists(g, name) ? h5::shape(g, name) : std::vector<hsize_t>{}; };
  auto is_shape = [](const std::vector<hsize_t>& s, std::vector<hsize_t> want) { return s == want; };

  bool lists = false;
  const char* list_sets[] = {"neighbor_start", "neighbor_partner", "neighbor_history",  "wall_start",
                             "wall_id",        "wall_history",     "reference_position"};
  const bool all_there =
      std::all_of(std::begin(list_sets), std::end(list_sets), [&](const char* s) { return h5::exists(g, s); });
  if (all_there) {
    if (is_shape(rows_of("neighbor_start"), {n + 1}) && is_shape(rows_of("wall_start"), {n + 1}) &&
        is_shape(rows_of("reference_position"), {n, 2})) {
      const auto start = h5::read_1d<uint64_t>(g, "neighbor_start");
      const auto partner = h5::read_1d<uint64_t>(g, "neighbor_partner");
      const auto history = h5::read_2d<double>(g, "neighbor_history");
      const auto wstart = h5::read_1d<uint64_t>(g, "wall_start");
      const auto wid = h5::read_1d<uint64_t>(g, "wall_id");
      const auto whistory = h5::read_2d<double>(g, "wall_history");
      const bool ok = partner.size() < std::numeric_limits<uint32_t>::max() &&
                      wid.size() < std::numeric_limits<uint32_t>::max() && valid_csr(start, partner, n) &&
                      valid_csr(wstart, wid, sys.walls.size()) && history.rows == partner.size() && history.cols == 3 &&
                      whistory.rows == wid.size() && whistory.cols == 3;
      if (!ok)
        throw InputError(path +
                         ": the neighbour lists in /state are inconsistent with the particles or walls; delete "
                         "the /state group (e.g. with h5py) so the lists are rebuilt from /contacts");
      auto& c = sys.contacts;
      c.start = narrow(start);
      c.partner = narrow(partner);
      c.history = histories(history);
      c.wall_start = narrow(wstart);
      c.wall_id = narrow(wid);
      c.wall_history = histories(whistory);
      split_pairs(h5::read_2d<double>(g, "reference_position"), c.reference_x, c.reference_y);
      if (h5::exists(g, "neighbor_bond") && h5::exists(g, "bonds/kind")) {
        const auto nb = h5::read_1d<int32_t>(g, "neighbor_bond");
        const auto wb = h5::read_1d<int32_t>(g, "wall_bond");
        const auto kinds = h5::read_1d<int32_t>(g, "bonds/kind");
        if (nb.size() != c.history.size() || wb.size() != c.wall_history.size())
          throw InputError(path + ": /state/neighbor_bond does not match the neighbour list; delete /state");
        std::vector<BondState> bonds(kinds.size());
        for (std::size_t k = 0; k < kinds.size(); ++k) bonds[k].kind = kinds[k];
        for (const auto& fld : kBondFields) {
          const auto col = h5::read_1d<double>(g, std::string("bonds/") + fld.name);
          if (col.size() != bonds.size()) throw InputError(path + ": /state/bonds columns differ in length; delete /state");
          for (std::size_t k = 0; k < bonds.size(); ++k) bonds[k].*fld.member = col[k];
        }
        for (std::size_t k = 0; k < nb.size(); ++k) {
          if (nb[k] >= static_cast<int32_t>(bonds.size())) throw InputError(path + ": /state/neighbor_bond out of range");
          c.history[k].bond = nb[k];
        }
        for (std::size_t k = 0; k < wb.size(); ++k) {
          if (wb[k] >= static_cast<int32_t>(bonds.size())) throw InputError(path + ": /state/wall_bond out of range");
          c.wall_history[k].bond = wb[k];
        }
        sys.bonds = std::move(bonds);
      }
      if (h5::has_attribute(g, "neighbor_builds")) c.builds = h5::read_uint_attribute(g, "neighbor_builds");
      lists = true;
    } else {
      log_warning(path +
                  ": /state does not match the particles; the neighbour lists are rebuilt, so the run does "
                  "not continue bit for bit");
    }
  }

  bool forces = false;
  if (h5::exists(g, "force") && h5::exists(g, "torque") && is_shape(rows_of("force"), {n, 2}) &&
      is_shape(rows_of("torque"), {n})) {
    auto& p = sys.particles;
    split_pairs(h5::read_2d<double>(g, "force"), p.fx, p.fy);
    p.torque = h5::read_1d<double>(g, "torque");
    forces = true;
  }
  return {lists, forces};
}

}  // namespace

void remove_checkpoint_files(const std::string& checkpoint_path) {
  std::error_code ec;
  fs::remove(checkpoint_path, ec);
  fs::remove(xdmf_path_for(checkpoint_path), ec);
  remove_stale_temporaries(checkpoint_path);
  remove_stale_temporaries(xdmf_path_for(checkpoint_path));
}

std::string xdmf_path_for(const std::string& h5_path) {
  const std::string ext = ".h5";
  if (h5_path.size() > ext.size() && h5_path.compare(h5_path.size() - ext.size(), ext.size(), ext) == 0)
    return h5_path.substr(0, h5_path.size() - ext.size()) + ".xdmf";
  return h5_path + ".xdmf";
}

void write_state(const std::string& path, const DemSystem& sys, const StateHeader& h,
                 const std::vector<ProvenanceEntry>& provenance, const std::function<void(hid_t file)>& extra) {
  const fs::path parent = fs::path(path).parent_path();
  if (!parent.empty() && !fs::is_directory(parent))
    throw InputError("cannot write " + path + ": folder " + parent.string() + " does not exist; create it first");
  const std::string tmp = temp_path_for(path);
  const std::string xdmf = xdmf_path_for(path);
  const std::string xdmf_tmp = temp_path_for(xdmf);
  remove_stale_temporaries(path);
  remove_stale_temporaries(xdmf);
  try {
    {
      h5::Handle f = h5::create_file(tmp);
      h5::write_attribute(f, "format", kStateFormat);
      h5::write_attribute(f, "format_version", kStateFormatVersion);
      h5::write_attribute(f, "stage", h.stage);
      h5::write_attribute(f, "time", h.time);
      h5::write_attribute(f, "gravity", h.gravity);
      h5::write_attribute(f, "scale_N", h.scale_N);
      write_provenance(f, provenance);
      write_particles(f, sys.particles);
      write_contacts(f, sys);
      write_walls(f, sys.walls);
      write_engine_state(f, sys);
      write_breaks(f, sys.breaks);
      {
        auto law = h5::create_group(f, "/parameters/contact_law");
        for (const auto& k : kContactLawMaterialKeys) h5::write_attribute(law, k.key, sys.settings.jiang.*k.member);
      }
      if (extra) extra(f);
      // The sidecar describes /particles only; /fluid and /frames grids are not in it yet.
      f.close();
    }
    sync_file(tmp);
    write_text_file(xdmf_tmp, xdmf_text(fs::path(path).filename().string(), sys, h));
    rename_into_place(tmp, path);
    rename_into_place(xdmf_tmp, xdmf);
  } catch (const InputError& e) {
    std::remove(tmp.c_str());
    std::remove(xdmf_tmp.c_str());
    // Name the file the caller asked for, not the temporary.
    std::string msg = e.what();
    for (auto pos = msg.find(tmp); pos != std::string::npos; pos = msg.find(tmp, pos + path.size()))
      msg.replace(pos, tmp.size(), path);
    throw InputError(msg);
  } catch (...) {
    std::remove(tmp.c_str());
    std::remove(xdmf_tmp.c_str());
    throw;
  }
}

StateFile read_state(const std::string& path, DemSystem& sys, const std::vector<std::string>& allowed_stages) {
  StateFile out;
  h5::Handle f = open_state_file(path, out.format_version);
  out.header.stage = required_string(f, path, "stage");
  if (!allowed_stages.empty() &&
      std::find(allowed_stages.begin(), allowed_stages.end(), out.header.stage) == allowed_stages.end())
    throw InputError(path + " is a '" + out.header.stage +
                     "' state; this tool needs one of: " + join(allowed_stages, ", "));
  out.header.time = required_double(f, path, "time", "model-scale s");
  out.header.gravity = required_double(f, path, "gravity", "m/s^2");
  out.header.scale_N = required_double(f, path, "scale_N", "centrifuge factor");
  // The root numbers every stage computes with: a NaN gravity would only show up as an "unstable"
  // run (exit 1) thousands of steps later, a scale_N of 0 as infinite prototype times.
  const auto bad_root = [&](const char* name, double v, const char* need) {
    throw InputError(path + ": root attribute " + name + " = " + std::to_string(v) + ", but it must be " + need +
                     " (the file is damaged; rerun the stage that wrote it)");
  };
  if (!(std::isfinite(out.header.time) && out.header.time >= 0)) bad_root("time", out.header.time, "finite and >= 0 s");
  if (!(std::isfinite(out.header.gravity) && out.header.gravity >= 0 && out.header.gravity <= 1e6))
    bad_root("gravity", out.header.gravity, "in 0..1e6 m/s^2");
  if (!(std::isfinite(out.header.scale_N) && out.header.scale_N >= 1 && out.header.scale_N <= 1e6))
    bad_root("scale_N", out.header.scale_N, "in 1..1e6");

  // Read everything into a fresh system first, so a failure leaves sys as it was.
  DemSystem in;
  in.settings = sys.settings;
  read_particles(f, path, in.particles);
  in.walls = read_walls(f, path);
  refuse_disks_far_outside(in.particles, in.walls, path);
  std::vector<BondState> contact_bonds;
  auto records = read_contacts(f, path, in.particles, in.walls.size(), out.contacts_skipped, contact_bonds);
  out.contacts_read = records.size();
  const auto [lists, forces] = read_engine_state(f, path, in, out.dt);
  // Bonds: verbatim from /state with the lists, else from /contacts (indices in the records).
  if (!lists) in.bonds = std::move(contact_bonds);
  in.breaks = read_breaks(f, path);
  out.provenance = read_provenance(f);
  if (h5::exists(f, "/parameters/contact_law")) {
    auto law = h5::open_group(f, "/parameters/contact_law");
    for (const auto& k : kContactLawMaterialKeys)
      if (h5::has_attribute(law, k.key)) {
        const double v = h5::read_double_attribute(law, k.key);
        if (!std::isfinite(v) || v < 0)
          throw InputError(path + ": /parameters/contact_law " + k.key + " = " + std::to_string(v) +
                           " (the file is damaged; rerun the stage that wrote it)");
        out.contact_law.push_back({k.key, v});
      }
  }

  sys.particles = std::move(in.particles);
  sys.walls = std::move(in.walls);
  sys.contacts = std::move(in.contacts);
  sys.bonds = std::move(in.bonds);
  sys.breaks = std::move(in.breaks);
  sys.time = out.header.time;
  sys.gravity = {0.0, -out.header.gravity};
  sys.step_count = in.step_count;
  sys.removed_particles = in.removed_particles;
  sys.lists_restored = lists;
  sys.forces_restored = forces;
  sys.set_pending_contacts(std::move(records));
  out.lists_restored = lists;
  out.forces_restored = forces;
  return out;
}

std::string read_stage(const std::string& path) {
  int64_t version = 0;
  h5::Handle f = open_state_file(path, version);
  return required_string(f, path, "stage");
}

}  // namespace mhslide
