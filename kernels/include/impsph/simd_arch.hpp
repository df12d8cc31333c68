#pragma once
// Which SIMD arch the library dispatches to now (simd_arch() in operators.hpp names it, and
// set_simd_arch() changes it), and how code compiled once per arch (a file added with
// impsph_add_simd_sources()) is picked at run time: with_simd_arch(f) calls f with that arch's
// xsimd tag.
#include <xsimd/xsimd.hpp>

namespace impsph {

enum class SimdArchId { avx512, avx2, sse2, generic };
SimdArchId simd_arch_id();

template <class F>
decltype(auto) with_simd_arch(F&& f) {
  switch (simd_arch_id()) {
#if defined(__x86_64__) || defined(_M_X64)
    case SimdArchId::avx512: return f(xsimd::avx512bw{});
    case SimdArchId::avx2: return f(xsimd::fma3<xsimd::avx2>{});
    default: return f(xsimd::sse2{});
#else
    default: return f(xsimd::default_arch{});
#endif
  }
}

}  // namespace impsph
