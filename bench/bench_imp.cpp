// The IMP driver on the 2D normal impact (docs/method.md, section 6): inner fixed-point iterations per
// second (the headline number: each is one mid state, one fused sweep, the residual and the
// relaxation) and whole steps per second for every scheme.
//
// A benchmark iteration is one time step (imp_run.hpp).
#include <algorithm>
#include <cmath>
#include <exception>
#include <memory>
#include <string>

#include "imp_run.hpp"

namespace impsph::bench {

namespace {

// Exactly k iterations per step (fixed_iterations_config), relaxed or with Anderson.
template <class Real>
void imp_iterations(benchmark::State& state, int nx, int k, int threads, const std::string& solver = "relax",
                    ListReach lists = ListReach::tight) {
  set_threads(threads);
  RunConfig cfg = fixed_iterations_config(nx, k, solver);
  cfg.neighbours.lists = lists;
  ImpactRun<Real> run(cfg);
  long iters = 0, sweeps = 0;
  run_steps(state, run, iters, sweeps);
  using benchmark::Counter;
  state.SetItemsProcessed(iters);
  state.counters["iterations_per_second"] = Counter(double(iters), Counter::kIsRate);
  state.counters["iters_per_step"] = state.iterations() ? double(iters) / double(state.iterations()) : 0.0;
  state.counters["particles"] = double(run.run.particles.size());
}

// Whole steps at equal settings: CFL 0.2 keeps the explicit schemes stable; the IMPs use the
// default tolerance (1e-8) and plain fixed-point iteration.
template <class Real>
void scheme_steps(benchmark::State& state, const std::string& scheme, int nx, int threads) {
  set_threads(threads);
  RunConfig cfg;
  cfg.scene.nx = nx;
  cfg.time.cfl = 0.2;
  cfg.integrator.scheme = scheme;
  ImpactRun<Real> run(cfg);
  long iters = 0, sweeps = 0;
  run_steps(state, run, iters, sweeps);
  using benchmark::Counter;
  const double steps = double(state.iterations());
  state.SetItemsProcessed(state.iterations());
  state.counters["steps_per_second"] = Counter(steps, Counter::kIsRate);
  state.counters["iters_per_step"] = steps ? double(iters) / steps : 0.0;
  state.counters["sweeps_per_step"] = steps ? double(sweeps) / steps : 0.0;
  state.counters["particles"] = double(run.run.particles.size());
}

}  // namespace

void register_imp_benchmarks() {
  constexpr int k = 20;
  for (int nx : {100, 316, 1000}) {
    const std::string n = std::to_string(long(std::lround(std::pow(10.0, std::round(2 * std::log10(nx))))));
    for (int threads : {1, 2}) {
      if (threads == 1 && nx == 1000) continue;  // the largest case only where it matters, on all cores
      const std::string tail = "/dim:2/nx:" + std::to_string(nx) + "/n:" + n + "/k:" + std::to_string(k) +
                               "/omp:" + std::to_string(threads);
      add("ImpIterations/real:float" + tail, [=](benchmark::State& s) { imp_iterations<float>(s, nx, k, threads); });
      add("ImpIterations/real:double" + tail, [=](benchmark::State& s) { imp_iterations<double>(s, nx, k, threads); });
    }
  }
  // With the lists of the whole skin (--lists full), as before the lists followed the motion.
  for (int threads : {1, 2})
    add("ImpIterations/real:float/dim:2/nx:316/n:100000/k:" + std::to_string(k) + "/lists:full/omp:" +
            std::to_string(threads),
        [=](benchmark::State& s) { imp_iterations<float>(s, 316, k, threads, "relax", ListReach::full); });
  // Anderson at N = 1e5 (its overhead per iteration over the relaxed rows above), and at 1e4 for
  // the instruction-count gate (callgrind makes an N = 1e5 step take minutes).
  for (int nx : {100, 316}) {
    const std::string n = nx == 100 ? "10000" : "100000";
    for (int threads : {1, 2}) {
      const std::string tail = "/dim:2/nx:" + std::to_string(nx) + "/n:" + n + "/k:" + std::to_string(k) +
                               "/solver:anderson/omp:" + std::to_string(threads);
      add("ImpIterations/real:float" + tail,
          [=](benchmark::State& s) { imp_iterations<float>(s, nx, k, threads, "anderson"); });
      add("ImpIterations/real:double" + tail,
          [=](benchmark::State& s) { imp_iterations<double>(s, nx, k, threads, "anderson"); });
    }
  }
  for (const std::string& scheme : scheme_names())
    add("Steps/scheme:" + scheme + "/real:double/dim:2/nx:100/omp:2",
        [=](benchmark::State& s) { scheme_steps<double>(s, scheme, 100, 2); });
}

}  // namespace impsph::bench
