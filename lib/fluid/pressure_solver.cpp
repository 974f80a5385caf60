#include "fluid/pressure_solver.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace mhslide {

// Preconditioned CG organised for memory traffic and few synchronisations (docs/fluid.md,
// "Cost"). With A = D - N (D the diagonal, N >= 0 the neighbour coefficients) the default
// preconditioner is the first-order Neumann series
//   M^-1 = D^-1 + D^-1 N D^-1,
// symmetric and positive definite whenever the Jacobi iteration converges (rho(D^-1 N) < 1; the
// compressibility term makes the fluid's system strictly diagonally dominant). It maps the
// eigenvalues 1 - b of D^-1 A (|b| <= rho) to 1 - b^2: the condition number falls from
// (1 + rho)/(1 - rho) to 1/(1 - rho^2), which halves the iterations on the fluid's grids for one
// more stencil sweep per iteration. Preconditioner::jacobi gives z = D^-1 r.
//
// One parallel region per solve; thread t owns the rows [ny t/T, ny (t+1)/T). Per iteration two
// passes over the grid and two barriers:
//   pass 1: p = z + beta p_old for the thread's rows and, into buffers of its own, the
//           neighbours' edge rows (one row ahead of the product); q = A p; the row sums of p.q.
//           p goes to the other of two buffers, so that a neighbour still reads p_old there;
//   pass 2: r = r_old - alpha q, x += alpha p, z = M^-1 r (one row ahead again, the neighbours'
//           edge rows of r formed in own buffers; r is double-buffered like p); the row sums of
//           r.z and r.r.
// Dot products are summed per row (four interleaved partial sums, which keeps the adds from
// waiting on each other), and after the barrier every thread adds the row sums in row order:
// every thread holds the same bits, and the solution does not depend on the thread count.
// The off-diagonal coefficients are read from `east` and `north` only (the system is symmetric:
// west(c) = east(c - 1), south(c) = north(c - nx)). The stopping test is on the true residual,
// |r| <= tol |b|, whatever the preconditioner.

namespace {

inline int thread_id() {
#ifdef _OPENMP
  return omp_get_thread_num();
#else
  return 0;
#endif
}
inline int team_size() {
#ifdef _OPENMP
  return omp_get_num_threads();
#else
  return 1;
#endif
}

// Thread-local rows: neighbours' edge rows of p, three rows of D^-1 r for the preconditioner's
// sweep, a row of zeros (the missing neighbour of an edge row of the grid: subtracting 0 * 0 is
// exact, as skipping the term is).
struct RowBuffers {
  std::vector<double> below, above, zeros, y0, y1, y2;
  explicit RowBuffers(long nx) : below(nx), above(nx), zeros(nx, 0.0), y0(nx), y1(nx), y2(nx) {}
};

// Sum of a[i] b[i] over a row, in four interleaved partial sums (a fixed order).
inline double row_dot(const double* __restrict a, const double* __restrict b, long n) {
  double s0 = 0, s1 = 0, s2 = 0, s3 = 0;
  long i = 0;
  for (; i + 4 <= n; i += 4) {
    s0 += a[i] * b[i];
    s1 += a[i + 1] * b[i + 1];
    s2 += a[i + 2] * b[i + 2];
    s3 += a[i + 3] * b[i + 3];
  }
  for (; i < n; ++i) s0 += a[i] * b[i];
  return (s0 + s1) + (s2 + s3);
}

// out = z + beta p over one row (out = z on the first iteration).
inline void form_direction_row(long nx, const double* __restrict z, const double* __restrict p, double beta, bool first,
                               double* __restrict out) {
  if (first) {
    for (long i = 0; i < nx; ++i) out[i] = z[i];
  } else {
    for (long i = 0; i < nx; ++i) out[i] = z[i] + beta * p[i];
  }
}

// The five-point stencil over one row: out = sign (d c) - (w, e, s, n neighbours), with the
// neighbour terms taken from the east/north coefficients. The domain's west and east edges skip
// their term; a missing row is a row of zeros with zero coefficients. West, east, south, north in
// this order.
template <bool kDiag>
inline void stencil_row(long nx, const double* __restrict d, const double* __restrict e, const double* __restrict ns,
                        const double* __restrict nn, const double* __restrict prev, const double* __restrict cur,
                        const double* __restrict next, double* __restrict out) {
  // kDiag: out = d cur - N cur (the product A x); otherwise out = N cur (the neighbour sum).
  auto head = [&](long i) { return kDiag ? d[i] * cur[i] : 0.0; };
  auto acc = [&](double s, double v) { return kDiag ? s - v : s + v; };
  {
    double s = head(0);
    if (nx > 1) s = acc(s, e[0] * cur[1]);
    s = acc(s, ns[0] * prev[0]);
    s = acc(s, nn[0] * next[0]);
    out[0] = s;
  }
  for (long i = 1; i + 1 < nx; ++i) {
    double s = head(i);
    s = acc(s, e[i - 1] * cur[i - 1]);
    s = acc(s, e[i] * cur[i + 1]);
    s = acc(s, ns[i] * prev[i]);
    s = acc(s, nn[i] * next[i]);
    out[i] = s;
  }
  if (nx > 1) {
    const long i = nx - 1;
    double s = head(i);
    s = acc(s, e[i - 1] * cur[i - 1]);
    s = acc(s, ns[i] * prev[i]);
    s = acc(s, nn[i] * next[i]);
    out[i] = s;
  }
}

// x += alpha p, r_new = r_old - alpha q, y = D^-1 r_new over one row.
inline void update_row(long nx, double alpha, double* __restrict x, const double* __restrict p, const double* __restrict r_old,
                       const double* __restrict q, const double* __restrict inv_diag, double* __restrict r_new,
                       double* __restrict y) {
  for (long i = 0; i < nx; ++i) {
    x[i] += alpha * p[i];  // (x = 0 before the first iteration)
    const double rv = r_old[i] - alpha * q[i];
    r_new[i] = rv;
    y[i] = rv * inv_diag[i];
  }
}
// y = D^-1 (r_old - alpha q) over one row.
inline void scaled_residual_row(long nx, double alpha, const double* __restrict r_old, const double* __restrict q,
                                const double* __restrict inv_diag, double* __restrict y) {
  for (long i = 0; i < nx; ++i) y[i] = (r_old[i] - alpha * q[i]) * inv_diag[i];
}
// r_new = r_old, y = D^-1 r_old over one row.
inline void copy_scaled_row(long nx, const double* __restrict r_old, const double* __restrict inv_diag, double* __restrict r_new,
                            double* __restrict y) {
  for (long i = 0; i < nx; ++i) {
    r_new[i] = r_old[i];
    y[i] = r_old[i] * inv_diag[i];
  }
}
// z = D^-1 (r + z) over one row (z holds N y on entry).
inline void finish_neumann_row(long nx, const double* __restrict r, const double* __restrict inv_diag, double* __restrict z) {
  for (long i = 0; i < nx; ++i) z[i] = inv_diag[i] * (r[i] + z[i]);
}

struct Solver {
  const FivePointSystem& A;
  long nx, ny;
  bool neumann;
  const double* inv_diag;
  const double* zeros;

  const double* south_coef(long j) const { return j > 0 ? A.north.data() + (j - 1) * nx : zeros; }

  // Pass 1: q = A p over rows [j0, j1) with p = z + beta p_old formed one row ahead; row sums of p.q.
  void product(const double* z, const double* p_old, double beta, bool first, double* p_out, double* q, long j0, long j1,
               RowBuffers& buf, double* row_sum) const {
    if (j0 >= j1) return;
    const double* prev = zeros;  // p of row j - 1
    if (j0 > 0) {
      const long o = (j0 - 1) * nx;
      form_direction_row(nx, z + o, p_old + o, beta, first, buf.below.data());
      prev = buf.below.data();
    }
    form_direction_row(nx, z + j0 * nx, p_old + j0 * nx, beta, first, p_out + j0 * nx);
    for (long j = j0; j < j1; ++j) {
      const long row = j * nx;
      const double* cur = p_out + row;
      const double* next = zeros;
      if (j + 1 < ny) {
        double* dst = j + 1 < j1 ? p_out + row + nx : buf.above.data();
        form_direction_row(nx, z + row + nx, p_old + row + nx, beta, first, dst);
        next = dst;
      }
      stencil_row<true>(nx, A.diag.data() + row, A.east.data() + row, south_coef(j), A.north.data() + row, prev, cur, next,
                        q + row);
      row_sum[j] = row_dot(cur, q + row, nx);
      prev = cur;
    }
  }

  // y = D^-1 (r_old - alpha q) over row j; with own set, the new residual also goes to r_new and
  // x += alpha p (q = nullptr: r = r_old, no x update).
  void residual_row(long j, const double* r_old, const double* q, double alpha, bool own, double* r_new, double* x,
                    const double* p, double* y) const {
    const long row = j * nx;
    if (q) {
      if (own) update_row(nx, alpha, x + row, p + row, r_old + row, q + row, inv_diag + row, r_new + row, y);
      else scaled_residual_row(nx, alpha, r_old + row, q + row, inv_diag + row, y);
    } else {
      if (own) copy_scaled_row(nx, r_old + row, inv_diag + row, r_new + row, y);
      else scaled_residual_row(nx, 0.0, r_old + row, zeros, inv_diag + row, y);
    }
  }

  // Pass 2 over rows [j0, j1): r_new = r_old - alpha q, x += alpha p, z = M^-1 r_new; row sums of
  // r.z and r.r.
  void residual(const double* r_old, const double* q, double alpha, double* r_new, double* x, const double* p, double* z,
                long j0, long j1, RowBuffers& buf, double* rows_rz, double* rows_rr) const {
    if (j0 >= j1) return;
    double* ring[3] = {buf.y0.data(), buf.y1.data(), buf.y2.data()};
    if (!neumann) {
      for (long j = j0; j < j1; ++j) {
        const long row = j * nx;
        residual_row(j, r_old, q, alpha, true, r_new, x, p, z + row);
        rows_rz[j] = row_dot(r_new + row, z + row, nx);
        rows_rr[j] = row_dot(r_new + row, r_new + row, nx);
      }
      return;
    }
    // y = D^-1 r one row ahead, z = D^-1 (r + N y).
    const double* prev = zeros;
    if (j0 > 0) {
      residual_row(j0 - 1, r_old, q, alpha, false, r_new, x, p, ring[2]);
      prev = ring[2];
    }
    residual_row(j0, r_old, q, alpha, true, r_new, x, p, ring[0]);
    for (long j = j0; j < j1; ++j) {
      const long row = j * nx;
      double* cur = ring[(j - j0) % 3];
      const double* next = zeros;
      if (j + 1 < ny) {
        double* dst = ring[(j - j0 + 1) % 3];
        residual_row(j + 1, r_old, q, alpha, j + 1 < j1, r_new, x, p, dst);
        next = dst;
      }
      double* zr = z + row;
      stencil_row<false>(nx, nullptr, A.east.data() + row, south_coef(j), A.north.data() + row, prev, cur, next, zr);
      const double* rn = r_new + row;
      finish_neumann_row(nx, rn, inv_diag + row, zr);
      rows_rz[j] = row_dot(rn, zr, nx);
      rows_rr[j] = row_dot(rn, rn, nx);
      prev = cur;
    }
  }
};

// The sum of the row sums in row order (every thread the same bits).
inline double total(const std::vector<double>& rows) {
  double s = 0;
  for (double v : rows) s += v;
  return s;
}

}  // namespace

SolveResult solve_five_point_cg(const FivePointSystem& A, const std::vector<double>& b, std::vector<double>& x,
                                double tol, long max_iterations) {
  const long n = A.nx * A.ny, ny = A.ny, nx = A.nx;
  SolveResult res;
  x.assign(static_cast<std::size_t>(n), 0.0);
  for (auto* v : {&A.r, &A.r2, &A.z, &A.p, &A.p2, &A.q, &A.inv_diag}) v->resize(static_cast<std::size_t>(n));
  // Row sums: of p.q (and b.b at the start), of r.z, of r.r.
  std::vector<double> rows_pq(static_cast<std::size_t>(ny)), rows_rz(static_cast<std::size_t>(ny)), rows_rr(static_cast<std::size_t>(ny));
  const std::vector<double> zeros(static_cast<std::size_t>(nx), 0.0);
  const Solver S{A, nx, ny, A.preconditioner == Preconditioner::neumann, A.inv_diag.data(), zeros.data()};
  const int nt = std::max(1, A.threads);
  double bb_shared = 0;
  long iterations = 0;
  double rr_final = 0;
  bool converged = false;
#pragma omp parallel num_threads(nt)
  {
    const int t = thread_id(), T = team_size();
    const long j0 = ny * t / T, j1 = ny * (t + 1) / T;
    RowBuffers buf(nx);
    double* r_old = A.r.data();
    double* r_new = A.r2.data();
    // The reciprocal diagonal (own rows, then a barrier: the preconditioner reads the neighbours').
    for (long c = j0 * nx; c < j1 * nx; ++c) A.inv_diag[c] = 1.0 / A.diag[c];
#pragma omp barrier
    // r = b (x0 = 0), z = M^-1 r, and the row sums of b.b and r.z.
    S.residual(b.data(), nullptr, 0.0, r_old, x.data(), nullptr, A.z.data(), j0, j1, buf, rows_rz.data(), rows_pq.data());
#pragma omp barrier
    const double bb = total(rows_pq);
    double rz = total(rows_rz), rr = bb;
#pragma omp barrier
    if (t == 0) bb_shared = bb;
    if (bb != 0) {
      const double stop = tol * tol * bb;
      double beta = 0;
      double* p_old = A.p2.data();
      double* p_new = A.p.data();
      long it = 0;
      for (; it < max_iterations; ++it) {
        // Pass 1: p = z + beta p, q = A p, the row sums of p.q.
        S.product(A.z.data(), p_old, beta, it == 0, p_new, A.q.data(), j0, j1, buf, rows_pq.data());
#pragma omp barrier
        const double alpha = rz / total(rows_pq);
        // Pass 2: r, x, z and the row sums of r.z and r.r. (rows_pq is rewritten only after the
        // next barrier, rows_rz and rows_rr only after the next iteration's first; z is read by
        // pass 1 only after the barrier below.)
        S.residual(r_old, A.q.data(), alpha, r_new, x.data(), p_new, A.z.data(), j0, j1, buf, rows_rz.data(), rows_rr.data());
#pragma omp barrier
        const double rz_new = total(rows_rz);
        rr = total(rows_rr);
        std::swap(r_old, r_new);
        if (rr <= stop) { ++it; break; }
        beta = rz_new / rz;
        rz = rz_new;
        std::swap(p_old, p_new);
      }
      if (t == 0) {
        iterations = std::min(it, max_iterations);
        rr_final = rr;
        converged = rr <= stop;
      }
    } else if (t == 0) {
      converged = true;
    }
  }
  if (bb_shared == 0) {
    res.converged = true;
    return res;
  }
  res.iterations = iterations;
  res.relative_residual = std::sqrt(rr_final / bb_shared);
  res.converged = converged;
  return res;
}

}  // namespace mhslide
