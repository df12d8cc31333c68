#include "simulation.hpp"

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <stdexcept>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <omp.h>

#include "integrator.hpp"
#include "impsph/operators.hpp"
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

nlohmann::json params_json(const RunConfig& c) {
  return {{"scene", c.scene},
          {"dim", c.dim},
          {"nx", c.nx},
          {"hdx", c.hdx},
          {"mach", c.mach},
          {"cfl", c.cfl},
          {"t_end", c.t_end},
          {"steps_limit", c.max_steps},
          {"scheme", to_string(c.scheme)},
          {"positions", to_string(c.positions)},
          {"solver", to_string(c.solver)},
          {"relax", to_string(c.relax)},
          {"alpha", c.alpha},
          {"mindec", c.mindec},
          {"inc", c.inc},
          {"tol", c.tol},
          {"tol_max", c.effective_tol_max()},
          {"tol_power", std::isfinite(c.tol_power) ? nlohmann::json(c.tol_power) : nlohmann::json("inf")},
          {"max_iters", c.max_iters},
          {"anderson_depth", c.anderson_depth},
          {"anderson_damping", c.anderson_damping},
          {"skin", c.skin},
          {"cells_per_radius", c.cells_per_radius},
          {"rebuild", to_string(c.rebuild)},
          {"precision", c.precision},
          {"threads", c.threads},
          {"vtk_every", c.vtk_every},
          {"checkpoint_every", c.checkpoint_every},
          {"log_residuals", c.log_residuals}};
}

template <class Real, int Dim>
VtkSnapshot snapshot(const State<Real, Dim>& s, const LinearEos<Real>& eos) {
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
    v.pressure[o] = double(eos.pressure(s.rho[i]));
    v.id[o] = std::uint32_t(o);
  }
  return v;
}

template <class Real, int Dim>
double momentum_norm(const State<Real, Dim>& s) {
  const auto p = deterministic_sums<Dim>(s.n, [&](std::size_t i) {
    std::array<double, Dim> r;
    for (int d = 0; d < Dim; ++d) r[std::size_t(d)] = double(s.m[i]) * double(s.u[d][i]);
    return r;
  });
  double n2 = 0;
  for (double c : p) n2 += c * c;
  return std::sqrt(n2);
}

template <class Real, int Dim>
int run_typed(const RunConfig& cfg) {
  const auto wall0 = std::chrono::steady_clock::now();
  Scene<Real, Dim> scene = normal_impact<Real, Dim>(cfg);
  check_supported(scene.terms);
  State<Real, Dim>& s = scene.state;
  const fs::path out(cfg.out);
  prepare_output_dir(out);
  if (cfg.vtk_every > 0) prepare_output_dir(out / "vtk");

  const Energies<Real, Dim> e0 = state_energies<Real, Dim>(s.u, s.rho, s.m, scene.eos);
  const double E0 = e0.total();
  const double escale = E0 > 0 ? E0 : 1.0;
  const double mom_scale = deterministic_sum(s.n, [&](std::size_t i) {
    double u2 = 0;
    for (int d = 0; d < Dim; ++d) u2 += double(s.u[d][i]) * double(s.u[d][i]);
    return double(s.m[i]) * std::sqrt(u2);
  });
  s.ek_int = e0.kinetic;
  s.ec_int = e0.compression;

  auto integrator = make_integrator<Real, Dim>(s, scene.eos, integrator_settings(cfg, scene.h, escale));

  CsvTable energy("step,t,t_c0,dt,Ek,Ec,E,Ek_int,Ec_int,E_int,Pk,Pc,iters,residual");
  CsvTable solver("step,iters,sweeps,residual,residual_max,residual_power,converged,relax_factor,sorts,restarts,backtracks");
  CsvTable residual_log("step,iter,residual");
  std::vector<PvdEntry> pvd;
  if (cfg.log_residuals)
    integrator->on_iteration = [&](int it, double r) {
      residual_log.add_row(fmt::format("{},{},{:.9e}", s.step + 1, it, r));
    };

  const auto energy_row = [&](double dt, const Energies<Real, Dim>& e, const Powers& p, int iters, double res) {
    energy.add_row(fmt::format("{},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{},{:.9e}",
                               s.step, s.t, s.t * scene.c0, dt, e.kinetic, e.compression, e.total(), s.ek_int,
                               s.ec_int, s.ek_int + s.ec_int, p.kinetic, p.compression, iters, res));
  };
  const auto write_vtk = [&]() {
    const std::string name = fmt::format("particles_{:06d}.vtp", s.step);
    write_file_atomic(out / "vtk" / name, vtp_document(snapshot(s, scene.eos)));
    pvd.push_back({s.t, "vtk/" + name});
    write_file_atomic(out / "particles.pvd", pvd_document(pvd));
  };

  energy_row(0.0, e0, Powers{}, 0, 0.0);
  if (cfg.vtk_every > 0) write_vtk();

  // Run statistics.
  long sweeps = 0, sorts = 0, unconverged = 0, iters_total = 0;
  int iters_max = 0;
  double worst_residual = 0, max_state_vs_int = 0, max_momentum = 0;
  Energies<Real, Dim> e_last = e0;
  std::string status = "ok", message;
  std::vector<std::string> warnings;
  int code = exit_code::ok;

  const long steps_to_end = std::max(1L, long(std::ceil(scene.t_end / scene.dt - 1e-9)));
  const long total_steps = cfg.max_steps > 0 ? std::min(cfg.max_steps, steps_to_end) : steps_to_end;

  const auto save = [&]() {
    energy.save(out / "energy.csv");
    solver.save(out / "solver.csv");
    if (cfg.log_residuals) residual_log.save(out / "residuals.csv");
    const double E = e_last.total(), Eint = s.ek_int + s.ec_int;
    nlohmann::json j = {{"scheme", to_string(cfg.scheme)},
                        {"params", params_json(cfg)},
                        {"particles", s.n},
                        {"steps", s.step},
                        {"sweeps", sweeps},
                        {"wall_s", seconds_since(wall0)},
                        {"drift_state", (E - E0) / escale},
                        {"drift_int", (Eint - E0) / escale},
                        {"max_state_vs_int", max_state_vs_int},
                        {"status", status},
                        {"message", message},
                        {"warnings", warnings},
                        {"exit_code", code},
                        {"E0", E0},
                        {"t_c0", s.t * scene.c0},
                        {"dt", scene.dt},
                        {"h", scene.h},
                        {"c0", scene.c0},
                        {"iters_mean", s.step ? double(iters_total) / double(s.step) : 0.0},
                        {"iters_max", iters_max},
                        {"sweeps_per_step", s.step ? double(sweeps) / double(s.step) : 0.0},
                        {"unconverged_steps", unconverged},
                        {"residual_worst", worst_residual},
                        {"sorts", sorts},
                        {"max_momentum", mom_scale > 0 ? max_momentum / mom_scale : max_momentum},
                        {"simd_arch", simd_arch()},
                        {"threads", omp_get_max_threads()}};
    write_file_atomic(out / "summary.json", j.dump(2) + "\n");
  };

  stop_requested = false;
  auto old_int = std::signal(SIGINT, on_signal);
  auto old_term = std::signal(SIGTERM, on_signal);
  auto last_save = std::chrono::steady_clock::now();
  const auto loop0 = last_save;
  const long step0 = s.step;

  while (s.step < total_steps) {
    const double dt = std::min(scene.dt, scene.t_end - s.t);
    StepReport rep;
    std::string failure;
    bool stepped = false;  // the step itself finished: only the end-of-step check can have failed
    try {
      rep = integrator->step(s, dt > 0 ? dt : scene.dt);
      stepped = true;
      check_physical<Real, Dim>(s.x, s.u, s.rho, "end of step");
    } catch (const Diverged& e) {
      failure = e.what();
      if (stepped && is_imp(cfg.scheme) && !rep.converged)
        failure += fmt::format(" after a fixed point that did not converge (residual {:.3g} after {} iterations)",
                               rep.residual, rep.iters);
    } catch (const std::domain_error& e) {  // the neighbour search met a state that flew apart
      failure = e.what();
    }
    if (!failure.empty()) {
      status = "diverged";
      code = exit_code::diverged;
      message = fmt::format("diverged at step {} (t c0 = {:.4g}): {}", s.step + 1, s.t * scene.c0, failure);
      break;
    }
    const double step_dt = dt > 0 ? dt : scene.dt;
    s.t += step_dt;
    ++s.step;
    s.ek_int += step_dt * rep.powers.kinetic;
    s.ec_int += step_dt * rep.powers.compression;
    e_last = state_energies<Real, Dim>(s.u, s.rho, s.m, scene.eos);
    energy_row(step_dt, e_last, rep.powers, rep.iters, rep.residual);
    solver.add_row(fmt::format("{},{},{},{:.9e},{:.9e},{:.9e},{},{:.17g},{},{},{}", s.step, rep.iters, rep.sweeps,
                               rep.residual, rep.residual_max, rep.residual_power, rep.converged ? 1 : 0,
                               rep.relax_factor, rep.sorts, rep.restarts, rep.backtracks));
    sweeps += rep.sweeps;
    sorts += rep.sorts;
    iters_total += rep.iters;
    iters_max = std::max(iters_max, rep.iters);
    unconverged += rep.converged ? 0 : 1;
    worst_residual = std::max(worst_residual, rep.residual);
    max_state_vs_int = std::max(max_state_vs_int, std::fabs(e_last.total() - (s.ek_int + s.ec_int)) / escale);
    max_momentum = std::max(max_momentum, momentum_norm(s));

    if (cfg.vtk_every > 0 && (s.step % cfg.vtk_every == 0 || s.step == total_steps)) write_vtk();
    if (stop_requested) {
      status = "interrupted";
      code = exit_code::interrupted;
      message = fmt::format("interrupted after step {}", s.step);
      break;
    }
    if (seconds_since(last_save) >= cfg.progress_interval) {
      last_save = std::chrono::steady_clock::now();
      save();
      if (!cfg.quiet) {
        const double rate = double(s.step - step0) / seconds_since(loop0);
        std::fprintf(stderr,
                     "impsph: step %ld/%ld  t c0 %.3f  iters %d  residual %.2e  drift %+.3e  %.3g steps/s  "
                     "%.0f s left\n",
                     s.step, total_steps, s.t * scene.c0, rep.iters, rep.residual, (e_last.total() - E0) / escale,
                     rate, double(total_steps - s.step) / rate);
      }
    }
  }
  std::signal(SIGINT, old_int);
  std::signal(SIGTERM, old_term);
  // A run can stay finite and still be garbage: say so when the state energy moved by more
  // than 10 % (an explicit scheme beyond its stability limit, or an unconverged IMP).
  const double final_drift = (e_last.total() - E0) / escale;
  if (code == exit_code::ok && std::fabs(final_drift) > 0.1) {
    warnings.push_back(fmt::format("the state energy changed by {:+.1f} % over the run", 100 * final_drift));
  }
  if (unconverged > 0)
    warnings.push_back(fmt::format("{} of {} steps ended with an unconverged fixed point", unconverged, s.step));
  save();
  for (const auto& w : warnings)
    if (!cfg.quiet || std::fabs(final_drift) > 0.1) std::fprintf(stderr, "impsph: warning: %s\n", w.c_str());
  if (!message.empty()) std::fprintf(stderr, "impsph: %s\n", message.c_str());
  if (!cfg.quiet && code == exit_code::ok)
    std::fprintf(stderr, "impsph: %s, %zu particles, %ld steps, %ld sweeps, state drift %+.3e, %.2f s\n",
                 to_string(cfg.scheme), s.n, s.step, sweeps, (e_last.total() - E0) / escale, seconds_since(wall0));
  return code;
}

}  // namespace

int run_simulation(const RunConfig& cfg) {
  validate(cfg);
  if (cfg.threads > 0) omp_set_num_threads(cfg.threads);
  const bool single = cfg.precision == "float";
  if (cfg.dim == 2) return single ? run_typed<float, 2>(cfg) : run_typed<double, 2>(cfg);
  return single ? run_typed<float, 3>(cfg) : run_typed<double, 3>(cfg);
}

}  // namespace impsph
