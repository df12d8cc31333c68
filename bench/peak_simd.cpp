// The peak-FMA loop, compiled once per SIMD arch by impsph_add_simd_sources() (bench/CMakeLists.txt).
#include <xsimd/xsimd.hpp>

#include "impsph/simd_math.hpp"

namespace impsph::bench {

// n rounds of 12 independent fused multiply-adds on batches of Real (12 chains cover the FMA
// latency of two pipes); returns a value that depends on every result so nothing is elided.
template <class Arch, class Real>
double peak_fma(long n) {
  using B = xsimd::batch<Real, Arch>;
  constexpr int chains = 12;
  B acc[chains];
  for (int k = 0; k < chains; ++k) acc[k] = B(Real(1) + Real(k) * Real(1e-3));
  const B b(Real(0.9999)), c(Real(1e-4));
  for (long i = 0; i < n; ++i) {
#pragma GCC unroll 12
    for (int k = 0; k < chains; ++k) acc[k] = mul_add(acc[k], b, c);
  }
  B s = acc[0];
  for (int k = 1; k < chains; ++k) s = s + acc[k];
  return double(xsimd::hadd(s));
}

template double peak_fma<IMPSPH_SIMD_ARCH, float>(long);
template double peak_fma<IMPSPH_SIMD_ARCH, double>(long);

}  // namespace impsph::bench
