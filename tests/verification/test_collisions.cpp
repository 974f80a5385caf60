// Verification of the DEM integrator with the unbonded contact law (docs/physics.md section 1) against
// closed-form mechanics and a high-accuracy ODE reference (SUNDIALS CVODE): binary collisions,
// the clipped linear dashpot, oblique sliding impact, rolling resistance on a floor and on an
// incline, the static force balance of a settled deposit, and the critical time step.
//
// Units: SI, per metre of disk thickness (mass rho pi r^2, inertia m r^2/2).
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

#include "core/constants.hpp"
#include "core/error.hpp"
#include "integrate/dem_system.hpp"
#include "particles/particle_store.hpp"
#include "deposit_test_helpers.hpp"
#include "scene/deposit.hpp"
#include "walls/wall.hpp"

using namespace mhslide;
using Catch::Detail::Approx;

namespace {

constexpr double kRho = 2600.0;    // Table 1 grain density
constexpr double kR50 = 0.0038;    // d50 = 7.6 mm

// Table 1 law with the switches the individual tests need.
UnbondedJiangParams law(double sp, double rn, double rs, double beta, double mu = 0.5) {
  UnbondedJiangParams p;
  p.normal_stiffness = 6e8;
  p.shear_stiffness = 4e8;
  p.plastic_ratio = sp;
  p.normal_damping_ratio = rn;
  p.shear_damping_ratio = rs;
  p.rolling_width_ratio = beta;
  p.friction = mu;
  return p;
}

std::size_t index_of(const DemSystem& s, uint64_t id) {
  for (std::size_t i = 0; i < s.particles.size(); ++i)
    if (s.particles.id[i] == id) return i;
  throw std::logic_error("particle id not found");
}

// Critical step by hand (docs/physics.md section 1): sqrt(m_min / max(K_n/s_p, 3 K_s)).
double dt_crit_by_hand(double m_min, const UnbondedJiangParams& p) {
  return std::sqrt(m_min / std::max(p.normal_stiffness / p.plastic_ratio, 3.0 * p.shear_stiffness));
}

// Sets dt = factor * critical (checked against the hand formula) and initialises.
void start(DemSystem& sys, double factor) {
  sys.settings.threads = 1;
  sys.particles.update_derived();
  double m_min = 1e300;
  for (std::size_t i = 0; i < sys.particles.size(); ++i) m_min = std::min(m_min, sys.particles.mass[i]);
  const double crit = sys.critical_time_step();
  REQUIRE(crit == Approx(dt_crit_by_hand(m_min, sys.settings.jiang)).epsilon(1e-12));
  sys.settings.time_step = factor * crit;
  sys.initialize();
}

// ---------------------------------------------------------------------------------------------
// Head-on (optionally oblique) binary collision in the centre-of-mass frame.
struct Binary {
  double e = 0;                // normal restitution -(v2n' - v1n')/(v2n - v1n)
  double duration = 0;         // s, from first touch (exact) to the zero of the normal force
  double momentum_error = 0;   // |P' - P| / (m1 |v1|)
  double ke_before = 0, ke_after = 0, ke_max = 0;
  double m_eff = 0;
  bool separated = false;
};

Binary collide(const UnbondedJiangParams& p, double r1, double rho1, double r2, double rho2, double v_rel,
               double factor, double vt_rel = 0.0, double phase = 0.5) {
  DemSystem sys;
  sys.settings.jiang = p;
  sys.gravity = {0.0, 0.0};
  const double m1 = disk_mass(r1, rho1), m2 = disk_mass(r2, rho2), M = m1 + m2;
  const double dt = factor * dt_crit_by_hand(std::min(m1, m2), p);
  // Initial gap crossed in (3 + phase) steps: phase = 0.5 puts the first touch mid-way between two
  // steps, where a leapfrog force sample is centred (see the dashpot test).
  const double gap = v_rel * (3.0 + phase) * dt;
  sys.particles.add(1, -r1 - 0.5 * gap, 0.0, r1, rho1, v_rel * m2 / M, vt_rel * m2 / M);
  sys.particles.add(2, r2 + 0.5 * gap, 0.0, r2, rho2, -v_rel * m1 / M, -vt_rel * m1 / M);
  start(sys, factor);
  REQUIRE(sys.dt() == Approx(dt).epsilon(1e-12));

  Binary out;
  out.m_eff = m1 * m2 / M;
  out.ke_before = sys.particles.kinetic_energy_translational() + sys.particles.kinetic_energy_rotational();
  const double px0 = m1 * sys.particles.vx[index_of(sys, 1)] + m2 * sys.particles.vx[index_of(sys, 2)];
  const double t_touch = gap / v_rel;
  double t_prev = 0, f_prev = 0, t_last = 0, f_last = 0;
  bool touching = false;
  out.ke_max = out.ke_before;
  for (int s = 0; s < 200000; ++s) {
    sys.advance(1);
    const double f = sys.particles.fx[index_of(sys, 2)];  // normal force on disk 2 (along +x)
    out.ke_max = std::max(out.ke_max, sys.particles.kinetic_energy_translational() +
                                          sys.particles.kinetic_energy_rotational());
    if (f > 0) {
      touching = true;
      t_prev = t_last; f_prev = f_last;
      t_last = sys.time; f_last = f;
    } else if (touching) {
      out.separated = true;
      break;
    }
  }
  // Zero of the force by linear extrapolation through the last two positive samples (O(dt^2)).
  const double t_end = f_prev > f_last ? t_last + f_last * (t_last - t_prev) / (f_prev - f_last) : t_last;
  out.duration = t_end - t_touch;
  // Free flight after separation: run on and check there is no second contact.
  sys.advance(50);
  const std::size_t a = index_of(sys, 1), b = index_of(sys, 2);
  if (sys.particles.fx[b] != 0.0) out.separated = false;
  out.e = -(sys.particles.vx[b] - sys.particles.vx[a]) / (-v_rel);
  out.momentum_error = std::fabs(m1 * sys.particles.vx[a] + m2 * sys.particles.vx[b] - px0) / (m1 * std::fabs(v_rel));
  out.ke_after = sys.particles.kinetic_energy_translational() + sys.particles.kinetic_energy_rotational();
  return out;
}

// ---------------------------------------------------------------------------------------------
// CVODE reference for the clipped linear spring-dashpot contact, made dimensionless with
// x = overlap * omega / v0, tau = omega t, omega = sqrt(K_n / m_eff):
//   x'' = -max(0, x + 2 zeta x'),  x(0) = 0, x'(0) = 1.
// The contact ends at the root of the total force x + 2 zeta x' (it precedes x = 0 because at
// x = 0 the force is 2 zeta x' < 0); from there on the clipped force stays zero and the disks
// separate at constant speed. `clipped = false` integrates the unclipped law and ends at x = 0,
// which is checked against the closed form to validate the reference itself.
struct OdeData {
  double zeta;
  bool clipped;
};
int contact_rhs(sunrealtype, N_Vector y, N_Vector ydot, void* ud) {
  const auto* d = static_cast<const OdeData*>(ud);
  const double x = NV_Ith_S(y, 0), v = NV_Ith_S(y, 1);
  double f = x + 2.0 * d->zeta * v;
  if (d->clipped && f < 0) f = 0;
  NV_Ith_S(ydot, 0) = v;
  NV_Ith_S(ydot, 1) = -f;
  return 0;
}
int contact_root(sunrealtype, N_Vector y, sunrealtype* g, void* ud) {
  const auto* d = static_cast<const OdeData*>(ud);
  const double x = NV_Ith_S(y, 0), v = NV_Ith_S(y, 1);
  g[0] = d->clipped ? x + 2.0 * d->zeta * v : x;
  return 0;
}

struct OdeResult {
  double e, tau;  // restitution, dimensionless contact duration
};

OdeResult cvode_contact(double zeta, bool clipped) {
  SUNContext ctx = nullptr;
  REQUIRE(SUNContext_Create(nullptr, &ctx) == 0);
  N_Vector y = N_VNew_Serial(2, ctx);
  NV_Ith_S(y, 0) = 0.0;
  NV_Ith_S(y, 1) = 1.0;
  void* mem = CVodeCreate(CV_ADAMS, ctx);
  REQUIRE(mem != nullptr);
  OdeData data{zeta, clipped};
  REQUIRE(CVodeInit(mem, contact_rhs, 0.0, y) == CV_SUCCESS);
  REQUIRE(CVodeSStolerances(mem, 1e-10, 1e-14) == CV_SUCCESS);
  REQUIRE(CVodeSetUserData(mem, &data) == CV_SUCCESS);
  REQUIRE(CVodeSetMaxNumSteps(mem, 100000) == CV_SUCCESS);
  SUNMatrix A = SUNDenseMatrix(2, 2, ctx);
  SUNLinearSolver LS = SUNLinSol_Dense(y, A, ctx);
  REQUIRE(CVodeSetLinearSolver(mem, LS, A) == CV_SUCCESS);
  sunrealtype t = 0;
  // Leave the start (where x = 0) before arming the root x = 0 of the unclipped case.
  if (!clipped) REQUIRE(CVode(mem, 0.5, y, &t, CV_NORMAL) == CV_SUCCESS);
  REQUIRE(CVodeRootInit(mem, 1, contact_root) == CV_SUCCESS);
  const int flag = CVode(mem, 20.0, y, &t, CV_NORMAL);
  REQUIRE(flag == CV_ROOT_RETURN);
  OdeResult r{-NV_Ith_S(y, 1), t};
  CVodeFree(&mem);
  SUNLinSolFree(LS);
  SUNMatDestroy(A);
  N_VDestroy(y);
  SUNContext_Free(&ctx);
  return r;
}

double kinetic_energy(const DemSystem& s) {
  return s.particles.kinetic_energy_translational() + s.particles.kinetic_energy_rotational();
}

}  // namespace

// =============================================================================================
TEST_CASE("binary collision without dashpots: restitution sqrt(s_p), contact time", "[verification]") {
  const double v_rel = 1.0;  // m/s: max overlap v sqrt(m_eff/K_n) ~ 1e-5 m = 0.3 % of r
  for (double sp : {0.5, 0.6, 0.9}) {
    const auto p = law(sp, 0.0, 0.0, 0.5);
    const Binary b = collide(p, kR50, kRho, kR50, kRho, v_rel, 0.05);
    REQUIRE(b.separated);
    // Energy argument: stored 1/2 K_n d^2, returned 1/2 K_un (s_p d)^2 = s_p * stored, so e = sqrt(s_p)
    // exactly; leapfrog at 0.05 dt_crit errs by O((omega dt)^2) ~ 1e-3 relative at most, hence 0.5 %.
    CHECK(b.e == Approx(std::sqrt(sp)).epsilon(0.005));
    // Loading quarter period pi/2 sqrt(m/K_n) + unloading quarter period pi/2 sqrt(m/K_un).
    const double t_ref = 0.5 * kPi * (std::sqrt(b.m_eff / p.normal_stiffness) +
                                      std::sqrt(b.m_eff * sp / p.normal_stiffness));
    // Duration: exact first touch, end extrapolated to O(dt^2); 1 step = 1/55 of the contact, and the
    // extrapolation error is a small fraction of a step, so 1 % is ample and still catches a wrong K_un.
    CHECK(b.duration == Approx(t_ref).epsilon(0.01));
    // Pair forces are equal and opposite, so momentum is conserved to round-off.
    CHECK(b.momentum_error < 1e-12);
    std::printf("[collision] s_p %.2f  e %.6f (sqrt %.6f)  duration %.5e s (ref %.5e)\n", sp, b.e, std::sqrt(sp),
                b.duration, t_ref);
  }
  SECTION("unequal disks (d 6 mm vs 9 mm, rho 2600 vs 1800)") {
    const double sp = 0.6;
    const auto p = law(sp, 0.0, 0.0, 0.5);
    const Binary b = collide(p, 0.003, kRho, 0.0045, 1800.0, v_rel, 0.05);
    REQUIRE(b.separated);
    CHECK(b.e == Approx(std::sqrt(sp)).epsilon(0.005));  // as above: e is independent of the masses
    const double t_ref = 0.5 * kPi * (std::sqrt(b.m_eff / p.normal_stiffness) +
                                      std::sqrt(b.m_eff * sp / p.normal_stiffness));
    CHECK(b.duration == Approx(t_ref).epsilon(0.01));  // the effective mass m1 m2/(m1+m2) sets the time
    CHECK(b.momentum_error < 1e-12);
    std::printf("[collision] unequal  e %.6f  duration %.5e s (ref %.5e)\n", b.e, b.duration, t_ref);
  }
}

TEST_CASE("clipped linear dashpot: restitution and duration against a CVODE reference", "[verification]") {
  const double zeta = 0.1;
  // The reference machinery first reproduces the unclipped closed form (validates the CVODE set-up):
  // e = exp(-pi z/sqrt(1-z^2)), tau = pi/sqrt(1-z^2); rtol 1e-10, so 1e-7 is loose for it.
  const OdeResult un = cvode_contact(zeta, false);
  const double e_closed = std::exp(-kPi * zeta / std::sqrt(1 - zeta * zeta));
  CHECK(un.e == Approx(e_closed).epsilon(1e-7));
  CHECK(un.tau == Approx(kPi / std::sqrt(1 - zeta * zeta)).epsilon(1e-7));

  const OdeResult ref = cvode_contact(zeta, true);
  std::printf("[dashpot] CVODE clipped e %.6f tau %.6f; unclipped closed form e %.6f\n", ref.e, ref.tau, e_closed);
  // The clipping matters: it removes the attractive tail, so e rises from 0.729 to about 0.744 (2 %).
  CHECK(ref.e > e_closed * 1.01);
  CHECK(ref.e == Approx(0.744).margin(0.002));

  // DEM: elastic (s_p = 1), r_n = 0.1, head-on (shear dashpot irrelevant), equal d50 disks.
  const auto p = law(1.0, zeta, 0.0, 0.5);
  const double v_rel = 1.0;
  const Binary b = collide(p, kR50, kRho, kR50, kRho, v_rel, 0.05);
  REQUIRE(b.separated);
  const double omega = std::sqrt(p.normal_stiffness / b.m_eff);
  std::printf("[dashpot] DEM e %.6f duration %.5e s (ref %.5e)\n", b.e, b.duration, ref.tau / omega);
  // The dashpot force jumps to c v0 at first touch; leapfrog charges that impulse from the sample
  // time, so the onset is placed mid-step (centred). The remaining error is O((omega dt)^2) with
  // omega dt = 0.05: well inside 0.5 %, while the unclipped value (2 % away) would fail.
  CHECK(b.e == Approx(ref.e).epsilon(0.005));
  CHECK(b.duration == Approx(ref.tau / omega).epsilon(0.01));  // 1 step = 1/60 of the contact; see above

  SECTION("onset phase: the off-centre worst case stays within 1 %") {
    // With the first touch just after (before) a force sample, the jump of the dashpot force to c v0
    // is charged up to half a step late (early): an impulse error up to zeta omega dt/2 ~ 0.25 % of
    // m v0, i.e. ~0.6 % on e at worst; bounded by 1 %.
    const Binary b0 = collide(p, kR50, kRho, kR50, kRho, v_rel, 0.05, 0.0, 0.02);
    const Binary b1 = collide(p, kR50, kRho, kR50, kRho, v_rel, 0.05, 0.0, 0.98);
    std::printf("[dashpot] DEM e at onset phase 0.02: %.6f, 0.98: %.6f\n", b0.e, b1.e);
    CHECK(b0.e == Approx(ref.e).epsilon(0.01));
    CHECK(b1.e == Approx(ref.e).epsilon(0.01));
  }
}

TEST_CASE("oblique sliding impact on a wall: tangential impulse = mu x normal impulse", "[verification]") {
  const double mu = 0.5, sp = 0.6;
  const auto p = law(sp, 0.0, 0.0, 0.0, mu);
  DemSystem sys;
  sys.settings.jiang = p;
  sys.gravity = {0.0, 0.0};
  sys.walls.push_back({"floor", {-1.0, 0.0}, {1.0, 0.0}, {}, true, {}, {}});
  const double r = kR50, vx0 = 3.0, vy0 = -0.5;
  // Gross sliding throughout: the contact point starts at 3 m/s and friction can remove at most
  // mu (1+e) |vy0| (1 + m r^2/I) = 0.5 * 1.77 * 0.5 * 3 = 1.33 m/s of slip; at first touch the spring
  // grows as K_s vx0 t against the cap mu K_n |vy0| t, and vx0/|vy0| = 6 > mu K_n/K_s = 0.75, so it
  // slides from the first step.
  sys.particles.add(1, 0.0, r + 2e-6, r, kRho, vx0, vy0, 0.0);
  start(sys, 0.05);
  const double m = sys.particles.mass[0], I = m * r * r / 2;
  bool touched = false;
  for (int s = 0; s < 100000; ++s) {
    sys.advance(1);
    const double fy = sys.particles.fy[0];
    if (fy > 0) touched = true;
    else if (touched) break;
  }
  sys.advance(20);
  REQUIRE(touched);
  REQUIRE(sys.particles.fy[0] == 0.0);
  const double Jn = m * (sys.particles.vy[0] - vy0), Jt = m * (sys.particles.vx[0] - vx0);
  const double dL = I * sys.particles.omega[0];
  std::printf("[oblique] J_n %.6e  J_t %.6e  ratio %.6f  e_n %.5f  slip after %.4f m/s\n", Jn, Jt, -Jt / Jn,
              sys.particles.vy[0] / -vy0, sys.particles.vx[0] + sys.particles.omega[0] * r);
  CHECK(Jn > 0);
  CHECK(Jt < 0);  // friction opposes the slip
  // Sliding at every step: the spring sits at the cap mu F_n at each force sample, so the impulses
  // are in the ratio mu up to the first sample; 1 % per the brief, the expected error is ~1e-3.
  CHECK(-Jt / Jn == Approx(mu).epsilon(0.01));
  // Angular impulse about the centre from the friction at (0, -r): r * J_t (clockwise, forward roll).
  CHECK(dL == Approx(r * Jt).epsilon(0.01));
  CHECK(sys.particles.vy[0] / -vy0 == Approx(std::sqrt(sp)).epsilon(0.005));  // normal part as in the head-on test
  CHECK(sys.particles.vx[0] + sys.particles.omega[0] * r > 0.5);  // still sliding at separation: regime holds
}

TEST_CASE("rolling resistance: a disk rolling on a floor stops at the analytic time", "[verification]") {
  // Equations (x forward, disk on a floor, omega = -v/r while rolling without slip):
  //   m a = f,   I alpha = r f + M_r,   a = -r alpha,   M_r = m g beta r/6 (cap, R_bar = r at a wall)
  //   => -a (I/r + m r) = M_r  =>  a = -M_r/(1.5 m r) = -g beta/9,  T_stop = 9 v0/(g beta).
  // Required friction |f|/N = beta/9 = 0.056 < mu = 0.5: no slip. Dashpots are off because the
  // rolling dashpot c_r = (beta r)^2 c_n/12 acts on omega in parallel to the cap: at r_n = 0.1 and
  // omega = 13 rad/s it would give ~18 times the cap and hide the law under test. With r_n = 0 the
  // disk starts at its static overlap m g/K_n, so there is no normal oscillation to damp.
  const double beta = 0.5, g = 9.81, v0 = 0.05, r = kR50;
  const auto p = law(0.6, 0.0, 0.0, beta, 0.5);
  DemSystem sys;
  sys.settings.jiang = p;
  sys.gravity = {0.0, -g};
  sys.walls.push_back({"floor", {-1.0, 0.0}, {1.0, 0.0}, {}, true, {}, {}});
  const double m = disk_mass(r, kRho);
  sys.particles.add(1, 0.0, r - m * g / p.normal_stiffness, r, kRho, v0, 0.0, -v0 / r);
  start(sys, 0.05);
  const double t_ref = 9.0 * v0 / (g * beta);
  double t_prev = 0, v_prev = v0, t_stop = -1, max_slip = 0;
  const long max_steps = static_cast<long>(1.5 * t_ref / sys.dt());
  for (long s = 0; s < max_steps; ++s) {
    sys.advance(1);
    const double v = sys.particles.vx[0];
    max_slip = std::max(max_slip, std::fabs(v + sys.particles.omega[0] * r));
    if (v <= 0) {
      t_stop = t_prev + v_prev * (sys.time - t_prev) / (v_prev - v);
      break;
    }
    t_prev = sys.time;
    v_prev = v;
  }
  std::printf("[rolling] stop %.6f s (analytic %.6f s), max slip speed %.2e m/s\n", t_stop, t_ref, max_slip);
  REQUIRE(t_stop > 0);
  // The moment reaches the cap within the first step (cap/K_m = 2e-6 rad) and the tangential spring
  // rings at ~1e5 rad/s with a velocity amplitude ~5e-6 m/s: both shift T by < 1e-3; 2 % per brief.
  CHECK(t_stop == Approx(t_ref).epsilon(0.02));
  CHECK(max_slip < 1e-3 * v0);  // it rolled, it did not slide
}

TEST_CASE("rolling resistance on an incline: holds below tan(theta_c) = beta/6, rolls above", "[verification]") {
  // At rest on an incline the friction f = m g sin(theta) balances gravity along the slope; about
  // the centre its torque r f must be carried by the rolling moment, capped at m g cos(theta) beta r/6:
  //   holds iff tan(theta) <= beta/6.  Above, rolling without slip under the capped moment:
  //   a = g (sin(theta) - cos(theta) beta/6) / 1.5  (same algebra as on the floor, with the gravity torque).
  const double beta = 0.5, g = 9.81, r = kR50, mu = 0.5;
  const double theta_c = std::atan(beta / 6.0);
  const double T = 0.05;  // s
  struct Result {
    double travel, accel, speed, slip;
  };
  auto run = [&](double theta) {
    const auto p = law(0.6, 0.0, 0.0, beta, mu);
    DemSystem sys;
    sys.settings.jiang = p;
    sys.gravity = {0.0, -g};
    const Vec2 down{std::cos(theta), -std::sin(theta)}, nrm{std::sin(theta), std::cos(theta)};
    sys.walls.push_back({"incline", -0.1 * down, 0.1 * down, {}, true, {}, {}});
    const double m = disk_mass(r, kRho);
    const double d = m * g * std::cos(theta) / p.normal_stiffness;  // static overlap
    const Vec2 c0 = (r - d) * nrm;
    sys.particles.add(1, c0.x, c0.y, r, kRho);
    start(sys, 0.05);
    auto v_down = [&] { return dot(Vec2{sys.particles.vx[0], sys.particles.vy[0]}, down); };
    // Acceleration from the velocity gained between T/5 and T: this skips the elastic start-up (the
    // rolling spring must first turn 2e-6 rad to reach its cap, during which the disk accelerates
    // almost freely; that adds a constant velocity offset, ~1.5 % of the distance rolled by T).
    sys.advance(static_cast<uint64_t>(0.2 * T / sys.dt()));
    const double t1 = sys.time, v1 = v_down();
    sys.advance(static_cast<uint64_t>(0.8 * T / sys.dt()));
    const Vec2 c{sys.particles.x[0], sys.particles.y[0]};
    Result res;
    res.travel = dot(c - c0, down);
    res.accel = (v_down() - v1) / (sys.time - t1);
    res.speed = v_down();
    res.slip = v_down() + sys.particles.omega[0] * r;
    return res;
  };
  const Result roll = run(1.25 * theta_c);
  const Result hold = run(0.8 * theta_c);
  const double th = 1.25 * theta_c;
  const double a_ref = g * (std::sin(th) - std::cos(th) * beta / 6.0) / 1.5;
  std::printf("[incline] theta_c %.4f deg; 1.25 theta_c: a %.5f m/s^2 (analytic %.5f), v %.3e m/s, slip %.2e m/s; "
              "0.8 theta_c: travel %.3e m (rolling case %.3e m), v %.2e m/s\n",
              theta_c * 180 / kPi, roll.accel, a_ref, roll.speed, roll.slip, hold.travel, roll.travel, hold.speed);
  // The excess torque is 20 % of the gravity torque, so 1 % on a is 0.2 % on the balance of moments:
  // tight enough to catch a wrong cap (e.g. beta R/3, R_bar = 2 r, or cos(theta) missing, which alone moves a
  // by 2.1 %), loose against the tangential-spring ringing (~1e-6 m/s against a 5 mm/s gain).
  CHECK(roll.accel == Approx(a_ref).epsilon(0.01));
  // Rolls without sliding (tan(theta) = 0.10 < mu): the contact-point slip only rings with the
  // undamped tangential spring (amplitude ~ f/sqrt(K_s m/3) ~ 3e-5 m/s), while a sliding disk would
  // gain slip steadily; 1 % of the rolling speed (7e-5 m/s) separates the two.
  CHECK(std::fabs(roll.slip) < 0.01 * roll.speed);
  // Holding: only elastic creep (rolling spring rotation M/K_m ~ 2e-6 rad, r theta ~ 1e-8 m) is allowed;
  // 1 % of the distance rolled at 1.25 theta_c is 100 times that bound.
  CHECK(std::fabs(hold.travel) < 0.01 * roll.travel);
  CHECK(std::fabs(hold.speed) < 0.01 * roll.speed);
}

TEST_CASE("statics: wall reactions of a settled deposit carry its weight", "[verification]") {
  DemSystem sys;
  sys.settings.jiang = law(0.6, 0.1, 0.1, 0.5);
  sys.settings.threads = 1;
  const DepositParams dp = test::small_deposit_params();
  const DepositReport rep = run_deposit(sys, dp);
  double weight = 0, reaction_y = 0, contact_fy = 0;
  for (std::size_t i = 0; i < sys.particles.size(); ++i) {
    weight += sys.particles.mass[i] * dp.gravity;
    contact_fy += sys.particles.fy[i];
  }
  for (const auto& w : sys.walls) reaction_y += w.reaction.y;
  std::printf("[statics] N %zu  steps %ld  weight %.6e N/m  -sum R_y %.6e N/m  rel. diff %.2e  ratio %.2e\n",
              sys.particles.size(), rep.total_steps, weight, -reaction_y, (-reaction_y - weight) / weight,
              rep.final_unbalanced_ratio);
  // Action-reaction inside the engine: disk-disk pair forces cancel, so the wall reactions equal minus
  // the summed contact forces on the disks to round-off (1e-9 relative).
  CHECK(reaction_y == Approx(-contact_fy).epsilon(1e-9));
  // Equilibrium: sum(F_i + m_i g) = dP/dt, bounded by N x 1e-3 x mean contact force at the deposit's
  // stop criterion (~0.5 % of the weight in the worst case, far less in practice: the residuals are
  // random in sign); 0.5 % per the brief.
  CHECK(-reaction_y == Approx(weight).epsilon(0.005));
}

TEST_CASE("critical time step: above it initialize() refuses, below it contacts are stable", "[verification]") {
  const auto p = law(0.6, 0.1, 0.1, 0.5);
  const double r = kR50, m = disk_mass(r, kRho);
  const double crit = dt_crit_by_hand(m, p);

  DemSystem bad;
  bad.settings.jiang = p;
  bad.settings.threads = 1;
  bad.gravity = {0.0, 0.0};
  bad.particles.add(1, 0.0, 0.0, r, kRho);
  bad.particles.add(2, 2 * r + 1e-5, 0.0, r, kRho);
  bad.settings.time_step = 1.05 * crit;
  char crit_text[32];
  std::snprintf(crit_text, sizeof crit_text, "%.4g", crit);
  try {
    bad.initialize();
    FAIL("initialize() accepted a step above critical");
  } catch (const InputError& e) {
    const std::string msg = e.what();
    INFO(msg);
    CHECK(msg.find("critical step") != std::string::npos);
    CHECK(msg.find(crit_text) != std::string::npos);  // names its value
  }

  // 0.95 dt_crit: binary oblique collision (normal, tangential and rolling springs all engaged).
  // Leapfrog is stable for omega dt < 2; the stiffest mode here has omega dt = 0.95 sqrt(2) = 1.34.
  const Binary b = collide(p, r, kRho, r, kRho, 1.0, 0.95, 0.5);
  REQUIRE(b.separated);
  std::printf("[stability] binary at 0.95 dt_crit: KE %.4e -> %.4e (max %.4e) J/m, e %.3f\n", b.ke_before,
              b.ke_after, b.ke_max, b.e);
  CHECK(b.ke_after < b.ke_before);        // dissipative contact: energy must not grow
  CHECK(b.ke_max <= b.ke_before * (1 + 1e-9));

  // 0.95 dt_crit: a disk dropped from 1 um onto a wall under gravity, then resting on it.
  DemSystem rest;
  rest.settings.jiang = p;
  rest.gravity = {0.0, -9.81};
  rest.walls.push_back({"floor", {-1.0, 0.0}, {1.0, 0.0}, {}, true, {}, {}});
  const double y0 = r + 1e-6;
  rest.particles.add(1, 0.0, y0, r, kRho);
  start(rest, 0.95);
  double worst = -1e300;
  for (int s = 0; s < 20000; ++s) {
    rest.advance(1);
    // Energy bound: KE <= m g (y0 - y) because the springs store and the dashpots dissipate.
    const double ke = kinetic_energy(rest);
    worst = std::max(worst, ke - m * 9.81 * (y0 - rest.particles.y[0]));
  }
  const double ke_end = kinetic_energy(rest);
  std::printf("[stability] resting disk at 0.95 dt_crit: max(KE - m g drop) %.3e J/m, final KE %.3e J/m, y %.9f\n",
              worst, ke_end, rest.particles.y[0]);
  CHECK(worst <= 1e-3 * m * 9.81 * 1e-6);  // 0.1 % of the drop energy: round-off and leapfrog phase error
  CHECK(ke_end < 1e-3 * m * 9.81 * 1e-6);  // at rest at the end
}
