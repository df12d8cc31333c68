#pragma once
// The IMP benchmarks' run of the 2D normal impact (bench_imp.cpp, bench_mpi.cpp): a benchmark
// iteration is one time step; when the simulated time reaches the scene's t_end the initial state
// is restored outside the timer, so long runs stay on the physical problem.
#include <chrono>
#include <exception>
#include <string>

#include "app/assembly.hpp"
#include "common.hpp"

namespace impsph::bench {

template <class Real>
struct ImpactRun {
  // The integrator has registered its fields by now, so the copy of the particles holds every
  // field at its starting value (the rates the first step starts from: zero).
  explicit ImpactRun(const RunConfig& cfg) : run(cfg), initial(run.particles) {}

  // Back to t = 0 with a zero initial guess.
  void reset() {
    run.particles = initial;
    t = 0;
  }

  StepReport step() {
    if (t >= run.t_end) reset();
    const StepReport r = run.integrator->step(run.particles, run.dt);
    t += run.dt;
    return r;
  }

  Assembly<Real, 2> run;
  Particles<Real, 2> initial;
  double t = 0;
};

// Runs steps in the timed loop; the reset at t_end happens with the timer paused. Sets the
// counters sweep_share (the sweeps' part of the steps' wall time), per_sweep_ms (one sweep's
// wall time inside the steps: the bare sweep of the same particles, with the same lists) and
// iteration_in_sweeps (an inner iteration's wall time over that).
template <class Real>
void run_steps(benchmark::State& state, ImpactRun<Real>& run, long& iters, long& sweeps) {
  try {
    run.step();  // warm-up: first sort, OpenMP pool
    const double sweep_s0 = run.run.integrator->work().sweeps_s;
    const long sweeps0 = sweeps;
    double steps_s = 0;
    InstructionRegion region;
    for (auto _ : state) {
      if (run.t >= run.run.t_end) {
        state.PauseTiming();
        run.reset();
        state.ResumeTiming();
      }
      const long swept0 = run.run.integrator->sweeps();
      const auto t0 = std::chrono::steady_clock::now();
      const StepReport r = run.step();
      steps_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      iters += r.iters;
      // The integrator's own count: StepReport::sweeps is the run loop's to fill, and the
      // benchmark steps the integrator directly.
      sweeps += run.run.integrator->sweeps() - swept0;
    }
    const double sweep_s = run.run.integrator->work().sweeps_s - sweep_s0;
    const long swept = sweeps - sweeps0;
    state.counters["sweep_share"] = steps_s > 0 ? sweep_s / steps_s : 0.0;
    state.counters["per_sweep_ms"] = swept > 0 ? 1e3 * sweep_s / double(swept) : 0.0;
    // An inner iteration's wall time over one sweep's (the target of bench/README.md: <= 1.25).
    state.counters["iteration_in_sweeps"] =
        iters > 0 && sweep_s > 0 ? (steps_s / double(iters)) / (sweep_s / double(swept)) : 0.0;
  } catch (const std::exception& e) {
    state.SkipWithError(e.what());
  }
}

// Exactly k iterations per step: the tolerances cannot be met, and relaxation with alpha 0.5 at
// CFL 1 keeps the iterates bounded (|beta| ~ 0.6, docs/method.md, section 3). A fixed step: the
// adaptive control would call such a step hopeless and end it early. solver "anderson": the same
// steps with Anderson acceleration at its default depth, whose cost over the relaxed rows is its
// history's.
inline RunConfig fixed_iterations_config(int nx, int k, const std::string& solver = "relax") {
  RunConfig cfg;
  cfg.scene.nx = nx;
  cfg.time.cfl = 1.0;
  cfg.time.dt_control = DtControl::fixed;
  cfg.integrator.scheme = "imp-geometric";
  cfg.solver.solver = solver;
  cfg.solver.relax = Relaxation::fixed;
  cfg.solver.alpha = 0.5;
  cfg.integrator.tol = 1e-30;
  cfg.integrator.tol_max = 1e-30;
  cfg.integrator.max_iters = k;
  return cfg;
}

}  // namespace impsph::bench
