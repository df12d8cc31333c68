#pragma once
// Passes over the K flat arrays of an iterate that the solvers share: dot products with an
// association fixed in the source, summed in fixed chunks (the result depends on neither the
// thread count nor the build), and weighted norms.
#include <algorithm>
#include <cstddef>
#include <vector>

#include "impsph/reduce.hpp"
#include "solvers/fixed_point.hpp"

namespace impsph::block_ops {

// Eight interleaved partial sums combined pairwise: an association fixed in the source, which
// the compiler vectorises without changing (an omp simd reduction lets every build choose its
// own, and the sanitizer build chose differently from Release).
template <class Real>
double dot(const Real* a, const Real* b, std::size_t n) {
  double s[8] = {};
  std::size_t i = 0;
  for (; i + 8 <= n; i += 8)
    for (int l = 0; l < 8; ++l) s[l] += double(a[i + l]) * double(b[i + l]);
  for (int l = 0; i < n; ++i, ++l) s[l] += double(a[i]) * double(b[i]);
  return ((s[0] + s[1]) + (s[2] + s[3])) + ((s[4] + s[5]) + (s[6] + s[7]));
}

// d_j = sum over components and particles of a_j . b, for every a_j in as: one pass.
template <class Real>
std::vector<double> dots(const std::vector<std::vector<Real*>>& as, const std::vector<Real*>& b, std::size_t n) {
  const std::size_t na = as.size(), k = b.size();
  return reduce_in_chunks(
      n, std::vector<double>(na, 0.0),
      [&](std::size_t i0, std::size_t i1, std::vector<double>& s) {
        for (std::size_t c = 0; c < k; ++c)
          for (std::size_t j = 0; j < na; ++j) s[j] += dot(as[j][c] + i0, b[c] + i0, i1 - i0);
      },
      [](std::vector<double>& total, const std::vector<double>& s) {
        for (std::size_t j = 0; j < s.size(); ++j) total[j] += s[j];
      });
}

// out_c += sum_j coef_j in_j,c for every component c: chunk by chunk (the chunk's part of out in
// a local buffer, one axpy per input, in input order), so each input is read once, out once,
// and every inner loop is a plain axpy. Element-wise, so the thread count changes nothing.
template <class Real>
void add_combination(const std::vector<Real*>& out, const std::vector<std::vector<Real*>>& in,
                     const std::vector<double>& coef, std::size_t n) {
  const std::size_t k = out.size(), m = in.size();
  const long long nchunks = (long long)((n + reduction_chunk - 1) / reduction_chunk);
#pragma omp parallel for schedule(static)
  for (long long ch = 0; ch < nchunks; ++ch) {
    const std::size_t i0 = std::size_t(ch) * reduction_chunk, len = std::min(n, i0 + reduction_chunk) - i0;
    double v[reduction_chunk];
    for (std::size_t c = 0; c < k; ++c) {
      Real* o = out[c] + i0;
      for (std::size_t i = 0; i < len; ++i) v[i] = double(o[i]);
      for (std::size_t j = 0; j < m; ++j) {
        const Real* x = in[j][c] + i0;
        const double a = coef[j];
        for (std::size_t i = 0; i < len; ++i) v[i] += a * double(x[i]);
      }
      for (std::size_t i = 0; i < len; ++i) o[i] = Real(v[i]);
    }
  }
}

}  // namespace impsph::block_ops
