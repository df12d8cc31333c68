#pragma once
// Which SIMD arch the library dispatches to now (simd_arch() in operators.hpp names it, and
// set_simd_arch() changes it), and how code compiled once per arch (a file added with
// impsph_add_simd_sources()) is picked at run time: with_simd_arch(f) calls f with that arch's
// xsimd tag.
#include <stdexcept>

#include <xsimd/xsimd.hpp>

// The archs, best first, one line each: M(id, name, xsimd type, whether the CPU runs it (a test
// of xsimd::available_architectures(), `cpu`), ...). This is the one list: SimdArchId, the
// dispatch, the names (IMPSPH_SIMD, set_simd_arch) and the sweeps' declarations are made from
// it, and cmake/impsphSimd.cmake reads the ids and types from these lines to compile each
// impsph_add_simd_sources() file once per arch (with its flags_<id>).
#define IMPSPH_X86_SIMD_ARCHS(M, ...)                                                                   \
  M(avx512, "avx512", xsimd::avx512bw, cpu.avx512f && cpu.avx512cd && cpu.avx512dq && cpu.avx512bw, __VA_ARGS__) \
  M(avx2, "avx2+fma", xsimd::fma3<xsimd::avx2>, cpu.fma3_avx2, __VA_ARGS__)                               \
  M(sse2, "sse2", xsimd::sse2, cpu.sse2, __VA_ARGS__)
#define IMPSPH_OTHER_SIMD_ARCHS(M, ...) \
  M(generic, xsimd::default_arch::name(), xsimd::default_arch, true, __VA_ARGS__)

#if defined(__x86_64__) || defined(_M_X64)
#define IMPSPH_EACH_SIMD_ARCH IMPSPH_X86_SIMD_ARCHS
#else
#define IMPSPH_EACH_SIMD_ARCH IMPSPH_OTHER_SIMD_ARCHS
#endif

namespace impsph {

#define IMPSPH_SIMD_ARCH_ID_(ID, ...) ID,
enum class SimdArchId { IMPSPH_EACH_SIMD_ARCH(IMPSPH_SIMD_ARCH_ID_, _) };
#undef IMPSPH_SIMD_ARCH_ID_
SimdArchId simd_arch_id();

template <class F>
decltype(auto) with_simd_arch(F&& f) {
  switch (simd_arch_id()) {
#define IMPSPH_SIMD_ARCH_CASE_(ID, NAME, TYPE, ...) \
  case SimdArchId::ID: return f(TYPE{});
    IMPSPH_EACH_SIMD_ARCH(IMPSPH_SIMD_ARCH_CASE_, _)
#undef IMPSPH_SIMD_ARCH_CASE_
  }
  throw std::logic_error("with_simd_arch: no such arch");
}

}  // namespace impsph
