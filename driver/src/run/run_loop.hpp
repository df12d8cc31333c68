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
#include "parallel/collective.hpp"
#include "particles/particles.hpp"
#include "run/settings.hpp"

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
  SolverWork work;  // since the run (or its restart) began: not checkpointed
};

// The work of a step in sweeps, a preconditioner application and set-up counted at their cost in
// sweeps as benchmarked (docs/solver.md): fixed weights, so that the step control's choices are
// the same on every machine and thread count.
inline constexpr double apply_work = 10, setup_work = 100;
inline double step_work(long sweeps, const SolverWork& w) {
  return double(sweeps) + apply_work * double(w.applies) + setup_work * double(w.setups);
}

// The step size of the next attempt. Adaptive: halved after a rejected attempt, doubled after
// grow_after accepted steps, between dt_min and the requested dt. A doubling whose first attempt
// is rejected doubles the wait before the next one (up to 64 grow_after), and an accepted
// doubling resets it: a flow that holds a step size for long does not pay a failed attempt every
// grow_after steps (their measured cost: docs/solver.md, "Every step converged").
//
// Goal cheapest: the step sizes dt_max / 2^k are levels, and each keeps the work per h/c0 of
// time of its last whole step there. After the wait a step probes a neighbouring level (the
// larger step first, the smaller one at the requested CFL or after a larger one lost); the probe
// is kept if its work per time is no more than the level it left, else the step goes back and the
// wait doubles, as after a failed doubling. A failure halves the step as with goal largest.
class StepController {
 public:
  StepController() = default;
  // dt: the requested step (--cfl); dt_unit: the step of CFL 1.
  StepController(const RunControl& c, double dt, double dt_unit)
      : adaptive_(c.dt_control == DtControl::adaptive),
        dt_max_(dt),
        dt_min_(c.effective_dt_min() * dt_unit),
        unit_(dt_unit),
        cheapest_(c.dt_goal == DtGoal::cheapest),
        grow_after_(c.dt_grow_after),
        wait_(grow_after_),
        dt_(dt_max_) {}

  bool adaptive() const { return adaptive_; }
  bool cheapest() const { return adaptive_ && cheapest_; }

  // The fixed-point budget of a step: tol on the residual, at most max_iters iterations.
  void set_budget(double tol, int max_iters) {
    tol_ = tol;
    max_iters_ = max_iters;
  }
  // Whether an attempt is hopeless after iteration `it` with this residual: from the 9th
  // iteration on, the best residual's rate of decrease over the last four iterations, carried
  // forward, would need more than hopeless_margin times max_iters to reach tol (a margin:
  // Anderson's and Newton's rates vary, and a wrong verdict costs a retry at half the step). An
  // adaptive run then rejects the attempt at once instead of spending the rest of the budget on
  // a step it would retry. The margin is the measured one of docs/solver.md ("Every step
  // converged"): the fewest sweeps with the same accepted steps.
  static constexpr double hopeless_margin = 1.25;
  bool hopeless(int it, double residual) {
    if (it == 0) best_.clear();
    best_.push_back(best_.empty() ? residual : std::min(best_.back(), residual));
    constexpr int window = 4;
    if (!adaptive_ || max_iters_ <= 0 || it < 8 || !(tol_ > 0)) return false;
    const double now = best_.back(), before = best_[std::size_t(it - window)];
    if (!(now > tol_) || !(before > 0)) return false;
    const double rate = std::pow(now / before, 1.0 / window);
    if (!(rate < 1)) return true;
    return double(it) + std::log(tol_ / now) / std::log(rate) > hopeless_margin * double(max_iters_);
  }
  // The next attempt's dt, at most cap (what is left to the end).
  double next(double cap) const { return adaptive_ && dt_ < cap ? dt_ : cap; }

  // False when the step cannot be halved any more.
  bool reject() {
    if (!adaptive_ || !can_halve()) return false;
    if (cheapest_) {
      reason_ = {Reason::failed, dt_ / unit_, 0, 0, 0};
      probe_from_ = -1;
    }
    dt_ *= 0.5;
    since_change_ = 0;
    ++rejected_;
    if (just_grown_) wait_ = std::min(2 * wait_, max_wait_factor * grow_after_);
    just_grown_ = false;
    return true;
  }
  // An accepted step of dt (work: step_work of its accepted attempt).
  void accept(double dt, double work = 0) {
    ++accepted_;
    sum_dt_ += dt;
    min_dt_ = accepted_ == 1 ? dt : std::min(min_dt_, dt);
    if (cheapest()) return accept_cheapest(dt, work);
    if (just_grown_) wait_ = grow_after_;
    just_grown_ = false;
    if (adaptive_ && ++since_change_ >= wait_ && dt_ < dt_max_) {
      dt_ = std::min(2 * dt_, dt_max_);
      since_change_ = 0;
      just_grown_ = true;
    }
  }

  // Why the step is where it is, for summary.json.
  std::string reason() const {
    if (!adaptive_) return "fixed: every step at the requested CFL";
    const double cfl = dt_ / unit_;
    if (!cheapest_) {
      if (dt_ >= dt_max_) return fmt::format("largest: the requested CFL {:.4g}", cfl);
      return fmt::format("largest: CFL {:.4g}, the largest step that converged (a larger one failed)", cfl);
    }
    switch (reason_.kind) {
      case Reason::failed:
        return fmt::format("cheapest: CFL {:.4g}; CFL {:.4g} did not converge", cfl, reason_.cfl);
      case Reason::cost:
        return fmt::format("cheapest: CFL {:.4g} costs {:.4g} sweeps per h/c0 of time, CFL {:.4g} costs {:.4g}",
                           reason_.cfl, reason_.work, reason_.other_cfl, reason_.other_work);
      default:
        return fmt::format("cheapest: CFL {:.4g}, not yet compared with another step", cfl);
    }
  }

  double dt() const { return dt_; }
  double dt_min() const { return dt_min_; }
  long rejected() const { return rejected_; }
  // In CFL units, over the accepted steps.
  double cfl_mean() const { return accepted_ ? sum_dt_ / double(accepted_) / unit_ : 0.0; }
  double cfl_min_used() const { return accepted_ ? min_dt_ / unit_ : 0.0; }

  // What a restart must continue with (the costs and the last decision: goal cheapest only).
  // The probe and the last verdict (decision_fields values), then the levels' costs.
  std::vector<double> cost_state() const {
    std::vector<double> v{double(probe_from_), double(probe_up_), double(int(reason_.kind)), reason_.cfl,
                          reason_.work, reason_.other_cfl, reason_.other_work};
    v.insert(v.end(), cost_.begin(), cost_.end());
    return v;
  }
  void set_cost_state(const std::vector<double>& v) {
    if (v.size() < decision_fields) return;
    probe_from_ = int(v[0]);
    probe_up_ = v[1] != 0;
    reason_ = {Reason::Kind(int(v[2])), v[3], v[4], v[5], v[6]};
    cost_.assign(v.begin() + decision_fields, v.end());
  }
  std::array<double, 3> state_reals() const { return {dt_, sum_dt_, min_dt_}; }
  std::array<long, 5> state_counts() const { return {since_change_, rejected_, accepted_, wait_, just_grown_}; }
  void set_state(const std::array<double, 3>& r, const std::array<long, 5>& c) {
    dt_ = r[0];
    sum_dt_ = r[1];
    min_dt_ = r[2];
    since_change_ = c[0];
    rejected_ = c[1];
    accepted_ = c[2];
    wait_ = c[3];
    just_grown_ = c[4] != 0;
  }

 private:
  static constexpr std::size_t decision_fields = 7;
  bool can_halve() const { return 0.5 * dt_ >= dt_min_ * (1 - 1e-12); }
  // The level of a step size: dt = dt_max / 2^level.
  int level(double dt) const { return int(std::lround(std::log2(dt_max_ / dt))); }
  double at_level(int k) const { return std::ldexp(dt_max_, -k); }
  double& cost(int k) {
    if (std::size_t(k) >= cost_.size()) cost_.resize(std::size_t(k) + 1, 0.0);
    return cost_[std::size_t(k)];
  }

  void accept_cheapest(double dt, double work) {
    if (dt != dt_ || !(work > 0)) return;  // a step cut to land on the end says nothing of its level
    const int k = level(dt_);
    cost(k) = work / (dt / unit_);
    if (probe_from_ >= 0) {
      const int from = probe_from_;
      probe_from_ = -1;
      since_change_ = 0;
      just_grown_ = false;
      const double here = cost(k), there = cost(from);
      if (here > there && there > 0) {  // the probe lost: back, and wait longer; probe the other way next
        reason_ = {Reason::cost, at_level(from) / unit_, there, dt_ / unit_, here};
        dt_ = at_level(from);
        wait_ = std::min(2 * wait_, max_wait_factor * grow_after_);
        probe_up_ = !probe_up_;
      } else {
        reason_ = {Reason::cost, dt_ / unit_, here, at_level(from) / unit_, there};
        wait_ = grow_after_;
      }
      return;
    }
    if (++since_change_ < wait_) return;
    const bool can_up = k > 0, can_down = can_halve();
    const bool up = can_up && (probe_up_ || !can_down);
    if (!up && !can_down) return;
    probe_from_ = k;
    dt_ = up ? std::min(2 * dt_, dt_max_) : 0.5 * dt_;
    since_change_ = 0;
    just_grown_ = up;
  }

  struct Reason {
    enum Kind { none, failed, cost } kind = none;
    double cfl = 0, work = 0, other_cfl = 0, other_work = 0;
  };

  bool adaptive_ = false;
  std::vector<double> cost_;  // work per h/c0 of time of each level's last whole step (0: none)
  int probe_from_ = -1;       // the level a probe left, while the probe is on
  bool probe_up_ = true;      // the next probe's direction
  Reason reason_;
  double tol_ = 0;
  int max_iters_ = 0;
  std::vector<double> best_;  // the best residual of the attempt after each iteration
  double dt_max_ = 0, dt_min_ = 0, unit_ = 1;
  bool cheapest_ = false;
  static constexpr long max_wait_factor = 64;
  long grow_after_ = 4;
  long wait_ = 4;             // accepted steps before the next doubling
  bool just_grown_ = false;   // the present dt is a doubling not yet accepted
  double dt_ = 0, sum_dt_ = 0, min_dt_ = 0;
  long since_change_ = 0, rejected_ = 0, accepted_ = 0;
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
  RunLoop(Particles<Real, Dim>& P, const Model<Real, Dim>& model, Integrator<Real, Dim>& integrator,
          const StepController& controller)
      : control(controller), P_(P), model_(model), integrator_(integrator) {
    const Energies e0 = model.energies(P);
    ledger.E0 = e0.total();
    ledger.ek_int = e0.kinetic;
    ledger.ec_int = e0.compression;
    ledger.now = e0;
    const auto u = std::as_const(P)[P.u()];
    const Real* m = std::as_const(P)[P.m()];
    ledger.momentum_scale = global_sum(P.comm(), P.size(), [&](std::size_t i) {
      double u2 = 0;
      for (int d = 0; d < Dim; ++d) u2 += double(u[d][i]) * double(u[d][i]);
      return double(m[i]) * std::sqrt(u2);
    });
    integrator_.on_iteration = [this](int it, double r) {
      for (auto* o : observers_) o->on_iteration(clock.step + 1, it, r);
      if (control.hopeless(it, r))
        throw Diverged(fmt::format("the fixed point would not converge within --max-iters (residual {:.3g} after {} "
                                   "iterations, falling too slowly)",
                                   r, it + 1));
    };
  }
  RunLoop(const RunLoop&) = delete;
  RunLoop& operator=(const RunLoop&) = delete;
  ~RunLoop() { integrator_.on_iteration = nullptr; }

  void observe(RunObserver<Real, Dim>* o) { observers_.push_back(o); }

  // One accepted step of at most cap (the requested dt, or what is left to the end). An attempt
  // that throws is rolled back: the particles are restored to the last completed step. With
  // adaptive control a failed attempt (an unconverged fixed point, a state that is not physical)
  // is retried with half the step; otherwise, or below dt_min, Diverged propagates.
  StepReport step(double cap) {
    int rejected = 0;
    const long sweeps0 = integrator_.sweeps(), sorts0 = integrator_.sorts();
    const SolverWork work0 = integrator_.work();
    for (;;) {
      const double dt = control.next(cap);
      const long attempt_sweeps = integrator_.sweeps();
      const SolverWork attempt_work = integrator_.work();
      P_.save(snapshot_);
      StepReport rep;
      try {
        rep = attempt(dt);
        if (control.adaptive() && !rep.converged)
          throw Diverged(fmt::format("the fixed point did not converge (residual {:.3g} after {} iterations)",
                                     rep.residual, rep.iters));
      } catch (const Diverged& e) {
        P_.restore(snapshot_);
        if (!control.reject()) {
          if (!control.adaptive()) throw;
          throw Diverged(fmt::format("{}, even at the smallest step (dt = {:.4g}, --dt-min)", e.what(), dt));
        }
        ++rejected;
        continue;
      } catch (...) {
        P_.restore(snapshot_);
        throw;
      }
      rep.rejected = rejected;
      rep.sweeps = integrator_.sweeps() - sweeps0;
      rep.sorts = integrator_.sorts() - sorts0;
      rep.work = integrator_.work() - work0;
      control.accept(dt, step_work(integrator_.sweeps() - attempt_sweeps, integrator_.work() - attempt_work));
      book(rep, dt);
      return rep;
    }
  }

  // |sum m u|
  double momentum() const {
    const auto u = std::as_const(P_)[P_.u()];
    const Real* m = std::as_const(P_)[P_.m()];
    const auto p = global_sums<Dim>(P_.comm(), P_.size(), [&](std::size_t i) {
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
  StepController control;

 private:
  void book(const StepReport& rep, double dt) {
    clock.t += dt;
    ++clock.step;
    ledger.ek_int += dt * rep.powers.kinetic;
    ledger.ec_int += dt * rep.powers.compression;
    ledger.now = model_.energies(P_);
    stats.sweeps += rep.sweeps;
    stats.sorts += rep.sorts;
    stats.work += rep.work;
    stats.iters_total += rep.iters;
    stats.iters_max = std::max(stats.iters_max, rep.iters);
    stats.unconverged += rep.converged ? 0 : 1;
    stats.worst_residual = std::max(stats.worst_residual, rep.residual);
    ledger.max_state_vs_int =
        std::max(ledger.max_state_vs_int, std::fabs(ledger.now.total() - ledger.integrated()) / ledger.energy_scale());
    ledger.max_momentum = std::max(ledger.max_momentum, momentum());
    // The files are rank 0's: an observer's failure there is raised on every rank.
    collectively(P_.comm(), [&] {
      for (auto* o : observers_) o->on_step(*this, rep, dt);
    });
  }

  StepReport attempt(double dt) {
    StepReport rep;
    try {
      rep = integrator_.step(P_, dt);
    } catch (const std::domain_error& e) {  // the neighbour search met a state that flew apart
      throw Diverged(e.what());
    } catch (const NonFinitePosition& e) {
      throw Diverged(e.what());
    }
    try {
      const auto& C = P_;
      check_physical<Real, Dim>(C[P_.x()], C[P_.u()], C[P_.rho()], P_.size(), "end of step", P_.comm());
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
  typename Particles<Real, Dim>::Snapshot snapshot_;
};

}  // namespace impsph
