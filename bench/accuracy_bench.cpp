// accuracy-bench: speed against error (issue 7). For five problems it runs four or more
// resolutions (time step or fluid grid), measures the error against a reference and the wall time,
// and writes per problem a CSV, a gnuplot script and a PNG of error against wall time (log-log, the
// default setting marked) and a markdown table; then OUT/accuracy.md with all tables, the plots and
// a reading of each (meant to be copied beside OUT, as docs/accuracy.md beside docs/accuracy-data).
//
//   accuracy-bench [--out DIR] (default accuracy-data)
//
// The set-ups are those of tests/verification/test_collisions.cpp and test_fluid.cpp, copied:
//   (a) binary collision: restitution against time_step_factor; the clipped linear dashpot against
//       its CVODE contact ODE, the Table 1 law against its converged value (factor 0.003125);
//   (b) the study's ejection test (V = (20, 10) m/s, omega = 200 rad/s, rho_p 1040, d 7.6 mm, 1 g,
//       with Magnus): position error over the path against CVODE (BDF, rtol 1e-10);
//   (c) single-particle settling at Re ~ 10 (d 0.926 mm, rho_p 1040): the terminal speed and the
//       approach against a fine RK4 of the same equation, against the time step;
//   (d) seepage through a fixed bed of ~1,400 disks: the hydraulic conductivity against the fluid
//       grid, against Ergun at the bed's porosity and the measured flow;
//   (e) proxy for the demo slope: collapse of an unbonded granular column (288 disks, 50 g, 0.05 s),
//       runout against time_step_factor against the finest, beside the spread of three seeds.
// Everything runs on one thread (the bench measures cost per resolution, not parallel speed).
// The demo slope itself is slope-accuracy's (bench/slope_accuracy.cpp): OUT/e-slope.md, when it exists,
// becomes that section of OUT/accuracy.md (else a note of what it will measure and its cost).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#ifdef _OPENMP
#include <omp.h>
#endif

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

#include "core/constants.hpp"
#include "core/random.hpp"
#include "coupling/coupling.hpp"
#include "coupling/porosity_mapping.hpp"
#include "fluid/fluid.hpp"
#include "integrate/dem_system.hpp"
#include "io/figures.hpp"
#include "walls/wall.hpp"

using namespace mhslide;
using clk = std::chrono::steady_clock;
namespace fs = std::filesystem;

namespace {

constexpr double kRhoF = 1000.0, kMu = 1e-3, kD50 = 7.6e-3, kRho = 2600.0;

void need(bool ok, const char* what) {
  if (!ok) throw std::runtime_error(std::string("accuracy-bench: ") + what);
}
double seconds_since(clk::time_point t0) { return std::chrono::duration<double>(clk::now() - t0).count(); }

FluidParams grid(double x0, double y0, double w, double h, long nx, long ny) {
  FluidParams p;
  p.x0 = x0;
  p.y0 = y0;
  p.width = w;
  p.height = h;
  p.nx = nx;
  p.ny = ny;
  p.properties = FluidProperties{kRhoF, kMu};
  p.threads = 1;
  return p;
}
double sphere_volume(double d) { return kPi * d * d * d / 6.0; }
double wen_yu_k_isolated(double d, double w) {
  const double re = kRhoF * w * d / kMu;
  if (re < 1000.0) return 18.0 * kMu * (1.0 + 0.15 * std::pow(re, 0.687)) / (d * d);
  return 0.75 * 0.44 * kRhoF * w / d;
}

// ---------------------------------------------------------------------------------------------
// Result containers: one problem = rows of (resolution, errors..., wall time).
struct Row {
  std::string label;          // resolution as shown in the table
  double resolution = 0;      // numeric (CSV)
  std::vector<double> errors; // one per error measure (NaN: reference row)
  double wall = 0;            // s
  bool is_default = false;
  std::vector<double> extra;  // further columns (values)
};
struct Problem {
  std::string key, title, resolution_name, resolution_csv, reference;
  std::vector<std::string> error_names, error_csv, extra_names, extra_csv;
  std::vector<Row> rows;
  std::string reading;  // filled after the rows
  std::string note;     // printed under the table
  double aux = 0;           // a number a reading needs (d: the bed's eps_3D)
  std::string point_label;  // what the numbers beside the plotted points are (default: resolution_name)
};

std::string fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}
std::string sci(double v) { return std::isfinite(v) ? fmt("%.3e", v) : std::string("(reference)"); }

std::string markdown_table(const Problem& p) {
  std::ostringstream s;
  s << "| " << p.resolution_name << " |";
  for (const auto& n : p.error_names) s << " " << n << " |";
  for (const auto& n : p.extra_names) s << " " << n << " |";
  s << " wall time [s] |\n|";
  for (std::size_t k = 0; k < 2 + p.error_names.size() + p.extra_names.size(); ++k) s << " --- |";
  s << "\n";
  for (const Row& r : p.rows) {
    s << "| " << r.label << (r.is_default ? " **(default)**" : "") << " |";
    for (double e : r.errors) s << " " << sci(e) << " |";
    for (double e : r.extra) s << " " << fmt("%.5g", e) << " |";
    s << " " << fmt("%.4g", r.wall) << " |\n";
  }
  return s.str();
}

// Key and label text without gnuplot's enhanced-text subscripts.
std::string plain(std::string s) {
  std::replace(s.begin(), s.end(), '_', ' ');
  return s;
}

void write_problem(const Problem& p, const std::string& out) {
  figures::Table t;
  std::vector<double> res, wall, def;
  for (const Row& r : p.rows) {
    res.push_back(r.resolution);
    wall.push_back(r.wall);
    def.push_back(r.is_default ? 1.0 : 0.0);
  }
  t.add(p.resolution_csv, res);
  t.add("wall_s", wall);
  for (std::size_t k = 0; k < p.error_names.size(); ++k) {
    std::vector<double> e;
    for (const Row& r : p.rows) e.push_back(r.errors[k]);
    t.add(p.error_csv[k], e);
  }
  for (std::size_t k = 0; k < p.extra_names.size(); ++k) {
    std::vector<double> e;
    for (const Row& r : p.rows) e.push_back(r.extra[k]);
    t.add(p.extra_csv[k], e);
  }
  t.add("is_default", def);
  figures::write_csv(out + "/" + p.key + ".csv", t);
  // The default row alone, for its marker.
  figures::Table d;
  for (std::size_t c = 0; c < t.columns.size(); ++c) {
    std::vector<double> v;
    for (std::size_t r = 0; r < p.rows.size(); ++r)
      if (p.rows[r].is_default) v.push_back(t.columns[c][r]);
    d.add(t.names[c], v);
  }
  figures::write_csv(out + "/" + p.key + "-default.csv", d);

  figures::Plot plot;
  plot.png = p.key + ".png";
  plot.title = p.title;
  plot.xlabel = "wall time [s] (one thread)";
  plot.ylabel = "error";
  plot.width = 1000;
  plot.height = 620;
  plot.extra = {"set logscale xy", "set format x '10^{%L}'", "set format y '10^{%L}'", "set key inside bottom left box opaque",
                "set offsets graph 0.05, graph 0.05, graph 0.05, graph 0.05",
                "set label 1 '" + plain(p.point_label.empty() ? p.resolution_name : p.point_label) +
                    " beside each point' at graph 0.98, graph 0.95 right"};
  const char* styles[] = {"linespoints lw 2 pt 7 ps 1.2", "linespoints lw 2 pt 5 ps 1.2 dt 2",
                          "linespoints lw 2 pt 9 ps 1.4 dt 3"};
  for (std::size_t k = 0; k < p.error_names.size(); ++k) {
    figures::Series s;
    s.csv = p.key + ".csv";
    s.x = 2;
    s.y = 3 + static_cast<int>(k);
    s.title = plain(p.error_csv[k]);
    s.style = styles[k % 3];
    plot.series.push_back(s);
    figures::Series lab;
    lab.csv = p.key + ".csv";
    lab.columns = "2:" + std::to_string(3 + k) + ":(sprintf('%g', $1))";
    lab.title = "";
    lab.style = "labels offset 1.2,0.8 font ',9'";
    if (k == 0) plot.series.push_back(lab);
    figures::Series def_s;
    def_s.csv = p.key + "-default.csv";
    def_s.x = 2;
    def_s.y = 3 + static_cast<int>(k);
    def_s.title = k == 0 ? "default setting" : "";
    def_s.style = "points pt 6 ps 3.5 lw 3 lc rgb 'red'";
    plot.series.push_back(def_s);
  }
  figures::write_gnuplot_script(out + "/" + p.key + ".gp", plot);
  if (!figures::run_gnuplot(out + "/" + p.key + ".gp"))
    std::fprintf(stderr, "accuracy-bench: gnuplot failed or missing for %s (see %s.gp.log)\n", p.key.c_str(), p.key.c_str());
  std::ofstream(out + "/" + p.key + ".md") << markdown_table(p);
}

// =============================================================================================
// (a) Binary collision (test_collisions.cpp: collide, cvode_contact).
UnbondedJiangParams law(double sp, double rn, double rs) {
  UnbondedJiangParams p;
  p.normal_stiffness = 6e8;
  p.shear_stiffness = 4e8;
  p.plastic_ratio = sp;
  p.normal_damping_ratio = rn;
  p.shear_damping_ratio = rs;
  p.rolling_width_ratio = 0.5;
  p.friction = 0.5;
  return p;
}

double collide_e(const UnbondedJiangParams& p, double factor, double phase) {
  DemSystem sys;
  sys.settings.jiang = p;
  sys.settings.threads = 1;
  sys.gravity = {0.0, 0.0};
  const double r = 0.5 * kD50, v_rel = 1.0, m = disk_mass(r, kRho);
  const double dt = factor * std::sqrt(m / p.critical_stiffness());
  const double gap = v_rel * (3.0 + phase) * dt;
  sys.particles.add(1, -r - 0.5 * gap, 0.0, r, kRho, 0.5 * v_rel, 0.0);
  sys.particles.add(2, r + 0.5 * gap, 0.0, r, kRho, -0.5 * v_rel, 0.0);
  sys.settings.time_step = dt;
  sys.initialize();
  bool touching = false;
  for (int s = 0; s < 2000000; ++s) {
    sys.advance(1);
    const double f = std::fabs(sys.particles.fx[0]) + std::fabs(sys.particles.fx[1]);
    if (f > 0) touching = true;
    else if (touching) break;
  }
  need(touching, "collision: no contact");
  sys.advance(20);
  // Ids may be reordered by the DEM's sorting: the relative velocity of the pair either way.
  const double dv = std::fabs(sys.particles.vx[1] - sys.particles.vx[0]);
  return dv / v_rel;
}

struct OdeData { double zeta; };
int contact_rhs(sunrealtype, N_Vector y, N_Vector ydot, void* ud) {
  const auto* d = static_cast<const OdeData*>(ud);
  const double x = NV_Ith_S(y, 0), v = NV_Ith_S(y, 1);
  const double f = std::max(0.0, x + 2.0 * d->zeta * v);
  NV_Ith_S(ydot, 0) = v;
  NV_Ith_S(ydot, 1) = -f;
  return 0;
}
int contact_root(sunrealtype, N_Vector y, sunrealtype* g, void* ud) {
  const auto* d = static_cast<const OdeData*>(ud);
  g[0] = NV_Ith_S(y, 0) + 2.0 * d->zeta * NV_Ith_S(y, 1);
  return 0;
}
// Clipped linear dashpot x'' = -max(0, x + 2 zeta x'), x(0) = 0, x'(0) = 1: e = -x' at the force's zero.
double cvode_restitution(double zeta) {
  SUNContext ctx = nullptr;
  need(SUNContext_Create(nullptr, &ctx) == 0, "SUNContext");
  N_Vector y = N_VNew_Serial(2, ctx);
  NV_Ith_S(y, 0) = 0.0;
  NV_Ith_S(y, 1) = 1.0;
  void* mem = CVodeCreate(CV_ADAMS, ctx);
  OdeData data{zeta};
  need(CVodeInit(mem, contact_rhs, 0.0, y) == CV_SUCCESS, "CVodeInit");
  need(CVodeSStolerances(mem, 1e-10, 1e-14) == CV_SUCCESS, "tolerances");
  need(CVodeSetUserData(mem, &data) == CV_SUCCESS, "user data");
  need(CVodeSetMaxNumSteps(mem, 100000) == CV_SUCCESS, "max steps");
  SUNMatrix A = SUNDenseMatrix(2, 2, ctx);
  SUNLinearSolver LS = SUNLinSol_Dense(y, A, ctx);
  need(CVodeSetLinearSolver(mem, LS, A) == CV_SUCCESS, "linear solver");
  need(CVodeRootInit(mem, 1, contact_root) == CV_SUCCESS, "root");
  sunrealtype t = 0;
  need(CVode(mem, 20.0, y, &t, CV_NORMAL) == CV_ROOT_RETURN, "contact root");
  const double e = -NV_Ith_S(y, 1);
  CVodeFree(&mem);
  SUNLinSolFree(LS);
  SUNMatDestroy(A);
  N_VDestroy(y);
  SUNContext_Free(&ctx);
  return e;
}

Problem problem_collision() {
  Problem p;
  p.key = "a-collision";
  p.title = "(a) binary collision: restitution error against wall time";
  p.resolution_name = "time_step_factor";
  p.resolution_csv = "time_step_factor";
  p.error_names = {"dashpot, onset centred: abs(e - e_CVODE)/e", "dashpot, worst onset phase", "Table 1 law: abs(e - e_conv)/e"};
  p.error_csv = {"dashpot_centred", "dashpot_worst_phase", "table1_law"};
  p.extra_names = {"e (Table 1 law)"};
  p.extra_csv = {"e_table1"};
  p.note = "Wall time: one collision of the Table 1 law (minimum of 20 repeats), set-up included. Two d50 disks "
           "(2600 kg/m^3) head-on at 1 m/s; the onset phase is where in a step the first touch falls (0.5: mid-step).";
  const auto dash = law(1.0, 0.1, 0.0), t1 = law(0.6, 0.1, 0.1);
  const double e_ref = cvode_restitution(0.1);
  const double e_conv = collide_e(t1, 0.003125, 0.5);
  p.reference = "clipped dashpot (s_p = 1, r_n = 0.1): CVODE e = " + fmt("%.8f", e_ref) +
                "; Table 1 law (s_p 0.6, r_n = r_s = 0.1): the DEM at time_step_factor 0.003125, e = " + fmt("%.8f", e_conv);
  for (double f : {0.4, 0.2, 0.1, 0.05, 0.025}) {
    Row r;
    r.label = fmt("%g", f);
    r.resolution = f;
    r.is_default = f == 0.2;
    const double ec = collide_e(dash, f, 0.5);
    double worst = 0;
    for (double ph : {0.02, 0.25, 0.5, 0.75, 0.98}) worst = std::max(worst, std::fabs(collide_e(dash, f, ph) - e_ref) / e_ref);
    // Wall time of one collision of the Table 1 law (minimum of repeats: a shared machine).
    double e1 = 0, best = 1e300;
    for (int rep = 0; rep < 20; ++rep) {
      const auto t0 = clk::now();
      e1 = collide_e(t1, f, 0.5);
      best = std::min(best, seconds_since(t0));
    }
    r.errors = {std::fabs(ec - e_ref) / e_ref, worst, std::fabs(e1 - e_conv) / e_conv};
    r.extra = {e1};
    r.wall = best;
    p.rows.push_back(r);
    std::printf("[a] factor %.3f: dashpot err %.3e (worst phase %.3e), Table 1 err %.3e, wall %.3e s\n", f, r.errors[0],
                worst, r.errors[2], best);
    std::fflush(stdout);
  }
  return p;
}

// =============================================================================================
// (b) Ejection (test_fluid.cpp: EjectReference, eject).
struct EjectData {
  const Fluid* fluid;
  double d, rho_p, omega, g;
};
int eject_rhs(sunrealtype, N_Vector y, N_Vector ydot, void* ud) {
  const auto* e = static_cast<const EjectData*>(ud);
  const double px = NV_Ith_S(y, 0), py = NV_Ith_S(y, 1), vx = NV_Ith_S(y, 2), vy = NV_Ith_S(y, 3);
  const double s = std::hypot(vx, vy);
  const double k = wen_yu_k_isolated(e->d, s);
  double ax = -k / e->rho_p * vx;
  double ay = -k / e->rho_p * vy - e->g * (1.0 - e->fluid->hydrostatic_density(py) / e->rho_p);
  if (s > 1e-8) {
    const double rho = e->fluid->state.rho[e->fluid->cell_index_at(px, py)];
    const double cm = 0.26 * std::pow(std::fabs(e->omega) * e->d / (2.0 * s), 0.45);
    const double f_over_m = cm * (kPi / 8.0) * rho * e->d * e->d * s * s / (e->rho_p * sphere_volume(e->d));
    const double sg = e->omega > 0 ? 1.0 : -1.0;
    ax += f_over_m * sg * (-vy) / s;
    ay += f_over_m * sg * vx / s;
  }
  NV_Ith_S(ydot, 0) = vx;
  NV_Ith_S(ydot, 1) = vy;
  NV_Ith_S(ydot, 2) = ax;
  NV_Ith_S(ydot, 3) = ay;
  NV_Ith_S(ydot, 4) = s;
  return 0;
}
int eject_root(sunrealtype, N_Vector y, sunrealtype* g, void* ud) {
  const auto* e = static_cast<const EjectData*>(ud);
  g[0] = kRhoF * std::hypot(NV_Ith_S(y, 2), NV_Ith_S(y, 3)) * e->d / kMu - 1000.0;
  return 0;
}
class EjectReference {
 public:
  EjectReference(const EjectData& data, double vx0, double vy0) : data_(data) {
    need(SUNContext_Create(nullptr, &ctx_) == 0, "SUNContext");
    y_ = N_VNew_Serial(5, ctx_);
    NV_Ith_S(y_, 0) = 0.0;
    NV_Ith_S(y_, 1) = 0.0;
    NV_Ith_S(y_, 2) = vx0;
    NV_Ith_S(y_, 3) = vy0;
    NV_Ith_S(y_, 4) = 0.0;
    mem_ = CVodeCreate(CV_BDF, ctx_);
    need(CVodeInit(mem_, eject_rhs, 0.0, y_) == CV_SUCCESS, "CVodeInit");
    need(CVodeSStolerances(mem_, 1e-10, 1e-14) == CV_SUCCESS, "tolerances");
    need(CVodeSetUserData(mem_, &data_) == CV_SUCCESS, "user data");
    need(CVodeSetMaxNumSteps(mem_, 1000000) == CV_SUCCESS, "max steps");
    A_ = SUNDenseMatrix(5, 5, ctx_);
    LS_ = SUNLinSol_Dense(y_, A_, ctx_);
    need(CVodeSetLinearSolver(mem_, LS_, A_) == CV_SUCCESS, "linear solver");
    need(CVodeRootInit(mem_, 1, eject_root) == CV_SUCCESS, "root");
  }
  ~EjectReference() {
    CVodeFree(&mem_);
    SUNLinSolFree(LS_);
    SUNMatDestroy(A_);
    N_VDestroy(y_);
    SUNContext_Free(&ctx_);
  }
  void at(double t, double& x, double& y, double& path) {
    while (t_ < t) {
      const int flag = CVode(mem_, t, y_, &t_, CV_NORMAL);
      need(flag >= 0, "CVode ejection");
      if (flag == CV_ROOT_RETURN) need(CVodeReInit(mem_, t_, y_) == CV_SUCCESS, "ReInit");
    }
    x = NV_Ith_S(y_, 0);
    y = NV_Ith_S(y_, 1);
    path = NV_Ith_S(y_, 4);
  }

 private:
  EjectData data_;
  SUNContext ctx_ = nullptr;
  N_Vector y_ = nullptr;
  void* mem_ = nullptr;
  SUNMatrix A_ = nullptr;
  SUNLinearSolver LS_ = nullptr;
  double t_ = 0;
};

Problem problem_ejection() {
  Problem p;
  p.key = "b-ejection";
  p.title = "(b) ejection with Magnus, 0.2 s: max position error / path against wall time";
  p.resolution_name = "time_step_factor";
  p.resolution_csv = "time_step_factor";
  p.error_names = {"max position error / path", "the same, forces refreshed every 10 DEM steps"};
  p.error_csv = {"max_error_over_path", "forces_every_10_steps"};
  p.extra_names = {"dt [s]", "path [m]"};
  p.extra_csv = {"dt_s", "path_m"};
  p.reference = "CVODE (BDF, rtol 1e-10, atol 1e-14, restarted at the Re = 1000 switch of Wen-Yu) of the same "
                "equations (forces from the state at each step's end), sampled at 400 points along the run";
  const double d = kD50, rho_p = 1040.0, omega = 200.0, g = kStandardGravity, duration = 0.2;
  for (double f : {0.8, 0.4, 0.2, 0.1, 0.05}) {
   Row r;
   for (long update_every : {1L, 10L}) {
    DemSystem sys;
    sys.gravity = {0.0, -g};
    sys.settings.threads = 1;
    sys.settings.time_step_factor = f;
    sys.particles.add(1, 0.0, 0.0, 0.5 * d, rho_p, 20.0, 10.0, omega);
    sys.initialize();
    Fluid fluid;
    fluid.initialize(grid(-1.0, -1.0, 2.0, 2.0, 2, 2), g);
    Coupling cpl;
    cpl.params.magnus = true;
    cpl.fluid_forces_on_particles(sys, fluid);
    EjectReference ref({&fluid, d, rho_p, omega, g}, 20.0, 10.0);
    const long n = static_cast<long>(std::llround(duration / sys.dt()));
    const long every = std::max(1L, n / 400);
    double max_err = 0, path = 0, t_ref = 0;
    const auto t0 = clk::now();
    for (long s = 1; s <= n; ++s) {
      sys.advance(1);
      if (s % update_every == 0) cpl.fluid_forces_on_particles(sys, fluid);
      if (s % every == 0 || s == n) {
        const auto tr = clk::now();
        double xr, yr;
        ref.at(sys.time, xr, yr, path);
        max_err = std::max(max_err, std::hypot(sys.particles.x[0] - xr, sys.particles.y[0] - yr));
        t_ref += seconds_since(tr);
      }
    }
    r.errors.push_back(max_err / path);
    if (update_every == 1) {
      r.label = fmt("%g", f);
      r.resolution = f;
      r.is_default = f == 0.2;
      r.extra = {sys.dt(), path};
      r.wall = seconds_since(t0) - t_ref;  // the DEM and coupling only, not the reference
    }
    std::printf("[b] factor %.2f dt %.3e forces every %ld: error/path %.3e, wall %.3f s\n", f, sys.dt(), update_every,
                max_err / path, seconds_since(t0) - t_ref);
    std::fflush(stdout);
   }
   p.rows.push_back(r);
  }
  p.note = "The wall time is that of the first error column (forces refreshed after every DEM step, as the verification "
           "test does).";
  return p;
}

// =============================================================================================
// (c) Settling at Re ~ 10 (test_fluid.cpp: settle, one-way), against a fine RK4 of
//   dv/dt = -(1 - rho_h(y)/rho_p) g - k(|v|) v / rho_p,  dy/dt = v.
Problem problem_settling() {
  Problem p;
  p.key = "c-settling";
  p.title = "(c) settling at Re 10: error against wall time";
  p.resolution_name = "dt / tau_p";
  p.resolution_csv = "dt_over_tau_p";
  p.error_names = {"max abs(v - v_ref) / w_t over the approach", "terminal speed abs(w - w_ref)/w_ref"};
  p.error_csv = {"approach_error", "terminal_error"};
  p.extra_names = {"dt [s]", "w_t [m/s]"};
  p.extra_csv = {"dt_s", "w_t"};
  const double d = 9.2576e-4, rho_p = 1040.0, g = kStandardGravity;
  // Terminal speed of the law at rho_f (bisection) and the time scales.
  double lo = 0, hi = 10;
  for (int it = 0; it < 200; ++it) {
    const double w = 0.5 * (lo + hi);
    (wen_yu_k_isolated(d, w) * w > (rho_p - kRhoF) * g ? hi : lo) = w;
  }
  const double w0 = 0.5 * (lo + hi);
  const double tau_p = rho_p / wen_yu_k_isolated(d, w0);        // drag relaxation time
  const double tau_a = w0 / ((rho_p - kRhoF) * g / rho_p);       // terminal speed / initial acceleration
  const double duration = 30.0 * tau_a;
  p.reference = "RK4 of the same equation (Wen-Yu at eps = 1, hydrostatic density at the disk's depth) with 2000 "
                "steps per tau_p, stepped in lock-step with the DEM; tau_p = rho_p/k(w_t) = " + fmt("%.4g", tau_p) +
                " s, Re = " + fmt("%.3g", kRhoF * w0 * d / kMu) + ", run 30 tau_a = " + fmt("%.3g", duration) + " s";
  for (double q : {1.0, 0.3, 0.1, 0.03, 0.01}) {
    const double dt = q * tau_p;
    DemSystem sys;
    sys.gravity = {0.0, -g};
    sys.settings.threads = 1;
    sys.settings.jiang.normal_stiffness = 1e-3;
    sys.settings.jiang.shear_stiffness = 1e-3;
    sys.settings.time_step = dt;
    sys.particles.add(1, 0.5, 0.5, 0.5 * d, rho_p);
    sys.initialize();
    Fluid fluid;
    fluid.initialize(grid(-1.0, -1.0, 2.0, 2.0, 2, 2), g);
    Coupling cpl;
    cpl.params.magnus = false;
    cpl.fluid_forces_on_particles(sys, fluid);
    cpl.map_particles_to_fluid(sys, fluid);
    fluid.state.eps_old = fluid.state.eps;
    cpl.fluid_forces_on_particles(sys, fluid);
    // Reference state.
    double ry = 0.5, rv = 0.0;
    const long sub = std::max(1L, static_cast<long>(std::ceil(dt / (tau_p / 2000.0))));
    const double h = dt / sub;
    auto acc = [&](double y, double v) {
      return -(1.0 - fluid.hydrostatic_density(y) / rho_p) * g - wen_yu_k_isolated(d, std::fabs(v)) * v / rho_p;
    };
    const long n = static_cast<long>(std::ceil(duration / dt));
    double max_err = 0, t_dem = 0;
    for (long s = 0; s < n; ++s) {
      const auto t0 = clk::now();
      sys.advance(1);
      cpl.fluid_forces_on_particles(sys, fluid);
      t_dem += seconds_since(t0);
      for (long k = 0; k < sub; ++k) {
        const double k1v = acc(ry, rv), k1y = rv;
        const double k2v = acc(ry + 0.5 * h * k1y, rv + 0.5 * h * k1v), k2y = rv + 0.5 * h * k1v;
        const double k3v = acc(ry + 0.5 * h * k2y, rv + 0.5 * h * k2v), k3y = rv + 0.5 * h * k2v;
        const double k4v = acc(ry + h * k3y, rv + h * k3v), k4y = rv + h * k3v;
        rv += h / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v);
        ry += h / 6.0 * (k1y + 2 * k2y + 2 * k3y + k4y);
      }
      max_err = std::max(max_err, std::fabs(sys.particles.vy[0] - rv) / w0);
    }
    Row r;
    r.label = fmt("%g", q);
    r.resolution = q;
    r.is_default = q == 0.01;
    r.errors = {max_err, std::max(1e-16, std::fabs(-sys.particles.vy[0] + rv) / -rv)};
    r.extra = {dt, -sys.particles.vy[0]};
    r.wall = t_dem;
    p.rows.push_back(r);
    std::printf("[c] dt/tau_p %.2f: approach err %.3e terminal err %.3e wall %.3e s\n", q, r.errors[0], r.errors[1], t_dem);
    std::fflush(stdout);
  }
  p.note = "(default) marks the step of the verification test (min(tau_p, tau_a)/100 = 0.01 tau_p); a coupled "
           "run's DEM step is set by the contacts and is far below tau_p.";
  return p;
}

// =============================================================================================
// (d) Seepage through a fixed bed against Ergun, per fluid grid.
Problem problem_seepage() {
  Problem p;
  p.key = "d-seepage";
  p.title = "(d) seepage: hydraulic conductivity error against wall time";
  p.resolution_name = "grid nx x ny (cell / d50)";
  p.resolution_csv = "cells";
  p.error_names = {"abs(K - K_Ergun)/K_Ergun"};
  p.error_csv = {"K_error"};
  p.extra_names = {"K/K_Ergun - 1", "K [m/s]", "K_Ergun [m/s]", "cells' mean eps_3D", "fluid steps"};
  p.extra_csv = {"K_signed_error", "K", "K_ergun", "cells_eps3", "steps"};
  p.point_label = "number of fluid cells";
  // The bed: disks of 6.5-8 mm (uniform) on a jittered hexagonal lattice of 7.8 mm inside the grid's
  // box (0.40 x 0.21 m), e_2D ~ 0.27; held fixed.
  const double W = 0.40, H = 0.21, a = 0.0078, g = kStandardGravity;
  DemSystem sys;
  sys.gravity = {0.0, -g};
  sys.settings.threads = 1;
  {
    Random rng(7);
    uint64_t id = 1;
    const double row = a * std::sqrt(3.0) / 2;
    long j = 0;
    for (double y = 0.5 * a; y < H - 0.5 * a; y += row, ++j)
      for (double x = 0.5 * a + (j % 2 ? 0.5 * a : 0.0); x < W - 0.5 * a; x += a)
        sys.particles.add(id++, x + rng.uniform(-2e-4, 2e-4), y + rng.uniform(-2e-4, 2e-4), 0.5 * rng.uniform(0.0065, 0.008),
                          kRho);
  }
  sys.particles.update_derived();
  // The bed's porosity and drag diameter from the disks with centres in the measuring window
  // (x 0.08..0.32, y 0.04..0.19 m; the flow is 1D there to within the side boundaries' reach).
  const double wx0 = 0.08, wx1 = 0.32, wy0 = 0.04, wy1 = 0.19;
  double solid = 0, sd = 0, sd3 = 0;
  for (std::size_t k = 0; k < sys.particles.size(); ++k) {
    const double x = sys.particles.x[k], y = sys.particles.y[k], r = sys.particles.radius[k];
    if (x < wx0 || x >= wx1 || y < wy0 || y >= wy1) continue;
    solid += kPi * r * r;
    sd += 2 * r;
    sd3 += 8 * r * r * r;
  }
  const double eps2 = 1.0 - solid / ((wx1 - wx0) * (wy1 - wy0));
  const double eps3 = porosity_3d_from_2d(eps2), d_eff = std::sqrt(sd3 / sd);
  const double A = 150.0 * (1 - eps3) * (1 - eps3) * kMu / (eps3 * eps3 * eps3 * d_eff * d_eff);
  const double B = 1.75 * (1 - eps3) * kRhoF / (eps3 * eps3 * eps3 * d_eff);
  p.aux = eps3;
  p.reference = "Ergun at the bed's porosity (window e_2D = " + fmt("%.4f", eps2 / (1 - eps2)) + ", eps_3D = " +
                fmt("%.4f", eps3) + " by Xu-Yu) and drag diameter d_eff = sqrt(sum d^3/sum d) = " + fmt("%.3f", d_eff * 1e3) +
                " mm, with its inertial term at the measured flow: K_Ergun = rho g U / (A U + B U^2); " +
                std::to_string(sys.particles.size()) + " fixed disks, upward seepage at 1 g (bottom excess pressure 0.1 Pa)";
  for (auto [nx, ny] : std::vector<std::pair<long, long>>{{5, 3}, {7, 5}, {10, 7}, {14, 10}, {20, 14}}) {
    FluidParams fp = grid(0.0, 0.0, W, H, nx, ny);
    fp.boundary[kBottom].excess_pressure = 0.1;
    Fluid fluid;
    fluid.initialize(fp, g);
    Coupling cpl;
    cpl.params.magnus = false;
    const auto t0 = clk::now();
    cpl.fluid_forces_on_particles(sys, fluid);
    cpl.map_particles_to_fluid(sys, fluid);
    fluid.state.eps_old = fluid.state.eps;
    std::vector<double> prev = fluid.state.v;
    long steps = 0;
    double change = 1;
    for (; steps < 40000; ++steps) {
      cpl.fluid_forces_on_particles(sys, fluid);
      cpl.map_particles_to_fluid(sys, fluid);
      fluid.step(5e-3);
      double m = 1e-300, ch = 0;
      for (std::size_t k = 0; k < prev.size(); ++k) {
        m = std::max(m, std::fabs(fluid.state.v[k]));
        ch = std::max(ch, std::fabs(fluid.state.v[k] - prev[k]));
      }
      prev = fluid.state.v;
      change = ch / m;
      if (steps > 20 && change < 1e-10) break;
    }
    const double wall = seconds_since(t0);
    const FluidState& s = fluid.state;
    double sumU = 0, sumI = 0, sum_eps = 0;
    long nf = 0;
    for (long i = 0; i < nx; ++i) {
      const double xc = s.cell_x(i);
      if (xc < wx0 || xc > wx1) continue;
      for (long j = 1; j < ny; ++j) {
        const double yf = s.y0 + j * s.dy;
        if (yf < wy0 || yf > wy1) continue;
        const double e = 0.5 * (s.eps[s.cell(i, j - 1)] + s.eps[s.cell(i, j)]);
        sumU += e * s.v[s.vface(i, j)];
        sumI += -(s.p[s.cell(i, j)] - s.p[s.cell(i, j - 1)]) / s.dy / (kRhoF * g);
        sum_eps += e;
        ++nf;
      }
    }
    need(nf > 0, "seepage window empty");
    const double U = sumU / nf, K = U / (sumI / nf), K_erg = kRhoF * g * U / (A * U + B * U * U);
    Row r;
    r.label = std::to_string(nx) + " x " + std::to_string(ny) + " (" + fmt("%.1f", W / nx / kD50) + " x " +
              fmt("%.1f", H / ny / kD50) + ")";
    r.resolution = static_cast<double>(nx * ny);
    r.is_default = nx == 7;  // the verification test's grid (cells of 7.5 x 4-6 d50; the study's are 3.4 d50)
    r.errors = {std::fabs(K - K_erg) / K_erg};
    r.extra = {K / K_erg - 1, K, K_erg, sum_eps / nf, static_cast<double>(steps)};
    r.wall = wall;
    p.rows.push_back(r);
    std::printf("[d] grid %ld x %ld: K %.5g vs Ergun %.5g (err %.3e), %ld steps (change %.1e), wall %.3f s\n", nx, ny, K,
                K_erg, r.errors[0], steps, change, wall);
    std::fflush(stdout);
  }
  p.note = "(default) marks the grid closest to the seepage verification test's (7 x 7 over the tiny deposit, cells of "
           "7.5 x 3.9 d50); the study's grid has cells of 26 mm = 3.4 d50, between the two finest rows here. The cell "
           "size in d50 is given in brackets; the plot shows the absolute error (the sign is in the K/K_Ergun - 1 column).";
  return p;
}

// =============================================================================================
// (e) Collapse of a small unbonded granular column (proxy for the demo slope's runout).
double column_runout(double factor, uint64_t seed, double& wall, std::size_t& n_disks) {
  DemSystem sys;
  sys.settings.threads = 1;
  sys.settings.time_step_factor = factor;  // Table 1 law (DemSettings defaults)
  const double g = 50.0 * kStandardGravity, a = 0.0080, row = a * std::sqrt(3.0) / 2;
  sys.gravity = {0.0, -g};
  Random rng(seed);
  uint64_t id = 1;
  double x_right = 0;
  for (long j = 0; j < 24; ++j)
    for (long i = 0; i < 12 - (j % 2); ++i) {
      const double x = 0.5 * a + i * a + (j % 2 ? 0.5 * a : 0.0), y = 0.5 * a + j * row;
      const double r = 0.5 * rng.uniform(0.0065, 0.0078);
      sys.particles.add(id++, x + rng.uniform(-1e-4, 1e-4), y + rng.uniform(-1e-4, 1e-4) + 1e-4, r, kRho);
      x_right = std::max(x_right, x + r);
    }
  n_disks = sys.particles.size();
  sys.walls = make_box_walls(0.0, 0.6, 0.0, 0.4, false);
  sys.initialize();
  const auto t0 = clk::now();
  const long n = static_cast<long>(std::llround(0.05 / sys.dt()));
  sys.advance(static_cast<uint64_t>(n));
  wall = seconds_since(t0);
  double front = 0;
  for (std::size_t k = 0; k < sys.particles.size(); ++k) front = std::max(front, sys.particles.x[k] + sys.particles.radius[k]);
  return front - x_right;
}

Problem problem_column() {
  Problem p;
  p.key = "e-column";
  p.title = "(e) granular column collapse, 0.05 s at 50 g: runout error against wall time";
  p.resolution_name = "time_step_factor";
  p.resolution_csv = "time_step_factor";
  p.error_names = {"mean over seeds abs(R - R_finest)/R_finest", "seed spread (max - min)/mean"};
  p.error_csv = {"runout_error", "seed_spread"};
  p.extra_names = {"runout R, seeds 1/2/3 mean [mm]"};
  p.extra_csv = {"runout_mean_m"};
  const std::vector<double> factors{0.4, 0.2, 0.1, 0.05, 0.025};
  std::vector<std::vector<double>> R(factors.size(), std::vector<double>(3));
  std::vector<double> walls(factors.size(), 0.0);
  std::size_t n_disks = 0;
  for (std::size_t f = 0; f < factors.size(); ++f) {
    for (uint64_t s = 0; s < 3; ++s) {
      double w = 0;
      R[f][s] = column_runout(factors[f], s + 1, w, n_disks);
      walls[f] += w / 3.0;
    }
    std::printf("[e] factor %.3f: runout %.4f %.4f %.4f m, wall %.2f s per seed\n", factors[f], R[f][0], R[f][1], R[f][2],
                walls[f]);
    std::fflush(stdout);
  }
  const auto& ref = R.back();
  for (std::size_t f = 0; f < factors.size(); ++f) {
    double err = 0, mean = 0, mx = -1e300, mn = 1e300;
    for (int s = 0; s < 3; ++s) {
      err += std::fabs(R[f][s] - ref[s]) / ref[s] / 3.0;
      mean += R[f][s] / 3.0;
      mx = std::max(mx, R[f][s]);
      mn = std::min(mn, R[f][s]);
    }
    Row r;
    r.label = fmt("%g", factors[f]) + (f + 1 == factors.size() ? " (finest, the reference)" : "");
    r.resolution = factors[f];
    r.is_default = factors[f] == 0.2;
    r.errors = {f + 1 == factors.size() ? NAN : err, (mx - mn) / mean};
    r.extra = {1e3 * mean};
    r.wall = walls[f];
    p.rows.push_back(r);
  }
  p.reference = std::to_string(n_disks) + " unbonded disks (Table 1 law, d 6.5-7.8 mm, jittered hexagonal column 12 wide, "
                "24 rows, 96 x 160 mm) released at 50 g in a 0.6 m box, runout R = front - initial right edge at 0.05 s; "
                "the error is per seed against the same seed at time_step_factor 0.025";
  return p;
}

std::string reading(const Problem& p) {
  std::ostringstream s;
  const Row* def = nullptr;
  for (const Row& r : p.rows)
    if (r.is_default) def = &r;
  if (p.key == "a-collision") {
    const Row &c = p.rows[0], &d = *def;
    const Row &f1 = p.rows[2], &f2 = p.rows[3];
    s << "At the default factor 0.2 the restitution of a centred dashpot collision is off by " << sci(d.errors[0])
      << " and by up to " << sci(d.errors[1]) << " depending on where in a step the contact starts (the dashpot's jump "
      << "to c v0 is charged up to half a step late or early); the Table 1 law (hysteresis and dashpots) by " << sci(d.errors[2])
      << ". Doubling the step to 0.4 halves the cost per simulated second and raises these to " << sci(c.errors[0]) << ", "
      << sci(c.errors[1]) << " and " << sci(c.errors[2])
      << ". With the onset centred the error falls faster than the step (" << sci(d.errors[0]) << ", " << sci(f1.errors[0])
      << ", " << sci(f2.errors[0]) << " at 0.2, 0.1, 0.05), but the worst onset phase only in proportion to it ("
      << sci(d.errors[1]) << ", " << sci(f1.errors[1]) << ", " << sci(f2.errors[1])
      << "): in an assembly, where contacts start at random phases, a larger step adds scatter of that size to each "
         "collision's energy loss. The wall time of one collision includes a fixed set-up cost; in a large assembly the cost "
         "is proportional to 1/time_step_factor.";
  } else if (p.key == "b-ejection") {
    s << "The error is first order in the step (the drag coefficient and the Magnus force are frozen over a step; the drag "
         "itself is implicit). At the default 0.2 it is "
      << sci(def->errors[0]) << " of the path, inside the issue 5 bound of 1e-4; at 0.8 (a quarter of the steps) "
      << sci(p.rows[0].errors[0]) << ". Refreshing the drag coefficient and Magnus force only every 10 DEM steps, as run_coupled does with n_c = 10, "
         "raises the error to " << sci(def->errors[1]) << " at the default step (" << fmt("%.1f", def->errors[1] / def->errors[0])
      << " times): in a coupled run the fluid-update interval n_c dt, not the DEM step alone, sets this error.";
  } else if (p.key == "c-settling") {
    double worst_t = 0;
    for (const Row& r : p.rows) worst_t = std::max(worst_t, r.errors[1]);
    s << "The terminal speed is exact at every step tried (errors below " << sci(worst_t) << ", even at dt = tau_p: "
         "what is left is the tail of the transient): the implicit drag has "
         "the exact fixed point v = u + a/k. What a larger step gives up is the approach: the velocity history is off by "
      << sci(p.rows[0].errors[0]) << " of w_t at dt = tau_p and " << sci(def->errors[0])
      << " at 0.01 tau_p, about first order. A coupled run's DEM step is orders of magnitude below tau_p, so the DEM step "
         "costs nothing here; the fluid-update interval (n_c dt) is the setting that would matter.";
  } else if (p.key == "d-seepage") {
    const Row &c = p.rows.front(), &f = p.rows.back();
    auto ergun_ratio = [&](double e) {
      return std::pow(e / p.aux, 3.0) * std::pow((1 - p.aux) / (1 - e), 2.0) - 1.0;
    };
    s << "The conductivity does not converge to Ergun as the grid is refined: K/K_Ergun - 1 goes from "
      << fmt("%+.3f", c.extra[0]) << " on the coarsest grid to " << fmt("%+.3f", f.extra[0])
      << " on the finest, crossing zero in between (the small error there is a coincidence, not convergence). "
         "Coarse cells mix the looser strips along the bed's edges (the lattice's first and last rows) into the measuring "
         "cells, the likely reason their mean porosity is higher than the bed's (" << fmt("%.4f", c.extra[3]) << " against " << fmt("%.4f", f.extra[3])
      << " on the finest grid, against the bed's " << fmt("%.4f", p.aux) << "); Ergun at the cells' own mean porosity "
         "alone would move K by " << fmt("%+.3f", ergun_ratio(c.extra[3])) << " and " << fmt("%+.3f", ergun_ratio(f.extra[3]))
      << ". Cells of about two d50 resolve the cell-to-cell porosity variation, and flow "
         "through a heterogeneous bed has a conductivity below Ergun at its mean porosity (toward the harmonic mean of the "
         "local values; the verification test saw 4-6 % below). At the default grid K is "
      << fmt("%+.3f", def->extra[0]) << " off Ergun. A coarser grid costs accuracy mainly through the bed's boundaries; a "
         "finer one costs wall time (cells and the steps to steady state) without approaching Ergun.";
  } else if (p.key == "e-column") {
    double elo = 1e300, ehi = 0, slo = 1e300, shi = 0;
    for (const Row& r : p.rows) {
      if (std::isfinite(r.errors[0])) { elo = std::min(elo, r.errors[0]); ehi = std::max(ehi, r.errors[0]); }
      slo = std::min(slo, r.errors[1]);
      shi = std::max(shi, r.errors[1]);
    }
    s << "The runout error of a step against the finest is to be read against the seed spread: at the default 0.2 the step "
         "error is "
      << sci(def->errors[0]) << " while three seeds differ by " << sci(def->errors[1]) << ". Over all steps the step error is "
      << sci(elo) << " to " << sci(ehi) << " and the seed spread " << sci(slo) << " to " << sci(shi)
      << ", with no downward trend as the step shrinks: a finer step is simply another realisation of a chaotic "
         "collapse. A step error of the size of the seed spread is noise, so at this scale a larger step gives up nothing "
         "measurable in the runout, and a runout from one run is uncertain by a few per cent whatever the step. This proxy "
         "says nothing about the slope's slow creep before failure, where a step's dissipation error can accumulate.";
  }
  return s.str();
}

}  // namespace

int main(int argc, char** argv) {
  std::string out = "accuracy-data";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--out" && i + 1 < argc) out = argv[++i];
    else if (a == "--help" || a == "-h") {
      std::printf("accuracy-bench [--out DIR]: error against wall time for five problems (docs/accuracy.md)\n");
      return 0;
    } else {
      std::fprintf(stderr, "accuracy-bench: unknown option %s\n", a.c_str());
      return 2;
    }
  }
#ifdef _OPENMP
  omp_set_num_threads(1);
#endif
  fs::create_directories(out);
  const auto t_all = clk::now();
  std::vector<Problem> problems;
  try {
    problems.push_back(problem_collision());
    problems.push_back(problem_ejection());
    problems.push_back(problem_settling());
    problems.push_back(problem_seepage());
    problems.push_back(problem_column());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
  const std::string rel = fs::path(out).filename().string();
  std::ostringstream md;
  md << "# Speed against error\n\n"
     << "Written by `accuracy-bench` (`make -f Makefile.cases accuracy`; bench/accuracy_bench.cpp). Each problem is run at "
        "four or more resolutions; the error is measured against a reference and the wall time on one thread of a shared "
        "machine (timings are indicative; the collision's is the minimum of 20 repeats). Each plot shows error against "
        "wall time on log-log axes with the default setting circled in red; its CSV and gnuplot script are beside it in `"
     << rel << "/`. **(default)** marks the default setting in each table.\n\n";
  const char* heads[] = {"(a) Binary collision: restitution against time_step_factor",
                         "(b) Ejection trajectory against CVODE",
                         "(c) Single-particle settling at Re 10",
                         "(d) Seepage: hydraulic conductivity against the fluid grid",
                         "(e) Proxy for the demo slope: granular column collapse"};
  for (std::size_t k = 0; k < problems.size(); ++k) {
    Problem& p = problems[k];
    p.reading = reading(p);
    write_problem(p, out);
    md << "## " << heads[k] << "\n\n"
       << "Reference: " << p.reference << ".\n\n"
       << markdown_table(p) << "\n";
    if (!p.note.empty()) md << p.note << "\n\n";
    md << "![" << p.title << "](" << rel << "/" << p.key << ".png)\n\n"
       << "Reading: " << p.reading << "\n\n";
  }
  // The demo slope's own study (slope-accuracy, make -f Makefile.cases slope-accuracy): its section when it has
  // been written beside the other problems' files, else what it will measure and its cost.
  {
    std::ifstream slope(out + "/e-slope.md");
    std::ostringstream text;
    if (slope) text << slope.rdbuf();
    std::string section = text.str();
    while (!section.empty() && section.back() == '\n') section.pop_back();
    if (section.empty())
      section =
          "## Not run: the demo slope's surface profile and runout\n\nThe study of the demo slope itself is "
          "ready but has **not been run**. `make -f Makefile.cases slope-accuracy` (bench/slope-accuracy.sh, "
          "then bench/slope_accuracy.cpp) shakes the demo's consolidated slope (about 7,400 disks, with the "
          "fluid) to 100 s prototype, where the demo's slide has made almost all its runout (the disk C has 220 "
          "of its 225 m), at four resolutions for seed 1: time_step_factor 0.4 with a 29 x 14 fluid grid, 0.2 "
          "with the demo's 58 x 27 (the default), 0.1 with 87 x 41, and 0.05 with 116 x 54 (the reference, a "
          "quarter of the step and twice the grid); and at the default for seeds 2 and 3 (each its own deposit, "
          "carve and consolidation). It measures the final surface profile (the top of the disks in bins of 2 "
          "d50, the RMS difference from the reference over the slope height) and the runout (the farthest x "
          "beyond the initial toe where the final surface departs from the initial one by more than one d50), "
          "judges them against the three seeds' spread, and puts its table, plots and reading here in place of "
          "this section.\n\nEstimated cost on this 2-core machine: the six shake-couple runs take 2-6 min on "
          "two otherwise idle threads. The low end is from smoke runs to 30 s prototype on one thread (0.14, "
          "0.24, 0.40 and 0.74 s of wall time per prototype second at factors 0.4, 0.2, 0.1 and 0.05 with their "
          "grids, if the rest of the run costs the same per step and a second thread gives about 1.6 times); "
          "the high end takes the demo's own rate, 0.45 s per prototype second at the default on two threads "
          "over its 500 s, with the same ratios between resolutions. Seeds 2 and 3's slopes add about 4 min "
          "each (deposit to consolidate). In all about 10-15 min on an idle machine, two to three times that "
          "under `nice -n 19` beside the paper runs. Problem (e) above stands in for it meanwhile: the same "
          "unbonded contact law and integrator on a collapse small enough to run at five steps and three seeds.";
    md << "<!-- slope-accuracy: begin (written by `make -f Makefile.cases slope-accuracy`, bench/slope_accuracy.cpp; edit there) -->\n" << section << "\n<!-- slope-accuracy: end -->\n\n";
  }
  md << "Total bench wall time: " << fmt("%.0f", seconds_since(t_all)) << " s.\n";
  std::ofstream(out + "/accuracy.md") << md.str();
  std::printf("wrote %s/accuracy.md and the per-problem CSV, gnuplot scripts, PNG and tables (%.0f s)\n", out.c_str(),
              seconds_since(t_all));
  return 0;
}
