// The implicit mid-point step (docs/method.md), for either mid-point rule (model/midpoint.hpp).
//
// Unknowns: the mid-point rates a = du/dt and d = drho/dt. Each iteration builds the mid state
// from the current guess, evaluates the SPH rates there (one sweep) and hands the guess and the
// rates to the fixed-point solver for the next guess. A converged step ends with the rates its
// mid state produced; an unconverged one with the solver's iterate, because at high CFL the map
// itself amplifies errors (|G'| ~ CFL). The solver changes only how the fixed point is found.
//
// Residual of particle i, dimensionless in the acoustic energy norm (velocity in units of c0,
// density relative to rho0, both as changes over the step):
//   r_i = dt sqrt( |a*_i - a_i|^2 / c0^2 + (d*_i - d_i)^2 / rho0^2 )
// The step converges when the 95th percentile of r_i is <= tol, the largest r_i <= tol_max, and
// the power residual <= tol_power.
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <string>
#include <type_traits>
#include <utility>

#include <fmt/format.h>

#include "integrators/imp_passes.hpp"
#include "integrators/integrator.hpp"
#include "model/midpoint.hpp"
#include "preconditioners/preconditioner.hpp"

namespace impsph {

namespace {

struct ResidualStats {
  double p95 = 0, max = 0, power = 0;
};

template <class M, class Rule>
class ImpIntegrator final : public Integrator<typename M::real_type, M::dim> {
 public:
  using Real = typename M::real_type;
  static constexpr int Dim = M::dim;

  ImpIntegrator(const M& model, const IntegratorSpec& spec, Particles<Real, Dim>& P)
      : model_(model),
        cfg_(spec.integrator),
        tol_max_(spec.integrator.effective_tol_max()),
        energy_scale_(spec.energy_scale),
        nb_(model.kernel.support, spec.model.h, spec.neighbours) {
    // The rates start at zero: the first guess; later steps start from the previous step's.
    a_ = P.add_vector("imp.a", Keep::carried);
    d_ = P.add("imp.d", Keep::carried);
    a_star_ = P.add_vector("imp.a_star", Keep::scratch);
    d_star_ = P.add("imp.d_star", Keep::scratch);
    x_mid_ = P.add_vector("imp.x_mid", Keep::scratch, /*position=*/true);
    u_mid_ = P.add_vector("imp.u_mid", Keep::scratch);
    rho_mid_ = P.add("imp.rho_mid", Keep::scratch);
    p_mid_ = P.add("imp.p_mid", Keep::scratch);
    vol_ = P.add("imp.vol", Keep::scratch);
    resid_ = P.add("imp.residual", Keep::scratch);
    grad_ = P.add_vector("imp.grad_p", Keep::scratch);
    div_ = P.add("imp.div_u", Keep::scratch);
    solver_ = make_solver<Real>(spec.solver, P, Dim + 1);
    preconditioner_ = make_preconditioner<Real, Dim>(spec.solver.preconditioner);
    if (preconditioner_ && P.comm().distributed() && !preconditioner_->distributed())
      throw std::invalid_argument("--preconditioner " + spec.solver.preconditioner +
                                  " is not available in distributed runs (mpirun -np > 1) yet");
  }

  long sweeps() const override { return nb_.sweeps(); }
  long sorts() const override { return nb_.sorts(); }
  long list_widenings() const override { return nb_.list_widenings(); }
  SolverWork work() const override {
    SolverWork w;
    w.krylov = solver_->counts().krylov;
    w.evaluations_s = evaluations_s_;
    w.sweeps_s = nb_.sweep_seconds();
    if (preconditioner_) {
      w.applies = preconditioner_->applies();
      w.setups = preconditioner_->setups();
      w.preconditioner_s = preconditioner_->seconds();
    }
    return w;
  }

  StepReport step(Particles<Real, Dim>& P, double dt) override {
    StepReport rep;
    nb_.start_step();
    int it = 0;
    FixedPointProblem<Real> pb = problem(P, dt);
    pb.evaluate = [&] { evaluate(P, dt, it); };
    ++step_index_;
    if (preconditioner_)
      pb.precondition = [&](const Block<Real>& r, const Block<Real>& out) {
        precondition(P, dt, r, out);
      };
    solver_->start(pb);
    const SolverCounts before = solver_->counts();
    bool evaluated = false;  // the solver left G(z) evaluated at its new iterate
    for (; it < cfg_.max_iters; ++it) {
      if (!evaluated) evaluate(P, dt, it);
      const ResidualStats& r = last_;
      rep.iters = it + 1;
      if (this->on_iteration) this->on_iteration(it, r.p95);
      // A residual this large means the iterate is no longer a state of the fluid (velocity
      // errors a million times c0): stop instead of iterating on garbage.
      if (!std::isfinite(r.p95) || !std::isfinite(r.max) || r.max > 1e6)
        throw Diverged(fmt::format("fixed-point iteration {} diverged (largest residual {:.3g})", it, r.max));
      rep.powers = last_powers_;
      rep.residual = r.p95;
      rep.residual_max = r.max;
      rep.residual_power = r.power;
      rep.converged = r.p95 <= cfg_.tol && r.max <= tol_max_ && r.power <= cfg_.tol_power;
      if (rep.converged) {
        // Converged: the step ends with the rates the mid state produced.
        for (int k = 0; k < Dim; ++k) P.swap(a_[k], a_star_[k]);
        P.swap(d_, d_star_);
        break;
      }
      // Otherwise (also after the last allowed iteration) the solver's update.
      evaluated = solver_->update(unknowns(P), rates(P), it, r.p95);
    }
    if (!rep.converged) solver_->finish_unconverged(unknowns(P));
    rep.relax_factor = solver_->relax_factor();
    const SolverCounts after = solver_->counts();
    rep.solver.restarts = after.restarts - before.restarts;
    rep.solver.dropped = after.dropped - before.dropped;
    rep.solver.backtracks = after.backtracks - before.backtracks;
    commit(P, dt);
    return rep;
  }

 private:
  Block<Real> unknowns(Particles<Real, Dim>& P) const { return block(P, a_, d_); }
  Block<Real> rates(Particles<Real, Dim>& P) const { return block(P, a_star_, d_star_); }
  static Block<Real> block(Particles<Real, Dim>& P, const VectorId<Dim>& a, FieldId d) {
    Block<Real> b;
    b.n = P.size();
    for (int k = 0; k < Dim; ++k) b.c.push_back(P[a[k]]);
    b.c.push_back(P[d]);
    return b;
  }

  // G at the present guess: the mid state, one sweep at its positions, the rates, powers and
  // residuals (kept in last_ and last_powers_).
  void evaluate(Particles<Real, Dim>& P, double dt, int it) {
    const auto t0 = std::chrono::steady_clock::now();
    build_mid_state(P, dt, it);
    const VectorId<Dim>& xs = cfg_.positions == MidPositions::mid ? x_mid_ : P.x();
    nb_.prepare(P, xs);
    nb_.sweep(model_.kernel, P, xs, u_mid_, vol_, p_mid_, grad_, div_);
    last_ = rates_and_residuals(P, dt, last_powers_);
    evaluations_s_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }

  // out = P^-1 r by the preconditioner, linearised at the step's start (positions,
  // densities): set up at the first application of a step, and again after a sort within it
  // (which reorders the particles the assembled operators index).
  void precondition(Particles<Real, Dim>& P, double dt, const Block<Real>& r, const Block<Real>& out) {
    if (preconditioner_step_ != step_index_ || preconditioner_sorts_ != nb_.sorts()) {
      const std::size_t n = P.size();
      SchurState<Real, Dim> s;
      s.n = n;
      s.x = std::as_const(P)[P.x()];
      s.rho = std::as_const(P)[P.rho()];
      s.m = std::as_const(P)[P.m()];
      s.c2.resize(n);
      double volume = 0;
      for (std::size_t i = 0; i < n; ++i) {
        s.c2[i] = model_.eos.sound_speed2(double(s.rho[i]));
        volume += double(s.m[i]) / double(s.rho[i]);
      }
      s.theta = 0.5 * dt;
      s.spacing = std::pow(volume / double(n), 1.0 / Dim);
      try {
        nb_.pairs(s.x, n, preconditioner_pairs_);
        preconditioner_->setup(s, preconditioner_pairs_, model_.kernel);
      } catch (const std::domain_error& e) {
        throw Diverged(e.what());
      }
      preconditioner_step_ = step_index_;
      preconditioner_sorts_ = nb_.sorts();
    }
    std::array<const Real*, Dim> ru;
    std::array<Real*, Dim> ou;
    for (int k = 0; k < Dim; ++k) {
      ru[std::size_t(k)] = r.c[std::size_t(k)];
      ou[std::size_t(k)] = out.c[std::size_t(k)];
    }
    preconditioner_->apply(ru, r.c[std::size_t(Dim)], ou, out.c[std::size_t(Dim)]);
  }

  // The weights of the acoustic energy norm, and the rule's domain: rho_n+1 = rho_n + dt d must
  // give a mid state.
  FixedPointProblem<Real> problem(Particles<Real, Dim>& P, double dt) const {
    FixedPointProblem<Real> pb;
    pb.weights.assign(std::size_t(Dim), dt / model_.sound_speed());
    pb.weights.push_back(dt / model_.reference_density());
    // The weighted norm is sqrt(sum r_i^2): about tol sqrt(n) when the percentile meets tol.
    pb.target_norm = cfg_.tol * std::sqrt(double(P.comm().sum((long long)P.size())));
    const Real dtr = Real(dt);
    pb.outside = [&P, dtr](const Block<Real>& z) {
      const Real* rho = P[P.rho()];
      const Real* d = z.c[std::size_t(Dim)];
      const long long n = (long long)z.n;
      long long bad = 0;
#pragma omp parallel for schedule(static) reduction(+ : bad)
      for (long long i = 0; i < n; ++i) bad += Rule::defined(rho[i], rho[i] + dtr * d[i]) ? 0 : 1;
      return P.comm().sum(bad);
    };
    return pb;
  }

  // The mid state of the guess (imp_passes.hpp): u_mid = u_n + dt/2 a, rho_n+1 = rho_n + dt d,
  // the rule's rho_mid and p_mid, V = m / rho_mid, r_mid = r_n + dt/2 u_mid.
  void build_mid_state(Particles<Real, Dim>& P, double dt, int it) {
    const auto& C = P;
    imp_passes::MidFields<Real, Dim> f{C[P.x()], C[P.u()], C[a_],        C[P.rho()], C[P.m()],   C[d_],
                                       P[x_mid_], P[u_mid_], P[rho_mid_], P[p_mid_],  P[vol_]};
    if (cfg_.positions != MidPositions::mid) f.x_mid.fill(nullptr);
    using Eos = std::decay_t<decltype(model_.eos)>;
    const long long bad = imp_passes::mid_state_pass<Real, Dim, Eos, Rule>().mid_state(f, model_.eos, Real(dt), P.size());
    if (P.comm().sum(bad) > 0)
      throw Diverged("fixed-point iteration " + std::to_string(it) + " left the mid-point rule's domain (" +
                     Rule::scheme + ": the mid-point density is not positive)");
  }

  // One pass after the sweep: the rates a*, d* of the mid state, its powers, and the residuals.
  ResidualStats rates_and_residuals(Particles<Real, Dim>& P, double dt, Powers& powers) {
    const double wa = dt / model_.sound_speed(), wd = dt / model_.reference_density();
    const std::size_t n = P.size();
    const auto& C = P;
    const imp_passes::ResidualFields<Real, Dim> f{C[grad_],    C[a_],   C[u_mid_],  P[a_star_], C[div_],
                                                  C[rho_mid_], C[vol_], C[p_mid_],  C[P.m()],   C[d_],
                                                  P[d_star_],  P[resid_]};
    const imp_passes::Passes<Real, Dim>& pass = imp_passes::passes<Real, Dim>();
    std::array<double, 4> sums = reduce_in_chunks(
        n, std::array<double, 4>{},
        [&](std::size_t i0, std::size_t i1, std::array<double, 4>& s) { pass.residual_terms(f, wa, wd, i0, i1, s.data()); },
        [](std::array<double, 4>& total, const std::array<double, 4>& s) {
          for (std::size_t k = 0; k < 4; ++k) total[k] += s[k];
        });
    P.comm().sum(sums.data(), 4);
    powers = {sums[0], sums[1]};
    const bool all_finite = sums[3] == 0;
    ResidualStats r;
    r.power = dt * sums[2] / energy_scale_;
    // The residuals are scratch of this iteration: select in place (distributed: over all ranks).
    const Quantile q = quantile_and_max(P.comm(), f.resid, n, 0.95);
    if (q.empty) return r;
    r.p95 = q.value;
    r.max = q.max;
    // NaN never compares (the selection above may hide it), so it was counted explicitly.
    if (!all_finite) r.max = r.p95 = std::numeric_limits<double>::quiet_NaN();
    return r;
  }

  // r_n+1 = r_n + dt u_mid, u_n+1 = u_n + dt a, rho_n+1 = rho_n + dt d with the final rates.
  void commit(Particles<Real, Dim>& P, double dt_d) {
    const Real dt = Real(dt_d), half = Real(0.5) * dt;
    const std::size_t n = P.size();
    const auto x = P[P.x()], u = P[P.u()];
    const auto a = std::as_const(P)[a_];
    Real* rho = P[P.rho()];
    const Real* d = P[d_];
#pragma omp parallel for schedule(static)
    for (std::size_t i = 0; i < n; ++i) {
      for (int k = 0; k < Dim; ++k) {
        const Real um = u[k][i] + half * a[k][i];
        x[k][i] += dt * um;
        u[k][i] += dt * a[k][i];
      }
      rho[i] += dt * d[i];
    }
  }

  M model_;
  IntegratorSettings cfg_;
  double tol_max_, energy_scale_;
  Neighbourhood<Real, Dim> nb_;
  VectorId<Dim> a_, a_star_, x_mid_, u_mid_, grad_;
  FieldId d_, d_star_, rho_mid_, p_mid_, vol_, resid_, div_;
  std::unique_ptr<FixedPointSolver<Real>> solver_;
  std::unique_ptr<StepPreconditioner<Real, Dim>> preconditioner_;
  NeighbourPairs<Dim> preconditioner_pairs_;  // the pair list's buffers, refilled at each set-up
  long step_index_ = 0, preconditioner_step_ = -1, preconditioner_sorts_ = -1;
  double evaluations_s_ = 0;
  ResidualStats last_;
  Powers last_powers_;
};

template <class M>
using ImpGeometric = ImpIntegrator<M, GeometricMidpoint>;
template <class M>
using ImpArithmetic = ImpIntegrator<M, ArithmeticMidpoint>;

}  // namespace

IMPSPH_SCHEME(make_imp_geometric, ImpGeometric)
IMPSPH_SCHEME(make_imp_arithmetic, ImpArithmetic)

}  // namespace impsph
