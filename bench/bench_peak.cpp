// PeakFma: the machine's fused multiply-add peak on the arch the sweeps dispatch to (simd_arch()),
// so that tools/bench.py targets can state each sweep's useful GFLOP/s as a fraction of it.
#include <omp.h>

#include <string>

#include "common.hpp"
#include "impsph/operators.hpp"
#include "impsph/simd_arch.hpp"

namespace impsph::bench {

template <class Arch, class Real>
double peak_fma(long n);  // peak_simd.cpp, one instantiation per arch

namespace {

constexpr long rounds = 20'000'000;  // 12 FMAs of a batch each: ~0.1 s per thread
constexpr int chains = 12;

template <class Real>
double run_peak(long n) {
  return with_simd_arch([n](auto arch) { return peak_fma<decltype(arch), Real>(n); });
}

template <class Real>
void peak(benchmark::State& state, int threads) {
  set_threads(threads);
  double sink = 0;
  for (auto _ : state) {
#pragma omp parallel num_threads(threads) reduction(+ : sink)
    sink += run_peak<Real>(rounds);
    benchmark::DoNotOptimize(sink);
  }
  const double flops = 2.0 * chains * double(rounds) * double(simd_width<Real>()) * threads;
  state.counters["gflops"] = benchmark::Counter(flops * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
  state.SetItemsProcessed(state.iterations() * std::int64_t(flops));
}

}  // namespace

void register_peak_benchmarks() {
  for (int threads : {1, 2}) {
    const std::string tail = "/omp:" + std::to_string(threads);
    add("PeakFma/real:float" + tail, [=](benchmark::State& s) { peak<float>(s, threads); });
    add("PeakFma/real:double" + tail, [=](benchmark::State& s) { peak<double>(s, threads); });
  }
}

}  // namespace impsph::bench
