#pragma once
// The blocks of OpenMP's schedule(static), for loops that must split their work as the plain
// particle loops do (one contiguous block a thread), so that a particle's fields stay in the
// caches of the core that writes and reads them from pass to pass.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <utility>

#include <omp.h>

namespace impsph {

// [begin, end) of the n iterations that schedule(static) gives thread t of nt: equal blocks in
// thread order, the first n % nt of them one longer (as libgomp splits them).
inline std::pair<std::size_t, std::size_t> static_block(std::size_t n, std::size_t t, std::size_t nt) {
  const std::size_t q = n / nt, r = n % nt, begin = t * q + std::min(t, r);
  return {begin, begin + q + (t < r ? 1 : 0)};
}

// The calling thread's block of n, inside a parallel region.
inline std::pair<std::size_t, std::size_t> static_block(std::size_t n) {
  return static_block(n, std::size_t(omp_get_thread_num()), std::size_t(omp_get_num_threads()));
}

// The items of a sorted index array first[0, count) (e.g. the first particles of clusters) that
// start inside the calling thread's block of n particles.
inline std::pair<std::size_t, std::size_t> static_items(const std::uint32_t* first, std::size_t count, std::size_t n) {
  const auto [p_begin, p_end] = static_block(n);
  return {std::size_t(std::lower_bound(first, first + count, p_begin) - first),
          std::size_t(std::lower_bound(first, first + count, p_end) - first)};
}

}  // namespace impsph
