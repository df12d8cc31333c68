#pragma once
// Passes over the K flat arrays of an iterate that the solvers share: dot products with an
// association fixed in the source, summed in fixed chunks (the result depends on neither the
// thread count nor the build), and linear combinations.
#include <algorithm>
#include <cstddef>
#include <vector>

#include "impsph/reduce.hpp"
#include "solvers/fixed_point.hpp"
#include "solvers/history_passes.hpp"

namespace impsph::block_ops {

// d_j = sum over components and particles of a_j . b, for every a_j in as: one pass, the dot
// products of the history passes (solvers/history_passes.hpp: eight interleaved partial sums in a
// fixed association, on the dispatched arch) within each chunk.
template <class Real>
std::vector<double> dots(const std::vector<std::vector<Real*>>& as, const std::vector<Real*>& b, std::size_t n) {
  const std::size_t na = as.size(), k = b.size();
  const history::Passes<Real>& pass = history::passes<Real>();
  return reduce_in_chunks(
      n, std::vector<double>(na, 0.0),
      [&](std::size_t i0, std::size_t i1, std::vector<double>& s) {
        std::vector<const Real*> x(na);
        std::vector<double> out(na);
        for (std::size_t c = 0; c < k; ++c) {
          for (std::size_t j = 0; j < na; ++j) x[j] = as[j][c] + i0;
          const Real* const y = b[c] + i0;
          pass.dots(x.data(), int(na), &y, 1, i1 - i0, out.data());
          for (std::size_t j = 0; j < na; ++j) s[j] += out[j];
        }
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
