#include <stdexcept>

#include "solvers/fixed_point.hpp"

namespace impsph {

template <class Real>
std::unique_ptr<FixedPointSolver<Real>> make_relaxation(const SolverSettings&);
template <class Real>
std::unique_ptr<FixedPointSolver<Real>> make_anderson(const SolverSettings&, FieldStore<Real>&, int);
template <class Real>
std::unique_ptr<FixedPointSolver<Real>> make_newton(const SolverSettings&, FieldStore<Real>&, int);

const std::vector<SolverEntry>& solvers() {
  static const std::vector<SolverEntry> list = {
      {"relax", "relaxation z <- f z + (1 - f) G(z) (--relax, --alpha, --mindec, --inc)"},
      {"anderson", "Anderson acceleration, type II (--anderson-depth, --anderson-damping)"},
      {"newton", "Jacobian-free Newton-Krylov, GMRES with Eisenstat-Walker forcing (--krylov-dim)"},
  };
  return list;
}

std::vector<std::string> solver_names() {
  std::vector<std::string> n;
  for (const auto& s : solvers()) n.push_back(s.name);
  return n;
}

template <class Real>
std::unique_ptr<FixedPointSolver<Real>> make_solver(const SolverSettings& s, FieldStore<Real>& store, int components) {
  if (s.solver == "relax") return make_relaxation<Real>(s);
  if (s.solver == "anderson") return make_anderson<Real>(s, store, components);
  if (s.solver == "newton") return make_newton<Real>(s, store, components);
  throw std::invalid_argument("unknown fixed-point solver '" + s.solver + "'");
}

template std::unique_ptr<FixedPointSolver<float>> make_solver(const SolverSettings&, FieldStore<float>&, int);
template std::unique_ptr<FixedPointSolver<double>> make_solver(const SolverSettings&, FieldStore<double>&, int);

}  // namespace impsph
