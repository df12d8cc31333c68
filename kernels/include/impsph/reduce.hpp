#pragma once
// Reductions whose result does not depend on the thread count: terms are summed in fixed chunks
// (in index order), chunk sums in chunk order, always in double.
#include <algorithm>
#include <array>
#include <cstddef>
#include <vector>

namespace impsph {

inline constexpr std::size_t reduction_chunk = 2048;

// The one reduction pattern: chunk c covers [c * reduction_chunk, (c + 1) * reduction_chunk);
// block(begin, end, acc) adds the chunk's terms into acc (a copy of zero); the chunks' results
// are then combined in chunk order with combine(total, part).
template <class Acc, class Block, class Combine>
Acc reduce_in_chunks(std::size_t n, const Acc& zero, const Block& block, const Combine& combine) {
  const long long nchunks = (long long)((n + reduction_chunk - 1) / reduction_chunk);
  std::vector<Acc> part(static_cast<std::size_t>(nchunks), zero);
#pragma omp parallel for schedule(static)
  for (long long c = 0; c < nchunks; ++c) {
    const std::size_t begin = std::size_t(c) * reduction_chunk;
    block(begin, std::min(n, begin + reduction_chunk), part[std::size_t(c)]);
  }
  Acc total = zero;
  for (const auto& p : part) combine(total, p);
  return total;
}

// K sums at once: term(i) returns std::array<double, K>.
template <std::size_t K, class Term>
std::array<double, K> deterministic_sums(std::size_t n, const Term& term) {
  return reduce_in_chunks(
      n, std::array<double, K>{},
      [&](std::size_t begin, std::size_t end, std::array<double, K>& s) {
        for (std::size_t i = begin; i < end; ++i) {
          const std::array<double, K> t = term(i);
          for (std::size_t k = 0; k < K; ++k) s[k] += t[k];
        }
      },
      [](std::array<double, K>& total, const std::array<double, K>& s) {
        for (std::size_t k = 0; k < K; ++k) total[k] += s[k];
      });
}

template <class Term>
double deterministic_sum(std::size_t n, const Term& term) {
  return deterministic_sums<1>(n, [&](std::size_t i) { return std::array<double, 1>{double(term(i))}; })[0];
}

}  // namespace impsph
