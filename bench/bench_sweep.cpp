// The fused gradient + divergence sweep, impsph::grad_div, scalar reference path vs SIMD path.
//
// Throughput is counted in useful pairs: ordered pairs i != j with |r_i - r_j| < 2h, the
// interactions that contribute. The cell list also hands the sweep candidates outside the support
// (cell edge 2h + skin, 3^Dim cells), which the SIMD path computes and masks off; the ratio
// useful / candidates is the cell list's efficiency, reported as useful_fraction.
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "common.hpp"
#include "impsph/cell_list.hpp"
#include "impsph/operators.hpp"
#include "impsph/pair_loop.hpp"
#include "impsph/simd_math.hpp"
#include "impsph/wendland.hpp"

namespace impsph::bench {

// FLOPs of the fused grad+div evaluator per candidate pair (detail::interact +
// WendlandC2::grad_factor + GradDivEvaluator::pair), counting add/sub/mul as 1, fma as 2, sqrt as
// 1, compare/select as 0. Breakdown in bench/README.md.
template <int Dim>
inline constexpr int distance_flops = Dim == 2 ? 5 : 8;  // dx and r2: all a scalar rejection costs
template <int Dim>
inline constexpr int pair_flops = Dim == 2 ? 25 : 33;    // distance + grad_factor (6) + pair (14 | 19)

namespace {

template <class Real, int Dim>
struct SweepCase {
  // tight: the lists of an implicit step's iterations, whose particles barely move: the list
  // skin at the driver's floor, skin/32 (particles/neighbourhood.hpp, "Lists").
  SweepCase(int nx, double hdx, bool tight)
      : P(jittered_lattice<Real, Dim>(nx)), out(P.n_owned()), kernel(Real(hdx / nx)), cells(options(kernel)) {
    auto v = P.view();
    cells.sort(v);
    if (tight) cells.set_list_skin(cells.options().skin / Real(32));
    count();
  }

  static CellListOptions<Real, Dim> options(const WendlandC2<Real, Dim>& k) {
    CellListOptions<Real, Dim> o;
    o.radius = k.support;
    o.skin = Real(0.25) * k.h;  // the driver's default skin
    return o;
  }

  // Useful pairs (i != j inside the support, with the sweep's own arithmetic for r2), candidates
  // (every j the scalar sweep looks at: the cell list's pair list of runs), and the lanes the SIMD
  // loop executes (its pair list of windows: W lanes each).
  void count() {
    const std::size_t W = simd_width<Real>();
    const Real r2max = kernel.support2();
    const auto& runs = cells.pair_list(1);
    const long long n = (long long)cells.n_owned();
    double u = 0, c = 0;
#pragma omp parallel for schedule(dynamic, 64) reduction(+ : u, c) num_threads(omp_get_num_procs())
    for (long long ii = 0; ii < n; ++ii) {
      const std::size_t i = std::size_t(ii);
      for (std::size_t k = runs.start[i]; k < runs.start[i + 1]; ++k) {
        const PairItem& it = runs.items[k];
        c += double(it.hi - it.lo);
        for (std::size_t j = std::size_t(it.j0) + it.lo; j < std::size_t(it.j0) + it.hi; ++j) {
          Real r2 = 0;
          for (int d = 0; d < Dim; ++d) {
            const Real dx = (P.x[d][i] - runs.shifts[it.shift][d]) - P.x[d][j];
            r2 = mul_add(dx, dx, r2);
          }
          if (r2 < r2max && i != j) u += 1;
        }
      }
    }
    useful = u;
    candidates = c;
    if (cells.n_total() < W)
      simd_lanes = c;
    else if constexpr (simd_traverses_clusters<Dim>)
      simd_lanes = double(cells.cluster_list(W).j.size() * W);
    else
      simd_lanes = double(cells.pair_list(W).items.size() * W);
  }

  ParticleArrays<Real, Dim> P;
  RateArrays<Real, Dim> out;
  WendlandC2<Real, Dim> kernel;
  CellList<Real, Dim> cells;
  double useful = 0, candidates = 0, simd_lanes = 0;
};

// One configuration at a time: benchmarks of the same configuration are registered together and
// share it; Google Benchmark calls a benchmark function several times while it sizes the run.
template <class Real, int Dim>
SweepCase<Real, Dim>& sweep_case(int nx, double hdx, bool tight) {
  static std::string key;
  static std::shared_ptr<void> slot;
  const std::string k = std::string(real_name<Real>()) + "/" + std::to_string(Dim) + "/" + std::to_string(nx) +
                        "/" + std::to_string(hdx) + "/" + simd_arch() + (tight ? "/tight" : "");
  if (k != key || !slot) {
    slot.reset();
    slot = std::make_shared<SweepCase<Real, Dim>>(nx, hdx, tight);
    key = k;
  }
  return *static_cast<SweepCase<Real, Dim>*>(slot.get());
}

template <class Real, int Dim, class Path>
void grad_div_sweep(benchmark::State& state, int nx, double hdx, int threads, bool tight = false) {
  constexpr bool simd = std::is_same<Path, SimdPath>::value;
  auto& c = sweep_case<Real, Dim>(nx, hdx, tight);
  set_threads(threads);
  const auto in = c.P.view();
  const auto out = c.out.view();
  grad_div(Path{}, c.cells, c.kernel, in, out);  // warm caches and the OpenMP pool
  {
    InstructionRegion region;
    for (auto _ : state) {
      grad_div(Path{}, c.cells, c.kernel, in, out);
      benchmark::ClobberMemory();
    }
  }
  using benchmark::Counter;
  const double n = double(c.P.n_owned());
  // Arithmetic the hardware does: SIMD computes every lane in full, the scalar path stops after
  // r2 outside the support (the self pair, inside, is computed in full too).
  const double executed = simd ? pair_flops<Dim> * c.simd_lanes
                               : distance_flops<Dim> * c.candidates +
                                     (pair_flops<Dim> - distance_flops<Dim>) * (c.useful + n);
  state.SetItemsProcessed(state.iterations() * std::int64_t(c.useful));
  state.counters["candidate_pairs_per_second"] = Counter(c.candidates, Counter::kIsIterationInvariantRate);
  state.counters["gflops"] = Counter(executed * 1e-9, Counter::kIsIterationInvariantRate);
  state.counters["useful_gflops"] = Counter(pair_flops<Dim> * c.useful * 1e-9, Counter::kIsIterationInvariantRate);
  state.counters["particles"] = n;
  state.counters["useful_per_particle"] = c.useful / n;
  state.counters["candidates_per_particle"] = c.candidates / n;
  state.counters["useful_fraction"] = c.useful / (simd ? c.simd_lanes : c.candidates);
}

std::string hdx_name(double hdx) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", hdx);
  return buf;
}

template <class Real, int Dim>
void register_config(double hdx) {
  for (double n : {1e4, 1e5, 1e6}) {
    const int nx = lattice_side<Dim>(n);
    for (bool simd : {false, true}) {
      if (!simd && n > 1e5) continue;  // the scalar reference at 1e6 only costs time
      for (int threads : {1, 2}) {
        const std::string name = std::string("GradDiv/path:") + (simd ? "simd" : "scalar") + "/real:" +
                                 real_name<Real>() + "/dim:" + std::to_string(Dim) + "/hdx:" + hdx_name(hdx) +
                                 "/n:" + std::to_string(long(n)) + "/omp:" + std::to_string(threads);
        if (simd)
          add(name, [=](benchmark::State& s) { grad_div_sweep<Real, Dim, SimdPath>(s, nx, hdx, threads); });
        else
          add(name, [=](benchmark::State& s) { grad_div_sweep<Real, Dim, ScalarPath>(s, nx, hdx, threads); });
      }
    }
  }
  // The SIMD sweep with the tight lists of an implicit step's iterations, at N = 1e5.
  const int nx = lattice_side<Dim>(1e5);
  for (int threads : {1, 2})
    add(std::string("GradDiv/path:simd/real:") + real_name<Real>() + "/dim:" + std::to_string(Dim) + "/hdx:" +
            hdx_name(hdx) + "/n:100000/lists:tight/omp:" + std::to_string(threads),
        [=](benchmark::State& s) { grad_div_sweep<Real, Dim, SimdPath>(s, nx, hdx, threads, true); });
}

}  // namespace

void register_sweep_benchmarks() {
  register_config<float, 2>(2.0);
  register_config<double, 2>(2.0);
  register_config<float, 3>(1.3);
  register_config<double, 3>(1.3);
  register_config<float, 3>(2.0);
  register_config<double, 3>(2.0);
}

}  // namespace impsph::bench
