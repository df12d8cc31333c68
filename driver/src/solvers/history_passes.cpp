// The history passes for one arch: compiled once per arch with its flags (impsph_add_simd_sources
// in driver/CMakeLists.txt), IMPSPH_SIMD_ARCH naming it. Plain loops, which the compiler
// vectorises for that arch, and the dot products on xsimd batches of that arch; nothing here is
// shared with other translation units but the table.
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

  // a . b_m for M vectors b_m at once, each with block_ops::dot's association: lane l of the
  // eight partial sums takes the elements l, l + 8, ...; they are combined pairwise. The eight
  // lanes are 8 / W double batches, so every arch adds the same numbers in the same order; the
  // M chains of additions are independent (one alone waits on its adds).
  template <int M>
  static void dots(const Real* __restrict a, const Real* const (&b)[M], std::size_t n, double (&out)[M]) {
    using D = xsimd::batch<double, Arch>;
    constexpr std::size_t W = D::size, K = 8 / W;
    static_assert(W <= 8 && 8 % W == 0, "eight partial sums in whole batches");
    D s[M][K];
    for (int m = 0; m < M; ++m)
      for (std::size_t k = 0; k < K; ++k) s[m][k] = D(0.0);
    std::size_t i = 0;
    for (; i + 8 <= n; i += 8)
      for (std::size_t k = 0; k < K; ++k) {
        const D x = D::load_unaligned(a + i + k * W);
        for (int m = 0; m < M; ++m) s[m][k] += x * D::load_unaligned(b[m] + i + k * W);
      }
    for (int m = 0; m < M; ++m) {
      alignas(64) double p[8];
      for (std::size_t k = 0; k < K; ++k) s[m][k].store_aligned(p + k * W);
      for (std::size_t j = i, l = 0; j < n; ++j, ++l) p[l] += double(a[j]) * double(b[m][j]);
      out[m] = ((p[0] + p[1]) + (p[2] + p[3])) + ((p[4] + p[5]) + (p[6] + p[7]));
    }
  }
  // c_q . df and c_q . f for Q columns c_q at once (each as dot() gives it): Q + 2 streams read
  // together, 2 Q chains of additions.
  template <int Q>
  static void column_dots(const Real* const* c, const Real* __restrict df, const Real* __restrict f, std::size_t n,
                          double* with_new, double* with_f) {
    using D = xsimd::batch<double, Arch>;
    constexpr std::size_t W = D::size, K = 8 / W;
    D s[Q][K], t[Q][K];
    for (int q = 0; q < Q; ++q)
      for (std::size_t k = 0; k < K; ++k) s[q][k] = t[q][k] = D(0.0);
    std::size_t i = 0;
    for (; i + 8 <= n; i += 8)
      for (std::size_t k = 0; k < K; ++k) {
        const D dn = D::load_unaligned(df + i + k * W), fk = D::load_unaligned(f + i + k * W);
        for (int q = 0; q < Q; ++q) {
          const D x = D::load_unaligned(c[q] + i + k * W);
          s[q][k] += x * dn;
          t[q][k] += x * fk;
        }
      }
    for (int q = 0; q < Q; ++q) {
      alignas(64) double p[8], r[8];
      for (std::size_t k = 0; k < K; ++k) {
        s[q][k].store_aligned(p + k * W);
        t[q][k].store_aligned(r + k * W);
      }
      for (std::size_t j = i, l = 0; j < n; ++j, ++l) {
        p[l] += double(c[q][j]) * double(df[j]);
        r[l] += double(c[q][j]) * double(f[j]);
      }
      with_new[q] = ((p[0] + p[1]) + (p[2] + p[3])) + ((p[4] + p[5]) + (p[6] + p[7]));
      with_f[q] = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
    }
  }
  static void column_dots4(const Real* const* c, const Real* df, const Real* f, std::size_t n, double* with_new,
                           double* with_f) {
    column_dots<4>(c, df, f, n, with_new, with_f);
  }

  static double dot(const Real* a, const Real* b, std::size_t n) {
    const Real* const bs[1] = {b};
    double r[1];
    dots<1>(a, bs, n, r);
    return r[0];
  }
  static void dot2(const Real* a, const Real* b, const Real* c, std::size_t n, double* ab, double* ac) {
    const Real* const bs[2] = {b, c};
    double r[2];
    dots<2>(a, bs, n, r);
    *ab = r[0];
    *ac = r[1];
  }

  template <int Q>
  static void subtract_columns(double* __restrict v, const Real* const* e, const double* gamma, std::size_t i0,
                               std::size_t n) {
    const Real* __restrict c[Q];
    double g[Q];
    for (int q = 0; q < Q; ++q) {
      c[q] = e[q] + i0;
      g[q] = gamma[q];
    }
    for (std::size_t i = 0; i < n; ++i) {
      double x = v[i];
      for (int q = 0; q < Q; ++q) x -= g[q] * double(c[q][i]);
      v[i] = x;
    }
  }

  static void combination(const Real* __restrict g, const Real* __restrict f, double keep, const Real* const* e,
                          const double* gamma, int m, double inv_w, Real* __restrict out, std::size_t i0,
                          std::size_t i1) {
    double v[reduction_chunk];
    for (; i0 < i1; i0 += reduction_chunk) {
      const std::size_t n = i1 - i0 < reduction_chunk ? i1 - i0 : reduction_chunk;
      for (std::size_t i = 0; i < n; ++i) v[i] = double(g[i0 + i]) - keep * double(f[i0 + i]);
      // Eight, then four columns a loop (subtracted in column order, as one at a time would):
      // the streams read together, v loaded and stored once for all of them.
      int j = 0;
      for (; j + 8 <= m; j += 8) subtract_columns<8>(v, e + j, gamma + j, i0, n);
      for (; j + 4 <= m; j += 4) subtract_columns<4>(v, e + j, gamma + j, i0, n);
      for (; j < m; ++j) subtract_columns<1>(v, e + j, gamma + j, i0, n);
      for (std::size_t i = 0; i < n; ++i) out[i0 + i] = Real(v[i] * inv_w);
    }
  }

  static constexpr Passes<Real> table{&differences, &dot, &dot2, &column_dots4, &combination};
};

template <class Real, class Arch>
const Passes<Real>& passes_for(Arch) {
  return ArchPasses<Arch, Real>::table;
}
template const Passes<float>& passes_for<float>(IMPSPH_SIMD_ARCH);
template const Passes<double>& passes_for<double>(IMPSPH_SIMD_ARCH);

}  // namespace impsph::history
