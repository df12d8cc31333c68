// Cell-list build + reorder: CellList::sort on a view of all particle fields (x, u, rho, m, vol, p).
//
// order:cell re-sorts particles that are already in cell order, as in a run, where the list is
// rebuilt after particles moved a fraction of h. order:random sorts a randomly ordered copy each
// iteration (restored outside the timer): the cost of the first sort, with scattered reads.
//
// ClusterList: the 2D SIMD sweep's cluster list (CellList::cluster_list, one SIMD batch of
// particles a cluster), built once after every sort of a run; the sort is outside the timer.
#include <algorithm>
#include <numeric>
#include <random>
#include <vector>

#include "common.hpp"
#include "impsph/cell_list.hpp"
#include "impsph/operators.hpp"
#include "impsph/wendland.hpp"

namespace impsph::bench {

namespace {

template <class Real, int Dim>
void cell_sort(benchmark::State& state, double n_nominal, bool random_order, int threads) {
  set_threads(threads);
  const int nx = lattice_side<Dim>(n_nominal);
  const double dx = 1.0 / nx;
  auto P = jittered_lattice<Real, Dim>(nx);
  const std::size_t n = P.n_total();
  const WendlandC2<Real, Dim> kernel(Real(2 * dx));
  CellListOptions<Real, Dim> opt;
  opt.radius = kernel.support;
  opt.skin = Real(0.25) * kernel.h;  // the driver's default skin
  CellList<Real, Dim> cells(opt);
  auto view = P.view();

  // Shuffled master copy for order:random; order:cell starts from one sort.
  std::vector<Real*> fields;
  for (int d = 0; d < Dim; ++d) fields.insert(fields.end(), {view.x[d], view.u[d]});
  fields.insert(fields.end(), {view.rho, view.m, view.vol, view.p});
  std::vector<std::vector<Real>> master;
  if (random_order) {
    std::vector<std::size_t> perm(n);
    std::iota(perm.begin(), perm.end(), std::size_t(0));
    std::shuffle(perm.begin(), perm.end(), std::mt19937(7));
    for (Real* f : fields) {
      std::vector<Real> m(n);
      for (std::size_t i = 0; i < n; ++i) m[i] = f[perm[i]];
      master.push_back(std::move(m));
    }
  } else {
    cells.sort(view);
  }
  auto restore = [&] {
    for (std::size_t k = 0; k < fields.size(); ++k) std::copy(master[k].begin(), master[k].end(), fields[k]);
  };
  if (random_order) restore();

  {
    InstructionRegion region;
    for (auto _ : state) {
      if (random_order) {
        state.PauseTiming();
        restore();
        state.ResumeTiming();
      }
      cells.sort(view);
      benchmark::DoNotOptimize(view.x[0][0]);
      benchmark::ClobberMemory();
    }
  }
  state.SetItemsProcessed(state.iterations() * std::int64_t(n));
  state.counters["particles_per_second"] = benchmark::Counter(double(n), benchmark::Counter::kIsIterationInvariantRate);
  state.counters["particles"] = double(n);
  state.counters["cells"] = double(cells.num_cells());
}

template <class Real, int Dim>
void cluster_list_build(benchmark::State& state, double n_nominal, int threads) {
  set_threads(threads);
  const int nx = lattice_side<Dim>(n_nominal);
  auto P = jittered_lattice<Real, Dim>(nx);
  const WendlandC2<Real, Dim> kernel(Real(2.0 / nx));
  CellListOptions<Real, Dim> opt;
  opt.radius = kernel.support;
  opt.skin = Real(0.25) * kernel.h;  // the driver's default skin
  CellList<Real, Dim> cells(opt);
  auto view = P.view();
  const std::size_t width = simd_width<Real>();
  // Warm up: the OpenMP pool, and the threads' candidate arrays, which the cluster list keeps
  // from build to build (a run's first build pays their pages once).
  for (int k = 0; k < 2; ++k) {
    cells.sort(view);
    benchmark::DoNotOptimize(cells.cluster_list(width).j.data());
  }
  double candidates = 0;
  {
    InstructionRegion region;
    for (auto _ : state) {
      state.PauseTiming();
      cells.sort(view);  // a sort drops the lists of the previous one
      state.ResumeTiming();
      candidates = double(cells.cluster_list(width).j.size());
    }
  }
  const double n = double(P.n_total());
  state.SetItemsProcessed(state.iterations() * std::int64_t(n));
  state.counters["particles_per_second"] = benchmark::Counter(n, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["particles"] = n;
  state.counters["candidates_per_cluster"] = candidates / double(cells.cluster_list(width).num_clusters());
}

template <class Real, int Dim>
void register_one(double n, bool random_order, int threads) {
  const std::string name = std::string("CellSort/real:") + real_name<Real>() + "/dim:" + std::to_string(Dim) +
                           "/n:" + std::to_string(long(n)) + "/order:" + (random_order ? "random" : "cell") +
                           "/omp:" + std::to_string(threads);
  add(name, [=](benchmark::State& s) { cell_sort<Real, Dim>(s, n, random_order, threads); });
}

}  // namespace

void register_cell_benchmarks() {
  for (int threads : {1, 2})
    add("ClusterList/real:float/dim:2/n:100000/omp:" + std::to_string(threads),
        [=](benchmark::State& s) { cluster_list_build<float, 2>(s, 1e5, threads); });
  for (double n : {1e4, 1e5, 1e6}) {
    for (int threads : {1, 2}) register_one<double, 2>(n, false, threads);
    register_one<double, 2>(n, true, 1);
  }
  for (double n : {1e4, 1e5, 1e6}) {
    for (int threads : {1, 2}) register_one<double, 3>(n, false, threads);
    register_one<double, 3>(n, true, 1);
  }
}

}  // namespace impsph::bench
