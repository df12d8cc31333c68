#pragma once
// The few math primitives the pair physics uses, for plain scalars and xsimd batches alike, so
// one evaluator body serves the scalar reference path and every SIMD architecture.
#include <cmath>
#include <type_traits>

#include <xsimd/xsimd.hpp>

namespace impsph {

inline float sqrt_of(float x) { return std::sqrt(x); }
inline double sqrt_of(double x) { return std::sqrt(x); }
template <class T, class A>
xsimd::batch<T, A> sqrt_of(const xsimd::batch<T, A>& x) {
  return xsimd::sqrt(x);
}

// a * b + c. Scalars stay a multiply and an add (std::fma is a slow library call on targets
// without FMA); batches use the hardware fused form where the arch has it.
inline float mul_add(float a, float b, float c) { return a * b + c; }
inline double mul_add(double a, double b, double c) { return a * b + c; }
template <class T, class A>
xsimd::batch<T, A> mul_add(const xsimd::batch<T, A>& a, const xsimd::batch<T, A>& b,
                           const xsimd::batch<T, A>& c) {
#if XSIMD_WITH_AVX512F
  // xsimd 8.1 has no AVX-512 fma kernel: its generic fallback is a multiply and an add.
  if constexpr (std::is_base_of<xsimd::avx512f, A>::value) {
    if constexpr (std::is_same<T, float>::value) return _mm512_fmadd_ps(a, b, c);
    if constexpr (std::is_same<T, double>::value) return _mm512_fmadd_pd(a, b, c);
  }
#endif
  return xsimd::fma(a, b, c);
}

// c - a * b, fused on batches like mul_add; scalars stay a multiply and a subtraction.
inline float nmul_add(float a, float b, float c) { return c - a * b; }
inline double nmul_add(double a, double b, double c) { return c - a * b; }
template <class T, class A>
xsimd::batch<T, A> nmul_add(const xsimd::batch<T, A>& a, const xsimd::batch<T, A>& b,
                            const xsimd::batch<T, A>& c) {
#if XSIMD_WITH_AVX512F
  if constexpr (std::is_base_of<xsimd::avx512f, A>::value) {
    if constexpr (std::is_same<T, float>::value) return _mm512_fnmadd_ps(a, b, c);
    if constexpr (std::is_same<T, double>::value) return _mm512_fnmadd_pd(a, b, c);
  }
#endif
  return xsimd::fnma(a, b, c);
}

inline float lane_sum(float x) { return x; }
inline double lane_sum(double x) { return x; }
template <class T, class A>
T lane_sum(const xsimd::batch<T, A>& x) {
  return xsimd::hadd(x);
}

inline float abs_of(float x) { return std::fabs(x); }
inline double abs_of(double x) { return std::fabs(x); }
template <class T, class A>
xsimd::batch<T, A> abs_of(const xsimd::batch<T, A>& x) {
  return xsimd::abs(x);
}

inline float log1p_of(float x) { return std::log1p(x); }
inline double log1p_of(double x) { return std::log1p(x); }
template <class T, class A>
xsimd::batch<T, A> log1p_of(const xsimd::batch<T, A>& x) {
  return xsimd::log1p(x);
}

inline float expm1_of(float x) { return std::expm1(x); }
inline double expm1_of(double x) { return std::expm1(x); }
template <class T, class A>
xsimd::batch<T, A> expm1_of(const xsimd::batch<T, A>& x) {
  return xsimd::expm1(x);
}

inline bool finite_of(float x) { return std::isfinite(x); }
inline bool finite_of(double x) { return std::isfinite(x); }
template <class T, class A>
xsimd::batch_bool<T, A> finite_of(const xsimd::batch<T, A>& x) {
  return xsimd::isfinite(x);
}

// cond ? a : b, lane by lane for batches.
template <class T>
T select_of(bool cond, const T& a, const T& b) {
  return cond ? a : b;
}
template <class T, class A>
xsimd::batch<T, A> select_of(const xsimd::batch_bool<T, A>& cond, const xsimd::batch<T, A>& a,
                             const xsimd::batch<T, A>& b) {
  return xsimd::select(cond, a, b);
}

inline bool all_of(bool b) { return b; }
template <class T, class A>
bool all_of(const xsimd::batch_bool<T, A>& b) {
  return xsimd::all(b);
}

inline bool any_of(bool b) { return b; }
template <class T, class A>
bool any_of(const xsimd::batch_bool<T, A>& b) {
  return xsimd::any(b);
}

}  // namespace impsph
