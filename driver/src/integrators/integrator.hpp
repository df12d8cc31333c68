#pragma once
// Time integrators: what every scheme offers the run loop, and the registry of schemes.
//
// An integrator advances the particles by dt. It registers the fields it needs in the particles
// at construction (carried ones are checkpointed) and looks them up at every step. It is built
// for a model bundle (model/model.hpp) and a neighbourhood; integrators/registry.cpp lists the
// schemes by name (--scheme).
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "model/model.hpp"
#include "integrators/settings.hpp"
#include "particles/neighbourhood.hpp"
#include "particles/particles.hpp"
#include "solvers/fixed_point.hpp"

namespace impsph {

// Work besides the sweeps' count (the implicit schemes' Krylov solver and preconditioner), as
// totals since construction or, in a StepReport, over a step's attempts.
struct SolverWork {
  long krylov = 0;                // Krylov (GMRES) iterations
  long applies = 0;               // preconditioner applications
  long setups = 0;                // preconditioner set-ups (assembly, lines, coarse grid)
  double preconditioner_s = 0;    // wall time in the preconditioner (set-ups and applications)
  double evaluations_s = 0;       // wall time in the map's evaluations (mid state, sweep, residuals)
  double sweeps_s = 0;            // wall time in the sweeps alone
  SolverWork operator-(const SolverWork& o) const {
    return {krylov - o.krylov,         applies - o.applies,         setups - o.setups,
            preconditioner_s - o.preconditioner_s, evaluations_s - o.evaluations_s, sweeps_s - o.sweeps_s};
  }
  SolverWork& operator+=(const SolverWork& o) {
    krylov += o.krylov;
    applies += o.applies;
    setups += o.setups;
    preconditioner_s += o.preconditioner_s;
    evaluations_s += o.evaluations_s;
    sweeps_s += o.sweeps_s;
    return *this;
  }
};

struct StepReport {
  int iters = 1;              // fixed-point iterations (explicit schemes: 1)
  long sweeps = 0;            // rate-operator evaluations in this step
  double residual = 0;        // 95th percentile of the per-particle residual at the last iteration
  double residual_max = 0;    // largest per-particle residual
  double residual_power = 0;  // AQUAgpusph's power residual, dt / E0 sum m (|u.da| + |p/rho^2 dd|)
  bool converged = true;
  double relax_factor = 0;    // relaxation factor at the end of the step
  Powers powers;              // the step's powers (at the converged mid point, or the stage mean)
  long sorts = 0;             // neighbour-list sorts in this step
  SolverCounts solver;        // the solver's restarts and backtracks in this step
  int rejected = 0;           // attempts rejected before this one (adaptive step control)
  SolverWork work;            // over the step's attempts
};

template <class Real, int Dim>
class Integrator {
 public:
  virtual ~Integrator() = default;
  // Advances the particles by dt. Throws Diverged when the state stops being physical; the
  // particles are then in no defined state (the run loop restores them).
  virtual StepReport step(Particles<Real, Dim>& P, double dt) = 0;
  // Sweeps and sorts since construction (a step that throws has still cost them).
  virtual long sweeps() const = 0;
  virtual long sorts() const = 0;
  // The neighbour lists' widenings (particles/neighbourhood.hpp, "Lists") since construction.
  virtual long list_widenings() const { return 0; }
  virtual SolverWork work() const { return {}; }
  // Called after every fixed-point iteration with (iteration, residual) when set.
  std::function<void(int, double)> on_iteration;
};

// What a scheme is built from besides the particles.
struct IntegratorSpec {
  ModelSpec model;
  IntegratorSettings integrator;
  SolverSettings solver;
  NeighbourSettings neighbours;
  double energy_scale = 1;  // E0, to make the power residual dimensionless
};

struct SchemeEntry {
  const char* name;
  bool implicit;  // takes the fixed-point options (--solver, --tol, ...)
  const char* description;
};
// Made from IMPSPH_EACH_SCHEME (registry.cpp).
const std::vector<SchemeEntry>& schemes();

// A scheme's factory, make_NAME<Real, Dim>(spec, P), is a function template in the scheme's file
// that IMPSPH_SCHEME_FACTORY(make_NAME) instantiates there for every precision and dimension.
#define IMPSPH_SCHEME_FACTORY_(MAKE, REAL, DIM) \
  template std::unique_ptr<Integrator<REAL, DIM>> MAKE(const IntegratorSpec&, Particles<REAL, DIM>&);
#define IMPSPH_SCHEME_FACTORY(MAKE)                                                                      \
  IMPSPH_SCHEME_FACTORY_(MAKE, float, 2)                                                                 \
  IMPSPH_SCHEME_FACTORY_(MAKE, float, 3) IMPSPH_SCHEME_FACTORY_(MAKE, double, 2)                         \
  IMPSPH_SCHEME_FACTORY_(MAKE, double, 3)

// Scheme<M> (a class template over the model bundle, constructed from (model, spec, P)) for the
// spec's model: the body of most factories.
template <template <class> class Scheme, class Real, int Dim>
std::unique_ptr<Integrator<Real, Dim>> make_scheme(const IntegratorSpec& spec, Particles<Real, Dim>& P) {
  return with_model<Real, Dim>(spec.model, [&](const auto& model) -> std::unique_ptr<Integrator<Real, Dim>> {
    return std::make_unique<Scheme<std::decay_t<decltype(model)>>>(model, spec, P);
  });
}

// Such a factory, MAKE<Real, Dim> = make_scheme<SCHEME>, defined and instantiated.
#define IMPSPH_SCHEME(MAKE, SCHEME)                                                                      \
  template <class Real, int Dim>                                                                         \
  std::unique_ptr<Integrator<Real, Dim>> MAKE(const IntegratorSpec& spec, Particles<Real, Dim>& P) {     \
    return make_scheme<SCHEME>(spec, P);                                                                 \
  }                                                                                                      \
  IMPSPH_SCHEME_FACTORY(MAKE)

template <class Real, int Dim>
std::unique_ptr<Integrator<Real, Dim>> make_integrator(const IntegratorSpec& spec, Particles<Real, Dim>& P);

}  // namespace impsph
