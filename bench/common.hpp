#pragma once
// Shared pieces of the impsph benchmarks: registration with the suite-wide settings, OpenMP
// thread control, the jittered lattice, and the instruction-count region markers.
#include <benchmark/benchmark.h>
#include <omp.h>

#include <cmath>
#include <cstddef>
#include <functional>
#include <random>
#include <string>

#include "impsph/particles.hpp"

#if IMPSPH_BENCH_CALLGRIND
#include <valgrind/callgrind.h>
#endif

namespace impsph::bench {

// Fixed iteration count for every benchmark (0: Google Benchmark's own choice). Set by
// --impsph_iterations=N; the instruction-count mode needs it so that counts are comparable.
inline long& fixed_iterations() {
  static long n = 0;
  return n;
}

// Registers one benchmark with the suite's common settings. Every benchmark runs OpenMP code, and
// Google Benchmark's CPU time counts only the main thread, so all use wall-clock time: rates
// (items_per_second, kIsRate counters) are then per wall-clock second.
inline benchmark::internal::Benchmark* add(const std::string& name, std::function<void(benchmark::State&)> fn) {
  auto* b = benchmark::RegisterBenchmark(name.c_str(), [fn](benchmark::State& s) { fn(s); });
  b->UseRealTime()->Unit(benchmark::kMillisecond);
  if (fixed_iterations() > 0) b->Iterations(fixed_iterations());
  return b;
}

inline void set_threads(int n) { omp_set_num_threads(n); }

template <class Real>
const char* real_name() {
  return sizeof(Real) == 4 ? "float" : "double";
}

// Marks the timed loop for callgrind (tools/bench.py instructions): the statistics are zeroed
// when it starts and dumped when it ends, so set-up is not counted. The dump holds all threads.
struct InstructionRegion {
  InstructionRegion() {
#if IMPSPH_BENCH_CALLGRIND
    CALLGRIND_ZERO_STATS;
#endif
  }
  ~InstructionRegion() {
#if IMPSPH_BENCH_CALLGRIND
    CALLGRIND_DUMP_STATS_AT("impsph_bench timed loop");
#endif
  }
};

// Side of the lattice whose nx^Dim particles come closest to n.
template <int Dim>
int lattice_side(double n) {
  return int(std::lround(std::pow(n, 1.0 / Dim)));
}

// nx^Dim particles on a lattice of spacing dx = 1/nx in the unit box, each displaced by up to
// jitter * dx per axis (fixed seed: every run sees the same configuration), with random p and u
// and V = dx^Dim.
template <class Real, int Dim>
ParticleArrays<Real, Dim> jittered_lattice(int nx, double jitter = 0.2, unsigned seed = 12345) {
  std::size_t n = 1;
  for (int d = 0; d < Dim; ++d) n *= std::size_t(nx);
  ParticleArrays<Real, Dim> P(n);
  const double dx = 1.0 / nx;
  std::mt19937 gen(seed);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  for (std::size_t q = 0; q < n; ++q) {
    std::size_t rest = q;
    for (int d = 0; d < Dim; ++d) {
      const double i = double(rest % std::size_t(nx));
      rest /= std::size_t(nx);
      P.x[d][q] = Real((i + 0.5 + jitter * uni(gen)) * dx);
      P.u[d][q] = Real(uni(gen));
    }
    P.p[q] = Real(uni(gen));
    P.rho[q] = Real(1);
    P.m[q] = Real(std::pow(dx, Dim));
  }
  P.update_volumes();
  return P;
}

void register_cell_benchmarks();
void register_sweep_benchmarks();
void register_peak_benchmarks();
void register_imp_benchmarks();
void register_precond_benchmarks();

}  // namespace impsph::bench
