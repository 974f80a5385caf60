// Hard cases (issue 7): each either stays stable within its tolerance or is refused / stopped with an
// error naming the cause. The time step at and above critical, a particle of density ratio 1.04 with a
// coupling step far above its drag relaxation time, the porosity floor of the densest packing, the
// softest normal stiffness at 1000 g, a bond-breakage cascade under the energy ledger, and particles
// leaving the domain or the fluid grid.
//
// Units: SI, per metre of disk thickness (mass rho pi r^2); the fluid grid is one metre thick.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <fcntl.h>
#include <unistd.h>

#ifdef _OPENMP
#include <omp.h>
#endif

#include "core/constants.hpp"
#include "core/error.hpp"
#include "coupling/coupling.hpp"
#include "coupling/drag_laws.hpp"
#include "coupling/porosity_mapping.hpp"
#include "fluid/fluid.hpp"
#include "fluid_test_helpers.hpp"
#include "integrate/dem_system.hpp"
#include "particles/particle_store.hpp"
#include "scene/bonding.hpp"
#include "walls/wall.hpp"

using namespace mhslide;
using Catch::Detail::Approx;

namespace {

constexpr double kRho = 2600.0;  // Table 1 grain density
constexpr double kR50 = 0.0038;  // d50 = 7.6 mm
constexpr double kRhoF = 1000.0;
constexpr double kMu = 1e-3;
constexpr double kG1000 = 1000.0 * kStandardGravity;

UnbondedJiangParams table1_law() {
  UnbondedJiangParams p;
  p.normal_stiffness = 6e8;
  p.shear_stiffness = 4e8;
  p.plastic_ratio = 0.6;
  p.normal_damping_ratio = 0.1;
  p.shear_damping_ratio = 0.1;
  p.rolling_width_ratio = 0.5;
  p.friction = 0.5;
  return p;
}

std::size_t index_of(const DemSystem& s, uint64_t id) {
  for (std::size_t i = 0; i < s.particles.size(); ++i)
    if (s.particles.id[i] == id) return i;
  throw std::logic_error("particle id not found");
}

double ke(const DemSystem& s) { return s.kinetic_energy(); }

using mhslide::testing::OneOmpThread;

FluidParams small_grid(double x0, double y0, double w, double h, long nx, long ny) {
  return mhslide::testing::water_grid(x0, y0, w, h, nx, ny);
}

// Head-on collision of two d50 disks at v_rel (centre-of-mass frame), dt = factor x critical; the first
// touch falls a fraction `phase` of a step after a step boundary. Returns e, KE before and after.
struct Hit {
  double e = 0, ke0 = 0, ke1 = 0, ke_max = 0;
  bool separated = false;
};

Hit binary(double factor, double phase) {
  DemSystem sys;
  sys.settings.jiang = table1_law();
  sys.settings.threads = 1;
  sys.gravity = {0.0, 0.0};
  const double v = 1.0, m = disk_mass(kR50, kRho);
  const double crit = std::sqrt(m / sys.settings.jiang.critical_stiffness());
  const double dt = factor * crit;
  const double gap = v * (3.0 + phase) * dt;
  sys.particles.add(1, -kR50 - 0.5 * gap, 0.0, kR50, kRho, 0.5 * v, 0.0);
  sys.particles.add(2, kR50 + 0.5 * gap, 0.0, kR50, kRho, -0.5 * v, 0.0);
  sys.settings.time_step = dt;
  sys.initialize();
  Hit h;
  h.ke0 = h.ke_max = ke(sys);
  bool touching = false;
  for (int s = 0; s < 100000; ++s) {
    sys.advance(1);
    h.ke_max = std::max(h.ke_max, ke(sys));
    const double f = sys.particles.fx[index_of(sys, 2)];
    if (f > 0) touching = true;
    else if (touching) { h.separated = true; break; }
  }
  sys.advance(20);
  const std::size_t a = index_of(sys, 1), b = index_of(sys, 2);
  h.e = (sys.particles.vx[b] - sys.particles.vx[a]) / v;
  h.ke1 = ke(sys);
  return h;
}

// A d50 disk hitting a floor at v (no gravity), dt = factor x critical: e = v_out / v.
Hit wall_bounce(double factor, double phase) {
  DemSystem sys;
  sys.settings.jiang = table1_law();
  sys.settings.threads = 1;
  sys.gravity = {0.0, 0.0};
  sys.walls.push_back({"floor", {-1.0, 0.0}, {1.0, 0.0}, {}, true, {}, {}, {}});
  const double v = 1.0, m = disk_mass(kR50, kRho);
  const double dt = factor * std::sqrt(m / sys.settings.jiang.critical_stiffness());
  sys.particles.add(1, 0.0, kR50 + v * (3.0 + phase) * dt, kR50, kRho, 0.0, -v);
  sys.settings.time_step = dt;
  sys.initialize();
  Hit h;
  h.ke0 = h.ke_max = ke(sys);
  bool touching = false;
  for (int s = 0; s < 100000; ++s) {
    sys.advance(1);
    h.ke_max = std::max(h.ke_max, ke(sys));
    if (sys.particles.fy[0] > 0) touching = true;
    else if (touching) { h.separated = true; break; }
  }
  sys.advance(20);
  h.e = sys.particles.vy[0] / v;
  h.ke1 = ke(sys);
  return h;
}

// The mean over eight first-touch phases (the sampled contact lasts only 2-4 steps near critical, so
// a single collision's restitution depends on where the touch falls inside a step).
Hit mean_over_phases(Hit (*f)(double, double), double factor) {
  Hit m;
  m.separated = true;
  const int n = 8;
  for (int k = 0; k < n; ++k) {
    const Hit h = f(factor, (k + 0.5) / n);
    m.e += h.e / n;
    m.ke0 += h.ke0 / n;
    m.ke1 += h.ke1 / n;
    m.ke_max = std::max(m.ke_max, h.ke_max / h.ke0);
    m.separated = m.separated && h.separated;
    CHECK(h.ke1 <= h.ke0);  // every single collision dissipates
  }
  return m;
}

// A hexagonal block of equal disks with centre spacing `pitch` (touching at 2r), rows offset by half.
void hex_block(ParticleStore& p, double x0, double y0, int cols, int rows, double r, double pitch, double rho,
               uint64_t first_id = 1) {
  uint64_t id = first_id;
  for (int j = 0; j < rows; ++j)
    for (int i = 0; i < cols; ++i)
      p.add(id++, x0 + r + i * pitch + (j % 2) * 0.5 * pitch, y0 + r + j * pitch * std::sqrt(3.0) / 2.0, r, rho);
}

}  // namespace

// =============================================================================================
TEST_CASE("hard case critical: time step at 0.95 and 1.05 of the critical step", "[verification][hard]") {
  // 1.05 dt_crit is refused at initialize() with InputError (exit 2 in the tools), naming the step.
  {
    DemSystem bad;
    bad.settings.jiang = table1_law();
    bad.settings.threads = 1;
    bad.particles.add(1, 0.0, 0.0, kR50, kRho);
    bad.particles.add(2, 2 * kR50 + 1e-5, 0.0, kR50, kRho);
    bad.settings.time_step_factor = 1.05;
    try {
      bad.initialize();
      FAIL("initialize() accepted time_step_factor 1.05");
    } catch (const InputError& e) {
      const std::string msg = e.what();
      INFO(msg);
      CHECK(msg.find("critical") != std::string::npos);
    }
    // The explicit step too.
    DemSystem bad2;
    bad2.settings.jiang = table1_law();
    bad2.settings.threads = 1;
    bad2.particles.add(1, 0.0, 0.0, kR50, kRho);
    bad2.particles.update_derived();
    bad2.settings.time_step = 1.05 * bad2.critical_time_step();
    CHECK_THROWS_AS(bad2.initialize(), InputError);
  }

  // Binary collision and a bounce on a wall, phase-averaged restitution at 0.2 and 0.95 dt_crit.
  const Hit b20 = mean_over_phases(binary, 0.2), b95 = mean_over_phases(binary, 0.95);
  const Hit w20 = mean_over_phases(wall_bounce, 0.2), w95 = mean_over_phases(wall_bounce, 0.95);
  WARN("critical: binary e = " << b20.e << " (0.2 dt_crit), " << b95.e << " (0.95), rel. diff "
       << (b95.e - b20.e) / b20.e << "; max KE/KE0 during contact " << b95.ke_max << "; wall bounce e = " << w20.e
       << " (0.2), " << w95.e << " (0.95), rel. diff " << (w95.e - w20.e) / w20.e << ", max KE/KE0 " << w95.ke_max);
  CHECK(b95.separated);
  CHECK(w95.separated);
  // Bounded energy: the contact stores and dissipates, never creates (1e-9 for round-off).
  CHECK(b95.ke_max <= 1 + 1e-9);
  CHECK(w95.ke_max <= 1 + 1e-9);
  // Restitution within 8 % of the fine-step value (measured: 6.2 % lower for the pair, 5.5 % for the
  // wall): near critical the contact spans only 2-4 steps, and the leapfrog's sampled spring-dashpot
  // differs from the continuous one by O((omega dt)^2 / 8), with omega dt = 0.95 (wall, unloading
  // branch) to 1.34 (pair): a bound of 10-20 %, of which the phase average keeps about half.
  CHECK(b95.e == Approx(b20.e).epsilon(0.08));
  CHECK(w95.e == Approx(w20.e).epsilon(0.08));

  // Resting on the wall under gravity at 0.95 dt_crit: KE <= m g (drop) throughout, at rest at the end.
  {
    DemSystem rest;
    rest.settings.jiang = table1_law();
    rest.settings.threads = 1;
    rest.walls.push_back({"floor", {-1.0, 0.0}, {1.0, 0.0}, {}, true, {}, {}, {}});
    const double y0 = kR50 + 1e-6, m = disk_mass(kR50, kRho);
    rest.particles.add(1, 0.0, y0, kR50, kRho);
    rest.settings.time_step_factor = 0.95;
    rest.initialize();
    double worst = -1e300;
    for (int s = 0; s < 20000; ++s) {
      rest.advance(1);
      worst = std::max(worst, ke(rest) - m * 9.81 * (y0 - rest.particles.y[0]));
    }
    WARN("critical: resting disk at 0.95: max(KE - m g drop) = " << worst << " J/m, final KE " << ke(rest)
         << " J/m, wall reaction " << -rest.walls[0].reaction.y << " N/m vs weight " << m * 9.81);
    CHECK(worst <= 1e-3 * m * 9.81 * 1e-6);
    CHECK(-rest.walls[0].reaction.y == Approx(m * 9.81).epsilon(1e-3));
  }

  // A dense pack: 200 d50 disks in hexagonal order (gaps of 0.1 um) settling in a box under gravity,
  // the stiffest many-contact scene: each disk has up to six contacts with normal, tangential and
  // rolling springs, so its fastest mode is faster than the single contact the critical step is based
  // on. 3000 steps per factor, ledger on. "Bounded": no RunError (max_speed 5 m/s) and KE below the
  // work of gravity throughout. "Settles": in addition the kinetic energy decays (final < 1e-3 of the
  // first check) and the ledger's residual grows by less than 1 % of W_gravity over the last 2000
  // steps, i.e. the integrator creates no energy once the contacts are made (a pack that keeps
  // chattering has a residual that grows without end while the dashpots burn what it creates).
  double largest_bounded = 0, largest_settled = 0;
  std::ostringstream log;
  for (double factor : {0.5, 0.7, 0.9, 0.95}) {
    DemSystem sys;
    sys.settings.jiang = table1_law();
    sys.settings.threads = 1;
    sys.settings.max_speed = 5.0;
    sys.settings.time_step_factor = factor;
    const double pitch = 2 * kR50 + 1e-7;
    hex_block(sys.particles, 0.0, 0.0, 20, 10, kR50, pitch, kRho);
    sys.walls = make_box_walls(0.0, 20.5 * pitch + 1e-7, 0.0, 0.1, false);
    sys.energy.enabled = true;
    sys.initialize();
    sys.reset_energy_ledger();
    const double k0 = sys.kinetic_energy(), e0 = sys.elastic_energy();
    bool bounded = true;
    double ke_first = 0, ke_end = 0, ke_max = 0, res10 = 0, res_end = 0, wg = 0;
    std::string why;
    try {
      for (int c = 0; c < 30; ++c) {
        sys.advance(100);
        const double k = sys.kinetic_energy(), e = sys.elastic_energy();
        const EnergyLedger& L = sys.energy;
        if (c == 0) ke_first = k;
        if (c == 9) res10 = L.residual(k, e, k0, e0);
        if (k > L.work_gravity + k0 + e0) { bounded = false; why = "KE above the work of gravity"; }
        ke_end = k;
        ke_max = std::max(ke_max, k);
        res_end = L.residual(k, e, k0, e0);
        wg = L.work_gravity;
      }
    } catch (const RunError& e) {
      bounded = false;
      why = e.what();
    }
    const double growth = (res_end - res10) / wg;
    const bool settled = bounded && ke_end < 1e-3 * ke_first && std::fabs(growth) < 0.01;
    log << " factor " << factor << ": " << (bounded ? "bounded" : "UNBOUNDED (" + why + ")")
        << (settled ? ", settles" : ", does not settle") << " (KE " << ke_first << " -> " << ke_end << " J/m, max "
        << ke_max << "; residual growth over the last 2000 steps " << growth << " W_gravity);";
    if (bounded) largest_bounded = std::max(largest_bounded, factor);
    if (settled) largest_settled = std::max(largest_settled, factor);
    if (factor == 0.5) CHECK(settled);  // the pipeline's factors (0.2-0.5) must settle
    CHECK(bounded);
  }
  WARN("critical: dense 200-disk hexagonal pack:" << log.str() << " largest bounded factor " << largest_bounded
       << ", largest factor that settles " << largest_settled);
}

// =============================================================================================
namespace {
double wen_yu_k_isolated(double d, double w) {
  const double re = kRhoF * w * d / kMu;
  if (re < 1000.0) return 18.0 * kMu * (1.0 + 0.15 * std::pow(re, 0.687)) / (d * d);
  return 0.75 * 0.44 * kRhoF * w / d;
}
double terminal_speed(double d, double rho_p, double rho_f) {
  double lo = 0, hi = 10;
  const double drive = (rho_p - rho_f) * kStandardGravity;
  for (int it = 0; it < 200; ++it) {
    const double w = 0.5 * (lo + hi);
    (wen_yu_k_isolated(d, w) * w > drive ? hi : lo) = w;
  }
  return 0.5 * (lo + hi);
}
}  // namespace

TEST_CASE("hard case 1.04: density ratio 1.04, 0.1 mm particle, coupling step 100 drag relaxation times",
          "[verification][hard]") {
  const OneOmpThread one_thread;
  // rho_p dv/dt = -(rho_p - rho_h) g - k(w) w; the drag relaxation time is tau_d = rho_p / k = 0.58 ms
  // for d = 0.1 mm. An explicit drag at dt = 100 tau_d would amplify by |1 - dt/tau_d| = 99 per step;
  // DemSystem's kicks integrate the drag implicitly, so the speed must go to the terminal one without
  // overshoot. One-way: the fluid is at rest and never stepped; the coupling recomputes the forces once
  // per (DEM = coupling) step from the disk's velocity at that step, as the coupled loop does.
  const double d = 1e-4, rho_p = 1040.0;
  const double w0 = terminal_speed(d, rho_p, kRhoF);
  const double tau_d = rho_p / wen_yu_k_isolated(d, w0);
  const double dt = 100.0 * tau_d;
  DemSystem sys;
  sys.gravity = {0.0, -kStandardGravity};
  sys.settings.threads = 1;
  sys.settings.jiang.normal_stiffness = 1e-6;  // no contacts here; keeps dt_crit far above dt
  sys.settings.jiang.shear_stiffness = 1e-6;
  sys.settings.time_step = dt;
  sys.particles.add(1, 0.5, 0.5, 0.5 * d, rho_p);
  sys.initialize();
  Fluid fluid;
  fluid.initialize(small_grid(-1.0, -1.0, 2.0, 2.0, 2, 2), kStandardGravity);
  Coupling cpl;
  cpl.params.magnus = false;
  cpl.fluid_forces_on_particles(sys, fluid);
  cpl.map_particles_to_fluid(sys, fluid);
  fluid.state.eps_old = fluid.state.eps;
  cpl.fluid_forces_on_particles(sys, fluid);
  const double w_a = terminal_speed(d, rho_p, fluid.hydrostatic_density(0.5));
  const double rate_dt = sys.external.drag_rate[0] * dt;
  // The drag coefficient k(w) is taken at the velocity of the last coupling update (the linear drag is
  // implicit, its Reynolds-number dependence is not): the first step, from rest, uses the Stokes k(0)
  // and goes to its own fixed point w_1 = drive / k(0) = (1 + 0.15 Re^0.687) w_t (1.1 % above w_t at
  // Re 0.02), bounded by construction. Each further update is a fixed-point iteration of contraction
  // |d ln k / d ln w| = 0.103 Re^0.687 / (1 + 0.15 Re^0.687) ~ 0.007: the error must shrink by at
  // least 10 per step (a step that failed to damp, an explicit drag at k dt / rho_p = 99, would grow it
  // by 98). The iteration alternates in sign (k rises with w), so "no oscillation" means no growing or
  // sustained one: each swing at most a tenth of the one before.
  const double drive = (rho_p - fluid.hydrostatic_density(0.5)) * kStandardGravity;
  const double w_stokes = drive / (18.0 * kMu / (d * d));  // the first step's fixed point
  std::vector<double> w(41, 0.0);
  for (int s = 1; s <= 40; ++s) {
    sys.advance(1);
    cpl.fluid_forces_on_particles(sys, fluid);
    w[s] = -sys.particles.vy[0];
  }
  double max_w = 0, worst_ratio = 0;
  std::ostringstream hist;
  for (int s = 1; s <= 40; ++s) {
    max_w = std::max(max_w, w[s]);
    if (s <= 4) hist << " " << w[s];
    const double e0 = std::fabs(w[s - 1] - w_a), e1 = std::fabs(w[s] - w_a);
    // Down to 1e-6 w_t: below that the error is the fixed point's own offset from the bisection (~5e-8).
    if (s >= 2 && e0 > 1e-6 * w_a) worst_ratio = std::max(worst_ratio, e1 / e0);
  }
  const double err = (w[40] - w_a) / w_a;
  WARN("1.04: d = 0.1 mm, tau_d = " << tau_d << " s, dt = " << dt << " s (drag_rate dt = " << rate_dt
       << "), Re = " << kRhoF * w_a * d / kMu << "; analytic w_t = " << w_a << " m/s, DEM " << w[40]
       << " m/s (error " << err << "), max " << max_w << " m/s (Stokes fixed point " << w_stokes
       << "), worst error ratio per step " << worst_ratio << "; first steps:" << hist.str());
  CHECK(rate_dt > 50.0);                           // the step really is far above the relaxation time
  CHECK(std::isfinite(w[40]));
  CHECK(w[1] == Approx(w_stokes).epsilon(0.02));   // near the fixed point for k(0) after one step
  CHECK(max_w <= w_stokes * (1 + 1e-9));           // bounded
  CHECK(max_w <= w_a * 1.02);
  CHECK(worst_ratio < 0.1);                        // converges, no oscillation
  CHECK(std::fabs(err) < 0.01);
  CHECK(std::fabs((w[3] - w_a) / w_a) < 0.01);     // within 1 % from the third step on
  CHECK(std::fabs(sys.particles.vx[0]) < 1e-12);
}

// =============================================================================================
TEST_CASE("hard case porosity floor: hexagonal close packing against the 3D porosity floor", "[verification][hard]") {
  const OneOmpThread one_thread;
  // Touching equal disks in hexagonal order, the densest 2D packing (solid 0.9069): the Xu-Yu map gives
  // eps_3D = 1 - 0.857383 x 0.9069^1.5 = 0.2595 (fcc), just above the default floor 0.25. Cells smaller
  // than the lattice see local solid fractions up to 1 (eps_3D 0.143): those are floor hits, set to the
  // floor and counted. The expected values are recomputed here from the exact disk-cell areas.
  const double r = kR50, d = 2 * r;
  const int cols = 30, rows = 30;
  DemSystem sys;
  sys.settings.threads = 1;
  sys.gravity = {0.0, 0.0};
  hex_block(sys.particles, 0.0, 0.0, cols, rows, r, d, kRho);
  sys.initialize();
  const double fcc = 1.0 - kXuYuCoefficient * std::pow(kPi / (2.0 * std::sqrt(3.0)), 1.5);
  for (double cell : {4.0 * d, 0.5 * d}) {
    // The grid covers the block's interior well inside its edges plus a margin around it.
    const double w = (cols + 0.5) * d, h = (rows - 1) * d * std::sqrt(3.0) / 2.0 + d;
    const long nx = static_cast<long>(std::ceil((w + 2 * d) / cell)), ny = static_cast<long>(std::ceil((h + 2 * d) / cell));
    Fluid fluid;
    fluid.initialize(small_grid(-d, -d, nx * cell, ny * cell, nx, ny), kStandardGravity);
    const double floor_eps = fluid.params.porosity_floor;
    Coupling cpl;
    cpl.params.magnus = false;
    cpl.map_particles_to_fluid(sys, fluid);
    const FluidState& s = fluid.state;
    uint64_t expected_hits = 0;
    long mismatches = 0, interior = 0;
    double interior_sum = 0, raw_min = 1;
    for (long j = 0; j < ny; ++j)
      for (long i = 0; i < nx; ++i) {
        const double x0 = s.x0 + i * s.dx, y0 = s.y0 + j * s.dy;
        double solid = 0;
        for (std::size_t k = 0; k < sys.particles.size(); ++k)
          solid += disk_rectangle_overlap(sys.particles.x[k], sys.particles.y[k], sys.particles.radius[k], x0, x0 + s.dx,
                                          y0, y0 + s.dy);
        const double raw = porosity_3d_from_2d(std::max(0.0, 1.0 - solid / (s.dx * s.dy)));
        raw_min = std::min(raw_min, raw);
        const bool hit = raw < floor_eps;
        expected_hits += hit;
        const double want = hit ? floor_eps : raw;
        // 1e-8: the coupling sums the same exact areas in another order and frame; at tangent points
        // (touching disks on cell edges) the closed form loses ~1e-9 to cancellation.
        if (std::fabs(s.eps[s.cell(i, j)] - want) > 1e-8) ++mismatches;
        // Interior cells (every point at least 2 d inside the block).
        if (x0 > 2 * d && x0 + s.dx < w - 2 * d && y0 > 2 * d && y0 + s.dy < h - 2 * d) {
          ++interior;
          interior_sum += s.eps[s.cell(i, j)];
        }
      }
    const double interior_mean = interior ? interior_sum / interior : 0;
    WARN("porosity floor: cells " << cell / d << " d (" << nx << " x " << ny << "): floor hits " << cpl.report.porosity_floor_hits
         << " (expected " << expected_hits << ", FluidState " << s.porosity_floor_hits << "), min eps " << cpl.report.min_porosity
         << " (raw min " << raw_min << "), interior mean " << interior_mean << " over " << interior
         << " cells (fcc " << fcc << "), mismatching cells " << mismatches);
    CHECK(cpl.report.porosity_floor_hits == expected_hits);
    CHECK(s.porosity_floor_hits == expected_hits);
    CHECK(mismatches == 0);
    CHECK(cpl.report.min_porosity >= floor_eps);
    for (double e : s.eps) CHECK(e >= floor_eps);
    if (cell > d) {
      // Cells of 4 d: the mean over the interior is the fcc value (the cells cut the lattice at
      // random, so each cell's value scatters by its boundary; the mean to 0.5 %).
      REQUIRE(interior > 0);
      CHECK(interior_mean == Approx(fcc).epsilon(0.005));
      CHECK(interior_mean >= floor_eps);
    } else {
      CHECK(expected_hits > 0);  // cells of d/2 inside a disk: solid ~ 1, below the floor
    }
  }
}

// =============================================================================================
namespace {
struct Column {
  double geo_max = 0;     // largest overlap from the positions over the run (disk-disk and disk-wall), m
  double booked = 0;      // largest max_overlap in the contacts' history at the end, m
  double bottom = 0;      // overlap of the lowest disk with the floor at the end, m
  double reported_now = 0, geo_now = 0;  // DemSystem::max_overlap_ratio() and the geometry's, / r, at the end
  double reaction = 0;    // floor reaction at the end, N/m
  double weight = 0;      // N/m
  double ke_end = 0;
  double lowest_y = 0;
  long steps = 0;
  std::string stopped;    // the RunError, if any
};

// n disks of radius r stacked on the floor of a box one diameter wide (+0.2 r of play), at 1000 g,
// K_n = K_s = 1e3 N/m (the softest declare_contact_law allows), Table 1 otherwise, dt = 0.2 dt_crit.
Column column(int n, double r, long steps) {
  DemSystem sys;
  sys.settings.jiang = table1_law();
  sys.settings.jiang.normal_stiffness = 1e3;
  sys.settings.jiang.shear_stiffness = 1e3;
  sys.settings.threads = 1;
  sys.gravity = {0.0, -kG1000};
  for (int k = 0; k < n; ++k) sys.particles.add(k + 1, 1.1 * r, r + k * 2 * r, r, kRho);
  sys.walls = make_box_walls(0.0, 2.2 * r, 0.0, 4.0 * n * r, false);
  sys.initialize();
  Column out;
  auto overlap_now = [&](bool floor_only) {
    const auto& p = sys.particles;
    double m = 0;
    for (std::size_t i = 0; i < p.size(); ++i) {
      if (!floor_only)
        for (std::size_t j = i + 1; j < p.size(); ++j)
          m = std::max(m, p.radius[i] + p.radius[j] - std::hypot(p.x[j] - p.x[i], p.y[j] - p.y[i]));
      for (const auto& w : sys.walls) {
        if (floor_only && w.name != "floor") continue;
        const Vec2 c = closest_point_on_segment(w.a, w.b, {p.x[i], p.y[i]});
        m = std::max(m, p.radius[i] - std::hypot(p.x[i] - c.x, p.y[i] - c.y));
      }
    }
    return m;
  };
  try {
    for (; out.steps < steps; ++out.steps) {
      sys.advance(1);
      out.geo_max = std::max(out.geo_max, overlap_now(false));
    }
  } catch (const RunError& e) {
    out.stopped = e.what();
  }
  for (const auto& c : sys.export_contacts()) out.booked = std::max(out.booked, c.history.max_overlap);
  out.bottom = overlap_now(true);
  out.reported_now = sys.max_overlap_ratio();  // what the tools report (and warn on above 0.1)
  out.geo_now = overlap_now(false) / r;
  for (const auto& w : sys.walls)
    if (w.name == "floor") out.reaction = -w.reaction.y;
  for (std::size_t i = 0; i < sys.particles.size(); ++i) out.weight += sys.particles.mass[i] * kG1000;
  out.ke_end = sys.kinetic_energy();
  out.lowest_y = *std::min_element(sys.particles.y.begin(), sys.particles.y.end());
  return out;
}
}  // namespace

TEST_CASE("hard case 1000 g softest stiffness: a column of disks with K_n at the range's minimum",
          "[verification][hard]") {
  // declare_contact_law allows K_n, K_s >= 1e3 N/m. The static overlap of the bottom contact of an
  // n-disk column is about n m g / K_n, i.e. n rho pi r g / K_n radii: 300 n radii for d50 disks at
  // 1000 g. Such a column cannot stand; the run must stop with a RunError naming the cause, not crash.
  {
    const Column c = column(3, kR50, 2000);
    WARN("1000 g softest, d50 column of 3: " << (c.stopped.empty() ? "no RunError" : "RunError: " + c.stopped)
         << " after " << c.steps << " steps; largest overlap seen " << c.geo_max / kR50 << " r, lowest disk at y = "
         << c.lowest_y << " m (the floor is y = 0)");
    CHECK_FALSE(c.stopped.empty());
    CHECK(c.stopped.find("max_speed") != std::string::npos);
  }
  // A column that can stand at this stiffness and 1000 g: disks of r = 1 um, 3 high (expected bottom
  // overlap between F/K_n and 2 F/K_n, F = 3 m g: 24-48 % of r). The overlap booked by the contact law
  // (max_overlap) must be the largest the geometry shows over the run, the floor must carry the weight
  // at rest, and the bottom overlap must lie between F/K_n (the loading line bounds the force from
  // above) and the largest overlap reached.
  {
    const double r = 1e-6;
    const Column c = column(3, r, 20000);
    const double f_kn = c.weight / 1e3;
    WARN("1000 g softest, r = 1 um column of 3: " << (c.stopped.empty() ? "no RunError" : "RunError: " + c.stopped)
         << "; largest overlap from the geometry " << c.geo_max / r << " r, booked max_overlap " << c.booked / r
         << " r, bottom overlap at the end " << c.bottom / r << " r (F/K_n = " << f_kn / r << " r); floor reaction "
         << c.reaction << " N/m vs weight " << c.weight << " N/m; final KE " << c.ke_end << " J/m");
    REQUIRE(c.stopped.empty());
    CHECK(c.booked == Approx(c.geo_max).epsilon(1e-9));
    CHECK(c.reaction == Approx(c.weight).epsilon(1e-3));
    CHECK(c.bottom >= f_kn * (1 - 1e-6));
    CHECK(c.bottom <= c.booked * (1 + 1e-9));
    CHECK(c.reported_now == Approx(c.geo_now).epsilon(1e-12));  // the tools' overlap report is the geometry's
    if (c.geo_max / r > 0.1) WARN("1000 g softest: largest overlap " << c.geo_max / r << " r is above 10 % of the radius");
  }
}

// =============================================================================================
TEST_CASE("hard case cascade: a contact-bonded beam breaking under 1000 g, energy bounded by work",
          "[verification][hard]") {
  // A hexagonal beam of contact-bonded d50 disks (24 x 4) resting on two short supports at its ends,
  // at 1000 g: each disk weighs 1.16 kN/m against the bonds' 1 kN/m strength, so the beam cracks and
  // the breaks cascade through it. With the ledger on from the start, at every check:
  //   kinetic <= kinetic0 + elastic0 - elastic + W_gravity + W_walls + W_external
  // (the dissipation is non-negative) with the ledger's closure residual within 1 % of its largest term.
  DemSystem sys;
  sys.settings.jiang = table1_law();
  sys.settings.threads = 1;
  sys.gravity = {0.0, -kG1000};
  const int cols = 24, rows = 4;
  const double s = 2.0 * kR50 - 1e-10;
  hex_block(sys.particles, 0.0, 0.0, cols, rows, kR50, s, kRho);
  const double span = (cols + 0.5) * s;
  sys.walls.push_back({"support_left", {-0.01, 0.0}, {3 * s, 0.0}, {}, true, {}, {}, {}});
  sys.walls.push_back({"support_right", {span - 3 * s, 0.0}, {span + 0.01, 0.0}, {}, true, {}, {}, {}});
  sys.energy.enabled = true;
  sys.initialize();
  const BondInstallReport rep = install_contact_bonds(sys, ContactBondParams{}, [](uint32_t, uint32_t) { return true; });
  REQUIRE(rep.installed > 150);
  sys.check_time_step();
  sys.reset_energy_ledger();
  const double k0 = sys.kinetic_energy(), e0 = sys.elastic_energy();
  double worst = 0, worst_bound = -1e300, ke_max = 0;
  std::size_t breaks_at_half = 0;
  const int checks = 40, per = 100;
  for (int c = 0; c < checks; ++c) {
    sys.advance(per);
    if (c == checks / 2) breaks_at_half = sys.breaks.size();
    const EnergyLedger& L = sys.energy;
    const double k = sys.kinetic_energy(), e = sys.elastic_energy();
    const double scale = std::max({std::fabs(k), std::fabs(e), std::fabs(k0), std::fabs(e0), std::fabs(L.work_gravity),
                                   std::fabs(L.work_walls), std::fabs(L.work_external), L.dissipated()});
    const double res = L.residual(k, e, k0, e0);
    worst = std::max(worst, std::fabs(res) / scale);
    // How far KE exceeds the work-done bound, in units of the largest term (<= 0: bounded).
    worst_bound = std::max(worst_bound, (k - (k0 + e0 - e + L.work())) / scale);
    ke_max = std::max(ke_max, k);
  }
  const EnergyLedger& L = sys.energy;
  WARN("cascade: " << sys.breaks.size() << " of " << rep.installed << " bonds broken (" << breaks_at_half
       << " at half time), " << sys.particles.size() << " disks, t = " << sys.time << " s; W_gravity " << L.work_gravity
       << " W_walls " << L.work_walls << " J/m, bond_breakage " << L.bond_breakage << " dashpot " << L.dashpot
       << " J/m, max KE " << ke_max << " J/m; worst |residual| / largest term " << worst
       << ", worst (KE - bound) / largest term " << worst_bound);
  CHECK(sys.breaks.size() > 20);         // a cascade, not a single crack
  CHECK(sys.breaks.size() > breaks_at_half);
  CHECK(L.bond_breakage > 0.0);
  CHECK(worst < 0.01);
  CHECK(worst_bound <= 0.01);
}

// =============================================================================================
TEST_CASE("hard case escape / leaving: particles leaving the domain and the fluid grid", "[verification][hard]") {
  // Domain: a disk flying out at 5 m/s is removed, counted and logged; the other stays.
  {
    DemSystem sys;
    sys.settings.jiang = table1_law();
    sys.settings.threads = 1;
    sys.gravity = {0.0, 0.0};
    sys.settings.use_domain = true;
    sys.settings.domain_x0 = -0.05;
    sys.settings.domain_x1 = 0.05;
    sys.settings.domain_y0 = -0.05;
    sys.settings.domain_y1 = 0.05;
    sys.particles.add(1, 0.0, 0.0, kR50, kRho);
    sys.particles.add(7, 0.03, 0.0, kR50, kRho, 5.0, 0.0);
    sys.initialize();
    // Capture stderr (log_warning) into a file while advancing.
    char path[] = "/tmp/mhslide_hard_escape_XXXXXX";
    const int fd = mkstemp(path);
    REQUIRE(fd >= 0);
    std::fflush(stderr);
    const int saved = dup(2);
    dup2(fd, 2);
    bool threw = false;
    try {
      sys.advance(20000);  // 20000 dt = 0.02 m / 5 m/s many times over
    } catch (const std::exception&) {
      threw = true;
    }
    std::fflush(stderr);
    dup2(saved, 2);
    close(saved);
    close(fd);
    std::ifstream in(path);
    std::stringstream ss;
    ss << in.rdbuf();
    std::remove(path);
    const std::string log = ss.str();
    WARN("escape: removed " << sys.removed_particles << ", left " << sys.particles.size() << " at t = " << sys.time
         << " s; log: " << log);
    CHECK_FALSE(threw);
    CHECK(sys.removed_particles == 1);
    REQUIRE(sys.particles.size() == 1);
    CHECK(sys.particles.id[0] == 1);
    CHECK(log.find("particle id 7 left the domain") != std::string::npos);
  }

  // Fluid grid: a disk outside the grid gets no fluid force at all.
  {
    const OneOmpThread one_thread;
    DemSystem sys;
    sys.settings.jiang = table1_law();
    sys.settings.threads = 1;
    sys.gravity = {0.0, -kStandardGravity};
    sys.particles.add(1, 0.05, 0.05, kR50, kRho, 0.1, -0.2);
    sys.particles.add(2, 0.30, 0.05, kR50, kRho, 0.1, -0.2);  // right of the grid (x in [0, 0.1])
    sys.initialize();
    Fluid fluid;
    fluid.initialize(small_grid(0.0, 0.0, 0.1, 0.1, 4, 4), kStandardGravity);
    Coupling cpl;
    cpl.map_particles_to_fluid(sys, fluid);
    fluid.state.eps_old = fluid.state.eps;
    cpl.fluid_forces_on_particles(sys, fluid);
    const std::size_t in = index_of(sys, 1), out = index_of(sys, 2);
    // Stale values from an earlier update must not survive for the disk outside.
    sys.external.fx[out] = sys.external.fy[out] = sys.external.drag_rate[out] = 1.0;
    cpl.fluid_forces_on_particles(sys, fluid);
    const auto& x = sys.external;
    WARN("leaving the grid: inside fx " << x.fx[in] << " fy " << x.fy[in] << " N/m drag_rate " << x.drag_rate[in]
         << " 1/s; outside fx " << x.fx[out] << " fy " << x.fy[out] << " drag_rate " << x.drag_rate[out]);
    CHECK(x.drag_rate[in] > 0.0);
    CHECK(x.fy[in] > 0.0);  // buoyancy (the hydrostatic gradient) on the disk inside
    CHECK(x.fx[out] == 0.0);
    CHECK(x.fy[out] == 0.0);
    CHECK(x.drag_rate[out] == 0.0);
    // And the DEM advances the outside disk with gravity alone.
    const double vy0 = sys.particles.vy[out];
    sys.advance(10);
    const std::size_t out2 = index_of(sys, 2);
    CHECK(sys.particles.vy[out2] == Approx(vy0 - 10 * sys.dt() * kStandardGravity).epsilon(1e-12));
  }
}
