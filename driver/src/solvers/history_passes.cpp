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

  // c_q . v_r for Q columns c_q and R vectors v_r at once (into out[r stride + q]), each in the
  // fixed association: lane l of eight partial sums takes the elements l, l + 8, ..., and the
  // lanes are combined pairwise. The eight lanes are 8 / W double batches, so every arch adds the
  // same numbers in the same order; the Q R chains of additions are independent (one alone waits
  // on its adds), and every stream is read once for all of them.
  template <int Q, int R>
  static void cross_dots(const Real* const* c, const Real* const* v, std::size_t n, double* out, int stride) {
    using D = xsimd::batch<double, Arch>;
    constexpr std::size_t W = D::size, K = 8 / W;
    static_assert(W <= 8 && 8 % W == 0, "eight partial sums in whole batches");
    D s[Q][R][K];
    for (int q = 0; q < Q; ++q)
      for (int r = 0; r < R; ++r)
        for (std::size_t k = 0; k < K; ++k) s[q][r][k] = D(0.0);
    std::size_t i = 0;
    for (; i + 8 <= n; i += 8)
      for (std::size_t k = 0; k < K; ++k) {
        D y[R];
        for (int r = 0; r < R; ++r) y[r] = D::load_unaligned(v[r] + i + k * W);
        for (int q = 0; q < Q; ++q) {
          const D x = D::load_unaligned(c[q] + i + k * W);
          for (int r = 0; r < R; ++r) s[q][r][k] += x * y[r];
        }
      }
    for (int q = 0; q < Q; ++q)
      for (int r = 0; r < R; ++r) {
        alignas(64) double l[8];
        for (std::size_t k = 0; k < K; ++k) s[q][r][k].store_aligned(l + k * W);
        for (std::size_t j = i, t = 0; j < n; ++j, ++t) l[t] += double(c[q][j]) * double(v[r][j]);
        out[r * stride + q] = ((l[0] + l[1]) + (l[2] + l[3])) + ((l[4] + l[5]) + (l[6] + l[7]));
      }
  }
  // Four columns a pass, then one at a time.
  template <int R>
  static void columns_against(const Real* const* c, int nc, const Real* const* v, std::size_t n, double* out) {
    int q = 0;
    for (; q + 4 <= nc; q += 4) cross_dots<4, R>(c + q, v, n, out + q, nc);
    for (; q < nc; ++q) cross_dots<1, R>(c + q, v, n, out + q, nc);
  }
  static void dots(const Real* const* c, int nc, const Real* const* v, int nv, std::size_t n, double* out) {
    if (nv == 2) return columns_against<2>(c, nc, v, n, out);
    for (int r = 0; r < nv; ++r) columns_against<1>(c, nc, v + r, n, out + r * nc);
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

  static constexpr Passes<Real> table{&differences, &dots, &combination};
};

template <class Real, class Arch>
const Passes<Real>& passes_for(Arch) {
  return ArchPasses<Arch, Real>::table;
}
template const Passes<float>& passes_for<float>(IMPSPH_SIMD_ARCH);
template const Passes<double>& passes_for<double>(IMPSPH_SIMD_ARCH);

}  // namespace impsph::history
