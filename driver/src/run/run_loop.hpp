#pragma once
// The run loop: one step of the integrator with its bookkeeping (clock, energy ledger, momentum,
// solver statistics), and observers that see every iteration and every step. The output files,
// the command line's run and the tests all drive the same loop.
//
// Ledger: E0 = E(0); the integrated energies E_int = E0 + sum dt (P_k + P_c) with the step's
// powers; the state energy E = E_k + E_c after every step; the largest |E - E_int| / E0 and
// |sum m u| / sum m |u_0| seen.
#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "impsph/reduce.hpp"
#include "integrators/integrator.hpp"
#include "model/model.hpp"
#include "particles/particles.hpp"

namespace impsph {

struct Clock {
  long step = 0;
  double t = 0;
};

struct Ledger {
  double E0 = 0;
  double ek_int = 0, ec_int = 0;  // E_0's parts plus the integrated powers
  Energies now;                   // the state energy after the last step
  double momentum_scale = 0;      // sum m |u_0|
  double max_state_vs_int = 0;    // max |E - E_int| / E0
  double max_momentum = 0;        // max |sum m u|

  double energy_scale() const { return E0 > 0 ? E0 : 1.0; }
  double integrated() const { return ek_int + ec_int; }
};

struct RunStats {
  long sweeps = 0, sorts = 0, unconverged = 0, iters_total = 0;
  int iters_max = 0;
  double worst_residual = 0;
};

template <class Real, int Dim>
class RunLoop;

template <class Real, int Dim>
class RunObserver {
 public:
  virtual ~RunObserver() = default;
  // After every fixed-point iteration of step `step` (the one being computed).
  virtual void on_iteration(long /*step*/, int /*iteration*/, double /*residual*/) {}
  // After every completed step.
  virtual void on_step(const RunLoop<Real, Dim>&, const StepReport&, double /*dt*/) {}
};

template <class Real, int Dim>
class RunLoop {
 public:
  // The ledger starts from the particles' present state, which is t = 0.
  RunLoop(Particles<Real, Dim>& P, const Model<Real, Dim>& model, Integrator<Real, Dim>& integrator)
      : P_(P), model_(model), integrator_(integrator) {
    const Energies e0 = model.energies(P);
    ledger.E0 = e0.total();
    ledger.ek_int = e0.kinetic;
    ledger.ec_int = e0.compression;
    ledger.now = e0;
    const auto u = std::as_const(P)[P.u()];
    const Real* m = std::as_const(P)[P.m()];
    ledger.momentum_scale = deterministic_sum(P.size(), [&](std::size_t i) {
      double u2 = 0;
      for (int d = 0; d < Dim; ++d) u2 += double(u[d][i]) * double(u[d][i]);
      return double(m[i]) * std::sqrt(u2);
    });
    integrator_.on_iteration = [this](int it, double r) {
      for (auto* o : observers_) o->on_iteration(clock.step + 1, it, r);
    };
  }
  RunLoop(const RunLoop&) = delete;
  RunLoop& operator=(const RunLoop&) = delete;
  ~RunLoop() { integrator_.on_iteration = nullptr; }

  void observe(RunObserver<Real, Dim>* o) { observers_.push_back(o); }

  // Advances by dt. Throws Diverged, naming what, when the state stops being physical.
  StepReport step(double dt) {
    const StepReport rep = attempt(dt);
    clock.t += dt;
    ++clock.step;
    ledger.ek_int += dt * rep.powers.kinetic;
    ledger.ec_int += dt * rep.powers.compression;
    ledger.now = model_.energies(P_);
    stats.sweeps += rep.sweeps;
    stats.sorts += rep.sorts;
    stats.iters_total += rep.iters;
    stats.iters_max = std::max(stats.iters_max, rep.iters);
    stats.unconverged += rep.converged ? 0 : 1;
    stats.worst_residual = std::max(stats.worst_residual, rep.residual);
    ledger.max_state_vs_int =
        std::max(ledger.max_state_vs_int, std::fabs(ledger.now.total() - ledger.integrated()) / ledger.energy_scale());
    ledger.max_momentum = std::max(ledger.max_momentum, momentum());
    for (auto* o : observers_) o->on_step(*this, rep, dt);
    return rep;
  }

  // |sum m u|
  double momentum() const {
    const auto u = std::as_const(P_)[P_.u()];
    const Real* m = std::as_const(P_)[P_.m()];
    const auto p = deterministic_sums<Dim>(P_.size(), [&](std::size_t i) {
      std::array<double, Dim> r;
      for (int d = 0; d < Dim; ++d) r[std::size_t(d)] = double(m[i]) * double(u[d][i]);
      return r;
    });
    double n2 = 0;
    for (double c : p) n2 += c * c;
    return std::sqrt(n2);
  }

  Particles<Real, Dim>& particles() { return P_; }
  const Particles<Real, Dim>& particles() const { return P_; }
  const Model<Real, Dim>& model() const { return model_; }

  Clock clock;
  Ledger ledger;
  RunStats stats;

 private:
  StepReport attempt(double dt) {
    StepReport rep;
    try {
      rep = integrator_.step(P_, dt);
    } catch (const std::domain_error& e) {  // the neighbour search met a state that flew apart
      throw Diverged(e.what());
    }
    try {
      const auto& C = P_;
      check_physical<Real, Dim>(C[P_.x()], C[P_.u()], C[P_.rho()], P_.size(), "end of step");
    } catch (const Diverged& e) {
      if (rep.converged) throw;
      throw Diverged(fmt::format("{} after a fixed point that did not converge (residual {:.3g} after {} iterations)",
                                 e.what(), rep.residual, rep.iters));
    }
    return rep;
  }

  Particles<Real, Dim>& P_;
  const Model<Real, Dim>& model_;
  Integrator<Real, Dim>& integrator_;
  std::vector<RunObserver<Real, Dim>*> observers_;
};

}  // namespace impsph
