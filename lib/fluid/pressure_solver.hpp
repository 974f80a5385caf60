#pragma once
// Matrix-free preconditioned conjugate gradient for the fluid's pressure-Helmholtz equation on a
// five-point stencil (docs/physics.md section 5, step 4): (A q)_c = d_c q_c - sum_nb a_nb q_nb, with
// a_nb = 0 across the domain boundary. The system is symmetric positive definite (a_w of cell c
// equals a_e of its west neighbour, a_s of c a_n of its south neighbour): the solver reads diag,
// east and north only. Preconditioned by the first-order Neumann series of the Jacobi splitting
// (default) or by the diagonal; loops threaded with OpenMP (fluid/pressure_solver.cpp).
#include <vector>

namespace mhslide {

enum class Preconditioner {
  neumann,  // M^-1 = D^-1 + D^-1 N D^-1 (A = D - N): about half the iterations of Jacobi
  jacobi    // M^-1 = D^-1
};

struct FivePointSystem {
  long nx = 0, ny = 0;
  int threads = 1;  // OpenMP threads of the solver's loops
  Preconditioner preconditioner = Preconditioner::neumann;
  std::vector<double> diag, west, east, south, north;  // per cell, y-major (west, south: not read)
  mutable std::vector<double> r, r2, z, p, p2, q, inv_diag;  // the solver's work arrays
  void resize(long nx_, long ny_) {
    nx = nx_; ny = ny_;
    const std::size_t n = static_cast<std::size_t>(nx * ny);
    diag.assign(n, 0.0); west.assign(n, 0.0); east.assign(n, 0.0); south.assign(n, 0.0); north.assign(n, 0.0);
  }
};

struct SolveResult {
  long iterations = 0;
  double relative_residual = 0;
  bool converged = false;
};

// Solves A x = b from x = 0 to |r| <= tol |b| (r = b - A x, whatever the preconditioner). The
// result does not depend on the thread count.
SolveResult solve_five_point_cg(const FivePointSystem& A, const std::vector<double>& b, std::vector<double>& x,
                                double tol, long max_iterations);

}  // namespace mhslide
