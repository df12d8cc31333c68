// impsph_bench: every Google Benchmark flag works (--benchmark_filter, --benchmark_out=FILE
// --benchmark_out_format=json, --benchmark_repetitions, ...), plus
//   --impsph_iterations=N   run every benchmark for exactly N iterations (instruction counting)
// The JSON context gets the SIMD arch the sweeps dispatch to, the CPU model and the OpenMP limit.
#include <omp.h>

#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <string>

#include "common.hpp"
#include "impsph/operators.hpp"

namespace {

std::string cpu_model() {
  std::ifstream f("/proc/cpuinfo");
  for (std::string line; std::getline(f, line);) {
    if (line.rfind("model name", 0) != 0) continue;
    const auto colon = line.find(':');
    if (colon != std::string::npos) return line.substr(line.find_first_not_of(" \t", colon + 1));
  }
  return "unknown";
}

// Removes --impsph_iterations=N from argv (Google Benchmark rejects flags it does not know).
bool take_own_flags(int& argc, char** argv) {
  const char* flag = "--impsph_iterations=";
  int out = 1;
  for (int i = 1; i < argc; ++i) {
    if (std::strncmp(argv[i], flag, std::strlen(flag)) == 0) {
      char* end = nullptr;
      const long n = std::strtol(argv[i] + std::strlen(flag), &end, 10);
      if (*end != '\0' || n < 1) {
        std::cerr << "impsph_bench: " << argv[i] << ": expected a positive integer\n";
        return false;
      }
      impsph::bench::fixed_iterations() = n;
    } else {
      argv[out++] = argv[i];
    }
  }
  argc = out;
  argv[argc] = nullptr;
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  if (!take_own_flags(argc, argv)) return 2;
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 2;
  benchmark::AddCustomContext("simd_arch", impsph::simd_arch());
  benchmark::AddCustomContext("simd_width_float", std::to_string(impsph::simd_width<float>()));
  benchmark::AddCustomContext("cpu_model", cpu_model());
  benchmark::AddCustomContext("omp_max_threads", std::to_string(omp_get_max_threads()));
  if (impsph::bench::fixed_iterations() > 0)
    benchmark::AddCustomContext("fixed_iterations", std::to_string(impsph::bench::fixed_iterations()));
  impsph::bench::register_cell_benchmarks();
  impsph::bench::register_sweep_benchmarks();
  impsph::bench::register_peak_benchmarks();
#if IMPSPH_BENCH_DRIVER
  impsph::bench::register_imp_benchmarks();
  impsph::bench::register_precond_benchmarks();
#endif
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
