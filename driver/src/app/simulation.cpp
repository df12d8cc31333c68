#include "app/simulation.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <stdexcept>

#include <fmt/format.h>
#include <omp.h>

#include "app/run_core.hpp"
#include "app/signals.hpp"
#include "app/stepped_run.hpp"

namespace impsph {

namespace {

// A run of the command line: the stepping core (run_core.hpp) with the output directory (its
// lock, clean-up and reserve), checkpoints, progress, the final summary and the messages. The
// command runs it to the end (run()); the Python module steps it (SteppedRun), with or without
// an output directory.
//
// Distributed (under mpirun): every rank runs the same steps on its particles; the files, the
// lock, the summary and the messages are rank 0's (the other ranks' tables are muted), the VTK
// snapshots have a piece per rank, every rank writes its own particles into the checkpoint. A stop request
// on any rank stops all at the same iteration; a failure of one rank's files is raised on all.
//
// Status in summary.json: "running" from before the first step, then the run's end (RunCore: ok,
// suspect, diverged, interrupted, failed). A run killed without a chance to write (kill -9)
// leaves "running" with its pid.
template <class Real, int Dim>
class Simulation final : public RunCore<Real, Dim>, public SteppedRun {
  using Core = RunCore<Real, Dim>;
  using Core::cfg_, Core::assembly_, Core::vtk_,
      Core::status_, Core::message_, Core::warnings_, Core::warnings_shown_, Core::code_, Core::wall0_, Core::comm,
      Core::tables, Core::parts, Core::fail, Core::judge_result, Core::state_drift, Core::total_particles;

 public:
  // stepped: by a host (no messages on stderr; a stop is what the host's check says).
  Simulation(const RunConfig& cfg, const CheckpointReader* ck, std::vector<std::string> warnings, bool stepped)
      : Core(cfg, ck, std::move(warnings)), out_(cfg.output.out), files_(!out_.empty()), stepped_(stepped) {
    if (ck) {
      const fs::path f(ck->source());
      source_dir_ = f.has_parent_path() ? f.parent_path() : fs::path(".");
      restarted_ = true;
    }
    if (!stepped_) {
      this->stop_check = [this] { return stop_agreed(); };
      this->stop_cause = [] { return stopped_by(); };
    }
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
    } catch (const std::exception& e) {
      fail_or_abort(exit_code::failure, e);
    }
    finish();
    return code_;
  }

  // The stepped run's start: the directory claimed and the files begun, as run()'s.
  void open() {
    if (!files_) return;
    collectively(comm(), [&] { claim_output(); });
    ended_on_failure([&] { start_files(); });
  }

  // After every step (the tables and VTK have seen it): checkpoints and progress.
  void on_step(const RunLoop<Real, Dim>& loop, const StepReport& rep, double dt) override {
    Core::on_step(loop, rep, dt);
    const long every = cfg_.output.checkpoint_every;
    if (every > 0 && loop.clock.step % every == 0) {
      write_checkpoint();
      last_save_ = std::chrono::steady_clock::now();
      save_summary();
    }
    // Rank 0's files only: the other ranks need not agree on the time.
    if (files_ && comm().root() && !stop_requested() && seconds_since(last_save_) >= cfg_.output.progress_interval) {
      last_save_ = std::chrono::steady_clock::now();
      flush_files(false);
      save_summary(false);  // progress: no fsync (a crash still finds a whole file)
      progress();
    }
  }

  // SteppedRun
  void set_stop_check(std::function<bool()> stop) override { this->stop_check = std::move(stop); }
  Advance step(std::string* why) override {
    if (closed_) throw std::invalid_argument("the run has ended (" + status_ + "): " + message_);
    if (Core::finished())
      throw std::invalid_argument(fmt::format("the run is at its end (step {}, t c0 = {:.6g}, --t-end {}, --steps {})",
                                              steps(), time(), cfg_.time.t_end, cfg_.time.step_limit));
    Advance a = Advance::stepped;
    ended_on_failure([&] {
      if (step0_ < 0) step0_ = assembly_.loop->clock.step;
      a = this->advance(why);
    });
    if (a == Advance::ended) finish();
    return a;
  }
  bool finished() const override { return Core::finished(); }
  void set_t_end(double t_end) override { this->Core::set_t_end(t_end); }
  double time() const override { return assembly_.time_in_units(assembly_.loop->clock.t); }
  long steps() const override { return assembly_.loop->clock.step; }
  const RunConfig& config() const override { return cfg_; }
  std::string status() const override { return status_; }
  std::string message() const override { return message_; }
  std::string table(const std::string& file) const override {
    for (std::size_t k = 0; k < run_file_names.size(); ++k)
      if (file == run_file_names[k]) return this->table_text(RunFile(k));
    return "";
  }
  std::string summary_json() const override { return Core::summary_json(); }
  void checkpoint(const std::string& path) override {
    ended_on_failure([&] { write_checkpoint_to(path); });
  }
  void flush() override {
    ended_on_failure([&] { flush_files(false); });
  }
  void close() override {
    if (closed_) return;
    if (status_ == "running") {
      if (Core::finished()) {
        status_ = "ok";
      } else {
        status_ = "interrupted";
        code_ = exit_code::interrupted;
        message_ = fmt::format("closed at step {} (t c0 = {:.4g}), before the end", steps(), time());
      }
    }
    finish();
  }
  bool closed() const override { return closed_; }
  int dim() const override { return Dim; }
  bool single_precision() const override { return sizeof(Real) == 4; }
  std::vector<FieldRef> fields() override {
    std::vector<FieldRef> f;
    Particles<Real, Dim>& P = assembly_.particles;
    for (auto& fd : P.fields()) f.push_back({fd.name, fd.values.data(), P.size(), fd.keep == Keep::carried});
    return f;
  }
  const std::vector<std::uint32_t>& ids() const override { return assembly_.particles.ids(); }
  void pressures(void* out) const override {
    const Particles<Real, Dim>& P = assembly_.particles;
    const Real* rho = P[P.rho()];
    Real* p = static_cast<Real*>(out);
    for (std::size_t i = 0; i < P.size(); ++i) p[i] = assembly_.model->pressure(rho[i]);
  }

 private:
  // A stop requested on any rank (distributed: every rank asks at the same points).
  bool stop_agreed() const { return comm().distributed() ? comm().any(stop_requested()) : stop_requested(); }

  // A stepped run's failure (its files) ends it, as the command's run, and is raised.
  template <class F>
  void ended_on_failure(F&& f) {
    try {
      f();
    } catch (const std::exception& e) {
      fail(dynamic_cast<const std::invalid_argument*>(&e) ? exit_code::bad_input : exit_code::failure,
           failure_text(e));
      finish();
      throw;
    }
  }

  // An error of this rank alone, distributed, cannot wait for the others (they may be in a
  // collective): it ends the whole job. Agreed errors and a single rank end the run normally.
  void fail_or_abort(int code, const std::exception& e) {
    const std::string message = failure_text(e);
    if (comm().distributed() && !is_agreed(e)) {
      std::fprintf(stderr, "impsph: rank %d: %s\n", comm().rank(), message.c_str());
      abort_all(code);
    }
    fail(code, message);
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
    if (own_dir_) remove_files_after(out_, assembly_.loop->clock.step);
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
    RunLoop<Real, Dim>& loop = *assembly_.loop;
    if (vtk_.enabled() && vtk_.empty()) vtk_.write(loop);
  }

  void loop_until_done() {
    last_save_ = std::chrono::steady_clock::now();
    step0_ = assembly_.loop->clock.step;
    while (!Core::finished()) {
      std::string why;
      switch (this->advance(&why)) {
        case Advance::stepped: continue;
        case Advance::ended: return;
        case Advance::interrupted:
          status_ = "interrupted";
          code_ = exit_code::interrupted;
          message_ = why;
          return;
      }
    }
    status_ = "ok";
  }

  void flush_files(bool sync) {
    if (!comm().root()) return;
    for (Table* t : tables()) t->flush(sync);
    vtk_.flush(sync);
  }

  // Every rank writes its own particles into the one file (CheckpointWriter::write: MPI-IO when
  // distributed). Each part that can fail on some ranks is agreed before the next collective.
  void write_checkpoint_to(const fs::path& path) {
    collectively(comm(), [&] { flush_files(true); });  // the checkpoint records the tables' lengths
    std::optional<CheckpointWriter> w;
    collectively(comm(), [&] {
      w.emplace(sizeof(Real), Dim, comm());
      this->add_to_checkpoint(*w);
    });
    collectively(comm(), [&] { w->write(path); });
  }
  void write_checkpoint() {
    const long step = assembly_.loop->clock.step;
    write_checkpoint_to(out_ / checkpoint_name(step));
    collectively(comm(), [&] {
      if (comm().root()) prune_checkpoints(out_, step, cfg_.output.keep_checkpoints);
    });
    last_checkpoint_ = step;
  }

  void save_summary(bool sync = true) {
    if (files_ && comm().root()) write_file_atomic(out_ / file_name(RunFile::summary), summary_json(), sync);
  }

  void progress() const {
    if (cfg_.output.quiet || stepped_ || !comm().root()) return;
    const RunLoop<Real, Dim>& loop = *assembly_.loop;
    const double rate = double(loop.clock.step - step0_) / seconds_since(wall0_);
    const long total = assembly_.total_steps();
    std::fprintf(stderr, "impsph: step %ld/%ld  t c0 %.3f  residual %.2e  drift %+.3e  %.3g steps/s  %.0f s left\n",
                 loop.clock.step, total, assembly_.time_in_units(loop.clock.t), loop.stats.worst_residual,
                 state_drift(), rate,
                 double(total - loop.clock.step) / rate);
  }


  // Every exit path ends here: the files completed, the final status written, the messages.
  void finish() {
    if (closed_) return;
    closed_ = true;
    const RunLoop<Real, Dim>& loop = *assembly_.loop;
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
    if (stepped_) {  // the host reports the status; another run may have the directory now
      lock_.reset();
      return;
    }
    // Warnings are not progress: --quiet does not hide them.
    for (std::size_t k = warnings_shown_; k < warnings_.size(); ++k)
      std::fprintf(stderr, "impsph: warning: %s\n", warnings_[k].c_str());
    if (!message_.empty()) std::fprintf(stderr, "impsph: %s\n", message_.c_str());
    if (!cfg_.output.quiet && code_ == exit_code::ok)
      std::fprintf(stderr, "impsph: %s, %zu particles, %ld steps, %ld sweeps, state drift %+.3e, %.2f s\n",
                   cfg_.integrator.scheme.c_str(), total_particles(), loop.clock.step, loop.stats.sweeps, state_drift(),
                   seconds_since(wall0_));
  }

  fs::path out_, source_dir_;
  bool files_ = true, stepped_ = false, closed_ = false;
  bool restarted_ = false, own_dir_ = false;
  std::unique_ptr<DirectoryLock> lock_;
  std::unique_ptr<SpaceReserve> reserve_;  // rank 0's; released before the lock
  long step0_ = -1, last_checkpoint_ = -1;
  std::chrono::steady_clock::time_point last_save_ = std::chrono::steady_clock::now();
};


// The four instantiations: fn(Real{}, std::integral_constant<int, Dim>{}).
template <class Fn>
decltype(auto) typed(const RunConfig& cfg, Fn&& fn) {
  const bool single = cfg.machine.precision == "float";
  if (cfg.scene.dim == 2)
    return single ? fn(float{}, std::integral_constant<int, 2>{}) : fn(double{}, std::integral_constant<int, 2>{});
  return single ? fn(float{}, std::integral_constant<int, 3>{}) : fn(double{}, std::integral_constant<int, 3>{});
}

// Every check of a run's settings before it starts; returns the warnings (shown on stderr).
std::vector<std::string> check_run(const RunConfig& cfg, const std::vector<std::string>& given, bool needs_out) {
  validate(cfg, needs_out);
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
  const auto warn = [&](std::string w) {
    std::fprintf(stderr, "impsph: warning: %s\n", w.c_str());
    warnings.push_back(std::move(w));
  };
  if (cfg.machine.threads > machine_cores())
    warn(fmt::format("--threads {} is more than the {} cores of this machine: the threads share them and every sweep "
                     "waits for the slowest",
                     cfg.machine.threads, machine_cores()));
  // The residual is in units of rho0 and c0: a tolerance that is not small against the flow's
  // own density perturbation leaves a fixed-point error of the order of the flow (at Ma 1e-7 and
  // the default --tol the state energy drifts by 10 % in 20 steps).
  const double perturbation = make_scene(cfg.scene).perturbation;
  if (is_implicit(cfg.integrator.scheme) && cfg.integrator.tol > 1e-2 * perturbation)
    warn(fmt::format("--tol {} is not small against the flow's density perturbation ({:.3g} rho0): the fixed point's "
                     "error is a sizeable part of the flow; use --tol {:.1g} or less",
                     cfg.integrator.tol, perturbation, 1e-2 * perturbation));
  if (cfg.machine.threads > 0) omp_set_num_threads(cfg.machine.threads);
  return warnings;
}

int dispatch(const RunConfig& cfg, const CheckpointReader* ck, const std::vector<std::string>& given) {
  const std::vector<std::string> warnings = check_run(cfg, given, true);
  return typed(cfg, [&](auto real, auto dim) {
    Simulation<decltype(real), decltype(dim)::value> sim(cfg, ck, warnings, false);
    return sim.run();
  });
}

std::unique_ptr<SteppedRun> open_typed(const RunConfig& cfg, const CheckpointReader* ck,
                                       const std::vector<std::string>& given) {
  if (cfg.output.out.empty())
    for (const char* option : {"vtk-every", "checkpoint-every"})
      if (find_option(option)->get(cfg) != find_option(option)->get(RunConfig{}))
        throw std::invalid_argument(fmt::format("--{} needs an output directory (out=)", option));
  const std::vector<std::string> warnings = check_run(cfg, given, false);
  return typed(cfg, [&](auto real, auto dim) -> std::unique_ptr<SteppedRun> {
    auto sim = std::make_unique<Simulation<decltype(real), decltype(dim)::value>>(cfg, ck, warnings, true);
    sim->open();
    return sim;
  });
}

// The checkpointed run's configuration with the options of given taken from overrides (only
// those that may change on a restart); the output directory is the checkpoint's.
RunConfig restart_config(const CheckpointReader& ck, const std::string& checkpoint, const RunConfig& overrides,
                         const std::vector<std::string>& given) {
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
  return cfg;
}

}  // namespace

int run_simulation(const RunConfig& config, const std::vector<std::string>& given) {
  return dispatch(config, nullptr, given);
}

int restart_simulation(const std::string& checkpoint, const RunConfig& overrides,
                       const std::vector<std::string>& given) {
  const CheckpointReader ck = CheckpointReader::from_file(checkpoint, world());
  return dispatch(restart_config(ck, checkpoint, overrides, given), &ck, given);
}

std::unique_ptr<SteppedRun> open_run(const RunConfig& config, const std::vector<std::string>& given) {
  return open_typed(config, nullptr, given);
}

std::unique_ptr<SteppedRun> open_restart(const std::string& checkpoint, const RunConfig& overrides,
                                         const std::vector<std::string>& given) {
  const CheckpointReader ck = CheckpointReader::from_file(checkpoint, world());
  RunConfig cfg = restart_config(ck, checkpoint, overrides, given);
  // Without an output directory there is nowhere to write snapshots or checkpoints.
  if (std::find(given.begin(), given.end(), "--out") == given.end()) {
    cfg.output.out.clear();
    cfg.output.vtk_every = RunConfig{}.output.vtk_every;
    cfg.output.checkpoint_every = RunConfig{}.output.checkpoint_every;
  }
  return open_typed(cfg, &ck, given);
}

}  // namespace impsph
