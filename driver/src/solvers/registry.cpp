#include <stdexcept>

#include "options/options.hpp"
#include "solvers/fixed_point.hpp"

namespace impsph {

// The solvers, one line each: X(name (--solver), factory, description). The factory is
// make_NAME<Real>(settings, store, components) in the solver's file, instantiated there for float
// and double; the list, the choices of --solver and make_solver are made from this line.
#define IMPSPH_EACH_SOLVER(X)                                                                         \
  X("relax", make_relaxation, "relaxation z <- f z + (1 - f) G(z) (--relax, --alpha, --mindec, --inc)") \
  X("anderson", make_anderson, "Anderson acceleration, type II (--anderson-depth, --anderson-damping)")  \
  X("newton", make_newton, "Jacobian-free Newton-Krylov, GMRES with Eisenstat-Walker forcing (--krylov-dim)")

#define IMPSPH_SOLVER_DECLARE_(NAME, MAKE, DESCRIPTION) \
  template <class Real>                                  \
  std::unique_ptr<FixedPointSolver<Real>> MAKE(const SolverSettings&, FieldStore<Real>&, int);
IMPSPH_EACH_SOLVER(IMPSPH_SOLVER_DECLARE_)
#undef IMPSPH_SOLVER_DECLARE_

const std::vector<SolverEntry>& solvers() {
#define IMPSPH_SOLVER_ENTRY_(NAME, MAKE, DESCRIPTION) {NAME, DESCRIPTION},
  static const std::vector<SolverEntry> list = {IMPSPH_EACH_SOLVER(IMPSPH_SOLVER_ENTRY_)};
#undef IMPSPH_SOLVER_ENTRY_
  return list;
}

std::vector<std::string> solver_names() { return options::names_of(solvers()); }

template <class Real>
std::unique_ptr<FixedPointSolver<Real>> make_solver(const SolverSettings& s, FieldStore<Real>& store, int components) {
#define IMPSPH_SOLVER_MAKE_(NAME, MAKE, DESCRIPTION) \
  if (s.solver == NAME) return MAKE<Real>(s, store, components);
  IMPSPH_EACH_SOLVER(IMPSPH_SOLVER_MAKE_)
#undef IMPSPH_SOLVER_MAKE_
  throw std::invalid_argument("unknown fixed-point solver '" + s.solver + "'");
}

template std::unique_ptr<FixedPointSolver<float>> make_solver(const SolverSettings&, FieldStore<float>&, int);
template std::unique_ptr<FixedPointSolver<double>> make_solver(const SolverSettings&, FieldStore<double>&, int);

}  // namespace impsph
