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
//   global_max    the largest value (exact: max does not round).
#include <mpi.h>

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <type_traits>
#include <utility>
#include <vector>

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

// The ordered key of a float or double: unsigned, and key(a) < key(b) iff a < b (for non-NaN;
// NaNs order after +inf by sign bit pattern, -NaN before -inf).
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

// Several selections at once: value v[i] belongs to group group[i] (or none if group[i] < 0),
// and for each group g the k[g]-th smallest value of the group over all ranks is returned (the
// group must hold more than k[g] values). Collective; every rank gets the same values.
template <class Real, class KeyFn>
std::vector<Real> select_kth_grouped(MPI_Comm comm, std::size_t n, const KeyFn& value_and_group,
                                     std::vector<unsigned long long> k) {
  using K = KeyOf<Real>;
  constexpr int bits = int(8 * sizeof(K));
  // 11-bit digits: 3 rounds for float, 6 for double (each round is one allreduce that every
  // rank waits for; 2048 counts a group is still a small message).
  constexpr int radix = 11, bins = 1 << radix;
  const std::size_t groups = k.size();
  std::vector<K> prefix(groups, 0);
  std::vector<long long> hist(groups * bins), total(groups * bins);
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
  for (int done = 0; done < bits;) {
    const int width = std::min(radix, bits - done), shift = bits - done - width;
    std::fill(hist.begin(), hist.end(), 0);
    const K high = done ? K(~K(0) << (bits - done)) : K(0);
    const K digit_mask = K((K(1) << width) - 1);
    for (std::size_t i = 0; i < n; ++i) {
      const int g = grp[i];
      if (g < 0 || (keys[i] & high) != prefix[std::size_t(g)]) continue;
      ++hist[std::size_t(g) * bins + std::size_t((keys[i] >> shift) & digit_mask)];
    }
    MPI_Allreduce(hist.data(), total.data(), int(hist.size()), MPI_LONG_LONG, MPI_SUM, comm);
    for (std::size_t g = 0; g < groups; ++g) {
      unsigned long long below = 0;
      int b = 0;
      for (; b < (1 << width) - 1; ++b) {
        const auto c = (unsigned long long)total[g * bins + std::size_t(b)];
        if (below + c > k[g]) break;
        below += c;
      }
      k[g] -= below;
      prefix[g] |= K(K(b) << shift);
    }
    done += width;
  }
  std::vector<Real> out(groups);
  for (std::size_t g = 0; g < groups; ++g) out[g] = from_ordered_key<Real>(prefix[g]);
  return out;
}

// The k-th smallest (0-based) of the values v[0..n) of all ranks together; k must be below the
// total count. Collective.
template <class Real>
Real select_kth(MPI_Comm comm, const Real* v, std::size_t n, unsigned long long k) {
  return select_kth_grouped<Real>(
      comm, n, [v](std::size_t i) { return std::pair<Real, int>(v[i], 0); }, {k})[0];
}

}  // namespace impsph::mpi
