// The history passes for one arch: compiled once per arch with its flags (impsph_add_simd_sources
// in driver/CMakeLists.txt), IMPSPH_SIMD_ARCH naming it. Plain loops, which the compiler
// vectorises for that arch; nothing here is shared with other translation units but the table.
#include <cstddef>

#include <xsimd/xsimd.hpp>

#include "impsph/reduce.hpp"
#include "solvers/history_passes.hpp"

namespace impsph::history {

template <class Arch, class Real>
struct ArchPasses {
  static void differences(const Real* __restrict z, const Real* __restrict g_in, const Real* __restrict f_prev,
                          Real* __restrict g, Real* __restrict f, Real* __restrict z_w, Real* __restrict df,
                          Real* __restrict de, double w, double keep, bool push, std::size_t len) {
    if (push) {
      for (std::size_t i = 0; i < len; ++i) {
        const double zw = double(z[i]) * w, gw = double(g_in[i]) * w, fk = gw - zw;
        const Real dfi = Real(fk - double(f_prev[i]));
        df[i] = dfi;
        de[i] = Real(double(Real(gw - double(g[i]))) - keep * double(dfi));
        f[i] = Real(fk);
        g[i] = Real(gw);
        z_w[i] = Real(zw);
      }
    } else {
      for (std::size_t i = 0; i < len; ++i) {
        const double zw = double(z[i]) * w, gw = double(g_in[i]) * w;
        f[i] = Real(gw - zw);
        g[i] = Real(gw);
        z_w[i] = Real(zw);
      }
    }
  }

  static double dot(const Real* __restrict a, const Real* __restrict b, std::size_t n) {
    double s[8] = {};
    std::size_t i = 0;
    for (; i + 8 <= n; i += 8)
      for (int l = 0; l < 8; ++l) s[l] += double(a[i + l]) * double(b[i + l]);
    for (int l = 0; i < n; ++i, ++l) s[l] += double(a[i]) * double(b[i]);
    return ((s[0] + s[1]) + (s[2] + s[3])) + ((s[4] + s[5]) + (s[6] + s[7]));
  }

  static void combination(const Real* __restrict g, const Real* __restrict f, double keep, const Real* const* e,
                          const double* gamma, int m, double inv_w, Real* __restrict out, std::size_t i0,
                          std::size_t i1) {
    double v[reduction_chunk];
    for (; i0 < i1; i0 += reduction_chunk) {
      const std::size_t n = i1 - i0 < reduction_chunk ? i1 - i0 : reduction_chunk;
      for (std::size_t i = 0; i < n; ++i) v[i] = double(g[i0 + i]) - keep * double(f[i0 + i]);
      for (int j = 0; j < m; ++j) {
        const Real* __restrict ej = e[j] + i0;
        const double gj = gamma[j];
        for (std::size_t i = 0; i < n; ++i) v[i] -= gj * double(ej[i]);
      }
      for (std::size_t i = 0; i < n; ++i) out[i0 + i] = Real(v[i] * inv_w);
    }
  }

  static constexpr Passes<Real> table{&differences, &dot, &combination};
};

template <class Real, class Arch>
const Passes<Real>& passes_for(Arch) {
  return ArchPasses<Arch, Real>::table;
}
template const Passes<float>& passes_for<float>(IMPSPH_SIMD_ARCH);
template const Passes<double>& passes_for<double>(IMPSPH_SIMD_ARCH);

}  // namespace impsph::history
