#pragma once
// Runs assembled as the command line assembles them, driven through the run loop, with the
// quantities the physics tests assert on.
#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "app/assembly.hpp"

namespace impsph::test {

struct RunStats {
  double max_state_drift = 0;   // max_n |E_n - E_0| / E_0
  double max_state_vs_int = 0;  // max_n |E_n - E_int,n| / E_0
  double max_momentum = 0;      // max_n |sum m u| / sum m |u_0|
  long unconverged = 0;
  long steps = 0;
  long sweeps = 0;
  long sorts = 0;
};

template <class Real, int Dim>
struct TestRun : Assembly<Real, Dim>, RunObserver<Real, Dim> {
  explicit TestRun(const RunConfig& c) : Assembly<Real, Dim>(c) { this->loop->observe(this); }
  TestRun(const RunConfig& c, Scene s) : Assembly<Real, Dim>(c, std::move(s)) { this->loop->observe(this); }

  // `steps` steps of the scene's dt; statistics over these steps.
  RunStats advance(long steps) {
    st = RunStats{};
    for (long k = 0; k < steps; ++k) this->loop->step(this->dt);
    return st;
  }

  void on_step(const RunLoop<Real, Dim>& loop, const StepReport& r, double) override {
    const Ledger& l = loop.ledger;
    st.max_state_drift = std::max(st.max_state_drift, std::fabs(l.now.total() - l.E0) / l.E0);
    st.max_state_vs_int = std::max(st.max_state_vs_int, std::fabs(l.now.total() - l.integrated()) / l.E0);
    st.max_momentum = std::max(st.max_momentum, loop.momentum() / l.momentum_scale);
    st.unconverged += r.converged ? 0 : 1;
    st.sweeps += r.sweeps;
    st.sorts += r.sorts;
    ++st.steps;
  }

  // A field in the scene's original particle order.
  std::vector<double> by_id(FieldId f) const {
    const auto& P = this->particles;
    std::vector<double> out(P.size());
    for (std::size_t i = 0; i < P.size(); ++i) out[P.ids()[i]] = double(P[f][i]);
    return out;
  }

  RunStats st;
};

// The normal impact at nx 20, converged tightly (tol 1e-13) by plain relaxation, every step at the
// given CFL.
inline RunConfig tight(const std::string& scheme, double cfl = 1.0) {
  RunConfig c;
  c.solver.solver = "relax";
  c.time.dt_control = DtControl::fixed;
  c.scene.nx = 20;
  c.time.cfl = cfl;
  c.integrator.scheme = scheme;
  c.integrator.tol = 1e-13;
  c.integrator.max_iters = 400;
  c.output.out = "unused";
  return c;
}

}  // namespace impsph::test
