#pragma once
// The k-th smallest of n non-negative values and their largest, one process's: the kernels'
// radix selection (impsph/radix_select.hpp) on the values' bits, which for non-negative IEEE
// values are in the values' order, counted by the threads (per-thread histograms of integer
// counts, so the result is the same for any thread count). The value found is exactly the one a
// sort would put at rank k. O(n) per round, parallel, and it leaves the values in place: 3
// rounds in float, 6 in double, against std::nth_element's serial partitioning.
#include <algorithm>
#include <cstddef>
#include <cstring>
#include <optional>
#include <vector>

#include <omp.h>

#include "impsph/radix_select.hpp"

namespace impsph {

template <class Real>
struct KthAndMax {
  Real kth, max;
};

// nullopt if some value is negative, -0 or NaN (the caller then selects otherwise); n > 0, k < n.
template <class Real>
std::optional<KthAndMax<Real>> radix_select(const Real* v, std::size_t n, std::size_t k) {
  using Key = KeyOf<Real>;
  constexpr Key sign = Key(1) << (8 * sizeof(Key) - 1);
  const int threads = omp_get_max_threads();
  // Thread 0 counts into the round's totals, the others into their own histograms, added after.
  std::vector<long long> hist(std::size_t(threads - 1) * radix_bins);
  // The first round also finds the largest key and any value that is not a non-negative number.
  Key largest = 0;
  bool bad = false;
  // The keys are the values' bits: for non-negative values they are in the values' order.
  const auto key = [v](std::size_t i) {
    Key u;
    std::memcpy(&u, v + i, sizeof u);
    return u;
  };
  const auto count = [&](const RadixDigit<Key>& digit, const std::vector<Key>& prefix, std::vector<long long>& total) {
    std::fill(total.begin(), total.begin() + long(radix_bins), 0);
    std::fill(hist.begin(), hist.end(), 0);
    const bool first = digit.first();
    const Key want = prefix[0], high = digit.high, mask = Key((Key(1) << digit.width) - 1);
    const int shift = digit.shift;
    Key big = 0;
    bool any_bad = false;
#pragma omp parallel reduction(max : big) reduction(|| : any_bad)
    {
      const int t = omp_get_thread_num();
      long long* h = t == 0 ? total.data() : hist.data() + std::size_t(t - 1) * radix_bins;
#pragma omp for schedule(static)
      for (long long i = 0; i < (long long)n; ++i) {
        const Key u = key(std::size_t(i));
        if (first) {
          big = u > big ? u : big;
          any_bad = any_bad || (u & sign) || !(v[i] >= Real(0));
        }
        if ((u & high) == want) ++h[(u >> shift) & mask];
      }
    }
    for (int t = 1; t < threads; ++t)
      for (std::size_t d = 0; d < radix_bins; ++d) total[d] += hist[std::size_t(t - 1) * radix_bins + d];
    if (first) {
      largest = big;
      bad = any_bad;
    }
  };
  const auto ranks = [&](const std::vector<long long>&) {
    return bad ? std::vector<unsigned long long>{} : std::vector<unsigned long long>{k};
  };
  const std::vector<Key> found = radix_select_keys<Key>(1, count, ranks);
  if (found.empty()) return std::nullopt;
  KthAndMax<Real> r;
  std::memcpy(&r.kth, &found[0], sizeof r.kth);
  std::memcpy(&r.max, &largest, sizeof r.max);
  return r;
}

}  // namespace impsph
