#pragma once
// A run put together from its configuration: the scene's particles, the model, the integrator
// and the run loop over them. The command line, the tests and the benchmarks all build runs here.
// Under mpirun (a distributed world()) each rank builds an even share of the scene's particles,
// in the scene's order, and the first sort moves them to their domains.
#include <cmath>
#include <limits>
#include <memory>
#include <new>
#include <stdexcept>
#include <utility>

#include <fmt/format.h>

#include "impsph/operators.hpp"

#include "app/run_config.hpp"
#include "parallel/collective.hpp"
#include "particles/distribution.hpp"
#include "run/run_loop.hpp"

namespace impsph {

template <class Real, int Dim>
struct Assembly {
  explicit Assembly(const RunConfig& c) : Assembly(c, make_scene(c.scene)) {}
  // A run of a scene made elsewhere (tests: scenes that are not in the registry).
  Assembly(const RunConfig& c, Scene s, const Communicator& comm = world()) try
      : config(c), scene(std::move(s)), particles(share(scene.count, comm).second) {
    particles.set_comm(comm);
    first_ = share(scene.count, comm).first;
    for (std::size_t i = 0; i < particles.size(); ++i) particles.ids()[i] = std::uint32_t(first_ + i);
    particles.set_distribution(make_distribution<Real, Dim>(comm, scene.domain, c.neighbours.rebalance_threshold));
    try {
      const SphKernel<Real, Dim> kernel{Real(scene.h)};
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(fmt::format("the scene's smoothing length h = {:.6g} (--hdx {} times dx = {:.6g}) "
                                              "gives no usable kernel in {}D {} precision: {}",
                                              scene.h, c.scene.hdx, scene.dx, Dim, sizeof(Real) == 4 ? "float" : "double",
                                              e.what()));
    }
    ModelSpec spec;
    spec.eos.settings = c.model;
    spec.eos.c0 = scene.c0;
    spec.eos.rho0 = scene.rho0;
    spec.h = scene.h;
    spec.terms = scene.terms;
    model = make_model<Real, Dim>(spec);
    collectively(comm, [&] { fill_particles(); });
    const double e0 = model->energies(particles).total();
    IntegratorSpec is;
    is.model = spec;
    is.integrator = c.integrator;
    is.solver = c.solver;
    is.neighbours = c.neighbours;
    is.neighbours.domain = scene.domain;
    is.energy_scale = e0 > 0 ? e0 : 1.0;
    integrator = make_integrator<Real, Dim>(is, particles);
    dt = c.time.cfl * scene.h / scene.c0;
    t_end = c.time.t_end * scene.length / scene.c0;
    StepController control(c.time, dt, scene.h / scene.c0);
    if (is_implicit(c.integrator.scheme)) control.set_budget(c.integrator.tol, c.integrator.max_iters);
    loop = std::make_unique<RunLoop<Real, Dim>>(particles, *model, *integrator, control);
  } catch (const OutOfMemory&) {
    throw;
  } catch (const std::bad_alloc&) {
    throw OutOfMemory(fmt::format("out of memory assembling the run (scene {}, --dim {}, --nx {})", c.scene.name,
                                  c.scene.dim, c.scene.nx));
  }

  // The steps the settings imply from the present step on: to t_end (at the requested CFL; an
  // adaptive run takes at least as many), or --steps if fewer. In double: it may not fit a long.
  double planned_steps() const {
    const double left = std::max(0.0, t_end - loop->clock.t);
    double to_end = std::max(1.0, std::ceil(left / dt - 1e-9));
    if (!(to_end == to_end)) to_end = std::numeric_limits<double>::infinity();
    if (config.time.step_limit > 0) to_end = std::min(to_end, double(config.time.step_limit - loop->clock.step));
    return to_end;
  }

  // Fixed steps: the number to t_end (the last one shortened to land on it), or step_limit if
  // fewer. Adaptive: an estimate from the present step size.
  long total_steps() const {
    if (adaptive()) {
      const double left = std::max(0.0, t_end - loop->clock.t) / loop->control.dt();
      const long estimate = loop->clock.step + long(std::min(1e15, std::ceil(left - 1e-9)));
      return config.time.step_limit > 0 ? std::min(config.time.step_limit, estimate) : estimate;
    }
    const double steps = std::ceil(t_end / dt - 1e-9);  // fits: the plan was checked (max-steps <= 1e15)
    const long to_end = steps < 1 ? 1L : steps > 1e15 ? long(1e15) : long(steps);
    return config.time.step_limit > 0 ? std::min(config.time.step_limit, to_end) : to_end;
  }
  bool adaptive() const { return config.time.dt_control == DtControl::adaptive; }
  bool finished() const {
    if (!adaptive()) return loop->clock.step >= total_steps();
    // Within rounding of t_end: of the step, or of t_end itself when one step would pass it.
    return t_end - loop->clock.t <= 1e-9 * std::min(dt, t_end) ||
           (config.time.step_limit > 0 && loop->clock.step >= config.time.step_limit);
  }
  // The largest dt the next step may take: the requested one, or what is left to t_end.
  double next_dt() const {
    const double remaining = t_end - loop->clock.t;
    if (adaptive()) return remaining;
    return remaining > 0 && remaining < dt ? remaining : dt;
  }
  // t in the scene's time unit (t c0 for a unit length).
  double time_in_units(double t) const { return t * scene.c0 / scene.length; }

  RunConfig config;
  Scene scene;
  Particles<Real, Dim> particles;
  std::unique_ptr<Model<Real, Dim>> model;
  std::unique_ptr<Integrator<Real, Dim>> integrator;
  std::unique_ptr<RunLoop<Real, Dim>> loop;
  double dt = 0, t_end = 0;  // in time

 private:
  std::size_t first_ = 0;  // this rank's first particle in the scene's order

  // This rank's even share of n particles: the first and how many.
  static std::pair<std::size_t, std::size_t> share(std::size_t n, const Communicator& comm) {
    const auto at = [&](int r) { return std::size_t((unsigned long long)n * unsigned(r) / unsigned(comm.size())); };
    return {at(comm.rank()), at(comm.rank() + 1) - at(comm.rank())};
  }

  // The scene's particles; a density given by its pressure comes from the model's EOS.
  void fill_particles() {
    const auto x = particles[particles.x()], u = particles[particles.u()];
    Real* rho = particles[particles.rho()];
    Real* m = particles[particles.m()];
    for (std::size_t i = 0; i < particles.size(); ++i) {
      const std::size_t q = first_ + i;
      const ParticleInit p = scene.particle(q);
      const double density = p.rho > 0 ? p.rho : model->density(p.p);
      if (!(density > 0) || !std::isfinite(density))
        throw std::invalid_argument(fmt::format("{}: the pressure {:g} of particle {} has no density under the {} "
                                                "EOS (a smaller --mach?)",
                                                config.scene.name, p.p, q, config.model.eos));
      for (int d = 0; d < Dim; ++d) {
        x[d][i] = Real(p.x[std::size_t(d)]);
        u[d][i] = Real(p.u[std::size_t(d)]);
      }
      rho[i] = Real(density);
      m[i] = Real(density * p.volume);
    }
  }
};

}  // namespace impsph
