#include "app/simulation.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <stdexcept>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <omp.h>

#include "app/assembly.hpp"
#include "app/exit_codes.hpp"
#include "impsph/operators.hpp"
#include "io/writers.hpp"

namespace impsph {

namespace {

std::atomic<bool> stop_requested{false};
extern "C" void on_signal(int) { stop_requested = true; }

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// A run of the command line: the assembly, its writers, checkpoints, progress and the summary.
template <class Real, int Dim>
class Simulation final : public RunObserver<Real, Dim>, public Persistent {
 public:
  // A fresh run, or (with a checkpoint) the continuation of one.
  Simulation(const RunConfig& cfg, const CheckpointReader* ck)
      : cfg_(cfg),
        run_(cfg),
        out_(cfg.output.out),
        total_steps_(run_.total_steps()),
        energy_(run_.scene.c0, run_.scene.length),
        residuals_(cfg.output.log_residuals),
        errors_(run_.scene.exact, run_.scene.c0, run_.scene.length),
        vtk_(out_, cfg.output.vtk_every, total_steps_),
        state_(*run_.loop) {
    RunLoop<Real, Dim>& loop = *run_.loop;
    for (RunObserver<Real, Dim>* o :
         std::initializer_list<RunObserver<Real, Dim>*>{&energy_, &solver_, &residuals_, &errors_, &vtk_, this})
      loop.observe(o);
    if (ck) {
      for (Persistent* p : parts()) p->restore(*ck);
    } else {
      energy_.start(loop);
      errors_.start(loop);
    }
  }

  int run() {
    prepare_output_dir(out_);
    if (vtk_.enabled()) prepare_output_dir(out_ / "vtk");
    RunLoop<Real, Dim>& loop = *run_.loop;
    if (vtk_.enabled() && vtk_.empty()) vtk_.write(loop);

    stop_requested = false;
    auto old_int = std::signal(SIGINT, on_signal);
    auto old_term = std::signal(SIGTERM, on_signal);
    last_save_ = std::chrono::steady_clock::now();
    step0_ = loop.clock.step;
    while (loop.clock.step < total_steps_) {
      try {
        loop.step(run_.next_dt());
      } catch (const Diverged& e) {
        status_ = "diverged";
        code_ = exit_code::diverged;
        message_ = fmt::format("diverged at step {} (t c0 = {:.4g}): {}", loop.clock.step + 1,
                               run_.time_in_units(loop.clock.t), e.what());
        break;
      }
      if (stop_requested) {
        status_ = "interrupted";
        code_ = exit_code::interrupted;
        message_ = fmt::format("interrupted after step {}", loop.clock.step);
        break;
      }
    }
    std::signal(SIGINT, old_int);
    std::signal(SIGTERM, old_term);
    finish();
    return code_;
  }

  // After every step (the tables and VTK have seen it): checkpoints and progress.
  void on_step(const RunLoop<Real, Dim>& loop, const StepReport&, double) override {
    const long every = cfg_.output.checkpoint_every;
    if (every > 0 && loop.clock.step % every == 0) {
      write_checkpoint();
      last_save_ = std::chrono::steady_clock::now();
      save();
    }
    if (!stop_requested && seconds_since(last_save_) >= cfg_.output.progress_interval) {
      last_save_ = std::chrono::steady_clock::now();
      save();
      progress();
    }
  }

  // The run's own part of a checkpoint: the wall time so far.
  void save(CheckpointWriter& w) const override {
    const double wall = wall_before_ + seconds_since(wall0_);
    w.add_array("wall_s", &wall, 1);
  }
  void restore(const CheckpointReader& r) override { wall_before_ = r.array<double>("wall_s", 1)[0]; }

 private:
  std::vector<Persistent*> parts() { return {&state_, &energy_, &solver_, &residuals_, &errors_, &vtk_, this}; }

  void write_checkpoint() {
    CheckpointWriter w(sizeof(Real), Dim);
    w.add_text("config", config_to_json(cfg_));
    for (Persistent* p : parts()) p->save(w);
    write_file_atomic(out_ / fmt::format("checkpoint_{:06d}.impsph", run_.loop->clock.step), w.finish());
  }

  void save() {
    const RunLoop<Real, Dim>& loop = *run_.loop;
    energy_.write(out_);
    solver_.write(out_);
    if (residuals_.enabled()) residuals_.write(out_);
    if (errors_.enabled()) errors_.write(out_);
    const Ledger& l = loop.ledger;
    const RunStats& st = loop.stats;
    const double es = l.energy_scale();
    const long steps = loop.clock.step;
    nlohmann::json params = nlohmann::json::parse(config_to_json(cfg_));
    params.erase("out");
    nlohmann::json j = {{"scheme", cfg_.integrator.scheme},
                        {"params", params},
                        {"particles", loop.particles().size()},
                        {"steps", steps},
                        {"sweeps", st.sweeps},
                        {"wall_s", wall_before_ + seconds_since(wall0_)},
                        {"drift_state", (l.now.total() - l.E0) / es},
                        {"drift_int", (l.integrated() - l.E0) / es},
                        {"max_state_vs_int", l.max_state_vs_int},
                        {"status", status_},
                        {"message", message_},
                        {"warnings", warnings_},
                        {"exit_code", code_},
                        {"E0", l.E0},
                        {"t_c0", run_.time_in_units(loop.clock.t)},
                        {"dt", run_.dt},
                        {"h", run_.scene.h},
                        {"c0", run_.scene.c0},
                        {"iters_mean", steps ? double(st.iters_total) / double(steps) : 0.0},
                        {"iters_max", st.iters_max},
                        {"sweeps_per_step", steps ? double(st.sweeps) / double(steps) : 0.0},
                        {"unconverged_steps", st.unconverged},
                        {"residual_worst", st.worst_residual},
                        {"sorts", st.sorts},
                        {"max_momentum", l.momentum_scale > 0 ? l.max_momentum / l.momentum_scale : l.max_momentum},
                        {"simd_arch", simd_arch()},
                        {"threads", omp_get_max_threads()}};
    write_file_atomic(out_ / "summary.json",
                      j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) + "\n");
  }

  void progress() const {
    if (cfg_.output.quiet) return;
    const RunLoop<Real, Dim>& loop = *run_.loop;
    const double rate = double(loop.clock.step - step0_) / seconds_since(wall0_);
    std::fprintf(stderr, "impsph: step %ld/%ld  t c0 %.3f  residual %.2e  drift %+.3e  %.3g steps/s  %.0f s left\n",
                 loop.clock.step, total_steps_, run_.time_in_units(loop.clock.t), loop.stats.worst_residual,
                 (loop.ledger.now.total() - loop.ledger.E0) / loop.ledger.energy_scale(), rate,
                 double(total_steps_ - loop.clock.step) / rate);
  }

  void finish() {
    const RunLoop<Real, Dim>& loop = *run_.loop;
    // A run can stay finite and still be garbage: say so when the state energy moved by more
    // than 10 % (an explicit scheme beyond its stability limit, or an unconverged IMP).
    const double drift = (loop.ledger.now.total() - loop.ledger.E0) / loop.ledger.energy_scale();
    if (code_ == exit_code::ok && std::fabs(drift) > 0.1)
      warnings_.push_back(fmt::format("the state energy changed by {:+.1f} % over the run", 100 * drift));
    if (loop.stats.unconverged > 0)
      warnings_.push_back(fmt::format("{} of {} steps ended with an unconverged fixed point", loop.stats.unconverged,
                                      loop.clock.step));
    save();
    for (const auto& w : warnings_)
      if (!cfg_.output.quiet || std::fabs(drift) > 0.1) std::fprintf(stderr, "impsph: warning: %s\n", w.c_str());
    if (!message_.empty()) std::fprintf(stderr, "impsph: %s\n", message_.c_str());
    if (!cfg_.output.quiet && code_ == exit_code::ok)
      std::fprintf(stderr, "impsph: %s, %zu particles, %ld steps, %ld sweeps, state drift %+.3e, %.2f s\n",
                   cfg_.integrator.scheme.c_str(), loop.particles().size(), loop.clock.step, loop.stats.sweeps, drift,
                   seconds_since(wall0_));
  }

  RunConfig cfg_;
  Assembly<Real, Dim> run_;
  fs::path out_;
  long total_steps_;
  EnergyTable<Real, Dim> energy_;
  SolverTable<Real, Dim> solver_;
  ResidualLog<Real, Dim> residuals_;
  ErrorTable<Real, Dim> errors_;
  VtkSeries<Real, Dim> vtk_;
  RunState<Real, Dim> state_;
  std::string status_ = "ok", message_;
  std::vector<std::string> warnings_;
  int code_ = exit_code::ok;
  double wall_before_ = 0;
  long step0_ = 0;
  std::chrono::steady_clock::time_point last_save_;
  const std::chrono::steady_clock::time_point wall0_ = std::chrono::steady_clock::now();
};

template <class Real, int Dim>
int run_typed(const RunConfig& cfg, const CheckpointReader* ck) {
  Simulation<Real, Dim> sim(cfg, ck);
  return sim.run();
}

int dispatch(const RunConfig& cfg, const CheckpointReader* ck) {
  validate(cfg);
  if (cfg.machine.threads > 0) omp_set_num_threads(cfg.machine.threads);
  const bool single = cfg.machine.precision == "float";
  if (cfg.scene.dim == 2) return single ? run_typed<float, 2>(cfg, ck) : run_typed<double, 2>(cfg, ck);
  return single ? run_typed<float, 3>(cfg, ck) : run_typed<double, 3>(cfg, ck);
}

}  // namespace

int run_simulation(const RunConfig& config) { return dispatch(config, nullptr); }

int restart_simulation(const std::string& checkpoint, const RunConfig& overrides,
                       const std::vector<std::string>& given) {
  const CheckpointReader ck = CheckpointReader::from_file(checkpoint);
  RunConfig cfg;
  try {
    cfg = config_from_json(ck.blob("config"));
  } catch (const CheckpointError&) {
    throw;
  } catch (const std::invalid_argument& e) {
    ck.fail(e.what());
  }
  for (const auto& option : given) {
    const options::Row<RunConfig>* row = find_option(option);
    if (!row || !row->restart_may_change)
      throw std::invalid_argument(option + " cannot change on --restart (it is the checkpointed run's)");
    row->set(cfg, row->get(overrides));
  }
  return dispatch(cfg, &ck);
}

}  // namespace impsph
