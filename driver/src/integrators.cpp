// The integrator factory, compiled once per precision and dimension.
#include <stdexcept>

#include "explicit.hpp"
#include "imp.hpp"
#include "integrator.hpp"

namespace impsph {

template <class Real, int Dim>
std::unique_ptr<Integrator<Real, Dim>> make_integrator(State<Real, Dim>& s, const LinearEos<Real>& eos,
                                                       const IntegratorSettings& g) {
  switch (g.scheme) {
    case Scheme::imp_geometric: return std::make_unique<ImpIntegrator<Real, Dim, GeometricMidpoint>>(s, eos, g);
    case Scheme::imp_arithmetic: return std::make_unique<ImpIntegrator<Real, Dim, ArithmeticMidpoint>>(s, eos, g);
    case Scheme::symplectic: return std::make_unique<SymplecticIntegrator<Real, Dim>>(s, eos, g);
    case Scheme::heun: return std::make_unique<HeunIntegrator<Real, Dim>>(s, eos, g);
    case Scheme::rk4: return std::make_unique<Rk4Integrator<Real, Dim>>(s, eos, g);
  }
  throw std::logic_error("unknown scheme");
}

template std::unique_ptr<Integrator<float, 2>> make_integrator(State<float, 2>&, const LinearEos<float>&,
                                                               const IntegratorSettings&);
template std::unique_ptr<Integrator<float, 3>> make_integrator(State<float, 3>&, const LinearEos<float>&,
                                                               const IntegratorSettings&);
template std::unique_ptr<Integrator<double, 2>> make_integrator(State<double, 2>&, const LinearEos<double>&,
                                                                const IntegratorSettings&);
template std::unique_ptr<Integrator<double, 3>> make_integrator(State<double, 3>&, const LinearEos<double>&,
                                                                const IntegratorSettings&);

IntegratorSettings integrator_settings(const RunConfig& c, double h, double energy_scale) {
  IntegratorSettings g;
  g.scheme = c.scheme;
  g.positions = c.positions;
  g.solver = c.solver;
  g.relax = c.relax;
  g.alpha = c.alpha;
  g.mindec = c.mindec;
  g.inc = c.inc;
  g.tol = c.tol;
  g.tol_max = c.effective_tol_max();
  g.tol_power = c.tol_power;
  g.max_iters = c.max_iters;
  g.anderson_depth = c.anderson_depth;
  g.anderson_damping = c.anderson_damping;
  g.energy_scale = energy_scale;
  g.h = h;
  g.skin = c.skin;
  g.cells_per_radius = c.cells_per_radius;
  g.rebuild = c.rebuild;
  return g;
}

}  // namespace impsph
