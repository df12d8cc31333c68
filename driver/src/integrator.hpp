#pragma once
// What every time integrator offers the run loop.
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "config.hpp"
#include "eos.hpp"
#include "physics.hpp"
#include "state.hpp"

namespace impsph {

struct StepReport {
  int iters = 1;             // fixed-point iterations (explicit schemes: 1)
  long sweeps = 0;           // rate-operator evaluations in this step
  double residual = 0;       // 95th percentile of the per-particle residual at the last iteration
  double residual_max = 0;   // largest per-particle residual
  double residual_power = 0; // AQUAgpusph's power residual, dt / E0 sum m (|u.da| + |p/rho^2 dd|)
  bool converged = true;
  double relax_factor = 0;   // relaxation factor at the end of the step
  Powers powers;             // the step's powers (at the converged mid point, or the stage mean)
  long sorts = 0;            // neighbour-list sorts in this step
  long restarts = 0;         // Anderson: history restarts after residual growth
  long backtracks = 0;       // Anderson: halvings to keep the mid state defined
};

template <class Real, int Dim>
class Integrator {
 public:
  virtual ~Integrator() = default;
  // Advances s by dt (s.step and s.t are the run loop's business).
  virtual StepReport step(State<Real, Dim>& s, double dt) = 0;
  // Per-particle arrays besides the state that the next step depends on (for checkpoints).
  virtual std::vector<AlignedVector<Real>*> carried_fields() { return {}; }
  // Called after every fixed-point iteration with (iteration, residual) when set.
  std::function<void(int, double)> on_iteration;
};

struct IntegratorSettings {
  Scheme scheme;
  MidPositions positions;
  Solver solver;
  Relaxation relax;
  double alpha, mindec, inc;
  double tol, tol_max, tol_power;
  int max_iters;
  int anderson_depth;
  double anderson_damping;
  double energy_scale;  // E0, to make the power residual dimensionless
  double h, skin;
  int cells_per_radius;
  Rebuild rebuild;
};

IntegratorSettings integrator_settings(const RunConfig& config, double h, double energy_scale);

template <class Real, int Dim>
std::unique_ptr<Integrator<Real, Dim>> make_integrator(State<Real, Dim>& s, const LinearEos<Real>& eos,
                                                       const IntegratorSettings& settings);

}  // namespace impsph
