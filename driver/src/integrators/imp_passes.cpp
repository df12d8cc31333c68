// The IMP's passes for one arch: compiled once per arch with its flags (impsph_add_simd_sources
// in driver/CMakeLists.txt), IMPSPH_SIMD_ARCH naming it. Plain loops over one chunk, axis by
// axis, which the compiler vectorises for that arch.
#include <cmath>
#include <cstddef>
#include <type_traits>

#include <xsimd/xsimd.hpp>

#include "impsph/reduce.hpp"
#include "integrators/imp_passes.hpp"
#include "model/eos.hpp"
#include "model/midpoint.hpp"
#include "model/rates.hpp"

namespace impsph::imp_passes {

template <class Arch, class Real, int Dim>
struct ArchPasses {
  static void residual_terms(const ResidualFields<Real, Dim>& f, double wa, double wd, std::size_t i0, std::size_t i1,
                             double* s) {
    const std::size_t len = i1 - i0;
    const Real *const div = f.div + i0, *const rho = f.rho_mid + i0, *const vol = f.vol + i0;
    const Real *const p = f.p_mid + i0, *const m = f.m + i0, *const d = f.d + i0;
    Real *const d_star = f.d_star + i0, *const resid = f.resid + i0;
    // grad p . u, the squared residual and u . (a* - a), each summed over the axes in axis order.
    double gu[reduction_chunk], r2[reduction_chunk], ua[reduction_chunk], t[4][reduction_chunk];
    for (std::size_t q = 0; q < len; ++q) gu[q] = r2[q] = ua[q] = 0.0;
    for (int k = 0; k < Dim; ++k) {
      const Real *const g = f.grad[k] + i0, *const a = f.a[k] + i0, *const u = f.u_mid[k] + i0;
      Real* const a_star = f.a_star[k] + i0;
      for (std::size_t q = 0; q < len; ++q) a_star[q] = rates::acceleration(g[q], rho[q]);
      for (std::size_t q = 0; q < len; ++q) {
        const double da = double(a_star[q]) - double(a[q]);
        gu[q] += double(g[q]) * double(u[q]);
        r2[q] += wa * wa * da * da;
        ua[q] += double(u[q]) * da;
      }
    }
    for (std::size_t q = 0; q < len; ++q) d_star[q] = rates::density_rate(div[q], rho[q]);
    for (std::size_t q = 0; q < len; ++q) {
      const double dd = double(d_star[q]) - double(d[q]);
      const Real r = Real(std::sqrt(r2[q] + wd * wd * dd * dd));
      resid[q] = r;
      const double rm = double(rho[q]);
      t[0][q] = rates::kinetic_power(gu[q], double(vol[q]));
      t[1][q] = rates::compression_power(double(div[q]), double(vol[q]), double(p[q]));
      t[2][q] = double(m[q]) * (std::fabs(ua[q]) + std::fabs(double(p[q]) / (rm * rm) * dd));
      t[3][q] = std::isfinite(r) ? 0.0 : 1.0;
    }
    for (std::size_t q = 0; q < len; ++q)
      for (int k = 0; k < 4; ++k) s[k] += t[k][q];
  }

  static constexpr Passes<Real, Dim> table{&residual_terms};
};

// The batches of the portable build, whose rounding every arch reproduces.
#if defined(__x86_64__) || defined(_M_X64)
using PortableArch = xsimd::sse2;
#else
using PortableArch = xsimd::default_arch;
#endif

// The mid state's batches: this arch's where they round as the portable ones do. xsimd's log1p
// and expm1 (the energy-consistent pressures) call xsimd::fma, which FMA3 (AVX2) fuses and SSE2
// and, in xsimd 8.1, AVX-512 do not (a multiply and an add); so AVX2 keeps the portable batches.
template <class Arch>
struct MidArch {
  using type = Arch;
};
#if defined(__x86_64__) || defined(_M_X64)
template <>
struct MidArch<xsimd::fma3<xsimd::avx2>> {
  using type = PortableArch;
};
#endif

template <class Arch, class Real, int Dim, class Eos, class Rule>
struct ArchMidState {
  // The mid state of particles [i, i + lanes of T); false if it does not exist for one of them.
  template <class T>
  static bool at(const MidFields<Real, Dim>& f, const Eos& eos, std::size_t i, Real dt) {
    const auto load = [i](const Real* p) {
      if constexpr (std::is_floating_point<T>::value)
        return p[i];
      else
        return T::load_unaligned(p + i);
    };
    const auto store = [i](Real* p, const T& v) {
      if constexpr (std::is_floating_point<T>::value)
        p[i] = v;
      else
        v.store_unaligned(p + i);
    };
    const T rho = load(f.rho), rho1 = rho + T(dt) * load(f.d);
    const T rho_mid = Rule::density(rho, rho1);
    store(f.rho_mid, rho_mid);
    store(f.p_mid, Rule::pressure(eos, rho, rho1));
    store(f.vol, load(f.m) / rho_mid);
    const T half(Real(0.5) * dt);
    for (int k = 0; k < Dim; ++k) {
      const T u_mid = load(f.u[k]) + half * load(f.a[k]);
      store(f.u_mid[k], u_mid);
      if (f.x_mid[0]) store(f.x_mid[k], load(f.x[k]) + half * u_mid);
    }
    return all_of(Rule::defined(rho, rho1));
  }

  // Wide batches, then the portable build's batches, then one by one: every particle meets the
  // same code (batch or scalar) on every arch, and the split depends on n only.
  static long long mid_state(const MidFields<Real, Dim>& f, const Eos& eos, Real dt, std::size_t n) {
    using Wide = xsimd::batch<Real, typename MidArch<Arch>::type>;
    using Narrow = xsimd::batch<Real, PortableArch>;
    const std::size_t wide_end = n / Wide::size * Wide::size, narrow_end = n / Narrow::size * Narrow::size;
    long long bad = 0;
#pragma omp parallel for schedule(static) reduction(+ : bad)
    for (long long q = 0; q < (long long)(wide_end / Wide::size); ++q)
      bad += at<Wide>(f, eos, std::size_t(q) * Wide::size, dt) ? 0 : 1;
    for (std::size_t i = wide_end; i < narrow_end; i += Narrow::size) bad += at<Narrow>(f, eos, i, dt) ? 0 : 1;
    for (std::size_t i = narrow_end; i < n; ++i) bad += at<Real>(f, eos, i, dt) ? 0 : 1;
    return bad;
  }

  static constexpr MidStatePass<Real, Dim, Eos, Rule> table{&mid_state};
};

template <class Real, int Dim, class Eos, class Rule, class Arch>
const MidStatePass<Real, Dim, Eos, Rule>& mid_state_for(Arch) {
  return ArchMidState<Arch, Real, Dim, Eos, Rule>::table;
}

template <class Real, int Dim, class Arch>
const Passes<Real, Dim>& passes_for(Arch) {
  return ArchPasses<Arch, Real, Dim>::table;
}
template const Passes<float, 2>& passes_for<float, 2>(IMPSPH_SIMD_ARCH);
template const Passes<float, 3>& passes_for<float, 3>(IMPSPH_SIMD_ARCH);
template const Passes<double, 2>& passes_for<double, 2>(IMPSPH_SIMD_ARCH);
template const Passes<double, 3>& passes_for<double, 3>(IMPSPH_SIMD_ARCH);

#define IMPSPH_MID_STATE_(REAL, DIM, EOS, RULE) \
  template const MidStatePass<REAL, DIM, EOS<REAL>, RULE>& mid_state_for<REAL, DIM, EOS<REAL>, RULE>(IMPSPH_SIMD_ARCH);
// Every EOS of the registry (model/eos.hpp) with both mid-point rules, in both precisions and
// dimensions.
#define IMPSPH_MID_STATES_(EOS)                                                                     \
  IMPSPH_MID_STATE_(float, 2, EOS, ArithmeticMidpoint) IMPSPH_MID_STATE_(float, 2, EOS, GeometricMidpoint)   \
  IMPSPH_MID_STATE_(float, 3, EOS, ArithmeticMidpoint) IMPSPH_MID_STATE_(float, 3, EOS, GeometricMidpoint)   \
  IMPSPH_MID_STATE_(double, 2, EOS, ArithmeticMidpoint) IMPSPH_MID_STATE_(double, 2, EOS, GeometricMidpoint) \
  IMPSPH_MID_STATE_(double, 3, EOS, ArithmeticMidpoint) IMPSPH_MID_STATE_(double, 3, EOS, GeometricMidpoint)
IMPSPH_EACH_EOS(IMPSPH_MID_STATES_)

}  // namespace impsph::imp_passes
