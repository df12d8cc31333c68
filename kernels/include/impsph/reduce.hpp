#pragma once
// Reductions whose result does not depend on the thread count: terms are summed in fixed chunks
// (in index order), chunk sums in chunk order, always in double.
#include <algorithm>
#include <array>
#include <cstddef>
#include <vector>

namespace impsph {

inline constexpr std::size_t reduction_chunk = 2048;

// K sums at once: term(i) returns std::array<double, K>.
template <std::size_t K, class Term>
std::array<double, K> deterministic_sums(std::size_t n, const Term& term) {
  const long long nchunks = (long long)((n + reduction_chunk - 1) / reduction_chunk);
  std::vector<std::array<double, K>> part(static_cast<std::size_t>(nchunks));
#pragma omp parallel for schedule(static)
  for (long long c = 0; c < nchunks; ++c) {
    std::array<double, K> s{};
    const std::size_t end = std::min(n, std::size_t(c + 1) * reduction_chunk);
    for (std::size_t i = std::size_t(c) * reduction_chunk; i < end; ++i) {
      const std::array<double, K> t = term(i);
      for (std::size_t k = 0; k < K; ++k) s[k] += t[k];
    }
    part[std::size_t(c)] = s;
  }
  std::array<double, K> total{};
  for (const auto& s : part)
    for (std::size_t k = 0; k < K; ++k) total[k] += s[k];
  return total;
}

template <class Term>
double deterministic_sum(std::size_t n, const Term& term) {
  return deterministic_sums<1>(n, [&](std::size_t i) { return std::array<double, 1>{double(term(i))}; })[0];
}

}  // namespace impsph
