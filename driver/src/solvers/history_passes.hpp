#pragma once
// The loops of Anderson's passes over its history (the dot products also serve block_ops, for
// Newton-Krylov), compiled once per SIMD arch like the kernels' sweeps (history_passes.cpp
// through impsph_add_simd_sources) and picked at run time by the arch the sweeps use. They are
// memory-bound streams, and the portable build's SSE2 moved a quarter of what the memory
// delivers. Every arch computes the same values bit for bit: the same operations in the same
// order, nothing fused (-ffp-contract=off), and the dot products keep a fixed association
// (eight interleaved partial sums, combined pairwise).
#include <cstddef>

#include "impsph/simd_arch.hpp"

namespace impsph::history {

template <class Real>
struct Passes {
  // One component over [0, len): the weighted iterate z w, G w and f = (G - z) w into z_w, g and
  // f; with push, the new difference columns df = f - f_prev and de = (G - G_prev) - keep df,
  // G_prev read from g before it is overwritten.
  void (*differences)(const Real* z, const Real* g_in, const Real* f_prev, Real* g, Real* f, Real* z_w, Real* df,
                      Real* de, double w, double keep, bool push, std::size_t len);
  // out[r nc + q] = c[q] . v[r] in double over [0, n), for nc columns c and nv vectors v (four
  // columns a pass; with two vectors, each stream is read once for all its products).
  void (*dots)(const Real* const* c, int nc, const Real* const* v, int nv, std::size_t n, double* out);
  // out = (g - keep f - sum_j gamma_j e_j) / w over [i0, i1), e_j in order (whole arrays).
  void (*combination)(const Real* g, const Real* f, double keep, const Real* const* e, const double* gamma, int m,
                      double inv_w, Real* out, std::size_t i0, std::size_t i1);
};

// One arch's table (history_passes.cpp, compiled for that arch).
template <class Real, class Arch>
const Passes<Real>& passes_for(Arch);

// The passes for the arch the sweeps dispatch to now.
template <class Real>
const Passes<Real>& passes() {
  return with_simd_arch([](auto arch) -> const Passes<Real>& { return passes_for<Real>(arch); });
}

}  // namespace impsph::history
