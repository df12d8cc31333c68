#pragma once
// The equations of state, picked by name (--eos). Each is a struct template over Real in eos/
// with a name, a constructor from EosParams, and, written for a Real or an xsimd batch T:
//   T pressure(T rho)
//   double density(double p)                               the inverse of pressure (NaN if none)
//   double specific_energy(double rho)                     e_c = int p / rho^2, zero at rho0
//   double sound_speed2(double rho)                        dp/drho
//   T energy_consistent_pressure(T rho_a, T rho_b)         rho_a rho_b (e_c(b) - e_c(a)) / (b - a)
// The last is removable-singular at rho_a = rho_b and must be evaluated without cancellation.
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "model/settings.hpp"

#include "model/eos/linear.hpp"
#include "model/eos/tait.hpp"

namespace impsph {

template <template <class> class... E>
struct EosList {};
template <template <class> class... A, template <class> class... B>
constexpr EosList<A..., B...> operator+(EosList<A...>, EosList<B...>) {
  return {};
}

// The registry: one entry per EOS (its header above). Everything else is made from it: the list
// below (--eos, with_eos) and the explicit instantiations of the IMP's passes (imp_passes.cpp).
#define IMPSPH_EACH_EOS(X) X(LinearEos) X(TaitEos)

#define IMPSPH_EOS_LIST_ITEM_(E) EosList<E>{} +
using Equations = decltype(IMPSPH_EACH_EOS(IMPSPH_EOS_LIST_ITEM_) EosList<>{});
#undef IMPSPH_EOS_LIST_ITEM_

template <template <class> class... E>
std::vector<std::string> eos_names(EosList<E...>) {
  return {E<double>::name...};
}


// Calls f(Eos<Real>(params)) for the EOS called name.
template <class Real, class F, template <class> class First, template <class> class... Rest>
decltype(auto) with_eos(EosList<First, Rest...>, const std::string& name, const EosParams& params, F&& f) {
  if (name == First<Real>::name) return f(First<Real>(params));
  if constexpr (sizeof...(Rest) > 0) {
    return with_eos<Real>(EosList<Rest...>{}, name, params, std::forward<F>(f));
  } else {
    throw std::invalid_argument("unknown equation of state '" + name + "'");
  }
}

template <class Real, class F>
decltype(auto) with_eos(const std::string& name, const EosParams& params, F&& f) {
  return with_eos<Real>(Equations{}, name, params, std::forward<F>(f));
}

}  // namespace impsph
