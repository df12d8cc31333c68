#pragma once
// Math the equations of state need beyond the kernels' primitives (impsph/simd_math.hpp), for
// plain scalars and xsimd batches alike.
#include <cmath>

#include <xsimd/xsimd.hpp>

namespace impsph {

// exp(x) - 1 without cancellation near 0.
inline float expm1_of(float x) { return std::expm1(x); }
inline double expm1_of(double x) { return std::expm1(x); }
template <class T, class A>
xsimd::batch<T, A> expm1_of(const xsimd::batch<T, A>& x) {
  return xsimd::expm1(x);
}

}  // namespace impsph
