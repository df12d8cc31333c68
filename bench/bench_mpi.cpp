// impsph_bench_mpi: the IMP iterations of bench_imp.cpp distributed over the ranks of mpirun,
//   mpirun -np R build/bench/impsph_bench_mpi [--benchmark_out=res.json ...]
// with OMP_NUM_THREADS threads per rank. Every rank runs the same fixed number of steps (the ranks
// meet in every sweep's halo exchange and every reduction, so Google Benchmark's own choice of
// iterations, made per process, would leave them at different points); rank 0 reports.
//
// MpiImpIterations/real:float/dim:2/nx/n/k/ranks/omp: one IMP step per iteration, k = 20 fixed-point
// iterations each, as ImpIterations. Counters (over all ranks): iterations_per_second,
// halo_bytes_per_sweep and halo_messages_per_sweep (sent by all ranks in one sweep's refresh),
// ghost_fraction (ghosts over owned particles), exchange_fraction (the share of the wall time
// the slowest rank spent in refreshes), exchange_us_per_sweep (that time per sweep).
#include <chrono>
#include <cstring>
#include <string>
#include <vector>

#include "imp_run.hpp"
#include "particles/distribution.hpp"

namespace impsph::bench {
namespace {

template <class Real>
void mpi_iterations(benchmark::State& state, int nx, int k) {
  ImpactRun<Real> run(fixed_iterations_config(nx, k));
  const Communicator& comm = run.run.particles.comm();
  long iters = 0, sweeps = 0;
  HaloCounters before;
  if (const auto* D = run.run.particles.distribution()) before = D->counters();
  const auto t0 = std::chrono::steady_clock::now();
  run_steps(state, run, iters, sweeps);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  using benchmark::Counter;
  state.SetItemsProcessed(iters);
  state.counters["iterations_per_second"] = Counter(double(iters), Counter::kIsRate);
  state.counters["iters_per_step"] = state.iterations() ? double(iters) / double(state.iterations()) : 0.0;
  state.counters["particles"] = double(comm.sum((long long)run.run.particles.size()));
  state.counters["ranks"] = comm.size();
  const auto* D = run.run.particles.distribution();
  if (!D) return;
  const HaloCounters& c = D->counters();
  const double refreshes = double(c.refreshes - before.refreshes);
  double v[4] = {(c.bytes_total - before.bytes_total) / refreshes, 0, double(c.ghosts),
                 double(run.run.particles.size())};
  v[1] = double(c.messages);
  comm.sum(v, 4);
  const double exchange = comm.max(c.exchange_seconds - before.exchange_seconds);
  state.counters["halo_bytes_per_sweep"] = v[0];
  state.counters["halo_messages_per_sweep"] = v[1];
  state.counters["ghost_fraction"] = v[2] / v[3];
  state.counters["exchange_fraction"] = exchange / wall;
  state.counters["exchange_us_per_sweep"] = 1e6 * exchange / refreshes;
}

// Discards everything: the report is rank 0's.
class Silent final : public benchmark::BenchmarkReporter {
 public:
  bool ReportContext(const Context&) override { return true; }
  void ReportRuns(const std::vector<Run>&) override {}
};

}  // namespace
}  // namespace impsph::bench

int main(int argc, char** argv) {
  using namespace impsph;
  start_parallel(argc, argv);
  const Communicator& comm = world();
  // Only rank 0 may write --benchmark_out.
  std::vector<char*> args;
  for (int i = 0; i < argc; ++i)
    if (comm.root() || std::strncmp(argv[i], "--benchmark_out", 15) != 0) args.push_back(argv[i]);
  int n = int(args.size());
  args.push_back(nullptr);
  benchmark::Initialize(&n, args.data());
  benchmark::AddCustomContext("ranks", std::to_string(comm.size()));
  benchmark::AddCustomContext("omp_max_threads", std::to_string(omp_get_max_threads()));
  benchmark::AddCustomContext("mpi_library", mpi_library());
  constexpr int k = 20, steps = 10;
  for (int nx : {100, 200, 316, 632}) {
    const std::string name = "MpiImpIterations/real:float/dim:2/nx:" + std::to_string(nx) +
                             "/n:" + std::to_string(nx * nx) + "/k:" + std::to_string(k) +
                             "/ranks:" + std::to_string(comm.size()) + "/omp:" + std::to_string(omp_get_max_threads());
    bench::add(name, [=](benchmark::State& s) { bench::mpi_iterations<float>(s, nx, k); })->Iterations(steps);
  }
  if (comm.root()) {
    benchmark::RunSpecifiedBenchmarks();
  } else {
    bench::Silent display;
    benchmark::RunSpecifiedBenchmarks(&display);
  }
  benchmark::Shutdown();
  end_parallel();
  return 0;
}
