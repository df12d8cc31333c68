// PeakFma: the machine's fused multiply-add peak on the arch the sweeps dispatch to (simd_arch()),
// so that tools/bench.py targets can state each sweep's useful GFLOP/s as a fraction of it; Triad:
// its memory bandwidth, for the sparse products.
#include <omp.h>

#include <string>
#include <vector>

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

// STREAM's triad a = b + s c on arrays far larger than the caches: the memory bandwidth that
// tools/bench.py targets states the preconditioner's sparse products against. Bytes as STREAM
// counts them (24 a element: b and c read, a written).
void triad(benchmark::State& state, int threads) {
  set_threads(threads);
  const long n = 1L << 24;  // 3 x 128 MiB
  const std::size_t len = std::size_t(n);
  std::vector<double> va(len), vb(len), vc(len);
  double *pa = va.data(), *pb = vb.data(), *pc = vc.data();
#pragma omp parallel for schedule(static)  // first touch by the threads that stream them
  for (long i = 0; i < n; ++i) {
    pa[i] = 0;
    pb[i] = 1;
    pc[i] = 2;
  }
  const double s = 3;
  for (auto _ : state) {
#pragma omp parallel for schedule(static)
    for (long i = 0; i < n; ++i) pa[i] = pb[i] + s * pc[i];
    benchmark::ClobberMemory();
  }
  state.counters["bytes_per_second"] =
      benchmark::Counter(24.0 * double(n), benchmark::Counter::kIsIterationInvariantRate);
  state.SetBytesProcessed(state.iterations() * std::int64_t(24) * n);
}

}  // namespace

void register_peak_benchmarks() {
  for (int threads : {1, 2}) {
    const std::string tail = "/omp:" + std::to_string(threads);
    add("PeakFma/real:float" + tail, [=](benchmark::State& s) { peak<float>(s, threads); });
    add("PeakFma/real:double" + tail, [=](benchmark::State& s) { peak<double>(s, threads); });
    add("Triad/real:double" + tail, [=](benchmark::State& s) { triad(s, threads); });
  }
}

}  // namespace impsph::bench
