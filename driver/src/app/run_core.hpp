#pragma once
// The stepping core of a run: the assembly, its tables, the checks of its settings, one step with
// its outcome (diverged, interrupted, stopped at --max-steps), the run's judgement and summary.
// The command line's run (simulation.cpp: the output directory, signals, checkpoints, progress)
// and the Python module's Simulation both step through it.
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <omp.h>
#include <unistd.h>

#include "app/assembly.hpp"
#include "app/exit_codes.hpp"
#include "app/stepped_run.hpp"
#include "impsph/operators.hpp"
#include "io/writers.hpp"
#include "parallel/collective.hpp"

namespace impsph {

// "What may help: a, b or c".
inline std::string what_may_help(const std::vector<std::string>& remedies) {
  std::string s = "What may help: ";
  for (std::size_t k = 0; k < remedies.size(); ++k)
    s += (k ? (k + 1 == remedies.size() ? " or " : ", ") : "") + remedies[k];
  return s;
}

// Thrown from the fixed-point loop when a stop was asked for; the run loop rolls the step back.
struct Interrupted : std::runtime_error {
  using std::runtime_error::runtime_error;
};

inline double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Status: "running" until the owner ends the run: "ok" (it did what was asked), "suspect" (exit
// 4, judge_result), "diverged" (exit 3), "interrupted" (130), "failed" (1, or 2 for input found
// bad only once the run had started).
template <class Real, int Dim>
class RunCore : public RunObserver<Real, Dim>, public Persistent {
 public:
  // A fresh run, or (with a checkpoint) the continuation of one. Everything that can be checked
  // before anything is written is checked here (std::invalid_argument).
  RunCore(const RunConfig& cfg, const CheckpointReader* ck, std::vector<std::string> warnings)
      : cfg_(cfg),
        assembly_(cfg),
        tables_(make_tables<RunTables<Real, Dim>>({cfg_.output, assembly_.scene})),
        vtk_(cfg.output.out, cfg.output.vtk_every),
        state_(*assembly_.loop),
        warnings_(std::move(warnings)),
        warnings_shown_(warnings_.size()) {
    RunLoop<Real, Dim>& loop = *assembly_.loop;
    if (!comm().root())
      for (Table* t : all_tables()) t->mute();
    std::apply([&](auto&... t) { (loop.observe(&t), ...); }, tables_);
    loop.observe(&vtk_);
    loop.observe(this);
    if (ck) {
      for (Persistent* p : parts()) p->restore(*ck);
    } else {
      std::apply([&](auto&... t) { (start_table(t, loop), ...); }, tables_);
    }
    // The scene's numbers, at its initial state (a restart's scene was checked when its run began;
    // what a checkpoint restores is checked by its reader and by the first step).
    if (!ck) check_scene();
    check_plan();
  }

  // Whether a stop was asked for (asked after every fixed-point iteration and every step; the
  // owner's: signals, or the Python interpreter's pending Ctrl-C). Distributed runs must answer
  // the same on every rank.
  std::function<bool()> stop_check = [] { return false; };
  // " by SIGINT", for the messages.
  std::function<std::string()> stop_cause = [] { return std::string(); };

  // After every fixed-point iteration: a stop request ends the step here (it is rolled back).
  void on_iteration(long step, int iteration, double) override {
    if (stop_check())
      throw Interrupted(fmt::format("interrupted{} in iteration {} of step {}", stop_cause(), iteration, step));
  }

  void on_step(const RunLoop<Real, Dim>& loop, const StepReport& rep, double) override {
    if (!rep.converged && first_unconverged_ < 0) first_unconverged_ = loop.clock.step;
  }

  // The run's own part of a checkpoint: the wall time so far.
  void save(CheckpointWriter& w) const override {
    const double wall = wall_before_ + seconds_since(wall0_);
    w.add_array("wall_s", &wall, 1);
  }
  void restore(const CheckpointReader& r) override { wall_before_ = r.array<double>("wall_s", 1)[0]; }

  // One accepted step towards the end (the caller checks finished() first). On ended the status
  // is "failed" (--max-steps) or "diverged" (the state is the last completed step's); on
  // interrupted *why says so.
  Advance advance(std::string* why) {
    RunLoop<Real, Dim>& loop = *assembly_.loop;
    if (loop.clock.step >= cfg_.limits.max_steps) {
      status_ = "failed";
      code_ = exit_code::failure;
      message_ = fmt::format(
          "stopped at --max-steps {} at t c0 = {:.4g}, before --t-end {}: adaptive control cut the step to {:.3g} of "
          "the requested; raise --max-steps, or lower --cfl",
          cfg_.limits.max_steps, assembly_.time_in_units(loop.clock.t), cfg_.time.t_end, loop.control.dt() / assembly_.dt);
      return Advance::ended;
    }
    try {
      loop.step(assembly_.next_dt());
    } catch (const Diverged& e) {
      status_ = "diverged";
      code_ = exit_code::diverged;
      message_ = fmt::format("diverged at step {} (t c0 = {:.4g}): {}. {}", loop.clock.step + 1,
                             assembly_.time_in_units(loop.clock.t), e.what(), divergence_hint());
      return Advance::ended;
    } catch (const Interrupted& e) {
      residuals_.rollback();
      *why = fmt::format("{}: rolled back to step {}, the last completed one", e.what(), loop.clock.step);
      return Advance::interrupted;
    }
    if (stop_check()) {
      *why = fmt::format("interrupted{} after step {}", stop_cause(), loop.clock.step);
      return Advance::interrupted;
    }
    return Advance::stepped;
  }

  bool finished() const { return assembly_.finished(); }
  const Assembly<Real, Dim>& assembly() const { return assembly_; }
  Assembly<Real, Dim>& assembly() { return assembly_; }
  const RunConfig& config() const { return cfg_; }
  const std::string& status() const { return status_; }
  const std::string& message() const { return message_; }
  int exit_code() const { return code_; }
  // The run's end moved (the Python module's run(t_end=...)): checked as a new run's plan.
  void set_t_end(double t_end) {
    const RunConfig before = cfg_;
    cfg_.time.t_end = assembly_.config.time.t_end = t_end;
    assembly_.t_end = t_end * assembly_.scene.length / assembly_.scene.c0;
    try {
      options::validate(all_options(), cfg_);
      check_plan();
    } catch (...) {
      cfg_ = assembly_.config = before;
      assembly_.t_end = before.time.t_end * assembly_.scene.length / assembly_.scene.c0;
      throw;
    }
  }
  // A table's content so far (header and rows): energy.csv, solver.csv, ...
  std::string table_text(RunFile f) const {
    const auto list = std::apply([](const auto&... t) { return std::vector<const Table*>{&t...}; }, tables_);
    for (const Table* t : list)
      if (t->file() == file_name(f)) return t->content();
    return "";
  }
  // Every part of a checkpoint, the configuration first (CheckpointWriter::write then writes it).
  void add_to_checkpoint(CheckpointWriter& w) {
    w.add_text("config", config_to_json(cfg_));
    for (Persistent* p : parts()) p->save(w);
  }

 protected:
  const Communicator& comm() const { return assembly_.particles.comm(); }

  // The checkpoint's parts, in the order they are saved.
  std::vector<Persistent*> parts() {
    std::vector<Persistent*> p{&state_};
    for (Table* t : all_tables()) p.push_back(t);
    p.push_back(&vtk_);
    p.push_back(this);
    return p;
  }
  std::vector<Table*> all_tables() {
    return std::apply([](auto&... t) { return std::vector<Table*>{&t...}; }, tables_);
  }
  // The tables this run writes files of.
  std::vector<Table*> tables() {
    std::vector<Table*> t;
    for (Table* x : all_tables())
      if (x->enabled()) t.push_back(x);
    return t;
  }
  // A fresh run's row of step 0, for the tables that have one.
  template <class T>
  static void start_table(T& t, const RunLoop<Real, Dim>& loop) {
    if constexpr (has_start<T>(0)) t.start(loop);
  }
  template <class T>
  static constexpr auto has_start(int) -> decltype(std::declval<T&>().start(std::declval<const RunLoop<Real, Dim>&>()), true) {
    return true;
  }
  template <class T>
  static constexpr bool has_start(...) {
    return false;
  }

  // The scene and model as numbers a run can work with: a finite pressure scale and energy, and
  // particles that interact (bad input otherwise, exit 2).
  void check_scene() {
    const Scene& sc = assembly_.scene;
    const double scale = sc.rho0 * sc.c0 * sc.c0;
    if (!std::isfinite(scale) || !(scale > 0) || !std::isfinite(assembly_.loop->ledger.E0))
      throw std::invalid_argument(fmt::format(
          "the scene's sound speed c0 = {:.6g} (--mach {}) gives a pressure scale rho0 c0^2 = {:.6g} and an energy E0 = "
          "{:.6g} that {} cannot hold",
          sc.c0, cfg_.scene.mach, scale, assembly_.loop->ledger.E0, sizeof(Real) == 4 ? "float" : "double"));
    Particles<Real, Dim>& P = assembly_.particles;
    CellListOptions<Real, Dim> opt;
    opt.radius = SphKernel<Real, Dim>(Real(sc.h)).support;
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
    const RunLoop<Real, Dim>& loop = *assembly_.loop;
    const double dt = assembly_.dt;
    if (!std::isnormal(dt) || dt <= 0)
      throw std::invalid_argument(fmt::format("--cfl {} gives the time step dt = cfl h / c0 = {:.6g} (h = {:.6g}, c0 = "
                                              "{:.6g}): not a usable step",
                                              cfg_.time.cfl, dt, assembly_.scene.h, assembly_.scene.c0));
    if (assembly_.finished())
      throw std::invalid_argument(fmt::format(
          "nothing to run: the run is at step {} (t c0 = {:.6g}), where --steps {} / --t-end {} end it", loop.clock.step,
          assembly_.time_in_units(loop.clock.t), cfg_.time.step_limit, cfg_.time.t_end));
    const double planned = assembly_.planned_steps();
    const long limit = cfg_.limits.max_steps;
    if (!(planned <= double(limit - loop.clock.step)))
      throw std::invalid_argument(fmt::format(
          "the settings imply {:.4g} steps ({}--t-end {} at dt = {:.4g} = --cfl {} h / c0{}), more than --max-steps {}; "
          "raise --max-steps, or run a larger --cfl, a smaller --t-end or fewer --steps",
          planned, loop.clock.step > 0 ? fmt::format("from step {} to ", loop.clock.step) : "", cfg_.time.t_end, dt,
          cfg_.time.cfl, assembly_.adaptive() ? "; an adaptive run takes at least as many" : "", limit));
    // The smallest step must move the clock by what it says: 1000 units of the clock's rounding
    // at the end of the run resolve it to 0.1 %.
    if (assembly_.adaptive() && std::isfinite(assembly_.t_end)) {
      const double floor = 1000 * (std::nextafter(assembly_.t_end, HUGE_VAL) - assembly_.t_end);
      if (!(loop.control.dt_min() >= floor))
        throw std::invalid_argument(fmt::format(
            "--dt-min {} gives a smallest step of {:.3g} t c0, which the clock (a double) does not resolve at --t-end "
            "{}; it needs --dt-min at least {:.3g}",
            options::format(cfg_.time.effective_dt_min()), assembly_.time_in_units(loop.control.dt_min()), cfg_.time.t_end,
            cfg_.time.effective_dt_min() * floor / loop.control.dt_min()));
    }
  }


  // What may help a run that diverged, for its scheme and settings.
  std::string divergence_hint() const {
    std::vector<std::string> h;
    h.push_back(fmt::format("a smaller --cfl (now {})", cfg_.time.cfl));
    if (assembly_.adaptive())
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

 public:
  // summary.json: the run so far (status "running" until its owner ends it).
  std::string summary_json() const {
    const RunLoop<Real, Dim>& loop = *assembly_.loop;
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
                        {"drift_state", state_drift()},
                        {"drift_int", (l.integrated() - l.E0) / es},
                        {"max_state_vs_int", l.max_state_vs_int},
                        {"status", status_},
                        {"message", message_},
                        {"warnings", warnings_},
                        {"exit_code", status_ == "running" ? nlohmann::json(nullptr) : nlohmann::json(code_)},
                        {"pid", long(::getpid())},
                        {"E0", l.E0},
                        {"t_c0", assembly_.time_in_units(loop.clock.t)},
                        {"dt", assembly_.dt},
                        {"h", assembly_.scene.h},
                        {"c0", assembly_.scene.c0},
                        {"iters_mean", steps ? double(st.iters_total) / double(steps) : 0.0},
                        {"iters_max", st.iters_max},
                        {"sweeps_per_step", steps ? double(st.sweeps) / double(steps) : 0.0},
                        {"unconverged_steps", st.unconverged},
                        {"first_unconverged_step", first_unconverged_},
                        {"residual_worst", st.worst_residual},
                        {"sorts", st.sorts},
                        {"list_widenings", assembly_.integrator->list_widenings()},
                        {"rejected_steps", loop.control.rejected()},
                        {"dt_min_used", loop.control.cfl_min_used()},
                        {"cfl_mean", loop.control.cfl_mean()},
                        {"dt_reason", loop.control.reason()},
                        {"max_momentum", l.momentum_scale > 0 ? l.max_momentum / l.momentum_scale : l.max_momentum},
                        {"preconditioner", is_implicit(cfg_.integrator.scheme) ? cfg_.solver.preconditioner : "none"},
                        {"multigrid_setups", st.work.setups},
                        {"krylov_iterations", st.work.krylov},
                        {"preconditioner_applies", st.work.applies},
                        {"preconditioner_share", wall > 0 ? st.work.preconditioner_s / wall : 0.0},
                        {"work_per_t_c0", work_per_t_c0(st, assembly_.time_in_units(loop.clock.t))},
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

  // A run can stay finite and still be garbage: "ok" needs every step converged (unless
  // --allow-unconverged) and the state energy within --energy-bound of E0 (an explicit scheme
  // beyond its stability limit, an unconverged IMP). (No step is below --dt-min: adaptive control
  // stops as diverged before that.) Otherwise the status is "suspect"; files are kept whole.
  void judge_result() {
    const RunLoop<Real, Dim>& loop = *assembly_.loop;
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
    const Ledger& l = assembly_.loop->ledger;
    return (l.now.total() - l.E0) / l.energy_scale();
  }

 protected:
  std::string suspect_hint(bool unconverged) const {
    std::vector<std::string> h;
    if (unconverged) {
      h.push_back(fmt::format("more --max-iters (now {})", cfg_.integrator.max_iters));
      if (!assembly_.adaptive()) h.push_back("--dt-control adaptive");
      h.push_back("--allow-unconverged if a fixed iteration count is meant");
    } else {
      h.push_back(fmt::format("a smaller --cfl (now {})", cfg_.time.cfl));
      if (!is_implicit(cfg_.integrator.scheme)) h.push_back("an IMP scheme (--scheme imp-geometric)");
    }
    h.push_back("a larger --energy-bound if the drift is expected");
    return what_may_help(h);
  }

  RunConfig cfg_;
  Assembly<Real, Dim> assembly_;
  RunTables<Real, Dim> tables_;
  EnergyTable<Real, Dim>& energy_ = std::get<EnergyTable<Real, Dim>>(tables_);
  SolverTable<Real, Dim>& solver_ = std::get<SolverTable<Real, Dim>>(tables_);
  ResidualLog<Real, Dim>& residuals_ = std::get<ResidualLog<Real, Dim>>(tables_);
  ErrorTable<Real, Dim>& errors_ = std::get<ErrorTable<Real, Dim>>(tables_);
  VtkSeries<Real, Dim> vtk_;
  RunState<Real, Dim> state_;
  std::string status_ = "running", message_;
  std::vector<std::string> warnings_;
  std::size_t warnings_shown_ = 0;  // the first ones were shown before the run
  int code_ = exit_code::ok;
  double wall_before_ = 0;
  long first_unconverged_ = -1;
  std::size_t total_particles_ = std::size_t(comm().sum((long long)assembly_.particles.size()));
  const std::chrono::steady_clock::time_point wall0_ = std::chrono::steady_clock::now();
};

}  // namespace impsph
