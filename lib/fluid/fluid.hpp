#pragma once
// The pore fluid: locally averaged, slightly compressible flow on a staggered (MAC) grid
// (docs/physics.md section 5, Model A default, Model B option), solved for the excess pressure over the
// fluid's own compressible hydrostatic profile with the semi-implicit pressure correction of
// section 5: explicit advection (first-order upwind) and viscosity, pointwise implicit drag, and a
// symmetric positive-definite pressure-Helmholtz equation (matrix-free PCG with a Neumann-series
// preconditioner, fluid/pressure_solver.hpp) that makes acoustics and drag implicit. In dense cells
// the fluid can drop its own inertia (the drained form, fluid/fluid_regime.hpp). Boundaries, per
// side: a pressure (p' = 0, the static hydraulic pressure, or an imposed excess head) with zero
// normal velocity gradient, or impervious; the box walls are invisible to the fluid.
// Cell fields are y-major: index j*nx + i.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "fluid/sea_water.hpp"
#include "fluid/fluid_regime.hpp"
#include "fluid/grid_interpolation.hpp"
#include "fluid/pressure_solver.hpp"

namespace mhslide {

// docs/physics.md section 5 (docs/fluid.md, "Model B"). A: -eps grad p in the fluid, the disks get the
// drag and -V_s grad p, the reaction is the drag (and Magnus). B (Zhou et al. 2010's set II): -grad p
// in the fluid, the disks get the Model A drag over eps and the Archimedes force -V_s grad p_h, and
// the reaction is all of it (the Archimedes part cancels the fluid's -(1 - eps) grad p_h exactly).
enum class FluidModel { A, B };

struct FluidParams {
  double x0 = -1.8, y0 = 0.0;  // lower-left corner, m (the study: 7 x 3.2 m, box centred)
  double width = 7.0, height = 3.2;  // m
  long nx = 269, ny = 123;     // cells
  FluidProperties properties;
  double bulk_modulus = sea_water::kBulkModulus;          // K_f, Pa
  double surface_pressure = sea_water::kSurfacePressure;  // p at the top boundary (the sea surface), Pa
  FluidModel model = FluidModel::A;
  double porosity_floor = 0.25;      // eps_3D floor, hits counted
  double solver_tolerance = 1e-10;   // relative residual of the pressure equation
  long solver_max_iterations = 2000;
  long threads = 0;                  // OpenMP threads of the fluid loops (0: OpenMP default)
  // Smaller grids use fewer threads: the paper grid's 33,087 cells run on one (on the shared
  // 2-core machine a two-thread step measured slower than a one-thread one; docs/fluid.md, "Cost").
  long min_cells_per_thread = 40000;
  FluidRegimeParams regime;          // dynamic, drained or blended by porosity (fluid_regime.hpp)
  FluidBoundary boundary[4];         // left, right, bottom, top (Side): static pressure by default
  // Physical bounds: |p'| above this stops the run (RunError; 0: 2 rho_s |g| height, twice the
  // weight of a column of solid grains as tall as the domain, which no excess pressure can exceed;
  // without gravity that is 0, and only a non-finite p' stops the run).
  double max_excess_pressure = 0.0;  // Pa
  double max_fluid_speed = 1e3;      // m/s; above it the run stops (RunError)
};

struct FluidState {
  long nx = 0, ny = 0;
  double x0 = 0, y0 = 0, dx = 0, dy = 0;
  std::vector<double> p;        // excess pressure p - p_h(y), cells, Pa
  std::vector<double> rho;      // density, cells, kg/m^3
  std::vector<double> eps;      // 3D porosity, cells
  std::vector<double> eps_old;  // at the previous fluid step
  std::vector<double> u, v;     // interstitial velocity on x-faces ((nx+1) ny) and y-faces (nx (ny+1)), m/s
  // Coupling fields per cell, from the particles.
  std::vector<double> beta;     // interphase coefficient, kg m^-3 s^-1
  std::vector<double> vbar_x, vbar_y;   // solid-volume mean particle velocity, m/s
  std::vector<double> fx_extra, fy_extra;  // explicit force per volume on the fluid (Magnus), N/m^3
  std::vector<double> inertia_weight;   // w of the last step: 1 dynamic, 0 drained (fluid_regime.hpp)
  // Pore water carried by the disks of a cell per unit disk area (kg/m^3), from the coupling's map
  // (drained_added_mass_density); 0 where the fluid keeps its own inertia.
  std::vector<double> added_mass_density;
  double gravity = 9.81;        // |g| of the hydrostatic profile, m/s^2
  double time = 0;
  uint64_t steps = 0;
  uint64_t porosity_floor_hits = 0;
  double last_mass_residual = 0;  // |change of mass - net inflow| / mass, last step
  long last_iterations = 0;

  std::size_t cell(long i, long j) const { return static_cast<std::size_t>(j * nx + i); }
  std::size_t uface(long i, long j) const { return static_cast<std::size_t>(j * (nx + 1) + i); }
  std::size_t vface(long i, long j) const { return static_cast<std::size_t>(j * nx + i); }
  double cell_x(long i) const { return x0 + (i + 0.5) * dx; }
  double cell_y(long j) const { return y0 + (j + 0.5) * dy; }
};

class Fluid {
 public:
  FluidParams params;
  FluidState state;

  void initialize(const FluidParams& p, double gravity);  // hydrostatic rest
  // Hydrostatic density and pressure at height y (the fluid's own compressible profile).
  double hydrostatic_density(double y) const { return hydrostatic_density_from_top(hydrostatic_top_density(), y); }
  double hydrostatic_pressure(double y) const;
  // The density at the top of the domain (the sea surface), and the profile from it: callers that
  // need rho_h at many heights take the top density once (it costs an exp).
  double hydrostatic_top_density() const;
  double hydrostatic_density_from_top(double rho_top, double y) const {
    // rho = rho_ref exp((p - p_ref)/K) and dp/dz = rho g give 1/rho = 1/rho_top - g z / K.
    const double z = std::max(0.0, params.y0 + params.height - y);
    return sea_water::density_at_depth(rho_top, state.gravity, z, params.bulk_modulus);
  }
  // One step of dt (s): predictor, implicit drag, pressure correction, update.
  void step(double dt);
  // Interpolated fields at a point (inline: the coupling calls them for every disk).
  void velocity_at(double x, double y, double& ux, double& uy) const;
  void excess_pressure_gradient_at(double x, double y, double& gx, double& gy) const {
    const long c = cell_index_at(x, y);
    if (c < 0) { gx = gy = 0.0; return; }
    excess_pressure_gradient_in_cell(c % state.nx, c / state.nx, gx, gy);
  }
  // The same for a point in cell (i, j) of the grid: central differences of the cell pressures
  // (the boundary value half a cell away at the sides).
  void excess_pressure_gradient_in_cell(long i, long j, double& gx, double& gy) const;
  double porosity_at(double x, double y) const;
  // -1 outside. Grid coordinates are (x - x0) (1/dx), (y - y0) (1/dy): the coupling forms the
  // same products for every disk (a multiplication costs a fraction of a division).
  long cell_index_at(double x, double y) const {
    const auto& s = state;
    const long i = static_cast<long>(std::floor((x - s.x0) * (1.0 / s.dx)));
    const long j = static_cast<long>(std::floor((y - s.y0) * (1.0 / s.dy)));
    if (i < 0 || j < 0 || i >= s.nx || j >= s.ny) return -1;
    return j * s.nx + i;
  }
  double total_mass() const;  // sum eps rho V, kg per metre
  double max_speed() const;
  // Cell-centred velocity (ny, nx, 2) for output.
  std::vector<double> cell_velocity() const;
  double advective_time_step_limit(double cfl = 0.5) const;
  // The boundary value of p' on a side (0 for an impervious side: never read there).
  double boundary_pressure(Side side) const {
    return params.boundary[side].kind == BoundaryKind::pressure ? params.boundary[side].excess_pressure : 0.0;
  }
  bool impervious(Side side) const { return params.boundary[side].kind == BoundaryKind::impervious; }
  // The |p'| bound in use (FluidParams::max_excess_pressure, or its default from the domain).
  double excess_pressure_bound(double solid_density = 2600.0) const;
  // Throws RunError naming the cause and the fix when p' or the fluid speed leave their bounds or
  // are not finite (called after every step).
  void check_physical_bounds() const;

 private:
  FivePointSystem system_;  // the pressure equation's stencil, refilled every step
  struct Work {
    std::vector<double> rho_h, p_h, rx, ry, us, vs, Du, Dv, rhs, q, flux_x, flux_y, mass_rows;
  } work_;
};

inline void Fluid::velocity_at(double x, double y, double& ux, double& uy) const {
  const auto& s = state;
  // u on x-faces at (x0 + i dx, y0 + (j + 1/2) dy); v on y-faces at (x0 + (i + 1/2) dx, y0 + j dy).
  const double fi = (x - s.x0) * (1.0 / s.dx), fj = (y - s.y0) * (1.0 / s.dy);
  ux = bilinear_on_grid(s.u.data(), s.nx + 1, s.ny, fi, fj - 0.5);
  uy = bilinear_on_grid(s.v.data(), s.nx, s.ny + 1, fi - 0.5, fj);
}

inline void Fluid::excess_pressure_gradient_in_cell(long i, long j, double& gx, double& gy) const {
  const auto& s = state;
  const double* p = s.p.data() + j * s.nx + i;
  const double pc = p[0];
  // Neighbour values; outside the grid the boundary value (p' = 0 or an imposed excess), or at an
  // impervious side the cell's own (zero normal gradient).
  const double pw = i > 0 ? p[-1] : (impervious(kLeft) ? pc : boundary_pressure(kLeft));
  const double pe = i + 1 < s.nx ? p[1] : (impervious(kRight) ? pc : boundary_pressure(kRight));
  const double ps = j > 0 ? p[-s.nx] : (impervious(kBottom) ? pc : boundary_pressure(kBottom));
  const double pn = j + 1 < s.ny ? p[s.nx] : (impervious(kTop) ? pc : boundary_pressure(kTop));
  const double hxl = i > 0 ? s.dx : 0.5 * s.dx, hxr = i + 1 < s.nx ? s.dx : 0.5 * s.dx;
  const double hyl = j > 0 ? s.dy : 0.5 * s.dy, hyr = j + 1 < s.ny ? s.dy : 0.5 * s.dy;
  gx = 0.5 * ((pe - pc) / hxr + (pc - pw) / hxl);
  gy = 0.5 * ((pn - pc) / hyr + (pc - ps) / hyl);
}

}  // namespace mhslide
