#include "scene/coupled_run.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "contact/bond_state.hpp"
#include "core/error.hpp"
#include "core/progress.hpp"
#include "io/hdf5.hpp"

namespace mhslide {

long choose_coupling_interval(const CoupledRunParams& p, double dem_dt) {
  if (p.coupling_interval > 0) return p.coupling_interval;
  // PHYSICS.md section 5: acoustics and drag are implicit, so the limits are the advective CFL
  // (checked at run time) and dt_f <= 1/(20 f_m) while shaking.
  return std::max(1L, static_cast<long>(std::floor(p.max_fluid_step / dem_dt)));
}

namespace {

FrameRecord make_frame(const DemSystem& sys, const Fluid* fluid) {
  FrameRecord f;
  const auto& p = sys.particles;
  f.time = sys.time;
  f.x = p.x; f.y = p.y; f.vx = p.vx; f.vy = p.vy; f.radius = p.radius; f.omega = p.omega; f.zone = p.zone;
  if (fluid) {
    f.excess_pressure = fluid->state.p;
    f.velocity = fluid->cell_velocity();
    f.porosity = fluid->state.eps;
  }
  return f;
}

double mh_intact_fraction(const DemSystem& sys, std::size_t mh_at_start) {
  return mh_at_start ? static_cast<double>(sys.intact_bonds(kMhBond)) / mh_at_start : 1.0;
}

}  // namespace

CoupledRunReport run_coupled(DemSystem& sys, Fluid* fluid, Coupling* coupling, const CoupledRunParams& p) {
  CoupledRunReport rep;
  const auto t_start = std::chrono::steady_clock::now();
  const double dt = sys.dt();
  const double t0 = sys.time;
  const double model_duration = p.duration / p.scale_N;
  const uint64_t nsteps = static_cast<uint64_t>(std::llround(model_duration / dt));
  const long nc = fluid ? choose_coupling_interval(p, dt) : 0;
  rep.coupling_interval = nc;
  sys.buoyancy.enabled = !fluid && p.static_buoyancy;
  sys.buoyancy.sea_level = p.sea_level;
  sys.settings.local_damping = 0.0;
  const std::size_t mh0 = sys.intact_bonds(kMhBond);
  if (fluid) {
    char line[200];
    std::snprintf(line, sizeof line, "shake-couple: fluid grid %ld x %ld (cells %.3g x %.3g m), one fluid step per %ld DEM steps (dt_f = %.3g s)",
                  fluid->state.nx, fluid->state.ny, fluid->state.dx, fluid->state.dy, nc, nc * dt);
    log_info(line);
    coupling->map_particles_to_fluid(sys, *fluid);
    fluid->state.eps_old = fluid->state.eps;  // start from rest: no porosity change yet
    coupling->fluid_forces_on_particles(sys, *fluid);
  }
  std::vector<double> frame_model_times;
  for (double t : p.frame_times) frame_model_times.push_back(t / p.scale_N);
  std::sort(frame_model_times.begin(), frame_model_times.end());
  std::size_t next_frame = 0;
  rep.frames.push_back(make_frame(sys, fluid));
  const uint64_t hist_every = std::max<uint64_t>(1, static_cast<uint64_t>(p.history_interval / dt));
  Progress prog("shake-couple", model_duration * p.scale_N);
  double fluid_seconds = 0.0;
  for (uint64_t s = 0; s < nsteps; ++s) {
    const bool record = (s + 1) % hist_every == 0 || s + 1 == nsteps;
    StepMeasures m = sys.advance(1, record);
    if (fluid && (s + 1) % static_cast<uint64_t>(nc) == 0) {
      const auto tf = std::chrono::steady_clock::now();
      coupling->map_particles_to_fluid(sys, *fluid);
      const double dt_f = nc * dt;
      if (fluid->advective_time_step_limit() < dt_f)
        log_warning("the fluid's advective CFL limit is below the fluid step; lower coupling_interval");
      fluid->step(dt_f);
      coupling->fluid_forces_on_particles(sys, *fluid);
      fluid_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - tf).count();
      ++rep.fluid_steps;
    }
    if (record) {
      rep.h_time.push_back(sys.time);
      rep.h_max_speed.push_back(m.max_speed);
      rep.h_kinetic.push_back(sys.particles.kinetic_energy_translational() + sys.particles.kinetic_energy_rotational());
      rep.h_mh_intact.push_back(mh_intact_fraction(sys, mh0));
      if (fluid) {
        const auto [mn, mx] = std::minmax_element(fluid->state.p.begin(), fluid->state.p.end());
        rep.h_pmin.push_back(*mn);
        rep.h_pmax.push_back(*mx);
        rep.h_mass_residual.push_back(fluid->state.last_mass_residual);
      } else {
        rep.h_pmin.push_back(0.0);
        rep.h_pmax.push_back(0.0);
        rep.h_mass_residual.push_back(0.0);
      }
      char extra[160];
      std::snprintf(extra, sizeof extra, "prototype t = %.4g s  vmax %.3g m/s  p_ex %.3g..%.3g Pa", (sys.time - t0) * p.scale_N,
                    m.max_speed, rep.h_pmin.back(), rep.h_pmax.back());
      prog.update((sys.time - t0) * p.scale_N, extra);
    }
    while (next_frame < frame_model_times.size() && sys.time - t0 >= frame_model_times[next_frame] - 0.5 * dt) {
      rep.frames.push_back(make_frame(sys, fluid));
      ++next_frame;
    }
  }
  if (rep.frames.back().time != sys.time) rep.frames.push_back(make_frame(sys, fluid));
  rep.steps = static_cast<long>(nsteps);
  rep.fluid_seconds = fluid_seconds;
  rep.total_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  prog.finish();
  return rep;
}

void write_coupled_output(hid_t file, const CoupledRunReport& r, const Fluid* fluid) {
  h5::write_1d(file, "/history/time", r.h_time);
  h5::write_1d(file, "/history/max_particle_speed", r.h_max_speed);
  h5::write_1d(file, "/history/excess_pressure_min", r.h_pmin);
  h5::write_1d(file, "/history/excess_pressure_max", r.h_pmax);
  h5::write_1d(file, "/history/energy_kinetic", r.h_kinetic);
  h5::write_1d(file, "/history/mh_bonds_intact_fraction", r.h_mh_intact);
  h5::write_1d(file, "/history/fluid_mass_residual", r.h_mass_residual);
  for (std::size_t k = 0; k < r.frames.size(); ++k) {
    const auto& f = r.frames[k];
    char name[32];
    std::snprintf(name, sizeof name, "/frames/%06zu", k);
    auto g = h5::create_group(file, name);
    h5::write_attribute(g, "time", f.time);
    std::vector<double> pos, vel;
    for (std::size_t i = 0; i < f.x.size(); ++i) { pos.push_back(f.x[i]); pos.push_back(f.y[i]); vel.push_back(f.vx[i]); vel.push_back(f.vy[i]); }
    h5::write_2d(g, "particles/position", pos, 2);
    h5::write_2d(g, "particles/velocity", vel, 2);
    h5::write_1d(g, "particles/radius", f.radius);
    h5::write_1d(g, "particles/omega", f.omega);
    h5::write_1d(g, "particles/zone", f.zone);
    if (fluid && !f.porosity.empty()) {
      const std::size_t nx = static_cast<std::size_t>(fluid->state.nx);
      h5::write_2d(g, "fluid/excess_pressure", f.excess_pressure, nx);
      h5::write_2d(g, "fluid/porosity", f.porosity, nx);
      // (ny, nx, 2) written as (ny*nx, 2) rows would lose the grid shape: store it 3D.
      const hsize_t dims[3] = {static_cast<hsize_t>(fluid->state.ny), static_cast<hsize_t>(nx), 2};
      h5::Handle space(H5Screate_simple(3, dims, nullptr), H5Sclose);
      h5::Handle fg = h5::create_group(g, "fluid");
      h5::Handle ds(H5Dcreate2(fg, "velocity", H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Dclose);
      H5Dwrite(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, f.velocity.data());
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
  s.p = p.data;
  s.eps = h5::read_2d<double>(f, "/fluid/porosity").data;
  s.eps_old = s.eps;
  s.rho = h5::read_2d<double>(f, "/fluid/density").data;
  s.u = h5::read_2d<double>(f, "/fluid/face_velocity_x").data;
  s.v = h5::read_2d<double>(f, "/fluid/face_velocity_y").data;
  return true;
}

}  // namespace mhslide
