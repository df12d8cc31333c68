#pragma once
// The acoustic Schur-complement preconditioner of the IMP's fixed-point equations
// (docs/solver.md, docs/schur.md).
//
// Linearised at the step's start (densities rho, volumes V = m / rho, c^2 = dp/drho, positions
// held), the map (a, d) -> (a*, d*) has the Jacobian J = [[0, -theta rho^-1 G c^2], [-theta rho D, 0]],
// theta = dt/2, G and D the gradient and divergence of the skew-adjoint pair, assembled from the
// same pairs and kernel the sweep uses. apply() approximates (I - J)^-1 r by eliminating the
// velocity part:
//   K y = diag(V/rho) r_d + theta G^T (V r_u),   dd = y / c^2,   da = r_u - theta rho^-1 G y,
//   K = diag(V / (rho c^2)) + theta^2 G^T diag(V/rho) G,
// the Schur complement I - theta^2 rho D rho^-1 G c^2 in its symmetric positive form (V D = -G^T V).
//
// K y = b is solved approximately by one symmetric two-level cycle:
// - smoothing: damped block Jacobi over lines of particles along each axis in turn, each line's
//   block of K factorised exactly (banded Cholesky). Lines, because the wide SPH gradient
//   annihilates (-1)^i f(j) for any f on a lattice: K has O(N) near-null modes that are rough
//   across the lines, which no polynomial smoother tells from the smooth ones and no small
//   coarse space holds (docs/schur.md has the measurements);
// - coarse grid: aggregates of 4^Dim particle spacings, piecewise constant, K_c = P^T K P
//   factorised exactly (sparse Cholesky).
// Every sum runs in a fixed order: results do not depend on the thread count.
#include <array>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <utility>
#include <vector>

#include "preconditioners/preconditioner.hpp"

namespace impsph {

template <class Real, int Dim>
class AcousticSchur final : public StepPreconditioner<Real, Dim> {
 public:
  AcousticSchur();
  ~AcousticSchur();
  AcousticSchur(const AcousticSchur&) = delete;
  AcousticSchur& operator=(const AcousticSchur&) = delete;

  // The kernel's grad_factor(r2): F with grad_i W_ij = F (r_i - r_j). Throws std::domain_error
  // when a factorisation fails (a c^2 or density that is not positive, or a singular block).
  void setup(const SchurState<Real, Dim>& s, NeighbourPairs<Dim>& pairs, const SphKernel<Real, Dim>& kernel) override {
    const auto t0 = std::chrono::steady_clock::now();
    assemble(s, pairs, kernel);
    seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  void setup(const SchurState<Real, Dim>& s, NeighbourPairs<Dim>&& pairs, const SphKernel<Real, Dim>& kernel) {
    setup(s, pairs, kernel);
  }

  void apply(const std::array<const Real*, Dim>& r_u, const Real* r_d, const std::array<Real*, Dim>& out_u,
             Real* out_d) override;

  std::size_t coarse_size() const;
  long setups() const override { return setups_; }
  long applies() const override { return applies_; }
  double seconds() const override { return seconds_; }
  // Of that, in assembling G (the kernel factors and the entries, from the pairs): for the
  // benchmarks' cost of the assembly in sweeps.
  double assembly_seconds() const { return assembly_seconds_; }
  // Lines and the coarse grid over one process's particles only.
  bool distributed() const override { return false; }

  // y = K x (for tests and benchmarks).
  void apply_schur(const double* x, double* y);
  // y ~ K^-1 b by the two-level cycle.
  void cycle(const double* b, double* y);

 private:
  void assemble(const SchurState<Real, Dim>& s, NeighbourPairs<Dim>& pairs, const SphKernel<Real, Dim>& kernel);

  struct Impl;
  std::unique_ptr<Impl> impl_;
  long setups_ = 0, applies_ = 0;
  double seconds_ = 0, assembly_seconds_ = 0;
};

}  // namespace impsph
