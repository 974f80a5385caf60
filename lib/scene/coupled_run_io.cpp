#include "scene/coupled_run.hpp"
#include "scene/coupled_run_internal.hpp"
#include "scene/tool_runner.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "contact/bond_state.hpp"
#include "core/error.hpp"
#include "core/progress.hpp"
#include "io/hdf5.hpp"

namespace mhslide {

namespace {

void write_frame(hid_t file, std::size_t k, const FrameRecord& f, const Fluid* fluid) {
  char name[32];
  std::snprintf(name, sizeof name, "/frames/%06zu", k);
  auto g = h5::create_group(file, name);
  h5::write_attribute(g, "time", f.time);
  std::vector<double> pos, vel;
  pos.reserve(2 * f.x.size());
  vel.reserve(2 * f.x.size());
  for (std::size_t i = 0; i < f.x.size(); ++i) { pos.push_back(f.x[i]); pos.push_back(f.y[i]); vel.push_back(f.vx[i]); vel.push_back(f.vy[i]); }
  h5::write_2d(g, "particles/position", pos, 2);
  h5::write_2d(g, "particles/velocity", vel, 2);
  h5::write_1d(g, "particles/radius", f.radius);
  h5::write_1d(g, "particles/omega", f.omega);
  h5::write_1d(g, "particles/zone", f.zone);
  h5::write_1d(g, "particles/id", f.id);
  if (!f.magnus_ratio.empty()) h5::write_1d(g, "particles/magnus_ratio", f.magnus_ratio);
  h5::write_1d(g, "bonds/i", f.bond_i);
  h5::write_1d(g, "bonds/j", f.bond_j);
  h5::write_1d(g, "bonds/kind", f.bond_kind);
  int64_t mh = 0, cb = 0;
  for (auto kind : f.bond_kind) { mh += kind == kMhBond; cb += kind == kContactBond; }
  h5::write_attribute(g, "mh_bonds_intact", mh);
  h5::write_attribute(g, "contact_bonds_intact", cb);
  if (fluid && !f.porosity.empty()) {
    const std::size_t nx = static_cast<std::size_t>(fluid->state.nx);
    h5::write_2d(g, "fluid/excess_pressure", f.excess_pressure, nx);
    h5::write_2d(g, "fluid/porosity", f.porosity, nx);
    if (f.excess_pressure_lowpass.size() == f.porosity.size()) {
      h5::write_2d(g, "fluid/excess_pressure_lowpass", f.excess_pressure_lowpass, nx);
      h5::write_2d(g, "fluid/excess_pressure_amplitude", f.excess_pressure_amplitude, nx);
    }
    // (ny, nx, 2): stored 3D so the grid shape is kept.
    const hsize_t dims[3] = {static_cast<hsize_t>(fluid->state.ny), static_cast<hsize_t>(nx), 2};
    h5::Handle space(H5Screate_simple(3, dims, nullptr), H5Sclose);
    h5::Handle fg = h5::open_group(g, "fluid");
    h5::Handle ds(H5Dcreate2(fg, "velocity", H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Dclose);
    H5Dwrite(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, f.velocity.data());
  }
}

FrameRecord read_frame(hid_t file, const std::string& name) {
  FrameRecord f;
  auto g = h5::open_group(file, name);
  f.time = h5::read_double_attribute(g, "time");
  const auto damaged = [&](const std::string& what) {
    throw InputError(h5::file_name(file) + ": " + name + "/" + what + " (the file is damaged; rerun the stage that wrote it)");
  };
  const auto pos = h5::read_2d<double>(g, "particles/position");
  const auto vel = h5::read_2d<double>(g, "particles/velocity");
  if (pos.cols != 2 || vel.cols != 2 || vel.rows != pos.rows) damaged("particles/position and velocity are not (n, 2) alike");
  for (std::size_t i = 0; i < pos.rows; ++i) {
    f.x.push_back(pos.data[2 * i]); f.y.push_back(pos.data[2 * i + 1]);
    f.vx.push_back(vel.data[2 * i]); f.vy.push_back(vel.data[2 * i + 1]);
  }
  f.radius = h5::read_1d<double>(g, "particles/radius");
  f.omega = h5::read_1d<double>(g, "particles/omega");
  f.zone = h5::read_1d<int32_t>(g, "particles/zone");
  f.id = h5::read_1d<uint64_t>(g, "particles/id");
  if (h5::exists(g, "particles/magnus_ratio")) f.magnus_ratio = h5::read_1d<double>(g, "particles/magnus_ratio");
  f.bond_i = h5::read_1d<int32_t>(g, "bonds/i");
  f.bond_j = h5::read_1d<int32_t>(g, "bonds/j");
  f.bond_kind = h5::read_1d<int32_t>(g, "bonds/kind");
  const std::size_t n = pos.rows;
  if (f.radius.size() != n || f.omega.size() != n || f.zone.size() != n || f.id.size() != n ||
      (!f.magnus_ratio.empty() && f.magnus_ratio.size() != n))
    damaged("particles: the columns differ in length");
  if (f.bond_j.size() != f.bond_i.size() || f.bond_kind.size() != f.bond_i.size()) damaged("bonds: i, j and kind differ in length");
  for (std::size_t k = 0; k < f.bond_i.size(); ++k)
    if (f.bond_i[k] < 0 || f.bond_j[k] < 0 || static_cast<std::size_t>(f.bond_i[k]) >= n || static_cast<std::size_t>(f.bond_j[k]) >= n)
      damaged("bonds: an index lies outside the frame's disks");
  if (h5::exists(g, "fluid/excess_pressure")) {
    f.excess_pressure = h5::read_2d<double>(g, "fluid/excess_pressure").data;
    f.porosity = h5::read_2d<double>(g, "fluid/porosity").data;
    if (h5::exists(g, "fluid/excess_pressure_lowpass")) {
      f.excess_pressure_lowpass = h5::read_2d<double>(g, "fluid/excess_pressure_lowpass").data;
      f.excess_pressure_amplitude = h5::read_2d<double>(g, "fluid/excess_pressure_amplitude").data;
    }
    const std::size_t cells = f.porosity.size();
    if (f.excess_pressure.size() != cells || (!f.excess_pressure_lowpass.empty() && f.excess_pressure_lowpass.size() != cells) ||
        (!f.excess_pressure_amplitude.empty() && f.excess_pressure_amplitude.size() != cells))
      damaged("fluid: the cell fields differ in size");
    const auto vshape = h5::shape(g, "fluid/velocity");
    hsize_t count = 1;
    for (auto d : vshape) count *= d;
    if (vshape.empty() || vshape.back() != 2 || count != 2 * cells) damaged("fluid/velocity is not two numbers per cell");
    h5::Handle ds(H5Dopen2(g, "fluid/velocity", H5P_DEFAULT), H5Dclose);
    f.velocity.resize(2 * cells);
    H5Dread(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, f.velocity.data());
  }
  return f;
}

}  // namespace

void write_coupled_output(hid_t file, const CoupledRunReport& r, const Fluid* fluid) {
  const auto& H = r.history;
  for (std::size_t k = 0; k < H.names.size(); ++k) h5::write_1d(file, "/history/" + H.names[k], H.columns[k]);
  for (std::size_t k = 0; k < r.frames.size(); ++k) write_frame(file, k, r.frames[k], fluid);
  {
    // Where A, B and the rows were, and the lock-in profile once the hold cycles are over.
    const auto& M = r.monitoring;
    auto g = h5::create_group(file, "/results/shake-couple");
    h5::write_attribute(g, "monitor_A_disks", static_cast<int64_t>(M.disks_A));
    h5::write_attribute(g, "monitor_B_disks", static_cast<int64_t>(M.disks_B));
    h5::write_attribute(g, "monitor_A_depth", M.depth_A);
    h5::write_attribute(g, "monitor_B_depth", M.depth_B);
    const auto row_disks = [&](std::size_t k) {
      return static_cast<int64_t>(M.group_start.size() > k + 1 ? M.group_start[k + 1] - M.group_start[k] : 0);
    };
    h5::write_attribute(g, "row_A_disks", row_disks(0));
    h5::write_attribute(g, "row_B_disks", row_disks(1));
    h5::write_attribute(g, "row_x0", M.line_x0);
    h5::write_attribute(g, "row_x1", M.line_x1);
    h5::write_attribute(g, "ground_y", M.ground_y);
    h5::write_attribute(g, "lockin_frequency", M.rows.frequency);
    if (M.profile_done && M.profile_ratio.size() == M.profile_depth.size() && !M.profile_depth.empty()) {
      std::vector<double> table;
      std::vector<int64_t> disks;
      for (std::size_t k = 0; k < M.profile_depth.size(); ++k) {
        table.push_back(M.profile_depth[k]);
        table.push_back(M.profile_ratio[k]);
        disks.push_back(row_disks(k + 2));
      }
      h5::write_2d(g, "lockin_profile", table, 2);
      h5::write_1d(g, "lockin_profile_amplitude", M.profile_amplitude);
      if (M.profile_phase.size() == M.profile_depth.size()) {  // a checkpoint of before 2026-12-18 has none
        h5::write_1d(g, "lockin_profile_phase", M.profile_phase);
        h5::Handle ph = h5::open_object(g, "lockin_profile_phase");
        h5::write_attribute(ph, "units", "rad: each depth's lag behind the input at the lock-in frequency, wrapped to (-pi, pi]");
      }
      std::vector<int32_t> counts(disks.begin(), disks.end());
      h5::write_1d(g, "lockin_profile_disks", counts);
      h5::Handle ds = h5::open_object(g, "lockin_profile");
      h5::write_attribute(ds, "columns", "depth below the ground in front of the toe (m, model), amplitude over the input's");
      h5::write_attribute(ds, "window_start", M.profile.start);
      h5::write_attribute(ds, "window_end", M.profile.start + M.profile.length);
      h5::write_attribute(ds, "input_amplitude", M.profile_input_amplitude);
      h5::write_attribute(ds, "frequency", M.profile.frequency);
      h5::write_attribute(ds, "column_height", M.ground_y - M.base_y);
    }
  }
  if (fluid) {
    const auto& s = fluid->state;
    auto g = h5::create_group(file, "/fluid");
    h5::write_attribute(g, "origin_x", s.x0);
    h5::write_attribute(g, "origin_y", s.y0);
    h5::write_attribute(g, "spacing_x", s.dx);
    h5::write_attribute(g, "spacing_y", s.dy);
    h5::write_attribute(g, "nx", static_cast<int64_t>(s.nx));
    h5::write_attribute(g, "ny", static_cast<int64_t>(s.ny));
    h5::write_attribute(g, "gravity", s.gravity);
    h5::write_attribute(g, "porosity_floor_hits", s.porosity_floor_hits);
    const std::size_t nx = static_cast<std::size_t>(s.nx);
    std::vector<double> total(s.p.size());
    for (long j = 0; j < s.ny; ++j)
      for (long i = 0; i < s.nx; ++i) total[s.cell(i, j)] = fluid->hydrostatic_pressure(s.cell_y(j)) + s.p[s.cell(i, j)];
    h5::write_2d(g, "pressure", total, nx);
    h5::write_2d(g, "excess_pressure", s.p, nx);
    h5::write_2d(g, "porosity", s.eps, nx);
    h5::write_2d(g, "density", s.rho, nx);
    const auto cv = fluid->cell_velocity();
    const hsize_t dims[3] = {static_cast<hsize_t>(s.ny), nx, 2};
    h5::Handle space(H5Screate_simple(3, dims, nullptr), H5Sclose);
    h5::Handle ds(H5Dcreate2(g, "velocity", H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Dclose);
    H5Dwrite(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, cv.data());
    h5::write_2d(g, "face_velocity_x", s.u, nx + 1);
    h5::write_2d(g, "face_velocity_y", s.v, nx);
  }
}

bool read_fluid_state(const std::string& path, Fluid& fluid) {
  auto f = h5::open_file(path);
  if (!h5::exists(f, "/fluid/excess_pressure") || !h5::exists(f, "/fluid/face_velocity_x")) return false;
  auto& s = fluid.state;
  const auto p = h5::read_2d<double>(f, "/fluid/excess_pressure");
  if (p.rows != static_cast<std::size_t>(s.ny) || p.cols != static_cast<std::size_t>(s.nx)) {
    log_warning(path + ": /fluid has another grid than the case's; the fluid starts from hydrostatic rest");
    return false;
  }
  // The other fields on the same grid, finite, with a density above 0 and a porosity in (0, 1]:
  // anything else is a damaged file, not another grid.
  const auto field = [&](const char* name, std::size_t rows, std::size_t cols) {
    const std::string ds = std::string("/fluid/") + name;
    if (!h5::exists(f, ds)) throw InputError(path + ": " + ds + " is missing (the file is damaged; rerun the stage that wrote it)");
    auto m = h5::read_2d<double>(f, ds);
    if (m.rows != rows || m.cols != cols)
      throw InputError(path + ": " + ds + " has shape (" + std::to_string(m.rows) + ", " + std::to_string(m.cols) +
                       "), not (" + std::to_string(rows) + ", " + std::to_string(cols) + ") (the file is damaged)");
    for (double x : m.data)
      if (!std::isfinite(x)) throw InputError(path + ": " + ds + " holds a non-finite value (the file is damaged)");
    return m.data;
  };
  const auto ny = static_cast<std::size_t>(s.ny), nx = static_cast<std::size_t>(s.nx);
  for (double x : p.data)
    if (!std::isfinite(x)) throw InputError(path + ": /fluid/excess_pressure holds a non-finite value (the file is damaged)");
  s.p = p.data;
  s.eps = field("porosity", ny, nx);
  s.rho = field("density", ny, nx);
  s.u = field("face_velocity_x", ny, nx + 1);
  s.v = field("face_velocity_y", ny + 1, nx);
  for (double e : s.eps)
    if (!(e > 0.0 && e <= 1.0)) throw InputError(path + ": /fluid/porosity holds " + std::to_string(e) + ", outside (0, 1] (the file is damaged)");
  for (double r : s.rho)
    if (!(r > 0.0)) throw InputError(path + ": /fluid/density holds " + std::to_string(r) + " kg/m^3 (the file is damaged)");
  s.eps_old = s.eps;
  if (h5::has_attribute(h5::open_group(f, "/fluid"), "porosity_floor_hits"))
    s.porosity_floor_hits = h5::read_uint_attribute(h5::open_group(f, "/fluid"), "porosity_floor_hits");
  return true;
}

namespace {
// The fluid's per-cell arrays, by name (the checkpoint stores them all).
std::vector<std::pair<std::string, std::vector<double>*>> fluid_state_fields(FluidState& s) {
  return {{"p", &s.p}, {"rho", &s.rho}, {"eps", &s.eps}, {"eps_old", &s.eps_old}, {"u", &s.u}, {"v", &s.v},
          {"beta", &s.beta}, {"vbar_x", &s.vbar_x}, {"vbar_y", &s.vbar_y}, {"fx_extra", &s.fx_extra}, {"fy_extra", &s.fy_extra}};
}
}  // namespace

namespace {
// The lock-in monitoring's state in /checkpoint/monitoring, every number as it is (so a resumed run
// continues bit for bit).
void write_accumulator(hid_t parent, const std::string& name, const lockin::Accumulator& a) {
  auto g = h5::create_group(parent, name);
  h5::write_attribute(g, "frequency", a.frequency);
  h5::write_attribute(g, "start", a.start);
  h5::write_attribute(g, "length", a.length);
  h5::write_int_attribute(g, "window", a.window);
  h5::write_uint_attribute(g, "complete", a.complete ? 1 : 0);
  h5::write_uint_attribute(g, "samples", a.samples);
  h5::write_1d(g, "basis", std::vector<double>(a.basis.begin(), a.basis.end()));
  h5::write_uint_attribute(g, "channels", a.channels());
  if (!a.channel_sums.empty()) h5::write_1d(g, "channel_sums", a.channel_sums);
  h5::write_uint_attribute(g, "flags", a.flag.size());
  if (!a.flag.empty()) h5::write_1d(g, "flag", a.flag);
}

void read_accumulator(hid_t parent, const std::string& name, lockin::Accumulator& a, const std::string& path) {
  auto g = h5::open_group(parent, name);
  a.frequency = h5::read_double_attribute(g, "frequency");
  a.start = h5::read_double_attribute(g, "start");
  a.length = h5::read_double_attribute(g, "length");
  a.window = h5::read_int_attribute(g, "window");
  a.complete = h5::read_uint_attribute(g, "complete") != 0;
  a.samples = h5::read_uint_attribute(g, "samples");
  const auto basis = h5::read_1d<double>(g, "basis");
  if (basis.size() != a.basis.size())
    throw InputError(path + ": /checkpoint/monitoring/" + name + "/basis has the wrong length; delete the checkpoint");
  std::copy(basis.begin(), basis.end(), a.basis.begin());
  const uint64_t channels = h5::read_uint_attribute(g, "channels"), flags = h5::read_uint_attribute(g, "flags");
  a.channel_sums = channels ? h5::read_1d<double>(g, "channel_sums") : std::vector<double>{};
  a.flag = flags ? h5::read_1d<uint8_t>(g, "flag") : std::vector<uint8_t>{};
  if (a.channel_sums.size() != channels * lockin::kTerms || a.flag.size() != flags)
    throw InputError(path + ": /checkpoint/monitoring/" + name + " is inconsistent; delete the checkpoint");
}

// The held scalars, in this order.
std::vector<double*> monitoring_scalars(MonitoringState& M) {
  return {&M.ground_y, &M.base_y,   &M.line_x0,  &M.line_x1,  &M.depth_A,      &M.depth_B,      &M.amp_input,
          &M.amp_A,    &M.amp_B,    &M.soil_p01, &M.soil_p50, &M.soil_p99,     &M.soil_amp_p50, &M.soil_amp_p99,
          &M.soil_cells, &M.profile_input_amplitude};
}
std::vector<std::pair<std::string, std::vector<double>*>> monitoring_vectors(MonitoringState& M) {
  return {{"profile_depth", &M.profile_depth}, {"cell_mean", &M.cell_mean}, {"cell_amplitude", &M.cell_amplitude},
          {"profile_ratio", &M.profile_ratio}, {"profile_amplitude", &M.profile_amplitude},
          {"profile_phase", &M.profile_phase}};
}

void write_monitoring(hid_t parent, const MonitoringState& state) {
  auto& M = const_cast<MonitoringState&>(state);  // the accessors above serve reading too
  auto g = h5::create_group(parent, "monitoring");
  h5::write_uint_attribute(g, "started", M.started ? 1 : 0);
  h5::write_uint_attribute(g, "profile_done", M.profile_done ? 1 : 0);
  h5::write_int_attribute(g, "disks_A", M.disks_A);
  h5::write_int_attribute(g, "disks_B", M.disks_B);
  std::vector<double> scalars;
  for (double* v : monitoring_scalars(M)) scalars.push_back(*v);
  h5::write_1d(g, "scalars", scalars);
  if (!M.group_ids.empty()) h5::write_1d(g, "group_ids", M.group_ids);
  if (!M.group_start.empty()) h5::write_1d(g, "group_start", M.group_start);
  for (const auto& [name, v] : monitoring_vectors(M))
    if (!v->empty()) h5::write_1d(g, name, *v);
  write_accumulator(g, "rows", M.rows);
  write_accumulator(g, "cells", M.cells);
  write_accumulator(g, "profile", M.profile);
}

void read_monitoring(hid_t parent, MonitoringState& M, const std::string& path) {
  M = MonitoringState{};
  if (!h5::exists(parent, "monitoring")) return;  // an older checkpoint: started stays false
  auto g = h5::open_group(parent, "monitoring");
  M.started = h5::read_uint_attribute(g, "started") != 0;
  M.profile_done = h5::read_uint_attribute(g, "profile_done") != 0;
  M.disks_A = h5::read_int_attribute(g, "disks_A");
  M.disks_B = h5::read_int_attribute(g, "disks_B");
  const auto scalars = h5::read_1d<double>(g, "scalars");
  auto targets = monitoring_scalars(M);
  if (scalars.size() != targets.size())
    throw InputError(path + ": /checkpoint/monitoring/scalars has the wrong length; delete the checkpoint");
  for (std::size_t k = 0; k < targets.size(); ++k) *targets[k] = scalars[k];
  if (h5::exists(g, "group_ids")) M.group_ids = h5::read_1d<uint64_t>(g, "group_ids");
  if (h5::exists(g, "group_start")) M.group_start = h5::read_1d<uint64_t>(g, "group_start");
  if (M.started && (M.group_start.empty() || M.group_start.back() != M.group_ids.size()))
    throw InputError(path + ": /checkpoint/monitoring/group_start is inconsistent; delete the checkpoint");
  for (const auto& [name, v] : monitoring_vectors(M))
    if (h5::exists(g, name)) *v = h5::read_1d<double>(g, name);
  read_accumulator(g, "rows", M.rows, path);
  read_accumulator(g, "cells", M.cells, path);
  read_accumulator(g, "profile", M.profile, path);
}
}  // namespace

void write_checkpoint_extras(hid_t file, const CoupledRunReport& r, const DemSystem& sys, const Fluid* fluid,
                             const std::string& fingerprint) {
  auto g = h5::create_group(file, "/checkpoint");
  const auto& L = r.loop;
  stamp_checkpoint(g, fingerprint, static_cast<uint64_t>(sys.threads()));
  h5::write_uint_attribute(g, "steps_total", L.steps_total);
  h5::write_uint_attribute(g, "steps_done", L.steps_done);
  h5::write_uint_attribute(g, "steps_since_fluid", L.steps_since_fluid);
  h5::write_int_attribute(g, "coupling_interval", L.coupling_interval);
  h5::write_uint_attribute(g, "fluid_steps", L.fluid_steps);
  h5::write_uint_attribute(g, "next_frame", L.next_frame);
  h5::write_attribute(g, "next_history_time", L.next_history_time);
  h5::write_uint_attribute(g, "mh_at_start", L.mh_at_start);
  h5::write_uint_attribute(g, "contact_bonds_at_start", L.contact_bonds_at_start);
  h5::write_attribute(g, "energy_at_start", L.energy_at_start);
  h5::write_attribute(g, "face_angle_before", L.face_angle_before);
  h5::write_attribute(g, "mass_residual_max", L.mass_residual_max);
  h5::write_attribute(g, "magnus_max_ratio", L.magnus_max_ratio);
  h5::write_attribute(g, "magnus_fraction_above_005", L.magnus_fraction_above_005);
  h5::write_attribute(g, "max_drag_rate", L.max_drag_rate);
  h5::write_attribute(g, "energy_residual_max_relative", r.energy_residual_max_relative);
  h5::write_1d(g, "monitor_ids", L.monitor_ids);
  h5::write_1d(g, "monitor_origin", L.monitor_origin);
  write_monitoring(g, r.monitoring);
  const auto& E = sys.energy;
  h5::write_1d(g, "energy_ledger", std::vector<double>{E.work_gravity, E.work_walls, E.work_external, E.dashpot, E.friction,
                                                       E.hysteresis, E.rolling, E.bond_breakage, E.local_damping});
  h5::write_1d(g, "energy_ledger_state", sys.energy_ledger_state());
  const auto& x = sys.external;
  h5::write_uint_attribute(g, "external_enabled", x.enabled ? 1 : 0);
  if (x.fx.size() == sys.particles.size()) {
    h5::write_1d(g, "external/fx", x.fx);
    h5::write_1d(g, "external/fy", x.fy);
    h5::write_1d(g, "external/drag_rate", x.drag_rate);
    h5::write_1d(g, "external/ux", x.ux);
    h5::write_1d(g, "external/uy", x.uy);
    if (x.magnus_ratio.size() == x.fx.size()) h5::write_1d(g, "external/magnus_ratio", x.magnus_ratio);
    if (x.inertia_factor.size() == x.fx.size()) h5::write_1d(g, "external/inertia_factor", x.inertia_factor);
  }
  if (fluid) {
    // Every field of the fluid's state, so the next fluid step sees exactly what it would have.
    const auto& st = fluid->state;
    for (const auto& [name, v] : fluid_state_fields(const_cast<FluidState&>(st))) h5::write_1d(g, "fluid/" + name, *v);
    h5::write_attribute(g, "fluid_time", st.time);
    h5::write_uint_attribute(g, "fluid_steps_total", st.steps);
    h5::write_uint_attribute(g, "fluid_porosity_floor_hits", st.porosity_floor_hits);
    h5::write_attribute(g, "fluid_last_mass_residual", st.last_mass_residual);
  }
  h5::write_attribute(g, "complete", static_cast<int64_t>(1));
}

void read_checkpoint(const std::string& path, CoupledRunReport& rep, DemSystem& sys, Fluid* fluid,
                     const std::string& fingerprint) {
  auto f = h5::open_file(path);
  if (!h5::exists(f, "/checkpoint"))
    throw InputError(path + " is not a shake-couple checkpoint (no /checkpoint); delete it or run without --resume");
  auto g = h5::open_group(f, "/checkpoint");
  if (!h5::has_attribute(g, "complete"))
    throw InputError(path + " is an incomplete checkpoint; delete it to start over");
  check_checkpoint_stamp(g, path, fingerprint, static_cast<uint64_t>(sys.threads()));
  auto& L = rep.loop;
  L.steps_total = h5::read_uint_attribute(g, "steps_total");
  L.steps_done = h5::read_uint_attribute(g, "steps_done");
  L.steps_since_fluid = h5::read_uint_attribute(g, "steps_since_fluid");
  L.coupling_interval = h5::read_int_attribute(g, "coupling_interval");
  L.fluid_steps = h5::read_uint_attribute(g, "fluid_steps");
  L.next_frame = h5::read_uint_attribute(g, "next_frame");
  L.next_history_time = h5::read_double_attribute(g, "next_history_time");
  L.mh_at_start = h5::read_uint_attribute(g, "mh_at_start");
  L.contact_bonds_at_start = h5::read_uint_attribute(g, "contact_bonds_at_start");
  L.energy_at_start = h5::read_double_attribute(g, "energy_at_start");
  L.face_angle_before = h5::read_double_attribute(g, "face_angle_before");
  L.mass_residual_max = h5::read_double_attribute(g, "mass_residual_max");
  // Checkpoints of before 2026-12-18 (evening) lack the coupling's measures: their first row after
  // the resume shows 0 until the next fluid step.
  for (auto [name, v] : {std::pair<const char*, double*>{"magnus_max_ratio", &L.magnus_max_ratio},
                         {"magnus_fraction_above_005", &L.magnus_fraction_above_005}, {"max_drag_rate", &L.max_drag_rate}})
    if (h5::has_attribute(g, name)) *v = h5::read_double_attribute(g, name);
  rep.energy_residual_max_relative = h5::read_double_attribute(g, "energy_residual_max_relative");
  L.monitor_ids = h5::read_1d<uint64_t>(g, "monitor_ids");
  L.monitor_origin = h5::read_1d<double>(g, "monitor_origin");
  // A checkpoint's own numbers must be those a run can reach: the loop trusts them (a history time
  // far in the past would add rows for ever, a short array is read past its end).
  const auto damaged = [&](const std::string& what) {
    throw InputError(path + ": /checkpoint " + what + " (the checkpoint is damaged); delete it to start over");
  };
  if (L.steps_total == 0 || L.steps_done > L.steps_total)
    damaged("steps_done " + std::to_string(L.steps_done) + " of steps_total " + std::to_string(L.steps_total));
  if (!std::isfinite(L.next_history_time) || L.next_history_time < sys.time - sys.dt())
    damaged("next_history_time " + std::to_string(L.next_history_time) + " s lies before the checkpoint's time " +
            std::to_string(sys.time) + " s");
  if (L.monitor_origin.size() != 2 * L.monitor_ids.size())
    damaged("monitor_origin holds " + std::to_string(L.monitor_origin.size()) + " numbers for " +
            std::to_string(L.monitor_ids.size()) + " monitored disks");
  if (L.coupling_interval < 0 || (fluid && L.coupling_interval < 1))
    damaged("coupling_interval " + std::to_string(L.coupling_interval));
  read_monitoring(g, rep.monitoring, path);
  const auto e = h5::read_1d<double>(g, "energy_ledger");
  if (e.size() != 9) throw InputError(path + ": /checkpoint/energy_ledger has the wrong length; delete the checkpoint");
  auto& E = sys.energy;
  E.work_gravity = e[0]; E.work_walls = e[1]; E.work_external = e[2]; E.dashpot = e[3]; E.friction = e[4];
  E.hysteresis = e[5]; E.rolling = e[6]; E.bond_breakage = e[7]; E.local_damping = e[8];
  sys.restore_energy_ledger_state(h5::read_1d<double>(g, "energy_ledger_state"));
  auto& x = sys.external;
  x.enabled = h5::read_uint_attribute(g, "external_enabled") != 0;
  if (h5::exists(g, "external/fx")) {
    x.fx = h5::read_1d<double>(g, "external/fx");
    x.fy = h5::read_1d<double>(g, "external/fy");
    x.drag_rate = h5::read_1d<double>(g, "external/drag_rate");
    x.ux = h5::read_1d<double>(g, "external/ux");
    x.uy = h5::read_1d<double>(g, "external/uy");
    if (h5::exists(g, "external/magnus_ratio")) x.magnus_ratio = h5::read_1d<double>(g, "external/magnus_ratio");
    if (h5::exists(g, "external/inertia_factor")) x.inertia_factor = h5::read_1d<double>(g, "external/inertia_factor");
    else x.inertia_factor.assign(x.fx.size(), 1.0);
    const std::size_t n = sys.particles.size();
    for (const auto* v : {&x.fx, &x.fy, &x.drag_rate, &x.ux, &x.uy, &x.inertia_factor})
      if (v->size() != n) throw InputError(path + ": /checkpoint/external does not match the particles; delete the checkpoint");
    if (!x.magnus_ratio.empty() && x.magnus_ratio.size() != n)
      throw InputError(path + ": /checkpoint/external does not match the particles; delete the checkpoint");
  }
  if (fluid) {
    auto& st = fluid->state;
    for (const auto& [name, v] : fluid_state_fields(st)) {
      if (!h5::exists(g, "fluid/" + name))
        throw InputError(path + ": the checkpoint has no fluid field " + name + "; delete it to start over");
      auto data = h5::read_1d<double>(g, "fluid/" + name);
      // Cells nx ny, x-faces (nx + 1) ny, y-faces nx (ny + 1): the grid of this case.
      const std::size_t cells = static_cast<std::size_t>(st.nx * st.ny);
      const std::size_t expected = name == "u" ? cells + static_cast<std::size_t>(st.ny)
                                   : name == "v" ? cells + static_cast<std::size_t>(st.nx) : cells;
      if (data.size() != expected)
        throw InputError(path + ": the checkpoint's fluid grid differs from this case's; delete it to start over");
      *v = std::move(data);
    }
    st.time = h5::read_double_attribute(g, "fluid_time");
    st.steps = h5::read_uint_attribute(g, "fluid_steps_total");
    st.porosity_floor_hits = h5::read_uint_attribute(g, "fluid_porosity_floor_hits");
    st.last_mass_residual = h5::read_double_attribute(g, "fluid_last_mass_residual");
  }
  rep.history = HistoryTable{};
  for (const auto& name : h5::child_names(f, "/history")) rep.history.column(name) = h5::read_1d<double>(f, "/history/" + name);
  // keep the column order of a fresh run
  HistoryTable ordered;
  for (const char* name : kHistoryNames)
    if (const auto* c = rep.history.find(name)) ordered.column(name) = *c;
  for (std::size_t k = 0; k < rep.history.names.size(); ++k)
    if (!ordered.find(rep.history.names[k])) ordered.column(rep.history.names[k]) = rep.history.columns[k];
  rep.history = std::move(ordered);
  rep.frames.clear();
  if (h5::exists(f, "/frames"))
    for (const auto& name : h5::child_names(f, "/frames")) rep.frames.push_back(read_frame(f, "/frames/" + name));
}

}  // namespace mhslide
