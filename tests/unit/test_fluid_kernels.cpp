// Unit tests of the fluid's and the coupling's fast paths (docs/fluid.md, "Cost"): the x^0.45 of
// the Magnus coefficient against std::pow, the circular segment against the general
// inclusion-exclusion of quadrant areas, the coupling's two- and four-cell overlap paths against
// the cell-by-cell exact areas, the pressure solver's Neumann preconditioner against the Jacobi
// one, and the bits of the coupling, the fluid step and the solver on one and two threads.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <vector>

#ifdef _OPENMP
#include <omp.h>
#endif

#include "core/constants.hpp"
#include "core/random.hpp"
#include "coupling/coupling.hpp"
#include "coupling/magnus.hpp"
#include "coupling/porosity_mapping.hpp"
#include "fluid/fluid.hpp"
#include "fluid/pressure_solver.hpp"
#include "integrate/dem_system.hpp"

using namespace mhslide;
using Catch::Detail::Approx;

namespace {

constexpr double kUlp = 2.220446049250313e-16;

// A jittered square lattice of disks (d = a (1 + U(0, 0.01)): a few contacts) in a box, with small
// random velocities and spins.
void lattice(DemSystem& sys, long nxd, long nyd, double a) {
  Random rng(7);
  uint64_t id = 1;
  for (long j = 0; j < nyd; ++j)
    for (long i = 0; i < nxd; ++i)
      sys.particles.add(id++, (i + 0.5) * a + rng.uniform(-1e-4, 1e-4), (j + 0.5) * a + rng.uniform(-1e-4, 1e-4),
                        0.5 * a * rng.uniform(0.98, 1.0), 2600.0);
  for (std::size_t i = 0; i < sys.particles.size(); ++i) {
    sys.particles.vx[i] = 0.01 * rng.uniform(-1.0, 1.0);
    sys.particles.vy[i] = 0.01 * rng.uniform(-1.0, 1.0);
    sys.particles.omega[i] = rng.uniform(-5.0, 5.0);
  }
  sys.walls = make_box_walls(0, nxd * a, 0, nyd * a + 0.5, false);
  sys.gravity = {0, -9810};
  sys.settings.threads = 1;  // the DEM's bits depend on its thread count: one thread
  sys.settings.min_particles_per_thread = 1;
  sys.initialize();
}

}  // namespace

TEST_CASE("pow_045: x^0.45 within a few ulp of std::pow", "[unit]") {
  Random rng(3);
  double worst = 0;
  for (int k = 0; k < 200000; ++k) {
    const double x = std::exp(rng.uniform(-30.0, 30.0));  // Gamma from 1e-13 to 1e13
    const double a = pow_045(x), b = std::pow(x, 0.45);
    worst = std::max(worst, std::fabs(a - b) / b / kUlp);
  }
  // std::pow(x, 0.45) takes the double nearest 0.45 (0.45 + 1.1e-17): x^(1.1e-17) departs from 1 by
  // 30 x 1.1e-17 = 1.5 ulp at ln x = 30; pow_045 splits the exponent 9/20 exactly.
  WARN("pow_045 against std::pow(x, 0.45), ln x in [-30, 30]: worst " << worst << " ulp");
  CHECK(worst < 4.0);
  CHECK(pow_045(1.0) == 1.0);
  CHECK(pow_045(0.0) == 0.0);
  CHECK(std::isnan(pow_045(std::nan(""))));
  CHECK(pow_045(1e-310) == std::pow(1e-310, 0.45));  // subnormal: std::pow itself
}

TEST_CASE("circular segment: the cap area against the inclusion-exclusion of quadrant areas", "[unit]") {
  const double r = 0.0038, full = kPi * r * r;
  for (double h : {0.0, 0.1 * r, 0.5 * r, 0.9 * r, 0.999 * r, r, 1.5 * r}) {
    // The disk beyond x = h: the rectangle [h, 1] x [-1, 1].
    const double ref = disk_rectangle_overlap(0, 0, r, h, 1, -1, 1);
    CHECK(std::fabs(disk_cap_area(r, h) - ref) <= 1e-14 * full);
    CHECK(std::fabs(disk_half_plane_area(r, -h, full) - ref) <= 1e-14 * full);      // left of -h = beyond h
    CHECK(std::fabs(disk_half_plane_area(r, h, full) - (full - ref)) <= 1e-14 * full);
  }
  CHECK(disk_cap_area(r, r) == 0.0);
  CHECK(disk_cap_area(r, 0.0) == Approx(0.5 * full).epsilon(1e-15));
}

TEST_CASE("coupling: the two- and four-cell overlap paths give the exact cell areas", "[unit]") {
  // Disks of d = 7.6 mm in 26 mm cells anywhere on a 4 x 4 grid: each one alone, its solid area
  // per cell from the coupling against the cell-by-cell inclusion-exclusion.
  Random rng(11);
  const double h = 0.026, r = 0.0038;
  double worst = 0;
  int two = 0, four = 0;
  for (int k = 0; k < 400; ++k) {
    DemSystem sys;
    const double x = rng.uniform(h + r, 3 * h - r), y = rng.uniform(h + r, 3 * h - r);
    sys.particles.add(1, x, y, r, 2600.0);
    sys.particles.update_derived();
    Fluid fluid;
    FluidParams fp;
    fp.x0 = 0;
    fp.y0 = 0;
    fp.width = fp.height = 4 * h;
    fp.nx = fp.ny = 4;
    fp.porosity_floor = 0.0;
    fluid.initialize(fp, 9.81);
    Coupling cpl;
    cpl.map_particles_to_fluid(sys, fluid);
    const FluidState& s = fluid.state;
    int touched = 0;
    for (long j = 0; j < 4; ++j)
      for (long i = 0; i < 4; ++i) {
        const double ref = disk_rectangle_overlap(x, y, r, i * h, (i + 1) * h, j * h, (j + 1) * h);
        const double eps_ref = porosity_3d_from_2d(std::max(0.0, 1.0 - ref / (s.dx * s.dy)));
        worst = std::max(worst, std::fabs(s.eps[s.cell(i, j)] - eps_ref));
        touched += ref > 1e-30;
      }
    two += touched == 2;
    four += touched == 4;
  }
  WARN("overlap paths: 400 disks (" << two << " over two cells, " << four << " over four), worst porosity difference "
                                    << worst);
  CHECK(two > 50);
  CHECK(four > 5);
  CHECK(worst < 1e-14);
}

TEST_CASE("pressure solver: Neumann and Jacobi preconditioners, one and two threads", "[unit]") {
  // A five-point system like the fluid's: diagonal = compressibility term + the neighbour
  // coefficients (strictly dominant), coefficients varying over the grid, zero across the edges.
  const long nx = 60, ny = 40;
  FivePointSystem A;
  A.resize(nx, ny);
  Random rng(5);
  for (long j = 0; j < ny; ++j)
    for (long i = 0; i < nx; ++i) {
      const long c = j * nx + i;
      A.east[c] = i + 1 < nx ? rng.uniform(0.5, 2.0) : 0.0;
      A.north[c] = j + 1 < ny ? rng.uniform(0.5, 2.0) : 0.0;
    }
  std::vector<double> b(static_cast<std::size_t>(nx * ny));
  for (long j = 0; j < ny; ++j)
    for (long i = 0; i < nx; ++i) {
      const long c = j * nx + i;
      const double w = i > 0 ? A.east[c - 1] : 1.0, s = j > 0 ? A.north[c - nx] : 1.0;  // edge: Dirichlet 1
      A.diag[c] = 0.3 + w + A.east[c] + s + A.north[c];
      b[c] = rng.uniform(-1.0, 1.0);
    }
  auto residual = [&](const std::vector<double>& x) {
    double rr = 0, bb = 0;
    for (long j = 0; j < ny; ++j)
      for (long i = 0; i < nx; ++i) {
        const long c = j * nx + i;
        double ax = A.diag[c] * x[c];
        if (i > 0) ax -= A.east[c - 1] * x[c - 1];
        if (i + 1 < nx) ax -= A.east[c] * x[c + 1];
        if (j > 0) ax -= A.north[c - nx] * x[c - nx];
        if (j + 1 < ny) ax -= A.north[c] * x[c + nx];
        rr += (b[c] - ax) * (b[c] - ax);
        bb += b[c] * b[c];
      }
    return std::sqrt(rr / bb);
  };
  std::vector<double> xn1, xn2, xj;
  A.threads = 1;
  const SolveResult n1 = solve_five_point_cg(A, b, xn1, 1e-10, 1000);
  A.threads = 2;
  const SolveResult n2 = solve_five_point_cg(A, b, xn2, 1e-10, 1000);
  A.threads = 1;
  A.preconditioner = Preconditioner::jacobi;
  const SolveResult jr = solve_five_point_cg(A, b, xj, 1e-10, 1000);
  WARN("60 x 40 system to 1e-10: Neumann " << n1.iterations << " iterations (residual " << residual(xn1) << "), Jacobi "
                                           << jr.iterations << " (" << residual(xj) << ")");
  REQUIRE(n1.converged);
  REQUIRE(jr.converged);
  CHECK(residual(xn1) <= 1e-10);
  CHECK(residual(xj) <= 1e-10);
  CHECK(n1.iterations < jr.iterations);
  CHECK(xn1 == xn2);  // the same bits on one and two threads
  CHECK(n1.iterations == n2.iterations);
  double dmax = 0, xmax = 0;
  for (std::size_t c = 0; c < xn1.size(); ++c) {
    dmax = std::max(dmax, std::fabs(xn1[c] - xj[c]));
    xmax = std::max(xmax, std::fabs(xj[c]));
  }
  CHECK(dmax <= 1e-8 * xmax);
}

TEST_CASE("coupling and fluid step: the same bits on one and two threads", "[unit]") {
  // 9,600 disks in 3 chunks of the coupling, a 40 x 30 grid; both thread counts run the same
  // sequence (DEM steps, map, step, forces) three times.
  struct Out {
    std::vector<double> eps, beta, vbx, p, u, v, fx_extra, fx, fy, rate;
  };
  auto run = [](int threads) {
#ifdef _OPENMP
    const int saved = omp_get_max_threads();
    omp_set_num_threads(threads);
#endif
    DemSystem sys;
    lattice(sys, 120, 80, 0.0075);
    sys.settings.threads = threads;
    Fluid fluid;
    FluidParams fp;
    fp.x0 = -0.05;
    fp.y0 = 0.0;
    fp.width = 1.0;
    fp.height = 0.75;
    fp.nx = 40;
    fp.ny = 30;
    fp.threads = threads;
    fp.min_cells_per_thread = 1;
    fluid.initialize(fp, 9810);
    Coupling cpl;
    cpl.map_particles_to_fluid(sys, fluid);
    fluid.state.eps_old = fluid.state.eps;
    cpl.fluid_forces_on_particles(sys, fluid);
    for (int k = 0; k < 3; ++k) {
      // The DEM on one thread in both runs (its bits depend on its thread count), the coupling
      // (which takes the DEM's setting) and the fluid on `threads`.
      sys.settings.threads = 1;
      sys.advance(5);
      sys.settings.threads = threads;
      cpl.map_particles_to_fluid(sys, fluid);
      fluid.step(5 * sys.dt());
      cpl.fluid_forces_on_particles(sys, fluid);
    }
#ifdef _OPENMP
    omp_set_num_threads(saved);
#endif
    const FluidState& s = fluid.state;
    return Out{s.eps, s.beta, s.vbar_x, s.p, s.u, s.v, s.fx_extra, sys.external.fx, sys.external.fy,
               sys.external.drag_rate};
  };
  const Out one = run(1), two = run(2);
  CHECK(one.eps == two.eps);
  CHECK(one.beta == two.beta);
  CHECK(one.vbx == two.vbx);
  CHECK(one.p == two.p);
  CHECK(one.u == two.u);
  CHECK(one.v == two.v);
  CHECK(one.fx_extra == two.fx_extra);
  CHECK(one.fx == two.fx);
  CHECK(one.fy == two.fy);
  CHECK(one.rate == two.rate);
  double pmax = 0;
  for (double v : one.p) pmax = std::max(pmax, std::fabs(v));
  CHECK(pmax > 0);  // the fluid really moved
}
