#include "simulation.hpp"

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

#include "checkpoint.hpp"
#include "impsph/operators.hpp"
#include "integrator.hpp"
#include "output.hpp"
#include "scene.hpp"

namespace impsph {

namespace fs = std::filesystem;

namespace {

std::atomic<bool> stop_requested{false};
extern "C" void on_signal(int) { stop_requested = true; }

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Everything about a run that is not particle data and that a restart must carry on with.
struct RunRecord {
  long sweeps = 0, sorts = 0, unconverged = 0, iters_total = 0;
  int iters_max = 0;
  double worst_residual = 0, max_state_vs_int = 0, max_momentum = 0;
  double E0 = 0, momentum_scale = 0, wall_before = 0;
  std::vector<PvdEntry> pvd;

  std::string to_json() const {
    nlohmann::json p = nlohmann::json::array();
    for (const auto& e : pvd) p.push_back({e.time, e.file});
    return nlohmann::json{{"sweeps", sweeps}, {"sorts", sorts}, {"unconverged", unconverged},
                          {"iters_total", iters_total}, {"iters_max", iters_max}, {"worst_residual", worst_residual},
                          {"max_state_vs_int", max_state_vs_int}, {"max_momentum", max_momentum}, {"E0", E0},
                          {"momentum_scale", momentum_scale}, {"wall_before", wall_before}, {"pvd", p}}
        .dump(-1, ' ', false, nlohmann::json::error_handler_t::strict);
  }
  static RunRecord from_json(const std::string& text) {
    try {
      const auto j = nlohmann::json::parse(text);
      RunRecord r;
      r.sweeps = j.at("sweeps");
      r.sorts = j.at("sorts");
      r.unconverged = j.at("unconverged");
      r.iters_total = j.at("iters_total");
      r.iters_max = j.at("iters_max");
      r.worst_residual = j.at("worst_residual");
      r.max_state_vs_int = j.at("max_state_vs_int");
      r.max_momentum = j.at("max_momentum");
      r.E0 = j.at("E0");
      r.momentum_scale = j.at("momentum_scale");
      r.wall_before = j.at("wall_before");
      for (const auto& e : j.at("pvd")) r.pvd.push_back({e.at(0).get<double>(), e.at(1).get<std::string>()});
      return r;
    } catch (const nlohmann::json::exception& e) {
      throw CheckpointError(std::string("checkpoint run record: ") + e.what());
    }
  }
};

const char* energy_header = "step,t,t_c0,dt,Ek,Ec,E,Ek_int,Ec_int,E_int,Pk,Pc,iters,residual";
const char* solver_header =
    "step,iters,sweeps,residual,residual_max,residual_power,converged,relax_factor,sorts,restarts,backtracks";
const char* residual_header = "step,iter,residual";

template <class Real, int Dim>
class Simulation {
 public:
  // A fresh run, or (with a checkpoint) the continuation of one.
  Simulation(const RunConfig& cfg, const CheckpointReader* ck)
      : cfg_(cfg), scene_(normal_impact<Real, Dim>(cfg)), out_(cfg.out) {
    check_supported(scene_.terms);
    State<Real, Dim>& s = scene_.state;
    const Energies<Real, Dim> e0 = state_energies<Real, Dim>(s.u, s.rho, s.m, scene_.eos);
    rec_.E0 = e0.total();
    rec_.momentum_scale = deterministic_sum(s.n, [&](std::size_t i) {
      double u2 = 0;
      for (int d = 0; d < Dim; ++d) u2 += double(s.u[d][i]) * double(s.u[d][i]);
      return double(s.m[i]) * std::sqrt(u2);
    });
    s.ek_int = e0.kinetic;
    s.ec_int = e0.compression;
    integrator_ = make_integrator<Real, Dim>(s, scene_.eos, integrator_settings(cfg, scene_.h, energy_scale()));
    if (ck) {
      restore(*ck);
    } else {
      energy_row(0.0, e0, Powers{}, 0, 0.0);
    }
    e_last_ = state_energies<Real, Dim>(s.u, s.rho, s.m, scene_.eos);
    if (cfg_.log_residuals)
      integrator_->on_iteration = [this](int it, double r) {
        residual_log_.add_row(fmt::format("{},{},{:.9e}", scene_.state.step + 1, it, r));
      };
  }

  int run() {
    prepare_output_dir(out_);
    if (cfg_.vtk_every > 0) prepare_output_dir(out_ / "vtk");
    State<Real, Dim>& s = scene_.state;
    if (cfg_.vtk_every > 0 && rec_.pvd.empty()) write_vtk();

    const long steps_to_end = std::max(1L, long(std::ceil(scene_.t_end / scene_.dt - 1e-9)));
    const long total_steps = cfg_.max_steps > 0 ? std::min(cfg_.max_steps, steps_to_end) : steps_to_end;
    stop_requested = false;
    auto old_int = std::signal(SIGINT, on_signal);
    auto old_term = std::signal(SIGTERM, on_signal);
    auto last_save = std::chrono::steady_clock::now();
    const long step0 = s.step;

    while (s.step < total_steps) {
      if (!advance()) break;
      if (cfg_.vtk_every > 0 && (s.step % cfg_.vtk_every == 0 || s.step == total_steps)) write_vtk();
      if (cfg_.checkpoint_every > 0 && s.step % cfg_.checkpoint_every == 0) {
        write_checkpoint();
        last_save = std::chrono::steady_clock::now();
        save();
      }
      if (stop_requested) {
        status_ = "interrupted";
        code_ = exit_code::interrupted;
        message_ = fmt::format("interrupted after step {}", s.step);
        break;
      }
      if (seconds_since(last_save) >= cfg_.progress_interval) {
        last_save = std::chrono::steady_clock::now();
        save();
        progress(step0, total_steps);
      }
    }
    std::signal(SIGINT, old_int);
    std::signal(SIGTERM, old_term);
    finish();
    return code_;
  }

 private:
  double energy_scale() const { return rec_.E0 > 0 ? rec_.E0 : 1.0; }

  // One step with its bookkeeping; false when the run must stop (divergence).
  bool advance() {
    State<Real, Dim>& s = scene_.state;
    const double remaining = scene_.t_end - s.t;
    const double dt = remaining > 0 && remaining < scene_.dt ? remaining : scene_.dt;
    StepReport rep;
    std::string failure;
    bool stepped = false;  // the step itself finished: only the end-of-step check can have failed
    try {
      rep = integrator_->step(s, dt);
      stepped = true;
      check_physical<Real, Dim>(s.x, s.u, s.rho, "end of step");
    } catch (const Diverged& e) {
      failure = e.what();
      if (stepped && is_imp(cfg_.scheme) && !rep.converged)
        failure += fmt::format(" after a fixed point that did not converge (residual {:.3g} after {} iterations)",
                               rep.residual, rep.iters);
    } catch (const std::domain_error& e) {  // the neighbour search met a state that flew apart
      failure = e.what();
    }
    if (!failure.empty()) {
      status_ = "diverged";
      code_ = exit_code::diverged;
      message_ = fmt::format("diverged at step {} (t c0 = {:.4g}): {}", s.step + 1, s.t * scene_.c0, failure);
      return false;
    }
    s.t += dt;
    ++s.step;
    s.ek_int += dt * rep.powers.kinetic;
    s.ec_int += dt * rep.powers.compression;
    e_last_ = state_energies<Real, Dim>(s.u, s.rho, s.m, scene_.eos);
    energy_row(dt, e_last_, rep.powers, rep.iters, rep.residual);
    solver_.add_row(fmt::format("{},{},{},{:.9e},{:.9e},{:.9e},{},{:.17g},{},{},{}", s.step, rep.iters, rep.sweeps,
                                rep.residual, rep.residual_max, rep.residual_power, rep.converged ? 1 : 0,
                                rep.relax_factor, rep.sorts, rep.restarts, rep.backtracks));
    rec_.sweeps += rep.sweeps;
    rec_.sorts += rep.sorts;
    rec_.iters_total += rep.iters;
    rec_.iters_max = std::max(rec_.iters_max, rep.iters);
    rec_.unconverged += rep.converged ? 0 : 1;
    rec_.worst_residual = std::max(rec_.worst_residual, rep.residual);
    rec_.max_state_vs_int =
        std::max(rec_.max_state_vs_int, std::fabs(e_last_.total() - (s.ek_int + s.ec_int)) / energy_scale());
    rec_.max_momentum = std::max(rec_.max_momentum, momentum_norm());
    return true;
  }

  double momentum_norm() const {
    const State<Real, Dim>& s = scene_.state;
    const auto p = deterministic_sums<Dim>(s.n, [&](std::size_t i) {
      std::array<double, Dim> r;
      for (int d = 0; d < Dim; ++d) r[std::size_t(d)] = double(s.m[i]) * double(s.u[d][i]);
      return r;
    });
    double n2 = 0;
    for (double c : p) n2 += c * c;
    return std::sqrt(n2);
  }

  void energy_row(double dt, const Energies<Real, Dim>& e, const Powers& p, int iters, double res) {
    const State<Real, Dim>& s = scene_.state;
    energy_.add_row(fmt::format(
        "{},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{},{:.9e}", s.step,
        s.t, s.t * scene_.c0, dt, e.kinetic, e.compression, e.total(), s.ek_int, s.ec_int, s.ek_int + s.ec_int,
        p.kinetic, p.compression, iters, res));
  }

  VtkSnapshot snapshot() const {
    const State<Real, Dim>& s = scene_.state;
    VtkSnapshot v;
    v.n = s.n;
    v.single_precision = sizeof(Real) == 4;
    v.points.assign(3 * s.n, 0.0);
    v.velocity.assign(3 * s.n, 0.0);
    v.density.resize(s.n);
    v.pressure.resize(s.n);
    v.id.resize(s.n);
    for (std::size_t i = 0; i < s.n; ++i) {
      const std::size_t o = s.id[i];  // output in the scene's original particle order
      for (int d = 0; d < Dim; ++d) {
        v.points[3 * o + std::size_t(d)] = double(s.x[d][i]);
        v.velocity[3 * o + std::size_t(d)] = double(s.u[d][i]);
      }
      v.density[o] = double(s.rho[i]);
      v.pressure[o] = double(scene_.eos.pressure(s.rho[i]));
      v.id[o] = std::uint32_t(o);
    }
    return v;
  }

  void write_vtk() {
    const State<Real, Dim>& s = scene_.state;
    const std::string name = fmt::format("particles_{:06d}.vtp", s.step);
    write_file_atomic(out_ / "vtk" / name, vtp_document(snapshot()));
    rec_.pvd.push_back({s.t, "vtk/" + name});
    write_file_atomic(out_ / "particles.pvd", pvd_document(rec_.pvd));
  }

  // The state, the rates the next step starts from, the bookkeeping and the tables so far.
  void write_checkpoint() {
    const State<Real, Dim>& s = scene_.state;
    CheckpointWriter w(sizeof(Real), Dim);
    w.add_text("config", config_to_json(cfg_));
    const std::array<double, 3> clock{s.t, s.ek_int, s.ec_int};
    w.add_array("clock", clock.data(), clock.size());
    w.add_array("step", &s.step, 1);
    const std::uint64_t n = s.n;
    w.add_array("n", &n, 1);
    for (int d = 0; d < Dim; ++d) {
      w.add_array("x" + std::to_string(d), s.x[d].data(), s.n);
      w.add_array("u" + std::to_string(d), s.u[d].data(), s.n);
    }
    w.add_array("rho", s.rho.data(), s.n);
    w.add_array("m", s.m.data(), s.n);
    w.add_array("id", s.id.data(), s.n);
    const auto carried = integrator_->carried_fields();
    for (std::size_t k = 0; k < carried.size(); ++k)
      w.add_array("carried" + std::to_string(k), carried[k]->data(), s.n);
    RunRecord r = rec_;
    r.wall_before += seconds_since(wall0_);
    w.add_text("record", r.to_json());
    w.add_text("energy.csv", energy_.text());
    w.add_text("solver.csv", solver_.text());
    w.add_text("residuals.csv", residual_log_.text());
    write_file_atomic(out_ / fmt::format("checkpoint_{:06d}.impsph", s.step), w.finish());
  }

  void restore(const CheckpointReader& ck) {
    State<Real, Dim>& s = scene_.state;
    if (ck.real_bytes() != sizeof(Real) || ck.dim() != std::uint32_t(Dim)) ck.fail("precision or dimension mismatch");
    const auto n = ck.array<std::uint64_t>("n", 1)[0];
    if (n != s.n) ck.fail("holds " + std::to_string(n) + " particles, the scene has " + std::to_string(s.n));
    const auto clock = ck.array<double>("clock", 3);
    s.t = clock[0];
    s.ek_int = clock[1];
    s.ec_int = clock[2];
    s.step = ck.array<long>("step", 1)[0];
    auto load = [&](const std::string& name, AlignedVector<Real>& f) {
      const auto v = ck.array<Real>(name, s.n);
      std::copy(v.begin(), v.end(), f.begin());
    };
    for (int d = 0; d < Dim; ++d) {
      load("x" + std::to_string(d), s.x[d]);
      load("u" + std::to_string(d), s.u[d]);
    }
    load("rho", s.rho);
    load("m", s.m);
    const auto id = ck.array<std::uint32_t>("id", s.n);
    std::vector<bool> seen(s.n, false);
    for (std::size_t i = 0; i < s.n; ++i) {
      if (id[i] >= s.n || seen[id[i]]) ck.fail("particle ids are not a permutation");
      seen[id[i]] = true;
    }
    std::copy(id.begin(), id.end(), s.id.begin());
    const auto carried = integrator_->carried_fields();
    for (std::size_t k = 0; k < carried.size(); ++k) load("carried" + std::to_string(k), *carried[k]);
    rec_ = RunRecord::from_json(ck.blob("record"));
    energy_ = CsvTable::from_text(ck.blob("energy.csv"), energy_header);
    solver_ = CsvTable::from_text(ck.blob("solver.csv"), solver_header);
    residual_log_ = CsvTable::from_text(ck.blob("residuals.csv"), residual_header);
    try {
      check_physical<Real, Dim>(s.x, s.u, s.rho, "the saved state");
    } catch (const Diverged& e) {
      ck.fail(e.what());
    }
  }

  void save() {
    const State<Real, Dim>& s = scene_.state;
    energy_.save(out_ / "energy.csv");
    solver_.save(out_ / "solver.csv");
    if (cfg_.log_residuals) residual_log_.save(out_ / "residuals.csv");
    const double E = e_last_.total(), Eint = s.ek_int + s.ec_int, es = energy_scale();
    nlohmann::json params = nlohmann::json::parse(config_to_json(cfg_));
    params.erase("out");
    nlohmann::json j = {{"scheme", to_string(cfg_.scheme)},
                        {"params", params},
                        {"particles", s.n},
                        {"steps", s.step},
                        {"sweeps", rec_.sweeps},
                        {"wall_s", rec_.wall_before + seconds_since(wall0_)},
                        {"drift_state", (E - rec_.E0) / es},
                        {"drift_int", (Eint - rec_.E0) / es},
                        {"max_state_vs_int", rec_.max_state_vs_int},
                        {"status", status_},
                        {"message", message_},
                        {"warnings", warnings_},
                        {"exit_code", code_},
                        {"E0", rec_.E0},
                        {"t_c0", s.t * scene_.c0},
                        {"dt", scene_.dt},
                        {"h", scene_.h},
                        {"c0", scene_.c0},
                        {"iters_mean", s.step ? double(rec_.iters_total) / double(s.step) : 0.0},
                        {"iters_max", rec_.iters_max},
                        {"sweeps_per_step", s.step ? double(rec_.sweeps) / double(s.step) : 0.0},
                        {"unconverged_steps", rec_.unconverged},
                        {"residual_worst", rec_.worst_residual},
                        {"sorts", rec_.sorts},
                        {"max_momentum", rec_.momentum_scale > 0 ? rec_.max_momentum / rec_.momentum_scale
                                                                 : rec_.max_momentum},
                        {"simd_arch", simd_arch()},
                        {"threads", omp_get_max_threads()}};
    write_file_atomic(out_ / "summary.json", j.dump(2) + "\n");
  }

  void progress(long step0, long total_steps) const {
    if (cfg_.quiet) return;
    const State<Real, Dim>& s = scene_.state;
    const double rate = double(s.step - step0) / seconds_since(wall0_);
    std::fprintf(stderr, "impsph: step %ld/%ld  t c0 %.3f  residual %.2e  drift %+.3e  %.3g steps/s  %.0f s left\n",
                 s.step, total_steps, s.t * scene_.c0, rec_.worst_residual, (e_last_.total() - rec_.E0) / energy_scale(),
                 rate, double(total_steps - s.step) / rate);
  }

  void finish() {
    const State<Real, Dim>& s = scene_.state;
    // A run can stay finite and still be garbage: say so when the state energy moved by more
    // than 10 % (an explicit scheme beyond its stability limit, or an unconverged IMP).
    const double drift = (e_last_.total() - rec_.E0) / energy_scale();
    if (code_ == exit_code::ok && std::fabs(drift) > 0.1)
      warnings_.push_back(fmt::format("the state energy changed by {:+.1f} % over the run", 100 * drift));
    if (rec_.unconverged > 0)
      warnings_.push_back(fmt::format("{} of {} steps ended with an unconverged fixed point", rec_.unconverged, s.step));
    save();
    for (const auto& w : warnings_)
      if (!cfg_.quiet || std::fabs(drift) > 0.1) std::fprintf(stderr, "impsph: warning: %s\n", w.c_str());
    if (!message_.empty()) std::fprintf(stderr, "impsph: %s\n", message_.c_str());
    if (!cfg_.quiet && code_ == exit_code::ok)
      std::fprintf(stderr, "impsph: %s, %zu particles, %ld steps, %ld sweeps, state drift %+.3e, %.2f s\n",
                   to_string(cfg_.scheme), s.n, s.step, rec_.sweeps, drift, seconds_since(wall0_));
  }

  RunConfig cfg_;
  Scene<Real, Dim> scene_;
  fs::path out_;
  std::unique_ptr<Integrator<Real, Dim>> integrator_;
  RunRecord rec_;
  Energies<Real, Dim> e_last_;
  CsvTable energy_{energy_header}, solver_{solver_header}, residual_log_{residual_header};
  std::string status_ = "ok", message_;
  std::vector<std::string> warnings_;
  int code_ = exit_code::ok;
  const std::chrono::steady_clock::time_point wall0_ = std::chrono::steady_clock::now();
};

template <class Real, int Dim>
int run_typed(const RunConfig& cfg, const CheckpointReader* ck) {
  Simulation<Real, Dim> sim(cfg, ck);
  return sim.run();
}

int dispatch(const RunConfig& cfg, const CheckpointReader* ck) {
  validate(cfg);
  if (cfg.threads > 0) omp_set_num_threads(cfg.threads);
  const bool single = cfg.precision == "float";
  if (cfg.dim == 2) return single ? run_typed<float, 2>(cfg, ck) : run_typed<double, 2>(cfg, ck);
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
    if (!restart_may_change(option))
      throw std::invalid_argument(option + " cannot change on --restart (it is the checkpointed run's)");
  }
  auto given_has = [&](const char* o) { return std::find(given.begin(), given.end(), o) != given.end(); };
  if (given_has("--out")) cfg.out = overrides.out;
  if (given_has("--t-end")) cfg.t_end = overrides.t_end;
  if (given_has("--steps")) cfg.max_steps = overrides.max_steps;
  if (given_has("--threads")) cfg.threads = overrides.threads;
  if (given_has("--quiet")) cfg.quiet = overrides.quiet;
  if (given_has("--progress-interval")) cfg.progress_interval = overrides.progress_interval;
  if (given_has("--checkpoint-every")) cfg.checkpoint_every = overrides.checkpoint_every;
  if (given_has("--vtk-every")) cfg.vtk_every = overrides.vtk_every;
  return dispatch(cfg, &ck);
}

}  // namespace impsph
