#pragma once
// The pore fluid: locally averaged, slightly compressible flow on a staggered (MAC) grid
// (PHYSICS.md section 5, Model A default, Model B option), solved for the excess pressure over the
// fluid's own compressible hydrostatic profile with the semi-implicit pressure correction of
// section 5: explicit advection (first-order upwind) and viscosity, pointwise implicit drag, and a
// symmetric positive-definite pressure-Helmholtz equation (matrix-free Jacobi-PCG) that makes
// acoustics and drag implicit. Boundaries: static hydraulic pressure on every side (p' = 0) or an
// imposed excess head on one side (seepage); velocities have zero normal gradient; the box walls
// are invisible to the fluid. Cell fields are y-major: index j*nx + i.
#include <string>
#include <vector>

#include "coupling/drag_laws.hpp"
#include "fluid/pressure_solver.hpp"

namespace mhslide {

enum class FluidModel { A, B };

struct FluidParams {
  double x0 = -1.8, y0 = 0.0;  // lower-left corner, m (the study: 7 x 3.2 m, box centred)
  double width = 7.0, height = 3.2;  // m
  long nx = 269, ny = 123;     // cells
  FluidProperties properties;
  double bulk_modulus = 2.2e9;       // K_f, Pa
  double surface_pressure = 101325;  // p at the top boundary (the sea surface), Pa
  FluidModel model = FluidModel::A;
  double porosity_floor = 0.25;      // eps_3D floor, hits counted
  double solver_tolerance = 1e-10;   // relative residual of the pressure equation
  long solver_max_iterations = 2000;
  long threads = 0;                  // OpenMP threads of the fluid loops (0: OpenMP default)
  long min_cells_per_thread = 10000; // smaller grids use fewer threads
  // Seepage: an imposed excess pressure on the bottom boundary (Pa; 0 = static on all sides).
  double bottom_excess_pressure = 0.0;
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
  double hydrostatic_density(double y) const;
  double hydrostatic_pressure(double y) const;
  // One step of dt (s): predictor, implicit drag, pressure correction, update.
  void step(double dt);
  // Interpolated fields at a point.
  void velocity_at(double x, double y, double& ux, double& uy) const;
  void excess_pressure_gradient_at(double x, double y, double& gx, double& gy) const;
  double porosity_at(double x, double y) const;
  long cell_index_at(double x, double y) const;  // -1 outside
  double total_mass() const;  // sum eps rho V, kg per metre
  double max_speed() const;
  // Cell-centred velocity (ny, nx, 2) for output.
  std::vector<double> cell_velocity() const;
  double advective_time_step_limit(double cfl = 0.5) const;

 private:
  FivePointSystem system_;  // the pressure equation's stencil, refilled every step
  struct Work {
    std::vector<double> rho_h, p_h, drho, ex, rx, bx, vbx, fxx, ey, ry, by, vby, fyy, dry, u0, v0, us, vs, Du, Dv, rhs, q;
  } work_;
};

}  // namespace mhslide
