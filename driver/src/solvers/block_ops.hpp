#pragma once
// Passes over the K flat arrays of an iterate that the solvers share: dot products with an
// association fixed in the source, summed in fixed chunks (the result depends on neither the
// thread count nor the build), and weighted norms.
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

}  // namespace impsph::block_ops
