#pragma once
// Exact selection by radix rounds on the values' ordered bit patterns: the k-th smallest value
// (0-based) is found digit by digit, 11 bits a round (3 rounds for float, 6 for double), from
// integer counts of the keys that share the digits found so far, so it is the value a sort would
// put at rank k whatever order the counts are added in. The rounds are here once; how the keys
// are counted is the caller's: the ranks of a communicator together (mpi/reduce.hpp: each rank
// counts its own and the counts are summed over the ranks), or one process's threads (the
// driver's residual percentile: per-thread counts added in thread order).
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <type_traits>
#include <vector>

namespace impsph {

// The ordered key of a float or double: unsigned, and key(a) < key(b) iff a < b (for non-NaN;
// NaNs order after +inf by sign bit pattern, -NaN before -inf; -0 before +0).
template <class Real>
using KeyOf = std::conditional_t<sizeof(Real) == 4, std::uint32_t, std::uint64_t>;

template <class Real>
KeyOf<Real> ordered_key(Real v) {
  using K = KeyOf<Real>;
  static_assert(sizeof(K) == sizeof(Real));
  K b;
  std::memcpy(&b, &v, sizeof b);
  constexpr K sign = K(1) << (8 * sizeof(K) - 1);
  return (b & sign) ? K(~b) : K(b | sign);
}

template <class Real>
Real from_ordered_key(KeyOf<Real> k) {
  using K = KeyOf<Real>;
  constexpr K sign = K(1) << (8 * sizeof(K) - 1);
  const K b = (k & sign) ? K(k & ~sign) : K(~k);
  Real v;
  std::memcpy(&v, &b, sizeof v);
  return v;
}

inline constexpr int radix_digit_bits = 11;
inline constexpr std::size_t radix_bins = std::size_t(1) << radix_digit_bits;

// One round's digit: the key bits [shift, shift + width), below the bits earlier rounds fixed.
template <class K>
struct RadixDigit {
  int shift = 0, width = 0;
  K high = 0;  // the bits above the digit (0 in the first round)
  // Whether key shares the digits found so far for a query (prefix: the query's key so far).
  bool matches(K key, K prefix) const { return (key & high) == prefix; }
  std::size_t of(K key) const { return std::size_t((key >> shift) & K((K(1) << width) - 1)); }
  bool first() const { return high == 0; }
};

// The keys of `queries` selections at once, of any map of the values to unsigned keys that keeps
// their order (ordered_key; for values known to be non-negative, their bits). Each round,
// count(digit, prefix, total) fills
// total[q * radix_bins + d] with the number of keys (of every process taking part) that match
// prefix[q] and have digit d. After the first round ranks(total) returns the rank k of each query
// (below the number of keys it selects from; the first round's counts give those numbers), or
// fewer to stop: then the result is empty. Every process that takes part gets the same keys.
template <class K, class Count, class Ranks>
std::vector<K> radix_select_keys(std::size_t queries, const Count& count, const Ranks& ranks) {
  constexpr int bits = int(8 * sizeof(K));
  std::vector<K> prefix(queries, 0);
  std::vector<unsigned long long> k;
  // Reused from call to call (a selection per fixed-point iteration); count() writes every entry.
  static thread_local std::vector<long long> total;
  total.resize(queries * radix_bins);
  for (int done = 0; done < bits;) {
    RadixDigit<K> digit;
    digit.width = std::min(radix_digit_bits, bits - done);
    digit.shift = bits - done - digit.width;
    digit.high = done ? K(~K(0) << (bits - done)) : K(0);
    count(digit, prefix, total);
    if (done == 0) {
      k = ranks(total);
      if (k.size() != queries) return {};
    }
    for (std::size_t qi = 0; qi < queries; ++qi) {
      unsigned long long below = 0;
      int b = 0;
      for (; b < (1 << digit.width) - 1; ++b) {
        const auto c = (unsigned long long)total[qi * radix_bins + std::size_t(b)];
        if (below + c > k[qi]) break;
        below += c;
      }
      k[qi] -= below;
      prefix[qi] |= K(K(b) << digit.shift);
    }
    done += digit.width;
  }
  return prefix;
}

}  // namespace impsph
