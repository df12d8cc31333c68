#include "app/simulation.hpp"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <stdexcept>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <omp.h>

#include "app/assembly.hpp"
#include "app/exit_codes.hpp"
#include "impsph/operators.hpp"
#include "io/writers.hpp"
#include "parallel/collective.hpp"

namespace impsph {

namespace {

// "What may help: a, b or c".
std::string what_may_help(const std::vector<std::string>& remedies) {
  std::string s = "What may help: ";
  for (std::size_t k = 0; k < remedies.size(); ++k)
    s += (k ? (k + 1 == remedies.size() ? " or " : ", ") : "") + remedies[k];
  return s;
}

// SIGINT, SIGTERM, SIGHUP, SIGPIPE, SIGQUIT (Ctrl-\) and a batch system's limits, SIGXCPU (CPU
// time) and SIGXFSZ (file size), ask the run to stop: the fixed-point loop checks at every
// iteration, the run loop after every step, and the run ends "interrupted" with its files
// complete, where the default action would kill it with its status still "running". With
// SIGXFSZ handled, the write past the limit fails (EFBIG) instead: the run ends "failed".
std::atomic<bool> stop_requested{false};
std::atomic<int> stop_signal{0};  // the last one received, for the message
extern "C" void on_signal(int s) {
  stop_signal = s;
  stop_requested = true;
}
constexpr int stop_signals[] = {SIGINT, SIGTERM, SIGHUP, SIGPIPE, SIGQUIT, SIGXCPU, SIGXFSZ};

// " by SIGXCPU (the CPU time limit)", or "" when no signal reached this process (distributed:
// another rank's).
std::string stopped_by() {
  switch (stop_signal.load()) {
    case SIGINT: return " by SIGINT";
    case SIGTERM: return " by SIGTERM";
    case SIGHUP: return " by SIGHUP";
    case SIGPIPE: return " by SIGPIPE";
    case SIGQUIT: return " by SIGQUIT";
    case SIGXCPU: return " by SIGXCPU (the CPU time limit)";
    case SIGXFSZ: return " by SIGXFSZ (the file size limit)";
    default: return "";
  }
}

class SignalHandlers {
 public:
  SignalHandlers() {
    stop_requested = false;
    stop_signal = 0;
    struct sigaction sa {};
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    for (std::size_t k = 0; k < std::size(stop_signals); ++k) sigaction(stop_signals[k], &sa, &old_[k]);
  }
  ~SignalHandlers() {
    for (std::size_t k = 0; k < std::size(stop_signals); ++k) sigaction(stop_signals[k], &old_[k], nullptr);
  }

 private:
  struct sigaction old_[std::size(stop_signals)] {};
};

// Thrown from the fixed-point loop when a stop was asked for; the run loop rolls the step back.
struct Interrupted : std::runtime_error {
  using std::runtime_error::runtime_error;
};

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// A run of the command line: the assembly, its writers, checkpoints, progress and the summary.
//
// Distributed (under mpirun): every rank runs the same steps on its particles; the files, the
// lock, the summary and the messages are rank 0's (the other ranks' tables are muted), the VTK
// snapshots have a piece per rank, every rank writes its own particles into the checkpoint. A stop request
// on any rank stops all at the same iteration; a failure of one rank's files is raised on all.
//
// Status in summary.json: "running" from before the first step, then the run's end: "ok" (it did
// what was asked), "diverged" (exit 3), "interrupted" (130), "failed" (1, or 2 for input found
// bad only once the directory was the run's). A run killed without a chance to write (kill -9)
// leaves "running" with its pid.
template <class Real, int Dim>
class Simulation final : public RunObserver<Real, Dim>, public Persistent {
 public:
  // A fresh run, or (with a checkpoint) the continuation of one. Everything that can be checked
  // before the output directory is touched is checked here (std::invalid_argument).
  Simulation(const RunConfig& cfg, const CheckpointReader* ck, std::vector<std::string> warnings)
      : cfg_(cfg),
        run_(cfg),
        out_(cfg.output.out),
        energy_(run_.scene.c0, run_.scene.length),
        residuals_(cfg.output.log_residuals),
        errors_(run_.scene.exact, run_.scene.c0, run_.scene.length),
        vtk_(out_, cfg.output.vtk_every),
        state_(*run_.loop),
        warnings_(std::move(warnings)),
        warnings_shown_(warnings_.size()) {
    RunLoop<Real, Dim>& loop = *run_.loop;
    if (!comm().root())
      for (Table* t : std::initializer_list<Table*>{&energy_, &solver_, &residuals_, &errors_}) t->mute();
    for (RunObserver<Real, Dim>* o :
         std::initializer_list<RunObserver<Real, Dim>*>{&energy_, &solver_, &residuals_, &errors_, &vtk_, this})
      loop.observe(o);
    if (ck) {
      for (Persistent* p : parts()) p->restore(*ck);
      const fs::path f(ck->source());
      source_dir_ = f.has_parent_path() ? f.parent_path() : fs::path(".");
      restarted_ = true;
    } else {
      energy_.start(loop);
      errors_.start(loop);
    }
    // The scene's numbers, at its initial state (a restart's scene was checked when its run began;
    // what a checkpoint restores is checked by its reader and by the first step).
    if (!ck) check_scene();
    check_plan();
  }

  int run() {
    const SignalHandlers handlers;
    // Throws before the directory is the run's: nothing of another run is touched.
    collectively(comm(), [&] { claim_output(); });
    try {
      start_files();
      loop_until_done();
    } catch (const std::invalid_argument& e) {
      fail_or_abort(exit_code::bad_input, e);
    } catch (const std::bad_alloc& e) {
      fail_or_abort(exit_code::failure, e, std::string(e.what()) == "std::bad_alloc" ? "out of memory" : e.what());
    } catch (const std::exception& e) {
      fail_or_abort(exit_code::failure, e);
    }
    finish();
    return code_;
  }

  // After every fixed-point iteration: a stop request ends the step here (it is rolled back).
  void on_iteration(long step, int iteration, double) override {
    if (stop_agreed())
      throw Interrupted(fmt::format("interrupted{} in iteration {} of step {}", stopped_by(), iteration, step));
  }

  // After every step (the tables and VTK have seen it): checkpoints and progress.
  void on_step(const RunLoop<Real, Dim>& loop, const StepReport& rep, double) override {
    if (!rep.converged && first_unconverged_ < 0) first_unconverged_ = loop.clock.step;
    const long every = cfg_.output.checkpoint_every;
    if (every > 0 && loop.clock.step % every == 0) {
      write_checkpoint();
      last_save_ = std::chrono::steady_clock::now();
      save_summary();
    }
    // Rank 0's files only: the other ranks need not agree on the time.
    if (comm().root() && !stop_requested && seconds_since(last_save_) >= cfg_.output.progress_interval) {
      last_save_ = std::chrono::steady_clock::now();
      flush_files(false);
      save_summary(false);  // progress: no fsync (a crash still finds a whole file)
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
  const Communicator& comm() const { return run_.particles.comm(); }
  // A stop requested on any rank (distributed: every rank asks at the same points).
  bool stop_agreed() const { return comm().distributed() ? comm().any(stop_requested) : bool(stop_requested); }

  // An error of this rank alone, distributed, cannot wait for the others (they may be in a
  // collective): it ends the whole job. Agreed errors and a single rank end the run normally.
  void fail_or_abort(int code, const std::exception& e, const std::string& what = "") {
    const std::string message = what.empty() ? e.what() : what;
    if (comm().distributed() && !is_agreed(e)) {
      std::fprintf(stderr, "impsph: rank %d: %s\n", comm().rank(), message.c_str());
      abort_all(code);
    }
    fail(code, message);
  }

  std::vector<Persistent*> parts() { return {&state_, &energy_, &solver_, &residuals_, &errors_, &vtk_, this}; }
  std::vector<Table*> tables() {
    std::vector<Table*> t{&energy_, &solver_};
    if (residuals_.enabled()) t.push_back(&residuals_);
    if (errors_.enabled()) t.push_back(&errors_);
    return t;
  }

  // The scene and model as numbers a run can work with: a finite pressure scale and energy, and
  // particles that interact (bad input otherwise, exit 2).
  void check_scene() {
    const Scene& sc = run_.scene;
    const double scale = sc.rho0 * sc.c0 * sc.c0;
    if (!std::isfinite(scale) || !(scale > 0) || !std::isfinite(run_.loop->ledger.E0))
      throw std::invalid_argument(fmt::format(
          "the scene's sound speed c0 = {:.6g} (--mach {}) gives a pressure scale rho0 c0^2 = {:.6g} and an energy E0 = "
          "{:.6g} that {} cannot hold",
          sc.c0, cfg_.scene.mach, scale, run_.loop->ledger.E0, sizeof(Real) == 4 ? "float" : "double"));
    Particles<Real, Dim>& P = run_.particles;
    CellListOptions<Real, Dim> opt;
    opt.radius = WendlandC2<Real, Dim>(Real(sc.h)).support;
    for (int d = 0; d < Dim; ++d) {
      opt.boundary[d] = sc.domain.boundary[std::size_t(d)];
      opt.lo[d] = Real(sc.domain.lo[std::size_t(d)]);
      opt.hi[d] = Real(sc.domain.hi[std::size_t(d)]);
    }
    std::size_t first = 0, alone = 0, total = P.size();
    if (Distribution<Real, Dim>* D = P.distribution()) {
      // Each rank its domain's particles, with the ghosts around them (the first sort redoes this).
      D->migrate(P, P.x());
      D->build_halo(P, P.x(), double(opt.radius));
      const auto& C = P;
      alone = count_isolated<Real, Dim>(C[P.x()], P.size(), P.n_total(), opt, &first);
      const double first_id = alone > 0 ? double(P.ids()[first]) : std::numeric_limits<double>::infinity();
      first = std::size_t(-comm().max(-first_id));
      alone = std::size_t(comm().sum((long long)alone));
      total = std::size_t(comm().sum((long long)total));
    } else {
      alone = count_isolated<Real, Dim>(std::as_const(P)[P.x()], P.size(), opt, &first);
    }
    if (alone > 0)
      throw std::invalid_argument(fmt::format(
          "{} of {} particles (the first: particle {}) have no neighbour within the kernel's support {:.6g} = {:.3g} h "
          "(h/dx = {}): they would never interact; raise --hdx",
          alone, total, first, double(opt.radius), double(opt.radius) / sc.h, cfg_.scene.hdx));
  }

  // The number of steps the settings imply must fit --max-steps, the step must be a usable
  // number, and a restart must have something left to run (std::invalid_argument otherwise).
  void check_plan() {
    const RunLoop<Real, Dim>& loop = *run_.loop;
    const double dt = run_.dt;
    if (!std::isnormal(dt) || dt <= 0)
      throw std::invalid_argument(fmt::format("--cfl {} gives the time step dt = cfl h / c0 = {:.6g} (h = {:.6g}, c0 = "
                                              "{:.6g}): not a usable step",
                                              cfg_.run.cfl, dt, run_.scene.h, run_.scene.c0));
    if (run_.finished())
      throw std::invalid_argument(fmt::format(
          "nothing to run: the run is at step {} (t c0 = {:.6g}), where --steps {} / --t-end {} end it", loop.clock.step,
          run_.time_in_units(loop.clock.t), cfg_.run.max_steps, cfg_.run.t_end));
    const double planned = run_.planned_steps();
    const long limit = cfg_.limits.max_steps;
    if (!(planned <= double(limit - loop.clock.step)))
      throw std::invalid_argument(fmt::format(
          "the settings imply {:.4g} steps ({}--t-end {} at dt = {:.4g} = --cfl {} h / c0{}), more than --max-steps {}; "
          "raise --max-steps, or run a larger --cfl, a smaller --t-end or fewer --steps",
          planned, loop.clock.step > 0 ? fmt::format("from step {} to ", loop.clock.step) : "", cfg_.run.t_end, dt,
          cfg_.run.cfl, run_.adaptive() ? "; an adaptive run takes at least as many" : "", limit));
    // The smallest step must move the clock by what it says: 1000 units of the clock's rounding
    // at the end of the run resolve it to 0.1 %.
    if (run_.adaptive() && std::isfinite(run_.t_end)) {
      const double floor = 1000 * (std::nextafter(run_.t_end, HUGE_VAL) - run_.t_end);
      if (!(loop.control.dt_min() >= floor))
        throw std::invalid_argument(fmt::format(
            "--dt-min {} gives a smallest step of {:.3g} t c0, which the clock (a double) does not resolve at --t-end "
            "{}; it needs --dt-min at least {:.3g}",
            options::format(cfg_.run.effective_dt_min()), run_.time_in_units(loop.control.dt_min()), cfg_.run.t_end,
            cfg_.run.effective_dt_min() * floor / loop.control.dt_min()));
    }
  }

  // Makes the output directory the run's: created, locked, no other run's files in it (unless
  // --overwrite), no temporaries of a killed run, and, for a restart, the tables it continues.
  void claim_output() {
    std::error_code ec;
    own_dir_ = restarted_ && fs::equivalent(out_, source_dir_, ec);
    if (!comm().root()) return;
    prepare_output_dir(out_);
    lock_ = std::make_unique<DirectoryLock>(out_);
    check_run_entries(out_);  // before anything there is read, written or removed
    if (restarted_) {  // the tables to continue must be there before anything is changed
      for (Table* t : tables()) t->verify_resumable(source_dir_);
      vtk_.verify_resumable(source_dir_);
    }
    if (!own_dir_) {
      const auto found = run_files(out_);
      if (!found.empty() && !cfg_.output.overwrite) {
        std::string names;
        for (std::size_t k = 0; k < found.size() && k < 4; ++k)
          names += (k ? ", " : "") + fs::relative(found[k], out_, ec).string();
        throw std::invalid_argument(fmt::format(
            "output directory {} holds another run's results ({}{}); give --overwrite to replace them, or another --out",
            out_.string(), names, found.size() > 4 ? fmt::format(" and {} more", found.size() - 4) : ""));
      }
      remove_run_files(out_);
    }
    remove_stale_temporaries(out_);
    if (own_dir_) remove_files_after(out_, run_.loop->clock.step);
    if (vtk_.enabled()) prepare_output_dir(out_ / "vtk");
    reserve_ = std::make_unique<SpaceReserve>(out_, summary_reserve_bytes);
  }

  void start_files() {
    collectively(comm(), [&] {
      if (!comm().root()) return;
      save_summary();  // "running"
      if (restarted_) {
        for (Table* t : tables()) t->resume(out_, source_dir_);
        vtk_.resume(source_dir_);
      } else {
        for (Table* t : tables()) t->create(out_);
        vtk_.create();
      }
    });
    RunLoop<Real, Dim>& loop = *run_.loop;
    if (vtk_.enabled() && vtk_.empty()) vtk_.write(loop);
  }

  void loop_until_done() {
    RunLoop<Real, Dim>& loop = *run_.loop;
    last_save_ = std::chrono::steady_clock::now();
    step0_ = loop.clock.step;
    while (!run_.finished()) {
      if (loop.clock.step >= cfg_.limits.max_steps) {
        status_ = "failed";
        code_ = exit_code::failure;
        message_ = fmt::format(
            "stopped at --max-steps {} at t c0 = {:.4g}, before --t-end {}: adaptive control cut the step to {:.3g} of "
            "the requested; raise --max-steps, or lower --cfl",
            cfg_.limits.max_steps, run_.time_in_units(loop.clock.t), cfg_.run.t_end, loop.control.dt() / run_.dt);
        return;
      }
      try {
        loop.step(run_.next_dt());
      } catch (const Diverged& e) {
        status_ = "diverged";
        code_ = exit_code::diverged;
        message_ = fmt::format("diverged at step {} (t c0 = {:.4g}): {}. {}", loop.clock.step + 1,
                               run_.time_in_units(loop.clock.t), e.what(), divergence_hint());
        return;
      } catch (const Interrupted& e) {
        residuals_.rollback();
        status_ = "interrupted";
        code_ = exit_code::interrupted;
        message_ = fmt::format("{}: rolled back to step {}, the last completed one", e.what(), loop.clock.step);
        return;
      }
      if (stop_agreed()) {
        status_ = "interrupted";
        code_ = exit_code::interrupted;
        message_ = fmt::format("interrupted{} after step {}", stopped_by(), loop.clock.step);
        return;
      }
    }
    status_ = "ok";
  }

  // What may help a run that diverged, for its scheme and settings.
  std::string divergence_hint() const {
    std::vector<std::string> h;
    h.push_back(fmt::format("a smaller --cfl (now {})", cfg_.run.cfl));
    if (run_.adaptive())
      h.push_back("a smaller --dt-min");
    else
      h.push_back("--dt-control adaptive (retries a failed step with dt/2)");
    if (is_implicit(cfg_.integrator.scheme)) {
      if (cfg_.integrator.positions == MidPositions::mid) h.push_back("--positions start");
      if (cfg_.solver.solver == "relax") {
        h.push_back("--solver anderson");
        h.push_back(fmt::format("stronger relaxation (--alpha closer to 1, now {})", cfg_.solver.alpha));
      } else {
        h.push_back("--solver relax with --alpha close to 1");
      }
    } else {
      h.push_back("an IMP scheme (--scheme imp-geometric)");
    }
    return what_may_help(h);
  }

  void fail(int code, const std::string& what) {
    status_ = "failed";
    code_ = code;
    message_ = what;
  }

  void flush_files(bool sync) {
    if (!comm().root()) return;
    for (Table* t : tables()) t->flush(sync);
    vtk_.flush(sync);
  }

  // Every rank writes its own particles into the one file (CheckpointWriter::write: MPI-IO when
  // distributed). Each part that can fail on some ranks is agreed before the next collective.
  void write_checkpoint() {
    const long step = run_.loop->clock.step;
    collectively(comm(), [&] { flush_files(true); });  // the checkpoint records the tables' lengths
    std::optional<CheckpointWriter> w;
    collectively(comm(), [&] {
      w.emplace(sizeof(Real), Dim, comm());
      w->add_text("config", config_to_json(cfg_));
      for (Persistent* p : parts()) p->save(*w);
    });
    collectively(comm(), [&] { w->write(out_ / checkpoint_name(step)); });
    collectively(comm(), [&] {
      if (comm().root()) prune_checkpoints(out_, step, cfg_.output.keep_checkpoints);
    });
    last_checkpoint_ = step;
  }

  void save_summary(bool sync = true) {
    if (comm().root()) write_file_atomic(out_ / file_name(RunFile::summary), summary_json(), sync);
  }

  std::string summary_json() const {
    const RunLoop<Real, Dim>& loop = *run_.loop;
    const Ledger& l = loop.ledger;
    const RunStats& st = loop.stats;
    const double es = l.energy_scale();
    const long steps = loop.clock.step;
    nlohmann::json params = nlohmann::json::parse(config_to_json(cfg_));
    params.erase("out");
    const double wall = wall_before_ + seconds_since(wall0_);
    nlohmann::json j = {{"scheme", cfg_.integrator.scheme},
                        {"params", params},
                        {"particles", total_particles()},
                        {"steps", steps},
                        {"sweeps", st.sweeps},
                        {"wall_s", wall},
                        {"drift_state", (l.now.total() - l.E0) / es},
                        {"drift_int", (l.integrated() - l.E0) / es},
                        {"max_state_vs_int", l.max_state_vs_int},
                        {"status", status_},
                        {"message", message_},
                        {"warnings", warnings_},
                        {"exit_code", status_ == "running" ? nlohmann::json(nullptr) : nlohmann::json(code_)},
                        {"pid", long(::getpid())},
                        {"E0", l.E0},
                        {"t_c0", run_.time_in_units(loop.clock.t)},
                        {"dt", run_.dt},
                        {"h", run_.scene.h},
                        {"c0", run_.scene.c0},
                        {"iters_mean", steps ? double(st.iters_total) / double(steps) : 0.0},
                        {"iters_max", st.iters_max},
                        {"sweeps_per_step", steps ? double(st.sweeps) / double(steps) : 0.0},
                        {"unconverged_steps", st.unconverged},
                        {"first_unconverged_step", first_unconverged_},
                        {"residual_worst", st.worst_residual},
                        {"sorts", st.sorts},
                        {"rejected_steps", loop.control.rejected()},
                        {"dt_min_used", loop.control.cfl_min_used()},
                        {"cfl_mean", loop.control.cfl_mean()},
                        {"max_momentum", l.momentum_scale > 0 ? l.max_momentum / l.momentum_scale : l.max_momentum},
                        {"preconditioner", is_implicit(cfg_.integrator.scheme) ? cfg_.solver.preconditioner : "none"},
                        {"multigrid_setups", st.work.setups},
                        {"krylov_iterations", st.work.krylov},
                        {"preconditioner_applies", st.work.applies},
                        {"preconditioner_share", wall > 0 ? st.work.preconditioner_s / wall : 0.0},
                        {"work_per_t_c0", work_per_t_c0(st, run_.time_in_units(loop.clock.t))},
                        {"simd_arch", simd_arch()},
                        {"threads", omp_get_max_threads()},
                        {"ranks", comm().size()}};
    return j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
  }

  // Sweeps plus the preconditioner's time counted in sweeps (its wall time over the mean wall time
  // of one evaluation of the map in the same run), per unit t c0: work that compares across
  // CFLs and preconditioners on one machine (docs/solver.md).
  static double work_per_t_c0(const RunStats& st, double t_c0) {
    if (!(t_c0 > 0)) return 0;
    const double per_sweep = st.sweeps > 0 ? st.work.evaluations_s / double(st.sweeps) : 0;
    const double pc = per_sweep > 0 ? st.work.preconditioner_s / per_sweep : 0;
    return (double(st.sweeps) + pc) / t_c0;
  }

  // Over all ranks (summed once, at the start: migration moves particles, it never makes any).
  std::size_t total_particles() const { return total_particles_; }

  void progress() const {
    if (cfg_.output.quiet || !comm().root()) return;
    const RunLoop<Real, Dim>& loop = *run_.loop;
    const double rate = double(loop.clock.step - step0_) / seconds_since(wall0_);
    const long total = run_.total_steps();
    std::fprintf(stderr, "impsph: step %ld/%ld  t c0 %.3f  residual %.2e  drift %+.3e  %.3g steps/s  %.0f s left\n",
                 loop.clock.step, total, run_.time_in_units(loop.clock.t), loop.stats.worst_residual,
                 (loop.ledger.now.total() - loop.ledger.E0) / loop.ledger.energy_scale(), rate,
                 double(total - loop.clock.step) / rate);
  }

  // Every exit path ends here: the files completed, the final status written, the messages.
  void finish() {
    const RunLoop<Real, Dim>& loop = *run_.loop;
    try {
      if (code_ == exit_code::ok) vtk_.finish(loop);
      // An interrupted run can be continued: checkpoint its last completed step.
      if (code_ == exit_code::interrupted && cfg_.output.checkpoint_every > 0 && last_checkpoint_ != loop.clock.step)
        write_checkpoint();
      flush_files(true);
    } catch (const std::exception& e) {
      if (code_ == exit_code::ok || code_ == exit_code::interrupted) {
        fail(exit_code::failure, e.what());
      } else {
        message_ += std::string("; then: ") + e.what();
      }
    }
    judge_result();
    if (!comm().root()) return;
    try {
      save_summary();
    } catch (const std::exception& e) {
      // Most likely a full disk: the final status, saying so, goes into the space reserved for it.
      if (code_ == exit_code::ok || code_ == exit_code::suspect || code_ == exit_code::interrupted)
        fail(exit_code::failure, e.what());
      else if (message_ != e.what())
        message_ += std::string("; then: ") + e.what();
      try {
        reserve_->replace(out_ / file_name(RunFile::summary), summary_json());
      } catch (const std::exception& again) {
        std::fprintf(stderr, "impsph: %s\n", again.what());
      }
    }
    reserve_.reset();
    // Warnings are not progress: --quiet does not hide them.
    for (std::size_t k = warnings_shown_; k < warnings_.size(); ++k)
      std::fprintf(stderr, "impsph: warning: %s\n", warnings_[k].c_str());
    if (!message_.empty()) std::fprintf(stderr, "impsph: %s\n", message_.c_str());
    if (!cfg_.output.quiet && code_ == exit_code::ok)
      std::fprintf(stderr, "impsph: %s, %zu particles, %ld steps, %ld sweeps, state drift %+.3e, %.2f s\n",
                   cfg_.integrator.scheme.c_str(), total_particles(), loop.clock.step, loop.stats.sweeps, state_drift(),
                   seconds_since(wall0_));
  }

  // A run can stay finite and still be garbage: "ok" needs every step converged (unless
  // --allow-unconverged) and the state energy within --energy-bound of E0 (an explicit scheme
  // beyond its stability limit, an unconverged IMP). (No step is below --dt-min: adaptive control
  // stops as diverged before that.) Otherwise the status is "suspect"; files are kept whole.
  void judge_result() {
    const RunLoop<Real, Dim>& loop = *run_.loop;
    const double drift = state_drift();
    const bool finished = code_ == exit_code::ok;  // a run that stopped early has its own status
    std::vector<std::string> faults;
    const std::string drifted = fmt::format("the state energy changed by {:+.3g} % over the run", 100 * drift);
    if (finished && !(std::fabs(drift) <= cfg_.limits.energy_bound))  // NaN drift is a fault too
      faults.push_back(drifted + fmt::format(", more than --energy-bound {}", options::format(cfg_.limits.energy_bound)));
    else if (finished && std::fabs(drift) > LimitSettings{}.energy_bound)
      warnings_.push_back(drifted);
    if (loop.stats.unconverged > 0) {
      const std::string unconverged = fmt::format(
          "{} of {} steps ended with an unconverged fixed point (the first: step {}; worst residual {:.3g}, --tol {})",
          loop.stats.unconverged, loop.clock.step, first_unconverged_, loop.stats.worst_residual, cfg_.integrator.tol);
      (finished && !cfg_.integrator.allow_unconverged ? faults : warnings_).push_back(unconverged);
    }
    if (faults.empty()) return;
    status_ = "suspect";
    code_ = exit_code::suspect;
    message_ = "the result is suspect (the files are complete): ";
    for (std::size_t k = 0; k < faults.size(); ++k) message_ += (k ? "; " : "") + faults[k];
    message_ += ". " + suspect_hint(loop.stats.unconverged > 0 && !cfg_.integrator.allow_unconverged);
  }

  // (E - E0) / E0, as summary.json's drift_state.
  double state_drift() const {
    const Ledger& l = run_.loop->ledger;
    return (l.now.total() - l.E0) / l.energy_scale();
  }

  std::string suspect_hint(bool unconverged) const {
    std::vector<std::string> h;
    if (unconverged) {
      h.push_back(fmt::format("more --max-iters (now {})", cfg_.integrator.max_iters));
      if (!run_.adaptive()) h.push_back("--dt-control adaptive");
      h.push_back("--allow-unconverged if a fixed iteration count is meant");
    } else {
      h.push_back(fmt::format("a smaller --cfl (now {})", cfg_.run.cfl));
      if (!is_implicit(cfg_.integrator.scheme)) h.push_back("an IMP scheme (--scheme imp-geometric)");
    }
    h.push_back("a larger --energy-bound if the drift is expected");
    return what_may_help(h);
  }

  RunConfig cfg_;
  Assembly<Real, Dim> run_;
  fs::path out_, source_dir_;
  bool restarted_ = false, own_dir_ = false;
  std::unique_ptr<DirectoryLock> lock_;
  std::unique_ptr<SpaceReserve> reserve_;  // rank 0's; released before the lock
  EnergyTable<Real, Dim> energy_;
  SolverTable<Real, Dim> solver_;
  ResidualLog<Real, Dim> residuals_;
  ErrorTable<Real, Dim> errors_;
  VtkSeries<Real, Dim> vtk_;
  RunState<Real, Dim> state_;
  std::string status_ = "running", message_;
  std::vector<std::string> warnings_;
  std::size_t warnings_shown_ = 0;  // the first ones were shown before the run
  int code_ = exit_code::ok;
  double wall_before_ = 0;
  long step0_ = 0, last_checkpoint_ = -1, first_unconverged_ = -1;
  std::size_t total_particles_ = std::size_t(comm().sum((long long)run_.particles.size()));
  std::chrono::steady_clock::time_point last_save_;
  const std::chrono::steady_clock::time_point wall0_ = std::chrono::steady_clock::now();
};

template <class Real, int Dim>
int run_typed(const RunConfig& cfg, const CheckpointReader* ck, std::vector<std::string> warnings) {
  Simulation<Real, Dim> sim(cfg, ck, std::move(warnings));
  return sim.run();
}

int dispatch(const RunConfig& cfg, const CheckpointReader* ck, const std::vector<std::string>& given) {
  validate(cfg);
  check_applicable(cfg, given);
  // Rules of the process rather than the configuration (options::Row cannot see them).
  if (!world().distributed() && std::find(given.begin(), given.end(), "--rebalance-threshold") != given.end())
    throw std::invalid_argument(
        "--rebalance-threshold applies to distributed runs (under mpirun, on more than one process), not a run on "
        "one process");
  // An unknown IMPSPH_SIMD is bad input: refused here, once, before the output directory is
  // touched (the arch is otherwise first asked for when summary.json is written).
  simd_arch();
  std::vector<std::string> warnings;
  if (cfg.machine.threads > machine_cores()) {
    warnings.push_back(fmt::format("--threads {} is more than the {} cores of this machine: the threads share them "
                                   "and every sweep waits for the slowest",
                                   cfg.machine.threads, machine_cores()));
    std::fprintf(stderr, "impsph: warning: %s\n", warnings.back().c_str());
  }
  // The residual is in units of rho0 and c0: a tolerance that is not small against the flow's
  // own density perturbation leaves a fixed-point error of the order of the flow (at Ma 1e-7 and
  // the default --tol the state energy drifts by 10 % in 20 steps).
  const double perturbation = make_scene(cfg.scene).perturbation;
  if (is_implicit(cfg.integrator.scheme) && cfg.integrator.tol > 1e-2 * perturbation) {
    warnings.push_back(fmt::format("--tol {} is not small against the flow's density perturbation ({:.3g} rho0): the "
                                   "fixed point's error is a sizeable part of the flow; use --tol {:.1g} or less",
                                   cfg.integrator.tol, perturbation, 1e-2 * perturbation));
    std::fprintf(stderr, "impsph: warning: %s\n", warnings.back().c_str());
  }
  if (cfg.machine.threads > 0) omp_set_num_threads(cfg.machine.threads);
  const bool single = cfg.machine.precision == "float";
  if (cfg.scene.dim == 2)
    return single ? run_typed<float, 2>(cfg, ck, warnings) : run_typed<double, 2>(cfg, ck, warnings);
  return single ? run_typed<float, 3>(cfg, ck, warnings) : run_typed<double, 3>(cfg, ck, warnings);
}

}  // namespace

int run_simulation(const RunConfig& config, const std::vector<std::string>& given) {
  return dispatch(config, nullptr, given);
}

int restart_simulation(const std::string& checkpoint, const RunConfig& overrides,
                       const std::vector<std::string>& given) {
  const CheckpointReader ck = CheckpointReader::from_file(checkpoint, world());
  RunConfig cfg;
  try {
    cfg = config_from_json(ck.blob("config"));
  } catch (const CheckpointError&) {
    throw;
  } catch (const std::invalid_argument& e) {
    ck.fail(e.what());
  }
  // Without --out the run continues beside its checkpoint (the path saved in it may not be the
  // one to use: relative to another directory, or not representable in JSON).
  const fs::path f(checkpoint);
  cfg.output.out = f.has_parent_path() ? f.parent_path().string() : ".";
  for (const auto& option : given) {
    const options::Row<RunConfig>* row = find_option(option);
    if (!row || !row->restart_may_change)
      throw std::invalid_argument(option + " cannot change on --restart (it is the checkpointed run's)");
    row->set(cfg, row->get(overrides));
  }
  return dispatch(cfg, &ck, given);
}

}  // namespace impsph
