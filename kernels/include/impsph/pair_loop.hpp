#pragma once
// The neighbour loop, written once and instantiated with a kernel and a pair evaluator.
//
// Parallel over cells (OpenMP); each owned particle i owns its sums (full neighbour loop, no
// Newton's-third-law halving), so there are no atomics and the result does not depend on the
// thread count or the schedule. The SIMD loop takes W consecutive j at a time; a range's tail
// reloads the last W particles of the range with the already-done lanes masked off, so nothing
// is read past the range's end and no padding is needed.
#include <array>
#include <cstddef>
#include <limits>
#include <type_traits>
#include <vector>

#include <xsimd/xsimd.hpp>

#include "impsph/cell_list.hpp"

namespace impsph {

// Positions of all particles, one pointer per axis. A named alias so that Dim (an int) is deduced
// from the cell list, never from std::array's size_t parameter.
template <class Real, int Dim>
using PositionArrays = typename std::enable_if<true, std::array<const Real*, std::size_t(Dim)>>::type;

namespace detail {

// One candidate j (scalar T) or W consecutive candidates (batch T). keep masks off lanes that
// must not count (a range tail's already-done lanes); the support mask does the rest.
template <class Real, int Dim, class Kernel, class Evaluator, class T, class Load, class Keep>
inline void interact(const Kernel& kernel, const std::array<const Real*, Dim>& x,
                     const std::array<T, Dim>& xi, const std::array<T, Evaluator::n_centre>& ci,
                     const Evaluator& ev, const Load& load, std::size_t j,
                     std::array<T, Evaluator::n_acc>& acc, const T& r2max, const Keep& keep) {
  std::array<T, Dim> dx;
  dx[0] = xi[0] - load(x[0], j);
  T r2 = dx[0] * dx[0];
  for (int d = 1; d < Dim; ++d) {
    dx[d] = xi[d] - load(x[d], j);
    r2 = mul_add(dx[d], dx[d], r2);
  }
  if constexpr (std::is_floating_point<T>::value) {
    if (!(r2 < r2max)) return;
    ev.pair(ci, load, j, dx, kernel.grad_factor(r2), acc);
  } else {
    const T f = xsimd::select((r2 < r2max) && keep, kernel.grad_factor(r2), T(0));
    ev.pair(ci, load, j, dx, f, acc);
  }
}

// Plain scalar loop over one range (reference path, and SIMD tails shorter than a batch).
template <class Real, int Dim, class Kernel, class Evaluator>
inline void scalar_range(const Kernel& kernel, const std::array<const Real*, Dim>& x,
                         const std::array<Real, Dim>& xi, const std::array<Real, Evaluator::n_centre>& ci,
                         const Evaluator& ev, std::size_t begin, std::size_t end,
                         std::array<Real, Evaluator::n_acc>& acc) {
  const auto load = [](const Real* f, std::size_t j) { return f[j]; };
  const Real r2max = kernel.support2();
  for (std::size_t j = begin; j < end; ++j)
    interact<Real, Dim>(kernel, x, xi, ci, ev, load, j, acc, r2max, true);
}

}  // namespace detail

// Scalar reference sweep: one j at a time, no SIMD.
template <class Real, int Dim, class Kernel, class Evaluator>
void sweep_scalar(const CellList<Real, Dim>& cells, const Kernel& kernel,
                  const PositionArrays<Real, Dim>& x, const Evaluator& ev) {
  const long long ncells = (long long)cells.num_cells();
#pragma omp parallel
  {
    std::vector<CellRange<Real, Dim>> ranges;
    ranges.reserve(cells.max_ranges());
    std::vector<typename CellList<Real, Dim>::Clipper> clippers;
    clippers.reserve(cells.max_ranges());
#pragma omp for schedule(dynamic, 16)
    for (long long c = 0; c < ncells; ++c) {
      const auto [ib, ie] = cells.owned_particles(std::size_t(c));
      if (ib == ie) continue;
      cells.candidate_ranges(std::size_t(c), ranges);
      clippers.clear();
      for (const auto& r : ranges) clippers.emplace_back(cells, r);
      const auto cf = ev.centre_fields();
      for (std::size_t i = ib; i < ie; ++i) {
        std::array<Real, Evaluator::n_centre> ci;
        for (int k = 0; k < Evaluator::n_centre; ++k) ci[k] = cf[k][i];
        std::array<Real, Evaluator::n_acc> acc{};
        for (std::size_t k = 0; k < ranges.size(); ++k) {
          const auto& r = ranges[k];
          std::array<Real, Dim> xi;
          for (int d = 0; d < Dim; ++d) xi[d] = x[d][i] - r.shift[d];
          const auto [jb, je] = clippers[k](i);
          detail::scalar_range<Real, Dim>(kernel, x, xi, ci, ev, jb, je, acc);
        }
        ev.finish(i, acc);
      }
    }
  }
}

// SIMD sweep for one architecture, as a functor templated on the arch (xsimd's dispatch pattern):
// the library compiles it once per arch with that arch's flags and picks one at run time.
struct SimdSweep {
  template <class Arch, class Real, int Dim, class Kernel, class Evaluator>
  void operator()(Arch, const CellList<Real, Dim>& cells, const Kernel& kernel,
                  const PositionArrays<Real, Dim>& x, const Evaluator& ev) const;
};

template <class Arch, class Real, int Dim, class Kernel, class Evaluator>
void SimdSweep::operator()(Arch, const CellList<Real, Dim>& cells, const Kernel& kernel,
                           const PositionArrays<Real, Dim>& x, const Evaluator& ev) const {
  using B = xsimd::batch<Real, Arch>;
  constexpr std::size_t W = B::size;
  constexpr int NC = Evaluator::n_centre;
  constexpr int NA = Evaluator::n_acc;
  alignas(64) Real lane_index[W];
  for (std::size_t l = 0; l < W; ++l) lane_index[l] = Real(l);
  const B lanes = B::load_unaligned(lane_index);
  const B r2max(kernel.support2());
  const auto all_lanes = lanes >= B(Real(0));
  const auto load = [](const Real* f, std::size_t j) { return B::load_unaligned(f + j); };
  const long long ncells = (long long)cells.num_cells();

#pragma omp parallel
  {
    std::vector<CellRange<Real, Dim>> ranges;
    ranges.reserve(cells.max_ranges());
    std::vector<typename CellList<Real, Dim>::Clipper> clippers;
    clippers.reserve(cells.max_ranges());
#pragma omp for schedule(dynamic, 16)
    for (long long c = 0; c < ncells; ++c) {
      const auto [ib, ie] = cells.owned_particles(std::size_t(c));
      if (ib == ie) continue;
      cells.candidate_ranges(std::size_t(c), ranges);
      clippers.clear();
      for (const auto& r : ranges) clippers.emplace_back(cells, r);
      const auto cf = ev.centre_fields();
      for (std::size_t i = ib; i < ie; ++i) {
        std::array<B, NC> ci;
        std::array<Real, NC> ci_s;
        for (int k = 0; k < NC; ++k) {
          ci_s[k] = cf[k][i];
          ci[k] = B(ci_s[k]);
        }
        std::array<B, NA> acc;
        acc.fill(B(Real(0)));
        std::array<Real, NA> tail{};
        for (std::size_t k = 0; k < ranges.size(); ++k) {
          const auto& r = ranges[k];
          std::array<B, Dim> xi;
          std::array<Real, Dim> xi_s;
          for (int d = 0; d < Dim; ++d) {
            xi_s[d] = x[d][i] - r.shift[d];
            xi[d] = B(xi_s[d]);
          }
          const auto [jb, je] = clippers[k](i);
          std::size_t j = jb;
          for (; j + W <= je; j += W)
            detail::interact<Real, Dim>(kernel, x, xi, ci, ev, load, j, acc, r2max, all_lanes);
          if (j == je) continue;
          if (je >= W) {
            // Last W particles of the range; lanes before j were done above or lie before the
            // range, and are masked off.
            const std::size_t j0 = je - W;
            const auto todo = lanes >= B(Real(j - j0));
            detail::interact<Real, Dim>(kernel, x, xi, ci, ev, load, j0, acc, r2max, todo);
          } else {
            detail::scalar_range<Real, Dim>(kernel, x, xi_s, ci_s, ev, j, je, tail);
          }
        }
        std::array<Real, NA> out;
        for (int k = 0; k < NA; ++k) out[k] = lane_sum(acc[k]) + tail[k];
        ev.finish(i, out);
      }
    }
  }
}

}  // namespace impsph
