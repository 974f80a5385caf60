#pragma once
// Matrix-free preconditioned conjugate gradient for the fluid's pressure-Helmholtz equation on a
// five-point stencil (PHYSICS.md section 5, step 4): (A q)_c = d_c q_c - sum_nb a_nb q_nb, with
// a_nb = 0 across the domain boundary. Jacobi-preconditioned; loops threaded with OpenMP. The
// system is symmetric positive definite (a_cw of cell c equals a_ce of its west neighbour).
#include <vector>

namespace mhslide {

struct FivePointSystem {
  long nx = 0, ny = 0;
  int threads = 1;  // OpenMP threads of the solver's loops
  std::vector<double> diag, west, east, south, north;  // per cell, y-major
  mutable std::vector<double> r, z, p, q;              // the solver's work arrays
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

// Solves A x = b from x = 0 to |r| <= tol |b|.
SolveResult solve_five_point_cg(const FivePointSystem& A, const std::vector<double>& b, std::vector<double>& x,
                                double tol, long max_iterations);

}  // namespace mhslide
