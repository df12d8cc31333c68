// The IMP driver on the 2D normal impact (METHOD.md section 3): inner fixed-point iterations per
// second (the headline number: each is one mid state, one fused sweep, the residual and the
// relaxation) and whole steps per second for every scheme.
//
// A benchmark iteration is one time step. When the simulated time reaches the scene's t_end the
// initial state is restored outside the timer, so long runs stay on the physical problem.
#include <algorithm>
#include <cmath>
#include <exception>
#include <memory>
#include <string>

#include "common.hpp"
#include "config.hpp"
#include "integrator.hpp"
#include "physics.hpp"
#include "scene.hpp"

namespace impsph::bench {

namespace {

template <class Real>
struct ImpactRun {
  explicit ImpactRun(const RunConfig& cfg) : scene(normal_impact<Real, 2>(cfg)), initial(scene.state) {
    auto& s = scene.state;
    const double e0 = state_energies<Real, 2>(s.u, s.rho, s.m, scene.eos).total();
    integrator = make_integrator<Real, 2>(s, scene.eos, integrator_settings(cfg, scene.h, e0 > 0 ? e0 : 1.0));
  }

  // Back to t = 0 with a zero initial guess; the integrator keeps references to the state's
  // arrays, which copy assignment preserves.
  void reset() {
    scene.state = initial;
    for (auto* f : integrator->carried_fields()) std::fill(f->begin(), f->end(), Real(0));
    t = 0;
  }

  StepReport step() {
    if (t >= scene.t_end) reset();
    const StepReport r = integrator->step(scene.state, scene.dt);
    t += scene.dt;
    return r;
  }

  Scene<Real, 2> scene;
  State<Real, 2> initial;
  std::unique_ptr<Integrator<Real, 2>> integrator;
  double t = 0;
};

// Runs steps in the timed loop; the reset at t_end happens with the timer paused.
template <class Real>
void run_steps(benchmark::State& state, ImpactRun<Real>& run, long& iters, long& sweeps) {
  try {
    run.step();  // warm-up: first sort, OpenMP pool
    InstructionRegion region;
    for (auto _ : state) {
      if (run.t >= run.scene.t_end) {
        state.PauseTiming();
        run.reset();
        state.ResumeTiming();
      }
      const StepReport r = run.step();
      iters += r.iters;
      sweeps += r.sweeps;
    }
  } catch (const std::exception& e) {
    state.SkipWithError(e.what());
  }
}

// Exactly k iterations per step: the tolerances cannot be met, and relaxation with alpha 0.5 at
// CFL 1 keeps the iterates bounded (|beta| ~ 0.6, METHOD.md section 2).
template <class Real>
void imp_iterations(benchmark::State& state, int nx, int k, int threads) {
  set_threads(threads);
  RunConfig cfg;
  cfg.nx = nx;
  cfg.cfl = 1.0;
  cfg.scheme = Scheme::imp_geometric;
  cfg.relax = Relaxation::fixed;
  cfg.alpha = 0.5;
  cfg.tol = 1e-30;
  cfg.tol_max = 1e-30;
  cfg.max_iters = k;
  ImpactRun<Real> run(cfg);
  long iters = 0, sweeps = 0;
  run_steps(state, run, iters, sweeps);
  using benchmark::Counter;
  state.SetItemsProcessed(iters);
  state.counters["iterations_per_second"] = Counter(double(iters), Counter::kIsRate);
  state.counters["iters_per_step"] = state.iterations() ? double(iters) / double(state.iterations()) : 0.0;
  state.counters["particles"] = double(run.scene.state.n);
}

// Whole steps at equal settings: CFL 0.2 keeps the explicit schemes stable; the IMPs use the
// default tolerance (1e-8) and plain fixed-point iteration.
template <class Real>
void scheme_steps(benchmark::State& state, Scheme scheme, int nx, int threads) {
  set_threads(threads);
  RunConfig cfg;
  cfg.nx = nx;
  cfg.cfl = 0.2;
  cfg.scheme = scheme;
  ImpactRun<Real> run(cfg);
  long iters = 0, sweeps = 0;
  run_steps(state, run, iters, sweeps);
  using benchmark::Counter;
  const double steps = double(state.iterations());
  state.SetItemsProcessed(state.iterations());
  state.counters["steps_per_second"] = Counter(steps, Counter::kIsRate);
  state.counters["iters_per_step"] = steps ? double(iters) / steps : 0.0;
  state.counters["sweeps_per_step"] = steps ? double(sweeps) / steps : 0.0;
  state.counters["particles"] = double(run.scene.state.n);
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
  for (Scheme scheme : {Scheme::imp_geometric, Scheme::imp_arithmetic, Scheme::symplectic, Scheme::heun, Scheme::rk4})
    add(std::string("Steps/scheme:") + to_string(scheme) + "/real:double/dim:2/nx:100/omp:2",
        [=](benchmark::State& s) { scheme_steps<double>(s, scheme, 100, 2); });
}

}  // namespace impsph::bench
