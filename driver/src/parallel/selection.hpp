#pragma once
// The k-th smallest of n non-negative values and their largest, by radix selection on the bit
// patterns: for non-negative IEEE values the patterns, read as unsigned integers, are in the
// values' order. Each pass histograms one digit of the values whose higher digits match the
// prefix found so far (per-thread histograms added in thread order: integer counts, so the result
// is the same for any thread count), and the value found is exactly the one a sort would put at
// rank k. O(n) per pass, parallel, and it leaves the values in place: 3 passes in float, 6 in
// double, against std::nth_element's serial partitioning.
#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <optional>
#include <type_traits>
#include <vector>

#include <omp.h>

namespace impsph {

template <class Real>
struct KthAndMax {
  Real kth, max;
};

// nullopt if some value is negative, -0 or NaN (the caller then selects otherwise); n > 0, k < n.
template <class Real>
std::optional<KthAndMax<Real>> radix_select(const Real* v, std::size_t n, std::size_t k) {
  using Key = std::conditional_t<sizeof(Real) == 4, std::uint32_t, std::uint64_t>;
  static_assert(sizeof(Key) == sizeof(Real));
  constexpr int key_bits = 8 * int(sizeof(Key)), digit_bits = 11;
  constexpr std::size_t bins = std::size_t(1) << digit_bits;
  constexpr Key sign = Key(1) << (key_bits - 1);
  const auto key = [v](std::size_t i) {
    Key u;
    std::memcpy(&u, v + i, sizeof u);
    return u;
  };
  // Pass 0 also finds the largest key and any value that is not a non-negative number (a NaN
  // with the sign bit clear sorts above +inf and is caught by the comparison below).
  Key prefix = 0, prefix_mask = 0;
  Key largest = 0;
  const int threads = omp_get_max_threads();
  std::vector<std::size_t> hist(std::size_t(threads) * bins);
  for (int shift = key_bits - digit_bits; shift > -digit_bits; shift -= digit_bits) {
    const int s = shift < 0 ? 0 : shift;
    const Key digit_mask = Key((Key(1) << (shift < 0 ? digit_bits + shift : digit_bits)) - 1) << s;
    std::fill(hist.begin(), hist.end(), std::size_t(0));
    const bool first = prefix_mask == 0;
    Key big = 0;
    bool any_bad = false;
#pragma omp parallel reduction(max : big) reduction(|| : any_bad)
    {
      std::size_t* h = hist.data() + std::size_t(omp_get_thread_num()) * bins;
#pragma omp for schedule(static)
      for (long long i = 0; i < (long long)n; ++i) {
        const Key u = key(std::size_t(i));
        if (first) {
          big = u > big ? u : big;
          any_bad = any_bad || (u & sign) || !(v[i] >= Real(0));
        }
        if ((u & prefix_mask) == prefix) ++h[(u & digit_mask) >> s];
      }
    }
    if (first) {
      if (any_bad) return std::nullopt;
      largest = big;
    }
    std::size_t below = 0, d = 0;
    for (;; ++d) {
      std::size_t count = 0;
      for (int t = 0; t < threads; ++t) count += hist[std::size_t(t) * bins + d];
      if (below + count > k) break;
      below += count;
    }
    k -= below;
    prefix |= Key(d) << s;
    prefix_mask |= digit_mask;
  }
  KthAndMax<Real> r;
  std::memcpy(&r.kth, &prefix, sizeof prefix);
  std::memcpy(&r.max, &largest, sizeof largest);
  return r;
}

}  // namespace impsph
