#pragma once
// Fixed-point solvers for z = G(z), where z is K flat arrays of n values (the IMP: the mid-point
// rates a_0..a_Dim-1 and d of every particle). A solver sees only the arrays:
//
//   start(problem)             a new step: the norm's weights and the map's domain
//   update(z, G(z), residual)  overwrites z with the next iterate (and may evaluate G itself)
//   finish_unconverged(z)      the iterate a step that ran out of iterations ends on
//
// The caller evaluates G. Solvers keep their history in fields of a FieldStore (the particles),
// so a re-sort in mid-step reorders it with everything else. They are compiled in their own .cpp
// files; solvers/registry.cpp lists them by name (--solver).
#include <cstddef>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "solvers/settings.hpp"
#include "particles/particles.hpp"

namespace impsph {

// K arrays of n values: an iterate or a value of the map.
template <class Real>
struct Block {
  std::vector<Real*> c;
  std::size_t n = 0;
};

template <class Real>
struct FixedPointProblem {
  // Per component: the weight that makes the components comparable (the IMP: dt/c0 for the
  // velocity rates, dt/rho0 for the density rate), so that |w z| is the acoustic energy norm.
  std::vector<double> weights;
  // How many entries of an iterate lie outside the map's domain (0: G can be evaluated there).
  std::function<long long(const Block<Real>&)> outside;
  // Evaluates the map at the present contents of z (the block update() was given) into g: one
  // sweep. For solvers that need more than the caller's one evaluation per iteration (Newton).
  std::function<void()> evaluate;
  // The weighted 2-norm of G(z) - z below which the caller will stop (0: unknown), so that a
  // solver does not solve its inner problems more tightly than that.
  double target_norm = 0;
  // out = P^-1 r, an approximate inverse of I - G'(z) on the unknowns' (unweighted) arrays
  // (empty: none). Solvers apply it where they would otherwise use the bare residual: Newton
  // as GMRES's right preconditioner, Anderson on the map z + P^-1 (G(z) - z).
  std::function<void(const Block<Real>& r, const Block<Real>& out)> precondition;
};

struct SolverCounts {
  long restarts = 0;    // history cleared after residual growth or stagnation
  long dropped = 0;     // history columns dropped for conditioning
  long backtracks = 0;  // halvings to stay in the map's domain
  long krylov = 0;      // Krylov (GMRES) iterations
};

template <class Real>
class FixedPointSolver {
 public:
  virtual ~FixedPointSolver() = default;
  virtual void start(const FixedPointProblem<Real>& problem) = 0;
  // z: the current iterate, g = G(z); iteration counts from 0 within the step; residual is the
  // caller's measure of G(z) - z (the 95th percentile of the per-particle residual). Returns true
  // when it has left g = G(z) for the new z (it evaluated the map there itself).
  virtual bool update(const Block<Real>& z, const Block<Real>& g, int iteration, double residual) = 0;
  virtual void finish_unconverged(const Block<Real>&) {}
  // The relaxation factor in use (0 for solvers that do not relax).
  virtual double relax_factor() const { return 0; }
  virtual SolverCounts counts() const { return {}; }
};

struct SolverEntry {
  const char* name;
  const char* description;
};
const std::vector<SolverEntry>& solvers();

// A solver for K components of store.size() values; it registers its history in store.
template <class Real>
std::unique_ptr<FixedPointSolver<Real>> make_solver(const SolverSettings& s, FieldStore<Real>& store, int components);

}  // namespace impsph
