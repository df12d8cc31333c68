#pragma once
// The IMP's passes around each sweep: before it the mid state of the guess, after it the mid
// state's rates, the residuals and the power sums. Compiled once per SIMD arch like the kernels'
// sweeps (imp_passes.cpp through impsph_add_simd_sources) and picked at run time by the arch the
// sweeps use. Every arch gives the same values bit for bit: the same operations in the same
// order, nothing fused, and the sums added in index order.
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

// The mid state of the guess (a, d): u_mid = u + dt/2 a, rho_n+1 = rho + dt d, the rule's
// rho_mid and p_mid, V = m / rho_mid and, unless x_mid[0] is null, r_mid = r + dt/2 u_mid.
template <class Real, int Dim>
struct MidFields {
  std::array<const Real*, Dim> x, u, a;
  const Real *rho, *m, *d;
  std::array<Real*, Dim> x_mid, u_mid;
  Real *rho_mid, *p_mid, *vol;
};

template <class Real, int Dim, class Eos, class Rule>
struct MidStatePass {
  // Particles [0, n); returns how many batches hold a particle whose mid state does not exist.
  long long (*mid_state)(const MidFields<Real, Dim>& f, const Eos& eos, Real dt, std::size_t n);
};

// One arch's tables (imp_passes.cpp, compiled for that arch).
template <class Real, int Dim, class Arch>
const Passes<Real, Dim>& passes_for(Arch);

template <class Real, int Dim, class Eos, class Rule, class Arch>
const MidStatePass<Real, Dim, Eos, Rule>& mid_state_for(Arch);

// The passes for the arch the sweeps dispatch to now.
template <class Real, int Dim>
const Passes<Real, Dim>& passes() {
  return with_simd_arch([](auto arch) -> const Passes<Real, Dim>& { return passes_for<Real, Dim>(arch); });
}

template <class Real, int Dim, class Eos, class Rule>
const MidStatePass<Real, Dim, Eos, Rule>& mid_state_pass() {
  return with_simd_arch([](auto arch) -> const MidStatePass<Real, Dim, Eos, Rule>& {
    return mid_state_for<Real, Dim, Eos, Rule>(arch);
  });
}

}  // namespace impsph::imp_passes
