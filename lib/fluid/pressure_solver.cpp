#include "fluid/pressure_solver.hpp"

#include <cmath>

namespace mhslide {

namespace {
// y = A x
void apply(const FivePointSystem& A, const std::vector<double>& x, std::vector<double>& y) {
  const long nx = A.nx, ny = A.ny;
#pragma omp parallel for num_threads(A.threads) schedule(static)
  for (long j = 0; j < ny; ++j)
    for (long i = 0; i < nx; ++i) {
      const long c = j * nx + i;
      double s = A.diag[c] * x[c];
      if (i > 0) s -= A.west[c] * x[c - 1];
      if (i + 1 < nx) s -= A.east[c] * x[c + 1];
      if (j > 0) s -= A.south[c] * x[c - nx];
      if (j + 1 < ny) s -= A.north[c] * x[c + nx];
      y[c] = s;
    }
}
}  // namespace

SolveResult solve_five_point_cg(const FivePointSystem& A, const std::vector<double>& b, std::vector<double>& x,
                                double tol, long max_iterations) {
  const long n = A.nx * A.ny;
  SolveResult res;
  x.assign(static_cast<std::size_t>(n), 0.0);
  std::vector<double>&r = A.r, &z = A.z, &p = A.p, &q = A.q;
  r = b;
  z.resize(n);
  p.resize(n);
  q.resize(n);
  double bb = 0, rz = 0;
#pragma omp parallel for num_threads(A.threads) schedule(static) reduction(+ : bb, rz)
  for (long c = 0; c < n; ++c) {
    z[c] = r[c] / A.diag[c];
    p[c] = z[c];
    bb += b[c] * b[c];
    rz += r[c] * z[c];
  }
  if (bb == 0) { res.converged = true; return res; }
  const double stop = tol * tol * bb;
  double rr = bb;
  for (long it = 0; it < max_iterations; ++it) {
    apply(A, p, q);
    double pq = 0;
#pragma omp parallel for num_threads(A.threads) schedule(static) reduction(+ : pq)
    for (long c = 0; c < n; ++c) pq += p[c] * q[c];
    const double alpha = rz / pq;
    double rz_new = 0;
    rr = 0;
#pragma omp parallel for num_threads(A.threads) schedule(static) reduction(+ : rz_new, rr)
    for (long c = 0; c < n; ++c) {
      x[c] += alpha * p[c];
      r[c] -= alpha * q[c];
      z[c] = r[c] / A.diag[c];
      rz_new += r[c] * z[c];
      rr += r[c] * r[c];
    }
    res.iterations = it + 1;
    if (rr <= stop) break;
    const double beta = rz_new / rz;
    rz = rz_new;
#pragma omp parallel for num_threads(A.threads) schedule(static)
    for (long c = 0; c < n; ++c) p[c] = z[c] + beta * p[c];
  }
  res.relative_residual = std::sqrt(rr / bb);
  res.converged = rr <= stop;
  return res;
}

}  // namespace mhslide
