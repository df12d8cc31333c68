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

namespace {
std::vector<std::string> names_of(const std::vector<SolverEntry>& entries) {
  std::vector<std::string> n;
  for (const auto& e : entries) n.push_back(e.name);
  return n;
}
}  // namespace

std::vector<std::string> solver_names() { return names_of(solvers()); }

const std::vector<SolverEntry>& preconditioners() {
  static const std::vector<SolverEntry> list = {
      {"none", "the fixed-point map as it is"},
      {"schur", "the acoustic Schur complement, by one line-smoothed two-level cycle (preconditioners/)"},
  };
  return list;
}

std::vector<std::string> preconditioner_names() { return names_of(preconditioners()); }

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
