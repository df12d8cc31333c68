#include <stdexcept>

#include "options/options.hpp"
#include "integrators/integrator.hpp"
#include "model/midpoint.hpp"

namespace impsph {

// The schemes, one line each: X(name (--scheme), implicit (takes the fixed-point options),
// factory (IMPSPH_SCHEME or IMPSPH_SCHEME_FACTORY in the scheme's file), description). The list, the choices of
// --scheme and make_integrator are made from it.
#define IMPSPH_EACH_SCHEME(X)                                                                                    \
  X(GeometricMidpoint::scheme, true, make_imp_geometric,                                                        \
    "the new IMP: geometric mid-point density, energy-consistent pressure")                                     \
  X(ArithmeticMidpoint::scheme, true, make_imp_arithmetic, "the old IMP: arithmetic mid-point density, p(rho_mid)") \
  X("symplectic", false, make_symplectic, "DualSPHysics position-Verlet predictor-corrector, 2 sweeps a step")  \
  X("heun", false, make_heun, "improved Euler, 2 sweeps a step")                                                \
  X("rk4", false, make_rk4, "classical Runge-Kutta, 4 sweeps a step")

#define IMPSPH_SCHEME_DECLARE_(NAME, IMPLICIT, MAKE, DESCRIPTION) \
  template <class Real, int Dim>                                  \
  std::unique_ptr<Integrator<Real, Dim>> MAKE(const IntegratorSpec&, Particles<Real, Dim>&);
IMPSPH_EACH_SCHEME(IMPSPH_SCHEME_DECLARE_)
#undef IMPSPH_SCHEME_DECLARE_

const std::vector<SchemeEntry>& schemes() {
#define IMPSPH_SCHEME_ENTRY_(NAME, IMPLICIT, MAKE, DESCRIPTION) {NAME, IMPLICIT, DESCRIPTION},
  static const std::vector<SchemeEntry> list = {IMPSPH_EACH_SCHEME(IMPSPH_SCHEME_ENTRY_)};
#undef IMPSPH_SCHEME_ENTRY_
  return list;
}

std::vector<std::string> scheme_names() { return options::names_of(schemes()); }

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
#define IMPSPH_SCHEME_MAKE_(NAME, IMPLICIT, MAKE, DESCRIPTION) \
  if (name == NAME) return MAKE<Real, Dim>(spec, P);
  IMPSPH_EACH_SCHEME(IMPSPH_SCHEME_MAKE_)
#undef IMPSPH_SCHEME_MAKE_
  throw std::invalid_argument("unknown scheme '" + name + "'");
}

template std::unique_ptr<Integrator<float, 2>> make_integrator(const IntegratorSpec&, Particles<float, 2>&);
template std::unique_ptr<Integrator<float, 3>> make_integrator(const IntegratorSpec&, Particles<float, 3>&);
template std::unique_ptr<Integrator<double, 2>> make_integrator(const IntegratorSpec&, Particles<double, 2>&);
template std::unique_ptr<Integrator<double, 3>> make_integrator(const IntegratorSpec&, Particles<double, 3>&);

}  // namespace impsph
