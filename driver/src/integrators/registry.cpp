#include <stdexcept>

#include "integrators/integrator.hpp"

namespace impsph {

template <class Real, int Dim>
std::unique_ptr<Integrator<Real, Dim>> make_imp(const std::string&, const IntegratorSpec&, Particles<Real, Dim>&);
template <class Real, int Dim>
std::unique_ptr<Integrator<Real, Dim>> make_explicit(const std::string&, const IntegratorSpec&, Particles<Real, Dim>&);

const std::vector<SchemeEntry>& schemes() {
  static const std::vector<SchemeEntry> list = {
      {"imp-geometric", true, "the new IMP: geometric mid-point density, energy-consistent pressure"},
      {"imp-arithmetic", true, "the old IMP: arithmetic mid-point density, p(rho_mid)"},
      {"symplectic", false, "DualSPHysics position-Verlet predictor-corrector, 2 sweeps a step"},
      {"heun", false, "improved Euler, 2 sweeps a step"},
      {"rk4", false, "classical Runge-Kutta, 4 sweeps a step"},
  };
  return list;
}

std::vector<std::string> scheme_names() {
  std::vector<std::string> n;
  for (const auto& s : schemes()) n.push_back(s.name);
  return n;
}

bool is_implicit(const std::string& scheme) {
  for (const auto& s : schemes())
    if (scheme == s.name) return s.implicit;
  return false;
}

std::string implicit_scheme_names() {
  std::string n;
  for (const auto& s : schemes())
    if (s.implicit) n += (n.empty() ? "" : ", ") + std::string(s.name);
  return n;
}

template <class Real, int Dim>
std::unique_ptr<Integrator<Real, Dim>> make_integrator(const IntegratorSpec& spec, Particles<Real, Dim>& P) {
  const std::string& name = spec.integrator.scheme;
  for (const auto& s : schemes())
    if (name == s.name) return s.implicit ? make_imp(name, spec, P) : make_explicit(name, spec, P);
  throw std::invalid_argument("unknown scheme '" + name + "'");
}

template std::unique_ptr<Integrator<float, 2>> make_integrator(const IntegratorSpec&, Particles<float, 2>&);
template std::unique_ptr<Integrator<float, 3>> make_integrator(const IntegratorSpec&, Particles<float, 3>&);
template std::unique_ptr<Integrator<double, 2>> make_integrator(const IntegratorSpec&, Particles<double, 2>&);
template std::unique_ptr<Integrator<double, 3>> make_integrator(const IntegratorSpec&, Particles<double, 3>&);

}  // namespace impsph
