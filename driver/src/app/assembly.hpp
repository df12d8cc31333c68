#pragma once
// A run put together from its configuration: the scene's particles, the model, the integrator
// and the run loop over them. The command line, the tests and the benchmarks all build runs here.
#include <cmath>
#include <memory>
#include <stdexcept>
#include <utility>

#include <fmt/format.h>

#include "app/run_config.hpp"
#include "run/run_loop.hpp"

namespace impsph {

template <class Real, int Dim>
struct Assembly {
  explicit Assembly(const RunConfig& c) : Assembly(c, make_scene(c.scene)) {}
  // A run of a scene made elsewhere (tests: scenes that are not in the registry).
  Assembly(const RunConfig& c, Scene s) : config(c), scene(std::move(s)), particles(scene.count) {
    ModelSpec spec;
    spec.eos.settings = c.model;
    spec.eos.c0 = scene.c0;
    spec.eos.rho0 = scene.rho0;
    spec.h = scene.h;
    spec.terms = scene.terms;
    model = make_model<Real, Dim>(spec);
    fill_particles();
    const double e0 = model->energies(particles).total();
    IntegratorSpec is;
    is.model = spec;
    is.integrator = c.integrator;
    is.solver = c.solver;
    is.neighbours = c.neighbours;
    is.neighbours.domain = scene.domain;
    is.energy_scale = e0 > 0 ? e0 : 1.0;
    integrator = make_integrator<Real, Dim>(is, particles);
    loop = std::make_unique<RunLoop<Real, Dim>>(particles, *model, *integrator);
    dt = c.run.cfl * scene.h / scene.c0;
    t_end = c.run.t_end * scene.length / scene.c0;
  }

  // Steps to t_end (the last one shortened to land on it), or max_steps if fewer.
  long total_steps() const {
    const long to_end = std::max(1L, long(std::ceil(t_end / dt - 1e-9)));
    return config.run.max_steps > 0 ? std::min(config.run.max_steps, to_end) : to_end;
  }
  // The next step's dt: the scene's, or what is left to t_end.
  double next_dt() const {
    const double remaining = t_end - loop->clock.t;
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
  // The scene's particles; a density given by its pressure comes from the model's EOS.
  void fill_particles() {
    const auto x = particles[particles.x()], u = particles[particles.u()];
    Real* rho = particles[particles.rho()];
    Real* m = particles[particles.m()];
    for (std::size_t q = 0; q < scene.count; ++q) {
      const ParticleInit p = scene.particle(q);
      const double density = p.rho > 0 ? p.rho : model->density(p.p);
      if (!(density > 0) || !std::isfinite(density))
        throw std::invalid_argument(fmt::format("{}: the pressure {:g} of particle {} has no density under the {} "
                                                "EOS (a smaller --mach?)",
                                                config.scene.name, p.p, q, config.model.eos));
      for (int d = 0; d < Dim; ++d) {
        x[d][q] = Real(p.x[std::size_t(d)]);
        u[d][q] = Real(p.u[std::size_t(d)]);
      }
      rho[q] = Real(density);
      m[q] = Real(density * p.volume);
    }
  }
};

}  // namespace impsph
