#pragma once
// Reductions over the ranks of a communicator whose result is the same on every rank and does not
// depend on how the MPI library combines messages:
//
//   ordered_sum   each rank's partial sums gathered, then added in rank order on every rank
//                 (not MPI_SUM, whose order of combination is the library's); on one rank the
//                 partials are returned unchanged, bit for bit;
//   select_kth    the k-th smallest (0-based) of the values held by all ranks together, exactly:
//                 a radix selection on the values' ordered bit patterns with integer counts
//                 (11 bits a round: 3 rounds for float, 6 for double);
//   select_quantile  a quantile and the largest value, in the same rounds;
//   global_max    the largest value (exact: max does not round).
#include <mpi.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <type_traits>
#include <utility>
#include <vector>

#include "impsph/radix_select.hpp"

namespace impsph::mpi {

inline int comm_rank(MPI_Comm comm) {
  int r = 0;
  MPI_Comm_rank(comm, &r);
  return r;
}
inline int comm_size(MPI_Comm comm) {
  int s = 1;
  MPI_Comm_size(comm, &s);
  return s;
}

// v[0..k): on return, sum over ranks in rank order (rank 0's partial first), on every rank.
inline void ordered_sum(MPI_Comm comm, double* v, std::size_t k) {
  const int size = comm_size(comm);
  if (size == 1 || k == 0) return;
  std::vector<double> all(k * std::size_t(size));
  MPI_Allgather(v, int(k), MPI_DOUBLE, all.data(), int(k), MPI_DOUBLE, comm);
  for (std::size_t j = 0; j < k; ++j) {
    double t = all[j];
    for (int r = 1; r < size; ++r) t += all[std::size_t(r) * k + j];
    v[j] = t;
  }
}

inline long long sum_count(MPI_Comm comm, long long v) {
  long long t = 0;
  MPI_Allreduce(&v, &t, 1, MPI_LONG_LONG, MPI_SUM, comm);
  return t;
}

inline double global_max(MPI_Comm comm, double v) {
  double t = v;
  MPI_Allreduce(&v, &t, 1, MPI_DOUBLE, MPI_MAX, comm);
  return t;
}

using impsph::from_ordered_key;
using impsph::KeyOf;
using impsph::ordered_key;

// The core of the selections below: the values (v, group) = value_and_group(i) of all ranks, and
// queries, each for the k-th smallest of one group. The ranks k are chosen after the first
// round, from the groups' total counts (which that round's histograms give for free):
// ranks(totals) returns one k per query (each below its group's total), or nothing to stop
// (every rank gets the same totals, so all stop together). Collective; every rank gets the same
// values. The rounds are impsph/radix_select.hpp's; here each rank counts its own keys and the
// counts are summed over the ranks (one allreduce a round that every rank waits for; 2048 counts
// a query is still a small message).
template <class Real, class KeyFn, class RankFn>
std::vector<Real> radix_select(MPI_Comm comm, std::size_t n, const KeyFn& value_and_group, std::size_t groups,
                               const std::vector<int>& query_group, const RankFn& ranks) {
  using K = KeyOf<Real>;
  const std::size_t queries = query_group.size();
  std::vector<std::vector<std::size_t>> of_group(groups);
  for (std::size_t qi = 0; qi < queries; ++qi) of_group[std::size_t(query_group[qi])].push_back(qi);
  std::vector<long long> hist(queries * radix_bins);
  // Reused from call to call: a selection per fixed-point iteration should not fault in fresh pages.
  static thread_local std::vector<K> keys;
  static thread_local std::vector<int> grp;
  keys.resize(n);
  grp.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const auto vg = value_and_group(i);
    keys[i] = ordered_key<Real>(vg.first);
    grp[i] = vg.second;
  }
  const auto count = [&](const RadixDigit<K>& digit, const std::vector<K>& prefix, std::vector<long long>& total) {
    std::fill(hist.begin(), hist.end(), 0);
    for (std::size_t i = 0; i < n; ++i) {
      if (grp[i] < 0) continue;
      for (const std::size_t qi : of_group[std::size_t(grp[i])])
        if (digit.matches(keys[i], prefix[qi])) ++hist[qi * radix_bins + digit.of(keys[i])];
    }
    MPI_Allreduce(hist.data(), total.data(), int(hist.size()), MPI_LONG_LONG, MPI_SUM, comm);
  };
  const auto group_ranks = [&](const std::vector<long long>& total) {
    std::vector<unsigned long long> totals(groups, 0);
    for (std::size_t g = 0; g < groups; ++g)
      if (!of_group[g].empty())
        for (std::size_t b = 0; b < radix_bins; ++b) totals[g] += (unsigned long long)total[of_group[g][0] * radix_bins + b];
    return ranks(totals);
  };
  const std::vector<K> found = radix_select_keys<K>(queries, count, group_ranks);
  std::vector<Real> out(found.size());
  for (std::size_t qi = 0; qi < found.size(); ++qi) out[qi] = from_ordered_key<Real>(found[qi]);
  return out;
}

// Several selections at once: value v[i] belongs to group group[i] (or none if group[i] < 0),
// and for each group g the k[g]-th smallest value of the group over all ranks is returned (the
// group must hold more than k[g] values). Collective; every rank gets the same values.
template <class Real, class KeyFn>
std::vector<Real> select_kth_grouped(MPI_Comm comm, std::size_t n, const KeyFn& value_and_group,
                                     const std::vector<unsigned long long>& k) {
  std::vector<int> query_group(k.size());
  for (std::size_t g = 0; g < k.size(); ++g) query_group[g] = int(g);
  return radix_select<Real>(comm, n, value_and_group, k.size(), query_group,
                            [&k](const std::vector<unsigned long long>&) { return k; });
}

// The k-th smallest (0-based) of the values v[0..n) of all ranks together; k must be below the
// total count. Collective.
template <class Real>
Real select_kth(MPI_Comm comm, const Real* v, std::size_t n, unsigned long long k) {
  return select_kth_grouped<Real>(
      comm, n, [v](std::size_t i) { return std::pair<Real, int>(v[i], 0); }, {k})[0];
}

// The q-quantile of the values v[0..n) of all ranks (the value of rank ceil(q N) - 1 of the N
// values in increasing order), their largest value and N, in the rounds of one selection.
template <class Real>
struct QuantileOf {
  unsigned long long count = 0;
  Real value = 0, max = 0;
};
template <class Real>
QuantileOf<Real> select_quantile(MPI_Comm comm, const Real* v, std::size_t n, double q) {
  QuantileOf<Real> r;
  const std::vector<Real> found = radix_select<Real>(
      comm, n, [v](std::size_t i) { return std::pair<Real, int>(v[i], 0); }, 1, {0, 0},
      [&](const std::vector<unsigned long long>& totals) -> std::vector<unsigned long long> {
        r.count = totals[0];
        if (r.count == 0) return {};
        const auto at = (unsigned long long)std::ceil(q * double(r.count));
        return {std::min(r.count - 1, at > 0 ? at - 1 : 0), r.count - 1};
      });
  if (found.size() == 2) {
    r.value = found[0];
    r.max = found[1];
  }
  return r;
}

}  // namespace impsph::mpi
