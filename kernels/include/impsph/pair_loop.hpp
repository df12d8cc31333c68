#pragma once
// The neighbour traversal, written once. A policy selects the value type of the pair arithmetic:
// ScalarPolicy<Real> (plain Real, one candidate at a time: the reference path) or
// SimdPolicy<Arch, Real> (an xsimd batch of Arch: W consecutive candidates at a time). The
// kernel (wendland.hpp documents its interface) and the pair evaluator (evaluators.hpp) are
// template parameters too, so any kernel and any pair physics run through the same loop.
//
// The loop walks the cell list's pair list (cell_list.hpp, "Pair list"): for every owned
// particle i a flat list of items, each a window of W consecutive candidates (lanes outside the
// item's [lo, hi) masked off; the policy's scalar tail: systems smaller than one batch run the
// scalar policy) or, for the scalar policy, a run of candidates. Parallel over owned particles
// (OpenMP); each i owns its sums (no Newton's-third-law halving, no atomics), accumulated in the
// fixed order of its items, so the result does not depend on the thread count or the schedule.
// Ghosts [n_owned, n_total) are candidates like any particle but get no output.
//
// Reading: a window reads W consecutive particles of every j field, all inside [0, n_total);
// nothing is read past n_total and no padding is needed.
//
// In 2D the SIMD policy walks the cluster list instead (traverse_clusters below): W particles i
// in the lanes, each candidate broadcast; the same fixed order per particle, so the same
// independence of the thread count.
#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <type_traits>

#include <xsimd/xsimd.hpp>

#include "impsph/cell_list.hpp"
#include "impsph/simd_math.hpp"
#include "impsph/static_schedule.hpp"

namespace impsph {

// Positions of all particles, one pointer per axis. A named alias so that Dim (an int) is deduced
// from the cell list, never from std::array's size_t parameter.
template <class Real, int Dim>
using PositionArrays = typename std::enable_if<true, std::array<const Real*, std::size_t(Dim)>>::type;

// Plain Real, one candidate at a time. Tag only makes instantiations distinct: the scalar tail of
// a SIMD arch's sweep is compiled with that arch's flags and must not be merged (same symbol)
// with the baseline scalar path.
template <class Real, class Tag = void>
struct ScalarPolicy {
  using tag_type = Tag;
  using value_type = Real;
  static constexpr std::size_t width = 1;
};

// An xsimd batch of Arch: W = batch size consecutive candidates at a time.
template <class Arch, class Real>
struct SimdPolicy {
  using arch_type = Arch;
  using value_type = xsimd::batch<Real, Arch>;
  static constexpr std::size_t width = value_type::size;
};

template <class Policy>
struct ScalarTag {
  using type = void;
};
template <class Real, class Tag>
struct ScalarTag<ScalarPolicy<Real, Tag>> {
  using type = Tag;
};

namespace detail {

// One candidate j (scalar T) or W consecutive candidates (batch T). keep masks off lanes that
// must not count (outside the item's [lo, hi)); the support mask does the rest.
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
  } else if constexpr (std::is_same<Keep, bool>::value) {  // every lane counts
    const T f = xsimd::select(r2 < r2max, kernel.grad_factor(r2), T(0));
    ev.pair(ci, load, j, dx, f, acc);
  } else {
    const T f = xsimd::select((r2 < r2max) && keep, kernel.grad_factor(r2), T(0));
    ev.pair(ci, load, j, dx, f, acc);
  }
}

template <class Real, class T, class Tag>
struct Loader {
  T operator()(const Real* f, std::size_t j) const {
    if constexpr (std::is_floating_point<T>::value)
      return f[j];
    else
      return T::load_unaligned(f + j);
  }
};

// Candidate j broadcast to every lane (the cluster traversal: lanes are particles i).
template <class Real, class T, class Tag>
struct BroadcastLoader {
  T operator()(const Real* f, std::size_t j) const { return T(f[j]); }
};

}  // namespace detail

// Whether the SIMD traversal of Dim dimensions runs over the cluster list (lanes are W particles
// i, candidates broadcast) rather than over the pair list (lanes are W candidates j, one particle
// i at a time): in 2D a particle has only a few windows, and its lane sums and loop exit cost as
// much as they do; in 3D the clusters' candidate sets are too large (measured:
// docs/bench_history.md, "Cluster traversal (2D)").
template <int Dim>
inline constexpr bool simd_traverses_clusters = Dim == 2;

// The cluster traversal (cell_list.hpp, "Cluster list"): a batch of W consecutive particles
// against every candidate of their cluster, in the list's fixed order. Lanes beyond the cluster
// (a short cluster, or the window moved back to stay inside [0, n_total)) are computed against
// the wrong candidates and dropped.
template <class Policy, class Real, int Dim, class Kernel, class Evaluator>
void traverse_clusters(const CellList<Real, Dim>& cells, const Kernel& kernel, const PositionArrays<Real, Dim>& x,
                       const Evaluator& ev) {
  using T = typename Policy::value_type;
  constexpr std::size_t W = Policy::width;
  constexpr int NC = Evaluator::n_centre;
  constexpr int NA = Evaluator::n_acc;
  const ClusterList<Real, Dim>& list = cells.cluster_list(W);
  const detail::BroadcastLoader<Real, T, Policy> load;
  const T r2max(kernel.support2());
  const auto cf = ev.centre_fields();
  const std::uint32_t* first = list.first.data();
  const std::uint32_t* group_start = list.group_start.data();
  const ClusterGroup* groups = list.groups.data();
  const std::uint32_t* cand = list.j.data();
  const auto& shifts = list.shifts;
  const std::size_t n_total = cells.n_total();
  const std::size_t nclusters = list.num_clusters();
#pragma omp parallel
  {
    // Each thread takes the clusters of the particles that schedule(static) gives it in the
    // passes over particles around a sweep (the IMP's mid state and residuals, the solvers), so
    // that a particle's fields stay in the caches of one core (faster than clusters handed out
    // dynamically: docs/architecture.md, "Threads").
    const auto [c_begin, c_end] = static_items(first, nclusters, cells.n_owned());
    for (std::size_t c = c_begin; c < c_end; ++c) {
      const std::size_t i0 = first[c], i1 = first[c + 1];
      const std::size_t lane0 = std::min(i0, n_total - W);
      std::array<T, Dim> xc;
      for (int d = 0; d < Dim; ++d) xc[d] = T::load_unaligned(x[d] + lane0);
      std::array<T, NC> ci;
      for (int k = 0; k < NC; ++k) ci[k] = T::load_unaligned(cf[k] + lane0);
      std::array<T, NA> acc;
      acc.fill(T(Real(0)));
      for (std::uint32_t g = group_start[c]; g < group_start[c + 1]; ++g) {
        const ClusterGroup grp = groups[g];
        std::array<T, Dim> xi;
        for (int d = 0; d < Dim; ++d) xi[d] = xc[d] - T(shifts[grp.shift][d]);
        for (std::uint32_t k = grp.begin; k < grp.end; ++k)
          detail::interact<Real, Dim>(kernel, x, xi, ci, ev, load, cand[k], acc, r2max, true);
      }
      alignas(64) Real sums[NA][W];
      for (int k = 0; k < NA; ++k) acc[k].store_aligned(sums[k]);
      for (std::size_t i = i0; i < i1; ++i) {
        std::array<Real, NA> out;
        for (int k = 0; k < NA; ++k) out[k] = sums[k][i - lane0];
        ev.finish(i, out);
      }
    }
  }
}

// The traversal: evaluator ev for every owned particle against its candidates, with Policy's
// value type. x are the positions of the sweep (sorted like the cell list; they may have moved
// within skin/2 of the last sort's).
template <class Policy, class Real, int Dim, class Kernel, class Evaluator>
void traverse(const CellList<Real, Dim>& cells, const Kernel& kernel, const PositionArrays<Real, Dim>& x,
              const Evaluator& ev) {
  using T = typename Policy::value_type;
  constexpr std::size_t W = Policy::width;
  constexpr int NC = Evaluator::n_centre;
  constexpr int NA = Evaluator::n_acc;
  if (cells.n_owned() == 0) return;
  if constexpr (W > 1) {
    if (cells.n_total() < W)  // the scalar tail: fewer particles than one batch
      return traverse<ScalarPolicy<Real, typename Policy::arch_type>>(cells, kernel, x, ev);
    if constexpr (simd_traverses_clusters<Dim>) return traverse_clusters<Policy>(cells, kernel, x, ev);
  }
  const PairList<Real, Dim>& list = cells.pair_list(W);
  using Tag = std::conditional_t<(W > 1), Policy, typename ScalarTag<Policy>::type>;
  const detail::Loader<Real, T, Tag> load;
  const T r2max(kernel.support2());
  T lanes(Real(0));
  if constexpr (W > 1) {
    alignas(64) Real lane_index[W];
    for (std::size_t l = 0; l < W; ++l) lane_index[l] = Real(l);
    lanes = T::load_unaligned(lane_index);
  }
  const auto cf = ev.centre_fields();
  const std::size_t* start = list.start.data();
  const PairItem* items = list.items.data();
  const auto& shifts = list.shifts;
  const long long n = (long long)cells.n_owned();
  // Dynamic, unlike traverse_clusters: static blocks made the 3D sweep slower on 2 threads and
  // gained nothing in a 3D IMP run (docs/bench_history.md, "The driver's passes").
#pragma omp parallel for schedule(dynamic, 256)
  for (long long ii = 0; ii < n; ++ii) {
    const std::size_t i = std::size_t(ii);
    std::array<T, NC> ci;
    for (int k = 0; k < NC; ++k) ci[k] = T(cf[k][i]);
    std::array<T, NA> acc;
    acc.fill(T(Real(0)));
    for (std::size_t k = start[i]; k < start[i + 1]; ++k) {
      const PairItem it = items[k];
      std::array<T, Dim> xi;
      for (int d = 0; d < Dim; ++d) xi[d] = T(x[d][i] - shifts[it.shift][d]);
      if constexpr (W == 1) {
        for (std::size_t j = std::size_t(it.j0) + it.lo, je = std::size_t(it.j0) + it.hi; j < je; ++j)
          detail::interact<Real, Dim>(kernel, x, xi, ci, ev, load, j, acc, r2max, true);
      } else {
        const auto keep = (lanes >= T(Real(it.lo))) && (lanes < T(Real(it.hi)));
        detail::interact<Real, Dim>(kernel, x, xi, ci, ev, load, it.j0, acc, r2max, keep);
      }
    }
    std::array<Real, NA> out;
    for (int k = 0; k < NA; ++k) out[k] = lane_sum(acc[k]);
    ev.finish(i, out);
  }
}

// Scalar reference sweep (kept for source compatibility: traverse<ScalarPolicy<Real>>).
template <class Real, int Dim, class Kernel, class Evaluator>
void sweep_scalar(const CellList<Real, Dim>& cells, const Kernel& kernel, const PositionArrays<Real, Dim>& x,
                  const Evaluator& ev) {
  traverse<ScalarPolicy<Real>>(cells, kernel, x, ev);
}

// SIMD sweep for one architecture, as a functor templated on the arch (xsimd's dispatch
// pattern): compiled once per arch with that arch's flags (sweep.hpp), picked at run time.
struct SimdSweep {
  template <class Arch, class Real, int Dim, class Kernel, class Evaluator>
  void operator()(Arch, const CellList<Real, Dim>& cells, const Kernel& kernel,
                  const PositionArrays<Real, Dim>& x, const Evaluator& ev) const;
};

template <class Arch, class Real, int Dim, class Kernel, class Evaluator>
void SimdSweep::operator()(Arch, const CellList<Real, Dim>& cells, const Kernel& kernel,
                           const PositionArrays<Real, Dim>& x, const Evaluator& ev) const {
  traverse<SimdPolicy<Arch, Real>>(cells, kernel, x, ev);
}

}  // namespace impsph
