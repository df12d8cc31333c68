#pragma once
// A run put together from its configuration: the scene's particles, the model, the integrator
// and the run loop over them. The command line, the tests and the benchmarks all build runs here.
#include <cmath>
#include <memory>

#include "app/run_config.hpp"
#include "run/run_loop.hpp"

namespace impsph {

template <class Real, int Dim>
struct Assembly {
  explicit Assembly(const RunConfig& c)
      : config(c), scene(make_scene(c.scene)), particles(scene.count) {
    fill_particles();
    ModelSpec spec;
    spec.eos.settings = c.model;
    spec.eos.c0 = scene.c0;
    spec.eos.rho0 = scene.rho0;
    spec.h = scene.h;
    spec.terms = scene.terms;
    model = make_model<Real, Dim>(spec);
    const double e0 = model->energies(particles).total();
    IntegratorSpec is;
    is.model = spec;
    is.integrator = c.integrator;
    is.solver = c.solver;
    is.neighbours = c.neighbours;
    is.energy_scale = e0 > 0 ? e0 : 1.0;
    integrator = make_integrator<Real, Dim>(is, particles);
    dt = c.run.cfl * scene.h / scene.c0;
    t_end = c.run.t_end * scene.length / scene.c0;
    loop = std::make_unique<RunLoop<Real, Dim>>(particles, *model, *integrator,
                                                StepController(c.run, dt, scene.h / scene.c0));
  }

  // Fixed steps: the number to t_end (the last one shortened to land on it), or max_steps if
  // fewer. Adaptive: an estimate from the present step size.
  long total_steps() const {
    if (adaptive()) {
      const double left = std::max(0.0, t_end - loop->clock.t) / loop->control.dt();
      const long estimate = loop->clock.step + long(std::ceil(left - 1e-9));
      return config.run.max_steps > 0 ? std::min(config.run.max_steps, estimate) : estimate;
    }
    const long to_end = std::max(1L, long(std::ceil(t_end / dt - 1e-9)));
    return config.run.max_steps > 0 ? std::min(config.run.max_steps, to_end) : to_end;
  }
  bool adaptive() const { return config.run.dt_control == DtControl::adaptive; }
  bool finished() const {
    if (!adaptive()) return loop->clock.step >= total_steps();
    return t_end - loop->clock.t <= 1e-9 * dt || (config.run.max_steps > 0 && loop->clock.step >= config.run.max_steps);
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
  void fill_particles() {
    const auto x = particles[particles.x()], u = particles[particles.u()];
    Real* rho = particles[particles.rho()];
    Real* m = particles[particles.m()];
    for (std::size_t q = 0; q < scene.count; ++q) {
      const ParticleInit p = scene.particle(q);
      for (int d = 0; d < Dim; ++d) {
        x[d][q] = Real(p.x[std::size_t(d)]);
        u[d][q] = Real(p.u[std::size_t(d)]);
      }
      rho[q] = Real(p.rho);
      m[q] = Real(p.m);
    }
  }
};

}  // namespace impsph
