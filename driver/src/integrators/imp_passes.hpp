#pragma once
// The IMP's pass after each sweep (the mid state's rates, the residuals and the power sums),
// compiled once per SIMD arch like the kernels' sweeps (imp_passes.cpp through
// impsph_add_simd_sources) and picked at run time by the arch the sweeps use. Every arch gives the
// same values bit for bit: the same operations in the same order, nothing fused, and the sums
// added in index order.
#include <array>
#include <cstddef>

#include "impsph/simd_arch.hpp"

namespace impsph::imp_passes {

template <class Real, int Dim>
struct ResidualFields {
  std::array<const Real*, Dim> grad, a, u_mid;
  std::array<Real*, Dim> a_star;
  const Real *div, *rho_mid, *vol, *p_mid, *m, *d;
  Real *d_star, *resid;
};

template <class Real, int Dim>
struct Passes {
  // Particles [i0, i1) of one reduction chunk: a* and d* from the operators at the mid state, the
  // residual r_i = sqrt(|wa (a* - a)|^2 + (wd (d* - d))^2), and added to s[0..4) the sums of the
  // kinetic and compression powers, of the power residual's terms m (|u.(a* - a)| +
  // |p / rho^2 (d* - d)|), and of the non-finite residuals.
  void (*residual_terms)(const ResidualFields<Real, Dim>& f, double wa, double wd, std::size_t i0, std::size_t i1,
                         double* s);
};

// One arch's table (imp_passes.cpp, compiled for that arch).
template <class Real, int Dim, class Arch>
const Passes<Real, Dim>& passes_for(Arch);

// The passes for the arch the sweeps dispatch to now.
template <class Real, int Dim>
const Passes<Real, Dim>& passes() {
  return with_simd_arch([](auto arch) -> const Passes<Real, Dim>& { return passes_for<Real, Dim>(arch); });
}

}  // namespace impsph::imp_passes
