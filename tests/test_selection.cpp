// The radix selection behind the residual's 95th percentile, against std::nth_element: the same
// value at every rank, for any thread count, whether the values spread over many binades or
// crowd into one, and a refusal (so that the caller falls back) for
// values it cannot order by their bits.
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include <gtest/gtest.h>
#include <omp.h>

#include "impsph/radix_select.hpp"
#include "parallel/communicator.hpp"
#include "parallel/selection.hpp"

namespace impsph {
namespace {

template <class Real>
std::vector<Real> residual_like(std::size_t n, unsigned seed) {
  // Spread over many binades, with ties, zeros, subnormals and an infinity.
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> e(-40, 5);
  std::vector<Real> v(n);
  for (auto& x : v) x = Real(std::pow(10.0, e(rng)));
  for (std::size_t i = 0; i < n; i += 7) v[i] = v[(i * 31) % n];
  v[0] = 0;
  v[n / 2] = std::numeric_limits<Real>::denorm_min();
  v[n - 1] = std::numeric_limits<Real>::infinity();
  return v;
}

// Values within one quarter binade, [1, 1.19): the first pass cannot narrow them down.
template <class Real>
std::vector<Real> concentrated(std::size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(1.0, 1.19);
  std::vector<Real> v(n);
  for (auto& x : v) x = Real(u(rng));
  for (std::size_t i = 0; i < n; i += 5) v[i] = v[(i * 17) % n];
  return v;
}

template <class Real>
void agrees_with_nth_element() {
  for (const std::size_t n : {std::size_t(1), std::size_t(2), std::size_t(17), std::size_t(5000), std::size_t(20000)}) {
    const std::vector<Real> v = n == 1       ? std::vector<Real>{Real(3)}
                                : n == 20000 ? concentrated<Real>(n, 9u)
                                             : residual_like<Real>(n, unsigned(n));
    for (const std::size_t k : {std::size_t(0), n / 3, (95 * n) / 100, n - 1}) {
      std::vector<Real> sorted = v;
      std::nth_element(sorted.begin(), sorted.begin() + long(k), sorted.end());
      for (const int threads : {1, 2, 3}) {
        omp_set_num_threads(threads);
        const auto r = radix_select(v.data(), n, k);
        ASSERT_TRUE(r.has_value());
        EXPECT_EQ(r->kth, sorted[k]) << "n " << n << " k " << k << " threads " << threads;
        EXPECT_EQ(r->max, *std::max_element(v.begin(), v.end()));
      }
    }
  }
  omp_set_num_threads(omp_get_num_procs());
}

TEST(RadixSelect, FloatAgreesWithNthElement) { agrees_with_nth_element<float>(); }
TEST(RadixSelect, DoubleAgreesWithNthElement) { agrees_with_nth_element<double>(); }

TEST(RadixSelect, RefusesWhatItCannotOrderByBits) {
  std::vector<float> v = residual_like<float>(100, 1);
  v[10] = -1.0f;
  EXPECT_FALSE(radix_select(v.data(), v.size(), 50).has_value());
  v[10] = -0.0f;
  EXPECT_FALSE(radix_select(v.data(), v.size(), 50).has_value());
  v[10] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_FALSE(radix_select(v.data(), v.size(), 50).has_value());
  // The communicator still answers, by the fallback selection.
  v[10] = -1.0f;
  const auto q = serial_communicator().quantile(v.data(), v.size(), 0.01);  // rank 0: the smallest
  EXPECT_EQ(q[1], -1.0);
}

// The one algorithm (the kernels' rounds, which the distributed selection and the one above both
// count for): several ranks at once, of values of either sign, by a plain serial count.
template <class Real>
void rounds_select_any_sign() {
  std::vector<Real> v = residual_like<Real>(3000, 5u);
  for (std::size_t i = 0; i < v.size(); i += 3) v[i] = -v[i];
  v[7] = -std::numeric_limits<Real>::infinity();
  using K = KeyOf<Real>;
  const std::vector<unsigned long long> ranks{0, 1, 1500, 2999};
  std::vector<long long> seen;
  const std::vector<K> keys = radix_select_keys<K>(
      ranks.size(),
      [&](const RadixDigit<K>& digit, const std::vector<K>& prefix, std::vector<long long>& total) {
        std::fill(total.begin(), total.end(), 0);
        for (std::size_t q = 0; q < ranks.size(); ++q)
          for (const Real x : v)
            if (digit.matches(ordered_key(x), prefix[q])) ++total[q * radix_bins + digit.of(ordered_key(x))];
      },
      [&](const std::vector<long long>& total) {
        seen.assign(total.begin(), total.begin() + long(radix_bins));
        return ranks;
      });
  ASSERT_EQ(keys.size(), ranks.size());
  long long counted = 0;
  for (const long long c : seen) counted += c;
  EXPECT_EQ(counted, (long long)v.size());  // the first round's counts: every value once
  for (std::size_t q = 0; q < ranks.size(); ++q) {
    std::vector<Real> sorted = v;
    std::nth_element(sorted.begin(), sorted.begin() + long(ranks[q]), sorted.end());
    EXPECT_EQ(from_ordered_key<Real>(keys[q]), sorted[ranks[q]]) << "rank " << ranks[q];
  }
  // Fewer ranks than queries stop after the first round.
  EXPECT_TRUE((radix_select_keys<K>(2, [](const RadixDigit<K>&, const std::vector<K>&, std::vector<long long>&) {},
                                    [](const std::vector<long long>&) { return std::vector<unsigned long long>{0}; })
                   .empty()));
}

TEST(RadixSelect, RoundsSelectValuesOfEitherSign) {
  rounds_select_any_sign<float>();
  rounds_select_any_sign<double>();
}

}  // namespace
}  // namespace impsph
